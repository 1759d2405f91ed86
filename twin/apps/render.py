"""``aero2-twin render``: an H.264 MP4 of a logged run, rendered off-screen by MuJoCo.

Frame ``k`` shows the recorded pose at simulated time ``t_k = k * speed / fps``, so a
run that covers ``D`` seconds gives ``round(D * fps / speed)`` frames. Each frame is
drawn off-screen from a named camera of ``models/scene.xml`` with a text overlay (run,
time, angles in degrees, voltages) by one :class:`~twin.apps.offscreen.OffscreenFrames`
reused across frames, and goes as it is (no copy) to one ffmpeg process through
``imageio-ffmpeg``, which ships its own encoder binary (no system ffmpeg). ffmpeg encodes
while the next frame renders.

OpenGL: ``MUJOCO_GL=egl`` (Mesa's software EGL on machines without a GPU) unless the
environment asks for another backend; when EGL cannot make a context, OSMesa is tried,
with a message saying so. PyOpenGL binds one platform per process, so each backend is
first tried in a short child process and the process itself only ever loads the one
that works (:func:`select_gl_backend`).
"""

from __future__ import annotations

import contextlib
import math
import os
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path

from twin.apps.offscreen import OffscreenFrames
from twin.core.files import SIGNATURE, add_to_run, check_output_file
from twin.io.fwmav_replay import FwmavReplay
from twin.io.replay import Replay, measured_ghost

__all__ = ["RenderError", "RenderStats", "select_gl_backend", "render_video", "frame_count",
           "overlay_text", "GL_BACKENDS", "video_quality", "h264_writer"]

GL_BACKENDS = ("egl", "osmesa")
MAX_SIDE_PX = 8192       # widest/tallest frame (8K; also within llvmpipe's 16384 px buffers)
MAX_FPS = 240.0
MAX_FRAMES = 100_000     # about 55 min of video at 30 fps: more is refused before rendering
R2D = 180.0 / math.pi
_PROBE = ("import mujoco\n"
          "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"1\"/></worldbody></mujoco>')\n"
          "with mujoco.Renderer(m, 8, 8) as r:\n"
          "    r.update_scene(mujoco.MjData(m)); r.render()\n")
_APT_HINT = {"egl": "libegl1 libopengl0 libegl-mesa0 libgl1-mesa-dri", "osmesa": "libosmesa6"}
_chosen: str | None = None


class RenderError(RuntimeError):
    """Rendering cannot start or fails: ``str(err)`` is one line saying why."""


@dataclass(frozen=True)
class RenderStats:
    """What :func:`render_video` did."""

    path: Path
    frames: int
    width: int
    height: int
    fps: float        # frames per second of the video
    render_s: float   # wall time of rendering + encoding, s
    backend: str      # OpenGL backend used

    @property
    def frames_per_second(self) -> float:
        """Frames rendered and encoded per wall-clock second."""
        return self.frames / self.render_s if self.render_s > 0 else float("inf")


def _probe(backend: str) -> str | None:
    """None when ``backend`` makes a context in a child process, else the last error line."""
    env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True,
                              timeout=120)
    except subprocess.TimeoutExpired:
        return "timed out"
    if proc.returncode == 0:
        return None
    lines = [ln.strip() for ln in proc.stderr.splitlines() if ln.strip()]
    return lines[-1] if lines else f"exit status {proc.returncode}"


def select_gl_backend(*, preferred: str | None = None, warn: Callable[[str], None] | None = None,
                      probe: Callable[[str], str | None] = _probe) -> str:
    """Pick the OpenGL backend of this process for :class:`mujoco.Renderer` and load it.

    Order: ``preferred``, else ``$MUJOCO_GL`` if it is ``egl`` or ``osmesa``, else ``egl``;
    then the other one, after calling ``warn`` with the reason. Once a process has loaded
    PyOpenGL for one platform (``$PYOPENGL_PLATFORM`` set), that one is kept.

    Raises:
        RenderError: no backend works (the message names the Debian packages to install).
    """
    global _chosen
    if _chosen is not None:
        return _chosen
    fixed = os.environ.get("PYOPENGL_PLATFORM", "").lower()
    if fixed in GL_BACKENDS and "OpenGL" in sys.modules:
        order = [fixed]
    else:
        first = (preferred or os.environ.get("MUJOCO_GL", "") or "egl").lower()
        if first not in GL_BACKENDS:
            raise RenderError(f"MUJOCO_GL={first}: off-screen rendering needs one of {', '.join(GL_BACKENDS)}")
        order = [first] + [b for b in GL_BACKENDS if b != first]
    errors = []
    for backend in order:
        err = probe(backend)
        if err is None:
            _install(backend)
            _chosen = backend
            return backend
        errors.append(f"{backend}: {err}")
        nxt = order[len(errors)] if len(errors) < len(order) else None
        if warn and nxt:
            warn(f"MUJOCO_GL={backend} cannot render here ({err}); falling back to MUJOCO_GL={nxt}")
    hint = "; ".join(f"{b} needs {_APT_HINT[b]}" for b in order)
    raise RenderError(f"no off-screen OpenGL backend works ({'; '.join(errors)}); install the Debian "
                      f"packages ({hint})")


def _install(backend: str) -> None:
    """Make ``mujoco.Renderer`` use ``backend`` in this process (whatever MUJOCO_GL was at import)."""
    os.environ["MUJOCO_GL"] = backend
    os.environ["PYOPENGL_PLATFORM"] = backend
    from mujoco.rendering.classic import gl_context
    if backend == "egl":
        from mujoco.egl import GLContext
    else:
        from mujoco.osmesa import GLContext
    gl_context.GLContext = GLContext  # mujoco.Renderer looks it up here at construction


def frame_count(duration: float, *, fps: float, speed: float) -> int:
    """Frames of a video of ``duration`` simulated seconds: ``round(duration * fps / speed)``."""
    return max(1, int(round(duration * fps / speed)))


def overlay_text(replay: Replay, t: float) -> str:
    """The overlay of the frame at ``t`` (s): run, time, angles (deg), voltages (V)."""
    pitch, yaw = replay.angles_at(t)
    rp, ry = replay.value_at("ref.pitch", t), replay.value_at("ref.yaw", t)
    vf, vb = replay.value_at("u_applied.front", t), replay.value_at("u_applied.back", t)
    return (f"{replay.label}   t = {t:6.2f} s\n"
            f"pitch {pitch * R2D:+7.2f} deg (ref {rp * R2D:+7.2f})   yaw {yaw * R2D:+7.2f} deg (ref {ry * R2D:+7.2f})\n"
            f"Vp {vf:+6.2f} V   Vy {vb:+6.2f} V")


def fwmav_overlay_text(replay: FwmavReplay, t: float) -> str:
    """The overlay of a MAV flight's frame at ``t`` (s): run, time, attitude (deg), height (m), flapping (Hz)."""
    roll, pitch = replay.value_at("att.roll", t), replay.value_at("att.pitch", t)
    rr, rp = replay.value_at("ref.roll", t), replay.value_at("ref.pitch", t)
    return (f"{replay.label}   t = {t:6.2f} s\n"
            f"roll {roll * R2D:+7.2f} deg (ref {rr * R2D:+7.2f})   pitch {pitch * R2D:+7.2f} deg (ref {rp * R2D:+7.2f})\n"
            f"z {replay.value_at('pos.z', t):5.2f} m   flapping {replay.value_at('act.flap_hz', t):5.2f} Hz")


def _frame_text(replay: Replay | FwmavReplay, ghost: Replay | None, t: float) -> str:
    """:func:`overlay_text` (:func:`fwmav_overlay_text` for a MAV flight), plus the measured pose when the log has one."""
    if isinstance(replay, FwmavReplay):
        return fwmav_overlay_text(replay, t)
    text = overlay_text(replay, t)
    if ghost is not None:
        gp, gy = ghost.angles_at(t)
        text += f"\nmeasured (ghost): pitch {gp * R2D:+7.2f} deg   yaw {gy * R2D:+7.2f} deg"
    return text


MSAA_SAMPLES = 0
"""Multisample anti-aliasing of video frames (the scene's default is 4): a software renderer
draws a 640x360 frame 2.5-3x faster without it, at the cost of slightly stepped edges."""

VIDEO_SLICES, VIDEO_STACKS = 12, 8
"""Tessellation of MuJoCo's round primitives in video frames (its default: 28 slices, 16
stacks): about 10 % less CPU per frame on a software renderer, with no difference to see at
640x360 (benchmarks/bench_render.py)."""



def video_quality(model, *, msaa_samples: int = MSAA_SAMPLES) -> None:
    """Set ``model``'s drawing quality to that of video frames: ``msaa_samples``
    (:data:`MSAA_SAMPLES`) and at most :data:`VIDEO_SLICES` / :data:`VIDEO_STACKS`."""
    model.vis.quality.offsamples = msaa_samples
    model.vis.quality.numslices = min(model.vis.quality.numslices, VIDEO_SLICES)
    model.vis.quality.numstacks = min(model.vis.quality.numstacks, VIDEO_STACKS)


ENCODER_PRESET = "veryfast"
"""x264 preset: at 640x360 it takes 4.3 ms of CPU per frame against 10.1 ms for the default
(``medium``), for a 6 % larger file (``ultrafast``: 2.4 ms, 2.6x the file)."""


def h264_writer(path: Path, width: int, height: int, fps: float):
    """An imageio-ffmpeg frame writer (a generator: ``send`` each frame) of H.264 at ``fps``.

    Frames are RGB bottom row first (OpenGL's order, :class:`OffscreenFrames`); ffmpeg flips
    them (``vflip``). Each one goes to ffmpeg's stdin as it is, with no copy in Python. The
    file's comment is :data:`twin.core.files.SIGNATURE` (the twin may replace it later).
    """
    import imageio_ffmpeg

    return imageio_ffmpeg.write_frames(
        str(path), (width, height), fps=fps, codec="libx264", pix_fmt_in="rgb24", pix_fmt_out="yuv420p",
        quality=7, macro_block_size=2, ffmpeg_log_level="error",
        output_params=["-vf", "vflip", "-preset", ENCODER_PRESET, "-metadata", f"comment={SIGNATURE}"])


GHOST_RGBA = (0.95, 0.55, 0.1, 0.35)
"""Colour of the measured pose of a replay log (translucent orange)."""


def _add_ghost(ghost: Replay, data, t: float, opt, pert, scene) -> None:
    """Add the moving bodies of ``ghost`` at ``t`` to ``scene``, tinted :data:`GHOST_RGBA`."""
    import mujoco

    ghost.pose(data, t)
    first = scene.ngeom
    mujoco.mjv_addGeoms(ghost.model, data, opt, pert, mujoco.mjtCatBit.mjCAT_DYNAMIC, scene)
    for i in range(first, scene.ngeom):
        scene.geoms[i].rgba[:] = GHOST_RGBA


def render_video(replay: Replay | FwmavReplay, out: str | Path, *, fps: float = 30.0, width: int = 1280,
                 height: int = 720, camera: str | None = None, speed: float = 1.0, overlay: bool = True,
                 msaa_samples: int = MSAA_SAMPLES, progress: Callable[[int, int], None] | None = None,
                 warn: Callable[[str], None] | None = None) -> RenderStats:
    """Render ``replay`` to the MP4 file ``out``.

    Args:
        replay: the run (an Aero 2 run or a four-wing MAV flight).
        out: the .mp4 path (its folder must exist); written beside and renamed when complete
            (the partial file is removed on any failure, Ctrl-C included, and the error re-raised).
            An existing file is replaced only when the twin wrote it, or under ``--force``
            (:func:`twin.core.files.check_output_file`).
        fps: frames per second of the video (> 0).
        width, height: frame size in pixels (even, at least 16: H.264 with 4:2:0 chroma).
        camera: a camera name of the scene (Aero 2: ``front``, ``side``, ``iso``, ``top``; MAV:
            ``chase``, ``side``, ``room``); None: ``iso`` (Aero 2) or ``chase`` (MAV).
        speed: simulated seconds per video second (> 0).
        overlay: draw the text overlay.
        msaa_samples: multisample anti-aliasing samples per pixel (0: none, see :data:`MSAA_SAMPLES`).
        progress: called with (frames done, frames total) after each frame.
        warn: receives the message when the OpenGL backend falls back.

    Raises:
        RenderError: bad arguments, no OpenGL, or the encoder fails.
        OutputError: ``out`` is a file that the twin did not write.
    """
    import mujoco

    out = Path(out)
    if not (fps > 0 and math.isfinite(fps)):
        raise RenderError(f"--fps: expected a positive number, got {fps}")
    if not (speed > 0 and math.isfinite(speed)):
        raise RenderError(f"--speed: expected a positive number, got {speed}")
    if not fps <= MAX_FPS:
        raise RenderError(f"--fps: expected at most {MAX_FPS:g} frames per second, got {fps:g}")
    if not (isinstance(msaa_samples, int) and 0 <= msaa_samples <= 16):
        raise RenderError(f"msaa_samples: expected an integer from 0 to 16, got {msaa_samples!r}")
    if width < 16 or height < 16 or width % 2 or height % 2 or width > MAX_SIDE_PX or height > MAX_SIDE_PX:
        raise RenderError(f"--width/--height: expected even sizes of 16 to {MAX_SIDE_PX} px, got {width}x{height}")
    planned = replay.duration * fps / speed
    if not planned <= MAX_FRAMES:
        raise RenderError(f"--speed {speed:g} / --fps {fps:g}: the {replay.duration:g} s run would take "
                          f"{planned:.3g} frames; expected at most {MAX_FRAMES} (raise --speed or lower --fps)")
    model = replay.model
    if camera is None:
        camera = "chase" if isinstance(replay, FwmavReplay) else "iso"
    cameras = [model.camera(i).name for i in range(model.ncam)]
    if camera not in cameras:
        raise RenderError(f"--camera: expected one of {', '.join(cameras)}, got {camera!r}")
    if out.suffix.lower() != ".mp4":
        raise RenderError(f"--out {out}: expected a .mp4 file name")
    if out.parent.exists() and not out.parent.is_dir():
        raise RenderError(f"--out {out}: {out.parent} is not a folder")
    if not out.parent.is_dir():
        raise RenderError(f"--out {out}: folder {out.parent} does not exist")
    if out.is_dir():
        raise RenderError(f"--out {out}: is a folder (expected a .mp4 file name)")
    if not os.access(out.parent, os.W_OK):
        raise RenderError(f"--out {out}: folder {out.parent} is not writable")
    check_output_file(out)  # an existing file is replaced only when the twin wrote it, or with --force
    backend = select_gl_backend(warn=warn)

    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    video_quality(model, msaa_samples=msaa_samples)
    n = frame_count(replay.duration, fps=fps, speed=speed)
    data = mujoco.MjData(model)
    # an `aero2-twin replay` log: the measured pose as a ghost
    ghost = measured_ghost(replay) if isinstance(replay, Replay) else None
    ghost_data = mujoco.MjData(model) if ghost is not None else None
    tmp = out.with_name(out.stem + ".partial.mp4")
    t0 = time.perf_counter()
    encoder = None
    try:
        encoder = h264_writer(tmp, width, height, fps)
        encoder.send(None)  # start ffmpeg
        with OffscreenFrames(model, width=width, height=height, camera=camera) as frames:
            for k in range(n):
                t = min(k * speed / fps, replay.t_end)
                replay.pose(data, t)
                add = None if ghost is None else partial(_add_ghost, ghost, ghost_data, t, frames.option,
                                                         frames.perturb)
                encoder.send(frames.draw(data, overlay=_frame_text(replay, ghost, t) if overlay else "",
                                         add_geoms=add))
                if progress:
                    progress(k + 1, n)
        encoder.close()  # ffmpeg finishes the file
        encoder = None
        os.replace(tmp, out)
    except BaseException as err:  # Ctrl-C included: no half-written video is left behind
        if encoder is not None:
            with contextlib.suppress(Exception):
                encoder.close()
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        if isinstance(err, (OSError, RuntimeError, mujoco.FatalError)):
            raise RenderError(f"rendering {out} failed: {' '.join(str(err).split())}") from None
        raise
    add_to_run(out)  # a video inside a run folder: part of that run from now on
    return RenderStats(out, n, width, height, fps, time.perf_counter() - t0, backend)
