<!--
  Shaker fixture with the split instrumented handle (Adewusi 2009, Ch. 2, Eqs. 2.3-2.9).
  Chain (models_mjcf/README.md): fixture m_b -(k_h, c_h)- handle body m_u -(k_h, c_h)- grip-force cap m_L,
  the same spring on both links. The lower link stands for the support (biodynamic) force
  sensors, the upper for the grip-force sensors.
  The cap is the body a hand holds, so it carries the driving-point names `grip` / `grip_z`:
  coupling a hand-arm model merges the hand's `grip` placeholder into it (hav_sim.assembly).
  Default: the instrumented 40 mm handle, f_n = 1305 Hz, zeta = 0.009, which the corrected
  Eq. 2.7 turns into k_h and c_h (hav_sim.handle); params/ holds the Table 2.3 presets.
  fixture_z is the shaker table's displacement (the driven coordinate).
-->
<mujoco model="shaker_fixture">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option gravity="0 0 0" timestep="1e-5" integrator="RK4"/>

  <default>
    <default class="fixture_slide">
      <joint type="slide" axis="1 0 0"/>
    </default>
    <default class="fixture_part">
      <geom contype="0" conaffinity="0" group="1" rgba="0.55 0.57 0.6 1"/>
    </default>
    <default class="fixture_link">
      <tendon springlength="0" rgba="0.9 0.6 0.2 1"/>
    </default>
    <default class="fixture_accelerometer">
      <site type="box" size="0.005 0.005 0.005" group="2" rgba="0.1 0.8 0.1 1"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0.5 -1 2.5" dir="-0.2 0.4 -1"/>
    <!-- Shaker table and fixture, below and behind the handle. -->
    <body name="fixture" pos="0.36 -0.19 1.13">
      <joint name="fixture_z" class="fixture_slide"/>
      <inertial pos="0 0 0" mass="1.0" diaginertia="1e-3 1e-3 1e-3"/>
      <geom class="fixture_part" type="box" size="0.06 0.06 0.02"/>
      <geom class="fixture_part" type="box" pos="-0.045 0 0.045" size="0.01 0.04 0.025"/>
      <site name="fixture_accel" class="fixture_accelerometer" pos="0.06 0 0"/>
    </body>
    <!-- Handle body on the support force sensors. -->
    <body name="handle_body" pos="0.36 -0.19 1.215">
      <joint name="handle_z" class="fixture_slide"/>
      <inertial pos="0 0 0" mass="0.52" diaginertia="2e-4 2e-4 2e-4"/>
      <geom class="fixture_part" type="box" pos="-0.01 0 0" size="0.01 0.02 0.06"/>
      <site name="handle_accel" class="fixture_accelerometer" pos="-0.02 0 0.065"/>
    </body>
    <!-- Grip-force cap on the grip-force sensors: the surface the hand grips. -->
    <body name="grip" pos="0.36 -0.19 1.215">
      <joint name="grip_z" class="fixture_slide"/>
      <inertial pos="0 0 0" mass="0.20" diaginertia="1e-4 1e-4 1e-4"/>
      <geom class="fixture_part" type="cylinder" size="0.02 0.06" rgba="0.4 0.42 0.46 1"/>
      <site name="cap_accel" class="fixture_accelerometer" pos="0.02 0 0.065"/>
    </body>
  </worldbody>

  <tendon>
    <!-- Support force sensors: z_u - z_b. Its tension is the "total biodynamic" force. -->
    <fixed name="support_link" class="fixture_link" stiffness="52981032.68861139" damping="106.2662564632669">
      <joint joint="handle_z" coef="1"/>
      <joint joint="fixture_z" coef="-1"/>
    </fixed>
    <!-- Grip-force sensors: z_L - z_u. -->
    <fixed name="grip_link" class="fixture_link" stiffness="52981032.68861139" damping="106.2662564632669">
      <joint joint="grip_z" coef="1"/>
      <joint joint="handle_z" coef="-1"/>
    </fixed>
  </tendon>

  <custom>
    <numeric name="hav:axis:z" data="1 0 0"/>
    <numeric name="hav:axis:y" data="0 0 -1"/>
    <text name="hav:output:fixture_z" data="fixture_accel z"/>
    <text name="hav:output:handle_z" data="handle_accel z"/>
    <text name="hav:output:cap_z" data="cap_accel z"/>
    <text name="hav:force:support" data="support_link"/>
    <text name="hav:force:grip" data="grip_link"/>
    <!-- Stepped relative to the shaker table: the force-sensor links are 5e7 N/m stiff. -->
    <text name="hav:moving_frame" data="handle_z grip_z"/>
    <text name="hav:param:m_b" data="body fixture mass"/>
    <text name="hav:param:m_u" data="body handle_body mass"/>
    <text name="hav:param:m_L" data="body grip mass"/>
    <text name="hav:param:k_h" data="tendon support_link stiffness; tendon grip_link stiffness"/>
    <text name="hav:param:c_h" data="tendon support_link damping; tendon grip_link damping"/>
  </custom>
</mujoco>
