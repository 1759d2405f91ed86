"""``aero2-twin analyze poles``: Park, Kim & Suk's Fig. 7 on the twin, phase portraits of the first 5 s per observer pole set.

The law and plant come from one controller of a compare file (default: the PI-observer
SMC of scenarios/self_excitation.yaml, which puts Park, Kim & Suk's servo, delay and notch in
front of the Aero 2's motor lag, trial 0); only the observer poles change: Park, Kim & Suk's
nominal (-1, -9, -10), fast (-1, -15, -16) and very fast (-1, -21, -22) per axis, and the
slow set (-1, -4, -5) this project found best (docs/park-kim-suk-study.md, scenarios/self_excitation.yaml).
The four runs of ``duration`` s go to one ``mujoco.batch.Batch`` (the compiled tick,
:func:`twin.sim.batch.run_batch`); the portrait is the true
tracking error against its rate (deg, deg/s) with the sliding line e' = -lam e.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from twin.analysis.stability_report import ANALYSIS_POLE_SETS

__all__ = ["POLE_SET_NAMES", "poles_report", "poles_figure", "DEFAULT_COMPARE"]

R2D = 180.0 / math.pi
POLE_SET_NAMES = ("nominal", "fast", "very_fast", "slow")
DEFAULT_COMPARE = Path(__file__).resolve().parents[2] / "scenarios" / "self_excitation.yaml"


def _portrait(result) -> dict:
    """The phase portrait of one run's result (a twin.sim.runtime.RunResult), every 10th tick."""
    rec = result.recording
    out = {"status": result.status}
    for axis in ("pitch", "yaw"):
        e = rec[f"state.{axis}"] - rec[f"ref.{axis}"]
        de = rec[f"state.{axis}_rate"] - rec[f"ref.{axis}_rate"]
        out[axis] = {"e_deg": (e[::10] * R2D).tolist(), "de_deg_s": (de[::10] * R2D).tolist(),
                     "max_abs_error_last_1s_deg": float(np.max(np.abs(e[rec["t"] >= rec["t"][-1] - 1.0]))) * R2D}
    return out


def poles_report(*, compare: str | Path = DEFAULT_COMPARE, label: str = "pi_observer", duration: float = 5.0,
                 workers: int = 2) -> dict:
    """Run the four pole sets (module docstring); the JSON-ready report."""
    from twin.config.compare_spec import load_compare
    from twin.config.scenario import parse_scenario
    from twin.sim.batch import run_batch

    spec = load_compare(compare)
    if label not in spec.scenarios:
        raise ValueError(f"{compare}: controllers.{label}: no such controller (have {', '.join(spec.scenarios)})")
    base = spec.scenarios[label].model_dump(mode="json")
    if base["controller"]["type"] == "sta3" or base["controller"].get("observer") != "pi":
        raise ValueError(f"{compare}: controllers.{label}: expected a law with observer: pi")
    raws = {}
    for name in POLE_SET_NAMES:
        raw = {**base, "name": f"poles_{name}", "duration": duration, "metrics": {"settle_window": 0.0}}
        raw["controller"] = {**base["controller"], "poles": list(ANALYSIS_POLE_SETS[name])}
        raws[name] = raw
    results = run_batch([parse_scenario(r, r["name"]) for r in raws.values()], nthread=max(1, workers))
    runs = {}
    for name, res in zip(raws, results):
        if isinstance(res, BaseException):
            raise res
        runs[name] = _portrait(res)
    lam = base["controller"]["pitch"]["lam"], base["controller"]["yaw"]["lam"]
    return {"compare": str(compare), "label": label, "duration_s": duration, "lam": list(lam),
            "sets": {name: {"poles": list(ANALYSIS_POLE_SETS[name]), "status": runs[name]["status"],
                            "max_abs_error_last_1s_deg": {ax: runs[name][ax]["max_abs_error_last_1s_deg"]
                                                           for ax in ("pitch", "yaw")},
                            "pitch": runs[name]["pitch"], "yaw": runs[name]["yaw"]}
                     for name in POLE_SET_NAMES}}


def poles_figure(report: dict):
    """Fig. 7: per pole set (columns) and axis (rows), e against e' with the sliding line."""
    from twin.analysis.plots import agg_pyplot

    plt = agg_pyplot()
    sets = report["sets"]
    fig, axs = plt.subplots(2, len(sets), figsize=(3.2 * len(sets), 6.0), layout="constrained", squeeze=False)
    for col, (name, s) in enumerate(sets.items()):
        for row, axis in enumerate(("pitch", "yaw")):
            ax = axs[row, col]
            e, de = np.asarray(s[axis]["e_deg"]), np.asarray(s[axis]["de_deg_s"])
            ax.plot(e, de, color=f"C{col}", lw=1.0)
            ax.plot(e[:1], de[:1], "ko", ms=4)
            lim = max(np.max(np.abs(e)), 1e-3) * 1.1
            xs = np.array([-lim, lim])
            ax.plot(xs, -report["lam"][row] * xs, color="0.5", lw=0.8, ls="--", label="s = 0")
            ax.set_xlim(-lim, lim)
            ax.set_xlabel(f"{axis} error (deg)")
            ax.set_ylabel(f"{axis} error rate (deg/s)")
            ax.set_title(f"{name} {tuple(int(v) for v in s['poles'])}", fontsize=9)
            if row == 0 and col == 0:
                ax.legend(fontsize=7)
    fig.suptitle(f"Park, Kim & Suk Fig. 7 on the Aero 2: phase portraits of the first {report['duration_s']:g} s "
                 f"({Path(report['compare']).name}, {report['label']})", fontsize=10)
    return fig
