"""Atomic file writes and output folders that are the twin's own: every output goes through here.

* :func:`write_atomic` and :func:`atomic_stream` write a file as ``NAME.partial``, flush it
  to disk (fsync) and rename it over ``NAME``: a crash leaves the old file or the new one,
  never half of one.
* :func:`staged_folder` gives a command its output folder. The outputs are written into a
  hidden staging folder on the target's own file system (``.NAME.partial-PID`` beside a new
  folder; ``NAME/.aero2-twin.partial-PID`` inside an empty folder or a mount point), which
  replaces ``NAME`` when the block ends, so a folder never mixes two runs and no rename
  crosses devices. The last file written is the marker :data:`MARKER` (program, command,
  run id, the list of files): the proof that the twin made the folder.

What may be replaced (:func:`check_output_folder`, before any work; each refusal is one
:class:`~twin.core.errors.OutputError` line):

* a new or empty folder;
* a folder with a marker that holds only the files the marker lists (files a later command
  added to the run, such as ``plots/``, are listed by :func:`add_to_run`);
* with ``force`` (``--force``), also a folder without a marker or with other files.

Never, not even with ``force``: the working directory or a folder above it, a home folder
or ``/``, a folder holding an input of the command (:func:`note_input`), a symbolic link.
A file, a read-only folder and a disk too full for the expected outputs are refused too.

Single output files (a video, a figure, a CSV) are checked by :func:`check_output_file`: an
existing file is replaced only when the twin wrote it (:func:`written_by_twin`: it is listed
in the marker of a run folder above it, or it carries :data:`SIGNATURE`, which the twin's
videos and figures hold in their metadata) or with ``force``.
"""

from __future__ import annotations

import errno
import glob
import json
import os
import shutil
import signal
import stat
import sys
import threading
import time
import uuid
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

from twin.core.errors import OutputError

__all__ = ["write_atomic", "atomic_stream", "not_regular", "staged_folder", "Stage", "check_output_folder",
           "Earlier", "MARKER", "PROGRAM", "note_input", "set_invocation", "add_to_run", "read_marker",
           "mark_folder", "marker_problem", "no_space", "resumed_folder", "drop_links", "SIGNATURE",
           "written_by_twin", "check_output_file", "remove_dead_stages"]

MARKER = ".aero2-twin.json"
"""The marker file at the top of every output folder the twin made."""
PROGRAM = "aero2-twin"
SIGNATURE = "written by aero2-twin"
"""The text the twin's single output files carry in their metadata (MP4 comment, PNG text
chunk, PDF creator): the proof that the twin wrote them."""
_SIGNATURE_SPAN = 1 << 16  # bytes read at each end of a file to look for SIGNATURE
_PROBE_BYTES = 4096
_INSIDE_STAGE = ".aero2-twin.partial-"


@dataclass
class _Invocation:
    command: str = "python"
    argv: tuple[str, ...] = ()
    force: bool = False
    inputs: set[Path] = field(default_factory=set)


_INVOCATION = _Invocation(argv=tuple(sys.argv))


def set_invocation(command: str, argv: Sequence[str], *, force: bool = False) -> None:
    """What the marker records (``command``, ``argv``) and whether ``--force`` was given; the
    CLI calls this once per command, before it reads any input (the Python API writes
    ``python`` and ``sys.argv``). The inputs noted so far are forgotten."""
    _INVOCATION.command, _INVOCATION.argv, _INVOCATION.force = command, tuple(argv), force
    _INVOCATION.inputs.clear()


def note_input(path: str | Path) -> None:
    """Remember ``path`` as an input of this process: no output folder that holds it is replaced."""
    try:
        _INVOCATION.inputs.add(Path(path).resolve())
    except (OSError, RuntimeError, ValueError):
        pass


def no_space(err: OSError) -> bool:
    """The error is a full disk or quota."""
    return err.errno in (errno.ENOSPC, errno.EDQUOT)


def _why(err: OSError) -> str:
    return "no space left on the device" if no_space(err) else (err.strerror or str(err))


@contextmanager
def atomic_stream(path: str | Path) -> Iterator[BinaryIO]:
    """A binary stream to ``path.partial`` that is flushed to disk (fsync) and renamed over
    ``path`` when the block ends; on an exception (a signal included) the partial file is
    removed, so ``path`` is either the old file or the complete new one. A full disk is an
    :class:`OutputError` naming ``path`` and "no space"."""
    path = Path(path)
    tmp = path.with_name(path.name + ".partial")
    try:
        with open(tmp, "wb") as stream:
            yield stream
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        if no_space(err) and not isinstance(err, OutputError):
            raise OutputError(f"{path}: cannot write it (no space left on the device)") from None
        raise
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


# ---- the marker ----------------------------------------------------------------------------

def _tree(folder: Path) -> list[str]:
    """Every file and folder below ``folder`` (relative POSIX paths, folders ending in ``/``),
    without the marker and staging folders; links are listed, never followed."""
    found: list[str] = []
    for root, dirs, names in os.walk(folder):
        rel = Path(root).relative_to(folder)
        dirs[:] = [d for d in dirs if not (rel == Path(".") and d.startswith(_INSIDE_STAGE))]
        found += [(rel / d).as_posix() + "/" for d in dirs]
        found += [(rel / n).as_posix() for n in names if not (rel == Path(".") and n == MARKER)]
    return sorted(found)


def marker_problem(folder: str | Path) -> str | None:
    """Why the marker file of ``folder`` is no readable marker of this program (None: it is
    one, or there is no marker file at all)."""
    path = Path(folder) / MARKER
    if not path.exists() and not path.is_symlink():
        return None
    if read_marker(folder) is not None:
        return None
    if path.is_symlink() or not path.is_file():
        return "is no regular file"
    try:
        json.loads(path.read_bytes()[:64 << 20])
    except (OSError, ValueError):
        return "is malformed (no JSON object)"
    return f"is malformed (expected an object with program: {PROGRAM} and a list of files)"


def read_marker(folder: str | Path) -> dict | None:
    """The marker of ``folder`` (None: no readable marker of this program)."""
    try:
        with open(Path(folder) / MARKER, "rb") as stream:
            marker = json.loads(stream.read(64 << 20))
    except (OSError, ValueError):
        return None
    ok = isinstance(marker, dict) and marker.get("program") == PROGRAM and isinstance(marker.get("files"), list)
    return marker if ok else None


def mark_folder(folder: str | Path, *, derived: Sequence[str] = (), run_id: str | None = None) -> dict:
    """Write the marker of ``folder`` (atomically): program, command, argv, run id, time and
    the list of the files now in it; ``derived`` names those a later command added."""
    folder = Path(folder)
    marker = {"program": PROGRAM, "command": _INVOCATION.command, "argv": list(_INVOCATION.argv),
              "run_id": run_id or uuid.uuid4().hex, "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
              "files": _tree(folder), "derived": sorted(derived)}
    write_atomic(folder / MARKER, json.dumps(marker, indent=1))
    return marker


def add_to_run(path: str | Path) -> bool:
    """List ``path`` (a file or folder a command wrote inside a marked run folder, e.g. its
    ``plots/``) in that folder's marker, so that the run stays the twin's own; a later
    replacement names it as removed. False when no marked folder holds ``path``."""
    path = Path(path).absolute()
    for folder in path.parents:
        marker = read_marker(folder)
        if marker is not None:
            rel = path.relative_to(folder).as_posix()
            derived = {d for d in marker.get("derived", []) if isinstance(d, str)} | {rel}
            mark_folder(folder, derived=sorted(derived), run_id=marker.get("run_id"))
            return True
    return False


# ---- what may be replaced --------------------------------------------------------------------

@dataclass(frozen=True)
class Earlier:
    """What an output replaces: the earlier run's marker (None: an unmarked folder replaced
    under ``--force``) and the derived files removed with it."""

    folder: Path
    marker: dict | None
    derived: tuple[str, ...]
    foreign: tuple[str, ...] = ()
    """Files the marker does not list, replaced under ``--force``."""

    def note(self) -> str:
        """One line for the user: what was replaced."""
        if self.marker is None:
            return f"replaced {self.folder} (no aero2-twin marker; --force)"
        line = (f"replaced the earlier output of `{self.marker.get('command', '?')}` in {self.folder} "
                f"(run {str(self.marker.get('run_id', '?'))[:8]} of {self.marker.get('created_utc', '?')})")
        if self.derived:
            line += f"; removed with it: {', '.join(self.derived)}"
        if self.foreign:
            more = len(self.foreign) - 5
            shown = ", ".join(self.foreign[:5]) + (f" and {more} more" if more > 0 else "")
            line += f"; removed under --force: {shown}"
        return line


def _refuse(flag: str, out: Path, why: str) -> OutputError:
    return OutputError(f"{flag} {out}: {why}")


def _never(out: Path, flag: str) -> None:
    """The folders that no output replaces, not even with --force."""
    if out.is_symlink():
        raise _refuse(flag, out, "is a symbolic link; expected a folder of its own")
    resolved = out.resolve()
    cwd = Path.cwd().resolve()
    if resolved == cwd or resolved in cwd.parents:
        raise _refuse(flag, out, "is the working directory or a folder above it; an output folder is replaced "
                                 "whole, so expected a folder of its own (such as runs/NAME)")
    try:
        home: Path | None = Path.home().resolve()
    except (RuntimeError, KeyError, OSError):  # no HOME and no password entry
        home = None
    if resolved == Path(resolved.anchor) or home is not None and (resolved == home or resolved in home.parents):
        raise _refuse(flag, out, "is a home or root folder; expected a folder of its own (such as runs/NAME)")
    for inp in sorted(_INVOCATION.inputs):
        if inp == resolved or resolved in inp.parents:
            raise _refuse(flag, out, f"holds {inp}, an input of this command; expected another output folder")


def _earlier(out: Path, flag: str, force: bool) -> Earlier | None:
    """What ``out`` holds that the new output replaces (None: nothing), or the refusal."""
    names = [p.name for p in out.iterdir() if not p.name.startswith(_INSIDE_STAGE)]
    if not names:
        return None
    marker = read_marker(out)
    hint = "; --force replaces it anyway" if not force else ""
    if marker is None:
        if force:
            return Earlier(out, None, ())
        problem = marker_problem(out)
        what = f"its {MARKER} marker {problem}" if problem else f"no {MARKER} marker"
        raise _refuse(flag, out, f"the folder holds files that are no output of aero2-twin ({what}) and would "
                                 f"be replaced whole; expected a new, empty or earlier output folder{hint}")
    listed = {f for f in marker["files"] if isinstance(f, str)}
    derived = {d for d in marker.get("derived", []) if isinstance(d, str)}
    foreign = [p for p in _tree(out) if p not in listed and not any(p == d or p.startswith(d.rstrip("/") + "/")
                                                                     for d in derived)]
    if foreign and not force:
        raise _refuse(flag, out, f"the folder holds {foreign[0]}, which is no output of aero2-twin "
                                 f"(not in its {MARKER}); expected only the earlier output's files{hint}")
    return Earlier(out, marker, tuple(sorted(derived)), tuple(foreign))


def check_output_folder(out: str | Path, *, flag: str = "--out", needed_bytes: int = 0,
                        force: bool | None = None) -> Earlier | None:
    """Refuse (:class:`OutputError`, one line) an output folder that this output may not
    replace (module docstring), a file, a read-only folder or a disk with less than
    ``needed_bytes`` free; else what it replaces (None: nothing). ``force`` defaults to the
    invocation's ``--force``."""
    out = Path(out)
    force = _INVOCATION.force if force is None else force
    _never(out, flag)
    earlier = None
    if out.exists():
        if not out.is_dir():
            raise _refuse(flag, out, "expected a folder, found a file")
        earlier = _earlier(out, flag, force)
        if not os.access(out, os.W_OK | os.X_OK):
            raise _refuse(flag, out, "the folder is read-only")
    parent = _existing_parent(out)
    if not parent.is_dir():
        raise _refuse(flag, out, f"{parent} is a file, not a folder; expected a path below a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise _refuse(flag, out, f"cannot write in {parent} (read-only)")
    if needed_bytes:
        free = shutil.disk_usage(parent if not out.exists() else out).free
        if free < needed_bytes + _PROBE_BYTES:
            raise _refuse(flag, out, f"the outputs need about {needed_bytes / 1e6:.1f} MB, the disk has "
                                     f"{free / 1e6:.1f} MB free (no space)")
    return earlier


def _existing_parent(out: Path) -> Path:
    parent = out.absolute().parent
    while not parent.exists():
        parent = parent.parent
    return parent


# ---- single output files -------------------------------------------------------------------

def _listed_in_run(path: Path) -> bool:
    """``path`` is a file or below a folder that the marker of a folder above it lists."""
    for folder in path.parents:
        marker = read_marker(folder)
        if marker is not None:
            rel = path.relative_to(folder).as_posix()
            listed = [f for f in (*marker["files"], *marker.get("derived", [])) if isinstance(f, str)]
            return any(rel == f or rel.startswith(f.rstrip("/") + "/") for f in listed)
    return False


def _signed(path: Path) -> bool:
    """The first or last :data:`_SIGNATURE_SPAN` bytes of the file hold :data:`SIGNATURE`."""
    sig = SIGNATURE.encode()
    try:
        with open(path, "rb") as stream:
            head = stream.read(_SIGNATURE_SPAN)
            if sig in head:
                return True
            size = os.fstat(stream.fileno()).st_size
            stream.seek(max(0, size - _SIGNATURE_SPAN - len(sig)))
            return sig in stream.read()
    except OSError:
        return False


def written_by_twin(path: str | Path) -> bool:
    """The regular file ``path`` is an output of the twin: listed in the marker of a run
    folder above it (:func:`add_to_run`), or carrying :data:`SIGNATURE` near its start or end."""
    path = Path(path).absolute()
    return path.is_file() and not path.is_symlink() and (_listed_in_run(path) or _signed(path))


def check_output_file(out: str | Path, *, flag: str = "--out", force: bool | None = None) -> None:
    """Refuse (:class:`OutputError`, one line) to replace ``out`` when it exists and is not a
    file the twin wrote (:func:`written_by_twin`), unless ``force`` (default: the invocation's
    ``--force``); a symbolic link, a folder or another non-regular file is refused even so."""
    out = Path(out)
    force = _INVOCATION.force if force is None else force
    if out.is_symlink():
        raise _refuse(flag, out, "is a symbolic link; expected a file name of its own")
    if not out.exists():
        return
    kind = not_regular(out.stat())
    if kind is not None:
        raise _refuse(flag, out, f"is {kind}; expected a file name")
    if not force and not written_by_twin(out):
        raise _refuse(flag, out, "the file exists and is no output of aero2-twin (no aero2-twin signature, "
                                 f"not listed in a run's {MARKER}); expected a new file name or an earlier "
                                 "output; --force replaces it anyway")


# ---- staging and the swap ------------------------------------------------------------------

class Stage:
    """A staging folder (``path``) that replaces ``target`` whole on :meth:`commit`;
    ``earlier`` is what it replaces (None: nothing)."""

    def __init__(self, path: Path, target: Path, earlier: Earlier | None, in_place: bool) -> None:
        self.path, self.target, self.earlier, self.committed = path, target, earlier, False
        self.in_place = in_place

    def commit(self) -> None:
        """Mark the staged outputs and put them in the target's place (signals held meanwhile)."""
        if not self.committed:
            mark_folder(self.path)
            with _signals_blocked():
                if self.in_place:
                    _fill_in_place(self.path, self.target)
                else:
                    _swap_in(self.path, self.target)
            self.committed = True


@contextmanager
def staged_folder(out: str | Path, *, flag: str = "--out", needed_bytes: int = 0) -> Iterator[Stage]:
    """Yield a :class:`Stage`: a new, empty folder on the file system of ``out`` that
    replaces ``out`` whole (old files removed) on ``commit()`` or when the block ends without
    an exception; on an exception before the commit it is removed and ``out`` is left as it
    was. Checked first with :func:`check_output_folder` and a probe write."""
    out = Path(out)
    earlier = check_output_folder(out, flag=flag, needed_bytes=needed_bytes)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise _refuse(flag, out, f"cannot create the folder ({_why(err)})") from None
    in_place = out.is_dir() and (earlier is None or os.path.ismount(out))
    path = out / f"{_INSIDE_STAGE}{os.getpid()}" if in_place else out.parent / f".{out.name}.partial-{os.getpid()}"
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
        raise _refuse(flag, out, f"cannot write there ({_why(err)})") from None
    stage = Stage(path, out, earlier, in_place)
    try:
        yield stage
        stage.commit()
    except BaseException:
        if not stage.committed:
            shutil.rmtree(path, ignore_errors=True)
        raise


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # another user's process
        return True
    return True


def remove_dead_stages(out: str | Path, *, command: str) -> list[Path]:
    """Remove the staging folders of ``out`` (``.NAME.partial-PID`` beside it,
    ``NAME/.aero2-twin.partial-PID`` inside it) that a ``command`` of the twin left when it
    was killed outright: no process has that PID now, and the folder holds a marker (the
    command marks its stage when it opens it) naming ``command``. Nothing else is touched
    (a symbolic link, another command's stage, a live one, a folder without a marker).
    Returns the folders removed."""
    out = Path(out)
    found = list(out.parent.glob(f".{glob.escape(out.name)}.partial-*"))
    if out.is_dir() and not out.is_symlink():
        found += out.glob(f"{_INSIDE_STAGE}*")
    removed = []
    for path in sorted(found):
        pid = path.name.rpartition("-")[2]
        if not pid.isdigit() or int(pid) == os.getpid() or _alive(int(pid)):
            continue
        if path.is_symlink() or not path.is_dir():
            continue
        marker = read_marker(path)
        if marker is None or marker.get("command") != command:
            continue
        shutil.rmtree(path, ignore_errors=True)
        removed.append(path)
    return removed


@contextmanager
def resumed_folder(out: str | Path, *, flag: str = "--out") -> Iterator[Path]:
    """An output folder that a command adds to in place (``sweep --resume``): checked as by
    :func:`check_output_folder` (an earlier output of the twin, or new) and refused when its
    marker names another command (a ``run`` folder is no ``sweep``'s), made, its symbolic
    links and special files removed (:func:`drop_links`: the command then writes only into
    its own files and folders), and marked again when the block ends, however it ends, with
    the earlier run id."""
    out = Path(out)
    earlier = check_output_folder(out, flag=flag)
    if earlier is not None and earlier.marker is not None \
            and earlier.marker.get("command") != _INVOCATION.command:
        raise _refuse("--resume", out, f"holds the output of `{earlier.marker.get('command', '?')}`, not of "
                                       f"`{_INVOCATION.command}`; expected a folder that `{_INVOCATION.command}` "
                                       "made (or another --out)")
    drop_links(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise _refuse(flag, out, f"cannot create the folder ({_why(err)})") from None
    marker = earlier.marker if earlier is not None else None
    try:
        yield out
    finally:
        with _signals_blocked():
            mark_folder(out, derived=marker.get("derived", []) if marker else (),
                        run_id=marker.get("run_id") if marker else None)


def drop_links(folder: str | Path) -> None:
    """Remove every symbolic link and every special file (FIFO, socket, device) below
    ``folder``, the link itself and never its target, so that what a command writes or reads
    there stays inside."""
    for root, dirs, names in os.walk(folder):
        for name in [*dirs, *names]:
            entry = Path(root) / name
            if entry.is_symlink() or not (entry.is_dir() or entry.is_file()):
                entry.unlink()
        dirs[:] = [d for d in dirs if (Path(root) / d).is_dir() and not (Path(root) / d).is_symlink()]


@contextmanager
def _signals_blocked() -> Iterator[None]:
    """Every signal that can be blocked waits until the block ends (then it is delivered,
    unless the caller had it blocked); outside the main thread the block runs as is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, signal.valid_signals())
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)


def _remove(entry: Path) -> None:
    if entry.is_dir() and not entry.is_symlink():
        shutil.rmtree(entry)
    else:
        entry.unlink()


def _fill_in_place(stage: Path, out: Path) -> None:
    """An empty folder or a mount point keeps its place: the earlier output's entries are
    removed and the staged ones moved up (renames inside one file system)."""
    for entry in out.iterdir():
        if entry != stage:
            _remove(entry)
    for entry in stage.iterdir():
        os.replace(entry, out / entry.name)
    stage.rmdir()


def _swap_in(stage: Path, out: Path) -> None:
    """Put ``stage`` in the place of ``out``: two renames in one parent folder, then the old
    folder is removed."""
    old = out.parent / f".{out.name}.old-{os.getpid()}"
    if out.is_dir():
        os.replace(out, old)
    os.replace(stage, out)
    shutil.rmtree(old, ignore_errors=True)
