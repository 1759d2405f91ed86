"""MuJoCo's warnings during a run: captured, summarised in one line, and used to cut the
recording where the state diverged.

Left alone, MuJoCo prints each warning and appends it to ``MUJOCO_LOG.TXT`` in the
working directory. On a bad acceleration (``mjWARN_BADQACC``, "Nan, Inf or huge value in
QACC ... Time = t.") it also resets the data, so the run goes on from the initial
state with ``mjData.time`` reset to 0: the rows recorded after that are no part of the
run, and neither are the warnings after it: a run's line counts the warnings up to and
including the first bad-state one. :class:`WarningCapture` installs ``mju_user_warning``
for a run (nothing printed, no file), keeps the first message, its simulated time and the
count, and :meth:`WarningCapture.settle` turns a run that hit one into ``status =
"failed"`` with the recording cut after the last tick before the divergence and the error
naming the divergence time. Runs stepped together on ``mujoco.batch`` share one capture
(MuJoCo has one warning handler per process): :mod:`twin.sim.batch` attributes each bad
state to its run by time (:meth:`WarningCapture.divergence_in`) and reports the rest as
the batch's (:meth:`WarningCapture.unattributed`).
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
        self.count = 0  # warnings up to and including the first bad-state one
        self.first: str | None = None
        self.diverged_at: float | None = None  # simulated s of the first bad-state warning
        self.total = 0  # every warning received
        self.events: list[tuple[float, str, bool]] = []  # (simulated s, message, bad state?), first 10,000
        self._previous = None

    def _on_warning(self, message: str) -> None:
        text = " ".join(str(message).split())
        bad = any(k in text for k in _DIVERGED)
        match = _TIME.search(text)
        t = float(match.group(1).rstrip(".")) if match else float("nan")
        self.total += 1
        if len(self.events) < 10_000:
            self.events.append((t, text, bad))
        if self.diverged_at is not None:
            return  # after MuJoCo's reset: no part of the run
        self.count += 1
        if self.first is None:
            self.first = text
        if bad:
            self.diverged_at = t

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
        message = next((e[1] for e in self.events if e[2]), self.first)
        return diverged(result, self.diverged_at, message)

    def divergence_in(self, since: int, t0: float, t1: float) -> tuple[float, str] | None:
        """The one bad-state warning (time, message) among ``events[since:]`` with a time in
        [t0, t1] (several runs of a batch may share it); None if none or ambiguous."""
        found = {(e[0], e[1]) for e in self.events[since:] if e[2] and t0 - 1e-9 <= e[0] <= t1 + 1e-9}
        return found.pop() if len(found) == 1 else None

    def unattributed(self, attributed: set[tuple[float, str]], n_runs: int) -> str | None:
        """One line for the warnings of ``n_runs`` runs stepped together that are not the
        ``attributed`` bad states (time, message) of single runs; None if there are none."""
        rest = [e for e in self.events if not (e[2] and (e[0], e[1]) in attributed)]
        count = len(rest) + self.total - len(self.events)  # the events kept are the first 10,000
        if not count:
            return None
        first = rest[0][1] if rest else "(beyond the first 10,000)"
        return (f"MuJoCo, in one of the {n_runs} runs stepped with this one: {first} "
                f"({count} warning{'s' if count > 1 else ''} not attributable to a run)")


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
