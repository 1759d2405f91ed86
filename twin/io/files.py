"""Atomic file writes: the one helper every output of the twin goes through."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["write_atomic"]


def write_atomic(path: str | Path, data: str | bytes) -> None:
    """Write ``data`` (text or bytes) to ``path`` via ``path.partial`` and a rename, so a
    reader never sees a half-written file (a crash leaves at most the ``.partial``)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".partial")
    if isinstance(data, bytes):
        tmp.write_bytes(data)
    else:
        tmp.write_text(data)
    os.replace(tmp, path)
