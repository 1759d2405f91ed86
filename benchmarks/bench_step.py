"""Per-step cost of the twin, measured side by side in one run (prints ratios, no verdicts).

    python benchmarks/bench_step.py [--repeats 5]

* bare ``mj_step`` of the Aero 2 model (ctrl held constant, no callback);
* the twin with observer + 3-STA in ``mjcb_control`` (1 kHz control, 1 ms physics);
* the same with the explicit Python loop driver;
* the 60 s paper scenario end to end (simulation + metrics + MCAP write), wall time.

Each figure is the best of ``--repeats`` interleaved rounds (the machine is shared).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import mujoco

from twin.pipeline.run import write_outputs
from twin.sim.runtime import Simulation
from twin.config.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "fellag2024_paper.yaml"


def bare_us_per_step(sim: Simulation, steps: int) -> float:
    m, d = sim.model, sim.data
    mujoco.mj_resetData(m, d)
    d.ctrl[:] = [5.0, -3.0]
    t0 = time.perf_counter()
    mujoco.mj_step(m, d, nstep=steps)
    return (time.perf_counter() - t0) / steps * 1e6


def driver_us_per_step(sim: Simulation, driver: str) -> float:
    result = sim.run(driver=driver)
    return result.wall_s / (result.recording.n * sim.scenario.steps_per_tick) * 1e6


def scenario_wall_s() -> tuple[float, float, float]:
    sc = load_scenario(SCENARIO)
    t0 = time.perf_counter()
    result = Simulation(sc).run()
    with tempfile.TemporaryDirectory() as tmp:
        metrics = write_outputs(result, tmp)
    return time.perf_counter() - t0, result.wall_s, metrics["log_write_s"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    sim = Simulation(load_scenario(SCENARIO))
    steps = sim.n_ticks * sim.scenario.steps_per_tick
    best = {"bare": float("inf"), "callback": float("inf"), "loop": float("inf"), "scenario": float("inf")}
    parts = (0.0, 0.0)
    for _ in range(args.repeats):
        best["bare"] = min(best["bare"], bare_us_per_step(sim, steps))
        best["callback"] = min(best["callback"], driver_us_per_step(sim, "callback"))
        best["loop"] = min(best["loop"], driver_us_per_step(sim, "loop"))
        total, sim_s, log_s = scenario_wall_s()
        if total < best["scenario"]:
            best["scenario"], parts = total, (sim_s, log_s)
    bare = best["bare"]
    print(f"Aero 2 model, dt = {sim.model.opt.timestep * 1e3:g} ms, Euler, {steps} steps, best of {args.repeats}")
    print(f"  bare mj_step                       {bare:7.2f} us/step   1.00x")
    print(f"  observer + 3-STA in mjcb_control   {best['callback']:7.2f} us/step   {best['callback'] / bare:.2f}x bare")
    print(f"  observer + 3-STA, explicit loop    {best['loop']:7.2f} us/step   {best['loop'] / bare:.2f}x bare")
    print(f"60 s paper scenario (1 kHz control, 100 Hz log): {best['scenario']:.3f} s wall "
          f"(simulation {parts[0]:.3f} s, MCAP write {parts[1]:.3f} s; goal <= 1.5 s)")


if __name__ == "__main__":
    main()
