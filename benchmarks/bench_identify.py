"""Identification time and accuracy on synthetic data from a known true rig (prints, no verdicts).

    python benchmarks/bench_identify.py [--starts 1] [--window 5]

The true rig: the rig set with Ksp x1.15, Cy x0.7, Dy x1.4, kT_fwd x1.25, kQ_fwd x0.8. The data:
the shipped experiments (rig_pitch_pulse, rig_yaw_pulse, rig_two_step) run on it with
2048-count encoders and 0.1 deg noise; the pulses keep the axis they excite only (as the
real pulse experiments do), the step test both angles; no rotor speeds. Printed: wall time
of identify on the two pulses (the step test held out) and on all three, beside the goal of
120 s on 2 cores; per parameter identified or not, the fitted / true ratio; the held-out and
in-sample RMS; the cost over the noise floor. The load average is printed: on a shared
machine the wall time moves with it.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
import time
from pathlib import Path

from twin.analysis.identify import identify
from twin.config.scenario import load_scenario
from twin.io.measured import read_measurement
from twin.plant.params import get_params, params_to_yaml
from twin.pipeline.run import run_scenario

ROOT = Path(__file__).resolve().parent.parent
BASE = get_params("quanser_aero_rig")
TRUTH = BASE.replace(Ksp=BASE.Ksp * 1.15, Cy=BASE.Cy * 0.7, Dy=BASE.Dy * 1.4, kT_fwd=BASE.kT_fwd * 1.25,
                     kQ_fwd=BASE.kQ_fwd * 0.8)
KEEP = {"rig_pitch_pulse": ("pitch",), "rig_yaw_pulse": ("yaw",), "rig_two_step": ("pitch", "yaw")}


def synthetic(name: str, out: Path, truth_file: Path):
    sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml",
                       sets=[f"plant.params={truth_file}", "plant.sensors.noise_std_deg=0.1"])
    run_scenario(sc, out / name)
    m = read_measurement(out / name)
    return dataclasses.replace(m, channels={k: v for k, v in m.channels.items() if k in KEEP[name]})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--starts", type=int, default=1)
    ap.add_argument("--window", type=float, default=5.0)
    args = ap.parse_args()
    print(f"cores available: {len(os.sched_getaffinity(0))}, load average {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        truth_file = tmp / "truth.yaml"
        truth_file.write_text(params_to_yaml(TRUTH, rotor="rig", name="truth"))
        data = {n: synthetic(n, tmp / "data", truth_file) for n in KEEP}
        for label, train, held in (("pitch pulse + yaw pulse", ("rig_pitch_pulse", "rig_yaw_pulse"),
                                    ("rig_two_step",)),
                                   ("all three", tuple(KEEP), ())):
            t0 = time.perf_counter()
            res = identify([data[n] for n in train], tmp / f"fit_{len(train)}", validate=[data[n] for n in held],
                           starts=args.starts, window_s=args.window or None)
            wall = time.perf_counter() - t0
            s = res.summary
            print(f"identify on {label}: {wall:.1f} s wall = {wall / 120:.2f} x the 120 s goal "
                  f"({s['evaluations']} rollouts); cost {s['cost_over_noise_floor']:.3g} x the noise floor")
            for n, p in s["parameters"].items():
                if p["reason"] and p["reason"].startswith("not free"):
                    continue
                print(f"  {n:<14} {'identified' if p['identified'] else 'NOT identified':<15} "
                      f"fitted / true {p['fitted'] / getattr(TRUTH, n):.3f}  {p['reason'] or ''}")
            for kind, rows in (("in sample", s["experiments"]), ("held out", s["validation"])):
                for r in rows:
                    cells = ", ".join(f"{ch} {v:.4f}" for ch, v in r["rmse_open_loop_fitted"].items())
                    win = ", ".join(f"{ch} {v:.4f}" for ch, v in r.get("rmse_windowed_fitted", {}).items())
                    print(f"  {kind} {r['name']}: RMS open loop {cells}; windowed {win} (rad)")


if __name__ == "__main__":
    main()
