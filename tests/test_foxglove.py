"""The log in Foxglove's terms: every message valid against its schema (the JSON schema stored
in the file, and Foxglove's own definition from foxglove-sdk), frames that reproduce MuJoCo's
kinematics, a scene read from the model's geoms, and the shipped layout's topics."""

from __future__ import annotations

import json
from datetime import datetime, timezone
from pathlib import Path

import jsonschema
import mujoco
import numpy as np
import pytest
import yaml
from google.protobuf import json_format
from mcap.reader import make_reader

from conftest import small_scenario
from twin.config.scenario import parse_scenario
from twin.io.foxglove_scene import FrameTree, scene_update_json
from twin.io.foxglove_schemas import SCHEMA_FILE, protobuf_class, schemas_from_sdk
from twin.io.log import read
from twin.io.log_stream import SCENE_TOPIC, TF_TOPIC
from twin.sim.instance import PlantInstance
from twin.pipeline.run import run_scenario

ROOT = Path(__file__).resolve().parent.parent
LAYOUT = ROOT / "twin" / "io" / "foxglove_layout.json"


@pytest.fixture(scope="module")
def dummy_log(tmp_path_factory) -> Path:
    """A 2 s run with the dummy mass (a ball joint: frames of every joint kind the rig has)."""
    out = tmp_path_factory.mktemp("fox")
    raw = small_scenario(duration=2.0, plant={"dummy_mass": {"initial_swing_deg": 20.0, "random_azimuth": False}})
    run_scenario(parse_scenario(raw), out)
    return out / "log.mcap"


def _timestamps_as_rfc3339(message: dict, timestamp_keys=("timestamp",)) -> dict:
    """Foxglove's JSON times ``{"sec", "nsec"}`` in protobuf's JSON mapping, so that the message
    parses into the SDK's definition: timestamps as RFC 3339 strings, durations as seconds."""
    def walk(v, key=None):
        if isinstance(v, dict):
            if set(v) == {"sec", "nsec"}:
                if key in timestamp_keys:
                    s = datetime.fromtimestamp(v["sec"], timezone.utc).strftime("%Y-%m-%dT%H:%M:%S")
                    return f"{s}.{v['nsec']:09d}Z"
                return f"{v['sec']}.{v['nsec']:09d}s"
            return {k: walk(x, k) for k, x in v.items()}
        if isinstance(v, list):
            return [walk(x, key) for x in v]
        return v
    return walk(message)


def test_the_shipped_json_schemas_are_those_of_the_installed_foxglove_sdk():
    assert json.loads(SCHEMA_FILE.read_text()) == schemas_from_sdk()


def test_every_message_validates_against_the_schema_in_the_file_and_foxglove_s_definition(dummy_log):
    with open(dummy_log, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        validators = {cid: jsonschema.Draft202012Validator(json.loads(summary.schemas[ch.schema_id].data))
                      for cid, ch in summary.channels.items()}
        for v in validators.values():
            jsonschema.Draft202012Validator.check_schema(v.schema)
        protos = {cid: protobuf_class(summary.schemas[ch.schema_id].name) for cid, ch in summary.channels.items()
                  if summary.schemas[ch.schema_id].name.startswith("foxglove.")}
        counts: dict[str, int] = {}
        for _s, channel, message in reader.iter_messages():
            body = json.loads(message.data)
            errors = list(validators[channel.id].iter_errors(body))
            assert not errors, (channel.topic, errors[0].message)
            if channel.id in protos:  # Foxglove's own definition: unknown fields or wrong types raise
                json_format.ParseDict(_timestamps_as_rfc3339(body), protos[channel.id]())
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == SCENE_TOPIC and {e["id"] for e in body["entities"]} >= {"base", "arm"}:
                counts["whole scene"] = counts.get("whole scene", 0) + 1
    assert counts[TF_TOPIC] == counts["/aero2/state"] == 200  # one FrameTransforms per logged tick
    assert counts["whole scene"] == 2  # the scene once per logged second (and the propellers as they blur)


def test_a_message_off_its_schema_is_caught_by_the_same_checks(dummy_log):
    with open(dummy_log, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        by_topic = {ch.topic: ch for ch in summary.channels.values()}
        tf_schema = json.loads(summary.schemas[by_topic[TF_TOPIC].schema_id].data)
        state_schema = json.loads(summary.schemas[by_topic["/aero2/state"].schema_id].data)
    bad_tf = {"transforms": [{"parent_frame_id": "world", "child_frame_id": "base", "rotation": {"w": "1"}}]}
    assert list(jsonschema.Draft202012Validator(tf_schema).iter_errors(bad_tf))
    with pytest.raises(json_format.ParseError):
        json_format.ParseDict({"transforms": [{"frame": "base"}]}, protobuf_class("foxglove.FrameTransforms")())
    assert list(jsonschema.Draft202012Validator(state_schema).iter_errors({"t": 0.0, "pitch": "0"}))


def test_the_frames_reproduce_mujoco_kinematics_at_the_logged_ticks(dummy_log):
    log = read(dummy_log)
    sc = parse_scenario(yaml.safe_load(log.scenario_yaml))
    model = PlantInstance.from_scenario(sc).model
    with open(dummy_log, "rb") as f:
        tf = [json.loads(m.data) for _s, _c, m in make_reader(f).iter_messages(topics=[TF_TOPIC])]
    tree = FrameTree(model, log.recording.columns)
    assert {"base", "yaw_body", "arm", "front_rotor", "back_rotor", "dummy_mass"} <= set(tree.names)
    data = mujoco.MjData(model)
    qpos = tree.qpos(log.recording.data, sc.control_period)
    rest = model.body_quat.copy()
    assert {tree.names[b] for b in tree.turned} == {"front_prop", "back_prop"}  # Table-1 mode: no rotor hinge
    for k in (0, 57, 199):
        frames = {t["child_frame_id"]: t for t in tf[k]["transforms"]}
        if k == 0:  # every frame in the first message of each second
            assert set(frames) == set(tree.names[1:])
        data.qpos[:] = qpos[k, :model.nq]
        for b, (_col, sign) in tree.turned.items():  # a propeller at its logged angle, turned as the video turns it
            angle = _spin_angles([(0, tf[k])], tree.names[b], rest[b], sign)[0]
            mujoco.mju_mulQuat(model.body_quat[b], rest[b], np.array([np.cos(angle / 2), 0, 0, sign * np.sin(angle / 2)]))
        mujoco.mj_kinematics(model, data)
        world = {"world": (np.zeros(3), np.array([1.0, 0, 0, 0]))}
        for b in range(1, model.nbody):  # compose the logged (or first) transforms down the tree
            name = tree.names[b]
            t = frames.get(name) or {x["child_frame_id"]: x for x in tf[0]["transforms"]}[name]
            p_pos, p_quat = world[tree.parents[b]]
            local = np.array([t["translation"][a] for a in "xyz"])
            q = np.array([t["rotation"][a] for a in "wxyz"])
            rotated = np.zeros(3)
            mujoco.mju_rotVecQuat(rotated, local, p_quat)
            quat = np.zeros(4)
            mujoco.mju_mulQuat(quat, p_quat, q)
            world[name] = (p_pos + rotated, quat)
            np.testing.assert_allclose(world[name][0], data.xpos[b], atol=1e-12, err_msg=name)
            assert abs(abs(np.dot(world[name][1], data.xquat[b])) - 1) < 1e-12, name
    pitch = log["state.pitch"]
    assert np.ptp(pitch) > 0.01  # the arm moved: the frames carry that motion
    assert np.ptp(_spin_angles([(0, m) for m in tf], "front_prop", rest[tree.names.index("front_prop")], 1.0)) > 1.0


def test_the_scene_is_read_from_the_model_s_geoms_and_follows_an_mjcf_change():
    model = mujoco.MjModel.from_xml_path(str(ROOT / "models" / "aero2.xml"))
    scene = json.loads(scene_update_json(model))
    visible = [g for g in range(model.ngeom) if model.geom_group[g] < 3 and model.geom_rgba[g][3] > 0]
    by_body = {e["id"]: e for e in scene["entities"]}
    assert set(by_body) == {model.body(int(model.geom_bodyid[g])).name for g in visible}
    assert all(e["frame_id"] == e["id"] and e["frame_locked"] for e in scene["entities"])
    spec = mujoco.MjSpec.from_file(str(ROOT / "models" / "aero2.xml"))
    spec.body("arm").add_geom(name="probe", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.01, 0.02, 0.03],
                              pos=[0.1, 0, 0], rgba=[1, 0, 0, 1], group=2)
    spec.body("arm").add_geom(name="capsule", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.01, 0.05, 0],
                              rgba=[0, 1, 0, 1], group=2)
    changed = json.loads(scene_update_json(spec.compile()))
    arm = {e["id"]: e for e in changed["entities"]}["arm"]
    probe = [c for c in arm["cubes"] if c["color"] == {"r": 1.0, "g": 0.0, "b": 0.0, "a": 1.0}]
    assert len(probe) == 1 and probe[0]["size"] == pytest.approx({"x": 0.02, "y": 0.04, "z": 0.06})
    assert probe[0]["pose"]["position"]["x"] == pytest.approx(0.1)
    green = [s for s in arm["spheres"] if s["color"]["g"] == 1.0]
    assert sorted(s["pose"]["position"]["z"] for s in green) == pytest.approx([-0.05, 0.05])  # capsule caps


def test_the_shipped_layout_names_topics_that_the_log_has(dummy_log):
    layout = json.loads(LAYOUT.read_text())
    text = json.dumps(layout)
    with open(dummy_log, "rb") as f:
        summary = make_reader(f).get_summary()
        schemas = {ch.topic: json.loads(summary.schemas[ch.schema_id].data) for ch in summary.channels.values()}
    paths = [p["value"] for panel in layout["configById"].values() for p in panel.get("paths", [])]
    assert paths, "the layout plots nothing"
    for path in paths:  # "/aero2/state.pitch" -> topic and field
        topic, _, field = path.partition(".")
        assert topic in schemas and field in schemas[topic]["properties"], path
    three_d = [panel for key, panel in layout["configById"].items() if key.startswith("3D!")]
    assert len(three_d) == 1 and SCENE_TOPIC in three_d[0]["topics"] and TF_TOPIC in text
    assert three_d[0]["followTf"] in {"base", "world"}


# ---- the propellers in Foxglove --------------------------------------------------------------

def _frames_and_scenes(path: Path) -> tuple[list[tuple[int, dict]], list[tuple[int, dict]]]:
    """(log time ns, message) of the /aero2/tf and /aero2/scene topics."""
    out: dict[str, list] = {TF_TOPIC: [], SCENE_TOPIC: []}
    with open(path, "rb") as f:
        for _s, channel, message in make_reader(f).iter_messages(topics=list(out)):
            out[channel.topic].append((message.log_time, json.loads(message.data)))
    return out[TF_TOPIC], out[SCENE_TOPIC]


def _spin_angles(tf: list[tuple[int, dict]], frame: str, rest: np.ndarray, sign: float) -> np.ndarray:
    """The angle, rad, of ``frame`` about its z axis from its rest rotation, at each message."""
    angles = []
    for _t, msg in tf:
        q = next(np.array([x["rotation"][a] for a in "wxyz"]) for x in msg["transforms"] if x["child_frame_id"] == frame)
        turn = np.zeros(4)
        mujoco.mju_mulQuat(turn, np.array([rest[0], -rest[1], -rest[2], -rest[3]]), q)  # rest^-1 q
        assert abs(turn[1]) < 1e-9 and abs(turn[2]) < 1e-9  # a turn about z alone
        angles.append(sign * 2.0 * np.arctan2(turn[3], turn[0]))
    return np.array(angles)


def _wrapped(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2 * np.pi) - np.pi


def _check_turn_rate(path: Path, frame: str, rest: np.ndarray, sign: float, speed: np.ndarray, t: np.ndarray):
    """Between consecutive logged ticks the frame turns by the integral of ``speed`` (rad/s,
    at the logged times ``t``) over the control ticks between them, modulo a turn: the
    trapezoid of the logged speeds to within half the speed change times the interval (the
    bound for a speed monotone between the ticks), 1 % and 2 mrad."""
    tf, _ = _frames_and_scenes(path)
    assert len(tf) == len(t)
    step = np.diff(_spin_angles(tf, frame, rest, sign))
    expected = 0.5 * (speed[1:] + speed[:-1]) * np.diff(t)
    assert np.abs(expected).max() > 0.2  # the rotor turned: more than 0.2 rad in a logged tick
    bound = 0.5 * np.abs(np.diff(speed)) * np.diff(t) + 0.01 * np.abs(expected) + 2e-3
    np.testing.assert_array_less(np.abs(_wrapped(step - expected)), bound)


def test_table_1_propellers_turn_at_the_speed_of_the_motor_lag_state(dummy_log):
    from twin.plant.propellers import speed_of_voltage

    log = read(dummy_log)
    model = PlantInstance.from_scenario(parse_scenario(yaml.safe_load(log.scenario_yaml))).model
    for rotor, sign in (("front", 1.0), ("back", -1.0)):
        body = model.body(f"{rotor}_prop").id
        assert model.body_jntnum[body] == 0 and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT,
                                                                  f"{rotor}_spin") < 0
        _check_turn_rate(dummy_log, f"{rotor}_prop", model.body_quat[body], sign,
                         speed_of_voltage(log[f"act.{rotor}"]), log["t"])


@pytest.fixture(scope="module")
def rig_log(tmp_path_factory) -> Path:
    """A 2 s rig-mode run (rotor hinges driven by the rig's motor law): 10 V pulses on both
    motors, logged at 100 Hz."""
    out = tmp_path_factory.mktemp("fox_rig")
    raw = yaml.safe_load((ROOT / "scenarios" / "rig_two_step.yaml").read_text())
    raw.update(duration=2.0, log={"rate": 100.0})
    raw["controller"]["front"] = [{"type": "pulse", "start": 0.2, "width_s": 1.0, "value_V": 10.0}]
    raw["controller"]["back"] = [{"type": "pulse", "start": 0.5, "width_s": 1.2, "value_V": 10.0}]
    run_scenario(parse_scenario(raw), out)
    return out / "log.mcap"


def test_rig_rotors_turn_at_the_logged_rotor_speed(rig_log):
    log = read(rig_log)
    model = PlantInstance.from_scenario(parse_scenario(yaml.safe_load(log.scenario_yaml))).model
    for rotor in ("front", "back"):
        body = model.body(f"{rotor}_rotor").id
        axis = model.jnt_axis[model.joint(f"{rotor}_spin").id]
        assert np.allclose(np.abs(axis), [0, 0, 1])
        _check_turn_rate(rig_log, f"{rotor}_rotor", model.body_quat[body], float(axis[2]),
                         log[f"rotor.{rotor}_speed"], log["t"])


def _disc_and_blades(entity: dict, disc_diameter: float) -> tuple[list[float], list[float]]:
    """Alphas of the blur disc (a cylinder of the disc's diameter) and of the blades (cubes)."""
    discs = [c["color"]["a"] for c in entity.get("cylinders", []) if c["size"]["x"] == pytest.approx(disc_diameter)]
    return discs, [c["color"]["a"] for c in entity.get("cubes", [])]


@pytest.mark.parametrize("which", ["dummy_log", "rig_log"])
def test_the_blur_disc_shows_above_the_blur_speed_and_the_blades_fade(which, request):
    from twin.plant.propellers import BLUR_FULL_RAD_S, BLUR_START_RAD_S, speed_of_voltage

    path = request.getfixturevalue(which)
    log = read(path)
    model = PlantInstance.from_scenario(parse_scenario(yaml.safe_load(log.scenario_yaml))).model
    disc = model.geom("front_blur")
    speed = log["rotor.front_speed"] if which == "rig_log" else speed_of_voltage(log["act.front"])
    _tf, scenes = _frames_and_scenes(path)
    times, t = np.array([ns for ns, _ in scenes]), np.round(log["t"] * 1e9).astype(np.int64)
    seen = {"slow": 0, "fast": 0}
    for k in range(len(t)):  # the front propeller as Foxglove shows it at each logged tick
        last = [msg for ns, msg in scenes[:int(np.searchsorted(times, t[k], side="right"))]
                if any(e["id"] == "front_prop" for e in msg["entities"])][-1]
        entity = next(e for e in last["entities"] if e["id"] == "front_prop")
        discs, blades = _disc_and_blades(entity, 2 * float(disc.size[0]))
        if abs(speed[k]) < BLUR_START_RAD_S - 1:
            seen["slow"] += 1
            assert discs == [] and min(blades) == 1.0, (k, speed[k])
        elif abs(speed[k]) > BLUR_FULL_RAD_S + 1:
            seen["fast"] += 1
            assert discs == [pytest.approx(0.45)] and max(blades) == pytest.approx(0.2), (k, speed[k])
    assert seen["slow"] and seen["fast"]


def test_rows_given_in_blocks_give_the_same_messages_as_rows_given_at_once(dummy_log):
    from twin.io.log_stream import LogEncoder

    log = read(dummy_log)
    sc = parse_scenario(yaml.safe_load(log.scenario_yaml))
    model = PlantInstance.from_scenario(sc).model
    rows = log.recording.data

    def encoder():
        return LogEncoder(log.recording.columns, every=1, period=sc.control_period, model=model, log_rate_hz=100.0)

    at_once = encoder().encode(rows)
    blocks, enc = [], encoder()
    for a in range(0, len(rows), 37):
        blocks += enc.encode(rows[a:a + 37])

    def by_topic(parts):
        out: dict[str, list] = {}
        for topic, ns, msgs in parts:
            out.setdefault(topic, []).extend(zip(ns.tolist(), msgs))
        return out

    assert by_topic(blocks) == by_topic(at_once)
    assert len(by_topic(at_once)[SCENE_TOPIC]) > 2  # the propellers' blur changed between the whole scenes
