# Experiment 3 of docs/calibration.md (calibrate the twin to your rig): the two-motor step test of
# the public Aero data (10 V front from 5 to 15 s, 10 V back from 15 to 25 s, 35 s).
name: rig_two_step
description: "10 V front 5-15 s, 10 V back 15-25 s; both axes, both couplings"
duration: 35.0
physics: {timestep: 0.001}
plant:
  params: quanser_aero_rig
  rotor: rig
  sensors: {pitch_counts_per_rev: 2048, yaw_counts_per_rev: 2048}
controller:
  type: open_loop
  rate: 500
  front:
    - {type: pulse, start: 5.0, width_s: 10.0, value_V: 10.0}
  back:
    - {type: pulse, start: 15.0, width_s: 10.0, value_V: 10.0}
log: {rate: 500}
metrics: {settle_window: 0.0}
