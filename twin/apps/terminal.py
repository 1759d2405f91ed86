"""The command's standard streams: closed ones reopened, a failing stdout known as such.

* :func:`open_standard_streams`: a closed stdin, stdout or stderr (``2>&-``) is reopened on
  ``/dev/null`` before anything else opens a file, so that no file the twin writes takes
  its number and no message meant for stderr lands on stdout.
* :class:`TerminalOutput` wraps ``sys.stdout``: a write or flush that fails raises
  :class:`StdoutError` (``broken_pipe``: the reader went away, ``| head -1``; otherwise a
  full disk, ``>/dev/full``), which the CLI reports as the terminal output's, not as an
  input's. Its writes handle a closed pipe themselves (SIGPIPE is ignored meanwhile).
* :func:`silence_stdout`: stdout on ``/dev/null`` from now on, so that Python's final
  flush at exit does not fail again.
"""

from __future__ import annotations

import contextlib
import errno
import os
import sys
from typing import TextIO

from twin.sim import interrupts

__all__ = ["StdoutError", "TerminalOutput", "open_standard_streams", "silence_stdout"]


class StdoutError(OSError):
    """stdout could not take the command's output."""

    @property
    def broken_pipe(self) -> bool:
        return self.errno == errno.EPIPE


class TerminalOutput:
    """``sys.stdout`` whose failures raise :class:`StdoutError` (module docstring)."""

    def __init__(self, stream: TextIO) -> None:
        self._stream = stream

    def _guarded(self, call, *args):
        with interrupts.pipe_errors_handled():
            try:
                return call(*args)
            except OSError as err:
                raise StdoutError(err.errno, err.strerror or str(err)) from None

    def write(self, text: str) -> int:
        return self._guarded(self._stream.write, text)

    def flush(self) -> None:
        self._guarded(self._stream.flush)

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def open_standard_streams() -> None:
    """Reopen a closed fd 0, 1 or 2 on /dev/null (module docstring); wrap stdout."""
    for fd, name, mode in ((0, "stdin", "r"), (1, "stdout", "w"), (2, "stderr", "w")):
        try:
            os.fstat(fd)
        except OSError:
            devnull = os.open(os.devnull, os.O_RDONLY if fd == 0 else os.O_WRONLY)
            if devnull != fd:
                os.dup2(devnull, fd)
                os.close(devnull)
            setattr(sys, name, open(fd, mode, closefd=False))
    if not isinstance(sys.stdout, TerminalOutput):
        sys.stdout = TerminalOutput(sys.stdout)


def silence_stdout() -> None:
    """stdout on /dev/null from now on (what is still buffered goes there too)."""
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
