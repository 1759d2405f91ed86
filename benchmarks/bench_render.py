"""MP4 rendering speed: the renderer alone against render + overlay + encode, side by side.

    python benchmarks/bench_render.py [--frames 300] [--width 640] [--height 360] [--repeats 3]
                                      [--scenario scenarios/sta3_tracking.yaml]

Runs the scenario once, then renders ``--frames`` frames of its log, each figure the best
of ``--repeats`` interleaved rounds (the machine is shared), in frames per second, all at
the video's drawing quality (``twin.apps.render.video_quality``: anti-aliasing and
tessellation):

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

Then, unless ``--no-breakdown``:

* where a frame of ``render_video`` goes: the wall time of each step of its loop (pose from
  the log, scene update, ``mjr_render``, overlay, ``mjr_readPixels``, which waits for the
  software rasteriser's threads, and the write to ffmpeg's pipe), and ffmpeg's own CPU time;
* what the scene's parts cost: the CPU time per frame of ``OffscreenFrames`` (with the
  overlay) as the video draws it, with MuJoCo's default tessellation (28 slices, 16 stacks),
  without the skybox, with an untextured floor, without the floor, and without the skybox
  and the floor, best of ``--repeats`` interleaved rounds.
"""

from __future__ import annotations

import argparse
import copy
import resource
import tempfile
import time
from pathlib import Path

import imageio_ffmpeg
import numpy as np

from twin.apps.render import (MSAA_SAMPLES, VIDEO_SLICES, VIDEO_STACKS, h264_writer, overlay_text, render_video,
                              select_gl_backend, video_quality)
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


def stage_times(replay, frames: int, width: int, height: int, camera: str, out: Path) -> dict[str, float]:
    """Wall ms per frame of each step of :func:`render_video`'s loop, and ffmpeg's CPU ms per frame."""
    import mujoco

    from twin.apps.offscreen import OffscreenFrames

    data = mujoco.MjData(replay.model)
    ms = dict.fromkeys(("pose (log -> qpos, mj_kinematics)", "overlay text (Python)", "mjv_updateScene",
                        "mjr_render", "mjr_overlay", "mjr_readPixels (waits for the rasteriser)",
                        "write to ffmpeg's pipe"), 0.0)
    steps = list(ms)
    clock = time.perf_counter
    c0 = _children_cpu_s()
    encoder = h264_writer(out, width, height, 30.0)
    encoder.send(None)
    with OffscreenFrames(replay.model, width=width, height=height, camera=camera) as f:
        rect, con = mujoco.MjrRect(0, 0, width, height), f._con
        for t in _times(replay, frames):
            marks = [clock()]
            replay.pose(data, t)
            marks.append(clock())
            text = overlay_text(replay, t)
            marks.append(clock())
            mujoco.mjv_updateScene(replay.model, data, f.option, f.perturb, f._camera, mujoco.mjtCatBit.mjCAT_ALL,
                                   f.scene)
            marks.append(clock())
            mujoco.mjr_render(rect, f.scene, con)
            marks.append(clock())
            mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtGridPos.mjGRID_TOPLEFT, rect, text, "", con)
            marks.append(clock())
            mujoco.mjr_readPixels(f.pixels, None, rect, con)
            marks.append(clock())
            encoder.send(f.pixels)
            marks.append(clock())
            for name, a, b in zip(steps, marks, marks[1:]):
                ms[name] += (b - a) * 1e3 / frames
    encoder.close()
    ms["ffmpeg CPU (vflip, RGB -> YUV 4:2:0, x264)"] = (_children_cpu_s() - c0) * 1e3 / frames
    return ms


def _children_cpu_s() -> float:
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return children.ru_utime + children.ru_stime


SCENE_VARIANTS = ("as the video draws it", "28 slices, 16 stacks", "no skybox", "untextured floor", "no floor",
                  "no skybox, no floor")


def _variant_model(model, variant: str):
    """A copy of ``model`` drawn as ``variant`` (:data:`SCENE_VARIANTS`), and whether to draw the skybox and floor."""
    m = copy.deepcopy(model)
    skybox = variant not in ("no skybox", "no skybox, no floor")
    floor = variant not in ("no floor", "no skybox, no floor")
    if variant == "untextured floor":
        m.mat_texid[:] = -1
    if variant == "28 slices, 16 stacks":
        m.vis.quality.numslices, m.vis.quality.numstacks = 28, 16
    return m, skybox, floor


def scene_cost(replay, frames: int, width: int, height: int, camera: str, variant: str) -> float:
    """CPU ms per frame (this process, renderer threads included) of ``OffscreenFrames`` with
    the overlay, the scene drawn as ``variant``."""
    import mujoco

    from twin.apps.offscreen import OffscreenFrames

    model, skybox, floor = _variant_model(replay.model, variant)
    data = mujoco.MjData(model)
    with OffscreenFrames(model, width=width, height=height, camera=camera) as source:
        source.scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = skybox
        source.option.geomgroup[0] = floor  # the floor is the stage's only group-0 geom
        c0 = time.process_time()
        for t in _times(replay, frames):
            replay.pose(data, t)
            source.draw(data, overlay=overlay_text(replay, t))
        return (time.process_time() - c0) * 1e3 / frames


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
    ap.add_argument("--no-breakdown", action="store_true", help="only the four rates")
    args = ap.parse_args()

    backend = select_gl_backend(warn=print)
    size = (args.frames, args.width, args.height, args.camera)
    with tempfile.TemporaryDirectory() as tmp:
        run_scenario(load_scenario(args.scenario), Path(tmp) / "run")
        replay = load_replay(Path(tmp) / "run")
        video_quality(replay.model)  # every case draws the same frames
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
        stages, costs = {}, {}
        if not args.no_breakdown:
            stages = stage_times(replay, *size, Path(tmp) / "stages.mp4")
            _check(Path(tmp) / "stages.mp4", args.frames, args.width, args.height)
            costs = {v: float("inf") for v in SCENE_VARIANTS}
            for _ in range(args.repeats):
                for v in SCENE_VARIANTS:
                    costs[v] = min(costs[v], scene_cost(replay, *size, v))
    print(f"{args.frames} frames at {args.width}x{args.height}, camera {args.camera}, MUJOCO_GL={backend}, "
          f"{MSAA_SAMPLES} MSAA samples, {VIDEO_SLICES} slices, {VIDEO_STACKS} stacks, best of {args.repeats}")
    base = best["mujoco.Renderer alone"]
    for name, fps in best.items():
        print(f"  {name:50s} {fps:7.1f} fps   ({fps / base:4.2f} x the renderer alone)   "
              f"{cpu_ms[name]:6.2f} ms CPU/frame")
    if stages:
        print("where a frame of render_video goes (wall ms per frame; ffmpeg: CPU ms per frame):")
        for name, value in stages.items():
            print(f"  {name:50s} {value:6.2f} ms")
        print("what the scene costs (OffscreenFrames + overlay, CPU ms per frame, renderer threads included):")
        for name, value in costs.items():
            print(f"  {name:50s} {value:6.2f} ms   ({value / costs[SCENE_VARIANTS[0]]:4.2f} x the video's)")


if __name__ == "__main__":
    main()
