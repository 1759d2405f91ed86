"""``aero2-twin analyze {stability,poles,limit-cycle}``: Park, Kim & Suk's analyses on the Aero 2 twin.

* ``stability``: twin/analysis/stability_report.py (eqs. 29, 36-39, Fig. 5, a twin sweep);
* ``poles``: twin/analysis/poles.py (Fig. 7 phase portraits from twin runs);
* ``limit-cycle``: twin/analysis/limit_cycle.py (describing-function prediction of the
  STA / 3-STA oscillation under the motor lag, against the twin).

Each writes its figure and JSON to ``--out`` (default ``runs/analyze_<what>``) and prints a
summary (``--json``: the JSON). Bad arguments: one line, exit 2.
"""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["add_analyze_parser", "cmd_analyze"]


def _poles_arg(text: str):
    from twin.analysis.stability_report import ANALYSIS_POLE_SETS

    if text in ANALYSIS_POLE_SETS:
        return text
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise ValueError(f"--poles: expected a set name ({', '.join(ANALYSIS_POLE_SETS)}) or "
                         f"comma-separated numbers, got {text!r}") from None


def add_analyze_parser(sub) -> None:
    an = sub.add_parser("analyze", help="Park, Kim & Suk's analyses: stability vs actuator bandwidth, observer poles, limit cycle")
    what = an.add_subparsers(dest="what", required=True, parser_class=type(an))
    st = what.add_parser("stability", help="eqs. 29, 36-39 and Fig. 5 per axis, checked by a twin bandwidth sweep")
    st.add_argument("--law", default="pi_observer_smc", choices=("pi_observer_smc", "smc_barrier", "sta", "adaptive_sta"))
    st.add_argument("--observer", default="pi", choices=("none", "p", "pi"))
    st.add_argument("--poles", default="fast", help="nominal | fast | very_fast | slow | comma-separated per-axis poles")
    st.add_argument("--actuator", default="first_order", choices=("first_order", "second_order", "seed001_stage"),
                    help="first_order: the motor lag of bandwidth w; second_order: a servo of bandwidth w (no motor "
                         "lag); seed001_stage: the motor lag w behind Park, Kim & Suk's delay, notch and servo")
    st.add_argument("--eps", type=float, default=0.002,
                    help="sliding region of the twin's law, rad/s (boundary-layer gain 1/eps; default near-ideal)")
    st.add_argument("--lam", type=float, default=1.5, help="manifold slope, 1/s")
    st.add_argument("--no-twin", action="store_true", help="skip the twin sweep")
    st.add_argument("--workers", type=int, default=2)
    st.add_argument("--out", default=None, help="output folder (default runs/analyze_stability)")
    st.add_argument("--json", action="store_true", help="print the JSON")
    po = what.add_parser("poles", help="Fig. 7: phase portraits of the first 5 s for Park, Kim & Suk's pole sets and the slow set")
    po.add_argument("--out", default=None, help="output folder (default runs/analyze_poles)")
    po.add_argument("--workers", type=int, default=2)
    po.add_argument("--json", action="store_true")
    lc = what.add_parser("limit-cycle", help="describing-function prediction of the STA / 3-STA limit cycle vs the twin")
    lc.add_argument("--out", default=None, help="output folder (default runs/analyze_limit_cycle)")
    lc.add_argument("--workers", type=int, default=2)
    lc.add_argument("--json", action="store_true")
    from twin.apps.cli_fwmav import add_analyze_parser

    add_analyze_parser(what)  # analyze fwmav: twin/apps/cli_fwmav.py


def _write(out_dir: Path, name: str, report: dict, fig) -> list[str]:
    from twin.analysis.plots import agg_pyplot
    from twin.core.files import write_atomic

    out_dir.mkdir(parents=True, exist_ok=True)
    write_atomic(out_dir / f"{name}.json", json.dumps(report, indent=1))
    png = out_dir / f"{name}.png"
    tmp = out_dir / f"{name}.partial.png"
    try:
        fig.savefig(tmp, dpi=120)
    finally:
        agg_pyplot().close(fig)
    tmp.replace(png)
    return [str(out_dir / f"{name}.json"), str(png)]


def _cmd_stability(args) -> tuple[str, dict, object, list[str]]:
    from twin.analysis.stability_report import stability_figure, stability_report

    if not args.eps > 0 or not args.lam > 0:
        raise ValueError("--eps and --lam: expected positive numbers")
    report = stability_report(law=args.law, observer=args.observer, poles=_poles_arg(args.poles),
                              actuator=args.actuator, lam=args.lam, eps=args.eps, twin=not args.no_twin,
                              workers=args.workers)
    lines = []
    for axis, a in report["axes"].items():
        tw = report["twin"].get(axis, {})
        wc, wb, wt = a["critical_bandwidth_rad_s"], a["boundary_layer_critical_bandwidth_rad_s"], \
            tw.get("critical_bandwidth_rad_s")
        f = lambda v: "none" if v is None else f"{v:.3f}"  # noqa: E731
        lines.append(f"{axis}: critical bandwidth {f(wc)} rad/s (ideal sliding, eq. 39), {f(wb)} rad/s "
                     f"(twin's law, boundary layer), twin {f(wt)} rad/s; W_o (29) non-minimum phase below "
                     f"{f(a['wo_nonminimum_phase_below_rad_s'])} rad/s")
    if "note" in report["settings"]:
        lines.append(report["settings"]["note"])
    return "stability", report, (stability_figure(report) if report["axes"] else None), lines


def _cmd_poles(args):
    from twin.analysis.poles import poles_figure, poles_report

    report = poles_report(workers=args.workers)
    lines = [f"{k}: poles {v['poles']}, max |e| over the last 1 s {v['max_abs_error_last_1s_deg']['pitch']:.3f} / "
             f"{v['max_abs_error_last_1s_deg']['yaw']:.3f} deg (pitch / yaw)" for k, v in report["sets"].items()]
    return "poles", report, poles_figure(report), lines


def _cmd_limit_cycle(args):
    from twin.analysis.limit_cycle import limit_cycle_figure, limit_cycle_report

    report = limit_cycle_report(workers=args.workers)
    lines = []
    for k, v in report["cases"].items():
        p, t = v["prediction"], v["twin"]
        lines.append(f"{k}: predicted {p['frequency_hz']:.3f} Hz, amplitude {p['amplitude']:.4g}; twin "
                     f"{t['frequency_hz']:.3f} Hz, {t['amplitude']:.4g} ({v['frequency_error_percent']:+.1f} %, "
                     f"{v['amplitude_error_percent']:+.1f} %)")
    return "limit_cycle", report, limit_cycle_figure(report), lines


def cmd_analyze(args) -> int:
    import sys

    if args.what == "fwmav":
        from twin.apps.cli_fwmav import cmd_analyze_fwmav

        return cmd_analyze_fwmav(args)

    handler = {"stability": _cmd_stability, "poles": _cmd_poles, "limit-cycle": _cmd_limit_cycle}[args.what]
    out_dir = Path(args.out) if args.out else Path("runs") / f"analyze_{args.what.replace('-', '_')}"
    if out_dir.exists() and not out_dir.is_dir():
        print(f"aero2-twin: error: --out {out_dir}: expected a folder, found a file", file=sys.stderr)
        return 2
    try:
        name, report, fig, lines = handler(args)
    except ValueError as err:
        print(f"aero2-twin: error: {err}", file=sys.stderr)
        return 2
    written = _write(out_dir, name, report, fig) if fig is not None else []
    if args.json:
        print(json.dumps(report))
    else:
        print("\n".join(lines))
        if written:
            print("wrote " + ", ".join(written))
    return 0
