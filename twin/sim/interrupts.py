"""Terminating signals as one interruption, and sections that a signal must not cut.

``timeout`` and process supervisors stop a program with SIGTERM, a user with Ctrl-C
(SIGINT), a closed terminal with SIGHUP, a CPU limit with SIGXCPU, a broken pipe with
SIGPIPE. :func:`install` makes every one of :data:`SIGNALS` raise :class:`Interrupted`
(a ``KeyboardInterrupt``), so the run loop stops the same way for all of them and keeps
what it recorded. :func:`held` marks a section that must finish (writing the outputs,
replacing the folder): a signal arriving in it is only noted, and the section asks
:meth:`Held.signum` afterwards. The exit status of an interrupted command is
``128 + signal number`` (130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP, 141 for SIGPIPE).

SIGPIPE is special: the kernel sends it to a process that writes to a pipe nobody reads
(``aero2-twin run ... | head -1``), and code that writes to pipes and sockets it may
find closed (worker pipes, the viewer's connections) handles the error itself: it runs
inside :func:`pipe_errors_handled`, or the command is installed with ``pipe=False``.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["Interrupted", "install", "restore", "held", "Held", "last_signal", "exit_status", "SIGNALS",
           "pipe_errors_handled", "worker_defaults", "interrupted_at"]

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGUSR1, signal.SIGUSR2, signal.SIGALRM,
           signal.SIGPIPE, signal.SIGXCPU)
"""The signals that end the process unless caught; each ends a command as an interruption."""
_last: list[int] = []


class Interrupted(KeyboardInterrupt):
    """One of :data:`SIGNALS` received (``signum``)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise(signum: int, _frame) -> None:
    _last.append(signum)
    raise Interrupted(signum)


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


Handlers = dict[int, object]


def install(*, pipe: bool = True) -> Handlers:
    """Every one of :data:`SIGNALS` raises :class:`Interrupted` in the main thread (a CLI
    command starts: the signals received so far are forgotten); ``pipe=False`` leaves
    SIGPIPE ignored (Python's default: a write to a closed pipe or socket raises
    ``BrokenPipeError`` where it happens), for a server. Returns the handlers it replaced,
    for :func:`restore`."""
    if not _main_thread():
        return {}
    _last.clear()
    return {s: signal.signal(s, _raise if s != signal.SIGPIPE or pipe else signal.SIG_IGN) for s in SIGNALS}


def restore(previous: Handlers) -> None:
    """The handlers :func:`install` replaced, back (a command run in-process has ended)."""
    for s, handler in previous.items():
        signal.signal(s, handler)


def worker_defaults() -> None:
    """A worker process of a pool: SIGINT ignored (Ctrl-C is the parent's, which stops the
    workers), the other signals back to their defaults (SIGPIPE ignored, as Python starts)
    and unblocked, so that stopping a worker works."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    others = [s for s in SIGNALS if s != signal.SIGINT]
    for s in others:
        signal.signal(s, signal.SIG_IGN if s == signal.SIGPIPE else signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, others)


@contextmanager
def pipe_errors_handled() -> Iterator[None]:
    """A section whose writes to pipes handle a closed reader themselves (``BrokenPipeError``):
    SIGPIPE is ignored in it (main thread only; elsewhere the block runs as is)."""
    if not _main_thread():
        yield
        return
    previous = signal.signal(signal.SIGPIPE, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGPIPE, previous)


def last_signal() -> int | None:
    """The last of :data:`SIGNALS` received in this process (``None``: none)."""
    return _last[-1] if _last else None


def interrupted_at(reached_s: float, duration_s: float) -> str:
    """The error of a run stopped by the last signal: ``interrupted by SIGINT at t = 12.345 s of 600 s``."""
    signum = last_signal()
    name = signal.Signals(signum).name if signum else "SIGINT"
    return f"interrupted by {name} at t = {reached_s:.3f} s of {duration_s:g} s"


def exit_status(default: int = signal.SIGINT) -> int:
    """128 + the last signal received (130 for SIGINT, 143 for SIGTERM, ...)."""
    return 128 + int(last_signal() or default)


class Held:
    """What arrived during a :func:`held` section."""

    def __init__(self) -> None:
        self.received: list[int] = []

    @property
    def signum(self) -> int | None:
        return self.received[0] if self.received else None


@contextmanager
def held(*, redeliver: bool = True) -> Iterator[Held]:
    """A section that :data:`SIGNALS` do not interrupt: a signal arriving in it is noted
    (``Held.signum``, :func:`last_signal`) and the previous handlers are back afterwards;
    with ``redeliver`` the signal is then raised again for them (a worker process still
    stops, once its files are complete). Outside the main thread signals cannot be
    handled: the block runs as is."""
    state = Held()
    if not _main_thread():
        yield state
        return

    def note(signum: int, _frame) -> None:
        _last.append(signum)
        state.received.append(signum)

    previous = {s: signal.signal(s, note) for s in SIGNALS if signal.getsignal(s) is not signal.SIG_IGN}
    try:
        yield state
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
    if redeliver and state.signum is not None:
        signal.raise_signal(state.signum)
