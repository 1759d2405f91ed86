"""``aero2-twin``: the command line, a thin layer over the Python API.

Subcommands: ``run``, ``validate``, ``linearize``, ``compare``, ``sweep``, ``view``, ``render``,
``plot``, and ``replay``, ``identify``, ``excite`` (twin/apps/cli_rig.py). Exit statuses:

* 0: done;
* 1: an unexpected error (a bug), or the terminal output could not be written (stdout on
  a full disk, ``>/dev/full``): one line naming ``stdout``;
* 2: bad input, one line (``aero2-twin: error: FILE: key.path: expected ...``), nothing written;
* 3: a run that failed (non-finite state, a policy that raised), after writing what it recorded;
* 128 + N: signal N (SIGINT 130, SIGTERM 143, SIGHUP 129, ...; twin/sim/interrupts.py), after
  writing what ran; a closed pipe on stdout (``| head -1``) ends quietly with 141.

No error prints a traceback (``AERO2_TWIN_TRACEBACK=1`` shows it for an unexpected one).
Output folders are replaced whole, and only when the twin made them (twin/core/files.py;
``--force`` for an unmarked folder). Policies are code and load only with ``--allow-code``
(controllers/policy.py). A closed stdin, stdout or stderr is reopened on ``/dev/null``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from twin.apps.cli_analyze import add_analyze_parser, cmd_analyze
from twin.apps import cli_rig
from twin.apps.policy_trust import prepare_policies
from twin.apps.terminal import StdoutError, open_standard_streams, silence_stdout
from twin.core import files
from twin.core.errors import OutputError, ScenarioError, one_line
from twin.core.files import resumed_folder, staged_folder
from twin.sim import interrupts

__all__ = ["main", "entry", "build_parser"]

EXIT_UNEXPECTED = 1
EXIT_BAD_INPUT = 2
EXIT_RUN_FAILED = 3
EXIT_BROKEN_PIPE = 128 + signal.SIGPIPE


MUJOCO_GL_VALUES = ("", "egl", "osmesa", "glfw", "disable", "disabled", "off", "false", "0")
"""What ``import mujoco`` accepts in ``$MUJOCO_GL``."""
NO_GL_COMMANDS = ("run", "validate", "linearize", "compare", "sweep")
"""Commands that render nothing: unless ``$MUJOCO_GL`` says otherwise, MuJoCo starts there without OpenGL."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage dump
        self.exit(EXIT_BAD_INPUT, f"aero2-twin: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="aero2-twin", description="Quanser Aero 2 digital twin on MuJoCo.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="run a scenario and write log.mcap, metrics.json, scenario.yaml")
    run.add_argument("scenario", help="scenario YAML file")
    run.add_argument("--out", default=None, help="output folder (default: runs/<scenario name>)")
    run.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY.PATH=VALUE",
                     help="override a scenario key (value parsed as YAML); repeatable")
    run.add_argument("--seed", type=int, default=None, help="override the scenario seed")
    run.add_argument("--driver", choices=("callback", "loop"), default="callback",
                     help="controller in mjcb_control (default) or an explicit loop")
    run.add_argument("--plot", action="store_true", help="also write Fellag & Belhocine's Figs. 4-8 to OUT/plots/")
    _add_live_flags(run)
    _add_backend_flag(run)
    _add_trust_flags(run)

    val = sub.add_parser("validate", help="check a scenario file and print its resolved form")
    val.add_argument("scenario")
    val.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY.PATH=VALUE")
    val.add_argument("--quiet", action="store_true", help="print only the verdict")

    lin = sub.add_parser("linearize", help="A, B of the MuJoCo model at 0 beside eqs. (3)-(4)")
    lin.add_argument("--params", default="fellag2024", help="parameter set name")
    lin.add_argument("--stiffness", choices=("gravity", "spring"), default="gravity")
    lin.add_argument("--json", action="store_true", help="print JSON")

    cmp_ = sub.add_parser("compare", help="repeated trials of several controllers: comparison.json/.csv, plots")
    cmp_.add_argument("file", help="compare YAML file (base scenario + controllers), see twin/config/compare_spec.py")
    cmp_.add_argument("--trials", type=int, default=None, help="trials per controller (default: the file's, 8)")
    cmp_.add_argument("--out", default=None, help="output folder (default: runs/<compare name>)")
    cmp_.add_argument("--workers", type=int, default=None, help="worker processes (default: CPU count)")
    cmp_.add_argument("--logs", action="store_true",
                      help="also write each trial's log.mcap (a MAV study writes them always)")
    _add_backend_flag(cmp_)
    _add_trust_flags(cmp_)

    _add_sweep_parser(sub)  # defined below, with _cmd_sweep
    _add_sink_parsers(sub)  # view, render, plot: defined below, with their commands
    add_analyze_parser(sub)  # analyze stability|poles|limit-cycle: twin/apps/cli_analyze.py
    cli_rig.add_parsers(sub)  # replay, identify, excite: twin/apps/cli_rig.py
    for name in ("replay", "identify", "excite", "render", "plot"):
        _add_force_flag(sub.choices[name])
    _add_allow_code_flag(sub.choices["view"])
    return p


def _add_backend_flag(parser) -> None:
    parser.add_argument("--backend", choices=("python", "compiled"), default=None,
                        help="controller.backend of every run (default: the file's)")


def _add_force_flag(parser) -> None:
    parser.add_argument("--force", action="store_true",
                        help="replace an --out folder or file that aero2-twin did not mark as its own "
                             "(never the working directory or a folder holding an input)")


def _add_allow_code_flag(parser) -> None:
    parser.add_argument("--allow-code", action="store_true",
                        help="load the policies the files name (controller.type: policy imports a Python "
                             "module or unpickles an SB3 zip): only for files you trust")


def _add_trust_flags(parser) -> None:
    _add_force_flag(parser)
    _add_allow_code_flag(parser)


_OPEN_LINE = [False]  # a progress line (``\r...``) is on stderr without its newline yet


def _progress_write(text: str) -> None:
    _OPEN_LINE[0] = True  # first: a signal may stop this function after the write
    sys.stderr.write(text)
    sys.stderr.flush()


def _end_progress_line() -> None:
    if _OPEN_LINE[0]:
        sys.stderr.write("\n")
        _OPEN_LINE[0] = False


def _fail(message: str, code: int = EXIT_BAD_INPUT) -> int:
    try:
        _end_progress_line()  # never run an error into a progress line
        print(f"aero2-twin: error: {one_line(message)}", file=sys.stderr, flush=True)
    except (OSError, ValueError, interrupts.Interrupted):
        pass  # stderr itself is gone (a closed pipe): the exit status still says it
    return code


MAX_COMPARE_RUNS = 10_000  # trials x controllers of one compare


def _workers_problem(workers: int | None) -> str | None:
    """Why ``--workers`` cannot be used (None: it can): at least 1, at most 4 per CPU core."""
    limit = 4 * (os.cpu_count() or 1)
    if workers is not None and not 1 <= workers <= limit:
        return f"--workers: expected 1 to {limit} (4 per CPU core), got {workers}"
    return None


def _progress_printer(duration: float):
    start = time.perf_counter()
    shown = [False]

    def show(fraction: float) -> None:
        if time.perf_counter() - start < 1.0:
            return  # only runs longer than a second show progress
        shown[0] = True
        _progress_write(f"\r  simulating {fraction * duration:7.1f} / {duration:.1f} s")

    def close() -> None:
        _end_progress_line()

    return show, close


def _cell(value, fmt: str) -> str:
    """A number of the summary (``-`` where the run gave none, e.g. shorter than the settle window)."""
    return "-" if value is None else format(value, fmt)


def _summary(metrics: dict, out_dir: Path) -> str:
    rows = [("", "pitch", "yaw")]
    rows.append(("RMSE (deg)", *(_cell(metrics['rmse_deg'][a], ".3f") for a in ("pitch", "yaw"))))
    rows.append(("max |error| (deg)", *(_cell(metrics['max_abs_error_deg'][a], ".3f") for a in ("pitch", "yaw"))))
    rows.append(("max |V| (front/back)", *(_cell(metrics['max_abs_voltage'][m], ".2f") for m in ("front", "back"))))
    rows.append(("saturated (front/back)", *(_cell(metrics['saturation_fraction'][m] and
                                                   100 * metrics['saturation_fraction'][m], ".1f") + " %"
                                            for m in ("front", "back"))))
    reach = metrics.get("reaching_time_s", {})
    if reach:
        cells = []
        for a in ("pitch", "yaw"):
            items = reach.get(a, [])
            ok = [r for r in items if r["stays"]]
            worst = max((r["settled_time_s"] for r in ok), default=None)
            cells.append(f"{len(ok)}/{len(items)}" + (f" (max {worst:.2f} s)" if worst is not None else ""))
        rows.append(("|phi| < eps reached & held", *cells))
    width = [max(len(r[i]) for r in rows) for i in range(3)]
    lines = [f"{r[0]:<{width[0]}}  {r[1]:>{width[1]}}  {r[2]:>{width[2]}}" for r in rows]
    lines.append(f"control effort {_cell(metrics['control_effort_pooled'], '.1f')} V, simulated "
                 f"{metrics['simulated_s']:.1f} s in {metrics['wall_s']:.2f} s "
                 f"({_cell(metrics['realtime_factor'], '.0f')}x real time), "
                 f"log written in {metrics['log_write_s']:.2f} s")
    if metrics.get("warnings"):
        lines.append(metrics["warnings"])
    lines.append(f"wrote {out_dir}/log.mcap, metrics.json, scenario.yaml")
    return "\n".join(lines)


def _cmd_run(args) -> int:
    from twin.pipeline.run import run_scenario
    from twin.config.scenario import load_scenario, load_yaml
    from twin.config.fwmav_scenario import is_fwmav

    if is_fwmav(load_yaml(args.scenario)):  # plant.vehicle: fwmav (twin/apps/cli_fwmav.py)
        from twin.apps.cli_fwmav import cmd_run_fwmav

        output = cmd_run_fwmav(args)
        return _run_end(args, output.status, output.error, output.out_dir)

    backend = [f"controller.backend={args.backend}"] if args.backend else []
    scenario = load_scenario(args.scenario, sets=[*args.sets, *backend], seed=args.seed)
    if args.driver == "loop" and scenario.controller.backend == "compiled":
        return _fail(f"{args.scenario}: controller.backend: compiled runs in the control callback only "
                     "(drop --driver loop or use backend: python)")
    out_dir = Path(args.out) if args.out else Path("runs") / scenario.name
    prepare_policies([scenario], args.scenario)
    show, close = _progress_printer(scenario.duration)
    loaded: list[float] = []
    live = _LiveOption(args) if args.live else None
    try:
        output = run_scenario(scenario, out_dir, driver=args.driver, progress=show,  # checks out_dir first
                              before_run=lambda: loaded.append(_load_tick(scenario)),
                              open_sinks=live.open if live else None)
    finally:
        close()
        if live:
            live.close()
    print(f"{scenario.name}: {output.result.status}")
    if loaded and loaded[0] > COMPILE_NOTICE_S:
        print(f"first run on this machine: the control tick was compiled in {loaded[0]:.0f} s before the "
              f"simulation (cached on disk from now on)")
    if scenario.controller.backend == "compiled":
        from twin.sim.compiled import compile_info

        info = compile_info()
        print(f"compiled callback: kernel {info['kernel_s']:.2f} s "
              f"({'disk cache' if info['kernel_from_cache'] else 'compiled, now cached'}), "
              f"mjData layout check {info['check_s']:.2f} s")
    print(_summary(output.metrics, out_dir))
    if output.earlier is not None:
        print(output.earlier.note())
    return _run_end(args, output.result.status, output.result.error, out_dir)


def _run_end(args, status: str, error: str | None, out_dir: Path) -> int:
    """The exit of ``run`` whose outputs are in ``out_dir``: a failed or interrupted run is one
    error line (status 3, 128 + N), a complete one draws its figures with ``--plot``."""
    if status == "failed":
        return _fail(f"{args.scenario}: run failed: {error} (log so far in {out_dir})", EXIT_RUN_FAILED)
    if status == "interrupted":
        return _fail(f"{error} (log so far in {out_dir})", interrupts.exit_status())
    if (late := interrupts.last_signal()) is not None:  # came while the complete outputs were put in place
        return _fail(f"{signal.Signals(late).name} arrived once the run was complete (all of it is in {out_dir})",
                     interrupts.exit_status())
    if getattr(args, "plot", False):
        return _plot_run(out_dir, out_dir / "plots", "png")
    return 0


class _LiveOption:
    """``run --live``: a Foxglove WebSocket stream of the log's channels (twin/apps/live_stream.py)."""

    def __init__(self, args) -> None:
        self.host, self.port, self.speed = args.live_host, args.live_port, args.live_speed
        self.stream = None

    def open(self, specs):
        from twin.apps.live_stream import LiveStream

        self.stream = LiveStream(specs, host=self.host, port=self.port, speed=self.speed)
        print(f"live: Foxglove WebSocket on {self.stream.url} (Open connection in Foxglove; layout "
              f"twin/io/foxglove_layout.json)", flush=True)
        return [self.stream.sink]

    def close(self) -> None:
        if self.stream is not None:
            self.stream.close()


COMPILE_NOTICE_S = 2.0
"""A tick that takes longer than this to load was compiled (the first run on a machine): say so."""


def _load_tick(scenario) -> float:
    """:func:`twin.pipeline.run.load_tick` (not for a learned policy: that would call it once more
    before its run), with a notice on a terminal once it has taken :data:`COMPILE_NOTICE_S`."""
    import threading

    from twin.sim.backends import load_tick

    if scenario.controller.type == "policy":
        return 0.0
    notice = threading.Timer(COMPILE_NOTICE_S, lambda: print(
        "aero2-twin: compiling the control tick for this machine (the first run only: about a minute "
        "on 2 cores; cached on disk after)", file=sys.stderr, flush=True))
    if sys.stderr.isatty():
        notice.start()
    try:
        return load_tick(scenario)
    finally:
        notice.cancel()


def _cmd_validate(args) -> int:
    from twin.config.scenario import load_scenario, load_yaml, scenario_to_yaml

    raw = load_yaml(args.scenario)
    from twin.config.fwmav_scenario import is_fwmav

    if is_fwmav(raw):  # plant.vehicle: fwmav (twin/apps/cli_fwmav.py)
        from twin.apps.cli_fwmav import cmd_validate_fwmav

        return cmd_validate_fwmav(args)
    if isinstance(raw, dict) and "controllers" in raw and "base" in raw and not args.sets:
        from twin.config.compare_spec import load_compare  # a compare file (aero2-twin compare)
        from twin.config.fwmav_compare_spec import is_fwmav_compare, load_fwmav_compare

        spec = (load_fwmav_compare if is_fwmav_compare(args.scenario) else load_compare)(args.scenario)
        print(f"{args.scenario}: valid compare file ({len(spec.scenarios)} controllers x {spec.trials} trials)")
        return 0
    if isinstance(raw, dict) and ("base" in raw or "scenario" in raw) and \
            any(k in raw for k in ("grid", "random", "trials")) and not args.sets:
        from twin.pipeline.sweep import default_executor  # a sweep file (aero2-twin sweep)
        from twin.config.sweep_spec import load_sweep

        spec, runs = load_sweep(args.scenario)
        print(f"{args.scenario}: valid sweep file ({len(runs)} runs; default executor {default_executor(runs)})")
        return 0
    scenario = load_scenario(args.scenario, sets=args.sets)
    if scenario.controller.backend == "compiled":
        from twin.config.capabilities import check_compilable

        check_compilable(scenario, args.scenario)  # one line: what has no compiled form
    if not args.quiet:
        print(scenario_to_yaml(scenario), end="")
    print(f"{args.scenario}: valid ({scenario.n_ticks} control ticks, {scenario.steps_per_tick} "
          f"physics step(s) per tick)")
    if getattr(scenario.controller, "runs_code", False):  # its form was checked, nothing was imported
        print(f"{args.scenario}: controller.policy {scenario.controller.policy!r} is code: run loads it only "
              "with --allow-code (or AERO2_TRUST_POLICIES=1)")
    return 0


def _cmd_linearize(args) -> int:
    from twin.plant.linearize import linearize
    from twin.plant.params import PARAMETER_SETS, get_params

    if args.params not in PARAMETER_SETS:
        return _fail(f"--params: expected one of {sorted(PARAMETER_SETS)}, got {args.params!r}")
    lin = linearize(get_params(args.params), stiffness_mode=args.stiffness)
    if args.json:
        print(json.dumps(lin.to_dict(), indent=2))
        return 0
    import numpy as np  # here, not at the top: the CLI's own import stays short (signals are handled after it)

    np.set_printoptions(precision=6, suppress=False, linewidth=120)
    print(f"parameter set {args.params}, stiffness {args.stiffness}, theta = psi = 0")
    for name, mj, an in (("A", lin.A_mujoco, lin.A_analytic), ("B", lin.B_mujoco, lin.B_analytic)):
        print(f"\n{name} from MuJoCo (finite differences):\n{mj}\n{name} analytic, eq. (3)-(4):\n{an}")
    print(f"\nlargest relative difference: {lin.max_rel_diff:.3e}")
    return 0


def _cmd_compare(args) -> int:
    """``compare``: the Aero 2's or the MAV's study (by its base scenario), written into a staged
    folder. A signal keeps the trials that finished (comparison.json ``status: interrupted``);
    one before any finished writes nothing. A dead compare's staging folder is removed first."""
    from twin.config.fwmav_compare_spec import is_fwmav_compare

    if (problem := _workers_problem(args.workers)) is not None:
        return _fail(problem)
    if is_fwmav_compare(args.file):  # a plant.vehicle: fwmav base (twin/apps/cli_fwmav.py)
        from twin.apps.cli_fwmav import fwmav_compare_table
        from twin.config.fwmav_compare_spec import load_fwmav_compare
        from twin.pipeline.fwmav_compare import run_fwmav_compare

        spec = load_fwmav_compare(args.file, trials=args.trials, backend=args.backend)

        def run(path: Path, show) -> dict:
            return run_fwmav_compare(spec, path, workers=args.workers, progress=show)

        table, unit, logs = fwmav_compare_table, "flights", ""
    else:
        from twin.config.compare_spec import load_compare
        from twin.pipeline.compare import run_compare

        spec = load_compare(args.file, trials=args.trials, backend=args.backend)
        if spec.trials * len(spec.scenarios) > MAX_COMPARE_RUNS:
            key = f"{args.file}: --trials" if args.trials is not None else args.file
            return _fail(f"{key}: {spec.trials} trials x {len(spec.scenarios)} controllers = "
                         f"{spec.trials * len(spec.scenarios)} runs; expected at most {MAX_COMPARE_RUNS}")
        prepare_policies(spec.scenarios.values(), args.file)

        def run(path: Path, show) -> dict:
            return run_compare(spec, path, workers=args.workers, progress=show, logs=args.logs)

        table, unit = _compare_table, "runs"
        logs = " (with every trial's log.mcap)" if args.logs else ""
    out_dir = Path(args.out) if args.out else Path("runs") / spec.name
    for stale in files.remove_dead_stages(out_dir, command="compare"):
        print(f"removed {stale}: the staging folder of a compare that was killed outright")
    total = spec.trials * len(spec.scenarios)
    done = [0]

    def show(res: dict) -> None:
        done[0] += 1
        _progress_write(f"\r  {done[0]}/{total} {unit} ({res['label']} trial {res['trial']}: {res['status']})   ")

    try:
        with staged_folder(out_dir) as stage:  # replaced whole when complete, or with the finished trials
            files.mark_folder(stage.path)  # the twin's own, even if this process is killed outright
            summary = run(stage.path, show)
            with interrupts.held(redeliver=False):
                stage.commit()
    except KeyboardInterrupt:
        if interrupts.last_signal() == signal.SIGPIPE:
            raise
        name = signal.Signals(interrupts.last_signal() or signal.SIGINT).name
        return _fail(f"interrupted by {name} before any trial finished: nothing written"
                     + (f" ({out_dir} left as it was)" if out_dir.exists() else ""), interrupts.exit_status())
    _end_progress_line()
    print("\n".join(table(spec, summary)))
    print(f"wrote {out_dir}/comparison.json, comparison.csv, boxplots.png, errors.png, runs/" + logs)
    if stage.earlier is not None:
        print(stage.earlier.note())
    if summary["status"] == "interrupted":
        return _fail(f"{summary['error']}; kept in {out_dir} (comparison.json: status interrupted)",
                     interrupts.exit_status())
    failed = sum(c["n_failed"] for c in summary["controllers"].values())
    if failed:
        return _fail(f"{args.file}: {failed} run(s) failed (see comparison.json)", EXIT_RUN_FAILED)
    if (late := interrupts.last_signal()) is not None:  # came while the complete outputs were written
        return _fail(f"{signal.Signals(late).name} arrived once the study was complete (all of it is in {out_dir})",
                     interrupts.exit_status())
    return 0


def _compare_table(spec, summary: dict) -> list[str]:
    """The lines ``compare`` prints for an Aero 2 study: per controller the mean +- std of its
    metrics (``n/a`` for a deviation of one trial) and its finished trials."""
    cols = [("rmse_deg.pitch", "RMSE pitch", 3), ("rmse_deg.yaw", "RMSE yaw", 3), ("control_effort_pooled", "effort V", 0),
            ("max_abs_voltage.front", "max|V| f", 1), ("saturation_fraction.front", "sat f", 3),
            ("chattering.front", "chat f V/s", 0), ("dominant_frequency_hz.pitch", "f_dom p Hz", 2),
            ("dominant_frequency_hz.yaw", "f_dom y Hz", 2)]
    width = max(len(lb) for lb in summary["controllers"]) + 2
    lines = [f"{spec.name}: {spec.trials} trials per controller, mean +- std",
             " " * width + "".join(f"{c[1]:>18}" for c in cols) + "   ok"]
    for label, c in summary["controllers"].items():
        cells = []
        for key, _, nd in cols:
            m = c["metrics"][key]
            std = f"{'n/a':<4}" if m["std"] is None else f"{m['std']:<4.{nd}f}"
            cells.append(f"{'-':>18}" if m["mean"] is None else f"{m['mean']:>10.{nd}f} +- {std}")
        lines.append(f"{label:<{width}}" + "".join(f"{x:>18}" for x in cells) + f"   {c['n_ok']}/{c['n_ok'] + c['n_failed']}")
    return lines



def _add_sweep_parser(sub) -> None:
    sw = sub.add_parser("sweep", help="many runs of a base scenario over grid/random axes: results.csv")
    sw.add_argument("file", help="sweep YAML file (base scenario + axes), see twin/config/sweep_spec.py")
    sw.add_argument("--out", default=None, help="output folder (default: runs/<sweep name>)")
    sw.add_argument("--executor", choices=("batch", "local", "ray"), default=None,
                    help="batch: the compiled callback on mujoco.batch, in --workers processes (default when "
                         "every run compiles); local: process pool, one run per task; ray: Ray tasks")
    _add_backend_flag(sw)
    sw.add_argument("--workers", type=int, default=None, help="threads / processes / Ray CPUs (default: cores)")
    sw.add_argument("--address", default=None, help="Ray cluster address (default: start a local Ray)")
    sw.add_argument("--resume", action="store_true", help="keep the runs already in --out, run the missing ones")
    sw.add_argument("--logs", action="store_true", help="also write each run's log.mcap and scenario.yaml")
    sw.add_argument("--plot", action="store_true", help="draw OUT/rmse_map.png over the first two axes")
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_trust_flags(sw)


def _cmd_sweep(args) -> int:
    from twin.pipeline.sweep import run_sweep
    from twin.pipeline.sweep_plot import plot_rmse_map
    from twin.config.sweep_spec import load_sweep

    loaded = load_sweep(args.file, backend=args.backend)
    spec = loaded[0]
    if args.plot and not loaded[1][0].params:
        return _fail(f"{args.file}: grid: --plot draws the RMSE over the grid and random axes; expected at "
                     "least one axis (the file has none)")
    out_dir = Path(args.out) if args.out else Path("runs") / spec.name
    if (problem := _workers_problem(args.workers)) is not None:
        return _fail(problem)
    if args.address:
        _check_ray_address(args.address)  # before anything is made
    prepare_policies([r.scenario for r in loaded[1] if r.scenario is not None], args.file)
    with resumed_folder(out_dir) if args.resume else staged_folder(out_dir) as stage:
        # replaced whole at the end (also when interrupted: the finished runs, for --resume)
        summary = run_sweep(args.file, out_dir if args.resume else stage.path, executor=args.executor,
                            workers=args.workers, address=args.address, resume=args.resume, logs=args.logs,
                            progress=not args.no_progress, loaded=loaded)
    if not args.resume and summary.table is not None:
        summary.table = out_dir / Path(summary.table).name
    print(f"{spec.name}: {summary.n_runs} runs on {summary.executor} ({summary.workers} workers): "
          f"{summary.ran} ran ({summary.ok} ok, {summary.failed} failed), {summary.skipped} already done")
    if summary.ran:
        print(f"simulated {summary.simulated_s:.4g} s in {summary.wall_s:.2f} s "
              f"({summary.throughput:.3g}x real time)")
    print(f"wrote {summary.table}, {out_dir}/runs/<id>/metrics.json")
    if not args.resume and stage.earlier is not None:
        print(stage.earlier.note())
    if args.plot and summary.table is not None:
        print(f"wrote {plot_rmse_map(summary.table, out_dir / 'rmse_map.png')}")
        files.add_to_run(out_dir / "rmse_map.png")
    if summary.interrupted:
        return _fail(f"interrupted: {out_dir} holds the finished runs (--resume runs the rest)",
                     interrupts.exit_status())
    if summary.failed:
        return _fail(f"{args.file}: {summary.failed} run(s) failed (see {summary.table})", EXIT_RUN_FAILED)
    return 0


RAY_CONNECT_TIMEOUT_S = 3.0   # TCP connection to the address
RAY_PROBE_TIMEOUT_S = 10.0    # ray.init(address) in a child process, Ray's import included
_RAY_PROBE = "import sys, ray; ray.init(address=sys.argv[1], log_to_driver=False); ray.shutdown()"


def _check_ray_address(address: str) -> None:
    """Refuse, within seconds and before anything is made, a Ray address (``HOST:PORT`` or
    ``ray://HOST:PORT``) that does not answer as a Ray cluster: first a TCP connection
    (:data:`RAY_CONNECT_TIMEOUT_S`), then ``ray.init`` in a child process that is stopped
    after :data:`RAY_PROBE_TIMEOUT_S` (Ray itself retries for about 80 s).
    ``auto``/``local`` are Ray's own look-ups and are not probed."""
    import socket
    import subprocess

    if address in ("auto", "local"):
        return
    hostport = address.split("://", 1)[-1]
    host, _, port = hostport.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ScenarioError("--address", "", f"expected HOST:PORT or ray://HOST:PORT, got {address!r}")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=RAY_CONNECT_TIMEOUT_S).close()
    except OSError as err:
        reason = "timed out" if isinstance(err, TimeoutError) else (err.strerror or str(err))
        raise ScenarioError("--address", "", f"cannot reach the Ray cluster at {address} ({reason}, "
                                             f"{RAY_CONNECT_TIMEOUT_S:g} s allowed)") from None
    proc = subprocess.Popen([sys.executable, "-c", _RAY_PROBE, address], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True)
    try:
        _, err = proc.communicate(timeout=RAY_PROBE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        err = None
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, 9)
            proc.wait()
    if err is None or proc.returncode != 0:
        why = f"no answer within {RAY_PROBE_TIMEOUT_S:g} s" if err is None else \
            (err.decode(errors="replace").strip().splitlines() or ["ray.init failed"])[-1][:160]
        raise ScenarioError("--address", "", f"{address} does not answer as a Ray cluster ({why})")


def _add_live_flags(parser) -> None:
    """``--live`` and its options: the log's channels streamed to Foxglove (twin/apps/live_stream.py)."""
    parser.add_argument("--live", action="store_true",
                        help="also stream the log's channels to Foxglove over a WebSocket while running")
    parser.add_argument("--live-host", default="127.0.0.1", help="interface of the stream (default: loopback only)")
    parser.add_argument("--live-port", type=int, default=8765, help="TCP port of the stream (default 8765)")
    parser.add_argument("--live-speed", type=float, default=1.0,
                        help="simulated seconds per wall second of the stream (default 1: real time; 0: unpaced)")


def _add_sink_parsers(sub) -> None:
    view = sub.add_parser("view", help="web viewer of logs (viser): 3D pose, timeline, plots; --live runs a scenario")
    view.add_argument("paths", nargs="+", metavar="LOG_OR_RUN_DIR",
                      help="run folders or log.mcap files (the others are ghosts); with --live, one scenario YAML")
    view.add_argument("--live", action="store_true", help="run the scenario in real time with sliders")
    view.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY.PATH=VALUE",
                      help="with --live: override a scenario key; repeatable")
    view.add_argument("--host", default="127.0.0.1", help="interface to bind (default: loopback only)")
    view.add_argument("--port", type=int, default=8080, help="TCP port (default 8080; the next free one if taken)")
    view.add_argument("--foxglove-port", type=int, default=None,
                      help="with --live: also stream the run's channels to Foxglove on this port (on --host)")

    ren = sub.add_parser("render", help="MP4 video of a logged run (off-screen MuJoCo, EGL or OSMesa)")
    ren.add_argument("path", metavar="LOG_OR_RUN_DIR")
    ren.add_argument("--out", required=True, help="output .mp4 file")
    ren.add_argument("--fps", type=float, default=30.0, help="frames per second of the video (default 30)")
    ren.add_argument("--width", type=int, default=1280, help="frame width, px (even; default 1280)")
    ren.add_argument("--height", type=int, default=720, help="frame height, px (even; default 720)")
    ren.add_argument("--camera", default=None, help="scene camera: front, side, iso (default), top; "
                     "a MAV flight: chase (default), side, room")
    ren.add_argument("--speed", type=float, default=1.0, help="simulated seconds per video second (default 1)")
    ren.add_argument("--no-overlay", action="store_true", help="no text overlay")

    plo = sub.add_parser("plot", help="Fellag & Belhocine's Figs. 4-8 of a logged run (png or pdf)")
    plo.add_argument("path", metavar="LOG_OR_RUN_DIR")
    plo.add_argument("--out", default=None, help="output folder (default: <run folder>/plots)")
    plo.add_argument("--format", dest="fmt", choices=("png", "pdf"), default="png")


def _check_port(port: int) -> None:
    if not 0 < port < 65536:
        raise ScenarioError("--port", "", f"expected 1-65535, got {port}")


def _check_view_host(host: str) -> None:
    """Refuse a host the viewer cannot bind (within about a second); warn beyond loopback."""
    from twin.apps.viewer_server import check_host

    try:
        warning = check_host(host)
    except ValueError as err:
        raise ScenarioError("--host", "", f"{host!r}: {err}") from None
    if warning:
        print(f"aero2-twin: warning: {warning}", file=sys.stderr)


def _cmd_view(args) -> int:
    _check_port(args.port)
    _check_view_host(args.host)  # before the logs load
    if args.live:
        from twin.apps.viewer_live import serve_live
        from twin.config.scenario import load_scenario

        if len(args.paths) != 1:
            return _fail("view --live: expected one scenario YAML file")
        prepare_policies([load_scenario(args.paths[0], sets=args.sets)], args.paths[0])
        serve_live(args.paths[0], sets=args.sets, host=args.host, port=args.port, foxglove_port=args.foxglove_port)
        return 0
    from twin.io.fwmav_replay import is_fwmav_log

    mav = [is_fwmav_log(p) for p in args.paths]
    if any(mav):  # four-wing MAV flights (twin/apps/viewer_fwmav.py)
        if not all(mav):
            other = args.paths[mav.index(False)]
            return _fail(f"{other}: expected a MAV flight log like {args.paths[mav.index(True)]} (one vehicle per page)")
        from twin.apps.viewer_fwmav import serve_fwmav_logs as serve_logs
    else:
        from twin.apps.viewer import serve_logs
    serve_logs(args.paths, host=args.host, port=args.port)
    return 0


def _cmd_render(args) -> int:
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco's GL modules load
    from twin.apps.render import RenderError, render_video
    from twin.io.fwmav_replay import is_fwmav_log, load_fwmav_replay
    from twin.io.replay import load_replay

    replay = load_fwmav_replay(args.path) if is_fwmav_log(args.path) else load_replay(args.path)
    start = time.perf_counter()

    def progress(done: int, total: int) -> None:
        if done == total or done % 10 == 0:
            bar = "#" * int(30 * done / total)
            rate = done / max(time.perf_counter() - start, 1e-9)
            _progress_write(f"\r  rendering [{bar:<30}] {done}/{total} frames ({rate:.0f} fps)")

    try:
        stats = render_video(replay, args.out, fps=args.fps, width=args.width, height=args.height,
                             camera=args.camera, speed=args.speed, overlay=not args.no_overlay,
                             progress=progress, warn=lambda msg: print(f"aero2-twin: {msg}", file=sys.stderr))
    except RenderError as err:
        return _fail(str(err))
    finally:
        _end_progress_line()
    print(f"wrote {stats.path}: {stats.frames} frames {stats.width}x{stats.height} at {stats.fps:g} fps "
          f"({stats.frames_per_second:.1f} frames/s rendered, MUJOCO_GL={stats.backend})")
    return 0


def _plot_run(path, out_dir, fmt: str) -> int:
    from twin.io.fwmav_replay import is_fwmav_log
    from twin.io.replay import resolve_log

    if is_fwmav_log(path):  # a four-wing MAV flight (twin/analysis/fwmav_plots.py)
        from twin.analysis.fwmav_plots import write_fwmav_figures as write_figures
        from twin.io.fwmav_replay import load_fwmav_replay as load_replay
    else:
        from twin.analysis.plots import write_figures
        from twin.io.replay import load_replay
    replay = load_replay(path)
    out = Path(out_dir) if out_dir else resolve_log(path).parent / "plots"
    try:
        paths = write_figures(replay, out, fmt=fmt)
    except OutputError:  # an existing figure the twin did not write: its own line
        raise
    except OSError as err:
        return _fail(f"--out {out}: cannot write the figures ({err.strerror or err})")
    files.add_to_run(out)  # a run's plots/: part of that run from now on
    print(f"wrote {len(paths)} figures to {out}/: " + ", ".join(p.name for p in paths))
    return 0


def _cmd_plot(args) -> int:
    return _plot_run(args.path, args.out, args.fmt)


COMMANDS = {"run": _cmd_run, "validate": _cmd_validate, "linearize": _cmd_linearize, "compare": _cmd_compare}
COMMANDS["sweep"] = _cmd_sweep
COMMANDS.update(view=_cmd_view, render=_cmd_render, plot=_cmd_plot)
COMMANDS["analyze"] = cmd_analyze
COMMANDS.update(cli_rig.COMMANDS)


def _note_inputs(args: argparse.Namespace) -> None:
    """Every path given on the command line (but ``--out``) is an input: no output folder holding one is replaced."""
    for key, value in vars(args).items():
        for item in value if isinstance(value, list) else [value]:
            if key != "out" and isinstance(item, str) and item and os.path.lexists(item):
                files.note_input(item)


def _stdout_failed(err: StdoutError) -> int:
    """stdout could not take the output: a closed pipe (``| head -1``) ends quietly with 141,
    anything else (a full disk, ``>/dev/full``) is one line naming stdout, status 1."""
    silence_stdout()
    if err.broken_pipe:
        return EXIT_BROKEN_PIPE
    why = "no space left on the device" if files.no_space(err) else (err.strerror or str(err))
    return _fail(f"stdout: cannot write the command's output ({why})", EXIT_UNEXPECTED)


def _os_error(err: OSError) -> int:
    where = f"{err.filename}: " if getattr(err, "filename", None) else ""
    why = "no space left on the device" if files.no_space(err) else (err.strerror or str(err))
    return _fail(f"{where}{why}")


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command (``argv``: the arguments after the program name; default
    ``sys.argv[1:]``); its exit status. The signal handlers it installs are undone when it
    returns."""
    previous = interrupts.install()  # SIGTERM, SIGHUP, ... stop a run like Ctrl-C: what ran is written
    try:
        return _command(argv)
    finally:
        interrupts.restore(previous)


def _command(argv: Sequence[str] | None) -> int:
    try:
        args = build_parser().parse_args(argv)
        if args.command == "view":
            signal.signal(signal.SIGPIPE, signal.SIG_IGN)  # its sockets handle a closed connection themselves
        files.set_invocation(args.command, ["aero2-twin", *(sys.argv[1:] if argv is None else argv)],
                             force=getattr(args, "force", False))
        _note_inputs(args)
        if getattr(args, "allow_code", False):
            from controllers.policy import allow_code

            allow_code()
        gl = os.environ.get("MUJOCO_GL", "").strip().lower()
        if gl not in MUJOCO_GL_VALUES:  # else importing mujoco fails
            return _fail(f"MUJOCO_GL={gl}: expected one of {', '.join(v for v in MUJOCO_GL_VALUES if v)} "
                         "(environment variable)")
        if not gl and args.command in NO_GL_COMMANDS:
            os.environ["MUJOCO_GL"] = "disable"  # import mujoco loads no OpenGL library (glfw: 0.1-0.4 s)
        code = COMMANDS[args.command](args)
        sys.stdout.flush()  # here: a full stdout is one line, not an error at exit
        return code
    except (ScenarioError, OutputError) as err:
        return _fail(str(err))
    except StdoutError as err:
        return _stdout_failed(err)
    except KeyboardInterrupt:
        if interrupts.last_signal() == signal.SIGPIPE:  # sent by the kernel or by kill: quiet
            silence_stdout()
            return EXIT_BROKEN_PIPE
        signum = interrupts.last_signal()  # Ctrl-C is plain "interrupted"; another signal is named
        named = "" if signum in (None, signal.SIGINT) else f" by {signal.Signals(signum).name}"
        return _fail(f"interrupted{named}", interrupts.exit_status())
    except MemoryError:
        return _fail("out of memory (try a shorter duration or fewer runs)")
    except OSError as err:
        return _os_error(err)
    except Exception as err:  # noqa: BLE001 - a bug: one line, the traceback on request
        if os.environ.get("AERO2_TWIN_TRACEBACK"):
            raise
        message = " ".join(str(err).split())[:300]
        return _fail(f"unexpected {type(err).__name__}: {message} (AERO2_TWIN_TRACEBACK=1 shows where)",
                     EXIT_UNEXPECTED)
    finally:
        with contextlib.suppress(OSError, ValueError):
            _end_progress_line()


def entry() -> None:
    """The console script and ``python -m twin``: ``sys.exit(main())``."""
    open_standard_streams()
    sys.exit(main())
