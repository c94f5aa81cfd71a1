<!--
  Bent-arm (90 degree elbow) hand-arm-trunk model, 6 DOF.
  Adewusi (2009), Fig. 4.1 and Eqs. 4.1-4.6a, with the energy-consistent elbow term
  (models_mjcf/README.md, "Bent arm", and README "Model conventions").

  World frame: +X is the z_h axis (along the forearm, towards the handle), +Z is up,
  the arm is the right arm at y = -0.19 m. y_h is world -Z (hav:axis:y) so that every
  rotation of the thesis is positive about +Y.

  Generalized coordinates are the thesis's absolute coordinates: every segment is a child
  of the world with a slide along z_h (and a hinge about +Y through its centre of mass for
  the upper arm, through the pelvic joint for the trunk). Hence M is diagonal, exactly as
  in Eq. 4.14, and every spring-damper is a fixed tendon whose length is the stretch that
  the thesis writes (coefficients = lever arms of Table 4.1).

  `grip` is the driving point: a placeholder for whatever the hand holds. Its slide joint
  grip_z is the handle displacement z_hh. The tissue masses m_tf and m_tp ride on it.
  Default values: Table 4.4, "DPMI & transmissibility, after sensitivity analysis".
  Parameter files in params/ override them through the hav:param map below.
-->
<mujoco model="bent_arm">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <!-- No gravity: the thesis's model is linear about the static posture held by the muscles;
       gravity on the trunk hinge would add a destabilizing -m g h/2 to K_b. -->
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

    <body name="grip" pos="0.36 -0.19 1.215">
      <joint name="grip_z" class="arm_slide"/>
      <geom name="grip_handle_visual" type="cylinder" size="0.02 0.06" contype="0" conaffinity="0"
            group="1" rgba="0.5 0.5 0.55 1"/>
      <body name="finger_tissue" pos="0.021 0 0">
        <inertial pos="0 0 0" mass="0.02" diaginertia="1e-7 1e-7 1e-7"/>
        <geom class="arm_tissue"/>
        <site name="finger_contact" class="arm_site"/>
      </body>
      <body name="palm_tissue" pos="-0.021 0 0">
        <inertial pos="0 0 0" mass="0.03" diaginertia="1e-7 1e-7 1e-7"/>
        <geom class="arm_tissue"/>
        <site name="palm_contact" class="arm_site"/>
      </body>
    </body>

    <body name="finger_bone" pos="0.385 -0.19 1.215">
      <joint name="finger_z" class="arm_slide"/>
      <inertial pos="0 0 0" mass="0.11" diaginertia="1e-5 1e-5 1e-5"/>
      <geom class="arm_bone" fromto="0 -0.01 -0.035 0 -0.01 0.035" size="0.009"/>
    </body>

    <body name="palm_bone" pos="0.30 -0.19 1.215">
      <joint name="palm_z" class="arm_slide"/>
      <inertial pos="0 0 0" mass="0.47" diaginertia="1e-4 1e-4 1e-4"/>
      <geom class="arm_bone" fromto="-0.04 0 0 0.035 0 0" size="0.022"/>
      <site name="wrist" class="arm_site" pos="-0.04 0 0"/>
    </body>

    <!-- Forearm: elbow at x = 0, wrist at x = l_fa = 0.26; centre of mass l_fe = 0.112 from the elbow. -->
    <body name="forearm" pos="0.112 -0.19 1.215">
      <joint name="forearm_z" class="arm_slide"/>
      <inertial pos="0 0 0" mass="1.09" diaginertia="1e-4 0.0061403333333333344 0.0061403333333333344"/>
      <geom class="arm_bone" fromto="-0.112 0 0 0.148 0 0" size="0.03"/>
      <site name="elbow1" class="arm_site" pos="-0.112 0 0"/>
    </body>

    <!-- Upper arm, vertical: shoulder l_us = 0.1156 above, elbow l_ue = 0.0894 below its centre
         of mass; J_ua = m_ua l_ua^2 / 12 about the hinge through the centre of mass. -->
    <body name="upper_arm" pos="0 -0.19 1.3044">
      <joint name="upper_arm_z" class="arm_slide"/>
      <joint name="upper_arm_pitch" class="arm_pitch"/>
      <inertial pos="0 0 0" mass="1.73" diaginertia="0.006058604166666665 0.006058604166666665 1e-4"/>
      <geom class="arm_bone" fromto="0 0 -0.0894 0 0 0.1156" size="0.035"/>
      <site name="elbow2" class="arm_site" pos="0 0 -0.0894"/>
      <site name="shoulder" class="arm_site" pos="0 0 0.1156"/>
    </body>

    <!-- Trunk: rigid rod of height h = 0.52 pivoting at the pelvic joint (fixed to the earth);
         J_b = m_b h^2 / 3 about the pelvis = m_b h^2 / 12 about the centre of mass + m_b (h/2)^2. -->
    <body name="trunk" pos="0 0 0.90">
      <joint name="trunk_pitch" class="arm_pitch"/>
      <inertial pos="0 0 0.26" mass="29.51" diaginertia="0.6649586666666668 0.6649586666666668 0.2"/>
      <geom class="arm_bone" fromto="0 0 0 0 0 0.52" size="0.12" rgba="0.6 0.65 0.8 0.6"/>
      <geom class="arm_bone" fromto="0 -0.19 0.52 0 0.19 0.52" size="0.04" rgba="0.6 0.65 0.8 0.6"/>
      <site name="shoulder_trunk" class="arm_site" pos="0 -0.19 0.52"/>
      <site name="pelvis" class="arm_site"/>
    </body>
  </worldbody>

  <tendon>
    <!-- (k1, c1): finger tissue, z_f - z_hh (Eq. 4.1, 4.6a) -->
    <fixed name="finger_pad" class="arm_spring" stiffness="94714" damping="103.14">
      <joint joint="finger_z" coef="1"/>
      <joint joint="grip_z" coef="-1"/>
    </fixed>
    <!-- (k2, c2): palm tissue, z_p - z_hh (Eq. 4.2, 4.6a) -->
    <fixed name="palm_pad" class="arm_spring" stiffness="53750" damping="33.68">
      <joint joint="palm_z" coef="1"/>
      <joint joint="grip_z" coef="-1"/>
    </fixed>
    <!-- (k3, c3): carpals and metacarpals, z_f - z_p -->
    <fixed name="hand_back" class="arm_spring" stiffness="6478" damping="2.09">
      <joint joint="finger_z" coef="1"/>
      <joint joint="palm_z" coef="-1"/>
    </fixed>
    <!-- (k_w, c_w): wrist, z_p - z_fa -->
    <fixed name="wrist_z" class="arm_spring" stiffness="14155" damping="147.86">
      <joint joint="palm_z" coef="1"/>
      <joint joint="forearm_z" coef="-1"/>
    </fixed>
    <!-- (k_e, c_e): elbow, z_fa - (z_ua - l_ue theta_ua), the energy-consistent form -->
    <fixed name="elbow_z" class="arm_spring" stiffness="2763.6" damping="103.99">
      <joint joint="forearm_z" coef="1"/>
      <joint joint="upper_arm_z" coef="-1"/>
      <joint joint="upper_arm_pitch" coef="0.0894"/>
    </fixed>
    <!-- (k_s, c_s): shoulder, (z_ua + l_us theta_ua) - h theta_b -->
    <fixed name="shoulder_z" class="arm_spring" stiffness="4467" damping="28.90">
      <joint joint="upper_arm_z" coef="1"/>
      <joint joint="upper_arm_pitch" coef="0.1156"/>
      <joint joint="trunk_pitch" coef="-0.52"/>
    </fixed>
    <!-- (K_e, C_e): elbow rotation; the forearm does not rotate in this posture, so the
         elbow's rotational spring acts on theta_ua alone (Eq. 4.5) -->
    <fixed name="elbow_rot" class="arm_spring" stiffness="537.1" damping="2.24">
      <joint joint="upper_arm_pitch" coef="1"/>
    </fixed>
    <!-- (K_s, C_s): shoulder rotation, theta_ua - theta_b -->
    <fixed name="shoulder_rot" class="arm_spring" stiffness="605.3" damping="2.52">
      <joint joint="upper_arm_pitch" coef="1"/>
      <joint joint="trunk_pitch" coef="-1"/>
    </fixed>
    <!-- (K_b, C_b): pelvic joint, theta_b -->
    <fixed name="pelvis_rot" class="arm_spring" stiffness="1353.3" damping="53.49">
      <joint joint="trunk_pitch" coef="1"/>
    </fixed>
  </tendon>

  <custom>
    <!-- Measurement axes in world coordinates. -->
    <numeric name="hav:axis:z" data="1 0 0"/>
    <numeric name="hav:axis:y" data="0 0 -1"/>
    <!-- Driving points: the contact site, then the tendons that load the handle through it. -->
    <text name="hav:contact:fingers" data="finger_contact finger_pad"/>
    <text name="hav:contact:palm" data="palm_contact palm_pad"/>
    <!-- Transmissibility outputs: site and axis (Eqs. 4.16-4.17). -->
    <text name="hav:output:wrist_z" data="wrist z"/>
    <text name="hav:output:elbow1_z" data="elbow1 z"/>
    <text name="hav:output:elbow2_z" data="elbow2 z"/>
    <text name="hav:output:shoulder_z" data="shoulder z"/>
    <!-- Dampers of each substructure, for vibration power absorption (Eq. 5.1). -->
    <text name="hav:substructure:fingers" data="finger_pad"/>
    <text name="hav:substructure:palm" data="palm_pad"/>
    <text name="hav:substructure:hand_back" data="hand_back"/>
    <text name="hav:substructure:wrist" data="wrist_z"/>
    <text name="hav:substructure:elbow" data="elbow_z elbow_rot"/>
    <text name="hav:substructure:shoulder" data="shoulder_z shoulder_rot"/>
    <text name="hav:substructure:trunk" data="pelvis_rot"/>
    <!-- Thesis symbol -> model element (Table 4.4 naming). -->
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
    <text name="hav:param:C_e" data="tendon elbow_rot damping"/>
    <text name="hav:param:C_s" data="tendon shoulder_rot damping"/>
    <text name="hav:param:C_b" data="tendon pelvis_rot damping"/>
    <text name="hav:param:k_1" data="tendon finger_pad stiffness"/>
    <text name="hav:param:k_2" data="tendon palm_pad stiffness"/>
    <text name="hav:param:k_3" data="tendon hand_back stiffness"/>
    <text name="hav:param:k_w" data="tendon wrist_z stiffness"/>
    <text name="hav:param:k_e" data="tendon elbow_z stiffness"/>
    <text name="hav:param:k_s" data="tendon shoulder_z stiffness"/>
    <text name="hav:param:K_e" data="tendon elbow_rot stiffness"/>
    <text name="hav:param:K_s" data="tendon shoulder_rot stiffness"/>
    <text name="hav:param:K_b" data="tendon pelvis_rot stiffness"/>
  </custom>
</mujoco>
