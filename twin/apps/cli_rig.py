"""``aero2-twin replay | identify | excite``: the twin against measurements of a real rig.

* ``replay DATA --params SET_OR_FILE --out DIR``: open-loop replay of a measured experiment
  (twin/analysis/replay_measured.py): replay.json, replay.png, log.mcap.
* ``identify DATA [DATA ...] --out DIR [--params BASE] [--fit NAMES] [--fix NAMES]``: fit the
  rig parameters to experiments with mujoco.sysid (twin/analysis/identify.py).
* ``excite SCENARIO --out FILE.csv``: the voltage program of an ``open_loop`` scenario as CSV
  (``t, front_V, back_V`` at the controller rate) to play on the rig.

DATA is a .csv, a QUARC .mat or a twin .mcap log (or run folder); ``--columns`` and
``--angle-unit`` say how to read it (twin/io/measured.py).
"""

from __future__ import annotations

import json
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
    _data_options(rep)

    idf = sub.add_parser("identify", help="fit the rig parameters to experiments (mujoco.sysid): params.yaml, "
                                          "identify.json, figures, report")
    idf.add_argument("data", nargs="+", help="experiments: .csv, QUARC .mat, twin logs")
    idf.add_argument("--out", required=True, help="output folder")
    idf.add_argument("--params", default="quanser_aero_rig", help="base parameter set or params.yaml")
    idf.add_argument("--fit", default=None, metavar="NAMES", help="comma-separated parameters to fit "
                                                                 "(default: the default rig set)")
    idf.add_argument("--fix", default=None, metavar="NAMES", help="comma-separated parameters to leave out of the fit")
    idf.add_argument("--starts", type=int, default=None, help="multi-start count (default: see identify.py)")
    idf.add_argument("--no-report", action="store_true", help="skip the sysid HTML report")
    _data_options(idf)

    exc = sub.add_parser("excite", help="export an open_loop scenario's voltage program as CSV to play on the rig")
    exc.add_argument("scenario", help="scenario YAML with controller.type: open_loop")
    exc.add_argument("--out", required=True, help="output .csv file")
    exc.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY.PATH=VALUE")


def _fail(message: str, code: int = 2) -> int:
    print(f"aero2-twin: error: {message}", file=sys.stderr)
    return code


def _read_all(paths, args):
    from twin.io.measured import parse_columns, read_measurement

    columns = parse_columns(args.columns)
    return [read_measurement(p, columns=columns, angle_unit=args.angle_unit) for p in paths]


def _check_timestep(args) -> str | None:
    """The one-line problem of --timestep or --out, else None."""
    if not 0 < args.timestep <= 0.01:
        return f"--timestep: expected a step in (0, 0.01] s, got {args.timestep}"
    if Path(args.out).exists() and not Path(args.out).is_dir():
        return f"--out {args.out}: expected a folder, found a file"
    return None


def _cmd_replay(args) -> int:
    from twin.analysis.replay_measured import replay

    if (problem := _check_timestep(args)) is not None:
        return _fail(problem)
    measurement, = _read_all([args.data], args)
    with staged_folder(args.out) as stage:  # replaced whole when complete, as run/compare/sweep
        result = replay(measurement, args.params, stage.path, timestep=args.timestep)
    s = result.summary
    for axis, rmse in s["rmse_rad"].items():
        print(f"{axis}: RMS error {rmse:.4f} rad over a measured range of {s['range_rad'][axis]:.3f} rad, "
              f"fit {s['fit_percent'][axis]:.1f} %")
    for ch, rmse in s["rmse_rad_s"].items():
        print(f"{ch}: RMS error {rmse:.3f} rad/s, fit {s['fit_percent'][ch]:.1f} %")
    if s["not_predicted"]:
        print(f"not predicted by this model (Table 1 has no rotor speed): {', '.join(s['not_predicted'])}")
    print(f"simulated {s['duration_s']:.1f} s in {s['simulate_s']:.3f} s; wrote {args.out}/replay.json, "
          "replay.png, log.mcap")
    return 0


def _names(text: str | None) -> list[str] | None:
    return None if text is None else [n.strip() for n in text.split(",") if n.strip()]


def _cmd_identify(args) -> int:
    from twin.analysis.identify import identify

    if (problem := _check_timestep(args)) is not None:
        return _fail(problem)
    if args.starts is not None and args.starts < 1:
        return _fail(f"--starts: expected a positive number, got {args.starts}")
    measurements = _read_all(args.data, args)
    with staged_folder(args.out) as stage:  # replaced whole when complete, as run/compare/sweep
        result = identify(measurements, stage.path, base=args.params, fit=_names(args.fit), fix=_names(args.fix),
                          starts=args.starts, timestep=args.timestep, report=not args.no_report,
                          echo=lambda msg: print(msg, file=sys.stderr), name=f"identified_{Path(args.out).name}")
    summary = result.summary
    for warning in summary["warnings"]:
        print(f"aero2-twin: warning: {warning}", file=sys.stderr)
    print(f"{'parameter':<10} {'initial':>12} {'fitted':>12} {'95 % interval':>26}")
    for name, p in summary["parameters"].items():
        lo, hi = p["interval_95"]
        print(f"{name:<10} {p['initial']:>12.5g} {p['fitted']:>12.5g}   [{lo:.5g}, {hi:.5g}]")
    for exp in summary["experiments"]:
        cells = ", ".join(f"{a} {exp['rmse_before'][a]:.4f} -> {exp['rmse_after'][a]:.4f}" for a in exp["rmse_after"])
        print(f"{exp['name']}: RMS {cells}")
    print(f"fitted in {summary['wall_s']:.1f} s ({summary['evaluations']} residual evaluations); "
          f"wrote {args.out}/params.yaml, identify.json, overlay_*.png" + ("" if args.no_report else ", report/"))
    return 0


def _cmd_excite(args) -> int:
    import numpy as np

    from twin.config.scenario import load_scenario
    from twin.core.files import write_atomic

    scenario = load_scenario(args.scenario, sets=args.sets)
    if scenario.controller.type != "open_loop":
        return _fail(f"{args.scenario}: controller.type: expected open_loop, got {scenario.controller.type!r}")
    out = Path(args.out)
    if out.suffix.lower() != ".csv":
        return _fail(f"--out {out}: expected a .csv file")
    if out.parent and not out.parent.exists():
        return _fail(f"--out {out}: the folder {out.parent} does not exist")
    times = np.arange(scenario.n_ticks) * scenario.control_period
    front, back = (p.sample(times) for p in scenario.controller.programs())
    lines = ["t,front_V,back_V"] + [f"{t:.6f},{f:.6f},{b:.6f}" for t, f, b in zip(times, front, back)]
    write_atomic(out, "\n".join(lines) + "\n")
    print(f"wrote {out}: {len(times)} samples at {1 / scenario.control_period:g} Hz, "
          f"|V| <= {max(np.abs(front).max(), np.abs(back).max()):.2f} V")
    return 0


COMMANDS = {"replay": _cmd_replay, "identify": _cmd_identify, "excite": _cmd_excite}
