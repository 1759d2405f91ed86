"""plot, render, view and compare on a four-wing MAV flight (``plant.vehicle: fwmav``)."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import socket
import urllib.request

import imageio.v2 as imageio
import imageio_ffmpeg
import mujoco
import numpy as np
import pytest
import yaml

from twin.analysis.fwmav_plots import FWMAV_FIGURES, make_fwmav_figures
from twin.apps.cli import main
from twin.apps.cli_fwmav import load_with_sets
from twin.apps.render import frame_count, render_video
from twin.config.fwmav_compare_spec import load_fwmav_compare
from twin.io.fwmav_replay import is_fwmav_log, load_fwmav_replay
from twin.plant.fwmav.model import BODY, WINGS
from twin.plant.fwmav.trim import euler_from_xmat, trim_quat
from twin.sim.fwmav_run import fly

HOVER = "scenarios/fwmav_hover.yaml"


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    out = tmp_path_factory.mktemp("fwmav") / "hover"
    assert main(["run", HOVER, "--out", str(out), "--set", "duration=2.0"]) == 0
    return out


def test_the_log_reads_back_every_recorded_column(flight):
    assert is_fwmav_log(flight) and not is_fwmav_log(flight / "metrics.json")
    r = load_fwmav_replay(flight)
    assert r.data.shape == (1000, len(r.columns))
    assert r.columns[:4] == ("t", "pos.x", "pos.y", "pos.z") and "s.pitch" in r.columns
    flown = fly(load_with_sets(HOVER, ["duration=2.0"], None))   # the same flight, seeded
    assert r.columns == flown.columns
    np.testing.assert_allclose(r.data, flown.data, rtol=1e-12, atol=1e-12)


def test_the_pose_puts_the_body_where_and_how_the_log_says(flight):
    r = load_fwmav_replay(flight)
    data = mujoco.MjData(r.model)
    for t in (0.5, 1.3, 2.0):
        r.pose(data, t)
        k = r.row_at(t)
        body = r.model.body(BODY).id
        np.testing.assert_allclose(data.xpos[body], [r["pos.x"][k], r["pos.y"][k], r["pos.z"][k]], atol=1e-12)
        np.testing.assert_allclose(euler_from_xmat(data.xmat[body]),
                                   [r["att.roll"][k], r["att.pitch"][k], r["att.yaw"][k]], atol=1e-9)


def test_plot_writes_the_mav_figures_with_the_logged_curves(flight, tmp_path, capsys):
    assert main(["plot", str(flight)]) == 0
    assert "wrote 4 figures" in capsys.readouterr().out
    for name in FWMAV_FIGURES:
        assert (flight / "plots" / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["plot", str(flight), "--format", "pdf", "--out", str(tmp_path / "pdf")]) == 0
    assert sorted(p.name for p in (tmp_path / "pdf").iterdir()) == sorted(f"{n}.pdf" for n in FWMAV_FIGURES)
    r = load_fwmav_replay(flight)
    figures = make_fwmav_figures(r)
    roll_axis = figures["fwmav_attitude"].axes[0]
    curves = {line.get_label(): line.get_ydata() for line in roll_axis.get_lines()}
    np.testing.assert_allclose(curves["roll"], np.degrees(r["att.roll"]))
    np.testing.assert_allclose(curves["reference"], np.degrees(r["ref.roll"]))
    z_axis = figures["fwmav_position"].axes[2]
    np.testing.assert_allclose(z_axis.get_lines()[1].get_ydata(), r["pos.z"])


def test_plot_of_a_file_that_is_no_log_is_one_line(tmp_path, capsys):
    bad = tmp_path / "log.mcap"
    bad.write_text("not an mcap file")
    assert main(["plot", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"aero2-twin: error: {bad}") and "\n" not in err


def _frames(path) -> np.ndarray:
    with imageio.get_reader(path) as reader:
        return np.stack([f.astype(float) for f in reader])


def test_render_draws_the_flight_to_an_mp4(flight, tmp_path, capsys):
    out = tmp_path / "v.mp4"
    assert main(["render", str(flight), "--out", str(out), "--fps", "10", "--width", "320", "--height", "240"]) == 0
    assert "20 frames 320x240" in capsys.readouterr().out
    replay = load_fwmav_replay(flight)
    assert imageio_ffmpeg.count_frames_and_secs(str(out))[0] == frame_count(replay.duration, fps=10, speed=1) == 20
    assert not list(tmp_path.glob("*.partial.mp4"))
    # the fixed room camera: the vehicle moved 5 m away changes the picture
    away = dataclasses.replace(replay, data=replay.data.copy())
    away.data[:, away.columns.index("pos.x")] += 5.0
    kw = dict(fps=2, width=160, height=120, camera="room", overlay=False)
    render_video(replay, tmp_path / "here.mp4", **kw)
    render_video(away, tmp_path / "away.mp4", **kw)
    here, there = _frames(tmp_path / "here.mp4"), _frames(tmp_path / "away.mp4")
    assert here.shape == there.shape == (4, 120, 160, 3)
    assert np.abs(here - there).max() > 50


def test_render_of_a_camera_the_mav_scene_lacks_is_one_line(flight, tmp_path, capsys):
    assert main(["render", str(flight), "--out", str(tmp_path / "v.mp4"), "--camera", "iso"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--camera: expected one of chase, side, room" in err and "\n" not in err


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_view_serves_the_mav_and_poses_it_from_the_log(flight):
    from twin.apps.viewer_fwmav import FwmavLogViewer

    replay = load_fwmav_replay(flight)
    port = _free_port()
    with FwmavLogViewer([replay], port=port) as viewer:
        assert viewer.url == f"http://127.0.0.1:{port}"
        assert "<html" in urllib.request.urlopen(viewer.url, timeout=10).read().decode().lower()
        m = replay.model
        drawn = {int(b) for group in viewer.scene.mj_scene._mesh_groups for b in group.body_ids}
        assert drawn == {int(m.geom_bodyid[m.geom(name).id]) for name in WINGS + ("fuselage", "nose")}
        for t in (0.4, 1.6):
            viewer.timeline.value = t  # what the slider in the page does
            pos, quat = viewer.scene.body_pose(BODY)
            k = replay.row_at(t)
            np.testing.assert_allclose(pos, [replay["pos.x"][k], replay["pos.y"][k], replay["pos.z"][k]], atol=1e-6)
            q = trim_quat(replay["att.pitch"][k], replay["att.roll"][k], replay["att.yaw"][k])
            assert min(np.abs(quat - q).max(), np.abs(quat + q).max()) < 1e-5
        assert "roll" in viewer.readout.content and [p.spec.title for p in viewer.panels][:2] == ["roll angle",
                                                                                                "pitch angle"]


def test_the_viewer_flaps_the_wings_at_the_logged_phase(flight):
    from twin.apps.viewer_fwmav import FwmavLogViewer

    replay = load_fwmav_replay(flight)
    reference = load_fwmav_replay(flight)        # posed by hand here: where each wing must be
    data = mujoco.MjData(reference.model)
    with FwmavLogViewer([replay], port=_free_port()) as viewer:
        # the body's mjviser mesh leaves the wings out: each is its own node
        assert all(replay.model.geom_rgba[replay.model.geom(n).id, 3] == 0 for n in WINGS)
        tips = []
        for t in (0.40, 0.42, 0.44):   # a quarter of a 12.5 Hz stroke apart
            viewer.timeline.value = t
            reference.pose(data, t)
            for name in WINGS:
                pos, quat = viewer.scene.wing_pose(name)
                gid = reference.model.geom(name).id
                q = np.zeros(4)
                mujoco.mju_mat2Quat(q, data.geom_xmat[gid])
                np.testing.assert_allclose(pos, data.geom_xpos[gid], atol=1e-6)
                assert min(np.abs(quat - q).max(), np.abs(quat + q).max()) < 1e-6
            body = data.xpos[reference.model.body(BODY).id]
            tips.append(viewer.scene.wing_pose(WINGS[0])[0] - body)   # the wing's centre about the body
        moved = max(float(np.linalg.norm(tips[i] - tips[j])) for i in range(3) for j in range(i))
        assert moved > 0.01    # the wing's centre swings by centimetres: it flaps



def test_view_of_a_mav_flight_beside_an_aero2_log_is_one_line(flight, tmp_path, capsys):
    other = tmp_path / "log.mcap"
    other.write_text("not a MAV log")
    assert main(["view", str(flight), str(other), "--port", str(_free_port())]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"aero2-twin: error: {other}: expected a MAV flight log") and "\n" not in err


def _compare_file(tmp_path, **extra) -> str:
    doc = {"name": "mav_cmp", "trials": 2,
           "base": {"duration": 1.0, "plant": {"vehicle": "fwmav", "perturbation": {"random": True, "spread": 0.2}},
                    "controller": {"law": "pd"}},
           "controllers": {"pd": {"law": "pd"}, "proposed": {"law": "pi_observer_smc", "poles": "fast"}}, **extra}
    path = tmp_path / "cmp.yaml"
    path.write_text(yaml.safe_dump(doc))
    return str(path)


def test_compare_flies_seeded_trials_per_law_on_workers_and_writes_the_tables_and_plots(tmp_path, capsys):
    out = tmp_path / "study"
    path = _compare_file(tmp_path)
    assert main(["compare", path, "--out", str(out), "--workers", "2"]) == 0
    assert "wrote" in capsys.readouterr().out
    summary = json.loads((out / "comparison.json").read_text())
    assert summary["vehicle"] == "fwmav" and list(summary["controllers"]) == ["pd", "proposed"]
    for label, law in (("pd", "pd"), ("proposed", "pi_observer_smc")):
        c = summary["controllers"][label]
        assert c["law"] == law and c["n_ok"] == 2 and c["n_failed"] == 0
        for i in range(2):
            assert (out / "runs" / label / f"trial_{i}" / "log.mcap").is_file()
        rmse = [t["values"]["rmse_pitch_deg"] for t in c["trials"]]
        assert c["metrics"]["rmse_pitch_deg"]["mean"] == pytest.approx(np.mean(rmse))
        assert c["metrics"]["rmse_pitch_deg"]["std"] == pytest.approx(np.std(rmse, ddof=1))
    # trial i of every law flies the same perturbation draw; the draws differ between trials
    factors = [[t["factors"] for t in c["trials"]] for c in summary["controllers"].values()]
    assert factors[0] == factors[1] and factors[0][0] != factors[0][1]
    # the proposed law's trial 1 is its scenario flown with seed + 1 (metrics after min(2 s, duration / 2))
    flown = fly(load_fwmav_compare(path).scenarios["proposed"], trial=1)
    assert summary["controllers"]["proposed"]["trials"][1]["values"]["rmse_pitch_deg"] == pytest.approx(
        flown.metrics(skip_s=0.5)["rmse_pitch_deg"], rel=1e-12)
    rows = list(csv.DictReader(io.StringIO((out / "comparison.csv").read_text())))
    assert [r["controller"] for r in rows] == ["pd", "proposed"]
    assert float(rows[1]["rmse_roll_deg_mean"]) == pytest.approx(
        summary["controllers"]["proposed"]["metrics"]["rmse_roll_deg"]["mean"], rel=1e-5)
    for png in ("boxplots.png", "errors.png"):  # Figs. 9 and 8
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_mav_trial_that_raises_in_its_worker_is_recorded_failed_and_the_study_goes_on(tmp_path, monkeypatch,
                                                                                         capsys):
    import twin.pipeline.fwmav_compare as fc

    real = fc.fly

    def fly_or_fail(sc, *, trial=0, designs=None):
        if sc.controller.law == "pd" and trial == 1:
            raise FloatingPointError("the state became non-finite")
        return real(sc, trial=trial, designs=designs)

    monkeypatch.setattr(fc, "fly", fly_or_fail)       # the forked workers inherit it
    out = tmp_path / "study"
    assert main(["compare", _compare_file(tmp_path), "--out", str(out), "--workers", "2"]) == 3
    assert "1 run(s) failed" in capsys.readouterr().err
    pd = json.loads((out / "comparison.json").read_text())["controllers"]["pd"]
    assert (pd["n_ok"], pd["n_failed"]) == (1, 1)
    assert pd["trials"][1]["error"] == "FloatingPointError: the state became non-finite"
    assert json.loads((out / "runs" / "pd" / "trial_1" / "metrics.json").read_text())["status"] == "failed"
    assert (out / "boxplots.png").is_file()


def test_a_bad_mav_controller_in_a_compare_file_is_one_line_and_writes_nothing(tmp_path, capsys):
    path = _compare_file(tmp_path, controllers={"x": {"law": "lqr"}})
    out = tmp_path / "study"
    assert main(["compare", path, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"aero2-twin: error: {path}: controllers.x.law") and "\n" not in err
    assert not out.exists()
