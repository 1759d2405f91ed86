"""MCAP logs: real files opened by the mcap reader; round trip to numpy arrays."""

from __future__ import annotations

import json

import numpy as np
import yaml
from mcap.reader import make_reader

from conftest import small_scenario
from twin.io import log as twin_log
from twin.pipeline.run import run_scenario
from twin.config.scenario import parse_scenario


def test_mcap_round_trip_returns_the_recorded_arrays_at_the_log_rate(tmp_path):
    sc = parse_scenario(small_scenario(log={"rate": 100.0}))
    out = run_scenario(sc, tmp_path)
    data = twin_log.read(tmp_path / "log.mcap")
    rec = out.result.recording
    assert data.recording.n == rec.n // 10
    for col in rec.columns:
        np.testing.assert_array_equal(data[col], rec[col][::10], err_msg=col)
    assert yaml.safe_load(data.scenario_yaml)["name"] == "small"
    assert data.status == "ok"


def test_the_log_has_json_schema_channels_ns_times_units_and_the_embedded_scenario(tmp_path):
    run_scenario(parse_scenario(small_scenario()), tmp_path)
    with open(tmp_path / "log.mcap", "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic: c for c in summary.channels.values()}
        assert set(topics) == set(twin_log.TOPICS) | {"/aero2/tf", "/aero2/scene"}
        for ch in topics.values():
            schema = summary.schemas[ch.schema_id]
            assert schema.encoding == "jsonschema" and ch.message_encoding == "json"
            assert json.loads(schema.data)["type"] == "object"
        assert summary.schemas[topics["/aero2/tf"].schema_id].name == "foxglove.FrameTransforms"
        assert summary.schemas[topics["/aero2/scene"].schema_id].name == "foxglove.SceneUpdate"
        state = json.loads(summary.schemas[topics["/aero2/state"].schema_id].data)["properties"]
        assert state["pitch"]["description"] == "state.pitch [rad]"
        assert state["yaw_rate"]["description"] == "state.yaw_rate [rad/s]"
        control = json.loads(summary.schemas[topics["/aero2/control"].schema_id].data)["properties"]
        assert control["u_applied_front"]["description"] == "u_applied.front [V]"
        first = {}
        for _s, ch, msg in reader.iter_messages():
            first.setdefault(ch.topic, (msg.log_time, json.loads(msg.data)))
        assert first["/aero2/state"][0] == 0
        assert set(first["/aero2/state"][1]) == {"t", "pitch", "yaw", "pitch_rate", "yaw_rate"}
        assert {"phi_pitch", "phi_yaw", "P_pitch", "P_yaw"} <= set(first["/aero2/controller"][1])
        assert {"u_cmd_front", "u_applied_back", "act_front"} <= set(first["/aero2/control"][1])
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert yaml.safe_load(meta["scenario"]["yaml"])["controller"]["type"] == "sta3"
        attachments = [a.name for a in reader.iter_attachments()]
        assert attachments == ["scenario.yaml"]
    times = [m.log_time for _s, c, m in make_reader(open(tmp_path / "log.mcap", "rb")).iter_messages(
        topics=["/aero2/state"])]
    assert np.all(np.diff(times) == 10_000_000)  # 100 Hz in ns
