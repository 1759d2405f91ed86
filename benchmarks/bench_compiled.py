"""Microseconds per physics step of every law: bare mj_step vs the compiled callback vs the Python backend.

For each built-in law (the scenario's plant, references and disturbances with that
law's default settings; sta3 with the scenario's own gains), in one process, rounds
interleaved, best of ``--repeat``: bare ``mj_step`` of the same model (no callback),
the compiled C callback (``controller.backend: compiled``) and the Python backend (the
same jitted tick called from a Python callback). Printed side by side as ratios to
bare MuJoCo, with the goals (compiled <= 1.15x, Python 3-STA <= 3x). Also prints how
long the kernel took to compile or to load from its disk cache.

    python benchmarks/bench_compiled.py [--scenario scenarios/sta3_tracking.yaml] [--duration 20] [--repeat 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mujoco

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from twin.config.scenario import load_yaml, parse_scenario  # noqa: E402
from twin.sim.capabilities import COMPILED_LAWS  # noqa: E402
from twin.sim.compiled import CompiledSimulation, compile_info  # noqa: E402
from twin.sim.runtime import Simulation  # noqa: E402


def scenario_for(raw: dict, law: str, backend: str, duration: float):
    ctrl = dict(raw["controller"]) if law == raw["controller"]["type"] else {"type": law}
    return parse_scenario({**raw, "duration": duration, "controller": {**ctrl, "backend": backend}})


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
          f"{info['cache_dir']}), C wrapper {info['wrapper_s']:.2f} s")
    raw = load_yaml(args.scenario)
    rows = []
    for law in COMPILED_LAWS:
        cc = CompiledSimulation(scenario_for(raw, law, "compiled", args.duration))
        py = Simulation(scenario_for(raw, law, "python", args.duration))
        sc = cc.scenario
        steps = sc.n_ticks * sc.steps_per_tick
        m, d = cc.model, mujoco.MjData(cc.model)  # the same model, no callback

        def bare() -> float:
            mujoco.mj_resetData(m, d)
            d.ctrl[:] = [5.0, -3.0]
            t = time.perf_counter()
            mujoco.mj_step(m, d, nstep=steps)
            return time.perf_counter() - t

        cc.run()
        py.run()  # warm-up: first calls, first touch of the recordings
        best = {"bare": [], "compiled": [], "python": []}
        for _ in range(args.repeat):
            best["bare"].append(bare())
            for key, sim in (("compiled", cc), ("python", py)):
                r = sim.run()
                assert r.status == "ok", r.error
                best[key].append(r.wall_s)
        us = {k: min(v) / steps * 1e6 for k, v in best.items()}
        rows.append((law, us))
    print(f"\n{Path(args.scenario).stem}: {steps} steps of {sc.physics.timestep * 1e3:g} ms "
          f"({sc.physics.integrator}), controller at {sc.controller.rate:g} Hz, best of {args.repeat}")
    print(f"{'law':<17}{'bare us/step':>13}{'compiled':>10}{'x bare':>8}{'Python':>9}{'x bare':>8}")
    for law, us in rows:
        print(f"{law:<17}{us['bare']:>13.2f}{us['compiled']:>10.2f}{us['compiled'] / us['bare']:>8.2f}"
              f"{us['python']:>9.2f}{us['python'] / us['bare']:>8.2f}")
    worst = max(us["compiled"] / us["bare"] for _, us in rows)
    sta3 = next(us for law, us in rows if law == "sta3")
    print(f"\nworst compiled law: {worst:.2f}x bare (goal <= 1.15x); "
          f"Python 3-STA: {sta3['python'] / sta3['bare']:.2f}x bare (goal <= 3x)")


if __name__ == "__main__":
    main()
