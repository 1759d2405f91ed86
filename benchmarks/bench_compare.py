"""The Park, Kim & Suk study against bare ``mj_step`` on the same cores, measured side by side in one run.

    python benchmarks/bench_compare.py [--trials 8] [--workers 2] [--repeats 1] [--backend python|compiled]

1. ``python -m twin compare scenarios/compare_seed001.yaml --workers N`` timed whole
   (interpreter start, imports, worker start, every run, its log.mcap/metrics.json/
   scenario.yaml, comparison.json/.csv and both figures), beside the bare ``mj_step``
   throughput of the same runs' models (perturbed plants and dummy mass included) on N
   threads (benchmarks/bare_step.py); best of ``--repeats`` interleaved rounds. Wall
   ratios on a shared machine move with its load, so the CPU seconds of both are shown too.
2. Where the command's time goes, from the runs' own metrics.json (simulation wall time,
   log write time, summed over runs and divided by the workers) and the start of a fresh
   process (interpreter + imports).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
STUDY = ROOT / "scenarios" / "compare_seed001.yaml"

from bare_step import bare_rate  # noqa: E402
from twin.pipeline.compare import trials_of  # noqa: E402
from twin.config.compare_spec import load_compare  # noqa: E402


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def command(args, out: Path) -> tuple[float, float]:
    """(wall s, CPU s) of the whole compare command."""
    cmd = [sys.executable, "-m", "twin", "compare", str(STUDY), "--out", str(out), "--workers", str(args.workers),
           "--trials", str(args.trials)] + (["--backend", args.backend] if args.backend else [])
    c0, t0 = _children_cpu(), time.perf_counter()
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if res.returncode not in (0, 3):
        sys.exit(f"compare failed ({res.returncode}): {res.stderr.strip().splitlines()[-1:]}")
    return wall, cpu


def bare(scenarios, workers: int) -> tuple[float, float]:
    """(sim s per wall s, CPU s) of bare mj_step over the runs' models."""
    c0 = time.process_time()
    rate = bare_rate(scenarios, workers)
    return rate, time.process_time() - c0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--backend", choices=("python", "compiled"), default=None)
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_compare_"))
    spec = load_compare(STUDY, trials=args.trials, backend=args.backend)
    scenarios = [t.scenario for t in trials_of(spec, tmp)]
    simulated = sum(sc.duration for sc in scenarios)
    rounds = []
    for i in range(args.repeats):
        b_rate, _ = bare(scenarios, args.workers)
        t0 = time.process_time()
        bare_rate(scenarios, 1)  # CPU seconds of the bare work itself (one thread: no spin)
        b_cpu = time.process_time() - t0
        wall, cpu = command(args, tmp / f"out{i}")
        rounds.append((b_rate, b_cpu, wall, cpu, tmp / f"out{i}"))
    b_rate = max(r[0] for r in rounds)
    best = min(rounds, key=lambda r: r[2])
    _, b_cpu, wall, cpu, out = best
    rate = simulated / wall
    print(f"\n1. {STUDY.name}: {len(spec.scenarios)} laws x {spec.trials} trials = {len(scenarios)} runs, "
          f"{simulated:.0f} simulated s, {args.workers} cores, best of {args.repeats} "
          f"(load average {os.getloadavg()[0]:.1f})")
    print(f"{'':<42}{'sim s / wall s':>16}{'wall s':>9}{'vs bare':>9}{'CPU s':>8}{'CPU vs bare':>13}")
    print(f"{'bare mj_step, same models':<42}{b_rate:>16.0f}{simulated / b_rate:>9.2f}{1.0:>9.2f}{b_cpu:>8.2f}"
          f"{1.0:>13.2f}")
    print(f"{'aero2-twin compare (whole command)':<42}{rate:>16.0f}{wall:>9.2f}{rate / b_rate:>9.3f}{cpu:>8.2f}"
          f"{b_cpu / cpu:>13.3f}")
    summary = json.loads((out / "comparison.json").read_text())
    print(f"   executor: {summary['executor']} (batch: every law compiled, on mujoco.batch shards; pool: "
          "one run per task on its controller.backend)")

    sim_s = log_s = 0.0
    for m in out.glob("runs/*/trial_*/metrics.json"):
        rec = json.loads(m.read_text())
        sim_s += rec.get("wall_s") or 0.0
        log_s += rec.get("log_write_s") or 0.0
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import twin.apps.cli, twin.pipeline.compare, twin.sim.runtime"],
                   cwd=ROOT, check=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    start = time.perf_counter() - t0
    busy = (sim_s + log_s) / args.workers
    print(f"\n2. where the command's {wall:.2f} s go (wall s; per-run figures summed over the {len(scenarios)} "
          f"runs and shared by {args.workers} workers)")
    for name, v in (("simulation (the runs' wall_s)", sim_s), ("log.mcap writes (the runs' log_write_s)", log_s),
                    ("both, per worker", busy), ("interpreter start + imports (once, in a fresh process)", start),
                    ("the rest: metrics, summaries, figures, waiting on the last worker", wall - busy - start)):
        print(f"   {name:<62}{v:>8.2f}")
    print(f"   log writes are {100 * log_s / (sim_s + log_s):.0f} % of the per-run work")


if __name__ == "__main__":
    main()
