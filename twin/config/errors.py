"""Domain errors of the twin; each subclasses a built-in so callers can catch it."""

from __future__ import annotations

__all__ = ["ScenarioError", "NonFiniteStateError", "CallbackSequenceError", "ControllerError"]


class ScenarioError(ValueError):
    """A scenario file that cannot be used: ``str(err)`` is one line naming file, key path
    and what was expected."""

    def __init__(self, source: str, key: str, expected: str) -> None:
        self.source, self.key, self.expected = source, key, expected
        where = f"{source}: {key}" if key else source
        super().__init__(f"{where}: {expected}")


class NonFiniteStateError(FloatingPointError):
    """The simulated state or a controller output became NaN or infinite."""


class CallbackSequenceError(RuntimeError):
    """The control callback was called out of the physics step sequence."""


class ControllerError(RuntimeError):
    """A user's controller (a Python law, a policy) raised during a run; ``str(err)`` is one
    line naming the law, the exception and the time."""
