# Experiment 2 of docs/calibration.md (calibrate the twin to your rig): a back-motor pulse.
name: rig_yaw_pulse
description: "back motor 10 V from 2 s to 8 s, then free decay (yaw mostly; pitch through the drag torque)"
duration: 20.0
physics: {timestep: 0.001}
plant:
  params: quanser_aero_rig
  rotor: rig
  sensors: {pitch_counts_per_rev: 2048, yaw_counts_per_rev: 2048}
controller:
  type: open_loop
  rate: 500
  back:
    - {type: pulse, start: 2.0, width_s: 6.0, value_V: 10.0}
log: {rate: 500}
metrics: {settle_window: 0.0}
