"""The report of ``aero2-twin identify``: one figure per experiment and ``report.md``.

Each figure shows, top to bottom: the inputs (volts of both motors), every measured
channel with the base and fitted twins (open loop, and the fitted twin's k-step windows),
the residual of each measured channel (measured - fitted, windowed), and the channels the
twin predicts but the experiment did not measure (pitch during a yaw pulse, rotor speeds).
``report.md`` gathers the identified / not-identified table, the fit's honesty figures
(cost over the noise floor, whiteness, correlations, every start) and the in-sample and
held-out RMS.
"""

from __future__ import annotations

from pathlib import Path

from twin.core.files import write_atomic
from twin.io.measured import CHANNELS, Measurement
from twin.plant.params import PlantParams

__all__ = ["experiment_figure", "write_report"]


def _unit(ch: str) -> str:
    return "rad" if ch in ("pitch", "yaw") else "rad/s"


def experiment_figure(m: Measurement, base: PlantParams, fitted: PlantParams, window_s: float | None,
                      timestep: float, path: Path, *, held_out: bool = False) -> None:
    """Write the figure of experiment ``m`` (see the module docstring) to ``path``."""
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from twin.analysis.replay_measured import simulate
    from twin.analysis.segments import Diverged

    try:
        before = simulate(m, base, "rig", timestep=timestep)
        after = simulate(m, fitted, "rig", timestep=timestep)
        windows = simulate(m, fitted, "rig", timestep=timestep, window_s=window_s) if window_s else None
    except Diverged:
        return  # identify.json names the divergence
    measured = [c for c in CHANNELS if c in m.channels]
    unmeasured = [c for c in CHANNELS if c not in m.channels and c in after.channels]
    rows = 1 + 2 * len(measured) + len(unmeasured)
    fig, axes = plt.subplots(rows, 1, figsize=(8.0, 1.6 * rows), sharex=True, layout="constrained", squeeze=False)
    axes = list(axes[:, 0])
    ax = axes.pop(0)
    ax.plot(m.t, m.front_V, color="C0", lw=1.0, label="front")
    ax.plot(m.t, m.back_V, color="C1", lw=1.0, label="back")
    ax.set_ylabel("input (V)")
    ax.legend(loc="best", fontsize=7)
    for ch in measured:
        ax = axes.pop(0)
        ax.plot(m.t, m.channels[ch], color="k", lw=1.0, label="measured")
        ax.plot(m.t, before.channels[ch], ":", color="C0", lw=1.0, label="base set")
        ax.plot(m.t, after.channels[ch], "--", color="C3", lw=1.1, label="fitted, open loop")
        if windows is not None:
            ax.plot(m.t, windows.channels[ch], "-", color="C2", lw=0.8, label=f"fitted, {window_s:g} s windows")
        ax.set_ylabel(f"{ch} ({_unit(ch)})")
        ax.legend(loc="best", fontsize=6)
    for ch in measured:
        ax = axes.pop(0)
        pred = windows if windows is not None else after
        ax.plot(m.t, m.channels[ch] - pred.channels[ch], color="C2", lw=0.8)
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_ylabel(f"{ch} resid.")
    for ch in unmeasured:
        ax = axes.pop(0)
        ax.plot(m.t, before.channels[ch], ":", color="C0", lw=1.0, label="base set")
        ax.plot(m.t, after.channels[ch], "--", color="C3", lw=1.1, label="fitted (not measured)")
        ax.set_ylabel(f"{ch} ({_unit(ch)})")
        ax.legend(loc="best", fontsize=6)
    fig.axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"{m.name}{' (held out)' if held_out else ''}: inputs, measured and predicted, residuals",
                 fontsize=10)
    tmp = path.with_name(path.stem + ".partial.png")
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    tmp.replace(path)


def _fmt(x) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def _rms_table(rows: list[dict], title: str) -> list[str]:
    if not rows:
        return []
    lines = [f"## {title}", "", "| experiment | channel | base, open loop | fitted, open loop | fitted, windowed |",
             "|---|---|---|---|---|"]
    for r in rows:
        for ch in r["channels"]:
            cells = [r.get(f"rmse_{k}", {}).get(ch) for k in ("open_loop_base", "open_loop_fitted", "windowed_fitted")]
            lines.append(f"| {r['name']} | {ch} | " + " | ".join(_fmt(c) for c in cells) + " |")
    return lines + [""]


def write_report(summary: dict, path: Path, *, figures: bool = True) -> None:
    """Write ``report.md`` from identify.json's ``summary``."""
    s = summary
    lines = ["# Identification report", "",
             f"Base set `{s['base']}`; {len(s['experiments'])} training experiment(s), "
             f"{len(s['validation'])} held out, {len(s['tables'])} steady table(s); "
             f"{s['wall_s']:.1f} s, {s['evaluations']} rollouts.", "",
             "## Parameters", "",
             "| parameter | identified | base | fitted | 95 % interval | why not |", "|---|---|---|---|---|---|"]
    for n, p in s["parameters"].items():
        iv = p.get("interval_95")
        cell = f"[{iv[0]:.4g}, {iv[1]:.4g}]" if iv else "-"
        lines.append(f"| {n} | {'yes' if p['identified'] else 'no'} | {p['initial']:.4g} | {p['fitted']:.4g} | "
                     f"{cell} | {p.get('reason') or ''} |")
    ratio = s["cost_over_noise_floor"]
    lines += ["", "## Can the model explain the data?", "",
              f"- cost over the noise floor: {_fmt(ratio)} (1: the residual is noise)",
              f"- mean lag-1 autocorrelation of the residuals: {s['residual_lag1_autocorrelation']:.2f} (0: white)",
              f"- verdict: {'yes' if s['model_explains_data'] else 'no: the intervals describe this model, not the rig'}",
              f"- cost of the base set (coarse step) / of the fit: {_fmt(s['cost_at_base_coarse'])} / "
              f"{_fmt(s['cost_after'])}",
              f"- starts: " + "; ".join(f"{r['start']}: {_fmt(r['cost']) if r['error'] is None else r['error']}"
                                        for r in s["starts"]), ""]
    names = s["correlation"]["names"]
    if len(names) > 1:
        lines += ["## Posterior correlations", "", "| | " + " | ".join(names) + " |",
                  "|---" * (len(names) + 1) + "|"]
        for n, row in zip(names, s["correlation"]["matrix"]):
            lines.append(f"| {n} | " + " | ".join(f"{v:+.2f}" for v in row) + " |")
        lines.append("")
    lines += _rms_table(s["experiments"], "In sample: RMS error")
    lines += _rms_table(s["validation"], "Held out: RMS error")
    if s["warnings"]:
        lines += ["## Warnings", ""] + [f"- {w}" for w in s["warnings"]] + [""]
    if figures:
        lines += ["## Figures", ""] + [f"![{r['name']}](experiment_{r['name']}.png)"
                                       for r in s["experiments"] + s["validation"]] + [""]
    write_atomic(path, "\n".join(lines))
