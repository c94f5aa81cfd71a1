<!--
  Electro-pneumatic chipping hammer of the SDS-max class (~6 kg with its chisel), on the
  ISO 28927-10 (Annex C) / ISO 8662-2 steel-ball energy absorber. Parameters and their
  sources or reasoning: params/sds_max.toml (README, "Percussion tools: coupled model").

  Tool axis: world +X, which is z_h of the hand-arm models (along the forearm, towards the
  handle) and the direction of the operator's push. Every part is a child of the world
  with a slide along +X (absolute coordinates, as in the hand-arm models):

    grip (handle) -(handle_mount)- housing -(crank_drive)- piston -(air_cushion)- striker
      -(striker_chisel, one-sided)- chisel -(chisel_anvil, one-sided)- anvil -(absorber)- earth
    housing -(nose_buffer, one-sided)- chisel collar;  housing -(chisel_retainer, one-sided)- chisel
    housing -(striker_travel: the striker's seal, dry friction)- striker
    housing -(chisel_guide: the shank in the tool holder, dry friction)- chisel

  `grip` is the driving point that a hand-arm model's contact tissues attach to
  (hav_sim.assembly.tool_held); the push force reaches it through the preloaded hand-arm.

  Linear elements are ordinary fixed tendons. A one-sided contact is a fixed tendon whose
  length is the gap with a dead band `springlength="-g0 1e9"`: an exact compression-only
  spring once the gap g0 is closed. Its tendon damping is zero (a tendon
  damper would also act while open); the contact's dissipation is set by a coefficient of
  restitution, hav:restitution:TENDON, applied only while closed (hav_sim.tool).
  Dry friction of the striker's seal in the cylinder and of the chisel's shank in the tool
  holder (hav:friction:TENDON: sliding force, slip speed) is added the same way.
  The air cushion (hav:gas:TENDON: piston area, cushion length at p0, p0, polytropic exponent)
  and the motor-driven slider-crank (hav:crank:TENDON: crank radius, rod length,
  drive-train stiffness and damping) are read by hav_sim.tool, which adds their forces at
  every integrator stage; the crank speed comes from the scenario.
  At qpos = 0 every contact just touches, the crank is at 0 (piston rearmost) and the
  cushion holds air at p0.
-->
<mujoco model="chipping_hammer">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <!-- No gravity, as in the hand-arm models: push_n is the whole axial feed force. -->
  <option gravity="0 0 0" timestep="1e-5" integrator="RK4"/>

  <default>
    <default class="tool_slide">
      <joint type="slide" axis="1 0 0"/>
    </default>
    <default class="tool_part">
      <geom contype="0" conaffinity="0" group="1" rgba="0.2 0.35 0.7 1"/>
    </default>
    <default class="tool_steel">
      <geom contype="0" conaffinity="0" group="1" rgba="0.7 0.7 0.72 1"/>
    </default>
    <default class="tool_link">
      <tendon springlength="0" rgba="0.9 0.6 0.2 1"/>
    </default>
    <default class="tool_gap">
      <tendon rgba="0.9 0.2 0.2 1"/>
    </default>
    <default class="tool_accelerometer">
      <site type="box" size="0.005 0.005 0.005" group="2" rgba="0.1 0.8 0.1 1"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0.5 -1 2.5" dir="-0.2 0.4 -1"/>
    <!-- Main handle: the surface the hand grips. Its mass is the body the hand holds: the handle
         alone on a stiff housing, or with the motor housing it is moulded to (the calibrated set:
         the housing's first axial mode then lies in handle_mount). -->
    <body name="grip" pos="0.36 -0.19 1.215">
      <joint name="grip_z" class="tool_slide"/>
      <inertial pos="0 0 0" mass="0.35" diaginertia="2e-4 2e-4 2e-4"/>
      <geom class="tool_part" type="cylinder" size="0.018 0.06" rgba="0.15 0.15 0.15 1"/>
      <site name="handle_accel" class="tool_accelerometer" pos="0 0 0.065"/>
    </body>
    <!-- Housing: motor, gears, crank case, cylinder and nose. -->
    <body name="housing" pos="0.52 -0.19 1.215">
      <joint name="housing_z" class="tool_slide"/>
      <inertial pos="0 0 0" mass="4.9" diaginertia="0.011 0.033 0.033"/>
      <geom class="tool_part" type="box" size="0.14 0.045 0.06"/>
      <geom class="tool_part" type="cylinder" pos="-0.05 0 0.1" size="0.045 0.05"/>
      <geom class="tool_part" type="cylinder" pos="0.2 0 0" zaxis="1 0 0" size="0.03 0.06"/>
      <site name="housing_accel" class="tool_accelerometer" pos="0 0 0.065"/>
    </body>
    <body name="piston" pos="0.50 -0.19 1.215">
      <joint name="piston_z" class="tool_slide"/>
      <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
      <geom class="tool_steel" type="cylinder" zaxis="1 0 0" size="0.017 0.015"/>
    </body>
    <!-- Free striker ("flying mass"). -->
    <body name="striker" pos="0.60 -0.19 1.215">
      <joint name="striker_z" class="tool_slide"/>
      <inertial pos="0 0 0" mass="0.105" diaginertia="1e-5 1e-5 1e-5"/>
      <geom class="tool_steel" type="cylinder" zaxis="1 0 0" size="0.015 0.03"/>
    </body>
    <!-- Chisel (tool bit): shank end at the striker, collar at the nose, tip on the absorber. -->
    <body name="chisel" pos="0.80 -0.19 1.215">
      <joint name="chisel_z" class="tool_slide"/>
      <inertial pos="0 0 0" mass="0.55" diaginertia="1e-5 4e-3 4e-3"/>
      <geom class="tool_steel" type="cylinder" zaxis="1 0 0" size="0.009 0.17"/>
      <site name="chisel_accel" class="tool_accelerometer" pos="0 0 0.012"/>
    </body>
    <!-- Absorber anvil on its column of steel balls (the workpiece). -->
    <body name="anvil" pos="1.00 -0.19 1.215">
      <joint name="anvil_z" class="tool_slide"/>
      <inertial pos="0 0 0" mass="1.0" diaginertia="1e-3 1e-3 1e-3"/>
      <geom class="tool_steel" type="cylinder" zaxis="1 0 0" size="0.04 0.03" rgba="0.45 0.45 0.5 1"/>
      <geom class="tool_steel" type="cylinder" pos="0.2 0 0" zaxis="1 0 0" size="0.06 0.17" rgba="0.45 0.45 0.5 0.4"/>
    </body>
  </worldbody>

  <tendon>
    <!-- Handle on the housing (rigid handle: the mount's own stiffness; the joint of motor housing
         and gear case when the held body includes the motor housing; an isolator: params). -->
    <fixed name="handle_mount" class="tool_link" stiffness="1e7" damping="400">
      <joint joint="grip_z" coef="1"/>
      <joint joint="housing_z" coef="-1"/>
    </fixed>
    <!-- Piston relative to the housing; its force comes from the crank drive (hav:crank). -->
    <fixed name="crank_drive" class="tool_link">
      <joint joint="piston_z" coef="1"/>
      <joint joint="housing_z" coef="-1"/>
    </fixed>
    <!-- Cushion length change, striker - piston; its force comes from the gas law (hav:gas). -->
    <fixed name="air_cushion" class="tool_link">
      <joint joint="striker_z" coef="1"/>
      <joint joint="piston_z" coef="-1"/>
    </fixed>
    <!-- Striker relative to the housing: uncovers the idle port (hav:vent); its seal's friction (hav:friction). -->
    <fixed name="striker_travel" class="tool_link">
      <joint joint="striker_z" coef="1"/>
      <joint joint="housing_z" coef="-1"/>
    </fixed>
    <!-- Impact face: gap chisel - striker, closed at qpos = 0. -->
    <fixed name="striker_chisel" class="tool_gap" stiffness="6e7" springlength="0 1e9">
      <joint joint="chisel_z" coef="1"/>
      <joint joint="striker_z" coef="-1"/>
    </fixed>
    <!-- Chisel tip on the absorber anvil. -->
    <fixed name="chisel_anvil" class="tool_gap" stiffness="5e7" springlength="0 1e9">
      <joint joint="anvil_z" coef="1"/>
      <joint joint="chisel_z" coef="-1"/>
    </fixed>
    <!-- Nose buffer: the elastomer ring through which the housing pushes the chisel collar (the
         feed-force path); soft, so that the push holds it closed through the blow's recoil. -->
    <fixed name="nose_buffer" class="tool_gap" stiffness="3e4" springlength="0 1e9">
      <joint joint="chisel_z" coef="1"/>
      <joint joint="housing_z" coef="-1"/>
    </fixed>
    <!-- Chisel shank relative to the housing: its sliding friction in the tool holder (hav:friction). -->
    <fixed name="chisel_guide" class="tool_link">
      <joint joint="chisel_z" coef="1"/>
      <joint joint="housing_z" coef="-1"/>
    </fixed>
    <!-- Chisel retainer: catches the collar 10 mm ahead of the buffer (no workpiece). -->
    <fixed name="chisel_retainer" class="tool_gap" stiffness="2e6" springlength="-0.01 1e9">
      <joint joint="housing_z" coef="1"/>
      <joint joint="chisel_z" coef="-1"/>
    </fixed>
    <!-- Steel-ball column of the absorber, to the earth. -->
    <fixed name="absorber" class="tool_link" stiffness="2e5" damping="2000">
      <joint joint="anvil_z" coef="1"/>
    </fixed>
  </tendon>

  <custom>
    <numeric name="hav:axis:z" data="1 0 0"/>
    <numeric name="hav:axis:y" data="0 0 -1"/>
    <!-- piston area (m^2), cushion length at qpos = 0 (m), p0 (Pa), polytropic exponent, air charge (m) -->
    <numeric name="hav:gas:air_cushion" data="0.0014 0.073 101325 1.35 0.029"/>
    <!-- crank radius (m), connecting-rod length (m), drive-train stiffness (N/m), damping (N s/m) -->
    <numeric name="hav:crank:crank_drive" data="0.02 0.075 5e6 150"/>
    <!-- idle port 4 mm ahead of the striker's working impact position -->
    <text name="hav:vent:air_cushion" data="striker_travel 0.004"/>
    <!-- coefficients of restitution of the one-sided contacts -->
    <numeric name="hav:restitution:striker_chisel" data="0.2"/>
    <numeric name="hav:restitution:chisel_anvil" data="0.2"/>
    <numeric name="hav:restitution:nose_buffer" data="0.3"/>
    <numeric name="hav:restitution:chisel_retainer" data="0.3"/>
    <!-- dry friction: sliding force (N), slip speed (m/s) below which it fades (regularized stick) -->
    <numeric name="hav:friction:striker_travel" data="0 0.02"/>
    <numeric name="hav:friction:chisel_guide" data="0 0.02"/>
    <!-- rated crank speed range, Hz (1300-2600 blows/min, BOSCH 11313 EVS) -->
    <numeric name="hav:speed_range" data="21.666666666666668 43.333333333333336"/>
    <!-- start: the striker at the rear of its travel, where the breather port closes (cushion at p0) -->
    <numeric name="hav:initial:striker_z" data="-0.044"/>
    <!-- the impact contact and the striker's joint (blow detection); the workpiece contact -->
    <text name="hav:blow" data="striker_chisel striker_z"/>
    <text name="hav:workpiece" data="chisel_anvil"/>
    <text name="hav:output:handle_z" data="handle_accel z"/>
    <text name="hav:output:housing_z" data="housing_accel z"/>
    <text name="hav:output:chisel_z" data="chisel_accel z"/>
    <text name="hav:param:m_housing" data="body housing mass"/>
    <text name="hav:param:m_handle" data="body grip mass"/>
    <text name="hav:param:m_piston" data="body piston mass"/>
    <text name="hav:param:m_striker" data="body striker mass"/>
    <text name="hav:param:m_chisel" data="body chisel mass"/>
    <text name="hav:param:m_anvil" data="body anvil mass"/>
    <text name="hav:param:k_mount" data="tendon handle_mount stiffness"/>
    <text name="hav:param:c_mount" data="tendon handle_mount damping"/>
    <text name="hav:param:k_impact" data="tendon striker_chisel stiffness"/>
    <text name="hav:param:k_tip" data="tendon chisel_anvil stiffness"/>
    <text name="hav:param:k_buffer" data="tendon nose_buffer stiffness"/>
    <text name="hav:param:k_retainer" data="tendon chisel_retainer stiffness"/>
    <text name="hav:param:k_absorber" data="tendon absorber stiffness"/>
    <text name="hav:param:c_absorber" data="tendon absorber damping"/>
    <text name="hav:param:A_piston" data="numeric hav:gas:air_cushion 0 area"/>
    <text name="hav:param:L_cushion" data="numeric hav:gas:air_cushion 1 length"/>
    <text name="hav:param:p_0" data="numeric hav:gas:air_cushion 2 pressure"/>
    <text name="hav:param:n_gas" data="numeric hav:gas:air_cushion 3 dimensionless"/>
    <text name="hav:param:L_charge" data="numeric hav:gas:air_cushion 4 length"/>
    <text name="hav:param:r_crank" data="numeric hav:crank:crank_drive 0 length"/>
    <text name="hav:param:l_rod" data="numeric hav:crank:crank_drive 1 length"/>
    <text name="hav:param:k_drive" data="numeric hav:crank:crank_drive 2 stiffness"/>
    <text name="hav:param:c_drive" data="numeric hav:crank:crank_drive 3 damping"/>
    <text name="hav:param:e_impact" data="numeric hav:restitution:striker_chisel 0 dimensionless"/>
    <text name="hav:param:e_tip" data="numeric hav:restitution:chisel_anvil 0 dimensionless"/>
    <text name="hav:param:e_buffer" data="numeric hav:restitution:nose_buffer 0 dimensionless"/>
    <text name="hav:param:e_retainer" data="numeric hav:restitution:chisel_retainer 0 dimensionless"/>
    <text name="hav:param:F_seal" data="numeric hav:friction:striker_travel 0 force"/>
    <text name="hav:param:F_guide" data="numeric hav:friction:chisel_guide 0 force"/>
  </custom>
</mujoco>
