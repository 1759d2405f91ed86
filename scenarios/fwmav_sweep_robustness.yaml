# The four-wing MAV's robustness map (Park, Kim & Suk 2025, Section IV.C's +-20 %): the
# proposed law in hover over the control-moment factor x the servo bandwidth, 3 x 4 = 12 runs
# of 10 s each on the compiled flight.
#   aero2-twin sweep scenarios/fwmav_sweep_robustness.yaml --out runs/fwmav_sweep --plot
# draws runs/fwmav_sweep/rmse_map.png (roll and pitch RMSE over the two axes).
name: fwmav_sweep_robustness
description: proposed law in hover, control-moment factor x servo bandwidth
base: fwmav_hover.yaml
set:
  duration: 10.0
  controller.backend: compiled
grid:
  # factor on the pitch-moment slope and r_y (the paper: within +-20 %)
  plant.perturbation.moment: [0.8, 1.0, 1.2]
  # servo bandwidth on delta_e, rad/s (printed 50.54; eq. 39 puts the fast set's boundary at 44.5)
  plant.actuators.servo_omega: [35.0, 44.5, 50.54, 60.0]
trials: 1
