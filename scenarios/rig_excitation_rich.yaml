# A richer excitation for identification on the rig: chirp, PRBS and multisine per motor,
# within +-18 V (checked at validation). Reverse spin (negative volts) pins the reverse
# thrust and drag coefficients that positive pulses cannot.
name: rig_excitation_rich
description: "front chirp + PRBS, back multisine + PRBS, both signs of voltage"
duration: 60.0
physics: {timestep: 0.001}
plant:
  params: quanser_aero_rig
  rotor: rig
  sensors: {pitch_counts_per_rev: 2048, yaw_counts_per_rev: 2048}
controller:
  type: open_loop
  rate: 500
  front:
    - {type: chirp, amplitude_V: 6.0, offset_V: 8.0, f0_hz: 0.05, f1_hz: 1.0, start: 1.0, duration_s: 25.0}
    - {type: prbs, amplitude_V: 10.0, bit_s: 1.5, start: 30.0, duration_s: 25.0, seed: 1}
  back:
    - {type: multisine, amplitude_V: 12.0, frequencies_hz: [0.05, 0.11, 0.23, 0.47], start: 1.0, duration_s: 25.0}
    - {type: prbs, amplitude_V: 8.0, bit_s: 2.0, start: 30.0, duration_s: 25.0, seed: 2}
log: {rate: 500}
metrics: {settle_window: 0.0}
