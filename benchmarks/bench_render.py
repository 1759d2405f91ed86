"""MP4 rendering speed: the renderer alone against render + overlay + encode, side by side.

    python benchmarks/bench_render.py [--frames 300] [--width 640] [--height 360] [--repeats 3]
                                      [--scenario scenarios/sta3_tracking.yaml]

Runs the scenario once, then renders ``--frames`` frames of its log, each figure the best
of ``--repeats`` interleaved rounds (the machine is shared), in frames per second, all at
the video's anti-aliasing (``twin.apps.render.MSAA_SAMPLES``):

* ``mujoco.Renderer alone``: one reused ``mujoco.Renderer``, pose + ``update_scene`` +
  ``render()`` per frame, no overlay, no encoding (shadows and reflections off);
* ``OffscreenFrames alone``: the twin's frame source (twin/apps/offscreen.py) with the text
  overlay, no encoding;
* ``per-frame copies + PIL overlay``: ``mujoco.Renderer`` + a PIL text overlay + imageio's
  writer, the way of rendering that copies and converts every frame (the reference);
* ``render_video``: the twin's MP4 path (twin/apps/render.py): render, overlay, pipe to ffmpeg.

Beside each rate: the CPU time per frame (this process with its renderer threads, plus
ffmpeg), which a shared machine's load does not inflate as it does the wall time. The MP4s
are read back (frame count and size) before any figure is printed. Prints the figures and
their ratios, no verdict.
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

import imageio_ffmpeg
import numpy as np

from twin.apps.render import MSAA_SAMPLES, overlay_text, render_video, select_gl_backend
from twin.config.scenario import load_scenario
from twin.io.replay import load_replay
from twin.pipeline.run import run_scenario

ROOT = Path(__file__).resolve().parent.parent


def _cpu_s() -> float:
    """CPU seconds of this process (its renderer threads included) and its finished children
    (ffmpeg)."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def _times(replay, frames: int) -> np.ndarray:
    return np.linspace(0.0, replay.t_end, frames)


def renderer_alone(replay, frames: int, width: int, height: int, camera: str) -> float:
    import mujoco

    data = mujoco.MjData(replay.model)
    with mujoco.Renderer(replay.model, height, width) as renderer:
        t0 = time.perf_counter()
        for t in _times(replay, frames):
            replay.pose(data, t)
            renderer.update_scene(data, camera=camera)
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            renderer.render()
        return frames / (time.perf_counter() - t0)


def offscreen_alone(replay, frames: int, width: int, height: int, camera: str) -> float:
    import mujoco

    from twin.apps.offscreen import OffscreenFrames

    data = mujoco.MjData(replay.model)
    with OffscreenFrames(replay.model, width=width, height=height, camera=camera) as source:
        t0 = time.perf_counter()
        for t in _times(replay, frames):
            replay.pose(data, t)
            source.draw(data, overlay=overlay_text(replay, t))
        return frames / (time.perf_counter() - t0)


def copies_and_pil(replay, frames: int, width: int, height: int, camera: str, out: Path) -> float:
    """Reference: a fresh frame array per render, a PIL overlay over the whole frame, imageio's writer."""
    import imageio.v2 as imageio
    import mujoco
    from PIL import Image, ImageDraw, ImageFont

    data = mujoco.MjData(replay.model)
    font = ImageFont.load_default(size=max(12, height // 36))
    t0 = time.perf_counter()
    writer = imageio.get_writer(out, format="FFMPEG", mode="I", fps=30, codec="libx264", pixelformat="yuv420p",
                                quality=7, macro_block_size=2, ffmpeg_log_level="error")
    with writer, mujoco.Renderer(replay.model, height, width) as renderer:
        for t in _times(replay, frames):
            replay.pose(data, t)
            renderer.update_scene(data, camera=camera)
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            img = Image.fromarray(renderer.render())
            ImageDraw.Draw(img, "RGBA").multiline_text((12, 10), overlay_text(replay, t), font=font,
                                                       fill=(255, 255, 255, 255))
            writer.append_data(np.asarray(img))
    return frames / (time.perf_counter() - t0)


def twin_mp4(replay, frames: int, width: int, height: int, camera: str, out: Path) -> float:
    fps = 30.0
    stats = render_video(replay, out, fps=fps, width=width, height=height, camera=camera,
                         speed=replay.duration * fps / frames)
    return stats.frames_per_second


def _check(path: Path, frames: int, width: int, height: int) -> None:
    n, _ = imageio_ffmpeg.count_frames_and_secs(str(path))
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    reader.close()
    if abs(n - frames) > 1 or tuple(meta["size"]) != (width, height):
        raise SystemExit(f"{path}: {n} frames of {meta['size']}, expected {frames} of {(width, height)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=360)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--camera", default="iso")
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "sta3_tracking.yaml"))
    args = ap.parse_args()

    backend = select_gl_backend(warn=print)
    size = (args.frames, args.width, args.height, args.camera)
    with tempfile.TemporaryDirectory() as tmp:
        run_scenario(load_scenario(args.scenario), Path(tmp) / "run")
        replay = load_replay(Path(tmp) / "run")
        replay.model.vis.quality.offsamples = MSAA_SAMPLES  # every case draws the same frames
        cases = {
            "mujoco.Renderer alone": lambda: renderer_alone(replay, *size),
            "OffscreenFrames alone (+ overlay)": lambda: offscreen_alone(replay, *size),
            "per-frame copies + PIL overlay + imageio writer": lambda: copies_and_pil(
                replay, *size, Path(tmp) / "ref.mp4"),
            "render_video (render + overlay + encode)": lambda: twin_mp4(replay, *size, Path(tmp) / "twin.mp4"),
        }
        best = {name: 0.0 for name in cases}
        cpu_ms = {name: float("inf") for name in cases}
        for _ in range(args.repeats):
            for name, case in cases.items():
                c0 = _cpu_s()
                best[name] = max(best[name], case())
                cpu_ms[name] = min(cpu_ms[name], (_cpu_s() - c0) / args.frames * 1e3)
        for name in ("ref.mp4", "twin.mp4"):
            _check(Path(tmp) / name, args.frames, args.width, args.height)
    print(f"{args.frames} frames at {args.width}x{args.height}, camera {args.camera}, MUJOCO_GL={backend}, "
          f"{MSAA_SAMPLES} MSAA samples, best of {args.repeats}")
    base = best["mujoco.Renderer alone"]
    for name, fps in best.items():
        print(f"  {name:50s} {fps:7.1f} fps   ({fps / base:4.2f} x the renderer alone)   "
              f"{cpu_ms[name]:6.2f} ms CPU/frame")


if __name__ == "__main__":
    main()
