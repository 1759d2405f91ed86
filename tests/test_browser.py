"""A real browser: headless Chromium (Debian ``chromium``, with the flags that make it render a WebGL page headless) opens the
viewer of a short run, and its screenshot shows the 3D scene and a plot (pixels checked)."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess

import numpy as np
import pytest
from PIL import Image

from conftest import small_scenario
from test_viewer import free_port
from twin.io.replay import load_replays
from twin.pipeline.run import run_scenario
from twin.config.scenario import parse_scenario
from twin.apps.viewer import LogViewer

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run",
         "--virtual-time-budget=10000", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
W, H = 960, 640


def screenshot(url: str, path, profile, *, timeout: float = 60.0) -> np.ndarray | None:
    """RGB pixels of ``url`` as headless Chromium draws it, (H, W, 3); None if Chromium hung
    (it occasionally never ends its virtual-time budget on a live websocket page): its whole
    process group is then killed, so no browser is left behind."""
    proc = subprocess.Popen([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", f"--window-size={W},{H}",
                             f"--screenshot={path}", url], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        return None
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # renderer/GPU children of a finished browser
        except ProcessLookupError:
            pass
    assert proc.returncode == 0, f"chromium exited with {proc.returncode}"
    with Image.open(path) as img:
        return np.asarray(img.convert("RGB")).astype(int)


def near(img: np.ndarray, rgb, tol: int = 40) -> np.ndarray:
    return (np.abs(img - np.array(rgb)).max(axis=2) < tol)


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (apt-get install chromium)")
def test_chromium_screenshot_shows_the_3d_rig_and_a_plot(tmp_path):
    run = run_scenario(parse_scenario(small_scenario(duration=3.0)), tmp_path / "run").out_dir
    with LogViewer(load_replays([run]), port=free_port()) as viewer:
        viewer.set_time(2.0)
        viewer.refresh_panels()
        img = None
        for attempt in range(4):  # on a loaded machine the websocket may deliver after the shot
            shot = screenshot(viewer.url, tmp_path / "shot.png", tmp_path / f"profile{attempt}")
            if shot is None:
                continue  # Chromium hung: try again with a fresh profile
            img = shot
            scene = img[:, : int(W * 0.55)]   # left: the 3D canvas (the GUI panel floats on the right)
            panel = img[:, int(W * 0.6):]
            # the rig's Quanser blue (base band, light ring, yoke label) and its black body, which
            # the viewer's lights draw mid grey
            blue = (scene[..., 2] > 150) & (scene[..., 2] - scene[..., 0] > 60)
            dark = (scene.max(axis=2) - scene.min(axis=2) < 20) & (scene.max(axis=2) > 40) & (scene.max(axis=2) < 140)
            if blue.sum() > 300 and dark.sum() > 500 and near(panel, (31, 119, 180)).sum() > 50 \
                    and near(panel, (214, 39, 40)).sum() > 30:
                break  # a page still loading its scene or panels gets another shot
    assert img is not None, "headless Chromium hung on every attempt"
    assert img.shape == (H, W, 3)
    assert blue.sum() > 300, f"no Quanser blue of the rig in the 3D view ({blue.sum()} blue pixels)"
    assert dark.sum() > 500, f"no rig body in the 3D view ({dark.sum()} dark pixels)"
    # the pitch panel: the response (#1f77b4) and the reference (#d62728) lines, and the time marker
    assert near(panel, (31, 119, 180)).sum() > 50, "no pitch curve in the GUI panel"
    assert near(panel, (214, 39, 40)).sum() > 30, "no reference curve in the GUI panel"
