# The paper's task (square references on both axes, disturbances (14), 60 s) with gains
# tuned on the twin so that after every step the sliding variables reach |phi| < 0.03
# rad/s in finite time and stay there, within +-24 V, with the default 0.155 s motor lag.
# k2 sets the size of the jump of phi at a step (k2 |step|^(2/3)), hence the voltage the
# step asks for: 0.5 keeps a 30 deg step inside 24 V (Table 2's gains ask ~10x more).
# scenarios/sta3_smoothed.yaml is the same with rate-limited edges.
name: sta3_tracking
description: tuned 3-STA + Luenberger observer tracking the paper's squares under eq. (14)
duration: 60.0
seed: 0
physics: {timestep: 0.001, integrator: Euler}
plant:
  params: fellag2024
  stiffness: gravity
  sensors: {pitch_counts_per_rev: 2880, yaw_counts_per_rev: 4096, noise_std_deg: 0.0}
reference:
  pitch: {type: square, amplitude_deg: 15.0, period: 20.0}   # as fellag2024_paper.yaml
  yaw: {type: square, amplitude_deg: 30.0, period: 30.0}
disturbances:   # eq. (14), applied to the motor voltages (V)
  - {type: sinusoid, axis: pitch, channel: voltage, amplitude: 0.2, omega_rad_s: 1.0, offset: 0.5}
  - {type: sinusoid, axis: yaw, channel: voltage, amplitude: 0.2, omega_rad_s: 1.0, offset: -1.0}
controller:
  type: sta3
  rate: 1000.0
  pitch: {k1: 1.0, k2: 0.5, k3: 0.05}
  yaw: {k1: 1.0, k2: 0.5, k3: 0.05}
  observer_poles: [-20.0, -21.0, -22.0, -23.0]
  sliding_epsilon: [0.03, 0.03]
log: {rate: 100.0}
metrics: {settle_window: 5.0}
