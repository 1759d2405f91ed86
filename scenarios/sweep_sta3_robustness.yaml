# Robustness map of the tuned 3-STA (sta3_smoothed.yaml): gains x motor lag x disturbance
# amplitude, 4 x 4 x 4 = 64 runs of 30 s each on the compiled callback.
#   aero2-twin sweep scenarios/sweep_sta3_robustness.yaml --out runs/sweep_sta3 --plot
# draws runs/sweep_sta3/rmse_map.png (RMSE over the first two axes, mean over the third).
name: sweep_sta3_robustness
description: tuned 3-STA gains x motor lag x eq. (14) disturbance amplitude
base: sta3_smoothed.yaml
set:
  duration: 30.0
  controller.backend: compiled
grid:
  # k1 of both axes (the tuned value is 1.0)
  controller.pitch.k1,controller.yaw.k1: [0.25, 0.5, 1.0, 2.0]
  # motor time constant tau_m, s (identified 0.15-0.16 s; the default is 0.155 s)
  plant.motor_lag: [0.05, 0.155, 0.3, 0.5]
  # amplitude of the sinusoidal part of eq. (14) on both motors, V (the paper: 0.2)
  disturbances.0.amplitude,disturbances.1.amplitude: [0.2, 1.0, 2.0, 4.0]
trials: 1
