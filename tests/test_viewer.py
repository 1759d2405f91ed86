"""The viewer serves its page on a free loopback port, and its timeline puts the 3D scene
in the recorded pose; the live page follows its reference slider."""

from __future__ import annotations

import socket
import urllib.request

import numpy as np
import pytest

from conftest import small_scenario
from twin.core.errors import ScenarioError
from twin.io.replay import load_replay, load_replays, resolve_log
from twin.pipeline.run import run_scenario
from twin.config.scenario import parse_scenario
from twin.apps.viewer import LogViewer


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("viewer")
    a = run_scenario(parse_scenario(small_scenario(name="a")), out / "a").out_dir
    b = run_scenario(parse_scenario(small_scenario(
        name="b", controller={"type": "sta3", "pitch": {"k1": 2, "k2": 12, "k3": 1},
                              "yaw": {"k1": 2, "k2": 10, "k3": 1}})), out / "b").out_dir
    return a, b


def expected_arm_quat(replay, t):
    """wxyz of the arm from the logged angles: yaw about z, then pitch about -y."""
    pitch, yaw = replay.angles_at(t)
    qy = np.array([np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)])
    qp = np.array([np.cos(pitch / 2), 0, -np.sin(pitch / 2), 0])
    w1, x1, y1, z1 = qy
    w2, x2, y2, z2 = qp
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def test_viewer_serves_its_page_and_the_timeline_sets_the_recorded_pose(two_runs):
    replays = load_replays(two_runs)
    port = free_port()
    with LogViewer(replays, port=port) as viewer:
        assert viewer.url == f"http://127.0.0.1:{port}"
        html = urllib.request.urlopen(viewer.url, timeout=10).read().decode()
        assert "<html" in html.lower()
        for t in (0.7, 1.9, 2.5):
            viewer.timeline.value = t  # what the slider in the page does
            pos, quat = viewer.scene.body_pose("arm")
            q = expected_arm_quat(replays[0], t)
            assert np.allclose(pos, [0, 0, 0.36], atol=1e-6)
            assert min(np.abs(quat - q).max(), np.abs(quat + q).max()) < 1e-5
        assert abs(replays[0].angles_at(2.5)[0]) > np.radians(2)  # the pose really moved
        # the other run is a ghost at its own recorded pose
        ghost = viewer.scene.ghosts[0]
        body, handle = next((b, h) for b, h in ghost.handles if replays[1].model.body(b).name == "arm")
        q = expected_arm_quat(replays[1], 2.5)
        assert min(np.abs(handle.wxyz - q).max(), np.abs(handle.wxyz + q).max()) < 1e-5
        viewer.step(1)
        assert viewer.t == pytest.approx(2.5 + replays[0].period)
        viewer.select(1)
        assert viewer.selected is replays[1] and len(viewer.panels) == 5


def test_a_path_that_is_not_a_log_is_one_clear_error(tmp_path):
    with pytest.raises(ScenarioError, match="no such file"):
        resolve_log(tmp_path / "missing")
    with pytest.raises(ScenarioError, match="log.mcap"):
        resolve_log(tmp_path)
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap")
    with pytest.raises(ScenarioError, match="expected an aero2-twin MCAP log"):
        load_replay(tmp_path / "junk.mcap")


def test_live_page_tracks_its_reference_slider_and_disturbance():
    from twin.apps.viewer_live import LiveViewer

    scenario = parse_scenario(small_scenario(duration=6.0, disturbances=[]))
    with LiveViewer(scenario, port=free_port(), start=False) as live:
        live.pitch_slider.value = 8.0
        live.dist_yaw.value = 1.5
        live.advance(5.0)
        rec = live.sim.recording
        assert live.t == pytest.approx(5.0)
        assert np.degrees(rec["ref.pitch"][-1]) == pytest.approx(8.0, abs=0.5)
        assert abs(np.degrees(rec["state.pitch"][-1]) - 8.0) < 2.0
        assert rec["dist.voltage_yaw"][-1] == pytest.approx(1.5)
        live.advance(5.0)  # past the duration: pauses at the end
        assert live.paused and "end of the scenario" in live.message
        live.reset()
        assert live.t == 0.0 and not live.paused


def port_is_free(port: int) -> bool:
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
        return True


@pytest.mark.parametrize("which", ["log", "live"])
def test_a_viewer_that_fails_while_building_stops_its_server(two_runs, monkeypatch, which):
    import twin.apps.viewer as viewer_mod
    import twin.apps.viewer_live as live_mod

    def boom(*args, **kwargs):
        raise RuntimeError("scene failed")

    port = free_port()
    with pytest.raises(RuntimeError, match="scene failed"):
        if which == "log":
            monkeypatch.setattr(viewer_mod, "Aero2Scene", boom)
            LogViewer(load_replays(two_runs[:1]), port=port)
        else:
            monkeypatch.setattr(live_mod, "ViserMujocoScene", boom)
            live_mod.LiveViewer(parse_scenario(small_scenario(duration=1.0)), port=port, start=False)
    assert port_is_free(port)  # the server was stopped, not left listening
