"""``aero2-twin view`` on four-wing MAV flights: the page of :mod:`twin.apps.viewer` for their logs.

The 3D scene (:class:`FwmavScene`) draws the vehicle through mjviser from its own model
(:func:`twin.plant.fwmav.model.build_fwmav_model`), posed per frame from the logged position,
attitude and flapping phase (:meth:`twin.io.fwmav_replay.FwmavReplay.pose`: the free joint
and the flapping wings); other flights are translucent ghosts. mjviser merges a body's
geoms into one mesh when it builds the scene, so the four wings are left out of that mesh
and drawn as their own viser nodes, each placed per frame at its geom's world pose
(``geom_xpos``, ``geom_xmat``): they flap at the logged phase. The readout gives time, roll,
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

import mujoco
import numpy as np
import trimesh
import viser

from twin.apps.viewer import R2D, LogViewer
from twin.apps.viewer_panels import PanelSpec, SeriesSpec
from twin.apps.viewer_scene import Aero2Scene
from twin.apps.viewer_server import DEFAULT_HOST, serve_until_interrupt
from twin.io.fwmav_replay import FwmavReplay, load_fwmav_replay
from twin.plant.fwmav.model import WINGS

__all__ = ["FwmavLogViewer", "FwmavScene", "FlappingWings", "fwmav_panels", "serve_fwmav_logs"]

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


class FlappingWings:
    """The four wings of one flight as viser nodes (a box each, the wing's size and its
    material's colour), moved to their geoms' world poses by :meth:`update`."""

    def __init__(self, server: viser.ViserServer, model: mujoco.MjModel) -> None:
        self.handles: list[tuple[int, viser.MeshHandle]] = []
        for name in WINGS:
            gid = model.geom(name).id
            box = trimesh.creation.box(extents=2.0 * model.geom_size[gid])
            rgba = model.mat_rgba[model.geom_matid[gid]]      # the wings' membrane material (models/fwmav.xml)
            handle = server.scene.add_mesh_simple(
                f"/wings/{name}", np.asarray(box.vertices, dtype=np.float32), np.asarray(box.faces, dtype=np.uint32),
                color=tuple(int(round(255 * c)) for c in rgba[:3]), opacity=float(rgba[3]), cast_shadow=False,
                receive_shadow=False)
            self.handles.append((gid, handle))

    def update(self, data: mujoco.MjData) -> None:
        """Place each wing at its geom's pose in ``data`` (after :meth:`FwmavReplay.pose`)."""
        q = np.zeros(4)
        for gid, handle in self.handles:
            mujoco.mju_mat2Quat(q, data.geom_xmat[gid])
            handle.position = data.geom_xpos[gid].copy()
            handle.wxyz = q.copy()


class FwmavScene(Aero2Scene):
    """:class:`twin.apps.viewer_scene.Aero2Scene` of MAV flights, the selected flight's wings
    flapping (:class:`FlappingWings`; the module docstring)."""

    def __init__(self, server: viser.ViserServer, replays: Sequence[FwmavReplay], **kw) -> None:
        self.wings: FlappingWings | None = None
        for r in replays:  # mjviser (and the ghosts) skip fully transparent geoms: the wings are nodes
            for name in WINGS:
                r.model.geom_rgba[r.model.geom(name).id, 3] = 0.0
        super().__init__(server, replays, **kw)

    def set_primary(self, index: int) -> None:
        with self._lock:
            if index == self.primary:
                return
            self.wings = None           # the scene is rebuilt: the old nodes go with it
            super().set_primary(index)
            self.wings = FlappingWings(self.server, self.replays[index].model)
            self.update(self.t)

    def update(self, t: float) -> None:
        with self._lock:
            super().update(t)
            if self.wings is not None:
                self.wings.update(self.data)

    def wing_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Position (m) and wxyz quaternion of wing ``name`` of the selected flight as last sent to viser."""
        gid = self.replays[self.primary].model.geom(name).id
        handle = next(h for g, h in self.wings.handles if g == gid)
        return np.asarray(handle.position), np.asarray(handle.wxyz)


class FwmavLogViewer(LogViewer):
    """:class:`twin.apps.viewer.LogViewer` for MAV flights (``replays``: :class:`FwmavReplay`)."""

    def _make_scene(self) -> FwmavScene:
        return FwmavScene(self.server, self.replays)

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
