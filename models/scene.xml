<!-- Scene of the Aero 2 with Table-1 rotors: the robot (aero2.xml) on the stage (stage.xml). -->
<mujoco model="aero2 scene">
  <include file="aero2.xml"/>
  <include file="stage.xml"/>
</mujoco>
