"""Microseconds per physics step of every law: bare mj_step vs the compiled callback vs the Python backend.

For each built-in law (the scenario's plant, references and disturbances with that
law's default settings; sta3 with the scenario's own gains), in one process: bare
``mj_step`` of the same model (no callback), the compiled C callback
(``controller.backend: compiled``), the Python backend (the same compiled tick: its C
callback from numba's disk cache, as the Python backend installs it when nothing of the
host's is in the tick) and the plain Python tick (``AERO2_TWIN_TICK=plain``: what a first
run on a machine runs while the cache is built). ``--repeat`` rounds, the four measured one after the other in
each round (the order rotating from round to round), so that the bare step is measured
beside each law under the same load; a run is timed whole (``Simulation.run``, its reset
included). Reported: the best of the rounds, in CPU time of the thread (what the run
costs; a shared, loaded machine mostly adds time the thread waits for a core) and in
wall time, as ratios to bare MuJoCo, with the goals (compiled <= 1.15x, Python backend
<= 1.2x). Also prints how long the C callback took to compile or to load from its disk cache.

    python benchmarks/bench_compiled.py [--scenario scenarios/sta3_tracking.yaml] [--duration 3] [--repeat 30]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import mujoco

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from twin.config.scenario import load_yaml, parse_scenario  # noqa: E402
from twin.config.capabilities import COMPILED_LAWS  # noqa: E402
from twin.sim.compiled import CompiledSimulation, compile_info  # noqa: E402
from twin.sim.runtime import Simulation  # noqa: E402

KINDS = ("bare", "compiled", "python", "plain")


def scenario_for(raw: dict, law: str, backend: str, duration: float):
    ctrl = dict(raw["controller"]) if law == raw["controller"]["type"] else {"type": law}
    metrics = {**raw.get("metrics", {}), "settle_window": min(raw.get("metrics", {}).get("settle_window", 1.0),
                                                               0.5 * duration)}
    return parse_scenario({**raw, "duration": duration, "metrics": metrics,
                           "controller": {**ctrl, "backend": backend}})


def measure(law: str, raw: dict, duration: float, repeat: int) -> tuple[int, dict[str, dict[str, float]]]:
    """Best (cpu, wall) seconds of each kind over ``repeat`` interleaved rounds; and the steps per run."""
    cc = CompiledSimulation(scenario_for(raw, law, "compiled", duration))
    py = Simulation(scenario_for(raw, law, "python", duration))
    os.environ["AERO2_TWIN_TICK"] = "plain"
    try:
        plain = Simulation(py.scenario)
    finally:
        os.environ.pop("AERO2_TWIN_TICK")
    sc = cc.scenario
    steps = sc.n_ticks * sc.steps_per_tick
    m, d = cc.model, mujoco.MjData(cc.model)  # the same model, no callback

    def bare() -> None:
        mujoco.mj_resetData(m, d)
        d.ctrl[:] = [5.0, -3.0]
        mujoco.mj_step(m, d, nstep=steps)

    def run(sim) -> None:
        r = sim.run()
        if r.status != "ok":
            raise RuntimeError(f"{law}: {r.error}")

    work = {"bare": bare, "compiled": lambda: run(cc), "python": lambda: run(py), "plain": lambda: run(plain)}
    for fn in work.values():  # warm-up: first calls, first touch of the recordings
        fn()
    best = {k: {"cpu": float("inf"), "wall": float("inf")} for k in KINDS}
    for i in range(repeat):
        for k in KINDS[i % len(KINDS):] + KINDS[:i % len(KINDS)]:
            c, w = time.thread_time(), time.perf_counter()
            work[k]()
            c, w = time.thread_time() - c, time.perf_counter() - w
            best[k]["cpu"] = min(best[k]["cpu"], c)
            best[k]["wall"] = min(best[k]["wall"], w)
    return steps, best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "sta3_tracking.yaml"))
    ap.add_argument("--duration", type=float, default=3.0, help="simulated seconds per run")
    ap.add_argument("--repeat", type=int, default=30, help="interleaved rounds (best of)")
    args = ap.parse_args()

    t0 = time.perf_counter()
    info = compile_info()
    print(f"compiled callback ready in {time.perf_counter() - t0:.2f} s: kernel {info['kernel_s']:.2f} s "
          f"({'loaded from the disk cache' if info['kernel_from_cache'] else 'compiled, now cached'} in "
          f"{info['cache_dir']}), mjData layout check {info['check_s']:.2f} s")
    raw = load_yaml(args.scenario)
    rows = []
    for law in COMPILED_LAWS:
        steps, best = measure(law, raw, args.duration, args.repeat)
        rows.append((law, {k: {c: v / steps * 1e6 for c, v in best[k].items()} for k in KINDS}))
    sc = scenario_for(raw, COMPILED_LAWS[0], "compiled", args.duration)
    print(f"\n{Path(args.scenario).stem}: {steps} steps of {sc.physics.timestep * 1e3:g} ms "
          f"({sc.physics.integrator}), controller at {sc.controller.rate:g} Hz, best of {args.repeat} "
          "interleaved rounds")
    for clock, title in (("cpu", "CPU time of the thread"), ("wall", "wall time")):
        print(f"\n{title}:\n{'law':<17}{'bare us/step':>13}{'compiled':>10}{'x bare':>8}{'Python':>9}{'x bare':>8}"
              f"{'plain':>9}{'x bare':>8}")
        for law, us in rows:
            b, c, p, q = us["bare"][clock], us["compiled"][clock], us["python"][clock], us["plain"][clock]
            print(f"{law:<17}{b:>13.2f}{c:>10.2f}{c / b:>8.2f}{p:>9.2f}{p / b:>8.2f}{q:>9.2f}{q / b:>8.2f}")
        worst = max(us["compiled"][clock] / us["bare"][clock] for _, us in rows)
        sta3 = next(us for law, us in rows if law == "sta3")
        print(f"worst compiled law: {worst:.3f}x bare (goal <= 1.15x); "
              f"Python backend 3-STA: {sta3['python'][clock] / sta3['bare'][clock]:.2f}x bare (goal <= 1.2x)")


if __name__ == "__main__":
    main()
