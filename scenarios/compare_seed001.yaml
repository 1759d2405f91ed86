# Park, Kim & Suk's controller study on the Aero 2 twin: the four laws of its
# Section V (PD, classical SMC with barrier gain, adaptive super-twisting, the proposed
# PI observer + barrier SMC) plus second-order super-twisting and the 3-STA of Fellag & Belhocine,
# under a freely swinging dummy mass (the paper's 10 g on 120 g scaled to 1.07 kg) and
# +-20 % parameter error, 8 trials each (aero2-twin compare scenarios/compare_seed001.yaml).
# Sliding regions keep the paper's Table II ratio classical : super-twisting : proposed =
# 2 : 4 : 1 on the Aero 2's scale (rad/s of s = e' + 1.5 e): 0.1, 0.2, 0.05.
name: compare_seed001
description: Park, Kim & Suk's four laws + STA + 3-STA, dummy mass, +-20 % model error, 8 trials
trials: 8
spectrum: {min_hz: 1.0, max_hz: 50.0}   # above the manoeuvres (full-rate error, 1 kHz)
base:
  name: compare_seed001
  duration: 40.0
  seed: 0
  physics: {timestep: 0.001, integrator: Euler}
  plant:
    params: fellag2024
    stiffness: gravity
    # One sensor set for every law: the two encoders. Laws without an observer differentiate
    # the encoder angles (50 Hz filtered difference); the observer laws estimate the rates
    # from the same angles. (rate: measured would hand only the former a rate gyro.)
    sensors: {pitch_counts_per_rev: 2880, yaw_counts_per_rev: 4096, noise_std_deg: 0.0,
              rate: differentiated, rate_filter_hz: 50.0}
    dummy_mass: {length: 0.12, attach: [0.0, 0.0, -0.01], damping: 1.0e-4, initial_swing_deg: 10.0,
                 random_azimuth: true}     # mass: 0.010/0.120*1.07 kg by default
    uncertainty: {percent: 20.0, parameters: [Dp, Dy, Ksp, Kpp, Kpy, Kyp, Kyy, Jp, Jy, tau_m]}
  reference:   # attitude manoeuvres, rate- and acceleration-limited (24 V ~ 0.55 rad/s^2 of pitch)
    pitch: {type: smoothed_square, amplitude_deg: 10.0, period: 20.0, max_rate_deg_s: 20.0, max_accel_deg_s2: 20.0}
    yaw: {type: smoothed_square, amplitude_deg: 20.0, period: 20.0, max_rate_deg_s: 20.0, max_accel_deg_s2: 20.0}
  log: {rate: 100.0}
  metrics: {settle_window: 5.0}
controllers:
  pd:
    type: pd
    pitch: {kp: 2.25, kd: 3.0}
    yaw: {kp: 2.25, kd: 3.0}
    sliding_epsilon: [0.1, 0.1]
  smc_barrier:
    type: smc_barrier
    pitch: {lam: 1.5, eps: 0.1, m_bar: 1.0, m0: 0.0, m_scale: 1.0, m_max: 0.5}
    yaw: {lam: 1.5, eps: 0.1, m_bar: 1.0, m0: 0.0, m_scale: 1.0, m_max: 0.5}
    sliding_epsilon: [0.1, 0.1]
  adaptive_sta:
    type: adaptive_sta
    pitch: {lam: 1.5, mu: 0.2, alpha0: 0.4, alpha_min: 0.3, alpha_max: 2.0, omega1: 0.5, gamma1: 2.0,
            eps_b: 0.05, lambda_b: 0.01, eta: 0.1}
    yaw: {lam: 1.5, mu: 0.2, alpha0: 0.4, alpha_min: 0.3, alpha_max: 2.0, omega1: 0.5, gamma1: 2.0,
          eps_b: 0.05, lambda_b: 0.01, eta: 0.1}
    sliding_epsilon: [0.2, 0.2]
  adaptive_sta_narrow:   # the same with a 4x narrower band mu: here the gain does adapt
    type: adaptive_sta
    pitch: {lam: 1.5, mu: 0.05, alpha0: 0.4, alpha_min: 0.3, alpha_max: 2.0, omega1: 0.5, gamma1: 2.0,
            eps_b: 0.05, lambda_b: 0.01, eta: 0.1}
    yaw: {lam: 1.5, mu: 0.05, alpha0: 0.4, alpha_min: 0.3, alpha_max: 2.0, omega1: 0.5, gamma1: 2.0,
          eps_b: 0.05, lambda_b: 0.01, eta: 0.1}
    sliding_epsilon: [0.05, 0.05]
  proposed:
    type: pi_observer_smc
    observer: pi
    poles: fast          # the paper's flight set (-1, -15, -16, -16) -> per axis (-1, -15, -16)
    h_feedback: true
    pitch: {lam: 1.5, eps: 0.05, m_bar: 1.0, m0: 0.0, m_scale: 1.0, m_max: 0.5}
    yaw: {lam: 1.5, eps: 0.05, m_bar: 1.0, m0: 0.0, m_scale: 1.0, m_max: 0.5}
    sliding_epsilon: [0.05, 0.05]
  sta:
    type: sta
    pitch: {lam: 1.5, k1: 0.3, k2: 0.05}
    yaw: {lam: 1.5, k1: 0.3, k2: 0.05}
    sliding_epsilon: [0.2, 0.2]
  sta3:
    type: sta3
    pitch: {k1: 1.0, k2: 0.5, k3: 0.05}   # as scenarios/sta3_tracking.yaml and sta3_smoothed.yaml
    yaw: {k1: 1.0, k2: 0.5, k3: 0.05}
    observer_poles: [-20.0, -21.0, -22.0, -23.0]
    sliding_epsilon: [0.03, 0.03]
