"""``aero2-twin plot`` on a four-wing MAV flight: its attitude, rates, inputs and position.

===============  ==========================================================  ==========
file             content                                                     units
===============  ==========================================================  ==========
fwmav_attitude   roll and pitch vs the outer loop's reference, onboard        deg
                 estimate thin grey behind
fwmav_rates      body rates p, q (true; estimated grey) and r                 deg/s
fwmav_inputs     the law's outputs nu_e, nu_f, the applied wing-root          -, Hz
                 deflection delta_e and the flapping frequency
fwmav_position   x, y, z vs the filtered waypoint target                     m
===============  ==========================================================  ==========

As in the Aero 2 plots (:mod:`twin.analysis.plots`), references are solid and responses
dashed; degrees only here, at the edge; matplotlib's Agg backend.
"""

from __future__ import annotations

from pathlib import Path

from twin.analysis.plots import R2D, agg_pyplot, save_figures
from twin.io.fwmav_replay import FwmavReplay

__all__ = ["FWMAV_FIGURES", "make_fwmav_figures", "write_fwmav_figures"]

FWMAV_FIGURES = ("fwmav_attitude", "fwmav_rates", "fwmav_inputs", "fwmav_position")


def _attitude_figure(plt, r: FwmavReplay):
    fig, axes = plt.subplots(2, 1, figsize=(7.0, 4.6), sharex=True, layout="constrained")
    for ax, axis in zip(axes, ("roll", "pitch")):
        ax.plot(r.t, r[f"ref.{axis}"] * R2D, "-", color="k", lw=1.2, label="reference", zorder=3)
        ax.plot(r.t, r[f"att.{axis}"] * R2D, "--", color="C0", lw=1.4, label=axis, zorder=4)
        ax.plot(r.t, r[f"est.{axis}"] * R2D, "-", color="0.75", lw=0.5, label=f"estimated {axis}", zorder=1)
        ax.set_ylabel(f"{axis} (deg)")
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"Roll and pitch tracking — {r.label}", fontsize=10)
    return fig


def _rates_figure(plt, r: FwmavReplay):
    fig, axes = plt.subplots(3, 1, figsize=(7.0, 6.0), sharex=True, layout="constrained")
    for ax, (name, est) in zip(axes, (("p", "est.p"), ("q", "est.q"), ("r", None))):
        if est is not None:
            ax.plot(r.t, r[est] * R2D, "-", color="0.75", lw=0.5, label=f"{name} (estimated)")
        ax.plot(r.t, r[f"rate.{name}"] * R2D, "-", color="C0", lw=1.0, label=f"{name} (true)")
        ax.set_ylabel(f"{name} (deg/s)")
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"Body rates — {r.label}", fontsize=10)
    return fig


def _inputs_figure(plt, r: FwmavReplay):
    fig, axes = plt.subplots(3, 1, figsize=(7.0, 6.0), sharex=True, layout="constrained")
    ax = axes[0]
    ax.plot(r.t, r["nu.e"], color="C0", lw=1.0, label="nu_e (pitch law)")
    ax.plot(r.t, r["nu.f"], color="C3", lw=1.0, label="nu_f (roll law)")
    ax.set_ylabel("law output (-)")
    ax.legend(loc="best", fontsize=8)
    ax = axes[1]
    ax.plot(r.t, r["cmd.e"], "-", color="k", lw=0.8, label="delta_e command (after the notch)")
    ax.plot(r.t, r["act.e"], "--", color="C0", lw=1.2, label="delta_e applied (servo)")
    ax.set_ylabel("wing-root deflection (-)")
    ax.legend(loc="best", fontsize=8)
    ax = axes[2]
    ax.plot(r.t, r["act.flap_hz"], color="C2", lw=1.0, label="flapping frequency")
    ax.set_ylabel("frequency (Hz)")
    ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"Control inputs — {r.label}", fontsize=10)
    return fig


def _position_figure(plt, r: FwmavReplay):
    fig, axes = plt.subplots(3, 1, figsize=(7.0, 6.0), sharex=True, layout="constrained")
    for ax, axis in zip(axes, "xyz"):
        ax.plot(r.t, r[f"target.{axis}"], "-", color="k", lw=1.2, label="target")
        ax.plot(r.t, r[f"pos.{axis}"], "--", color="C0", lw=1.4, label=axis)
        ax.set_ylabel(f"{axis} (m)")
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"Position — {r.label}", fontsize=10)
    return fig


def make_fwmav_figures(replay: FwmavReplay) -> dict:
    """The four figures of ``replay`` as matplotlib Figures, keyed by :data:`FWMAV_FIGURES` names."""
    plt = agg_pyplot()
    return {"fwmav_attitude": _attitude_figure(plt, replay), "fwmav_rates": _rates_figure(plt, replay),
            "fwmav_inputs": _inputs_figure(plt, replay), "fwmav_position": _position_figure(plt, replay)}


def write_fwmav_figures(replay: FwmavReplay, out_dir: str | Path, *, fmt: str = "png", dpi: int = 130) -> list[Path]:
    """Write every figure of ``replay`` to ``out_dir/<name>.<fmt>``; returns the paths.

    Raises:
        ValueError: an unknown format.
        OSError: the folder cannot be created or written.
    """
    return save_figures(make_fwmav_figures, replay, out_dir, fmt=fmt, dpi=dpi)
