# Park, Kim & Suk's Fig. 6 study on the Aero 2 twin: the same barrier-adaptive SMC (eqs. 42-43,
# eps = 0.05 rad/s) with no observer (measured angles and rates), a P observer and the PI
# observer (+ h), under unmodeled actuator dynamics the controllers do not know: the
# paper's servo (second order, 50.54 rad/s, zeta 0.5), its 0.028 s motor delay and a notch
# at the 12.5 Hz flapping frequency, in front of the Aero 2's own 0.155 s motor lag;
# +-20 % model error; a pitch torque pulse from 2 s to 6 s (the paper: "the external
# disturbance disappeared at 6 s"). The paper's pole sets assume an actuator of ~50 rad/s;
# the Aero 2's motor lag is ~6.5 rad/s, so a fourth line keeps the PI observer below it.
# aero2-twin compare scenarios/self_excitation.yaml
name: self_excitation
description: barrier SMC with no / P / PI observer under unmodeled actuator lag, delay and notch (Park, Kim & Suk Fig. 6)
trials: 8
spectrum: {min_hz: 0.3, max_hz: 50.0}
base:
  name: self_excitation
  duration: 20.0
  seed: 0
  physics: {timestep: 0.001, integrator: Euler}
  plant:
    params: fellag2024
    stiffness: gravity
    sensors: {pitch_counts_per_rev: 2880, yaw_counts_per_rev: 4096, noise_std_deg: 0.0, rate_noise_std_deg_s: 0.5}
    initial: {pitch_deg: 5.0, yaw_deg: 0.0}
    uncertainty: {percent: 20.0}
    actuator:
      delay: 0.028                               # Park, Kim & Suk Section III.D (motor)
      notch: {frequency_hz: 12.5, q: 1.0}        # Park, Kim & Suk: flapping-noise notch at the control input
      second_order: {omega_n: 50.54, zeta: 0.5}  # Park, Kim & Suk Section III.D (servo)
  reference:
    pitch: {type: constant, value_deg: 0.0}
    yaw: {type: constant, value_deg: 0.0}
  disturbances:   # a 4 s pitch torque pulse (~23 % of the 24 V pitch authority)
    - {type: step, axis: pitch, channel: torque, time: 2.0, value: 0.003}
    - {type: step, axis: pitch, channel: torque, time: 6.0, value: -0.003}
  log: {rate: 100.0}
  metrics: {settle_window: 8.0}   # RMSE and spectrum after the pulse: persistent oscillation only
controllers:
  no_observer:
    type: smc_barrier
    observer: none
    pitch: {lam: 1.5, eps: 0.05, m_max: 0.5}
    yaw: {lam: 1.5, eps: 0.05, m_max: 0.5}
    sliding_epsilon: [0.05, 0.05]
  p_observer:
    type: pi_observer_smc
    observer: p
    poles: fast          # the proportional poles of Park, Kim & Suk's fast set: (-15, -16) per axis
    pitch: {lam: 1.5, eps: 0.05, m_max: 0.5}
    yaw: {lam: 1.5, eps: 0.05, m_max: 0.5}
    sliding_epsilon: [0.05, 0.05]
  pi_observer:
    type: pi_observer_smc
    observer: pi
    poles: fast          # Park, Kim & Suk's flight set, per axis (-1, -15, -16)
    pitch: {lam: 1.5, eps: 0.05, m_max: 0.5}
    yaw: {lam: 1.5, eps: 0.05, m_max: 0.5}
    sliding_epsilon: [0.05, 0.05]
  pi_observer_slow:
    type: pi_observer_smc
    observer: pi
    poles: [-1.0, -4.0, -5.0]   # proportional poles below the Aero 2's motor bandwidth (1/0.155 s = 6.5 rad/s)
    pitch: {lam: 1.5, eps: 0.05, m_max: 0.5}
    yaw: {lam: 1.5, eps: 0.05, m_max: 0.5}
    sliding_epsilon: [0.05, 0.05]
