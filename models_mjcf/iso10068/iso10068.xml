<!--
  ISO 10068:1998 three-DOF z_h mechanical impedance model of the hand-arm system.
  Topology (models_mjcf/README.md): earth -(k1, c1)- m1 -(k2, c2)- m2 -(k3, c3)- m3, with m3 the skin
  at the driving point. Here m3 rides on `grip` (the handle), which makes the model the
  "2-DOF motion-excited" model with the handle driven; with grip_z left free it is the
  "3-DOF force-excited" model, and coupled to the split handle it is the thesis's 5-DOF model.
  The masses are not anatomical segments; they are drawn along the forearm for display only.
  Conventions as in ../bent_arm/bent_arm.xml (+X = z_h, absolute coordinates, fixed tendons).
-->
<mujoco model="iso10068">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option gravity="0 0 0" timestep="1e-5" integrator="RK4"/>

  <default>
    <default class="iso_slide">
      <joint type="slide" axis="1 0 0"/>
    </default>
    <default class="iso_mass">
      <geom type="sphere" contype="0" conaffinity="0" group="1" rgba="0.85 0.72 0.6 1"/>
    </default>
    <default class="iso_spring">
      <tendon springlength="0" rgba="0.2 0.6 0.9 1"/>
    </default>
    <default class="iso_site">
      <site type="sphere" size="0.006" group="2" rgba="1 1 0 1"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0.5 -1 2.5" dir="-0.2 0.4 -1"/>
    <body name="grip" pos="0.36 -0.19 1.215">
      <joint name="grip_z" class="iso_slide"/>
      <geom name="grip_handle_visual" type="cylinder" size="0.02 0.06" contype="0" conaffinity="0"
            group="1" rgba="0.5 0.5 0.55 1"/>
      <body name="skin" pos="-0.021 0 0">
        <inertial pos="0 0 0" mass="0.03" diaginertia="1e-7 1e-7 1e-7"/>
        <geom class="iso_mass" size="0.008" rgba="0.9 0.5 0.5 1"/>
        <site name="hand_contact" class="iso_site"/>
      </body>
    </body>
    <!-- m2: 0.662 kg -->
    <body name="hand" pos="0.30 -0.19 1.215">
      <joint name="hand_z" class="iso_slide"/>
      <inertial pos="0 0 0" mass="0.662" diaginertia="1e-4 1e-4 1e-4"/>
      <geom class="iso_mass" size="0.03"/>
      <site name="hand_mass" class="iso_site"/>
    </body>
    <!-- m1: 2.9 kg, tied to the earth through (k1, c1) -->
    <body name="arm" pos="0.13 -0.19 1.215">
      <joint name="arm_z" class="iso_slide"/>
      <inertial pos="0 0 0" mass="2.9" diaginertia="1e-3 1e-3 1e-3"/>
      <geom class="iso_mass" size="0.05"/>
      <site name="arm_mass" class="iso_site"/>
    </body>
  </worldbody>

  <tendon>
    <!-- (k3, c3): skin, z_2 - z_3 -->
    <fixed name="skin" class="iso_spring" stiffness="5335" damping="227.5">
      <joint joint="hand_z" coef="1"/>
      <joint joint="grip_z" coef="-1"/>
    </fixed>
    <!-- (k2, c2): z_1 - z_2 -->
    <fixed name="hand_arm" class="iso_spring" stiffness="299400" damping="380.6">
      <joint joint="arm_z" coef="1"/>
      <joint joint="hand_z" coef="-1"/>
    </fixed>
    <!-- (k1, c1): z_1 - earth -->
    <fixed name="arm_earth" class="iso_spring" stiffness="2495" damping="30.3">
      <joint joint="arm_z" coef="1"/>
    </fixed>
  </tendon>

  <custom>
    <numeric name="hav:axis:z" data="1 0 0"/>
    <numeric name="hav:axis:y" data="0 0 -1"/>
    <text name="hav:contact:hand" data="hand_contact skin"/>
    <text name="hav:output:hand_z" data="hand_mass z"/>
    <text name="hav:output:arm_z" data="arm_mass z"/>
    <text name="hav:substructure:skin" data="skin"/>
    <text name="hav:substructure:hand" data="hand_arm"/>
    <text name="hav:substructure:arm" data="arm_earth"/>
    <text name="hav:param:m_1" data="body arm mass"/>
    <text name="hav:param:m_2" data="body hand mass"/>
    <text name="hav:param:m_3" data="body skin mass"/>
    <text name="hav:param:c_1" data="tendon arm_earth damping"/>
    <text name="hav:param:c_2" data="tendon hand_arm damping"/>
    <text name="hav:param:c_3" data="tendon skin damping"/>
    <text name="hav:param:k_1" data="tendon arm_earth stiffness"/>
    <text name="hav:param:k_2" data="tendon hand_arm stiffness"/>
    <text name="hav:param:k_3" data="tendon skin stiffness"/>
  </custom>
</mujoco>
