"""uPlot panels of the viewer: signal groups in display units, with a time marker.

=================  ==================================================  ======
panel              series                                              unit
=================  ==================================================  ======
pitch              ``state.pitch``, ``ref.pitch`` (+ ghosts' pitch)    deg
yaw                ``state.yaw``, ``ref.yaw`` (+ ghosts' yaw)          deg
voltages           ``u_applied.front``, ``u_applied.back``             V
sliding variables  the controller's sliding signals (``ctrl.phi.*``)   law's
estimates          ``meas.*`` against ``ctrl.xhat.*`` angles           deg
=================  ==================================================  ======

Angles are converted to degrees here (the edge). The current time is drawn as a
vertical line: three extra samples at ``t`` are inserted into the aligned data, where the
marker series goes from the bottom to the top and back down within the panel's fixed y range and every
other series takes its interpolated value; elsewhere the marker lies on the bottom edge
(uPlot's aligned data has no gaps that survive viser's binary arrays, so no NaN is ever
sent: non-finite samples are sent as 0). Panels are decimated to at most ``max_points``
samples.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import viser
import viser.uplot as uplot

__all__ = ["SeriesSpec", "PanelSpec", "Panel", "panels_for", "ColumnSource"]

R2D = 180.0 / math.pi
_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b")
_GHOST_COLORS = ("#e6781e", "#28aa5a", "#aa3cc8", "#c8283c", "#2896c8")
MARKER_COLOR = "#111111"

ColumnSource = Callable[[str], np.ndarray | None]
"""Gives a column by name (None when missing)."""


@dataclass(frozen=True)
class SeriesSpec:
    """One line: a recording column, its label, scale to display units and style."""

    column: str
    label: str
    scale: float = 1.0
    color: str = _COLORS[0]
    dash: tuple[float, ...] = ()
    source: int = 0  # which run: 0 = the selected one, k = ghost k


@dataclass(frozen=True)
class PanelSpec:
    title: str
    unit: str
    series: tuple[SeriesSpec, ...]


def panels_for(columns: Sequence[str], sliding_names: Sequence[str], *,
               ghost_labels: Sequence[str] = ()) -> list[PanelSpec]:
    """The panels that the columns of a run allow (a panel without its columns is left out)."""
    cols = set(columns)
    ghosts = tuple(ghost_labels)
    out: list[PanelSpec] = []
    for axis in ("pitch", "yaw"):
        series = [SeriesSpec(f"state.{axis}", axis, R2D, _COLORS[0]),
                  SeriesSpec(f"ref.{axis}", "reference", R2D, _COLORS[1], (6.0, 4.0))]
        series += [SeriesSpec(f"state.{axis}", g, R2D, _GHOST_COLORS[k % len(_GHOST_COLORS)], (2.0, 3.0), k + 1)
                   for k, g in enumerate(ghosts)]
        out.append(PanelSpec(f"{axis} angle", "deg", tuple(series)))
    out.append(PanelSpec("motor voltages", "V", (
        SeriesSpec("u_applied.front", "front Vp", 1.0, _COLORS[0]),
        SeriesSpec("u_applied.back", "back Vy", 1.0, _COLORS[2]))))
    sliding = [s for s in sliding_names if f"ctrl.{s}" in cols]
    if sliding:
        out.append(PanelSpec("sliding variables", "law units", tuple(
            SeriesSpec(f"ctrl.{s}", s, 1.0, _COLORS[(k * 2) % len(_COLORS)]) for k, s in enumerate(sliding))))
    est = [a for a in ("pitch", "yaw") if f"ctrl.xhat.{a}" in cols and f"meas.{a}" in cols]
    if est:
        series = []
        for k, a in enumerate(est):
            series.append(SeriesSpec(f"meas.{a}", f"measured {a}", R2D, _COLORS[2 * k]))
            series.append(SeriesSpec(f"ctrl.xhat.{a}", f"estimated {a}", R2D, _COLORS[2 * k + 1], (4.0, 3.0)))
        out.append(PanelSpec("estimated vs measured", "deg", tuple(series)))
    return out


class Panel:
    """One uPlot in the GUI: a :class:`PanelSpec` over some runs' columns, plus the marker.

    Args:
        gui: where to add it (``server.gui``).
        spec: the panel.
        height: plot height, px.
        max_points: decimation limit per series.
    """

    def __init__(self, gui: viser.GuiApi, spec: PanelSpec, *, height: int = 170, max_points: int = 1000) -> None:
        self.spec = spec
        self.max_points = max_points
        self._x = np.zeros(0)
        self._ys: list[np.ndarray] = []
        self._lo, self._hi = -1.0, 1.0
        series = [uplot.Series(label="t (s)")]
        for s in spec.series:
            series.append(uplot.Series(label=s.label, stroke=s.color, width=1.5,
                                       dash=s.dash or (), points=uplot.Series_Points(show=False)))
        series.append(uplot.Series(label="now", stroke=MARKER_COLOR, width=1.5,
                                   points=uplot.Series_Points(show=False)))
        self.handle = gui.add_uplot(
            data=(np.zeros(2), *[np.zeros(2) for _ in range(len(spec.series) + 1)]),
            series=tuple(series), title=f"{spec.title} ({spec.unit})", height=height,
            scales={"x": uplot.Scale(time=False, auto=True), "y": uplot.Scale(auto=True)},
            legend=uplot.Legend(show=True, live=False), aspect=2.0)

    def set_sources(self, sources: Sequence[ColumnSource], t_source: Sequence[np.ndarray]) -> None:
        """Load the columns: ``sources[k]`` gives run k's columns, ``t_source[k]`` its times.

        Ghost runs are interpolated on the selected run's time grid.
        """
        t = np.asarray(t_source[0], dtype=float)
        stride = max(1, math.ceil(len(t) / self.max_points))
        x = t[::stride]
        ys = []
        for s in self.spec.series:
            col = sources[s.source](s.column) if s.source < len(sources) else None
            if col is None:
                ys.append(np.zeros(len(x)))
                continue
            y = np.nan_to_num(np.asarray(col, dtype=float) * s.scale, nan=0.0, posinf=0.0, neginf=0.0)
            ys.append(y[::stride] if s.source == 0 else np.interp(x, t_source[s.source], y))
        self._x, self._ys = x, ys
        lo = min((float(y.min()) for y in ys if y.size), default=-1.0)
        hi = max((float(y.max()) for y in ys if y.size), default=1.0)
        pad = 0.05 * (hi - lo) if hi > lo else 1.0
        self._lo, self._hi = lo - pad, hi + pad
        self.handle.scales = {"x": uplot.Scale(time=False, auto=True),
                              "y": uplot.Scale(auto=False, range=(self._lo, self._hi))}

    def show(self, t: float) -> None:
        """Send the loaded data with the marker at ``t`` (s)."""
        x, ys = self._x, self._ys
        i = int(np.searchsorted(x, t))
        xt = np.concatenate([x[:i], [t, t, t], x[i:]])
        cols = []
        for y in ys:
            v = float(np.interp(t, x, y)) if x.size else math.nan
            cols.append(np.concatenate([y[:i], [v, v, v], y[i:]]))
        marker = np.full(len(xt), self._lo)
        marker[i + 1] = self._hi
        self.handle.data = (xt, *cols, marker)
