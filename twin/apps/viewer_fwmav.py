"""``aero2-twin view`` on four-wing MAV flights: the page of :mod:`twin.apps.viewer` for their logs.

The 3D scene draws the vehicle through mjviser from its own model
(:func:`twin.plant.fwmav.model.build_fwmav_model`), posed per frame from the logged position,
attitude and flapping phase (:meth:`twin.io.fwmav_replay.FwmavReplay.pose`: the free joint
and the flapping wings); other flights are translucent ghosts. The readout gives time, roll,
pitch (deg), height (m) and flapping frequency (Hz); the panels:

==============  ===================================================  =====
panel           series                                               unit
==============  ===================================================  =====
roll            ``att.roll``, ``ref.roll`` (+ ghosts' roll)          deg
pitch           ``att.pitch``, ``ref.pitch`` (+ ghosts' pitch)       deg
position        ``pos.x``, ``pos.y``, ``pos.z``                      m
inputs          the law's ``nu.e``, ``nu.f``                         -
==============  ===================================================  =====
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from twin.apps.viewer import R2D, LogViewer
from twin.apps.viewer_panels import PanelSpec, SeriesSpec
from twin.apps.viewer_server import DEFAULT_HOST, serve_until_interrupt
from twin.io.fwmav_replay import FwmavReplay, load_fwmav_replay

__all__ = ["FwmavLogViewer", "fwmav_panels", "serve_fwmav_logs"]

_COLORS = ("#1f77b4", "#d62728", "#2ca02c")
_GHOST_COLORS = ("#e6781e", "#28aa5a", "#aa3cc8", "#c8283c", "#2896c8")


def fwmav_panels(ghost_labels: Sequence[str] = ()) -> list[PanelSpec]:
    """The panels of a MAV flight (module docstring)."""
    out = []
    for axis in ("roll", "pitch"):
        series = [SeriesSpec(f"att.{axis}", axis, R2D, _COLORS[0]),
                  SeriesSpec(f"ref.{axis}", "reference", R2D, _COLORS[1], (6.0, 4.0))]
        series += [SeriesSpec(f"att.{axis}", g, R2D, _GHOST_COLORS[k % len(_GHOST_COLORS)], (2.0, 3.0), k + 1)
                   for k, g in enumerate(ghost_labels)]
        out.append(PanelSpec(f"{axis} angle", "deg", tuple(series)))
    out.append(PanelSpec("position", "m", tuple(SeriesSpec(f"pos.{a}", a, 1.0, c) for a, c in zip("xyz", _COLORS))))
    out.append(PanelSpec("law outputs", "-", (SeriesSpec("nu.e", "nu_e (pitch)", 1.0, _COLORS[0]),
                                              SeriesSpec("nu.f", "nu_f (roll)", 1.0, _COLORS[2]))))
    return out


class FwmavLogViewer(LogViewer):
    """:class:`twin.apps.viewer.LogViewer` for MAV flights (``replays``: :class:`FwmavReplay`)."""

    def _panel_specs(self, primary: FwmavReplay, ghost_labels: list[str]) -> list[PanelSpec]:
        return fwmav_panels(ghost_labels)

    def _readout_text(self, t: float) -> str:
        r = self.selected
        return (f"**t = {t:.2f} s** · roll {r.value_at('att.roll', t) * R2D:+.2f}° · "
                f"pitch {r.value_at('att.pitch', t) * R2D:+.2f}° · z {r.value_at('pos.z', t):.2f} m · "
                f"flapping {r.value_at('act.flap_hz', t):.2f} Hz")


def serve_fwmav_logs(paths: Sequence[str | Path], *, host: str = DEFAULT_HOST, port: int = 8080,
                     echo: Callable[[str], None] = print) -> None:
    """Load the MAV flight logs, serve them until Ctrl-C, then stop cleanly.

    Raises:
        ScenarioError: a path that is not a MAV flight log or its run folder.
    """
    replays = [load_fwmav_replay(p) for p in paths]
    serve_until_interrupt(FwmavLogViewer(replays, host=host, port=port),
                          f"aero2-twin view: {len(replays)} MAV flight(s)", echo)
