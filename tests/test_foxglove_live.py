"""The live stream: foxglove-sdk's WebSocket server advertises the log's channels with the
log's schemas and sends the log's messages to a subscribed client (a real WebSocket client
speaking Foxglove's protocol); a non-loopback host gets a warning."""

from __future__ import annotations

import asyncio
import json
import socket
import struct

import numpy as np
import websockets

from twin.apps.live_stream import LiveStream, is_loopback
from twin.io.log_stream import SCENE_TOPIC, TF_TOPIC, LogEncoder
from twin.plant.model import build_model
from twin.plant.params import PARAMETER_SETS
from twin.sim.recording import Recording

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]


def _rows(n: int) -> Recording:
    rec = Recording(n, ["phi.pitch", "phi.yaw"])
    rec.buffer[:] = np.random.default_rng(1).standard_normal(rec.buffer.shape)
    rec.buffer[:, 0] = np.arange(n) * 0.001
    rec.n = n
    return rec


async def _client(url: str, live: LiveStream, blocks) -> tuple[dict, dict[str, bytes]]:
    async with websockets.connect(url, subprotocols=SUBPROTOCOLS) as ws:
        channels = {}
        while len(channels) < len(blocks_topics(blocks)):
            msg = json.loads(await ws.recv())
            if msg.get("op") == "advertise":
                channels.update({c["topic"]: c for c in msg["channels"]})
        subs = [{"id": i, "channelId": channels[t]["id"]} for i, t in enumerate(sorted(channels))]
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        await asyncio.sleep(0.3)
        for topic, ns, msgs in blocks:
            live.sink(topic, ns, msgs)
        by_sub = {s["id"]: t for s, t in zip(subs, sorted(channels))}
        first: dict[str, bytes] = {}
        while len(first) < len(channels):
            frame = await asyncio.wait_for(ws.recv(), 10)
            if isinstance(frame, bytes) and frame[0] == 1:  # message data: op, subscription, log time, payload
                sub, _t = struct.unpack_from("<IQ", frame, 1)
                first.setdefault(by_sub[sub], frame[13:])
        return channels, first


def blocks_topics(blocks) -> set[str]:
    return {topic for topic, _ns, _m in blocks}


def test_the_live_server_advertises_the_log_s_channels_and_sends_its_messages():
    model = build_model(PARAMETER_SETS["fellag2024"])
    rec = _rows(200)
    enc = LogEncoder(rec.columns, every=10, period=0.001, model=model)
    blocks = enc.encode(rec.data)
    live = LiveStream(enc.specs, port=0, speed=0)
    try:
        channels, first = asyncio.run(_client(live.url, live, blocks))
    finally:
        live.close()
    assert set(channels) == blocks_topics(blocks) and {TF_TOPIC, SCENE_TOPIC} <= set(channels)
    specs = {s.topic: s for s in enc.specs}
    for topic, ch in channels.items():
        assert ch["schemaName"] == specs[topic].schema_name and ch["encoding"] == "json"
        assert json.loads(ch["schema"]) == json.loads(specs[topic].schema)
    sent = {topic: msgs[0] for topic, _ns, msgs in blocks}
    assert first == sent


def test_only_loopback_hosts_are_quiet():
    assert is_loopback("127.0.0.1") and is_loopback("localhost") and is_loopback("::1")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.4")
    lines: list[str] = []
    live = LiveStream([], host="0.0.0.0", port=0, speed=0, warn=lines.append)
    live.close()
    assert len(lines) == 1 and "reachable from the network" in lines[0]


def test_a_run_hands_its_sinks_exactly_the_messages_of_its_log(tmp_path):
    from mcap.reader import make_reader

    from conftest import small_scenario
    from twin.config.scenario import parse_scenario
    from twin.pipeline.run import run_scenario

    got: list[tuple[str, int, bytes]] = []
    advertised = []

    def open_sinks(specs):
        advertised.extend(s.topic for s in specs)
        return [lambda topic, ns, msgs: got.extend(zip([topic] * len(msgs), ns.tolist(), msgs))]

    run_scenario(parse_scenario(small_scenario(duration=2.0)), tmp_path, open_sinks=open_sinks)
    with open(tmp_path / "log.mcap", "rb") as f:
        reader = make_reader(f)
        logged = [(c.topic, m.log_time, m.data) for _s, c, m in reader.iter_messages()]
        topics = {c.topic for c in reader.get_summary().channels.values()}
    assert sorted(got) == sorted(logged) and set(advertised) == topics


def test_run_live_serves_on_loopback_and_says_where(tmp_path, capsys):
    from conftest import small_scenario
    from twin.apps.cli import main

    import yaml

    sc = tmp_path / "s.yaml"
    sc.write_text(yaml.safe_dump(small_scenario(duration=1.0)))
    code = main(["run", str(sc), "--out", str(tmp_path / "out"), "--live", "--live-port", "0", "--live-speed", "0"])
    out = capsys.readouterr()
    assert code == 0, out.err
    line = [x for x in out.out.splitlines() if x.startswith("live: ")]
    assert len(line) == 1 and "ws://127.0.0.1:" in line[0] and "warning" not in out.err


def test_the_live_viewer_streams_its_new_ticks_and_starts_again_on_reset():
    from conftest import small_scenario
    from twin.apps.viewer_live import LiveViewer
    from twin.config.scenario import parse_scenario
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with LiveViewer(parse_scenario(small_scenario(duration=3.0)), port=port, start=False,
                    foxglove_port=0) as live:
        sent: list[tuple[str, int]] = []
        live.foxglove.stream.sink = lambda topic, ns, msgs: sent.extend((topic, t) for t in ns.tolist())
        live.advance(0.5)
        state = [t for topic, t in sent if topic == "/aero2/state"]
        assert state == [k * 10_000_000 for k in range(50)]  # 100 Hz, each tick once
        live.reset()
        sent.clear()
        live.advance(0.1)
        assert [t for topic, t in sent if topic == "/aero2/state"][0] == 0
