# Fig. 5 of Park, Kim & Suk (2025): the sliding motion of the proposed law with the nominal
# observer poles (-1, -9, -10, -10) against the servo bandwidth. The analysis sweeps
# plant.actuators.servo_omega on hover flights started 2 deg off the trim pitch (no noise,
# no flapping wobble, no notch) and compares the crossing with eq. (39).
name: fwmav_fig5_bandwidth
description: hover with the nominal pole set; the servo bandwidth is swept by the analysis
duration: 6
start: [0, 0, 1.0]
plant:
  vehicle: fwmav
  flapping: false
  actuators: {notch: false}
  estimate: {angle_noise_deg: 0, rate_noise_deg_s: 0, latency_s: 0}
controller:
  law: pi_observer_smc
  poles: nominal
waypoints:
  - {t: 0, position: [0, 0, 1.0]}
