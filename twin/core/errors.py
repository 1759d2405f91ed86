"""Domain errors of the twin; each subclasses a built-in so callers can catch it."""

from __future__ import annotations

__all__ = ["one_line", "ScenarioError", "KeyedError", "NonFiniteStateError", "CallbackSequenceError", "OutputError",
           "ControllerError"]


_LINE_BREAKS = {c: repr(chr(c))[1:-1] for c in (0x0A, 0x0B, 0x0C, 0x0D, 0x1C, 0x1D, 0x1E, 0x85, 0x2028, 0x2029)}


def one_line(text: str) -> str:
    """``text`` with every character that breaks a line shown as its escape (``\\n``)."""
    return text.translate(_LINE_BREAKS)


class ScenarioError(ValueError):
    """A scenario file that cannot be used: ``str(err)`` is one line naming file, key path
    and what was expected."""

    def __init__(self, source: str, key: str, expected: str) -> None:
        self.source, self.key, self.expected = source, key, expected
        where = f"{source}: {key}" if key else source
        super().__init__(one_line(f"{where}: {expected}"))


class KeyedError(ValueError):
    """Raised inside pydantic validators: carries the key path below the model being
    validated, which :func:`twin.config.scenario.validation_error` joins to the model's path."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(message)
        self.key, self.message = key, message


class OutputError(OSError):
    """An output folder or file that cannot be written (``str(err)`` is one line naming the
    ``--out`` path and what was expected); raised before the simulation starts."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message

    def __str__(self) -> str:
        return self.message


class NonFiniteStateError(FloatingPointError):
    """The simulated state or a controller output became NaN or infinite."""


class CallbackSequenceError(RuntimeError):
    """The control callback was called out of the physics step sequence."""


class ControllerError(RuntimeError):
    """A user's controller (a Python law, a policy) raised during a run; ``str(err)`` is one
    line naming the law, the exception and the time."""
