"""Environment throughput against bare MuJoCo, simulated seconds per wall second, in one run.

For each task: env steps per second x control period (simulated seconds per wall second)
of the single Gymnasium env and of the mujoco.batch vector env, against the bare
``mj_step`` rate of the same model (``mj_step(m, d, nstep)`` in C, no Python per step):

* single env / bare 1-core rate (goal >= 0.3);
* vector env of N (default 64) on 2 Batch threads / (2 x the bare 1-core rate), the
  2-core limit (goal >= 0.8); the bare ``Batch.step`` of the same N simulations with no
  environment around it against the same limit, and the vector env against that bare
  Batch (what the environment itself costs), are printed beside it, with the load average
  (the cores may be shared: a loaded machine cannot reach the 2-core limit at all);
* the same ratios in CPU time (``time.process_time``, all threads of this process): the
  bare ``mj_step``'s CPU seconds per simulated second over the environment's, which the
  machine's other load does not change (1.0: nothing but stepping; on two idle cores a
  Batch that scales perfectly makes the wall ratio equal this one), and the CPU microseconds
  per vector step of the environment around the Batch (the vector env's less the bare
  Batch's) beside the Batch's own.

Actions are drawn up front (uniform in [-1, 1]); episodes reset as they end. Best of
``--repeat`` timings each.

    python benchmarks/bench_envs.py [--tasks track hold recover] [--num-envs 64] [--seconds 10] [--vector-seconds 2]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # off-screen GL without a display, before mujoco loads its GL module

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from twin.envs import Aero2Env, Aero2VectorEnv, task_spec  # noqa: E402
from twin.envs.core import plant_instance  # noqa: E402


def best(fn, repeat: int) -> tuple[float, float]:
    """(wall s, CPU s) of ``fn``: the best of ``repeat`` calls each."""
    wall, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return min(wall), min(cpu)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", nargs="+", default=["track", "hold", "recover"])
    ap.add_argument("--num-envs", type=int, default=64)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per timing (bare, single env)")
    ap.add_argument("--vector-seconds", type=float, default=2.0, help="simulated seconds per env per vector timing")
    ap.add_argument("--control-timestep", type=float, default=0.01)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    rows = []
    for task in args.tasks:
        spec = task_spec(task, control_timestep=args.control_timestep)
        dt, T, nsub = spec.scenario.physics.timestep, spec.period, spec.n_substeps
        steps = int(round(args.seconds / T))
        model = plant_instance(spec).model
        data = mujoco.MjData(model)
        data.ctrl[:] = 5.0
        nbare = steps * nsub
        t_bare, c_bare = best(lambda: mujoco.mj_step(model, data, nstep=nbare), args.repeat)
        bare_rate, bare_cpu = nbare * dt / t_bare, nbare * dt / c_bare  # simulated s per wall s, per CPU s

        env = Aero2Env(spec=spec)
        env.reset(seed=0)
        acts = rng.uniform(-1, 1, (steps, 2)).astype(np.float32)

        def run_single() -> None:
            for a in acts:
                if env.step(a)[3]:
                    env.reset()

        t_single, c_single = best(run_single, args.repeat)
        single_rate, single_cpu = steps * T / t_single, steps * T / c_single

        n = args.num_envs
        steps = int(round(args.vector_seconds / T))
        venv = Aero2VectorEnv(n, spec=spec, nthread=args.threads)
        venv.reset(seed=0)
        vacts = rng.uniform(-1, 1, (steps, n, 2)).astype(np.float32)

        def run_vector() -> None:
            for a in vacts:
                venv.step(a)

        t_vector, c_vector = best(run_vector, args.repeat)
        vector_rate, vector_cpu = steps * n * T / t_vector, steps * n * T / c_vector
        batch = venv.batch

        def run_batch() -> None:
            for _ in range(steps):
                batch.step(nstep=nsub)

        t_batch, c_batch = best(run_batch, args.repeat)
        batch_rate, batch_cpu = steps * n * T / t_batch, steps * n * T / c_batch
        limit2 = args.threads * bare_rate
        rows.append((task, t_bare / nbare * 1e6, bare_rate, single_rate, single_rate / bare_rate, vector_rate,
                     vector_rate / limit2, batch_rate / limit2, vector_rate / batch_rate,
                     single_cpu / bare_cpu, vector_cpu / bare_cpu, batch_cpu / bare_cpu,
                     (c_vector - c_batch) / steps * 1e6, c_batch / steps * 1e6))
    load = os.getloadavg()[0]
    print(f"control period {args.control_timestep * 1e3:g} ms; vector env of {args.num_envs} on "
          f"{args.threads} Batch threads; simulated s per wall s (best of {args.repeat}); "
          f"load average {load:.1f} on {os.cpu_count()} CPUs")
    print(f"{'task':8} {'bare us/step':>12} {'bare 1-core':>11} {'single env':>10} {'single/1core':>12} "
          f"{'vector env':>10} {'vector/2core':>12} {'bare Batch/2core':>16} {'vector/Batch':>12} "
          f"{'CPU: single':>11} {'vector':>6} {'Batch':>6} {'env us/step':>11} {'Batch us/step':>13}")
    for task, us, bare, single, r1, vec, r2, rb, rv, cs, cv, cb, env_us, batch_us in rows:
        print(f"{task:8} {us:12.2f} {bare:11.0f} {single:10.0f} {r1:12.2f} {vec:10.0f} {r2:12.2f} {rb:16.2f} "
              f"{rv:12.2f} {cs:11.2f} {cv:6.2f} {cb:6.2f} {env_us:11.0f} {batch_us:13.0f}")
    print("goals: single/1core >= 0.3, vector/2core >= 0.8 (CPU columns: bare mj_step CPU s over the env's, "
          "per simulated s)")


if __name__ == "__main__":
    main()
