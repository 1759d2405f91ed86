"""``aero2-twin analyze stability``: Park, Kim & Suk's sliding-mode stability analysis on the Aero 2, checked on the twin.

Per axis, for the law's manifold ``s_hat = xhat_rate + lam xhat_angle`` behind the P or PI
observer and the chosen actuator: W_o(p)'s zeros (29), the roots of det(pI - A*(p)) (39)
against the actuator bandwidth, the critical bandwidth below which the sliding motion is
unstable, the same for the twin's barrier law in its sliding phase (a boundary layer of
gain Mscale/eps, twin/analysis/stability.py), and the twin's own boundary from a parallel
bandwidth sweep of running twins (twin/analysis/stability_check.py). The figure is seed
001's Fig. 5: the largest real part against bandwidth (with the twin's fitted growth
rates) and the root loci.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from controllers.pi_observer import POLE_SETS, axis_poles
from twin.analysis import stability as st
from twin.analysis.stability_check import twin_sweep, zero_crossing
from twin.plant.params import get_params

__all__ = ["ANALYSIS_POLE_SETS", "LAWS", "law_section", "resolve_poles", "stability_report", "stability_figure"]

ANALYSIS_POLE_SETS = {**POLE_SETS, "slow": (-1.0, -4.0, -5.0)}
"""Park, Kim & Suk's three sets (per axis) and the slow set of scenarios/self_excitation.yaml."""

LAWS = ("pi_observer_smc", "smc_barrier", "sta", "adaptive_sta")
"""Laws with the first-order manifold s = e' + lam e that the analysis covers."""


def resolve_poles(poles: str | Sequence[float], *, integral: bool) -> tuple[float, ...]:
    """Per-axis observer poles of a set name (including ``slow``) or a list."""
    if isinstance(poles, str) and poles in ANALYSIS_POLE_SETS:
        p = ANALYSIS_POLE_SETS[poles]
        return axis_poles(list(p if integral else p[1:]), integral=integral)
    return axis_poles(poles, integral=integral)


def law_section(law: str, observer: str, poles: Sequence[float], *, lam: float, eps: float) -> dict:
    """The scenario ``controller`` section of the law the twin runs in the check."""
    if law not in LAWS:
        raise ValueError(f"law: expected one of {LAWS}, got {law!r}")
    section: dict = {"type": law, "observer": observer}
    if observer != "none":
        section["poles"] = [float(v) for v in poles]
    if law in ("pi_observer_smc", "smc_barrier"):
        gains = {"lam": lam, "eps": eps}
    elif law == "sta":
        gains = {"lam": lam}
    else:
        gains = {"lam": lam, "mu": eps}
    section["pitch"], section["yaw"] = dict(gains), dict(gains)
    return section


def stability_report(*, law: str = "pi_observer_smc", observer: str = "pi", poles: str | Sequence[float] = "fast",
                     actuator: str = "first_order", lam: float = 1.5, eps: float = 0.002, m_scale: float = 1.0,
                     zeta: float = 0.5, params: str = "fellag2024", twin: bool = True, workers: int = 2,
                     band: tuple[float, float] = (0.3, 300.0), n_grid: int = 9) -> dict:
    """The analysis and (``twin``) the twin's check, as the JSON-ready mapping ``--json`` prints.

    ``eps`` is the sliding region the twin's law runs with (its boundary-layer gain is
    ``m_scale / eps``); a narrow band makes the twin close to ideal sliding.
    """
    p = get_params(params)
    integral = observer == "pi"
    h_feedback = law == "pi_observer_smc" and integral
    motor_w = 1.0 / p.tau_m if p.tau_m > 0 else None
    out: dict = {"settings": {"law": law, "observer": observer, "actuator": actuator, "lam": lam, "eps": eps,
                              "boundary_layer_gain_1_s": m_scale / eps, "params": params,
                              "motor_bandwidth_rad_s": motor_w, "zeta": zeta if actuator == "second_order" else None},
                 "axes": {}, "twin": {}}
    if observer == "none":
        out["settings"]["note"] = ("no observer: s = F x is reached through the actuator, W(p) = F B G_z(p) is strictly "
                                   "proper, no equivalent control exists and sliding degenerates into a limit cycle "
                                   "at every bandwidth (analyze limit-cycle)")
        return out
    ax_poles = resolve_poles(poles, integral=integral)
    out["settings"]["poles"] = list(ax_poles)
    grid = np.geomspace(*band, 240)
    for axis in st.axis_models(p.linear_model()):
        kw = dict(lam=lam, poles=ax_poles, integral=integral, actuator=actuator, zeta=zeta)

        def ideal(w: float, axis=axis, kw=kw) -> float:
            return st.analyze(axis, bandwidth_rad_s=w, **kw).max_real

        def layer(w: float, axis=axis, kw=kw) -> float:
            return float(np.max(st.boundary_layer_poles(axis, gain=m_scale / eps, h_feedback=h_feedback,
                                                         bandwidth_rad_s=w, **kw).real))

        def wo_zero(w: float, axis=axis, kw=kw) -> float:
            z = st.analyze(axis, bandwidth_rad_s=w, **kw).wo_zeros
            return float(np.max(z.real)) if z.size else -1.0

        wc = st.critical_bandwidth(ideal, *band)
        wb = st.critical_bandwidth(layer, *band)
        loci = [st.analyze(axis, bandwidth_rad_s=w, **kw) for w in grid]
        entry = {"critical_bandwidth_rad_s": wc, "critical_time_constant_s": 1.0 / wc if wc else None,
                 "boundary_layer_critical_bandwidth_rad_s": wb,
                 "wo_minimum_phase_everywhere": bool(all(a.minimum_phase for a in loci)),
                 "wo_nonminimum_phase_below_rad_s": st.critical_bandwidth(wo_zero, *band),
                 "grid_rad_s": grid.tolist(), "max_real_1_s": [a.max_real for a in loci],
                 "boundary_layer_max_real_1_s": [layer(w) for w in grid],
                 "loci": [[[float(r.real), float(r.imag)] for r in a.poles] for a in loci],
                 "wo_zeros": [[[float(r.real), float(r.imag)] for r in a.wo_zeros] for a in loci]}
        if motor_w:
            at = st.analyze(axis, bandwidth_rad_s=motor_w, **kw)
            entry["at_motor"] = {"bandwidth_rad_s": motor_w, "minimum_phase": at.minimum_phase, "stable": at.stable,
                                 "max_real_1_s": at.max_real,
                                 "poles": [[float(r.real), float(r.imag)] for r in at.poles]}
        out["axes"][axis.name] = entry
        if twin:
            centre = wb or wc or (motor_w or 5.0)
            ws = np.geomspace(0.6 * centre, 1.6 * centre, n_grid)
            section = law_section(law, observer, ax_poles, lam=lam, eps=eps)
            pts = twin_sweep(axis.name, ws, section, actuator=actuator, zeta=zeta, workers=workers, params=params)
            wt = zero_crossing(pts)
            ref = wb if wb is not None else wc
            out["twin"][axis.name] = {
                "critical_bandwidth_rad_s": wt,
                "points": [{"bandwidth_rad_s": q.bandwidth_rad_s, "growth_rate_1_s": q.growth_rate_1_s,
                            "final_amplitude_rad": q.final_amplitude_rad, "status": q.status} for q in pts],
                "ideal_vs_twin_percent": 100.0 * (wc - wt) / wt if wc and wt else None,
                "boundary_layer_vs_twin_percent": 100.0 * (ref - wt) / wt if ref and wt else None}
    return out


def stability_figure(report: dict):
    """Park, Kim & Suk Fig. 5 for the Aero 2: per axis, the largest real part of the roots of (39)
    against bandwidth (with the boundary-layer loop and the twin's growth rates), and the
    root loci coloured by bandwidth (W_o's zeros as crosses)."""
    from twin.analysis.plots import agg_pyplot

    plt = agg_pyplot()
    from matplotlib.colors import LogNorm

    axes_data = report["axes"]
    fig, axs = plt.subplots(len(axes_data), 2, figsize=(11.0, 4.0 * len(axes_data)), layout="constrained",
                            squeeze=False)
    s = report["settings"]
    for row, (name, a) in zip(axs, axes_data.items()):
        ax = row[0]
        g = np.asarray(a["grid_rad_s"])
        ax.semilogx(g, a["max_real_1_s"], color="C0", lw=1.6, label="ideal sliding, roots of (39)")
        ax.semilogx(g, a["boundary_layer_max_real_1_s"], color="C1", lw=1.2, ls="--",
                    label=f"twin's law, boundary layer k = {s['boundary_layer_gain_1_s']:g}/s")
        tw = report["twin"].get(name)
        if tw:
            pts = [(q["bandwidth_rad_s"], q["growth_rate_1_s"]) for q in tw["points"] if q["growth_rate_1_s"] is not None]
            if pts:
                ax.semilogx(*zip(*pts), "ks", ms=5, label="twin: fitted growth rate")
            if tw["critical_bandwidth_rad_s"]:
                ax.axvline(tw["critical_bandwidth_rad_s"], color="k", lw=0.8, ls=":",
                           label=f"twin boundary {tw['critical_bandwidth_rad_s']:.2f} rad/s")
        if a["critical_bandwidth_rad_s"]:
            ax.axvline(a["critical_bandwidth_rad_s"], color="C0", lw=0.8, ls=":",
                       label=f"predicted {a['critical_bandwidth_rad_s']:.2f} rad/s")
        if s.get("motor_bandwidth_rad_s") and s["actuator"] != "second_order":
            ax.axvline(s["motor_bandwidth_rad_s"], color="C3", lw=0.8, label="Aero 2 motor (1/tau_m)")
        ax.axhline(0.0, color="0.4", lw=0.8)
        lo = min(min(a["max_real_1_s"]), -3.0)
        ax.set_ylim(max(lo, -5.0), max(1.0, max(a["max_real_1_s"]) * 1.1))
        ax.set_xlabel(f"actuator bandwidth (rad/s, {s['actuator'].replace('_', ' ')})")
        ax.set_ylabel("largest real part (1/s)")
        ax.set_title(f"{name}: stability in sliding mode", fontsize=10)
        ax.legend(fontsize=7, loc="best")
        ax = row[1]
        cmap = plt.get_cmap("viridis")
        lg = np.log(g)
        for w, roots, zeros, c in zip(g, a["loci"], a["wo_zeros"], (lg - lg[0]) / (lg[-1] - lg[0])):
            r = np.asarray(roots)
            ax.plot(r[:, 0], r[:, 1], ".", ms=2, color=cmap(c))
            if zeros:
                z = np.asarray(zeros)
                ax.plot(z[:, 0], z[:, 1], "x", ms=2, color=cmap(c), alpha=0.5)
        ax.axvline(0.0, color="0.4", lw=0.8)
        ax.set_xlim(-20, 5)
        ax.set_ylim(-15, 15)
        ax.set_xlabel("Re (1/s)")
        ax.set_ylabel("Im (1/s)")
        ax.set_title(f"{name}: roots of (39) (dots), zeros of W_o (29) (x); colour: bandwidth", fontsize=9)
        sm = plt.cm.ScalarMappable(cmap=cmap, norm=LogNorm(g[0], g[-1]))
        fig.colorbar(sm, ax=ax, label="bandwidth (rad/s)")
    poles = s.get("poles")
    fig.suptitle(f"Park, Kim & Suk Fig. 5 on the Aero 2: {s['law']}, observer {s['observer']} {poles}, lam {s['lam']}",
                 fontsize=10)
    return fig
