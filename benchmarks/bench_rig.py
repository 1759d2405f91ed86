"""Replay and identification speed of the rig twin, on synthetic data (prints, no verdicts).

    python benchmarks/bench_rig.py [--repeats 5] [--skip-identify]

Synthetic data: the shipped experiments (rig_pitch_pulse, rig_yaw_pulse, rig_two_step)
run on the "true rig" of tests/data/true_rig.yaml with 2048-count encoders and 0.1 deg
noise; the measurement keeps the encoder angles only. Printed:

* replay: the 35 s two-step test replayed open loop on the rig set (the simulation,
  best of ``--repeats``; and the whole ``replay()`` with its JSON, PNG and MCAP), beside the
  goal of 0.2 s, the same with collision detection on (the rig model before it was switched
  off: no geom of the twin can touch), and a bare ``mujoco.rollout`` of the same steps with no rotor callback
  (Table-1 model) for scale;
* identification: the default fit (twin/analysis/identify.py) on the pitch pulse and yaw
  pulse, then on all three, wall time beside the goal of 120 s, and the RMS of the
  held-out two-step replay (the figures of docs/calibration.md and docs/performance.md).
  Set ``OMP_NUM_THREADS``/``taskset`` as you like; the fit uses 2 rollout threads.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

from twin.analysis.identify import identify
from twin.analysis.replay_measured import initial_state, replay, simulate, step_controls
from twin.config.scenario import load_scenario
from twin.io.measured import read_measurement
from twin.plant.model import build_model
from twin.plant.params import get_params
from twin.pipeline.run import run_scenario

ROOT = Path(__file__).resolve().parent.parent
TRUE_RIG = ROOT / "tests" / "data" / "true_rig.yaml"


def synthetic(name: str, out: Path):
    sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml",
                       sets=[f"plant.params={TRUE_RIG}", "plant.sensors.noise_std_deg=0.1"])
    run_scenario(sc, out / name)
    m = read_measurement(out / name)
    return dataclasses.replace(m, channels={k: v for k, v in m.channels.items() if k in ("pitch", "yaw")})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--skip-identify", action="store_true")
    args = ap.parse_args()
    print(f"cores available: {len(os.sched_getaffinity(0))}, load average {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        data = {n: synthetic(n, tmp / "data") for n in ("rig_pitch_pulse", "rig_yaw_pulse", "rig_two_step")}
        two = data["rig_two_step"]
        rig = get_params("quanser_aero_rig")
        model = build_model(rig, rotor="rig", scene=False)
        collide = build_model(rig, rotor="rig", scene=False)  # as before: collision detection on
        collide.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        table1 = build_model(get_params("fellag2024"), scene=False)
        simulate(two, rig, "rig", model=model)  # warm-up (numba cfunc of the rotor callback)
        sim_s, collide_s, bare_s = [], [], []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            simulate(two, rig, "rig", model=model)
            sim_s.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            simulate(two, rig, "rig", model=collide)
            collide_s.append(time.perf_counter() - t0)
            ctrl, _ = step_controls(table1, two)
            t0 = time.perf_counter()
            rollout.rollout(table1, mujoco.MjData(table1), initial_state(table1, two), ctrl)
            bare_s.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        replay(two, "quanser_aero_rig", tmp / "replay")
        full = time.perf_counter() - t0
        print(f"replay of the {two.duration:.0f} s two-step test ({len(two.t)} samples, 1 ms physics):")
        print(f"  simulation (rig model, rotor callback): {min(sim_s):.3f} s  = {min(sim_s) / 0.2:.2f} x the 0.2 s goal")
        print(f"  the same with collision detection on:   {min(collide_s):.3f} s  (the model before; now / before = "
              f"{min(sim_s) / min(collide_s):.2f})")
        print(f"  bare rollout of the Table-1 model:      {min(bare_s):.3f} s  (rig / bare = "
              f"{min(sim_s) / min(bare_s):.2f})")
        print(f"  whole replay() with replay.json, replay.png, log.mcap: {full:.2f} s")
        if args.skip_identify:
            return
        for label, names in (("pitch pulse + yaw pulse", ("rig_pitch_pulse", "rig_yaw_pulse")),
                             ("all three", ("rig_pitch_pulse", "rig_yaw_pulse", "rig_two_step"))):
            t0 = time.perf_counter()
            res = identify([data[n] for n in names], tmp / f"fit_{len(names)}", report=True)
            wall = time.perf_counter() - t0
            held = replay(two, str(tmp / f"fit_{len(names)}" / "params.yaml"), tmp / f"held_{len(names)}",
                          figure=False, log=False).summary
            worst = max(abs(p["fitted"] / p["initial"] / getattr(_truth(), n) * getattr(rig, n) - 1)
                        for n, p in res.summary["parameters"].items())
            print(f"identify on {label}: {wall:.1f} s wall (fit {res.summary['wall_s']:.1f} s, "
                  f"{res.summary['evaluations']} rollouts, {res.summary['starts']} start(s)) = "
                  f"{wall / 120:.2f} x the 120 s goal; worst parameter error {100 * worst:.2f} %")
            print(f"  two-step replay RMS: pitch {held['rmse_rad']['pitch']:.4f} rad, yaw {held['rmse_rad']['yaw']:.4f} rad "
                  f"(fit {held['fit_percent']['pitch']:.1f} %, {held['fit_percent']['yaw']:.1f} %)"
                  + ("  [held out]" if len(names) == 2 else "  [in the fit]"))
        t1 = replay(two, "fellag2024", tmp / "t1", figure=False, log=False).summary
        b = replay(two, "quanser_aero_rig", tmp / "b", figure=False, log=False).summary
        print(f"for scale, two-step replay RMS with Table 1: pitch {t1['rmse_rad']['pitch']:.3f} rad, yaw "
              f"{t1['rmse_rad']['yaw']:.2f} rad; with the untuned rig set: pitch {b['rmse_rad']['pitch']:.3f} rad, "
              f"yaw {b['rmse_rad']['yaw']:.3f} rad; measured ranges {json.dumps(b['range_rad'])}")


def _truth():
    from twin.plant.params import load_params_file

    return load_params_file(TRUE_RIG)[0]


if __name__ == "__main__":
    main()
