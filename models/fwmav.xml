<!--
  Four-wing flapping-wing micro aerial vehicle of Park, Kim & Suk (2025): the robot only.

  One free body (`fwmav`, 120 g, 45 cm span) whose frame sits at its centre of mass:
  x forward, y left, z up (the paper's body axes are x forward, y right, z down). The
  four wings are visual geometry: a front and a rear wing on each side, hinged at the
  top of the fuselage; twin/plant/fwmav/model.py turns them about the body z axis at the
  flapping phase (clap and fling) for the viewer and the renderer. The cycle-averaged
  aerodynamics (eqs. 4-16) act as forces at the centre of mass, applied every physics
  step by twin/plant/fwmav/physics.py; the actuators below carry the commanded wing
  kinematics (their gain is zero: they only hold the inputs the aerodynamics read).
  Every number is overwritten by twin/plant/fwmav/model.py from FwmavParams
  (twin/plant/fwmav/params.py); the values here are the nominal set, so that the file
  loads on its own (a test compares them).
-->
<mujoco model="fwmav">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" integrator="Euler"/>

  <default>
    <default class="fwmav">
      <site group="5" size="0.004"/>
      <general gainprm="0" biasprm="0 0 0"/>
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0" material="body"/>
      </default>
      <default class="wing">
        <geom type="box" size="0.1 0.04 0.0005" group="2" contype="0" conaffinity="0" density="0"
              material="membrane"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="body" rgba="0.2 0.2 0.22 1"/>
    <material name="membrane" rgba="0.85 0.9 1.0 0.55"/>
    <material name="front_mark" rgba="0.85 0.1 0.1 1"/>
  </asset>

  <worldbody>
    <body name="fwmav" pos="0 0 1" childclass="fwmav">
      <freejoint name="root"/>
      <!-- mass printed (120 g); inertias estimated (params.py PROVENANCE) -->
      <inertial pos="0 0 0" mass="0.12" diaginertia="8e-4 6e-4 3e-4"/>
      <geom name="fuselage" class="visual" type="capsule" fromto="0 0 -0.12 0 0 0.09" size="0.008"/>
      <geom name="nose" class="visual" type="sphere" pos="0.012 0 0" size="0.006" material="front_mark"/>
      <geom name="spar_left" class="visual" type="capsule" fromto="0 0 0.07 0 0.025 0.07" size="0.002"/>
      <geom name="spar_right" class="visual" type="capsule" fromto="0 0 0.07 0 -0.025 0.07" size="0.002"/>
      <!-- wings: span along y from the root (y = +-0.025) to the tip (+-0.225: 45 cm span),
           chord along z from the leading edge (z = 0.07) down; the wing's centre at the CoP height l1 -->
      <geom name="wing_front_left" class="wing" pos="0 0.125 0.03" xyaxes="0 1 0 0 0 1"/>
      <geom name="wing_rear_left" class="wing" pos="0 0.125 0.03" xyaxes="0 1 0 0 0 1"/>
      <geom name="wing_front_right" class="wing" pos="0 -0.125 0.03" xyaxes="0 1 0 0 0 1"/>
      <geom name="wing_rear_right" class="wing" pos="0 -0.125 0.03" xyaxes="0 1 0 0 0 1"/>
      <!-- centre of pressure (drag, eqs. 10-13) l1 above the CoM, and the four wing-pair
           thrust points at (+-r0, +-r_y, l1) (eqs. 6, 16) -->
      <site name="cop" pos="0 0 0.03"/>
      <site name="thrust_front_left" pos="0.04 0.09 0.03"/>
      <site name="thrust_rear_left" pos="-0.04 0.09 0.03"/>
      <site name="thrust_front_right" pos="0.04 -0.09 0.03"/>
      <site name="thrust_rear_right" pos="-0.04 -0.09 0.03"/>
      <site name="imu" pos="0 0 0"/>
      <site name="tail" pos="0 0 -0.12"/>
    </body>
  </worldbody>

  <actuator>
    <general class="fwmav" name="flap_frequency" site="cop" ctrlrange="0 20"/>
    <general class="fwmav" name="wing_root_deflection" site="cop" ctrlrange="-1 1"/>
    <general class="fwmav" name="differential_frequency" site="cop" ctrlrange="-1 1"/>
    <general class="fwmav" name="yaw_command" site="cop" ctrlrange="-1 1"/>
  </actuator>

  <sensor>
    <gyro name="body_rate" site="imu"/>
    <accelerometer name="body_accel" site="imu"/>
    <framequat name="body_quat" objtype="site" objname="imu"/>
  </sensor>

  <keyframe>
    <key name="hover" qpos="0 0 1 1 0 0 0"/>
  </keyframe>
</mujoco>
