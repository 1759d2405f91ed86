<!--
  Quanser Aero 2 two-degree-of-freedom helicopter, Table-1 rotors: the robot only.

  A square base carries a vertical post; on it turns the yoke (hinge `yaw`, +z), which holds
  the arm on a horizontal axle (hinge `pitch`, axis -y: positive pitch lifts the front
  rotor). The arm carries the front rotor at x = +Dt (thrust vertical at pitch 0) and the
  back rotor at x = -Dt (thrust along the pitch axis, i.e. horizontal), each a motor can
  inside a circular guard with a two-blade propeller.

  Physics: the bodies `yaw_body` and `arm` carry explicit inertials; every geom is visual
  (class `visual`: group 2, no contacts, no mass), so the look never changes the dynamics.
  The physical numbers are those of the parameter set `fellag2024` (Table 1 of Fellag &
  Belhocine, ICINCO 2024) as twin/plant/model.py maps them; the builder rewrites them from
  any parameter set, `python -m twin.plant.mjcf_sync` writes them here, and
  tests/test_model.py checks that this file compiles to the builder's model. The rig-physics
  variant (spinning rotor bodies, DC motors) is aero2_rig.xml. models/README.md derives
  each number.

  Geometry (m): chosen by eye to resemble the Aero 2 (not measured) around the 0.1674 m
  thrust arm of Table 1; colours: black and Quanser blue, aluminium axle and motors, a red
  front motor so that front and back are told apart.
-->
<mujoco model="aero2">
  <compiler angle="radian" autolimits="true" meshdir="meshes"/>

  <option timestep="0.001" integrator="Euler"/>

  <default>
    <default class="aero2">
      <joint armature="0" frictionloss="0"/>
      <site group="5" size="0.005"/>
      <!-- Motors: volts in, first-order lag tau_m (s), then thrust along the rotor axis (N/V)
           and reaction torque about it (N m/V): gear = [0 0 K_thrust 0 0 Dt*K_cross]. -->
      <general ctrlrange="-24 24" dyntype="filterexact" gaintype="fixed" gainprm="1" biastype="none"/>
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" density="0" material="black"/>
        <default class="guard">
          <!-- the ring round a propeller (meshes/guard_ring.obj, twin/plant/meshes.py) -->
          <geom type="mesh" mesh="guard_ring" material="guard"/>
        </default>
        <default class="blade">
          <!-- one propeller blade, 6-64 mm from the hub, 0.3 rad of pitch -->
          <geom type="box" size="0.029 0.0075 0.0012" rgba="0.16 0.16 0.18 1"/>
        </default>
        <default class="blur">
          <!-- the disc the eye sees over a fast propeller: transparent at rest; the sinks set
               its alpha from the rotor speed (twin/plant/propellers.py) -->
          <geom type="cylinder" size="0.064 0.0006" rgba="0.55 0.57 0.6 0"/>
        </default>
      </default>
    </default>
  </default>

  <asset>
    <mesh name="guard_ring" file="guard_ring.obj"/>
    <material name="black" rgba="0.07 0.07 0.08 1" specular="0.3" shininess="0.4"/>
    <material name="quanser_blue" rgba="0.0 0.36 0.68 1" specular="0.4" shininess="0.5" emission="0.1"/>
    <material name="aluminium" rgba="0.72 0.73 0.76 1" specular="0.6" shininess="0.7"/>
    <material name="guard" rgba="0.11 0.11 0.12 1" specular="0.3" shininess="0.3"/>
    <material name="front_mark" rgba="0.8 0.12 0.1 1"/>
  </asset>

  <worldbody>
    <body name="base" childclass="aero2">
      <!-- Square base 0.30 m wide with a blue band, the blue light ring round the post, the post. -->
      <geom name="base_box" class="visual" type="box" size="0.15 0.15 0.03" pos="0 0 0.03"/>
      <geom name="base_trim" class="visual" type="box" size="0.152 0.152 0.004" pos="0 0 0.045" material="quanser_blue"/>
      <geom name="light_ring" class="visual" type="cylinder" size="0.05 0.004" pos="0 0 0.062" material="quanser_blue"/>
      <geom name="post" class="visual" type="cylinder" size="0.022 0.125" pos="0 0 0.185"/>

      <body name="yaw_body" pos="0 0 0.36">
        <!-- Yoke: small mass and inertia (MuJoCo rejects massless moving bodies); its z
             inertia is taken off the arm's so that the total about the yaw axis is Jy. -->
        <inertial pos="0 0 0" mass="0.01" diaginertia="1e-06 1e-06 1e-06"/>
        <joint name="yaw" type="hinge" axis="0 0 1" damping="0.0019"/>
        <geom name="collar" class="visual" type="cylinder" size="0.03 0.012" pos="0 0 -0.05" material="aluminium"/>
        <geom name="yoke_bridge" class="visual" type="box" size="0.03 0.058 0.008" pos="0 0 -0.035"/>
        <geom name="yoke_left" class="visual" type="box" size="0.03 0.006 0.045" pos="0 0.052 0"/>
        <geom name="yoke_right" class="visual" type="box" size="0.03 0.006 0.045" pos="0 -0.052 0"/>
        <geom name="yoke_label" class="visual" type="box" size="0.018 0.0015 0.025" pos="0 -0.0585 0" material="quanser_blue"/>

        <body name="arm">
          <!-- Arm, motors and rotors as one rigid body: mass m, centre of mass l below the
               axle (m g l = Ksp), inertias from Jp and Jy (parallel-axis term m l^2). -->
          <inertial pos="0 0 -0.0007049834709956462" mass="1.07"
                    diaginertia="0.005239531791812987 0.023199468208187014 0.023799"/>
          <joint name="pitch" type="hinge" axis="0 -1 0" damping="0.002" stiffness="0"/>
          <geom name="axle" class="visual" type="cylinder" fromto="0 -0.058 0 0 0.058 0" size="0.007" material="aluminium"/>
          <geom name="hub" class="visual" type="box" size="0.035 0.03 0.022"/>
          <geom name="beam" class="visual" type="box" size="0.15 0.011 0.011"/>

          <body name="front_rotor" pos="0.1674 0 0">
            <!-- Front (pitch) rotor: axis vertical at pitch 0. -->
            <geom name="front_motor_can" class="visual" type="cylinder" size="0.017 0.02" material="front_mark"/>
            <geom name="front_mount" class="visual" type="box" size="0.024 0.016 0.012"/>
            <geom name="front_guard" class="guard" pos="0 0 0.03"/>
            <site name="front_rotor"/>
            <body name="front_prop" pos="0 0 0.034">
              <geom name="front_spinner" class="visual" type="cylinder" size="0.008 0.005" material="aluminium"/>
              <geom name="front_blade_a" class="blade" pos="0.035 0 0" euler="0.3 0 0"/>
              <geom name="front_blade_b" class="blade" pos="-0.035 0 0" euler="-0.3 0 0"/>
              <geom name="front_blur" class="blur"/>
            </body>
          </body>

          <body name="back_rotor" pos="-0.1674 0 0" quat="0.70710678 0.70710678 0 0">
            <!-- Back (yaw) rotor: site z axis along the pitch hinge axis (0 -1 0). -->
            <geom name="back_motor_can" class="visual" type="cylinder" size="0.017 0.02" material="aluminium"/>
            <geom name="back_mount" class="visual" type="box" size="0.024 0.012 0.016"/>
            <geom name="back_guard" class="guard" pos="0 0 0.03"/>
            <site name="back_rotor"/>
            <body name="back_prop" pos="0 0 0.034">
              <geom name="back_spinner" class="visual" type="cylinder" size="0.008 0.005" material="aluminium"/>
              <geom name="back_blade_a" class="blade" pos="0.035 0 0" euler="-0.3 0 0"/>
              <geom name="back_blade_b" class="blade" pos="-0.035 0 0" euler="0.3 0 0"/>
              <geom name="back_blur" class="blur"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="front_motor" class="aero2" site="front_rotor" dynprm="0.155" gear="0 0 0.0032 0 0 -0.00053568"/>
    <general name="back_motor" class="aero2" site="back_rotor" dynprm="0.155" gear="0 0 0.0061 0 0 0.00023436"/>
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
