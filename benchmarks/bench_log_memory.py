"""Peak memory of a logged run against its simulated length: each run in a fresh process
(``aero2-twin run``'s Python API, log written as the run goes), peak RSS from
``getrusage``; beside it the peak RSS of a process that only imports what a run imports and
builds its law, and of one that also builds the same simulation and runs one tick (what
does not grow with the run). Prints figures, no verdict.

    python benchmarks/bench_log_memory.py [--durations 60 600 3600] [--scenario scenarios/sta3_tracking.yaml]
        [--set controller.backend=compiled ...]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

CHILD = """
import json, resource, sys, time
from twin.config.scenario import load_scenario
from twin.pipeline.run import run_scenario
from twin.sim.backends import make_simulation
sc = load_scenario(sys.argv[1], sets=[f"duration={sys.argv[2]}", *sys.argv[4:]])
out = sys.argv[3]
t0 = time.perf_counter()
if out == "imports":  # the modules a run imports (scipy.signal for the observer's pole placement too)
    sc.controller.build(sc.plant.resolved_params().linear_model(), sc.control_period, 24.0)
    ticks = 0
elif out == "-":  # plus the model, the law and the compiled tick loaded from numba's cache
    make_simulation(sc.model_copy(update={"duration": sc.control_period})).run()
    ticks = 0
else:
    ticks = run_scenario(sc, out).result.recording.n
print(json.dumps({"wall_s": time.perf_counter() - t0, "ticks": ticks,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def measure(scenario: str, duration: float, out: str, sets: list[str]) -> dict:
    proc = subprocess.run([sys.executable, "-c", CHILD, scenario, str(duration), out, *sets], capture_output=True, text=True,
                          cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    if proc.returncode:
        raise SystemExit(proc.stderr.strip().splitlines()[-1])
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--durations", type=float, nargs="+", default=[60.0, 600.0, 3600.0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "sta3_tracking.yaml"))
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="scenario override, as aero2-twin run --set")
    args = ap.parse_args()
    imports = measure(args.scenario, 10.0, "imports", args.sets)
    base = measure(args.scenario, 10.0, "-", args.sets)
    print(f"{Path(args.scenario).name} {' '.join(args.sets)}: a process that imports what a run imports and builds the law: "
          f"{imports['peak_rss_mb']:.0f} MB peak RSS; one that also builds the simulation and runs one tick: "
          f"{base['peak_rss_mb']:.0f} MB")
    print(f"  {'simulated':>10}  {'ticks':>9}  {'peak RSS':>9}  {'above that':>10}  {'wall':>7}  log size")
    for duration in args.durations:
        with tempfile.TemporaryDirectory() as tmp:
            r = measure(args.scenario, duration, str(Path(tmp) / "out"), args.sets)
            size = (Path(tmp) / "out" / "log.mcap").stat().st_size / 1e6
        print(f"  {duration:>8.0f} s  {r['ticks']:>9}  {r['peak_rss_mb']:>6.0f} MB  {r['peak_rss_mb'] - base['peak_rss_mb']:>7.0f} MB"
              f"  {r['wall_s']:>5.1f} s  {size:.1f} MB")


if __name__ == "__main__":
    main()
