"""The rig in Foxglove's 3D panel, read generically from an MjModel: one frame per body,
``foxglove.FrameTransforms`` from the recorded joint positions, and a ``foxglove.SceneUpdate``
drawing every visible geom in its body's frame. Nothing here names a shape: a change of the
MJCF (geoms, bodies, meshes) shows in Foxglove as it is.

Frames: body 0 is ``world``; every other body is its name (``body<i>`` if unnamed), child
of its parent body, so the tree of the Aero 2 reads world -> base -> yaw_body -> arm ->
front_rotor, back_rotor (and dummy_mass, the rig's rotor bodies, when the model has them).
A body's transform to its parent is its ``body_pos``/``body_quat`` followed by its joints,
as ``mj_kinematics`` composes them (hinge: rotation about the axis through the joint's
anchor by ``qpos - qpos0``; slide: translation; ball: the joint's quaternion).

Joint positions come from the recording (:func:`joint_sources`): ``pitch`` and ``yaw`` from
``state.*``, the dummy mass's ball joint from its quaternion columns, and a hinge whose speed
is recorded (the rig's rotor spin, ``rotor.*_speed``) from that speed integrated over the
control ticks. Any other joint stays at ``qpos0``.

Geoms (groups 0-2, MuJoCo's visible default, alpha > 0): box -> cube, sphere -> sphere,
ellipsoid -> sphere scaled per axis, cylinder -> cylinder, capsule -> cylinder and two
spheres, plane -> a thin cube, mesh -> triangle list (its compiled vertices); height fields
and SDFs are left out. Colour: the geom's rgba, or its material's when the geom keeps the
default rgba.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import orjson

from twin.plant.dummy_mass import JOINT as DUMMY_JOINT
from twin.plant.dummy_mass import QUAT_COLUMNS
from twin.plant.rotor import SPEED_COLUMNS, SPIN_JOINTS

__all__ = ["FRAME_WORLD", "FrameTree", "JointSource", "joint_sources", "scene_update_json", "json_rows",
           "number_column", "number_columns"]

FRAME_WORLD = "world"
_DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0], dtype=np.float32)
_VISIBLE_GROUPS = 3


@dataclass(frozen=True)
class JointSource:
    """Where a joint's qpos comes from: ``columns`` of the recording (one per qpos entry),
    ``integrate``: the column is a speed (rad/s) to integrate over the control period."""

    joint: int
    columns: tuple[str, ...]
    integrate: bool = False


def joint_sources(model: mujoco.MjModel, columns: Sequence[str]) -> list[JointSource]:
    """The joints whose positions the recording ``columns`` give (module docstring)."""
    have = set(columns)
    names = {model.joint(j).name: j for j in range(model.njnt)}
    wanted = [("pitch", ("state.pitch",), False), ("yaw", ("state.yaw",), False),
              (DUMMY_JOINT, QUAT_COLUMNS, False)]
    wanted += [(SPIN_JOINTS[c.split(".")[1].removesuffix("_speed")], (c,), True) for c in SPEED_COLUMNS]
    return [JointSource(names[j], cols, integ) for j, cols, integ in wanted
            if j in names and set(cols) <= have]


def _name(model: mujoco.MjModel, body: int) -> str:
    return FRAME_WORLD if body == 0 else (model.body(body).name or f"body{body}")


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products of quaternions (n, 4) w x y z (either may be one row)."""
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1], a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _qrot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vectors v (n, 3) rotated by unit quaternions q (n, 4) (either may be one row)."""
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


_TRANSFORM = ('{"timestamp":{"sec":%s,"nsec":%s},"parent_frame_id":PARENT,"child_frame_id":CHILD,'
              '"translation":{"x":%s,"y":%s,"z":%s},"rotation":{"x":%s,"y":%s,"z":%s,"w":%s}}')


class FrameTree:
    """The body frames of ``model`` and their transforms from recorded rows.

    ``moving`` are the bodies with at least one joint (their transform changes), ``fixed``
    the others (one transform for the whole run)."""

    def __init__(self, model: mujoco.MjModel, columns: Sequence[str]) -> None:
        self.model = model
        self.names = [_name(model, b) for b in range(model.nbody)]
        self.parents = [self.names[int(model.body_parentid[b])] for b in range(model.nbody)]
        self.moving = [b for b in range(1, model.nbody) if model.body_jntnum[b] > 0]
        self.fixed = [b for b in range(1, model.nbody) if model.body_jntnum[b] == 0]
        self.sources = joint_sources(model, columns)
        self._col = {c: i for i, c in enumerate(columns)}
        self._angle = {s.joint: 0.0 for s in self.sources if s.integrate}  # running integral, rad

    def qpos(self, rows: np.ndarray, period: float) -> np.ndarray:
        """(n, nq) joint positions of ``rows`` (consecutive control ticks ``period`` s apart);
        integrated joints continue from the previous call."""
        q = np.tile(self.model.qpos0, (len(rows), 1))
        for s in self.sources:
            adr = int(self.model.jnt_qposadr[s.joint])
            values = rows[:, [self._col[c] for c in s.columns]]
            if s.integrate:
                speed = np.nan_to_num(values[:, 0])
                angle = self._angle[s.joint] + np.concatenate([[0.0], np.cumsum(speed[:-1] * period)])
                if len(rows):
                    self._angle[s.joint] = float(angle[-1] + speed[-1] * period)
                values = np.mod(angle, 2 * np.pi)[:, None] + self.model.qpos0[adr]
            q[:, adr:adr + len(s.columns)] = values
        return q

    def local(self, body: int, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Translation (n, 3) and rotation (n, 4, w x y z) of ``body`` in its parent's frame."""
        m = self.model
        n = len(qpos)
        pos, quat = m.body_pos[body][None, :], m.body_quat[body][None, :]
        for j in range(int(m.body_jntadr[body]), int(m.body_jntadr[body] + m.body_jntnum[body])):
            adr, kind, jpos = int(m.jnt_qposadr[j]), int(m.jnt_type[j]), m.jnt_pos[j][None, :]
            anchor = _qrot(quat, jpos) + pos
            if kind == mujoco.mjtJoint.mjJNT_HINGE:
                half = 0.5 * (qpos[:, adr] - m.qpos0[adr])
                rot = np.column_stack([np.cos(half), np.sin(half)[:, None] * m.jnt_axis[j]])
            elif kind == mujoco.mjtJoint.mjJNT_BALL:
                rot = qpos[:, adr:adr + 4] / np.linalg.norm(qpos[:, adr:adr + 4], axis=1, keepdims=True)
            elif kind == mujoco.mjtJoint.mjJNT_SLIDE:
                pos = pos + _qrot(quat, m.jnt_axis[j][None, :]) * (qpos[:, adr:adr + 1] - m.qpos0[adr])
                continue
            else:  # a free joint: its qpos is the pose in the world (parent) frame
                pos, quat = qpos[:, adr:adr + 3], qpos[:, adr + 3:adr + 7]
                continue
            quat = _qmul(quat, rot)
            pos = anchor - _qrot(quat, jpos)
        return np.broadcast_to(pos, (n, 3)), np.broadcast_to(quat, (n, 4))

    def _template(self, bodies: Sequence[int]) -> bytes:
        return ",".join(_TRANSFORM.replace("PARENT", _js(self.parents[b])).replace("CHILD", _js(self.names[b]))
                        for b in bodies).encode()

    def transforms_json(self, qpos: np.ndarray, log_ns: np.ndarray, full: np.ndarray) -> list[bytes]:
        """One ``foxglove.FrameTransforms`` JSON message per row of ``qpos``, at ``log_ns`` (ns):
        the moving bodies' transforms, and at the rows ``full`` (indices) every body's."""
        n = len(qpos)
        if not n:
            return []
        sec, nsec = _time_columns(log_ns)
        cols = []
        for b in self.moving:
            pos, quat = self.local(b, qpos)
            cols += [sec, nsec, *(number_column(pos[:, i]) for i in range(3)),
                     *(number_column(quat[:, i]) for i in (1, 2, 3, 0))]
        moving = json_rows(self._template(self.moving), cols) if self.moving else [b""] * n
        out = [b'{"transforms":[' + frag + b"]}" for frag in moving]
        if self.fixed and len(full):
            pose = [self.local(b, qpos[:1]) for b in self.fixed]
            values = [v for p, q in pose for v in (*p[0], q[0, 1], q[0, 2], q[0, 3], q[0, 0])]
            numbers = number_column(np.array(values))
            fixed = self._template(self.fixed)
            sep = b"," if self.moving else b""
            for i in full.tolist():
                stamps = [sec[i], nsec[i]]
                args = tuple(v for k in range(len(self.fixed)) for v in (*stamps, *numbers[7 * k:7 * k + 7]))
                out[i] = b'{"transforms":[' + moving[i] + sep + fixed % args + b"]}"
        return out


def _js(text: str) -> str:
    return orjson.dumps(text).decode()


def number_column(values: np.ndarray) -> list[bytes]:
    """JSON numbers of a float column (shortest round trip; non-finite -> null)."""
    return orjson.dumps(np.ascontiguousarray(values, dtype=np.float64),
                        option=orjson.OPT_SERIALIZE_NUMPY)[1:-1].split(b",")


def number_columns(values: np.ndarray) -> list[list[bytes]]:
    """:func:`number_column` of every column of ``values`` (n, k), in one orjson call."""
    if not values.shape[0]:
        return [[] for _ in range(values.shape[1])]
    text = orjson.dumps(np.ascontiguousarray(values.T, dtype=np.float64), option=orjson.OPT_SERIALIZE_NUMPY)
    return [col.split(b",") for col in text[2:-2].split(b"],[")]


def _time_columns(log_ns: np.ndarray) -> tuple[list[bytes], list[bytes]]:
    ns = np.asarray(log_ns, np.int64)
    return (orjson.dumps(ns // 1_000_000_000, option=orjson.OPT_SERIALIZE_NUMPY)[1:-1].split(b","),
            orjson.dumps(ns % 1_000_000_000, option=orjson.OPT_SERIALIZE_NUMPY)[1:-1].split(b","))


def json_rows(template: bytes, columns: Sequence[list[bytes]]) -> list[bytes]:
    """``template % row`` for each row of the formatted ``columns`` (one ``%s`` per column)."""
    if not columns or not len(columns[0]):
        return []
    return [template % row for row in zip(*columns)]


# ---- the scene ------------------------------------------------------------------------------

def _pose(pos, quat) -> dict:
    return {"position": dict(zip("xyz", map(float, pos))),
            "orientation": {"x": float(quat[1]), "y": float(quat[2]), "z": float(quat[3]), "w": float(quat[0])}}


def _rgba(model: mujoco.MjModel, g: int) -> dict:
    rgba = model.geom_rgba[g]
    mat = int(model.geom_matid[g])
    if mat >= 0 and np.array_equal(rgba, _DEFAULT_RGBA):
        rgba = model.mat_rgba[mat]
    return dict(zip("rgba", map(float, rgba)))


def _primitives(model: mujoco.MjModel, g: int) -> dict[str, list[dict]]:
    """Foxglove primitives of geom ``g`` in its body's frame."""
    kind, size = int(model.geom_type[g]), model.geom_size[g]
    pos, quat, color = model.geom_pos[g], model.geom_quat[g], _rgba(model, g)
    G = mujoco.mjtGeom
    if kind == G.mjGEOM_BOX:
        return {"cubes": [{"pose": _pose(pos, quat), "size": dict(zip("xyz", map(float, 2 * size))), "color": color}]}
    if kind in (G.mjGEOM_SPHERE, G.mjGEOM_ELLIPSOID):
        radii = size if kind == G.mjGEOM_ELLIPSOID else np.full(3, size[0])
        return {"spheres": [{"pose": _pose(pos, quat), "size": dict(zip("xyz", map(float, 2 * radii))),
                             "color": color}]}
    if kind in (G.mjGEOM_CYLINDER, G.mjGEOM_CAPSULE):
        d, length = 2 * float(size[0]), 2 * float(size[1])
        out = {"cylinders": [{"pose": _pose(pos, quat), "size": {"x": d, "y": d, "z": length},
                              "bottom_scale": 1.0, "top_scale": 1.0, "color": color}]}
        if kind == G.mjGEOM_CAPSULE:
            axis = _qrot(np.asarray(quat, float), np.array([0.0, 0.0, 1.0]))
            out["spheres"] = [{"pose": _pose(pos + s * size[1] * axis, quat), "size": {"x": d, "y": d, "z": d},
                               "color": color} for s in (-1.0, 1.0)]
        return out
    if kind == G.mjGEOM_PLANE:
        sx, sy = (float(v) if v > 0 else 5.0 for v in size[:2])
        return {"cubes": [{"pose": _pose(pos, quat), "size": {"x": 2 * sx, "y": 2 * sy, "z": 1e-3}, "color": color}]}
    if kind == G.mjGEOM_MESH:
        mesh = int(model.geom_dataid[g])
        v0, f0 = int(model.mesh_vertadr[mesh]), int(model.mesh_faceadr[mesh])
        verts = model.mesh_vert[v0:v0 + int(model.mesh_vertnum[mesh])]
        faces = model.mesh_face[f0:f0 + int(model.mesh_facenum[mesh])]
        points = [dict(zip("xyz", map(float, p))) for p in verts[faces.reshape(-1)]]
        return {"triangles": [{"pose": _pose(pos, quat), "points": points, "color": color, "colors": [],
                               "indices": []}]}
    return {}


def scene_update_json(model: mujoco.MjModel, log_ns: int = 0) -> bytes:
    """A ``foxglove.SceneUpdate`` JSON message: one entity per body with visible geoms, in that
    body's frame (``frame_locked``: it follows the frame's transforms), lasting until replaced."""
    sec, nsec = divmod(int(log_ns), 1_000_000_000)
    entities = []
    for b in range(model.nbody):
        prims: dict[str, list[dict]] = {}
        for g in range(int(model.body_geomadr[b]), int(model.body_geomadr[b] + model.body_geomnum[b])):
            if model.geom_group[g] >= _VISIBLE_GROUPS or model.geom_rgba[g][3] == 0:
                continue
            for key, items in _primitives(model, g).items():
                prims.setdefault(key, []).extend(items)
        if prims:
            entities.append({"timestamp": {"sec": sec, "nsec": nsec}, "frame_id": _name(model, b),
                             "id": _name(model, b), "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": True,
                             "metadata": [], **prims})
    return orjson.dumps({"deletions": [], "entities": entities})
