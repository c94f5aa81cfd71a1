<!--
  ISO 10068:2012 Annex C "Model 2": the four-mass model of the mean driving-point mechanical
  impedance of the hand-arm system, x_h axis (one parameter set per axis, Table C.1).

  Topology (README.md beside this file):
    earth -(k1, c1)- m1 -(k2, c2)- m2,   m1 -(k3, c3)- m3,   m2 -(k4, c4)- m4,
  m1 the palm-wrist-forearm mass, m2 the fingers, m3 the palm skin and m4 the finger skin.
  m3 and m4 ride on the handle: with grip_x prescribed this is a 2-DOF base-excited model,
  with grip_x free (a handle of zero mass loaded by a force) the standard's 4-DOF model.
  The masses are not anatomical segments; they are drawn along the forearm for display only.

  Conventions as in ../iso10068/iso10068.xml (README, "Model conventions"): +X is z_h, y_h is
  world -Z, so the right-handed basicentric x_h = y_h x z_h is world -Y. Every body is a child
  of the world with one slide along the model's drive axis, x_h (world -Y), declared by
  hav:drive; the handle coordinate is grip_x. Every spring-damper is a fixed tendon.
  Default values are the standard's (params/iso10068_2012_x.toml).
-->
<mujoco model="iso10068_2012_x">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option gravity="0 0 0" timestep="1e-5" integrator="RK4"/>

  <default>
    <default class="m2_slide">
      <joint type="slide" axis="0 -1 0"/>
    </default>
    <default class="m2_mass">
      <geom type="sphere" contype="0" conaffinity="0" group="1" rgba="0.85 0.72 0.6 1"/>
    </default>
    <default class="m2_skin">
      <geom type="sphere" size="0.008" contype="0" conaffinity="0" group="1" rgba="0.9 0.5 0.5 1"/>
    </default>
    <default class="m2_spring">
      <tendon springlength="0" rgba="0.2 0.6 0.9 1"/>
    </default>
    <default class="m2_site">
      <site type="sphere" size="0.006" group="2" rgba="1 1 0 1"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0.5 -1 2.5" dir="-0.2 0.4 -1"/>
    <body name="grip" pos="0.36 -0.19 1.215">
      <joint name="grip_x" class="m2_slide"/>
      <geom name="grip_handle_visual" type="cylinder" size="0.02 0.06" contype="0" conaffinity="0"
            group="1" rgba="0.5 0.5 0.55 1"/>
      <!-- m4: finger skin, on the far side of the handle -->
      <body name="finger_skin" pos="0.021 0 0">
        <inertial pos="0 0 0" mass="0.0100" diaginertia="1e-7 1e-7 1e-7"/>
        <geom class="m2_skin"/>
        <site name="finger_contact" class="m2_site"/>
      </body>
      <!-- m3: palm skin, on the palm side -->
      <body name="palm_skin" pos="-0.021 0 0">
        <inertial pos="0 0 0" mass="0.0163" diaginertia="1e-7 1e-7 1e-7"/>
        <geom class="m2_skin"/>
        <site name="palm_contact" class="m2_site"/>
      </body>
    </body>
    <!-- m2: the fingers -->
    <body name="fingers" pos="0.40 -0.19 1.215">
      <joint name="fingers_x" class="m2_slide"/>
      <inertial pos="0 0 0" mass="0.0736" diaginertia="1e-5 1e-5 1e-5"/>
      <geom class="m2_mass" size="0.015"/>
      <site name="fingers_mass" class="m2_site"/>
    </body>
    <!-- m1: palm, wrist and forearm, tied to the earth through (k1, c1) -->
    <body name="arm" pos="0.20 -0.19 1.215">
      <joint name="arm_x" class="m2_slide"/>
      <inertial pos="0 0 0" mass="0.4129" diaginertia="1e-3 1e-3 1e-3"/>
      <geom class="m2_mass" size="0.04"/>
      <site name="arm_mass" class="m2_site"/>
    </body>
  </worldbody>

  <tendon>
    <!-- (k4, c4): finger skin, x_2 - x_handle -->
    <fixed name="finger_pad" class="m2_spring" stiffness="8000" damping="79.9">
      <joint joint="fingers_x" coef="1"/>
      <joint joint="grip_x" coef="-1"/>
    </fixed>
    <!-- (k3, c3): palm skin, x_1 - x_handle -->
    <fixed name="palm_pad" class="m2_spring" stiffness="4000" damping="144.6">
      <joint joint="arm_x" coef="1"/>
      <joint joint="grip_x" coef="-1"/>
    </fixed>
    <!-- (k2, c2): fingers on the palm-wrist-forearm mass, x_1 - x_2 -->
    <fixed name="finger_link" class="m2_spring" stiffness="200" damping="100">
      <joint joint="arm_x" coef="1"/>
      <joint joint="fingers_x" coef="-1"/>
    </fixed>
    <!-- (k1, c1): x_1 - earth -->
    <fixed name="arm_earth" class="m2_spring" stiffness="400" damping="20.0">
      <joint joint="arm_x" coef="1"/>
    </fixed>
  </tendon>

  <custom>
    <!-- Measurement axes in world coordinates; the handle moves along hav:drive. -->
    <numeric name="hav:axis:x" data="0 -1 0"/>
    <numeric name="hav:axis:y" data="0 0 -1"/>
    <numeric name="hav:axis:z" data="1 0 0"/>
    <text name="hav:drive" data="x"/>
    <!-- Driving points: the contact site, then the tendons that load the handle through it. -->
    <text name="hav:contact:fingers" data="finger_contact finger_pad"/>
    <text name="hav:contact:palm" data="palm_contact palm_pad"/>
    <!-- Transmissibility outputs: site and axis. -->
    <text name="hav:output:fingers_x" data="fingers_mass x"/>
    <text name="hav:output:arm_x" data="arm_mass x"/>
    <!-- Dampers of each substructure, for vibration power absorption. -->
    <text name="hav:substructure:fingers" data="finger_pad"/>
    <text name="hav:substructure:palm" data="palm_pad"/>
    <text name="hav:substructure:finger_link" data="finger_link"/>
    <text name="hav:substructure:arm" data="arm_earth"/>
    <!-- Table C.1 symbol -> model element. -->
    <text name="hav:param:m_1" data="body arm mass"/>
    <text name="hav:param:m_2" data="body fingers mass"/>
    <text name="hav:param:m_3" data="body palm_skin mass"/>
    <text name="hav:param:m_4" data="body finger_skin mass"/>
    <text name="hav:param:k_1" data="tendon arm_earth stiffness"/>
    <text name="hav:param:k_2" data="tendon finger_link stiffness"/>
    <text name="hav:param:k_3" data="tendon palm_pad stiffness"/>
    <text name="hav:param:k_4" data="tendon finger_pad stiffness"/>
    <text name="hav:param:c_1" data="tendon arm_earth damping"/>
    <text name="hav:param:c_2" data="tendon finger_link damping"/>
    <text name="hav:param:c_3" data="tendon palm_pad damping"/>
    <text name="hav:param:c_4" data="tendon finger_pad damping"/>
  </custom>
</mujoco>
