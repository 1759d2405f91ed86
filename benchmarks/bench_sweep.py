"""Sweep throughput, simulated seconds per wall second: batch (1, 2 threads), local (1, 2
workers), ray (local cluster with 2 CPUs), measured side by side on the same run list.

The run list: the tuned 3-STA scenario (sta3_tracking.yaml, compiled backend) over
``--runs`` values of k1, ``--duration`` s each. Each measurement is a fresh sweep into a
temporary folder, so it includes everything a user waits for (run list, model builds,
metrics, per-run metrics.json, results.csv); Ray's cluster start is timed apart. The
``run_batch`` rows time the Batch alone (models, stepping, recordings; no metrics, no files).

    python benchmarks/bench_sweep.py [--runs 16] [--duration 10] [--no-ray]
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from twin.sim.compiled import compile_info  # noqa: E402
from twin.analysis.sweep import run_sweep  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--no-ray", action="store_true")
    args = ap.parse_args()
    compile_info()
    tmp = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    spec = {"name": "bench", "base": str(ROOT / "scenarios" / "sta3_tracking.yaml"),
            "set": {"duration": args.duration, "controller.backend": "compiled",
                    "metrics.settle_window": min(5.0, args.duration / 2)},
            "grid": {"controller.pitch.k1,controller.yaw.k1": [float(v) for v in np.linspace(0.3, 2.0, args.runs)]}}
    path = tmp / "bench.yaml"
    path.write_text(yaml.safe_dump(spec))
    rates = {}

    def measure(backend: str, n: int) -> None:
        s = run_sweep(path, tmp / f"{backend}{n}", backend=backend, workers=n, progress=False)
        assert s.ok == args.runs, (backend, s)
        rates[(backend, n)] = s.throughput

    for backend, n in (("batch", 1), ("batch", 2), ("local", 1), ("local", 2)):
        measure(backend, n)
    if not args.no_ray and importlib.util.find_spec("ray") is not None:
        import ray  # started last: its background processes would share the cores with the others

        t0 = time.perf_counter()
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
                 runtime_env={"env_vars": {"PYTHONPATH": str(ROOT)}})
        print(f"ray.init(num_cpus=2): {time.perf_counter() - t0:.2f} s (not counted below)")
        run_sweep(path, tmp / "ray_warm", backend="ray", workers=2, progress=False)  # start the workers
        measure("ray", 2)
        ray.shutdown()
    elif not args.no_ray:
        print("ray not installed (pip install 'aero2-twin[cluster]'): skipped")
    # the Batch alone: run_batch on the parsed scenarios, no metrics, no files
    from twin.sim.batch import run_batch
    from twin.analysis.sweep import load_sweep, single_threaded_blas
    from twin.config.scenario import parse_scenario

    single_threaded_blas()
    scs = [parse_scenario(r.raw) for r in load_sweep(path)[1]]
    for n in (1, 2):
        t0 = time.perf_counter()
        run_batch(scs, nthread=n, recycle=True, on_result=lambda i, r: None)
        rates[("run_batch", n)] = args.runs * args.duration / (time.perf_counter() - t0)
    print(f"\n{args.runs} runs x {args.duration:g} s of sta3_tracking (compiled 3-STA + observer, 1 ms steps)")
    print(f"{'backend':<10}{'N':>3}{'sim s / wall s':>16}{'per worker':>12}{'vs N=1':>9}")
    for (backend, n), rate in rates.items():
        base = rates.get((backend, 1))
        ratio = f"{rate / base:.2f}x" if base else "-"
        print(f"{backend:<10}{n:>3}{rate:>16.0f}{rate / n:>12.0f}{ratio:>9}")


if __name__ == "__main__":
    main()
