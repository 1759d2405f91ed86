<!-- The stage of the Aero 2 scenes (scene.xml, scene_rig.xml): floor, lights, named cameras
     and an offscreen buffer large enough for 1920x1080 renders. -->
<mujoco model="aero2 stage">
  <statistic center="0 0 0.3" extent="0.6"/>

  <visual>
    <global offwidth="1920" offheight="1080" azimuth="135" elevation="-20"/>
    <headlight diffuse="0.55 0.55 0.55" ambient="0.35 0.35 0.35" specular="0.1 0.1 0.1"/>
    <quality shadowsize="2048"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.62 0.68 0.75" rgb2="0.2 0.22 0.25" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.62 0.63 0.64"
             rgb2="0.55 0.56 0.57" markrgb="0.75 0.75 0.75" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="4 4" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.6 -0.6 1.6" dir="-0.35 0.35 -1" directional="false" castshadow="false"
           diffuse="0.6 0.6 0.6"/>
    <light name="fill" pos="-0.8 0.5 1.2" dir="0.5 -0.3 -1" directional="true" castshadow="false"
           diffuse="0.25 0.25 0.27"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane" contype="0" conaffinity="0"/>
    <camera name="front" pos="1.1 0 0.55" xyaxes="0 1 0 -0.2 0 1"/>
    <camera name="side" pos="0 -1.1 0.55" xyaxes="1 0 0 0 0.2 1"/>
    <camera name="iso" pos="0.6 -0.6 0.6" xyaxes="0.707 0.707 0 -0.214 0.214 0.952"/>
    <camera name="top" pos="0 0 1.5" xyaxes="1 0 0 0 1 0"/>
  </worldbody>
</mujoco>
