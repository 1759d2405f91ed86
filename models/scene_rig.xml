<!-- Scene of the Aero 2 with rig physics: the robot (aero2_rig.xml) on the stage (stage.xml).
     `python -m mujoco.viewer with --mjcf models/scene_rig.xml` shows it; the thrust and drag need the
     twin's act-bias callback (see aero2_rig.xml). -->
<mujoco model="aero2 rig scene">
  <include file="aero2_rig.xml"/>
  <include file="stage.xml"/>
</mujoco>
