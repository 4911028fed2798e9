"""What a claim is, what its check returns, and how the claims are evaluated."""

from __future__ import annotations

import functools
import textwrap
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

HOLDS = "holds"
FAILS = "does not hold"
NOT_COMPARABLE = "not comparable"
VERDICTS = (HOLDS, FAILS, NOT_COMPARABLE)


@dataclass(frozen=True)
class Verdict:
    """The outcome of one claim's check.

    Attributes
    ----------
    verdict : str
        :data:`HOLDS`, :data:`FAILS` or :data:`NOT_COMPARABLE`.
    measured : str
        This project's numbers the verdict rests on, short.
    reason : str
        One line: why the criterion is met or not.
    evidence_rows : tuple of dict
        The rows of the measured table that contradict the statement (or, for a claim that
        holds, none); shown in the report beside links to the figure and the CSV.
    evidence_table : str
        Which table ``evidence_rows`` come from (``"stiffness"``, ``"bode"``, ...).
    values : dict
        The numbers, for ``claims.json``.
    """

    verdict: str
    measured: str
    reason: str
    evidence_rows: tuple[dict, ...] = ()
    evidence_table: str = ""
    values: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict must be one of {VERDICTS}, got {self.verdict!r}")


class NotComparableError(Exception):
    """Raised inside a check when the tables cannot decide the claim.

    Parameters
    ----------
    reason : str
        Why (becomes :attr:`Verdict.reason`).
    """

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def not_measured(what: str) -> NotComparableError:
    """The exception for a table that lacks what a check needs.

    Parameters
    ----------
    what : str
        What is missing, e.g. ``"Bode gain of PI-1"``.

    Returns
    -------
    NotComparableError
        With the reason ``"not measured in this run: <what>"``.
    """
    return NotComparableError(f"not measured in this run: {what}")


def check(fn: Callable[..., Verdict]) -> Callable[..., Verdict]:
    """Decorator of a check: a :class:`NotComparableError` raised inside becomes the verdict.

    Parameters
    ----------
    fn : callable
        The check, returning a :class:`Verdict`.

    Returns
    -------
    callable
        The same check, never raising :class:`NotComparableError`.
    """

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Verdict:
        try:
            return fn(*args, **kwargs)
        except NotComparableError as exc:
            return Verdict(NOT_COMPARABLE, "-", exc.reason)

    return wrapper


def holds(measured: str, reason: str, **values: Any) -> Verdict:
    """A verdict "holds".

    Parameters
    ----------
    measured, reason : str
        As in :class:`Verdict`.
    **values
        The numbers for ``claims.json``.

    Returns
    -------
    Verdict
    """
    return Verdict(HOLDS, measured, reason, values=values)


def fails(
    measured: str, reason: str, rows: Iterable[dict] = (), table: str = "", **values: Any
) -> Verdict:
    """A verdict "does not hold" with the rows that contradict the statement.

    Parameters
    ----------
    measured, reason : str
        As in :class:`Verdict`.
    rows : iterable of dict
        The evidence rows.
    table : str
        The table they come from.
    **values
        The numbers for ``claims.json``.

    Returns
    -------
    Verdict
    """
    return Verdict(FAILS, measured, reason, tuple(rows), table, values=values)


@dataclass
class Measured:
    """The measured tables the checks read (package docstring); None = not measured."""

    table2: list[dict] | None = None
    tracking: dict[str, dict] | None = None
    stiffness: list[dict] | None = None
    bode: list[dict] | None = None
    stiffness_traces: list[dict] | None = None
    bode_traces: list[dict] | None = None
    peak: dict | None = None
    bode_amplitude: list[dict] | None = None
    bode_high_speed: list[dict] | None = None
    motor: dict | None = None


@dataclass(frozen=True)
class Claim:
    """One statement of the paper and how it is checked.

    Attributes
    ----------
    id : str
        ``"C1"``, ``"C2"``, ... in the paper's order.
    slug : str
        Stable short name (file anchors, tests).
    section : str
        Where in the paper (``"III"``, ``"V-A"``, ...).
    figures : str
        The paper's table or figures the statement is about.
    statement : str
        The statement, short, in this project's words.
    quote : str
        The paper's words.
    criterion : str
        The criterion, in words (the numbers are in :mod:`.criteria`).
    needs : tuple of str
        The :class:`Measured` fields the check reads; if one is None the claim is
        "not comparable".
    check : callable
        ``check(*needs, *optional) -> Verdict``.
    artifacts : tuple of Path
        The files that show the evidence, relative to the output folder
        (:mod:`pmsmlab.report.layout`).
    optional : tuple of str
        :class:`Measured` fields passed after ``needs`` (None when not measured); they
        explain a verdict without deciding it.
    explain : callable, optional
        ``explain(verdict.values) -> list of str``: notes the report shows with the
        evidence of a claim that does not hold.
    """

    id: str
    slug: str
    section: str
    figures: str
    statement: str
    quote: str
    criterion: str
    needs: tuple[str, ...]
    check: Callable[..., Verdict]
    artifacts: tuple[Path, ...] = ()
    optional: tuple[str, ...] = ()
    explain: Callable[[dict], list[str]] | None = None

    def notes(self, verdict: Verdict) -> list[str]:
        """The explanatory notes of ``verdict`` (empty without :attr:`explain`).

        Parameters
        ----------
        verdict : Verdict
            This claim's verdict.

        Returns
        -------
        list of str
        """
        return self.explain(verdict.values) if self.explain is not None else []


@dataclass(frozen=True)
class ClaimResult:
    """A claim with its verdict."""

    claim: Claim
    verdict: Verdict

    def row(self) -> dict[str, str]:
        """The ``claims.csv`` row (text)."""
        c, v = self.claim, self.verdict
        return {
            "id": c.id,
            "slug": c.slug,
            "section": c.section,
            "figures": c.figures,
            "statement": c.statement,
            "quote": c.quote,
            "criterion": c.criterion,
            "measured": v.measured,
            "verdict": v.verdict,
            "reason": v.reason,
        }


def evaluate(measured: Measured, claims: Sequence[Claim] | None = None) -> list[ClaimResult]:
    """Check every claim on ``measured``.

    Parameters
    ----------
    measured : Measured
        The tables.
    claims : sequence of Claim, optional
        The claims (default: all of :data:`pmsmlab.report.claims.CLAIMS`).

    Returns
    -------
    list of ClaimResult
        In the order of ``claims``; a claim whose tables are missing is "not comparable".
    """
    if claims is None:
        from pmsmlab.report.claims.catalogue import CLAIMS

        claims = CLAIMS
    out = []
    for c in claims:
        missing = [n for n in c.needs if getattr(measured, n) is None]
        if missing:
            v = Verdict(NOT_COMPARABLE, "-", f"not measured in this run: {', '.join(missing)}")
        else:
            v = c.check(*(getattr(measured, n) for n in (*c.needs, *c.optional)))
        out.append(ClaimResult(c, v))
    return out


def counts(results: Iterable[ClaimResult]) -> dict[str, int]:
    """How many claims hold, do not hold, are not comparable.

    Parameters
    ----------
    results : iterable of ClaimResult
        The verdicts.

    Returns
    -------
    dict
        ``{verdict: count}`` for every one of :data:`VERDICTS`.
    """
    out = dict.fromkeys(VERDICTS, 0)
    for r in results:
        out[r.verdict.verdict] += 1
    return out


def format_claims(results: Sequence[ClaimResult], width: int = 100) -> str:
    """The claims as a plain-text table for the terminal.

    Parameters
    ----------
    results : sequence of ClaimResult
        The verdicts.
    width : int
        Line width of the wrapped measured numbers and reasons.

    Returns
    -------
    str
        Id, verdict and statement per claim, then the measured numbers and the reason
        indented on the following lines, and the counts.
    """
    lines = [f"{'id':<4} {'verdict':<15} statement", f"{'-' * 4} {'-' * 15} {'-' * 60}"]
    indent = " " * 21
    for r in results:
        c, v = r.claim, r.verdict
        lines.append(f"{c.id:<4} {v.verdict:<15} {c.statement} [{c.figures}]")
        for label, text in (("measured", v.measured), ("reason", v.reason)):
            lines.extend(
                textwrap.wrap(
                    f"{label}: {text}",
                    width=width,
                    initial_indent=indent,
                    subsequent_indent=indent + "  ",
                    break_on_hyphens=False,
                )
                or [indent]
            )
    n = counts(results)
    lines.append(f"{n[HOLDS]} hold, {n[FAILS]} do not hold, {n[NOT_COMPARABLE]} not comparable")
    return "\n".join(lines)
