# Park, Kim & Suk's (2025) flight comparison (Figs. 8-9) as an `aero2-twin compare` study on
# the four-wing MAV: the four laws of its Section V, each flying the same trials (seed + i:
# the same +-20 % draw of body-x drag, aerodynamic centre and control moment, and the same
# dummy-mass swing for every law) with the 10 g dummy mass beneath the vehicle.
# aero2-twin compare scenarios/fwmav_compare.yaml
name: fwmav_compare
description: Park, Kim & Suk's four laws on the MAV, dummy mass, +-20 %, 8 trials
trials: 8
base:
  name: fwmav_compare
  duration: 40
  plant:
    vehicle: fwmav
    dummy_mass: {enabled: true, initial_swing_deg: 10}
    perturbation: {random: true, spread: 0.2}
  controller: {law: pi_observer_smc}   # replaced by each entry of controllers
  waypoints:
    - {t: 0, position: [0, 0, 1.0]}      # take-off and hover
    - {t: 10, position: [1.0, 0, 1.0]}   # forward
    - {t: 18, position: [0, 0, 1.0]}     # backward
    - {t: 26, position: [0, 0.8, 1.0]}   # lateral (left)
    - {t: 33, position: [0, 0, 1.0]}     # lateral (right), back to the hover point
controllers:
  pd: {law: pd}
  smc_barrier: {law: smc_barrier}
  adaptive_sta: {law: adaptive_sta}
  proposed: {law: pi_observer_smc, observer: pi, poles: fast}
