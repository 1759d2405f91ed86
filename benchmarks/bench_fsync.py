"""The cost of fsync'ing every output file (twin/core/files.py): time inside ``os.fsync``, in
every process, beside the wall time of the same compare and sweeps, in one run.

    python benchmarks/bench_fsync.py [--workers 2]

``os.fsync`` is wrapped before the workers fork, so their calls are timed too (each
process appends its durations to a file of its own). The share printed is the time inside
fsync over wall time x workers: what the workers lose to it.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from twin.pipeline.compare import run_compare  # noqa: E402
from twin.pipeline.sweep import run_sweep  # noqa: E402
from twin.config.compare_spec import load_compare  # noqa: E402

COMPARE = ROOT / "scenarios" / "compare_seed001.yaml"
SWEEP = ROOT / "scenarios" / "sweep_sta3_robustness.yaml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    real = os.fsync
    scratch = Path(tempfile.mkdtemp(prefix="bench_fsync_"))
    times = scratch / "fsync"

    def timed(fd: int) -> None:
        t = time.perf_counter()
        real(fd)
        with open(times / str(os.getpid()), "a") as f:
            f.write(f"{time.perf_counter() - t}\n")

    os.fsync = timed
    cases = [("compare, 8 trials", lambda out: run_compare(load_compare(COMPARE), out, workers=args.workers)),
             ("sweep, 64 runs, --logs", lambda out: run_sweep(SWEEP, out, workers=args.workers, logs=True,
                                                              progress=False)),
             ("sweep, 64 runs", lambda out: run_sweep(SWEEP, out, workers=args.workers, progress=False))]
    try:
        for name, run in cases:
            shutil.rmtree(times, ignore_errors=True)
            times.mkdir()
            t = time.perf_counter()
            run(scratch / "out")
            wall = time.perf_counter() - t
            shutil.rmtree(scratch / "out")
            ds = [float(x) for p in times.iterdir() for x in p.read_text().split()]
            print(f"{name:24s} wall {wall:6.2f} s, {len(ds)} fsyncs, {sum(ds):.3f} s inside fsync, "
                  f"max {max(ds, default=0) * 1e3:.1f} ms; share of wall x {args.workers} workers "
                  f"{sum(ds) / (args.workers * wall):.1%}")
    finally:
        os.fsync = real
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
