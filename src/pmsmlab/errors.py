"""Exceptions that carry a one-line message for the user.

The command line turns a :class:`PmsmlabError` into one line on stderr and exit status 2;
everything else is a bug and keeps its traceback.
"""

from __future__ import annotations


class PmsmlabError(Exception):
    """A user error: bad input, bad file or bad option value (exit status 2)."""


class ParameterError(PmsmlabError, ValueError):
    """A parameter failed validation.

    Parameters
    ----------
    field : str
        Name of the offending field, e.g. ``"motor.R"``.
    reason : str
        Why the value is refused, e.g. ``"must be > 0, got -1"``.
    """

    def __init__(self, field: str, reason: str) -> None:
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}")


class SimulationDiverged(PmsmlabError):  # noqa: N818 - reads as a state, like StopIteration
    """The simulation produced NaN or tripped a current limit.

    The partial result up to the trip is kept in :attr:`result`.
    """

    def __init__(self, message: str, result: object | None = None) -> None:
        super().__init__(message)
        self.result = result


class PmsmlabWarning(UserWarning):
    """Something the user should know about a run that still goes ahead (one line on stderr
    from the command line, ``pmsmlab: warning: ...``)."""


class RunInterrupted(KeyboardInterrupt):  # noqa: N818 - it is a KeyboardInterrupt
    """Ctrl-C during a simulation; the run up to then is kept in :attr:`result`.

    Parameters
    ----------
    message : str
        When the run stopped.
    result : object, optional
        The partial :class:`~pmsmlab.engine.result.SimulationResult`.
    """

    def __init__(self, message: str, result: object | None = None) -> None:
        super().__init__(message)
        self.result = result
