# Experiment 1 of docs/calibration.md (calibrate the twin to your rig): a front-motor pulse.
# Open loop, the rig physics of twin/plant/rotor.py; 500 Hz like the real Aero's logs,
# 2048-count encoders of the Aero (1st generation) whose public data motivated the rig set.
# `aero2-twin excite` writes the voltages as CSV to play on the rig.
name: rig_pitch_pulse
description: "front motor 10 V from 2 s to 8 s, then free decay (pitch mostly; yaw through the drag torque)"
duration: 20.0
physics: {timestep: 0.001}
plant:
  params: quanser_aero_rig
  rotor: rig
  sensors: {pitch_counts_per_rev: 2048, yaw_counts_per_rev: 2048}
controller:
  type: open_loop
  rate: 500
  front:
    - {type: pulse, start: 2.0, width_s: 6.0, value_V: 10.0}
log: {rate: 500}
metrics: {settle_window: 0.0}
