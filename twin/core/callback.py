"""Installing a controller in MuJoCo's process-global control callback, safely.

``mujoco.set_mjcb_control`` is global to the process and MuJoCo calls it from every
``mj_forward`` too (and 4 times per step under RK4). :func:`control_callback` installs a
function for the duration of a ``with`` block and always restores the previous one, even
when the controller raises (the exception reaches the caller of ``mj_step``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

import mujoco

__all__ = ["control_callback"]


@contextmanager
def control_callback(fn: Callable[[mujoco.MjModel, mujoco.MjData], None] | None) -> Iterator[None]:
    """Install ``fn`` as ``mjcb_control`` inside the block; restore the previous callback after."""
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(fn)
    try:
        yield
    finally:
        mujoco.set_mjcb_control(previous)
