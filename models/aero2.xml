<!--
  Quanser Aero 2 two-degree-of-freedom helicopter: the robot only.

  A fixed base carries a vertical yaw hinge (`yaw`); the yaw body carries a horizontal
  pitch hinge (`pitch`, positive = nose/front rotor up); the pitch body is the arm with a
  front rotor at +Dt (thrust vertical at pitch 0) and a back rotor at -Dt (thrust along
  the pitch axis, i.e. horizontal). Every number below is a placeholder overwritten by
  twin/model.py from a parameter set in twin/params.py (Table 1 of Fellag & Belhocine
  2024 by default); the values written here are those of `fellag2024` so that the file
  loads on its own. See models/README.md for the mapping.
-->
<mujoco model="aero2">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="Euler"/>

  <size nuserdata="0"/>

  <default>
    <default class="aero2">
      <joint armature="0" frictionloss="0"/>
      <site group="5" size="0.005"/>
      <default class="visual">
        <geom type="capsule" group="2" contype="0" conaffinity="0" density="0" material="metal"/>
      </default>
      <default class="guard">
        <geom type="cylinder" group="2" contype="0" conaffinity="0" density="0" material="guard"
              size="0.1 0.02"/>
      </default>
      <default class="prop">
        <geom type="box" group="2" contype="0" conaffinity="0" density="0" material="prop"
              size="0.09 0.012 0.002"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="metal" rgba="0.25 0.25 0.28 1"/>
    <material name="base" rgba="0.1 0.1 0.1 1"/>
    <material name="guard" rgba="0.05 0.25 0.7 0.55"/>
    <material name="prop" rgba="0.9 0.9 0.9 1"/>
    <material name="front_mark" rgba="0.85 0.1 0.1 1"/>
  </asset>

  <worldbody>
    <body name="base" childclass="aero2" pos="0 0 0">
      <!-- Base and vertical shaft (visual only; the base is fixed to the world). -->
      <geom name="base_plate" class="visual" type="box" size="0.16 0.16 0.02" pos="0 0 0.02" material="base"/>
      <geom name="shaft" class="visual" type="cylinder" size="0.02 0.16" pos="0 0 0.2"/>

      <body name="yaw_body" pos="0 0 0.36">
        <!-- Yaw body: small mass and inertia (MuJoCo rejects massless moving bodies).
             Its z inertia is subtracted from the arm's so that the total about the yaw
             axis equals Jy exactly (twin/model.py). -->
        <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
        <joint name="yaw" type="hinge" axis="0 0 1" damping="0.0019"/>
        <geom name="yoke" class="visual" type="box" size="0.03 0.05 0.03" pos="0 0 0"/>

        <body name="arm" pos="0 0 0">
          <!-- Arm, rotors and motors as one rigid body. Inertia set from Jp, Jy, the
               body mass and the centre-of-mass offset (twin/model.py). -->
          <inertial pos="0 0 -0.000705" mass="1.07" diaginertia="0.004 0.0232 0.0238"/>
          <joint name="pitch" type="hinge" axis="0 -1 0" damping="0.0020" stiffness="0"/>
          <geom name="arm_tube" class="visual" fromto="-0.1674 0 0 0.1674 0 0" size="0.012"/>
          <geom name="hub" class="visual" type="sphere" size="0.03"/>

          <body name="front_rotor" pos="0.1674 0 0">
            <!-- Front (pitch) rotor: axis vertical at pitch 0. -->
            <geom name="front_motor_can" class="visual" type="cylinder" size="0.02 0.03" material="front_mark"/>
            <geom name="front_guard" class="guard" pos="0 0 0.035"/>
            <geom name="front_prop" class="prop" pos="0 0 0.05"/>
            <site name="front_rotor" pos="0 0 0"/>
          </body>

          <body name="back_rotor" pos="-0.1674 0 0" quat="0.70710678 0.70710678 0 0">
            <!-- Back (yaw) rotor: site z axis along the pitch hinge axis (0 -1 0). -->
            <geom name="back_motor_can" class="visual" type="cylinder" size="0.02 0.03"/>
            <geom name="back_guard" class="guard" pos="0 0 0.035"/>
            <geom name="back_prop" class="prop" pos="0 0 0.05"/>
            <site name="back_rotor" pos="0 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Volts in, first-order lag (time constant tau_m, s), then thrust along the rotor
         axis (N/V) and reaction torque about it (N m/V): gear = [0 0 K_thrust 0 0 Dt*K_cross]. -->
    <general name="front_motor" site="front_rotor" ctrlrange="-24 24"
             dyntype="filterexact" dynprm="0.155" gaintype="fixed" gainprm="1" biastype="none"
             gear="0 0 0.0032 0 0 -0.00053568"/>
    <general name="back_motor" site="back_rotor" ctrlrange="-24 24"
             dyntype="filterexact" dynprm="0.155" gaintype="fixed" gainprm="1" biastype="none"
             gear="0 0 0.0061 0 0 0.00023436"/>
  </actuator>

  <sensor>
    <jointpos name="pitch_angle" joint="pitch"/>
    <jointpos name="yaw_angle" joint="yaw"/>
    <jointvel name="pitch_rate" joint="pitch"/>
    <jointvel name="yaw_rate" joint="yaw"/>
  </sensor>

  <keyframe>
    <key name="level" qpos="0 0" qvel="0 0" ctrl="0 0"/>
  </keyframe>
</mujoco>
