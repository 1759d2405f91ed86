"""Microseconds per physics step: bare mj_step vs the Python callback vs the compiled callback.

All three on the same Aero 2 model (the scenario's, 1 ms Euler steps, motor lag), in one
process, best of ``--repeat``; printed side by side as ratios to bare MuJoCo. Also
prints how long the compiled kernel took to compile or to load from its disk cache.

    python benchmarks/bench_compiled.py [--scenario scenarios/sta3_tracking.yaml] [--duration 20]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mujoco

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from twin.sim.compiled import CompiledSimulation, compile_info  # noqa: E402
from twin.sim.runtime import Simulation  # noqa: E402
from twin.config.scenario import load_scenario  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "sta3_tracking.yaml"))
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds per measurement")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    t0 = time.perf_counter()
    info = compile_info()
    print(f"compiled callback ready in {time.perf_counter() - t0:.2f} s: kernel {info['kernel_s']:.2f} s "
          f"({'loaded from the disk cache' if info['kernel_from_cache'] else 'compiled, now cached'} in "
          f"{info['cache_dir']}), cfunc wrapper {info['wrapper_s']:.2f} s")
    sets = [f"duration={args.duration}"]
    py_sc = load_scenario(args.scenario, sets=sets + ["controller.backend=python"])
    cc_sc = load_scenario(args.scenario, sets=sets + ["controller.backend=compiled"])
    steps = py_sc.n_ticks * py_sc.steps_per_tick

    py = Simulation(py_sc)
    cc = CompiledSimulation(cc_sc)
    m, d = cc.model, mujoco.MjData(cc.model)  # same model (nuserdata included), no callback

    def bare() -> float:
        mujoco.mj_resetData(m, d)
        t = time.perf_counter()
        mujoco.mj_step(m, d, nstep=steps)
        return time.perf_counter() - t

    best = {"bare": [], "python": [], "compiled": []}
    cc.run()  # warm-up (first touch of the recording, first call of the cfunc)
    for _ in range(args.repeat):
        best["bare"].append(bare())
        r = py.run()
        assert r.status == "ok", r.error
        best["python"].append(r.wall_s)
        r = cc.run()
        assert r.status == "ok", r.error
        best["compiled"].append(r.wall_s)
    us = {k: min(v) / steps * 1e6 for k, v in best.items()}
    print(f"\n{py_sc.name}: {steps} steps of {py_sc.physics.timestep * 1e3:g} ms ({py_sc.physics.integrator}), "
          f"controller at {py_sc.controller.rate:g} Hz, best of {args.repeat}")
    print(f"{'':<22}{'us/step':>10}{'x bare':>9}{'x real time':>13}")
    for k, label in (("bare", "bare mj_step"), ("python", "Python callback"), ("compiled", "compiled callback")):
        rt = py_sc.physics.timestep * 1e6 / us[k]
        print(f"{label:<22}{us[k]:>10.2f}{us[k] / us['bare']:>9.2f}{rt:>13.0f}")
    print(f"\nPython / compiled: {us['python'] / us['compiled']:.2f}x")


if __name__ == "__main__":
    main()
