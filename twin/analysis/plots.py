"""``aero2-twin plot``: the figures of Fellag & Belhocine ( 2024) for any run.

=========  ==============================================================  ===========
file       content (paper figure)                                          units
=========  ==============================================================  ===========
fig4_pitch pitch angle vs reference, pitch rate, x5 = P + f (Fig. 4)      deg, deg/s
fig5_yaw   yaw angle vs reference, yaw rate, x6 = P + f (Fig. 5)          deg, deg/s
fig6       applied motor voltages with a zoomed inset 11-12 s (Fig. 6)     V
fig7       measured vs estimated angles (Fig. 7)                           deg
fig8       true vs estimated angular velocities (Fig. 8)                   deg/s
=========  ==============================================================  ===========

As in the paper, references are solid and responses dashed. The third state is seed
000's x5 (pitch) / x6 (yaw) of eqs. (12)-(13), ``P + f(xhat)``: the 3-STA's integral term
``P`` (``ctrl.P.<axis>``) plus the model acceleration the voltage map did not cancel,
``f = A_lower xhat + B_lower u - a`` with u the clipped command and a the acceleration it
was mapped from (:func:`controllers.voltage_map.uncancelled_acceleration`: zero for
``voltage_map: full`` while unsaturated, the drift and the other rotor's coupling for
``decoupled``); rad/s^2 drawn in deg/s^2, P alone dotted. Runs of laws without P get the
first two panels only. The rig measures velocities by differencing
encoders; the twin plots its true joint velocities as the "measured" curve of Fig. 8
and says so in the legend. The zoom window moves inside a shorter run. Degrees only
here, at the edge. Uses matplotlib's non-interactive Agg backend.
"""

from __future__ import annotations

import math
from pathlib import Path

from twin.core.files import SIGNATURE, check_output_file
from twin.io.replay import Replay

__all__ = ["FIGURES", "make_figures", "write_figures", "save_figures", "FORMATS", "third_state", "agg_pyplot"]

R2D = 180.0 / math.pi
FORMATS = ("png", "pdf")
_SIGNED = {"png": {"Comment": SIGNATURE}, "pdf": {"Creator": SIGNATURE}}  # the twin may replace its own figures
FIGURES = ("fig4_pitch", "fig5_yaw", "fig6_voltages", "fig7_angle_estimates", "fig8_velocity_estimates")
ZOOM = (11.0, 12.0)  # s, the zoomed section of the paper's Fig. 6


def agg_pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend (every figure of the twin)."""
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    return plt


def third_state(r: Replay, axis: str):
    """(x5 or x6 = P + f, P) of Fellag & Belhocine eqs. (12)-(13) in rad/s^2 (module docstring), or None."""
    import numpy as np

    from controllers.voltage_map import uncancelled_acceleration

    P = r.column(f"ctrl.P.{axis}")
    if P is None:
        return None
    params = r.scenario.plant.resolved_params()
    vm = params.v_max
    xhat = np.column_stack([r.log[f"ctrl.xhat.{n}"] for n in ("pitch", "yaw", "pitch_rate", "yaw_rate")])
    u = np.clip(np.column_stack([r.log["u_cmd.front"], r.log["u_cmd.back"]]), -vm, vm)
    mode = getattr(r.scenario.controller, "voltage_map", "full")
    f = uncancelled_acceleration(params.linear_model(), mode, xhat, u)[:, 0 if axis == "pitch" else 1]
    return P + f, P


def _axis_figure(plt, r: Replay, axis: str):
    t = r.t
    third = third_state(r, axis)
    n = 3 if third is not None else 2
    fig, axes = plt.subplots(n, 1, figsize=(7.0, 2.2 * n), sharex=True, layout="constrained")
    ax = axes[0]
    ax.plot(t, r.log[f"ref.{axis}"] * R2D, "-", color="k", lw=1.2, label="reference")
    ax.plot(t, r.log[f"state.{axis}"] * R2D, "--", color="C0", lw=1.4, label=axis)
    measured = r.column(f"measured.{axis}")  # an `aero2-twin replay` log: the measurement too
    if measured is not None:
        ax.plot(t, measured * R2D, "-", color="C3", lw=1.0, label=f"measured {axis}")
    ax.set_ylabel(f"{axis} (deg)")
    ax.legend(loc="best", fontsize=8)
    ax = axes[1]
    ax.plot(t, r.log[f"ref.{axis}_rate"] * R2D, "-", color="k", lw=1.0, label="reference rate")
    ax.plot(t, r.log[f"state.{axis}_rate"] * R2D, "--", color="C1", lw=1.0, label=f"{axis} rate")
    ax.set_ylabel(f"{axis} rate (deg/s)")
    ax.legend(loc="best", fontsize=8)
    if third is not None:
        ax = axes[2]
        name = "x5" if axis == "pitch" else "x6"
        ax.plot(t, third[0] * R2D, color="C2", lw=1.0, label=f"{name} = P + f ({axis})")
        ax.plot(t, third[1] * R2D, ":", color="0.4", lw=0.8, label="P")
        ax.set_ylabel(f"{name} = P + f (deg/s²)")
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"{axis.capitalize()} trajectory tracking — {r.label}", fontsize=10)
    return fig


def _zoom_window(r: Replay) -> tuple[float, float]:
    lo, hi = ZOOM
    if r.t_end >= hi:
        return lo, hi
    mid = 0.5 * r.t_end
    half = min(0.5, 0.1 * r.t_end)
    return mid - half, mid + half


def _voltage_figure(plt, r: Replay):
    t = r.t
    fig, axes = plt.subplots(2, 1, figsize=(7.0, 4.6), sharex=True, layout="constrained")
    vmax = r.scenario.plant.resolved_params().v_max
    lo, hi = _zoom_window(r)
    sel = (t >= lo) & (t <= hi)
    for ax, col, name, color in ((axes[0], "u_applied.front", "pitch (front) Vp", "C0"),
                                 (axes[1], "u_applied.back", "yaw (back) Vy", "C3")):
        v = r.log[col]
        ax.plot(t, v, color=color, lw=1.0, label=name)
        ax.axhline(vmax, color="0.5", lw=0.8, ls=":")
        ax.axhline(-vmax, color="0.5", lw=0.8, ls=":", label=f"±{vmax:g} V limit")
        ax.set_ylabel("voltage (V)")
        ax.legend(loc="lower left", fontsize=8)
        inset = ax.inset_axes((0.66, 0.5, 0.32, 0.4))
        inset.plot(t[sel], v[sel], color=color, lw=1.0)
        inset.text(0.03, 0.95, f"zoom {lo:g}-{hi:g} s", transform=inset.transAxes, fontsize=6, va="top")
        inset.tick_params(labelsize=6)
        ax.indicate_inset_zoom(inset, edgecolor="0.3")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"Pitch and yaw motor voltages — {r.label}", fontsize=10)
    return fig


def _estimate_figure(plt, r: Replay, *, rates: bool):
    t = r.t
    fig, axes = plt.subplots(2, 1, figsize=(7.0, 4.6), sharex=True, layout="constrained")
    for ax, axis in zip(axes, ("pitch", "yaw")):
        if rates:
            meas, est = r.log[f"state.{axis}_rate"], r.column(f"ctrl.xhat.{axis}_rate")
            mlabel, unit = f"true {axis} rate (twin)", "deg/s"
        else:
            meas, est = r.log[f"meas.{axis}"], r.column(f"ctrl.xhat.{axis}")
            mlabel, unit = f"measured {axis} (encoder)", "deg"
        ax.plot(t, meas * R2D, "-", color="k", lw=1.2, label=mlabel)
        if est is not None:
            ax.plot(t, est * R2D, "--", color="C1", lw=1.2, label=f"estimated {axis}")
        else:
            ax.text(0.5, 0.5, "this controller logs no state estimate", transform=ax.transAxes,
                    ha="center", va="center", fontsize=9, color="0.4")
        ax.set_ylabel(f"{axis}{' rate' if rates else ''} ({unit})")
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    what = "velocity" if rates else "angular position"
    fig.suptitle(f"Pitch and yaw {what} estimation — {r.label}", fontsize=10)
    return fig


def make_figures(replay: Replay) -> dict:
    """The five figures of ``replay`` as matplotlib Figures, keyed by :data:`FIGURES` names."""
    plt = agg_pyplot()
    return {
        "fig4_pitch": _axis_figure(plt, replay, "pitch"),
        "fig5_yaw": _axis_figure(plt, replay, "yaw"),
        "fig6_voltages": _voltage_figure(plt, replay),
        "fig7_angle_estimates": _estimate_figure(plt, replay, rates=False),
        "fig8_velocity_estimates": _estimate_figure(plt, replay, rates=True),
    }


def write_figures(replay: Replay, out_dir: str | Path, *, fmt: str = "png", dpi: int = 130) -> list[Path]:
    """Write every figure of ``replay`` to ``out_dir/<name>.<fmt>``; returns the paths.

    Raises:
        ValueError: an unknown format.
        OSError: the folder cannot be created or written.
    """
    return save_figures(make_figures, replay, out_dir, fmt=fmt, dpi=dpi)


def save_figures(make, run, out_dir: str | Path, *, fmt: str = "png", dpi: int = 130) -> list[Path]:
    """Write the figures ``make(run)`` returns (name -> Figure) to ``out_dir/<name>.<fmt>``,
    closing each; returns the paths. Each file carries :data:`twin.core.files.SIGNATURE` in
    its metadata; an existing file without it is refused before any is written (unless
    ``--force``). Raises as :func:`write_figures`, and
    :class:`~twin.core.errors.OutputError` for such a file."""
    if fmt not in FORMATS:
        raise ValueError(f"format: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    plt = agg_pyplot()
    out = Path(out_dir)
    figures = make(run)
    try:
        for name in figures:
            check_output_file(out / f"{name}.{fmt}")
        out.mkdir(parents=True, exist_ok=True)
        paths = []
        for name, fig in figures.items():
            path = out / f"{name}.{fmt}"
            fig.savefig(path, dpi=dpi, metadata=_SIGNED[fmt])
            paths.append(path)
    finally:
        for fig in figures.values():
            plt.close(fig)
    return paths
