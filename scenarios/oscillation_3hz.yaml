# Where the Aero 2 twin shows Park, Kim & Suk's 3-4 Hz self-excitation (docs/park-kim-suk-study.md,
# "The 3-4 Hz oscillation on the Aero 2"): classical SMC fed with the measured rates (no noise) behind
# a motor 3x faster than the Aero 2's (tau_m 0.05 s instead of 0.155 s) and Park, Kim & Suk's
# 0.028 s motor delay. With a narrow band (eps 0.001 rad/s, a relay in practice) the
# command swings from maximum to maximum at ~3.5 Hz, as Park, Kim & Suk report; the angle moves
# by only ~0.05 deg, under one encoder count, because 24 V give the Aero 2 0.55 rad/s^2.
# The study's band (eps 0.1) and the STA do not oscillate visibly.
# aero2-twin compare scenarios/oscillation_3hz.yaml
name: oscillation_3hz
description: classical SMC / STA behind a 0.05 s motor and a 0.028 s delay (Park, Kim & Suk's 3-4 Hz oscillation)
trials: 1
spectrum: {min_hz: 0.5, max_hz: 50.0}
base:
  name: oscillation_3hz
  duration: 30.0
  seed: 0
  physics: {timestep: 0.001, integrator: Euler}
  plant:
    params: fellag2024
    motor_lag: 0.05
    sensors: {pitch_counts_per_rev: 2880, yaw_counts_per_rev: 4096, noise_std_deg: 0.0, rate: measured,
              rate_noise_std_deg_s: 0.0}
    initial: {pitch_deg: 1.0}
    actuator: {delay: 0.028}
  reference:
    pitch: {type: constant, value_deg: 0.0}
    yaw: {type: constant, value_deg: 0.0}
  log: {rate: 100.0}
  metrics: {settle_window: 15.0}
controllers:
  smc_narrow_band:
    type: smc_barrier
    observer: none
    pitch: {lam: 1.5, eps: 0.001, m_max: 0.5}
    yaw: {lam: 1.5, eps: 0.001, m_max: 0.5}
    sliding_epsilon: [0.001, 0.001]
  smc_study_band:
    type: smc_barrier
    observer: none
    pitch: {lam: 1.5, eps: 0.1, m_max: 0.5}
    yaw: {lam: 1.5, eps: 0.1, m_max: 0.5}
    sliding_epsilon: [0.1, 0.1]
  sta:
    type: sta
    observer: none
    pitch: {lam: 1.5, k1: 0.3, k2: 0.05}
    yaw: {lam: 1.5, k1: 0.3, k2: 0.05}
    sliding_epsilon: [0.2, 0.2]
