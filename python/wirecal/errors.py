"""wirecal's errors as exceptions: one class per kind of failure.

Every exception wirecal raises is a :class:`WirecalError`; ``str(e)`` is the
sentence the command line prints (file, place, what was wrong and what was
expected). Its attributes tell a script what to do about it:

- ``kind``: wirecal's error kind (``"Input"``, ``"Unidentifiable"``, ...),
- ``exit_code``: the code ``wirecal`` exits with for it (README, "Exit codes"),
- ``file``, ``place``: the file and the place in it (a key, a line and
  column, an argument's name), or None,
- ``message``: what was wrong, without file and place,
- ``report``: for :class:`CheckError` and :class:`NotConvergedError` from
  :func:`wirecal.run`, the report the run wrote (its outputs stand); else None.
"""

from __future__ import annotations

from typing import Any, Optional


class WirecalError(Exception):
    """A failure wirecal reports: ``str(e)`` is its sentence."""

    def __init__(
        self,
        text: str,
        kind: str = "Usage",
        exit_code: int = 70,
        file: Optional[str] = None,
        place: Optional[str] = None,
        message: Optional[str] = None,
    ) -> None:
        super().__init__(text)
        self.kind = kind
        self.exit_code = exit_code
        self.file = file
        self.place = place
        self.message = text if message is None else message
        self.report: Optional[Any] = None


class InputError(WirecalError, ValueError):
    """Bad input: a value, a name, an array's shape or a file's content is
    not what was expected (exit code 2)."""


class InfeasibleError(WirecalError, ValueError):
    """What was asked cannot be done physically: a target out of reach, a
    layout that does not fit (exit code 2)."""


class UnidentifiableError(WirecalError):
    """The data cannot identify the model: too few poses or readings, no
    parameter to estimate, no pose measured (exit code 4)."""


class NotConvergedError(WirecalError):
    """An estimator reached its iteration cap; a run's outputs stand (exit code 3)."""


class CheckError(WirecalError):
    """``check=True``: an expectation of the scenario was missed; the run's
    outputs stand, ``report`` holds its report (exit code 1)."""


class FileError(WirecalError, OSError):
    """A file could not be read or written (missing, unreadable, no space) (exit code 5)."""


class OutputError(WirecalError):
    """An output could not be encoded or written (exit code 5)."""


class LogError(WirecalError):
    """A log that cannot be replayed: no run metadata, an unsupported
    version, a missing channel (exit code 6)."""


class InternalError(WirecalError):
    """wirecal's own fault, an invariant broken: please report it (exit code 70)."""


__all__ = [
    "WirecalError",
    "InputError",
    "InfeasibleError",
    "UnidentifiableError",
    "NotConvergedError",
    "CheckError",
    "FileError",
    "OutputError",
    "LogError",
    "InternalError",
]
