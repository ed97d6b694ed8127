"""The one small hierarchy of quadopt's errors.

Every error names the field, the value that was given and what was expected, so that a user can
fix their input without reading the source.
"""

from __future__ import annotations


class QuadoptError(Exception):
    """Base of every error quadopt raises on purpose."""


class InvalidInput(QuadoptError, ValueError):
    """A value given to quadopt is not what the field expects.

    Parameters
    ----------
    field : str
        Name of the field, e.g. ``"FourierPrimitive.omega"`` or ``"primitive.a[2]"``.
    value : object
        The offending value (shown with ``repr``, shortened when long).
    expected : str
        What the field expects, in words ("a finite number > 0").
    """

    def __init__(self, field: str, value: object, expected: str):
        self.field = field
        self.value = value
        self.expected = expected
        super().__init__(f"{field} = {_short_repr(value)}: expected {expected}")


class ProblemFileError(QuadoptError, ValueError):
    """A problem file is malformed; the message names the file and the key path."""

    def __init__(self, path: object, key: str, message: str):
        self.path = str(path)
        self.key = key
        super().__init__(f"{self.path}: {key}: {message}" if key else f"{self.path}: {message}")


class AudioError(QuadoptError, ValueError):
    """A song cannot be analysed (missing, empty, silent, not audio, an unsupported format, or the
    ``music`` extra is not installed); the message names the file and what was expected."""

    def __init__(self, path: object, message: str):
        self.path = str(path)
        # a path with control characters (a newline typed into a file name) is shown escaped, so the
        # message stays one line
        shown = self.path if self.path.isprintable() else repr(self.path)
        super().__init__(f"{shown}: {message}")


class SolverFailed(QuadoptError, RuntimeError):
    """An optimiser did not reach a certified answer; the message says what it reported."""


def _short_repr(value: object, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
