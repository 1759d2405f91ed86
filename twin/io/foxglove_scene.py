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

Propellers (:func:`propeller_sources`, as :mod:`twin.plant.propellers` poses them for the
video and the viewer): in rig mode they turn with the rotor hinge above; in Table-1 mode the
propeller body (``front_prop``, ``back_prop``) has no joint, and its frame turns about its z
axis by the integral of the rotor speed that the motor-lag state ``act.*`` (V) gives through
the measured speed-voltage curve. Above 30 rad/s the blades fade and the translucent blur
disc appears (:func:`twin.plant.propellers.blur_fraction`): :class:`SceneMessages` sends the
propeller entities again whenever the blur, in steps of 1/:data:`BLUR_LEVELS`, changes.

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
from twin.plant.propellers import ROTORS, SPIN_SIGN, blur_alphas, blur_fraction, speed_of_voltage
from twin.plant.rotor import SPEED_COLUMNS, SPIN_JOINTS

__all__ = ["FRAME_WORLD", "FrameTree", "JointSource", "joint_sources", "PropellerSource", "propeller_sources",
           "SceneMessages", "BLUR_LEVELS", "scene_update_json", "json_rows", "number_column", "number_columns"]

FRAME_WORLD = "world"
BLUR_LEVELS = 10
"""Steps of the blur fraction (0 to 1) at which the propellers are sent again."""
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


@dataclass(frozen=True)
class PropellerSource:
    """A propeller of the model and the recording column of its rotor's speed.

    ``column`` is ``rotor.<rotor>_speed`` (rad/s, rig mode) or, with ``from_voltage``, the
    motor-lag state ``act.<rotor>`` (V, Table-1 mode); ``turned``: the propeller body has no
    hinge above it, so its frame turns about its z axis (direction ``sign``)."""

    rotor: str
    body: int
    blades: tuple[int, ...]
    disc: int
    column: str
    from_voltage: bool
    turned: bool
    sign: float

    def speed(self, values: np.ndarray) -> np.ndarray:
        """Rotor speed, rad/s, from the values of :attr:`column`."""
        values = np.nan_to_num(np.asarray(values, dtype=float))
        return speed_of_voltage(values) if self.from_voltage else values


def propeller_sources(model: mujoco.MjModel, columns: Sequence[str]) -> list[PropellerSource]:
    """The propellers (``*_prop`` bodies with ``*_blade*`` and ``*_blur`` geoms) whose rotor
    speed the recording ``columns`` give: [] when the model or the log has none."""
    have = set(columns)
    found = []
    for rotor in ROTORS:
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{rotor}_prop")
        disc = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{rotor}_blur")
        if body < 0 or disc < 0:
            return []
        hinge = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, SPIN_JOINTS[rotor])
        speed_col, lag_col = f"rotor.{rotor}_speed", f"act.{rotor}"
        if hinge >= 0 and speed_col in have:
            column, from_voltage = speed_col, False
        elif hinge < 0 and lag_col in have:
            column, from_voltage = lag_col, True
        else:
            return []
        blades = tuple(g for g in range(model.ngeom)
                       if model.geom_bodyid[g] == body and model.geom(g).name.startswith(f"{rotor}_blade"))
        found.append(PropellerSource(rotor, body, blades, disc, column, from_voltage, hinge < 0, SPIN_SIGN[rotor]))
    return found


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

    ``moving`` are the bodies with at least one joint or a turned propeller (their transform
    changes), ``fixed`` the others (one transform for the whole run). ``propellers`` are the
    model's propellers with a recorded rotor speed (:func:`propeller_sources`)."""

    def __init__(self, model: mujoco.MjModel, columns: Sequence[str]) -> None:
        self.model = model
        self.names = [_name(model, b) for b in range(model.nbody)]
        self.parents = [self.names[int(model.body_parentid[b])] for b in range(model.nbody)]
        self.propellers = propeller_sources(model, columns)
        self.turned = {p.body: (model.nq + k, p.sign) for k, p in enumerate(q for q in self.propellers if q.turned)}
        """Propeller body -> (its column in :meth:`qpos`, spin direction about its z axis)."""
        self.moving = [b for b in range(1, model.nbody) if model.body_jntnum[b] > 0 or b in self.turned]
        self.fixed = [b for b in range(1, model.nbody) if b not in self.moving]
        self.sources = joint_sources(model, columns)
        self._col = {c: i for i, c in enumerate(columns)}
        self._angle: dict[object, float] = {}  # running integrals of the speeds, rad

    def _integral(self, key: object, speed: np.ndarray, period: float) -> np.ndarray:
        """The angle, rad, at each row of ``speed`` (rad/s, rows ``period`` s apart): the sum of
        the earlier rows' speed x period, continuing from the previous call for ``key``. The
        sum runs left to right from the running total, so rows given in blocks give the same
        angles, to the last bit, as rows given at once."""
        if not len(speed):
            return np.zeros(0)
        steps = speed * period
        angle = np.cumsum(np.concatenate([[self._angle.get(key, 0.0)], steps[:-1]]))
        self._angle[key] = float(angle[-1] + steps[-1])
        return np.mod(angle, 2 * np.pi)

    def qpos(self, rows: np.ndarray, period: float) -> np.ndarray:
        """(n, nq + number of turned propellers) joint positions of ``rows`` (consecutive
        control ticks ``period`` s apart), then the turned propellers' angles (rad);
        integrated angles continue from the previous call."""
        q = np.tile(self.model.qpos0, (len(rows), 1))
        for s in self.sources:
            adr = int(self.model.jnt_qposadr[s.joint])
            values = rows[:, [self._col[c] for c in s.columns]]
            if s.integrate:
                values = self._integral(s.joint, np.nan_to_num(values[:, 0]), period)[:, None] + self.model.qpos0[adr]
            q[:, adr:adr + len(s.columns)] = values
        turned = [self._integral(p.body, self.rotor_speed(p, rows), period)
                  for p in self.propellers if p.turned]
        return np.column_stack([q, *turned]) if turned else q

    def rotor_speed(self, prop: PropellerSource, rows: np.ndarray) -> np.ndarray:
        """The rotor speed of ``prop`` at each of ``rows``, rad/s."""
        return prop.speed(rows[:, self._col[prop.column]])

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
        if body in self.turned:  # a propeller without a hinge: it turns about its own z axis
            col, sign = self.turned[body]
            half = 0.5 * qpos[:, col]
            quat = _qmul(quat, np.column_stack([np.cos(half), np.zeros((n, 2)), sign * np.sin(half)]))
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


def _rgba(model: mujoco.MjModel, g: int, alpha: float | None = None) -> dict:
    rgba = model.geom_rgba[g]
    mat = int(model.geom_matid[g])
    if mat >= 0 and np.array_equal(rgba, _DEFAULT_RGBA):
        rgba = model.mat_rgba[mat]
    color = dict(zip("rgba", map(float, rgba)))
    if alpha is not None:
        color["a"] = float(alpha)
    return color


def _primitives(model: mujoco.MjModel, g: int, alpha: float | None = None) -> dict[str, list[dict]]:
    """Foxglove primitives of geom ``g`` in its body's frame (``alpha``: instead of the geom's)."""
    kind, size = int(model.geom_type[g]), model.geom_size[g]
    pos, quat, color = model.geom_pos[g], model.geom_quat[g], _rgba(model, g, alpha)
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


def _entity(model: mujoco.MjModel, body: int, alphas: dict[int, float], sec: int, nsec: int) -> dict | None:
    """The entity of ``body``'s visible geoms (``alphas``: geom -> alpha instead of the model's)."""
    prims: dict[str, list[dict]] = {}
    for g in range(int(model.body_geomadr[body]), int(model.body_geomadr[body] + model.body_geomnum[body])):
        alpha = alphas.get(g, float(model.geom_rgba[g][3]))
        if model.geom_group[g] >= _VISIBLE_GROUPS or alpha == 0:
            continue
        for key, items in _primitives(model, g, alphas.get(g)).items():
            prims.setdefault(key, []).extend(items)
    if not prims:
        return None
    return {"timestamp": {"sec": sec, "nsec": nsec}, "frame_id": _name(model, body), "id": _name(model, body),
            "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": True, "metadata": [], **prims}


def _entities_json(entities: Sequence[dict | None]) -> bytes:
    """The JSON of ``entities`` (None left out), comma-separated, for :func:`_update`."""
    return b",".join(orjson.dumps(e) for e in entities if e is not None)


def _update(*entities_json: bytes) -> bytes:
    """A SceneUpdate message of the entity JSON fragments (:func:`_entities_json`)."""
    return b'{"deletions":[],"entities":[' + b",".join(j for j in entities_json if j) + b"]}"


def scene_update_json(model: mujoco.MjModel, log_ns: int = 0) -> bytes:
    """A ``foxglove.SceneUpdate`` JSON message: one entity per body with visible geoms, in that
    body's frame (``frame_locked``: it follows the frame's transforms), lasting until replaced."""
    sec, nsec = divmod(int(log_ns), 1_000_000_000)
    return _update(_entities_json([_entity(model, b, {}, sec, nsec) for b in range(model.nbody)]))


class SceneMessages:
    """The ``foxglove.SceneUpdate`` messages of a run: the whole scene at chosen rows, and the
    propellers alone whenever their blur level (:data:`BLUR_LEVELS` steps) changes, so that
    the blades fade and the disc appears as in the video.

    Args:
        model: the run's model.
        propellers: its propellers with a recorded speed (:attr:`FrameTree.propellers`).
    """

    def __init__(self, model: mujoco.MjModel, propellers: Sequence[PropellerSource]) -> None:
        self.model, self.propellers = model, tuple(propellers)
        spun = {p.body for p in self.propellers}
        self._still = _entities_json([_entity(model, b, {}, 0, 0) for b in range(model.nbody) if b not in spun])
        self._prop_json: dict[tuple[int, int], bytes] = {}  # (propeller, blur level) -> its entity's JSON
        self._levels: tuple[int, ...] | None = None  # the blur levels last sent

    def _props(self, levels: tuple[int, ...]) -> bytes:
        """The JSON of the propellers' entities at blur ``levels`` (one per propeller)."""
        for key in enumerate(levels):
            if key not in self._prop_json:
                p, level = self.propellers[key[0]], key[1]
                blades, disc = blur_alphas(level / BLUR_LEVELS, self.model.geom_rgba[list(p.blades), 3])
                alphas = dict(zip(p.blades, map(float, blades))) | {p.disc: float(disc)}
                self._prop_json[key] = _entities_json([_entity(self.model, p.body, alphas, 0, 0)])
        return b",".join(self._prop_json[key] for key in enumerate(levels))

    def encode(self, speeds: Sequence[np.ndarray], full: np.ndarray) -> tuple[np.ndarray, list[bytes]]:
        """(row indices, messages) for consecutive rows of rotor speeds ``speeds`` (one array,
        rad/s, per propeller): the whole scene at the rows ``full``, the propellers alone at
        the other rows where a blur level changes."""
        if not self.propellers:
            return full, [_update(self._still)] * len(full)
        levels = np.round(BLUR_LEVELS * np.column_stack([blur_fraction(w) for w in speeds])).astype(int)
        if not len(levels):
            return full[:0], []
        before = np.vstack([levels[:1] if self._levels is None else [self._levels], levels[:-1]])
        changed = np.any(levels != before, axis=1)
        if self._levels is None:
            changed[0] = True
        self._levels = tuple(levels[-1].tolist())
        whole = np.zeros(len(levels), bool)
        whole[full] = True
        rows = np.flatnonzero(whole | changed)
        messages = [_update(self._still, self._props(tuple(levels[i].tolist()))) if whole[i]
                    else _update(self._props(tuple(levels[i].tolist()))) for i in rows.tolist()]
        return rows, messages
