# Fellag & Belhocine (ICINCO 2024) as published: Table 1 plant, Table 2 gains,
# square references on both axes, disturbances (14), 60 s. The paper does not give the
# reference amplitudes or periods: +-15 deg pitch (20 s period) and +-30 deg yaw (30 s)
# are read off the ranges of its Figs. 4-5. Each axis is designed on its own as the paper
# does ("assuming decoupled system", Sect. 3.2.1): voltage_map: decoupled inverts only
# the diagonal rotor gains and cancels nothing, so the stiffness, damping and the other
# rotor's cross-coupling are left to P (x5 = P + f) and the coupling acts on the twin
# as it did on the rig.
name: fellag2024_paper
description: Table 2 gains on the Table 1 plant with the default motor lag (paper reproduction)
duration: 60.0
seed: 0
physics: {timestep: 0.001, integrator: Euler}
plant:
  params: fellag2024
  stiffness: gravity
  sensors: {pitch_counts_per_rev: 2880, yaw_counts_per_rev: 4096, noise_std_deg: 0.0}
reference:
  pitch: {type: square, amplitude_deg: 15.0, period: 20.0}
  yaw: {type: square, amplitude_deg: 30.0, period: 30.0}
disturbances:   # eq. (14), applied to the motor voltages (V)
  - {type: sinusoid, axis: pitch, channel: voltage, amplitude: 0.2, omega_rad_s: 1.0, offset: 0.5}
  - {type: sinusoid, axis: yaw, channel: voltage, amplitude: 0.2, omega_rad_s: 1.0, offset: -1.0}
controller:
  type: sta3
  rate: 1000.0
  pitch: {k1: 2.0, k2: 12.0, k3: 1.0}   # Table 2
  yaw: {k1: 2.0, k2: 10.0, k3: 1.0}     # Table 2
  observer_poles: [-20.0, -21.0, -22.0, -23.0]
  voltage_map: decoupled
  sliding_epsilon: [0.03, 0.03]
log: {rate: 100.0}
metrics: {settle_window: 5.0}
