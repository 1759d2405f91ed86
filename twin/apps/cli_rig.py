"""``aero2-twin replay | identify | excite``: the twin against measurements of a real rig.

* ``replay DATA --params SET_OR_FILE --out DIR [--window SECONDS]``: open-loop replay of a
  measured experiment, and a k-step prediction in windows started from the measured state
  (twin/analysis/replay_measured.py): replay.json, replay.png, log.mcap. ``--closed-loop
  SCENARIO`` also runs that scenario's controller on the twin against the recorded reference
  (twin/analysis/replay_closed_loop.py); a policy controller needs ``--allow-code``.
* ``identify DATA [DATA ...] --out DIR [--validate HELD_OUT ...] [--params BASE] [--fit NAMES]
  [--fix NAMES] [--bounds NAME=LO:HI,...] [--window SECONDS]``: fit the rig parameters to
  experiments and steady-state tables (twin/analysis/identify.py).
* ``excite SCENARIO --out FILE.csv``: the voltage program of an ``open_loop`` scenario as CSV
  (``t, front_V, back_V`` at the controller rate) to play on the rig.

DATA is a .csv, a QUARC .mat or a twin .mcap log (or run folder); ``--columns`` and
``--angle-unit`` say how to read it (twin/io/measured.py); for ``identify`` also a steady-state
table (a .csv with a ``volts`` column, twin/io/steady.py). Both commands read volts up to
+-30 V and clip beyond the amplifier's +-24 V, saying so. A twin that diverges exits 3 with one
line naming the time; nothing is written then.
"""

from __future__ import annotations

import sys
from pathlib import Path

from twin.core.files import staged_folder

__all__ = ["add_parsers", "COMMANDS"]


def _data_options(p) -> None:
    p.add_argument("--columns", default=None, metavar="NAME=COL,...",
                   help="the file's names (CSV) or row numbers (.mat) of t, front_V, back_V, pitch, yaw, ...")
    p.add_argument("--angle-unit", choices=("rad", "deg"), default="rad",
                   help="unit of the angles (deg: degrees and deg/s); default rad")
    p.add_argument("--timestep", type=float, default=0.001, help="physics step of the twin, s (default 0.001)")


def add_parsers(sub) -> None:
    rep = sub.add_parser("replay", help="replay measured voltages open loop on the twin: replay.json/.png, log.mcap")
    rep.add_argument("data", help="experiment: .csv, QUARC .mat, or a twin log.mcap / run folder")
    rep.add_argument("--params", default="quanser_aero_rig", help="parameter set name or params.yaml "
                                                                   "(default quanser_aero_rig)")
    rep.add_argument("--out", required=True, help="output folder")
    rep.add_argument("--window", type=float, default=None, metavar="SECONDS",
                     help="also predict in windows of SECONDS, each from the measured state (k-step prediction)")
    rep.add_argument("--closed-loop", default=None, metavar="SCENARIO",
                     help="also run SCENARIO's controller on the twin against the recorded reference "
                          "(ref_pitch / ref_yaw columns, else the scenario's) and compare closed-loop responses")
    rep.add_argument("--allow-code", action="store_true",
                     help="load the policy a --closed-loop scenario names (imports a Python module or "
                          "unpickles an SB3 zip): only for files you trust")
    _data_options(rep)

    idf = sub.add_parser("identify", help="fit the rig parameters to experiments (mujoco.rollout, scipy least squares): params.yaml, "
                                          "identify.json, figures, report")
    idf.add_argument("data", nargs="+", help="experiments: .csv, QUARC .mat, twin logs, steady-state tables")
    idf.add_argument("--out", required=True, help="output folder")
    idf.add_argument("--validate", nargs="+", default=[], metavar="HELD_OUT",
                     help="held-out experiments: replayed with the fitted set, not fitted")
    idf.add_argument("--params", default="quanser_aero_rig", help="base parameter set or params.yaml")
    idf.add_argument("--fit", default=None, metavar="NAMES", help="comma-separated parameters to fit "
                                                                 "(default: the default rig set)")
    idf.add_argument("--fix", default=None, metavar="NAMES", help="comma-separated parameters to leave out of the fit")
    idf.add_argument("--bounds", default=None, metavar="NAME=LO:HI,...",
                     help="multiplier bounds per parameter (default 0.2:5)")
    idf.add_argument("--window", type=float, default=5.0, metavar="SECONDS",
                     help="multiple-shooting window, s (default 5; 0: whole records, open loop)")
    idf.add_argument("--starts", default=None, help="multi-start count (default 3, at most 50)")
    idf.add_argument("--no-figures", action="store_true", help="skip the per-experiment figures")
    _data_options(idf)

    exc = sub.add_parser("excite", help="export an open_loop scenario's voltage program as CSV to play on the rig")
    exc.add_argument("scenario", help="scenario YAML with controller.type: open_loop")
    exc.add_argument("--out", required=True, help="output .csv file")
    exc.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY.PATH=VALUE")


def _fail(message: str, code: int = 2) -> int:
    print(f"aero2-twin: error: {message}", file=sys.stderr)
    return code


def _warn(message: str) -> None:
    print(f"aero2-twin: warning: {message}", file=sys.stderr)


def _read_all(paths, args):
    from twin.io.measured import parse_columns, read_measurement

    columns = parse_columns(args.columns)
    return [read_measurement(p, columns=columns, angle_unit=args.angle_unit) for p in paths]


def _check_timestep(args) -> str | None:
    """The one-line problem of --timestep or --out, else None."""
    if not 1e-5 <= args.timestep <= 0.01:
        return f"--timestep: expected a step in [1e-05, 0.01] s, got {args.timestep}"
    if Path(args.out).exists() and not Path(args.out).is_dir():
        return f"--out {args.out}: expected a folder, found a file"
    return None


def _clipping(measurements, v_max: float) -> None:
    from twin.analysis.replay_measured import clipped_samples

    for m in measurements:
        for motor, n in clipped_samples(m, v_max).items():
            _warn(f"{m.source}: {motor}: {n} samples beyond +-{v_max:g} V are clipped to it (the amplifier's limit)")


def _closed_loop(measurement, args):
    """The closed-loop replay of ``--closed-loop SCENARIO`` (None without it); ScenarioError
    for a scenario that cannot be used, or a policy without ``--allow-code``."""
    if args.closed_loop is None:
        return None
    from twin.analysis.replay_closed_loop import closed_loop_scenario, run_closed_loop
    from twin.apps.policy_trust import prepare_policies

    scenario, source = closed_loop_scenario(measurement, args.closed_loop, args.params)
    prepare_policies([scenario], args.closed_loop)
    return run_closed_loop(measurement, scenario, args.closed_loop, source)


def _cmd_replay(args) -> int:
    from twin.analysis.replay_measured import replay
    from twin.analysis.segments import Diverged
    from twin.plant.params import resolve_params

    if (problem := _check_timestep(args)) is not None:
        return _fail(problem)
    measurement, = _read_all([args.data], args)
    try:
        v_max = resolve_params(args.params)[0].v_max
    except ValueError as err:
        return _fail(f"--params: {err}")
    _clipping([measurement], v_max)
    try:
        closed = _closed_loop(measurement, args)  # before the folder: bad input writes nothing
        with staged_folder(args.out) as stage:  # replaced whole when complete, as run/compare/sweep
            result = replay(measurement, args.params, stage.path, timestep=args.timestep, window_s=args.window,
                            closed_loop=closed)
    except Diverged as err:
        return _fail(str(err), 3)
    s = result.summary
    for axis, rmse in s["rmse_rad"].items():
        fit = s["fit_percent"][axis]
        print(f"{axis}: RMS error {rmse:.4f} rad over a measured range of {s['range_rad'][axis]:.3f} rad"
              + (f", fit {fit:.1f} %" if fit is not None else ""))
    for ch, rmse in s["rmse_rad_s"].items():
        print(f"{ch}: RMS error {rmse:.3f} rad/s" + (f", fit {s['fit_percent'][ch]:.1f} %"
                                                     if s["fit_percent"][ch] is not None else ""))
    if "windowed" in s:
        w = s["windowed"]
        cells = ", ".join(f"{a} {v:.4f} rad" for a, v in w["rmse_rad"].items())
        print(f"{w['n_windows']} windows of {w['window_s']:g} s from the measured state: RMS {cells}")
    if "closed_loop" in s:
        c = s["closed_loop"]
        cells = ", ".join(f"{a} {v:.4f} rad" for a, v in c["rmse_rad"].items())
        volts = ", ".join(f"{k} {v:.3f} V" for k, v in c["rmse_volts"].items())
        refs = ", ".join(f"{a} from the {src}" for a, src in c["reference_source"].items())
        print(f"closed loop ({c['controller']}, reference: {refs}): RMS {cells}; {volts}")
    if s["not_predicted"]:
        print(f"not predicted by this model (Table 1 has no rotor speed): {', '.join(s['not_predicted'])}")
    print(f"simulated {s['duration_s']:.1f} s in {s['simulate_s']:.3f} s; wrote {args.out}/replay.json, "
          "replay.png, log.mcap")
    return 0


def _names(text: str | None) -> list[str] | None:
    return None if text is None else [n.strip() for n in text.split(",") if n.strip()]


def _starts(text: str | None) -> int | None | str:
    """--starts as a number, or the one-line problem (a string)."""
    from twin.analysis.identify import MAX_STARTS

    if text is None:
        return None
    try:
        n = int(text)
    except ValueError:
        return f"--starts: expected a whole number, got {text[:40]!r}"
    if not 1 <= n <= MAX_STARTS:
        return f"--starts: expected 1 to {MAX_STARTS}, got {text[:40]}"
    return n


def _cmd_identify(args) -> int:
    from twin.analysis.identify import AllStartsFailed, identify, parse_bounds
    from twin.analysis.segments import Diverged
    from twin.io.steady import is_steady_table, read_steady_table
    from twin.plant.params import resolve_params

    if (problem := _check_timestep(args)) is not None:
        return _fail(problem)
    starts = _starts(args.starts)
    if isinstance(starts, str):
        return _fail(starts)
    if not (args.window >= 0):  # NaN too
        return _fail(f"--window: expected seconds >= 0, got {args.window}")
    bounds = parse_bounds(args.bounds)
    tables = [read_steady_table(p) for p in args.data if is_steady_table(p)]
    measurements = _read_all([p for p in args.data if not is_steady_table(p)], args)
    held_out = _read_all(args.validate, args)
    try:
        v_max = resolve_params(args.params)[0].v_max
    except ValueError as err:
        return _fail(f"--params: {err}")
    _clipping(measurements + held_out, v_max)
    try:
        with staged_folder(args.out) as stage:  # replaced whole when complete, as run/compare/sweep
            result = identify(measurements, stage.path, tables=tables, validate=held_out, base=args.params,
                              fit=_names(args.fit), fix=_names(args.fix), bounds=bounds, starts=starts,
                              timestep=args.timestep, window_s=args.window or None, figures=not args.no_figures,
                              echo=lambda msg: print(msg, file=sys.stderr), name=f"identified_{Path(args.out).name}")
    except (Diverged, AllStartsFailed) as err:
        return _fail(str(err), 3)
    summary = result.summary
    for warning in summary["warnings"]:
        _warn(warning)
    explains = summary["model_explains_data"]
    print(f"{'parameter':<14} {'identified':>10} {'base':>11} {'fitted':>11}   95 % interval")
    for name, p in summary["parameters"].items():
        if p["reason"] and p["reason"].startswith("not free"):
            continue
        iv = p["interval_95"]
        cell = f"[{iv[0]:.4g}, {iv[1]:.4g}]" if explains or not p["identified"] else "(model mismatch: see warnings)"
        print(f"{name:<14} {'yes' if p['identified'] else 'no':>10} {p['initial']:>11.4g} {p['fitted']:>11.4g}   {cell}")
    print(f"not free (left at the base set): {', '.join(summary['not_free'])}")
    for kind, rows in (("in sample", summary["experiments"]), ("held out", summary["validation"])):
        for exp in rows:
            cells = ", ".join(f"{ch} {exp['rmse_open_loop_base'].get(ch, float('nan')):.4f} -> "
                              f"{exp['rmse_open_loop_fitted'].get(ch, float('nan')):.4f}"
                              for ch in exp["channels"] if ch in exp.get("rmse_open_loop_fitted", {}))
            windowed = exp.get("rmse_windowed_fitted")
            extra = ("; windowed " + ", ".join(f"{ch} {v:.4f}" for ch, v in windowed.items())) if windowed else ""
            print(f"{kind} {exp['name']}: open-loop RMS {cells}{extra}")
    print(f"cost {summary['cost_over_noise_floor']:.3g} x the noise floor; fitted in {summary['wall_s']:.1f} s "
          f"({summary['evaluations']} rollouts); wrote {args.out}/params.yaml, identify.json, report.md"
          + ("" if args.no_figures else ", experiment_*.png"))
    return 0


def _cmd_excite(args) -> int:
    import numpy as np

    from twin.config.scenario import load_scenario
    from twin.core.files import add_to_run, check_output_file, write_atomic

    scenario = load_scenario(args.scenario, sets=args.sets)
    if scenario.controller.type != "open_loop":
        return _fail(f"{args.scenario}: controller.type: expected open_loop, got {scenario.controller.type!r}")
    out = Path(args.out)
    if out.suffix.lower() != ".csv":
        return _fail(f"--out {out}: expected a .csv file")
    if out.parent and not out.parent.exists():
        return _fail(f"--out {out}: the folder {out.parent} does not exist")
    check_output_file(out)  # an existing CSV is replaced only when a run's marker lists it, or with --force
    times = np.arange(scenario.n_ticks) * scenario.control_period
    front, back = (p.sample(times) for p in scenario.controller.programs())
    lines = ["t,front_V,back_V"] + [f"{t:.6f},{f:.6f},{b:.6f}" for t, f, b in zip(times, front, back)]
    write_atomic(out, "\n".join(lines) + "\n")
    add_to_run(out)  # a program inside a run folder: part of that run, replaceable without --force
    print(f"wrote {out}: {len(times)} samples at {1 / scenario.control_period:g} Hz, "
          f"|V| <= {max(np.abs(front).max(), np.abs(back).max()):.2f} V")
    return 0


COMMANDS = {"replay": _cmd_replay, "identify": _cmd_identify, "excite": _cmd_excite}
