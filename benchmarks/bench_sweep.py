"""Sweep throughput against bare ``mj_step`` on the same cores, measured side by side in one run.

    python benchmarks/bench_sweep.py [--repeats 3] [--workers 2] [--trials 1 10] [--executors] [--no-ray]

1. The shipped 64-run sweep (scenarios/sweep_sta3_robustness.yaml, 1920 simulated s; with
   ``--trials 1 10`` also the same grid with ``trials: 10``, 640 runs), the
   whole command timed (``python -m twin sweep ... --workers N``: interpreter start,
   imports, run list, numba cache load, model builds, stepping, metrics, metrics.json and
   results.csv), beside the bare ``mj_step`` throughput of the same 64 models on N threads
   (benchmarks/bare_step.py); best of ``--repeats`` interleaved rounds (the machine is shared:
   wall ratios move with its load, so the CPU seconds of both are shown too).
2. Where the command's time goes: each phase timed in a fresh process.
3. With ``--executors``: 16 runs x 10 s of sta3_tracking on every executor (batch, local:
   1 and 2 workers; ray: a local cluster of 2 CPUs, its start timed apart).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
SWEEP = ROOT / "scenarios" / "sweep_sta3_robustness.yaml"

from bare_step import bare_rate  # noqa: E402
from twin.config.sweep_spec import load_sweep  # noqa: E402

PHASES = r"""
import json, sys, time
t0 = time.perf_counter()
import twin.apps.cli, twin.pipeline.sweep, twin.sim.batch
t1 = time.perf_counter()
from pathlib import Path
from twin.pipeline.sweep_records import finish
from twin.config.sweep_spec import load_sweep
from twin.sim.batch import run_batch
from twin.sim.compiled import callback_pointer
from twin.sim.pool import single_threaded_blas
single_threaded_blas()
spec, runs = load_sweep(sys.argv[1])
t2 = time.perf_counter()
callback_pointer()
t3 = time.perf_counter()
results = run_batch([r.scenario for r in runs], nthread=int(sys.argv[2]))
t4 = time.perf_counter()
for run, res in zip(runs, results):
    finish(run, res, None, False)
t5 = time.perf_counter()
out = Path(sys.argv[3])
for run, res in zip(runs, results):
    finish(run, res, out, False)
t6 = time.perf_counter()
print(json.dumps({"imports": t1 - t0, "load_sweep (parse + build every run's law)": t2 - t1,
                  "numba cache load + cfunc": t3 - t2, "run_batch (models, stepping, recordings)": t4 - t3,
                  "metrics of every run": t5 - t4, "metrics + metrics.json of every run": t6 - t5}))
"""


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def with_trials(trials: int, tmp: Path) -> Path:
    """The shipped sweep with ``trials`` trials per grid point (its base named by absolute path)."""
    if trials == 1:
        return SWEEP
    spec = yaml.safe_load(SWEEP.read_text())
    spec.update(base=str(SWEEP.parent / spec["base"]), trials=trials, name=f"{spec['name']}_x{trials}")
    path = tmp / f"sweep_x{trials}.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def command(sweep: Path, workers: int, tmp: Path, tag: str) -> tuple[float, float]:
    """(wall s, CPU s) of the whole sweep command."""
    out = tmp / f"cmd_{tag}"
    c0, t0 = _children_cpu(), time.perf_counter()
    subprocess.run([sys.executable, "-m", "twin", "sweep", str(sweep), "--out", str(out), "--workers", str(workers),
                    "--no-progress"], check=True, cwd=ROOT, capture_output=True, env=_env())
    return time.perf_counter() - t0, _children_cpu() - c0


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": str(ROOT)}


def shipped(sweep: Path, repeats: int, workers: int, tmp: Path) -> None:
    runs = load_sweep(sweep)[1]
    scenarios = [r.scenario for r in runs]
    simulated = sum(sc.duration for sc in scenarios)
    bare, bare_cpu, cmd, cmd_cpu = [], [], [], []
    for i in range(repeats):
        bare.append(bare_rate(scenarios, workers))
        c0 = time.process_time()
        bare_rate(scenarios, 1)  # the CPU seconds of the bare work (one thread: no pool spin)
        bare_cpu.append(time.process_time() - c0)
        wall, cpu = command(sweep, workers, tmp, f"{sweep.stem}_{i}")
        cmd.append(simulated / wall)
        cmd_cpu.append(cpu)
    b, c, bc, cc = max(bare), max(cmd), min(bare_cpu), min(cmd_cpu)
    print(f"\n1. {sweep.name}: {len(runs)} runs, {simulated:.0f} simulated s, {workers} cores, best of {repeats} "
          f"(load average {os.getloadavg()[0]:.1f})")
    print(f"{'':<40}{'sim s / wall s':>16}{'wall s':>9}{'vs bare':>9}{'CPU s':>8}{'CPU vs bare':>13}")
    print(f"{'bare mj_step, same models':<40}{b:>16.0f}{simulated / b:>9.2f}{1.0:>9.2f}{bc:>8.2f}{1.0:>13.2f}")
    print(f"{'aero2-twin sweep (whole command)':<40}{c:>16.0f}{simulated / c:>9.2f}{c / b:>9.2f}{cc:>8.2f}"
          f"{bc / cc:>13.2f}")
    print(f"   (every round: bare {', '.join(f'{x:.0f}' for x in bare)}; command {', '.join(f'{x:.0f}' for x in cmd)})")


def phases(workers: int, tmp: Path) -> None:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "pass"], check=True)
    start = time.perf_counter() - t0
    res = subprocess.run([sys.executable, "-c", PHASES, str(SWEEP), str(workers), str(tmp / "phases")],
                         check=True, capture_output=True, text=True, cwd=ROOT, env=_env())
    times = {"interpreter start": start, **json.loads(res.stdout)}
    print(f"\n2. where the time goes (one fresh process, batch on {workers} threads; s)")
    for k, v in times.items():
        print(f"   {k:<48}{v:>7.2f}")


def executors(no_ray: bool, tmp: Path, n_runs: int = 16, duration: float = 10.0) -> None:
    from twin.pipeline.sweep import run_sweep

    spec = {"name": "bench", "base": str(ROOT / "scenarios" / "sta3_tracking.yaml"),
            "set": {"duration": duration, "controller.backend": "compiled", "metrics.settle_window": 5.0},
            "grid": {"controller.pitch.k1,controller.yaw.k1": [float(v) for v in np.linspace(0.3, 2.0, n_runs)]}}
    path = tmp / "bench.yaml"
    path.write_text(yaml.safe_dump(spec))
    rates = {}

    def measure(executor: str, n: int) -> None:
        s = run_sweep(path, tmp / f"{executor}{n}", executor=executor, workers=n, progress=False)
        assert s.ok == n_runs, (executor, s)
        rates[(executor, n)] = s.throughput

    for executor, n in (("batch", 1), ("batch", 2), ("local", 1), ("local", 2)):
        measure(executor, n)
    if not no_ray and importlib.util.find_spec("ray") is not None:
        import ray  # started last: its background processes would share the cores with the others

        t0 = time.perf_counter()
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
                 runtime_env={"env_vars": {"PYTHONPATH": str(ROOT)}})
        print(f"ray.init(num_cpus=2): {time.perf_counter() - t0:.2f} s (not counted below)")
        run_sweep(path, tmp / "ray_warm", executor="ray", workers=2, progress=False)  # start the workers
        measure("ray", 2)
        ray.shutdown()
    print(f"\n3. {n_runs} runs x {duration:g} s of sta3_tracking (compiled), in-process run_sweep")
    print(f"{'executor':<10}{'N':>3}{'sim s / wall s':>16}{'per worker':>12}{'vs N=1':>9}")
    for (executor, n), rate in rates.items():
        base = rates.get((executor, 1))
        ratio = f"{rate / base:.2f}x" if base else "-"
        print(f"{executor:<10}{n:>3}{rate:>16.0f}{rate / n:>12.0f}{ratio:>9}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--trials", type=int, nargs="+", default=[1], help="trials per grid point (1: the shipped sweep)")
    ap.add_argument("--executors", action="store_true", help="also the executor table (section 3)")
    ap.add_argument("--no-ray", action="store_true")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    for trials in args.trials:
        shipped(with_trials(trials, tmp), args.repeats, args.workers, tmp)
    phases(args.workers, tmp)
    if args.executors:
        executors(args.no_ray, tmp)


if __name__ == "__main__":
    main()
