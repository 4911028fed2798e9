"""A study's time and memory, estimated before it starts.

Every study (robustness, the switching-frequency study, and any new one) describes its work
as a :class:`StudyBudget` before it allocates anything: its executor points, the CPU time of
one point and the memory the parent holds per point (the points, their outcomes and the
result rows) plus what each running point needs. :meth:`StudyBudget.check` refuses a study
whose memory estimate exceeds the engine's limit (``PMSMLAB_MEMORY_LIMIT``, else half the
RAM: :func:`pmsmlab.engine.budget.memory_limit`) with the estimate in the message;
:meth:`StudyBudget.text` is the line a study prints before it starts. While it runs, the
executor's progress bar (tqdm) shows the points done and the time left.

The time is ``points × cpu_s_per_point / workers``: an estimate from the per-point cost the
study states (measured on the reference machine by its benchmark), not a promise; the
progress bar replaces it with the measured rate as soon as points finish.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass

from pmsmlab.engine.budget import check_memory, gib


def duration(seconds: float) -> str:
    """``seconds`` in the largest unit that keeps the number readable.

    Parameters
    ----------
    seconds : float
        A duration (s).

    Returns
    -------
    str
        ``"12 s"``, ``"3.4 min"``, ``"2.1 h"``, ``"5.3 days"`` or ``"3.2 years"``.
    """
    for unit, size in (("years", 365.25 * 86400), ("days", 86400), ("h", 3600), ("min", 60)):
        if seconds >= 2 * size:
            return f"{seconds / size:.2g} {unit}"
    return f"{seconds:.2g} s" if seconds < 10 else f"{seconds:.0f} s"


def workers_of(executor: str, workers: int | None) -> int:
    """Points computed at once by ``executor`` (``"serial"``: one; else ``workers`` or
    the cores).

    Parameters
    ----------
    executor : str
        As for :func:`pmsmlab.analysis.executor.run_points`.
    workers : int, optional
        Worker processes.
    """
    if executor == "serial":
        return 1
    return max(1, workers or os.cpu_count() or 1)


@dataclass(frozen=True)
class StudyBudget:
    """What a study will cost (module docstring).

    Attributes
    ----------
    name : str
        The study (``"robustness"``).
    what : str
        Its size in words (``"1000 drawn plants x 2 delays x 3 controllers"``).
    points : int
        Executor points.
    cpu_s_per_point : float
        CPU time of one point (s).
    parent_bytes_per_point : float
        Memory this process holds per point until the study ends (bytes).
    worker_bytes : float
        Peak memory of one running point (bytes).
    workers : int
        Points run at once.
    field : str
        The setting a refusal names (``"--draws"``).
    remedy : str
        What the user can change.
    """

    name: str
    what: str
    points: int
    cpu_s_per_point: float
    parent_bytes_per_point: float
    worker_bytes: float
    workers: int
    field: str
    remedy: str

    @property
    def seconds(self) -> float:
        """Estimated wall time (s)."""
        return self.points * self.cpu_s_per_point / self.workers

    @property
    def memory(self) -> float:
        """Estimated peak memory (bytes)."""
        return self.points * self.parent_bytes_per_point + self.workers * self.worker_bytes

    def text(self) -> str:
        """The estimate in one line."""
        return (
            f"{self.name}: {self.what} ({self.points} points): about "
            f"{duration(self.seconds)} on {self.workers} "
            f"{'worker' if self.workers == 1 else 'workers'} and {gib(self.memory)} of memory "
            "(estimated; the progress bar shows the measured rate)"
        )

    def check(self) -> None:
        """Refuse the study if its memory estimate exceeds the limit.

        Raises
        ------
        ParameterError
            Naming :attr:`field`, with the estimated memory and time.
        """
        check_memory(
            self.memory,
            f"the {self.name} study ({self.what}: {self.points} points, about "
            f"{duration(self.seconds)} on {self.workers} workers)",
            self.remedy,
            field=self.field,
        )

    def start(self, progress: bool) -> None:
        """:meth:`check`, then (``progress``) the estimate line on stderr.

        Parameters
        ----------
        progress : bool
            Print the estimate (a study's progress output).
        """
        self.check()
        if progress:
            print(self.text(), file=sys.stderr, flush=True)
