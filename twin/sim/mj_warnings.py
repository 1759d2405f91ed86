"""MuJoCo's warnings during a run: captured, summarised in one line, and used to cut the
recording where the state diverged.

Left alone, MuJoCo prints each warning and appends it to ``MUJOCO_LOG.TXT`` in the
working directory. On a bad acceleration (``mjWARN_BADQACC``, "Nan, Inf or huge value in
QACC ... Time = t.") it also resets the data, so the run goes on from the initial
state with ``mjData.time`` reset to 0: the rows recorded after that are no part of the
run. :class:`WarningCapture` installs ``mju_user_warning`` for a run (nothing printed,
no file), keeps the first message, its simulated time and the count, and
:meth:`WarningCapture.settle` turns a run that hit one into ``status = "failed"`` with
the recording cut after the last tick before the divergence and the error naming the
divergence time.
"""

from __future__ import annotations

import re

import mujoco

__all__ = ["WarningCapture", "diverged"]

_TIME = re.compile(r"Time = (-?[0-9.eE+-]+)")
_DIVERGED = ("QACC", "QPOS", "QVEL")  # mjWARN_BADQACC/QPOS/QVEL: the state was reset


class WarningCapture:
    """MuJoCo warnings of one run (install, run, uninstall, settle)."""

    def __init__(self) -> None:
        self.count = 0
        self.first: str | None = None
        self.diverged_at: float | None = None  # simulated s of the first bad-state warning
        self.events: list[tuple[float, str]] = []  # (simulated s, message) of bad-state warnings
        self._previous = None

    def _on_warning(self, message: str) -> None:
        self.count += 1
        if self.first is None:
            self.first = " ".join(str(message).split())
        if any(k in message for k in _DIVERGED):
            match = _TIME.search(message)
            t = float(match.group(1).rstrip(".")) if match else float("nan")
            if self.diverged_at is None:
                self.diverged_at = t
            if len(self.events) < 10_000:
                self.events.append((t, " ".join(str(message).split())))

    def install(self) -> "WarningCapture":
        self._previous = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(self._on_warning)
        return self

    def uninstall(self) -> None:
        mujoco.set_mju_user_warning(self._previous)

    def summary(self) -> str | None:
        """One line: the first warning and how many there were (None: no warning)."""
        if not self.count:
            return None
        more = f" ({self.count} warnings in all)" if self.count > 1 else ""
        return f"MuJoCo: {self.first}{more}"

    def settle(self, result):
        """``result`` (a RunResult) with the divergence applied: recording cut after the
        last tick at or before the divergence time, status ``failed``, the error naming the
        time; the summary line in ``result.warnings``."""
        result.warnings = self.summary()
        if self.diverged_at is None:
            return result
        return diverged(result, self.diverged_at, self.events[0][1] if self.events else self.first)

    def divergence_in(self, since: int, t0: float, t1: float) -> tuple[float, str] | None:
        """The one bad-state warning (time, message) among ``events[since:]`` with a time in
        [t0, t1] (several runs of a batch may share it); None if none or ambiguous."""
        found = {e for e in self.events[since:] if t0 - 1e-9 <= e[0] <= t1 + 1e-9}
        return found.pop() if len(found) == 1 else None


def diverged(result, t_bad: float, message: str | None):
    """``result`` cut after the last tick at or before ``t_bad`` (s; the state was finite up
    to that step), status ``failed`` and an error naming the time and MuJoCo's message."""
    rec, period = result.recording, result.scenario.control_period
    if t_bad == t_bad:
        rec.n = max(0, min(rec.n, int(t_bad / period + 1e-9) + 1))
    result.status = "failed"
    when = f"t = {t_bad:.4f} s" if t_bad == t_bad else "an unknown time"
    result.error = f"non-finite state at {when} ({message})"
    return result
