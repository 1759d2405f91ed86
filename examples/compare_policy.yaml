# A learned policy beside the classical laws on the smoothed tracking task (aero2-twin compare).
# First train it: python examples/train_sb3.py --out runs/sb3_track  (writes runs/sb3_track/model.zip;
# the path is taken from the working directory). Every controller runs the same seeded trials.
# The base is scenarios/sta3_smoothed.yaml without its `log` key, so that each controller logs
# at the divisor of its own rate nearest to 100 Hz (the policy runs at 20 Hz).
name: compare_policy
description: PPO policy (examples/train_sb3.py) against the tuned 3-STA and PD on the smoothed squares
trials: 4
base:
  name: compare_policy
  duration: 60.0
  seed: 1000
  physics: {timestep: 0.001, integrator: Euler}
  plant: {params: fellag2024, stiffness: gravity}
  reference:
    pitch: {type: smoothed_square, amplitude_deg: 15.0, period: 20.0, max_rate_deg_s: 20.0, max_accel_deg_s2: 20.0}
    yaw: {type: smoothed_square, amplitude_deg: 30.0, period: 30.0, max_rate_deg_s: 20.0, max_accel_deg_s2: 20.0}
  disturbances:   # eq. (14)
    - {type: sinusoid, axis: pitch, channel: voltage, amplitude: 0.2, omega_rad_s: 1.0, offset: 0.5}
    - {type: sinusoid, axis: yaw, channel: voltage, amplitude: 0.2, omega_rad_s: 1.0, offset: -1.0}
  metrics: {settle_window: 5.0}
controllers:
  learned: {type: policy, policy: runs/sb3_track/model.zip, algorithm: PPO, rate: 20.0}   # its training period
  sta3: {type: sta3, pitch: {k1: 1.0, k2: 0.5, k3: 0.05}, yaw: {k1: 1.0, k2: 0.5, k3: 0.05},
         observer_poles: [-20.0, -21.0, -22.0, -23.0], sliding_epsilon: [0.03, 0.03]}
  pd: {type: pd, pitch: {kp: 2.25, kd: 3.0}, yaw: {kp: 2.25, kd: 3.0}}
