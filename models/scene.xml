<!-- Scene for the Aero 2: includes the robot and adds floor, lights, named cameras and an
     offscreen buffer large enough for 1280x720 renders. -->
<mujoco model="aero2 scene">
  <include file="aero2.xml"/>

  <statistic center="0 0 0.3" extent="0.6"/>

  <visual>
    <global offwidth="1920" offheight="1080" azimuth="135" elevation="-20"/>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <quality shadowsize="2048"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.5 -0.5 1.5" dir="-0.3 0.3 -1" directional="false" castshadow="false"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane" contype="0" conaffinity="0"/>
    <camera name="front" pos="1.1 0 0.55" xyaxes="0 1 0 -0.2 0 1"/>
    <camera name="side" pos="0 -1.1 0.55" xyaxes="1 0 0 0 0.2 1"/>
    <camera name="iso" pos="0.6 -0.6 0.6" xyaxes="0.707 0.707 0 -0.214 0.214 0.952"/>
    <camera name="top" pos="0 0 1.5" xyaxes="1 0 0 0 1 0"/>
  </worldbody>
</mujoco>
