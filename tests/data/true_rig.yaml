# A synthetic "true rig": quanser_aero_rig with the default fit set moved by
# +-10-30 % (Ksp x1.15, Dp x0.8, Cp x1.3, Dy x1.2, Cy x0.75, kT_fwd x1.1, kQ_fwd x0.9, Jr x1.2).
# Used by tests/test_identify.py and benchmarks/bench_identify.py to make synthetic data.
name: true_rig_synthetic
rotor: rig
source: quanser_aero_rig x the factors above
params:
  Jp: 0.0232
  Jy: 0.0238
  Dp: 0.0016
  Dy: 0.0144
  Ksp: 0.046
  Kpp: 0.0032
  Kpy: 0.0014
  Kyp: -0.0032
  Kyy: 0.0061
  Dt: 0.1674
  mass: 1.07
  tau_m: 0.154
  v_max: 24.0
  Cp: 0.0019500000000000001
  Cy: 0.003
  pitch_limit: 0.0
  J_roll: 0.0
  Jr: 4.608e-05
  rotor_mass: 0.01
  Km: 0.0356
  Rm: 8.4
  Dr: 0.0
  Cr: 0.00635
  kT_fwd: 3.2560000000000003e-06
  kT_rev: 2.96e-06
  kQ_fwd: 2.475e-07
  kQ_rev: 2.75e-07
