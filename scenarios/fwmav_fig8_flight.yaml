# Figs. 8-9 of Park, Kim & Suk (2025): the flight of the comparison with the 10 g dummy mass
# beneath the vehicle: take-off, hover, forward and backward flight, lateral flight, eight
# trials, each with its own +-20 % draw of the body-x drag, the aerodynamic centre and the
# control moment. The analysis flies the four laws (set controller.law).
name: fwmav_fig8_flight
description: take-off, hover, forward/backward, lateral with the dummy mass; 8 trials
duration: 40
trials: 8
plant:
  vehicle: fwmav
  dummy_mass: {enabled: true, initial_swing_deg: 10}
  perturbation: {random: true, spread: 0.2}
controller:
  law: pi_observer_smc
  poles: fast
waypoints:
  - {t: 0, position: [0, 0, 1.0]}      # take-off and hover
  - {t: 10, position: [1.0, 0, 1.0]}   # forward
  - {t: 18, position: [0, 0, 1.0]}     # backward
  - {t: 26, position: [0, 0.8, 1.0]}   # lateral (left)
  - {t: 33, position: [0, 0, 1.0]}     # lateral (right), back to the hover point
