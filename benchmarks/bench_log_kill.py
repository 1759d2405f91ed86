"""A run killed by SIGKILL at a random moment: how much of what it had simulated its log keeps.

    python benchmarks/bench_log_kill.py [--trials 5] [--duration 600] [--seed 0]

Each trial runs ``scenarios/sta3_tracking.yaml`` (``duration`` s simulated) in a fresh process
through ``run_scenario`` (the log written as the run goes) and kills it with SIGKILL at a
time drawn uniformly over the simulation's wall time after its first simulated second
(measured by a first, complete run). The
child prints, after each simulated second, the system-wide monotonic time and its tick
count; the ticks simulated at the kill are interpolated from those lines (at most the next
second's count). The log left in the staging folder is read with ``twin.io.log.read`` and its
ticks (logged rows x ticks per log row) are compared with them. Prints each trial and the
worst, no verdict.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from twin.config.scenario import load_scenario
from twin.io.log import read

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "sta3_tracking.yaml"

CHILD = """
import sys, time
from twin.config.scenario import load_scenario
from twin.pipeline.run import run_scenario
sc = load_scenario(sys.argv[1], sets=[f"duration={sys.argv[2]}"])
n = sc.n_ticks
print("start", time.monotonic(), flush=True)
run_scenario(sc, sys.argv[3], progress=lambda f: print(time.monotonic(), round(f * n), flush=True))
print("done", time.monotonic(), flush=True)
"""


def start(duration: float, out: Path) -> tuple[subprocess.Popen, list[tuple[float, int]], list[float]]:
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(SCENARIO), str(duration), str(out)],
                            stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    lines: list[tuple[float, int]] = []
    started: list[float] = []

    def collect() -> None:
        for line in proc.stdout:
            parts = line.split()
            if len(parts) != 2:  # a line cut by the kill
                continue
            a, b = parts
            if a == "start":
                started.append(float(b))
            elif a != "done":
                lines.append((float(a), int(b)))

    threading.Thread(target=collect, daemon=True).start()
    return proc, lines, started


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    sc = load_scenario(SCENARIO, sets=[f"duration={args.duration}"])
    every, n_ticks = sc.ticks_per_log, sc.n_ticks
    with tempfile.TemporaryDirectory() as tmp:
        proc, lines, started = start(args.duration, Path(tmp) / "full")
        proc.wait()
        time.sleep(0.2)
        wall = lines[-1][0] - lines[0][0]
        print(f"sta3_tracking, {args.duration:g} s simulated: a complete run simulates for {wall:.1f} s of wall "
              f"time after its first second")
        ratios = []
        for trial in range(args.trials):
            out = Path(tmp) / f"kill{trial}"
            proc, lines, started = start(args.duration, out)
            while not lines:  # the first simulated second (the process has loaded and started)
                time.sleep(0.001)
            at = float(rng.uniform(0.0, wall))
            while time.monotonic() < lines[0][0] + at and proc.poll() is None:
                time.sleep(0.001)
            killed_at = time.monotonic()
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            time.sleep(0.1)  # the reader thread takes the last lines
            before = [(t, k) for t, k in lines if t <= killed_at]
            after = [(t, k) for t, k in lines if t > killed_at]
            if before and len(before) > 1:
                (t0, k0), (t1, k1) = before[-2], before[-1]
                rate = (k1 - k0) / (t1 - t0)
                simulated = k1 + rate * (killed_at - t1)
                if after:
                    simulated = min(simulated, after[0][1])
            else:
                simulated = lines[0][1] if lines else 0  # killed within the first second
            simulated = min(simulated, n_ticks)
            staging = list(Path(tmp).glob(f".{out.name}.partial-*"))
            # killed after the simulation: the staging folder may have become the output folder
            log_path = staging[0] / "log.mcap" if staging else out / "log.mcap"
            logged = read(log_path).recording.n * every if log_path.exists() else 0
            ratio = logged / simulated if simulated else float("nan")
            ratios.append(ratio)
            print(f"  trial {trial}: killed {at:5.1f} s after the first second, ~{simulated:9.0f} ticks simulated, "
                  f"{logged:7d} in the log: {100 * ratio:5.1f} %")
        print(f"  worst: {100 * np.nanmin(ratios):.1f} %, median {100 * np.nanmedian(ratios):.1f} %")


if __name__ == "__main__":
    main()
