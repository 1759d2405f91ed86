"""Off-screen frames of one model from one camera, drawn into one reused pixel buffer.

One OpenGL context, one ``MjrContext``, one ``MjvScene`` and one pixel buffer serve every
frame: :meth:`OffscreenFrames.draw` updates the scene from ``mjData``, renders it without
shadows or reflections (4-6x faster on a software renderer), draws the text overlay with
MuJoCo's own font (``mjr_overlay``: a dark box, white text, top left) and reads the pixels
back into the same buffer. The buffer is OpenGL's: its first row is the bottom of the
image (an encoder flips it, e.g. ffmpeg's ``vflip``), so no frame is copied or flipped in
Python. The OpenGL backend must be chosen first (:func:`twin.apps.render.select_gl_backend`).
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

__all__ = ["OffscreenFrames", "font_scale_for"]


def font_scale_for(height: int) -> mujoco.mjtFontScale:
    """MuJoCo font scale for a frame ``height`` px tall: 100 % up to 360 px, 150 % to 840 px,
    then 200 %, 250 %, 300 % (about one text line per 24 lines of the frame)."""
    percent = min(300, max(100, 50 * round(height / 240)))
    return mujoco.mjtFontScale(percent)


class OffscreenFrames:
    """Draws frames of ``model`` as seen by its camera ``camera``, ``width`` x ``height`` px.

    Use as a context manager (or call :meth:`close`): it owns an OpenGL context. The model's
    off-screen buffer (``vis.global_.offwidth``/``offheight``) must be at least the frame size.
    """

    def __init__(self, model: mujoco.MjModel, *, width: int, height: int, camera: str,
                 max_geoms: int = 2000) -> None:
        from mujoco.rendering.classic import gl_context  # the backend select_gl_backend installed

        self.model = model
        self.width, self.height = width, height
        self._gl = gl_context.GLContext(width, height)
        self._gl.make_current()
        self._con = mujoco.MjrContext(model, font_scale_for(height))
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        self.scene = mujoco.MjvScene(model, maxgeom=max_geoms)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        self.option = mujoco.MjvOption()
        self.perturb = mujoco.MjvPerturb()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = model.camera(camera).id
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self.pixels = np.empty((height, width, 3), dtype=np.uint8)
        """The frame last drawn, RGB, bottom row first (OpenGL's order)."""

    def draw(self, data: mujoco.MjData, *, overlay: str = "",
             add_geoms: Callable[[mujoco.MjvScene], None] | None = None) -> np.ndarray:
        """Render ``data`` (posed: kinematics done) into :attr:`pixels` and return it.

        Args:
            data: the pose to draw.
            overlay: text drawn top left over a dark box ("" for none); lines split at ``\\n``.
            add_geoms: called with the scene after it is updated, to add geoms (ghosts).
        """
        self._gl.make_current()
        mujoco.mjv_updateScene(self.model, data, self.option, self.perturb, self._camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self.scene)
        if add_geoms is not None:
            add_geoms(self.scene)
        mujoco.mjr_render(self._rect, self.scene, self._con)
        if overlay:
            mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtGridPos.mjGRID_TOPLEFT, self._rect,
                               overlay, "", self._con)
        mujoco.mjr_readPixels(self.pixels, None, self._rect, self._con)
        return self.pixels

    def close(self) -> None:
        """Free the OpenGL resources (idempotent)."""
        if self._con is not None:
            self._gl.make_current()
            self._con.free()
            self._con = None
            self._gl.free()

    def __enter__(self) -> "OffscreenFrames":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
