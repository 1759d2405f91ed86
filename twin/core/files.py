"""Atomic file writes and whole-folder replacement: every output of the twin goes through here.

* :func:`write_atomic` and :func:`atomic_stream` write a file as ``NAME.partial``, flush it
  to disk (fsync) and rename it over ``NAME``: a crash leaves the old file or the new one,
  never half of one.
* :func:`staged_folder` gives a command its output folder. The outputs are written into a
  hidden sibling folder (``.NAME.partial-PID``) that replaces ``NAME`` whole when the block
  ends, so a folder never mixes two runs and the new files appear together. Before any
  work it refuses, with one line, an ``--out`` that is a file, a folder that is no output
  of the twin (one that holds other files), a read-only folder and a disk too full for the
  expected outputs (a probe file is written).
"""

from __future__ import annotations

import errno
import os
import shutil
import signal
import stat
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO

from twin.core.errors import OutputError

__all__ = ["write_atomic", "atomic_stream", "not_regular", "staged_folder", "Stage", "check_output_folder", "OUTPUT_MARKERS"]

OUTPUT_MARKERS = ("metrics.json", "log.mcap", "scenario.yaml", "comparison.json", "sweep.json", "results.csv",
                  "replay.json", "identify.json")
"""Files at the top of a folder that make it an output of the twin (run, compare, sweep,
replay, identify), which a new output may replace."""

_PROBE_BYTES = 4096
_SIGNALS = {signal.SIGINT, signal.SIGTERM}


@contextmanager
def atomic_stream(path: str | Path) -> Iterator[BinaryIO]:
    """A binary stream to ``path.partial`` that is flushed to disk (fsync) and renamed over
    ``path`` when the block ends; on an exception (a signal included) the partial file is
    removed, so ``path`` is either the old file or the complete new one."""
    path = Path(path)
    tmp = path.with_name(path.name + ".partial")
    try:
        with open(tmp, "wb") as stream:
            yield stream
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_atomic(path: str | Path, data: str | bytes) -> None:
    """Write ``data`` (text or bytes) to ``path`` with :func:`atomic_stream` (temporary
    name, fsync, rename): a reader never sees a half-written file."""
    with atomic_stream(path) as stream:
        stream.write(data if isinstance(data, bytes) else data.encode())


_KINDS = {stat.S_IFDIR: "a folder", stat.S_IFIFO: "a FIFO (named pipe)", stat.S_IFCHR: "a character device",
          stat.S_IFBLK: "a block device", stat.S_IFSOCK: "a socket"}


def not_regular(st: os.stat_result) -> str | None:
    """What a file of this ``os.stat`` result is when it is no regular file ("a FIFO (named
    pipe)", "a character device", ...), else None: input files are read only when regular,
    since opening a FIFO blocks and ``/dev/zero`` never ends."""
    if stat.S_ISREG(st.st_mode):
        return None
    return _KINDS.get(stat.S_IFMT(st.st_mode), "not a regular file")


def _why(err: OSError) -> str:
    return err.strerror or str(err)


def check_output_folder(out: str | Path, *, flag: str = "--out", needed_bytes: int = 0) -> None:
    """Refuse (:class:`OutputError`, one line) an output folder that cannot take a new output:
    a file, a folder holding files that are no output of the twin, a read-only folder, or a
    disk with less than ``needed_bytes`` free."""
    out = Path(out)
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            raise OutputError(f"{flag} {out}: expected a folder, found a file")
        names = {p.name for p in out.iterdir()}
        if names and not names & set(OUTPUT_MARKERS):
            raise OutputError(f"{flag} {out}: the folder holds files that are no output of aero2-twin "
                              "(it would be replaced whole); expected a new, empty or earlier output folder")
        if not os.access(out, os.W_OK | os.X_OK):
            raise OutputError(f"{flag} {out}: the folder is read-only")
    parent = _existing_parent(out)
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{flag} {out}: cannot write in {parent} (read-only)")
    if needed_bytes:
        free = shutil.disk_usage(parent).free
        if free < needed_bytes + _PROBE_BYTES:
            raise OutputError(f"{flag} {out}: the outputs need about {needed_bytes / 1e6:.1f} MB, "
                              f"the disk has {free / 1e6:.1f} MB free")


def _existing_parent(out: Path) -> Path:
    parent = out.absolute().parent
    while not parent.exists():
        parent = parent.parent
    return parent


class Stage:
    """A staging folder (``path``) that replaces ``target`` whole on :meth:`commit`."""

    def __init__(self, path: Path, target: Path) -> None:
        self.path, self.target, self.committed = path, target, False

    def commit(self) -> None:
        if not self.committed:
            _swap_in(self.path, self.target)
            self.committed = True


@contextmanager
def staged_folder(out: str | Path, *, flag: str = "--out", needed_bytes: int = 0) -> Iterator[Stage]:
    """Yield a :class:`Stage`: a new, empty folder beside ``out`` that replaces ``out`` whole
    (old files removed) on ``commit()`` or when the block ends without an exception; on an
    exception before the commit it is removed and ``out`` is left as it was. Checked first
    with :func:`check_output_folder` and a probe write."""
    out = Path(out)
    check_output_folder(out, flag=flag, needed_bytes=needed_bytes)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"{flag} {out}: cannot create the folder ({_why(err)})") from None
    path = out.parent / f".{out.name}.partial-{os.getpid()}"
    shutil.rmtree(path, ignore_errors=True)
    try:
        path.mkdir()
        probe = path / ".probe"
        with open(probe, "wb") as stream:
            stream.write(b"\0" * _PROBE_BYTES)
            stream.flush()
            os.fsync(stream.fileno())
        probe.unlink()
    except OSError as err:
        shutil.rmtree(path, ignore_errors=True)
        full = err.errno in (errno.ENOSPC, errno.EDQUOT)
        raise OutputError(f"{flag} {out}: cannot write there ({'disk full' if full else _why(err)})") from None
    stage = Stage(path, out)
    try:
        yield stage
        stage.commit()
    except BaseException:
        if not stage.committed:
            shutil.rmtree(path, ignore_errors=True)
        raise


def _swap_in(stage: Path, out: Path) -> None:
    """Put ``stage`` in the place of ``out``: two renames on one file system, then the old
    folder is removed, with SIGINT/SIGTERM blocked meanwhile (delivered right after, unless
    the caller had them blocked)."""
    old = out.parent / f".{out.name}.old-{os.getpid()}"
    main = threading.current_thread() is threading.main_thread()
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS) if main else None
    try:
        if out.is_dir() and not out.is_symlink() and not any(out.iterdir()):
            for entry in stage.iterdir():  # an empty folder (a mount point, say) is kept and filled
                os.replace(entry, out / entry.name)
            stage.rmdir()
            return
        if out.is_dir() and not out.is_symlink():
            os.replace(out, old)
        elif out.exists() or out.is_symlink():
            out.unlink()
        os.replace(stage, out)
        shutil.rmtree(old, ignore_errors=True)
    finally:
        if mask is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # the caller's mask again
