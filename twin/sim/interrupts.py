"""SIGINT and SIGTERM as one interruption, and sections that a signal must not cut.

``timeout`` and process supervisors stop a program with SIGTERM, a user with Ctrl-C
(SIGINT). :func:`install` makes both raise :class:`Interrupted` (a ``KeyboardInterrupt``),
so the run loop stops the same way for both and keeps what it recorded. :func:`held`
marks a section that must finish (writing the outputs, replacing the folder): a signal
arriving in it is only noted, and the section asks :meth:`Held.signum` afterwards.
The exit status of an interrupted command is ``128 + signal number`` (130, 143).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["Interrupted", "install", "held", "Held", "last_signal", "exit_status", "SIGNALS"]

SIGNALS = (signal.SIGINT, signal.SIGTERM)
_last: list[int] = []


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM received (``signum``)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise(signum: int, _frame) -> None:
    _last.append(signum)
    raise Interrupted(signum)


def install() -> None:
    """SIGINT and SIGTERM raise :class:`Interrupted` in the main thread (CLI entry)."""
    if threading.current_thread() is threading.main_thread():
        for s in SIGNALS:
            signal.signal(s, _raise)


def last_signal() -> int | None:
    """The last SIGINT/SIGTERM received in this process (``None``: none)."""
    return _last[-1] if _last else None


def exit_status(default: int = signal.SIGINT) -> int:
    """128 + the last signal received (130 for SIGINT, 143 for SIGTERM)."""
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
    """A section that SIGINT/SIGTERM do not interrupt: a signal arriving in it is noted
    (``Held.signum``, :func:`last_signal`) and the previous handlers are back afterwards;
    with ``redeliver`` the signal is then raised again for them (a worker process still
    stops, once its files are complete). Outside the main thread signals cannot be
    handled: the block runs as is."""
    state = Held()
    if threading.current_thread() is not threading.main_thread():
        yield state
        return

    def note(signum: int, _frame) -> None:
        _last.append(signum)
        state.received.append(signum)

    previous = {s: signal.signal(s, note) for s in SIGNALS}
    try:
        yield state
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
    if redeliver and state.signum is not None:
        signal.raise_signal(state.signum)
