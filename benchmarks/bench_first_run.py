"""The first run on a machine and the warm start, in fresh processes (prints figures and ratios, no verdicts).

    python benchmarks/bench_first_run.py [--repeats 3] [--scenario scenarios/sta3_tracking.yaml] [--warm-only]

For ``aero2-twin run SCENARIO``, ``aero2-twin validate SCENARIO`` and ``aero2-twin --help``,
each in a fresh process: wall time, CPU time (user + system: on a shared machine the
figure that moves least with the load), time to the first line on stdout and peak RSS, with
an empty numba cache (``NUMBA_CACHE_DIR`` a new empty folder: a fresh machine) and with a
warm one (the cache the first run's background build filled). Beside each figure: a bare
process (Python, ``import mujoco``, the scenario's own model loaded from an MJB file, and
the same simulated time of ``mj_step`` with ctrl held) measured in the same session.
Also the background build itself (wall, CPU, peak RSS, from its log) and, for
comparison, a run that compiles the tick in its own process (``AERO2_TWIN_TICK=compiled``
on an empty cache). Warm figures are the best of ``--repeats`` (the machine is shared).
``--warm-only`` measures the warm rows alone, on the numba cache this checkout already uses
(fill it first with one ``aero2-twin run``), in seconds.
"""

from __future__ import annotations

import argparse
import fcntl
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from twin.sim.kernels.build import lock_path, log_path

ROOT = Path(__file__).resolve().parent.parent
MODEL = """
import sys
import mujoco
from twin.config.scenario import load_scenario
from twin.sim.instance import PlantInstance
sc = load_scenario(sys.argv[1])
mujoco.mj_saveModel(PlantInstance.from_scenario(sc).model, sys.argv[2], None)
print(sc.n_ticks * sc.steps_per_tick, sc.duration)
"""
BARE = """
import sys, mujoco
m = mujoco.MjModel.from_binary_path(sys.argv[1])
d = mujoco.MjData(m)
d.ctrl[:] = [5.0, -3.0]
mujoco.mj_step(m, d, nstep=int(sys.argv[2]))
print("done")
"""


@dataclass
class Figure:
    wall_s: float
    cpu_s: float
    first_line_s: float
    peak_rss_mb: float


def measure(args: list[str], env: dict[str, str]) -> Figure:
    """Run ``args`` in a fresh process: wall time, time to its first stdout line, peak RSS."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env, cwd=ROOT, text=True)
    first = proc.stdout.readline() and time.perf_counter() - t0
    proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"bench_first_run: {' '.join(args[1:4])} exited with {proc.returncode}")
    return Figure(wall, usage.ru_utime + usage.ru_stime, first or wall, usage.ru_maxrss / 1024)


def best(figures: list[Figure]) -> Figure:
    return min(figures, key=lambda f: f.wall_s)


def wait_for_build(cache: str, timeout_s: float = 900.0) -> str:
    """Wait until the background build of ``cache`` has released its lock; its log's last line."""
    deadline = time.monotonic() + timeout_s
    time.sleep(1.0)  # the build takes its lock within a second of the run's start
    while time.monotonic() < deadline:
        with open(lock_path(cache), "a") as lock:
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError:
                time.sleep(1.0)
    log = log_path(cache)
    return log.read_text().strip().splitlines()[-1] if log.exists() else "(no build log)"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "sta3_tracking.yaml"))
    ap.add_argument("--skip-compile-here", action="store_true", help="skip the in-process compile figure")
    ap.add_argument("--warm-only", action="store_true",
                    help="only the warm rows, on the numba cache this checkout uses (no empty-cache run, no build)")
    args = ap.parse_args()

    # this process stays small (no numpy, no MuJoCo): a child's peak RSS counts its parent's size at the fork
    tmp = Path(tempfile.mkdtemp(prefix="bench_first_run_"))
    mjb = tmp / "model.mjb"
    base_env = {k: v for k, v in os.environ.items() if k not in ("AERO2_TWIN_TICK", "AERO2_TWIN_BUILD")}
    base_env["PYTHONPATH"] = os.pathsep.join([str(ROOT), base_env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    made = subprocess.run([sys.executable, "-c", MODEL, args.scenario, str(mjb)], capture_output=True, text=True,
                          env={**base_env, "AERO2_TWIN_BUILD": "off"}, cwd=ROOT, check=True)
    steps, duration = int(made.stdout.split()[0]), float(made.stdout.split()[1])
    cli = [sys.executable, "-m", "twin"]
    commands = {"run": [*cli, "run", args.scenario, "--out", str(tmp / "out")],
                "validate": [*cli, "validate", "--quiet", args.scenario],
                "--help": [*cli, "--help"]}

    bare = best([measure([sys.executable, "-c", BARE, str(mjb), str(steps)], base_env) for _ in range(args.repeats)])
    rows: list[tuple[str, str, Figure]] = []
    if args.warm_only:
        env_warm, build_line = {**base_env, "AERO2_TWIN_BUILD": "off"}, "(not measured: --warm-only)"
    else:
        cold_cache = str(tmp / "cache")
        env_warm = {**base_env, "NUMBA_CACHE_DIR": cold_cache}
        for name in ("--help", "validate"):
            rows.append((name, "empty", measure(commands[name], {**env_warm, "NUMBA_CACHE_DIR": str(tmp / f"c_{name}")})))
        rows.append(("run", "empty", measure(commands["run"], env_warm)))  # starts the background build
        build_line = wait_for_build(cold_cache)
    for name in ("run", "validate", "--help"):
        rows.append((name, "warm", best([measure(commands[name], env_warm) for _ in range(args.repeats)])))
    if not args.skip_compile_here and not args.warm_only:
        here = {**base_env, "NUMBA_CACHE_DIR": str(tmp / "cache_here"), "AERO2_TWIN_TICK": "compiled"}
        rows.append(("run", "empty, compiled in-process", measure(commands["run"], here)))

    print(f"{Path(args.scenario).name}: {duration:g} s simulated ({steps} steps); "
          f"warm rows best of {args.repeats}; {os.cpu_count()} CPUs")
    print(f"  bare process (python, import mujoco, {steps} x mj_step): {bare.wall_s:.2f} s wall, "
          f"{bare.cpu_s:.2f} s CPU, {bare.peak_rss_mb:.0f} MB peak RSS")
    print(f"  {'command':<10} {'cache':<28} {'wall s':>7} {'x bare':>7} {'CPU s':>6} {'x bare':>7} {'1st line s':>10} "
          f"{'peak RSS MB':>12} {'x bare':>7}")
    for name, cache, f in rows:
        print(f"  {name:<10} {cache:<28} {f.wall_s:7.2f} {f.wall_s / bare.wall_s:7.2f} {f.cpu_s:6.2f} "
              f"{f.cpu_s / bare.cpu_s:7.2f} {f.first_line_s:10.2f} {f.peak_rss_mb:12.0f} "
              f"{f.peak_rss_mb / bare.peak_rss_mb:7.2f}")
    print(f"  background build (after the empty-cache run): {build_line}")
    print(f"goals: empty-cache run <= 15 s and <= 600 MB; warm run <= 1.5 s; validate, --help <= 0.5 s "
          f"(scratch files in {tmp})")


if __name__ == "__main__":
    main()
