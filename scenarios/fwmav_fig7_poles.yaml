# Fig. 7 of Park, Kim & Suk (2025): the proposed law's phase portraits for the first 5 s
# after take-off with the nominal, fast and very fast observer pole sets.
name: fwmav_fig7_poles
description: take-off and hover with the proposed law; set controller.poles
duration: 6
plant:
  vehicle: fwmav
controller:
  law: pi_observer_smc
  poles: very_fast
waypoints:
  - {t: 0, position: [0, 0, 1.0]}
