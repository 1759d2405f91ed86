<!-- The four-wing flapping-wing MAV in a flight room: floor, lights, named cameras. -->
<mujoco model="fwmav scene">
  <include file="fwmav.xml"/>

  <statistic center="0 0 1" extent="1.0"/>

  <visual>
    <global offwidth="1280" offheight="960" azimuth="-130" elevation="-20"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6" specular="0 0 0"/>
  </visual>

  <asset>
    <texture type="2d" name="grid" builtin="checker" mark="edge" rgb1="0.3 0.32 0.35" rgb2="0.25 0.27 0.3"
             markrgb="0.6 0.6 0.6" width="300" height="300"/>
    <material name="floor" texture="grid" texuniform="true" texrepeat="4 4" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="top" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="4 4 0.05" material="floor" contype="0" conaffinity="0"/>
    <camera name="chase" mode="trackcom" pos="-0.9 -0.9 1.4" xyaxes="0.707 -0.707 0 0.3 0.3 0.9"/>
    <camera name="side" mode="trackcom" pos="0 -1.2 1.0" xyaxes="1 0 0 0 0 1"/>
    <camera name="room" pos="3 -3 2.5" xyaxes="0.707 0.707 0 -0.33 0.33 0.88"/>
  </worldbody>
</mujoco>
