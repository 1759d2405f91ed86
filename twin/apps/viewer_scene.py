"""The 3D part of the viewer: the selected run through mjviser, the others as ghosts.

The selected run is drawn by :class:`mjviser.ViserMujocoScene` (MuJoCo geoms, materials
and the floor mapped to viser nodes; ``update_from_mjdata`` moves them). mjviser draws
one model per server (its node names are fixed) with opaque materials, so the other
runs are drawn here as translucent single-colour "ghosts": each moving body's visible
geoms merged into one mesh with mjviser's own ``merge_geoms`` (same geometry, body
frame), placed at the body's pose each time the time changes. mjviser bakes each geom's
colour in when it builds the scene, so the blur disc of a fast propeller
(:mod:`twin.plant.propellers`) is drawn here too: a translucent disc shown while the rotor
turns faster than the blur speed.
"""

from __future__ import annotations

from collections.abc import Sequence
from threading import RLock

import mujoco
import numpy as np
import viser
from mjviser import ViserMujocoScene
from mjviser.conversions import is_fixed_body, merge_geoms

from twin.io.replay import Replay
from twin.plant.propellers import ROTORS, blur_fraction

__all__ = ["Aero2Scene", "GHOST_COLORS", "set_default_camera"]

GHOST_COLORS = ((230, 120, 30), (40, 170, 90), (170, 60, 200), (200, 40, 60), (40, 150, 200))
"""RGB colours of ghosts 1, 2, ... (cycled)."""

_VISIBLE_GROUPS = (0, 1, 2)  # the geom groups mjviser shows by default


def set_default_camera(server: viser.ViserServer) -> None:
    """Initial camera: oblique view of the rig from 1 m (metres, z up)."""
    server.scene.set_up_direction("+z")
    server.initial_camera.position = (0.75, -0.75, 0.7)
    server.initial_camera.look_at = (0.0, 0.0, 0.3)


class _Ghost:
    """Translucent copy of one run's moving bodies."""

    def __init__(self, server: viser.ViserServer, replay: Replay, name: str,
                 color: tuple[int, int, int], opacity: float) -> None:
        self.replay = replay
        self.data = mujoco.MjData(replay.model)
        m = replay.model
        self.handles: list[tuple[int, viser.MeshHandle]] = []
        for body in range(m.nbody):
            if is_fixed_body(m, body):
                continue
            geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == body
                     and m.geom_group[g] in _VISIBLE_GROUPS and m.geom_rgba[g, 3] > 0]
            if not geoms:
                continue
            mesh = merge_geoms(m, geoms)
            handle = server.scene.add_mesh_simple(
                f"/ghosts/{name}/body{body}", np.asarray(mesh.vertices, dtype=np.float32),
                np.asarray(mesh.faces, dtype=np.uint32), color=color, opacity=opacity,
                cast_shadow=False, receive_shadow=False)
            self.handles.append((body, handle))

    def update(self, t: float) -> None:
        self.replay.pose(self.data, t)
        for body, handle in self.handles:
            handle.position = self.data.xpos[body].copy()
            handle.wxyz = self.data.xquat[body].copy()


class _BlurDiscs:
    """The blur discs of one run's propellers, shown while a rotor is fast (blur >= 1/2)."""

    COLOR = (150, 152, 158)
    OPACITY = 0.4

    def __init__(self, server: viser.ViserServer, replay: Replay) -> None:
        m = replay.model
        self.replay = replay
        self.discs: list[tuple[str, int, viser.MeshHandle]] = []
        for rotor in ROTORS:
            geom = m.geom(f"{rotor}_blur").id
            mesh = merge_geoms(m, [geom])
            handle = server.scene.add_mesh_simple(
                f"/blur/{rotor}", np.asarray(mesh.vertices, dtype=np.float32), np.asarray(mesh.faces, dtype=np.uint32),
                color=self.COLOR, opacity=self.OPACITY, cast_shadow=False, receive_shadow=False, visible=False)
            self.discs.append((rotor, int(m.geom_bodyid[geom]), handle))

    def update(self, data: mujoco.MjData, t: float) -> None:
        for rotor, body, handle in self.discs:
            handle.position = data.xpos[body].copy()
            handle.wxyz = data.xquat[body].copy()
            handle.visible = blur_fraction(self.replay.propellers.speed_at(rotor, t)) >= 0.5


class Aero2Scene:
    """Runs drawn in one viser scene: ``replays[primary]`` opaque, the others as ghosts.

    Args:
        server: the viser server.
        replays: the runs (at least one).
        primary: index of the run drawn in full.
        ghost_opacity: opacity of the ghosts, 0-1.
    """

    def __init__(self, server: viser.ViserServer, replays: Sequence[Replay], *, primary: int = 0,
                 ghost_opacity: float = 0.3) -> None:
        if not replays:
            raise ValueError("Aero2Scene: expected at least one run")
        self.server = server
        self.replays = list(replays)
        self.ghost_opacity = ghost_opacity
        self._lock = RLock()
        self.t = 0.0
        self.primary = -1
        self.mj_scene: ViserMujocoScene | None = None
        self.data: mujoco.MjData | None = None
        self.ghosts: list[_Ghost] = []
        self.blur: _BlurDiscs | None = None
        self.set_primary(primary)

    def set_primary(self, index: int) -> None:
        """Draw run ``index`` in full and the others as ghosts (rebuilds the scene)."""
        if not 0 <= index < len(self.replays):
            raise IndexError(f"run index {index}: expected 0..{len(self.replays) - 1}")
        with self._lock:
            if index == self.primary:
                return
            self.server.scene.reset()
            primary = self.replays[index]
            self.mj_scene = ViserMujocoScene(self.server, primary.model, num_envs=1)
            self.mj_scene.camera_tracking_enabled = False  # fixed base: keep the floor at z = 0
            self.data = mujoco.MjData(primary.model)
            self.blur = _BlurDiscs(self.server, primary) if primary.propellers is not None else None
            others = [r for i, r in enumerate(self.replays) if i != index]
            self.ghosts = [_Ghost(self.server, r, f"g{k}", GHOST_COLORS[k % len(GHOST_COLORS)],
                                  self.ghost_opacity) for k, r in enumerate(others)]
            self.primary = index
            self.update(self.t)

    def update(self, t: float) -> None:
        """Move every run to its recorded pose at time ``t`` (s)."""
        with self._lock:
            self.t = t
            with self.server.atomic():
                self.replays[self.primary].pose(self.data, t)
                self.mj_scene.update_from_mjdata(self.data)
                if self.blur is not None:
                    self.blur.update(self.data, t)
                for ghost in self.ghosts:
                    ghost.update(t)

    def body_pose(self, body: str) -> tuple[np.ndarray, np.ndarray]:
        """Position (m) and wxyz quaternion of ``body`` of the primary run as last sent to viser."""
        m = self.replays[self.primary].model
        bid = m.body(body).id
        for group in self.mj_scene._mesh_groups:  # mjviser keeps one batched handle per geometry
            hits = np.flatnonzero(group.body_ids == bid)
            if hits.size:
                return (np.asarray(group.handle.batched_positions)[hits[0]],
                        np.asarray(group.handle.batched_wxyzs)[hits[0]])
        raise KeyError(f"body {body!r} has no visible geometry in the scene")
