# A learned policy beside the classical laws on the smoothed tracking task (aero2-twin compare).
# First train it: python examples/train_sb3.py --out runs/sb3_track  (writes runs/sb3_track/model.zip;
# the path is taken from the working directory). Every controller runs the same seeded trials.
name: compare_policy
description: PPO policy (examples/train_sb3.py) against the tuned 3-STA and PD on sta3_smoothed
base: ../scenarios/sta3_smoothed.yaml
trials: 4
controllers:
  learned: {type: policy, policy: runs/sb3_track/model.zip, algorithm: PPO, rate: 100.0}
  sta3: {type: sta3, pitch: {k1: 1.0, k2: 0.5, k3: 0.05}, yaw: {k1: 1.0, k2: 0.5, k3: 0.05},
         observer_poles: [-20.0, -21.0, -22.0, -23.0], sliding_epsilon: [0.03, 0.03]}
  pd: {type: pd, pitch: {kp: 2.25, kd: 3.0}, yaw: {kp: 2.25, kd: 3.0}}
