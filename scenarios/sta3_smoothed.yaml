# scenarios/sta3_tracking.yaml with its square edges rate- and acceleration-limited:
# the reference the rotors can follow, so the error stays small during the edges too. The square edges are rate- and
# acceleration-limited (20 deg/s, 20 deg/s^2): 24 V gives only ~0.55 rad/s^2 of pitch
# acceleration, so a raw square asks for more than the rotors can give.
name: sta3_smoothed
description: tuned 3-STA + Luenberger observer tracking rate-limited squares under eq. (14)
duration: 60.0
seed: 0
physics: {timestep: 0.001, integrator: Euler}
plant:
  params: fellag2024
  stiffness: gravity
  sensors: {pitch_counts_per_rev: 2880, yaw_counts_per_rev: 4096, noise_std_deg: 0.0}
reference:
  pitch: {type: smoothed_square, amplitude_deg: 15.0, period: 20.0, max_rate_deg_s: 20.0, max_accel_deg_s2: 20.0}
  yaw: {type: smoothed_square, amplitude_deg: 30.0, period: 30.0, max_rate_deg_s: 20.0, max_accel_deg_s2: 20.0}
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
