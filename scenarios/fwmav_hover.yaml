# The four-wing flapping-wing MAV (Park, Kim & Suk 2025): take-off to 1 m and hover for 30 s
# with the proposed law (PI observer + barrier-adaptive SMC, the flown "fast" pole set).
name: fwmav_hover
description: take-off from 5 cm to 1 m, then hover
duration: 30
plant:
  vehicle: fwmav
controller:
  law: pi_observer_smc
  poles: fast
waypoints:
  - {t: 0, position: [0, 0, 1.0]}
