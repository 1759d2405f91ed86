"""Replay speed of the rig twin on a 35 s record (prints, no verdicts).

    python benchmarks/bench_rig.py [--repeats 5]

The record: the shipped two-step experiment (rig_two_step) run on the rig set with
2048-count encoders, angles only. Printed, best of ``--repeats``, side by side in one run:

* the open-loop simulation of the record (``simulate``), beside the goal of 0.2 s;
* the k-step prediction in 2 s windows (``simulate(..., window_s=2)``);
* a bare ``mujoco.rollout`` of the same steps on the Table-1 model (no rotor callback, no
  friction constraints), for scale: the ratio says what the rig physics costs;
* the whole ``replay()`` with replay.json, replay.png and log.mcap.

The load average is printed: on a shared machine the absolute times move with it, the
ratios much less.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

from twin.analysis.replay_measured import replay, simulate
from twin.analysis.segments import step_controls
from twin.config.scenario import load_scenario
from twin.io.measured import read_measurement
from twin.plant.model import build_model
from twin.plant.params import get_params
from twin.pipeline.run import run_scenario

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    print(f"cores available: {len(os.sched_getaffinity(0))}, load average {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        run_scenario(load_scenario(ROOT / "scenarios" / "rig_two_step.yaml"), tmp / "two")
        two = read_measurement(tmp / "two")
        two = dataclasses.replace(two, channels={k: v for k, v in two.channels.items() if k in ("pitch", "yaw")})
        rig = get_params("quanser_aero_rig")
        model = build_model(rig, rotor="rig", scene=False)
        table1 = build_model(get_params("fellag2024"), scene=False)
        simulate(two, rig, "rig", model=model, window_s=2.0)  # warm-up (numba: rotor callback, speed history)
        ctrl, _ = step_controls(table1, two)
        state = np.zeros(mujoco.mj_stateSize(table1, mujoco.mjtState.mjSTATE_FULLPHYSICS))
        mujoco.mj_getState(table1, mujoco.MjData(table1), state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        open_s, window_s, bare_s = [], [], []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            simulate(two, rig, "rig", model=model)
            open_s.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            simulate(two, rig, "rig", model=model, window_s=2.0)
            window_s.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            rollout.rollout(table1, mujoco.MjData(table1), state, ctrl)
            bare_s.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        replay(two, "quanser_aero_rig", tmp / "replay", window_s=2.0)
        full = time.perf_counter() - t0
        print(f"replay of the {two.duration:.0f} s two-step record ({len(two.t)} samples, 1 ms physics):")
        print(f"  open loop (rig model):            {min(open_s):.3f} s = {min(open_s) / 0.2:.2f} x the 0.2 s goal")
        print(f"  2 s windows from measured states: {min(window_s):.3f} s (windows / open loop = "
              f"{min(window_s) / min(open_s):.2f})")
        print(f"  bare rollout of the Table-1 model: {min(bare_s):.3f} s (rig / bare = {min(open_s) / min(bare_s):.2f})")
        print(f"  whole replay() --window 2 with replay.json, replay.png, log.mcap: {full:.2f} s")


if __name__ == "__main__":
    main()
