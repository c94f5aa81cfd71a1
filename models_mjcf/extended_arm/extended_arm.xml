<!--
  Extended-arm (180 degree elbow) hand-arm-trunk model, 7 DOF.
  Adewusi (2009), Fig. 4.2 and Eqs. 4.1, 4.2, 4.7-4.13 (Eq. 4.9a: small rotations).

  Conventions as in ../bent_arm/bent_arm.xml: +X is z_h, +Z up, y_h is world -Z, every
  segment is a child of the world with absolute coordinates, every spring-damper is a
  fixed tendon. The arm points straight forward at shoulder height.
  Forearm and upper arm rotate about +Y through their centres of mass; with these
  hinges a point at +l along the arm moves by +l theta along y_h (Eqs. 4.7, 4.12).
  Default values: Table 4.7, "DPMI & transmissibility".
-->
<mujoco model="extended_arm">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <!-- No gravity: linear model about the held posture (see bent_arm.xml). -->
  <option gravity="0 0 0" timestep="1e-5" integrator="RK4"/>

  <default>
    <default class="arm_slide">
      <joint type="slide" axis="1 0 0"/>
    </default>
    <default class="arm_pitch">
      <joint type="hinge" axis="0 1 0"/>
    </default>
    <default class="arm_bone">
      <geom type="capsule" contype="0" conaffinity="0" group="1" rgba="0.85 0.72 0.6 1"/>
    </default>
    <default class="arm_tissue">
      <geom type="sphere" size="0.008" contype="0" conaffinity="0" group="1" rgba="0.9 0.5 0.5 1"/>
    </default>
    <default class="arm_spring">
      <tendon springlength="0" rgba="0.2 0.6 0.9 1"/>
    </default>
    <default class="arm_site">
      <site type="sphere" size="0.006" group="2" rgba="1 1 0 1"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0.5 -1 2.5" dir="-0.2 0.4 -1"/>

    <body name="grip" pos="0.555 -0.19 1.42">
      <joint name="grip_z" class="arm_slide"/>
      <geom name="grip_handle_visual" type="cylinder" size="0.02 0.06" contype="0" conaffinity="0"
            group="1" rgba="0.5 0.5 0.55 1"/>
      <body name="finger_tissue" pos="0.021 0 0">
        <inertial pos="0 0 0" mass="0.02" diaginertia="1e-7 1e-7 1e-7"/>
        <geom class="arm_tissue"/>
        <site name="finger_contact" class="arm_site"/>
      </body>
      <body name="palm_tissue" pos="-0.021 0 0">
        <inertial pos="0 0 0" mass="0.02" diaginertia="1e-7 1e-7 1e-7"/>
        <geom class="arm_tissue"/>
        <site name="palm_contact" class="arm_site"/>
      </body>
    </body>

    <body name="finger_bone" pos="0.58 -0.19 1.42">
      <joint name="finger_z" class="arm_slide"/>
      <inertial pos="0 0 0" mass="0.13" diaginertia="1e-5 1e-5 1e-5"/>
      <geom class="arm_bone" fromto="0 -0.01 -0.035 0 -0.01 0.035" size="0.009"/>
    </body>

    <body name="palm_bone" pos="0.505 -0.19 1.42">
      <joint name="palm_z" class="arm_slide"/>
      <inertial pos="0 0 0" mass="0.31" diaginertia="1e-4 1e-4 1e-4"/>
      <geom class="arm_bone" fromto="-0.04 0 0 0.03 0 0" size="0.022"/>
      <site name="wrist" class="arm_site" pos="-0.04 0 0"/>
    </body>

    <!-- Forearm: elbow at x = 0.205, wrist at x = 0.465; centre of mass l_fe = 0.112 from the
         elbow, l_fw = 0.148 from the wrist; J_fa = m_fa l_fa^2 / 12. -->
    <body name="forearm" pos="0.317 -0.19 1.42">
      <joint name="forearm_z" class="arm_slide"/>
      <joint name="forearm_pitch" class="arm_pitch"/>
      <inertial pos="0 0 0" mass="1.27" diaginertia="1e-4 0.007154333333333335 0.007154333333333335"/>
      <geom class="arm_bone" fromto="-0.112 0 0 0.148 0 0" size="0.03"/>
      <site name="elbow1" class="arm_site" pos="-0.112 0 0"/>
      <site name="wrist_forearm" class="arm_site" pos="0.148 0 0"/>
    </body>

    <!-- Upper arm: shoulder at x = 0, elbow at x = l_ua = 0.205; centre of mass l_us = 0.1156
         from the shoulder; J_ua = m_ua l_ua^2 / 12. -->
    <body name="upper_arm" pos="0.1156 -0.19 1.42">
      <joint name="upper_arm_z" class="arm_slide"/>
      <joint name="upper_arm_pitch" class="arm_pitch"/>
      <inertial pos="0 0 0" mass="2.14" diaginertia="1e-4 0.007494458333333332 0.007494458333333332"/>
      <geom class="arm_bone" fromto="-0.1156 0 0 0.0894 0 0" size="0.035"/>
      <site name="elbow2" class="arm_site" pos="0.0894 0 0"/>
      <site name="shoulder" class="arm_site" pos="-0.1156 0 0"/>
    </body>

    <!-- Trunk: J_b = m_b h^2 / 3 about the pelvic joint (see bent_arm.xml). -->
    <body name="trunk" pos="0 0 0.90">
      <joint name="trunk_pitch" class="arm_pitch"/>
      <inertial pos="0 0 0.26" mass="28.14" diaginertia="0.6340880000000001 0.6340880000000001 0.2"/>
      <geom class="arm_bone" fromto="0 0 0 0 0 0.52" size="0.12" rgba="0.6 0.65 0.8 0.6"/>
      <geom class="arm_bone" fromto="0 -0.19 0.52 0 0.19 0.52" size="0.04" rgba="0.6 0.65 0.8 0.6"/>
      <site name="shoulder_trunk" class="arm_site" pos="0 -0.19 0.52"/>
      <site name="pelvis" class="arm_site"/>
    </body>
  </worldbody>

  <tendon>
    <fixed name="finger_pad" class="arm_spring" stiffness="42376" damping="112.9">
      <joint joint="finger_z" coef="1"/>
      <joint joint="grip_z" coef="-1"/>
    </fixed>
    <fixed name="palm_pad" class="arm_spring" stiffness="54683" damping="78.4">
      <joint joint="palm_z" coef="1"/>
      <joint joint="grip_z" coef="-1"/>
    </fixed>
    <fixed name="hand_back" class="arm_spring" stiffness="439" damping="1.5">
      <joint joint="finger_z" coef="1"/>
      <joint joint="palm_z" coef="-1"/>
    </fixed>
    <!-- (k_w, c_w): wrist, z_p - z_fa (Eq. 4.8) -->
    <fixed name="wrist_z" class="arm_spring" stiffness="95627" damping="549.4">
      <joint joint="palm_z" coef="1"/>
      <joint joint="forearm_z" coef="-1"/>
    </fixed>
    <!-- (k_e, c_e): elbow, z_fa - z_ua (Eqs. 4.8, 4.10) -->
    <fixed name="elbow_z" class="arm_spring" stiffness="25751" damping="331.2">
      <joint joint="forearm_z" coef="1"/>
      <joint joint="upper_arm_z" coef="-1"/>
    </fixed>
    <!-- (k_s, c_s): shoulder, z_ua - h theta_b (Eqs. 4.10, 4.13) -->
    <fixed name="shoulder_z" class="arm_spring" stiffness="983.3" damping="136.1">
      <joint joint="upper_arm_z" coef="1"/>
      <joint joint="trunk_pitch" coef="-0.52"/>
    </fixed>
    <!-- (K_w, C_w): wrist rotation, theta_fa (Eq. 4.9a) -->
    <fixed name="wrist_rot" class="arm_spring" stiffness="710.8" damping="1.6">
      <joint joint="forearm_pitch" coef="1"/>
    </fixed>
    <!-- (K_e, C_e): elbow rotation, theta_fa - theta_ua (Eqs. 4.9a, 4.11) -->
    <fixed name="elbow_rot" class="arm_spring" stiffness="30.6" damping="1.1">
      <joint joint="forearm_pitch" coef="1"/>
      <joint joint="upper_arm_pitch" coef="-1"/>
    </fixed>
    <!-- (K_s, C_s): shoulder rotation, theta_ua - theta_b (Eqs. 4.11, 4.13) -->
    <fixed name="shoulder_rot" class="arm_spring" stiffness="207.7" damping="1.2">
      <joint joint="upper_arm_pitch" coef="1"/>
      <joint joint="trunk_pitch" coef="-1"/>
    </fixed>
    <!-- (K_b, C_b): pelvic joint, theta_b -->
    <fixed name="pelvis_rot" class="arm_spring" stiffness="225.8" damping="2.1">
      <joint joint="trunk_pitch" coef="1"/>
    </fixed>
  </tendon>

  <custom>
    <numeric name="hav:axis:z" data="1 0 0"/>
    <numeric name="hav:axis:y" data="0 0 -1"/>
    <text name="hav:contact:fingers" data="finger_contact finger_pad"/>
    <text name="hav:contact:palm" data="palm_contact palm_pad"/>
    <!-- z_h outputs, Eq. 4.16 (wrist = palm-wrist mass, Eq. 4.16a) -->
    <text name="hav:output:wrist_z" data="wrist z"/>
    <text name="hav:output:elbow1_z" data="elbow1 z"/>
    <text name="hav:output:elbow2_z" data="elbow2 z"/>
    <text name="hav:output:shoulder_z" data="shoulder z"/>
    <!-- y_h outputs, Eqs. 4.7, 4.12, 4.18; Eq. 4.18b's elbow is elbow1_y + elbow2_y -->
    <text name="hav:output:wrist_y" data="wrist_forearm y"/>
    <text name="hav:output:elbow1_y" data="elbow1 y"/>
    <text name="hav:output:elbow2_y" data="elbow2 y"/>
    <text name="hav:output:shoulder_y" data="shoulder y"/>
    <text name="hav:substructure:fingers" data="finger_pad"/>
    <text name="hav:substructure:palm" data="palm_pad"/>
    <text name="hav:substructure:hand_back" data="hand_back"/>
    <text name="hav:substructure:wrist" data="wrist_z wrist_rot"/>
    <text name="hav:substructure:elbow" data="elbow_z elbow_rot"/>
    <text name="hav:substructure:shoulder" data="shoulder_z shoulder_rot"/>
    <text name="hav:substructure:trunk" data="pelvis_rot"/>
    <text name="hav:param:m_f" data="body finger_bone mass"/>
    <text name="hav:param:m_tf" data="body finger_tissue mass"/>
    <text name="hav:param:m_p" data="body palm_bone mass"/>
    <text name="hav:param:m_tp" data="body palm_tissue mass"/>
    <text name="hav:param:m_fa" data="body forearm mass"/>
    <text name="hav:param:m_ua" data="body upper_arm mass"/>
    <text name="hav:param:m_b" data="body trunk mass"/>
    <text name="hav:param:c_1" data="tendon finger_pad damping"/>
    <text name="hav:param:c_2" data="tendon palm_pad damping"/>
    <text name="hav:param:c_3" data="tendon hand_back damping"/>
    <text name="hav:param:c_w" data="tendon wrist_z damping"/>
    <text name="hav:param:c_e" data="tendon elbow_z damping"/>
    <text name="hav:param:c_s" data="tendon shoulder_z damping"/>
    <text name="hav:param:C_w" data="tendon wrist_rot damping"/>
    <text name="hav:param:C_e" data="tendon elbow_rot damping"/>
    <text name="hav:param:C_s" data="tendon shoulder_rot damping"/>
    <text name="hav:param:C_b" data="tendon pelvis_rot damping"/>
    <text name="hav:param:k_1" data="tendon finger_pad stiffness"/>
    <text name="hav:param:k_2" data="tendon palm_pad stiffness"/>
    <text name="hav:param:k_3" data="tendon hand_back stiffness"/>
    <text name="hav:param:k_w" data="tendon wrist_z stiffness"/>
    <text name="hav:param:k_e" data="tendon elbow_z stiffness"/>
    <text name="hav:param:k_s" data="tendon shoulder_z stiffness"/>
    <text name="hav:param:K_w" data="tendon wrist_rot stiffness"/>
    <text name="hav:param:K_e" data="tendon elbow_rot stiffness"/>
    <text name="hav:param:K_s" data="tendon shoulder_rot stiffness"/>
    <text name="hav:param:K_b" data="tendon pelvis_rot stiffness"/>
  </custom>
</mujoco>
