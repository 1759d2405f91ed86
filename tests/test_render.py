"""render: the MP4 reads back with duration x fps / speed frames of the asked size; bad
arguments give one line and a non-zero exit."""

from __future__ import annotations

import imageio.v2 as imageio
import imageio_ffmpeg
import numpy as np
import pytest

from conftest import small_scenario
from twin.cli import main
from twin.render import RenderError, frame_count, select_gl_backend
from twin.replay import load_replay
from twin.run import run_scenario
from twin.scenario import parse_scenario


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
    first = imageio.get_reader(out).get_data(0)
    assert first.shape == (240, 320, 3)
    assert first[:40, :120].mean() < first[120:, :].mean() + 60  # dark overlay box top-left
    assert first.std() > 10  # a scene, not a blank frame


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


def test_gl_fallback_says_so_and_failure_names_the_packages(monkeypatch):
    import twin.render as render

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
