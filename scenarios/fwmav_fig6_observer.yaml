# Fig. 6 of Park, Kim & Suk (2025): the barrier-adaptive SMC without an observer, with a P
# observer and with the PI observer, the notch filter at the flapping frequency on the
# control input, +-20 % on the body-x drag, the aerodynamic centre and the control moment
# (here a corner of that box: +20 %, +20 %, -20 %). Set controller.observer to none, p or pi.
name: fwmav_fig6_observer
description: take-off and hover, SMC with the notch; observer none / p / pi
duration: 10
plant:
  vehicle: fwmav
  perturbation: {drag_x: 1.2, cop: 1.2, moment: 0.8}
controller:
  law: smc_barrier
  observer: none
  eps_deg_s: [2.5, 5.0]
  poles: fast
waypoints:
  - {t: 0, position: [0, 0, 1.0]}
