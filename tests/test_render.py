"""render: the MP4 reads back with duration x fps / speed frames of the asked size; bad
arguments give one line and a non-zero exit."""

from __future__ import annotations

import imageio.v2 as imageio
import imageio_ffmpeg
import numpy as np
import pytest

from conftest import small_scenario
from twin.apps.cli import main
from twin.apps.render import RenderError, frame_count, select_gl_backend
from twin.io.replay import load_replay
from twin.pipeline.run import run_scenario
from twin.config.scenario import parse_scenario


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("render") / "run"
    run_scenario(parse_scenario(small_scenario(duration=2.0)), out)
    return out


def test_mp4_has_the_expected_frame_count_and_size(run_dir, tmp_path, capsys):
    out = tmp_path / "v.mp4"
    assert main(["render", str(run_dir), "--out", str(out), "--fps", "20", "--width", "320",
                 "--height", "240", "--speed", "2", "--camera", "front"]) == 0
    assert "20 frames 320x240" in capsys.readouterr().out
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert frames == frame_count(load_replay(run_dir).duration, fps=20, speed=2) == 20
    first = first_frame(out)
    assert first.shape == (240, 320, 3)
    assert first.std() > 10  # a scene, not a blank frame
    assert not list(tmp_path.glob("*.partial.mp4"))


def first_frame(path) -> np.ndarray:
    with imageio.get_reader(path) as reader:
        return reader.get_data(0).astype(float)


def test_the_overlay_is_a_dark_box_with_light_text_top_left(run_dir, tmp_path):
    size = ["--width", "320", "--height", "240", "--camera", "front", "--fps", "1"]
    assert main(["render", str(run_dir), "--out", str(tmp_path / "on.mp4"), *size]) == 0
    assert main(["render", str(run_dir), "--out", str(tmp_path / "off.mp4"), *size, "--no-overlay"]) == 0
    on, off = first_frame(tmp_path / "on.mp4"), first_frame(tmp_path / "off.mp4")  # both at t = 0
    box_on, box_off = on[:40, :120].mean(axis=2), off[:40, :120].mean(axis=2)
    assert np.median(box_on) < 0.7 * np.median(box_off)              # the box darkens the scene
    assert (box_on > 200).sum() > 100 and (box_off > 200).sum() < 10  # white text on it
    assert np.abs(on[120:] - off[120:]).mean() < 3                    # the rest is the same scene


@pytest.mark.parametrize("args, message", [
    (["render", "/no/such/run", "--out", "x.mp4"], "no such file"),
    (["render", "{run}", "--out", "/no/such/dir/x.mp4"], "does not exist"),
    (["render", "{run}", "--out", "{tmp}/x.mp4", "--fps", "0"], "--fps: expected a positive number"),
    (["render", "{run}", "--out", "{tmp}/x.mp4", "--width", "321"], "even sizes"),
    (["render", "{run}", "--out", "{tmp}/x.mp4", "--camera", "nope"], "--camera: expected one of"),
])
def test_bad_render_arguments_give_one_line(run_dir, tmp_path, capsys, args, message):
    argv = [a.format(run=run_dir, tmp=tmp_path) for a in args]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("aero2-twin: error: ") and message in err[0]


@pytest.mark.parametrize("where", ["under_a_file", "is_a_folder"])
def test_an_unwritable_output_path_gives_one_line(run_dir, tmp_path, capsys, where):
    (tmp_path / "file").write_text("not a folder")
    (tmp_path / "dir.mp4").mkdir()
    out = tmp_path / ("file/x.mp4" if where == "under_a_file" else "dir.mp4")
    assert main(["render", str(run_dir), "--out", str(out), "--width", "64", "--height", "48", "--fps", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("aero2-twin: error: --out ")
    assert not list(tmp_path.rglob("*.partial.mp4")) and (tmp_path / "dir.mp4").is_dir()


def test_ctrl_c_while_rendering_removes_the_partial_file_and_exits_130(run_dir, tmp_path, capsys, monkeypatch):
    from twin.io.replay import Replay

    pose, calls = Replay.pose, []

    def interrupted(self, data, t):
        calls.append(t)
        if len(calls) == 4:
            raise KeyboardInterrupt
        pose(self, data, t)

    monkeypatch.setattr(Replay, "pose", interrupted)
    out = tmp_path / "v.mp4"
    assert main(["render", str(run_dir), "--out", str(out), "--width", "64", "--height", "48", "--fps", "20"]) == 130
    assert len(calls) == 4
    assert capsys.readouterr().err.strip().splitlines() == ["aero2-twin: error: interrupted"]
    assert list(tmp_path.iterdir()) == []  # neither the video nor its .partial.mp4


def test_gl_fallback_says_so_and_failure_names_the_packages(monkeypatch):
    import twin.apps.render as render

    monkeypatch.setattr(render, "_chosen", None)
    monkeypatch.setattr(render, "_install", lambda backend: None)
    monkeypatch.delenv("PYOPENGL_PLATFORM", raising=False)
    said = []
    assert select_gl_backend(preferred="egl", warn=said.append,
                             probe=lambda b: "no EGL display" if b == "egl" else None) == "osmesa"
    assert said == ["MUJOCO_GL=egl cannot render here (no EGL display); falling back to MUJOCO_GL=osmesa"]
    monkeypatch.setattr(render, "_chosen", None)
    with pytest.raises(RenderError, match="libosmesa6"):
        select_gl_backend(preferred="egl", probe=lambda b: "missing")


def test_render_replaces_its_own_video_and_refuses_a_file_it_did_not_write(run_dir, tmp_path, capsys):
    size = ["--width", "64", "--height", "48", "--fps", "2", "--camera", "front"]
    ours, theirs = tmp_path / "ours.mp4", tmp_path / "theirs.mp4"
    assert main(["render", str(run_dir), "--out", str(ours), *size]) == 0
    assert main(["render", str(run_dir), "--out", str(ours), *size]) == 0  # its own earlier video
    theirs.write_bytes(b"a user's file")
    capsys.readouterr()
    assert main(["render", str(run_dir), "--out", str(theirs), *size]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"aero2-twin: error: --out {theirs}: the file exists and is no "
                                               "output of aero2-twin") and "--force" in err[0]
    assert theirs.read_bytes() == b"a user's file" and not list(tmp_path.glob("*.partial.mp4"))
    assert main(["render", str(run_dir), "--out", str(theirs), *size, "--force"]) == 0
    assert imageio_ffmpeg.count_frames_and_secs(str(theirs))[0] == frame_count(load_replay(run_dir).duration,
                                                                              fps=2, speed=1)


def test_a_video_rendered_into_a_run_folder_becomes_part_of_the_run(tmp_path):
    from twin.core.files import read_marker

    run = tmp_path / "run"
    run_scenario(parse_scenario(small_scenario(duration=1.0)), run)
    assert main(["render", str(run), "--out", str(run / "video.mp4"), "--width", "64", "--height", "48",
                 "--fps", "4"]) == 0
    assert "video.mp4" in read_marker(run)["derived"]
