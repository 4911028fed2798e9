"""The study model: what every study (the reproduction, robustness, the switching-frequency
study, and any new one) states and how a statement is decided.

A study measures *tables* (any object: a dataclass of rows, a list of rows ...). Each of its
statements is one :class:`Claim`: the words, the criterion in words, and a *check*: a pure
function of the tables that returns a :class:`Verdict` — :data:`HOLDS`, :data:`FAILS` or
:data:`NOT_COMPARABLE` (the tables lack what the check needs) — with the numbers it looked at
and a one-line reason. :func:`evaluate` runs the checks and pairs each claim with its verdict
(:class:`ClaimResult`); the report builder (:mod:`pmsmlab.report.builder`) and the terminal
(:func:`format_claims`) show them the same way for every study. Nothing here simulates, so
every criterion can be unit-tested on small synthetic tables.

A missing value is written :data:`NOT_AVAILABLE` in every table and line a study prints
(:func:`number`); the CSV and JSON files keep ``nan`` and ``null``.
"""

from __future__ import annotations

import functools
import math
import textwrap
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

HOLDS = "holds"
FAILS = "does not hold"
NOT_COMPARABLE = "not comparable"
VERDICTS = (HOLDS, FAILS, NOT_COMPARABLE)
#: The one spelling of a value that is not available (not measured, not defined).
NOT_AVAILABLE = "-"


def number(x: Any, spec: str = ".4g") -> str:
    """A value for a table or a line of text: numbers by ``spec``, NaN and None as
    :data:`NOT_AVAILABLE`, anything else as ``str``.

    Parameters
    ----------
    x : object
        The value.
    spec : str
        Format of a finite number.
    """
    if x is None:
        return NOT_AVAILABLE
    if isinstance(x, int | float) and not isinstance(x, bool):
        return format(x, spec) if math.isfinite(x) else NOT_AVAILABLE
    return str(x)


@dataclass(frozen=True)
class Verdict:
    """The outcome of one claim's check.

    Attributes
    ----------
    verdict : str
        :data:`HOLDS`, :data:`FAILS` or :data:`NOT_COMPARABLE`.
    measured : str
        The study's numbers the verdict rests on, short.
    reason : str
        One line: why the criterion is met or not.
    evidence_rows : tuple of dict
        The rows of the measured table that contradict the statement (none for a claim that
        holds); the report shows them under the claim's evidence.
    evidence_table : str
        Which table ``evidence_rows`` come from (``"stiffness"``, ``"robustness"`` ...).
    values : dict
        The numbers, for the study's JSON file.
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
    """The exception for tables that lack what a check needs.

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
            return Verdict(NOT_COMPARABLE, NOT_AVAILABLE, exc.reason)

    return wrapper


def holds(measured: str, reason: str, **values: Any) -> Verdict:
    """A verdict "holds".

    Parameters
    ----------
    measured, reason : str
        As in :class:`Verdict`.
    **values
        The numbers for the JSON file.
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
        The numbers for the JSON file.
    """
    return Verdict(FAILS, measured, reason, tuple(rows), table, values=values)


def decide(ok: bool, measured: str, reason_ok: str, reason_not: str, **values: Any) -> Verdict:
    """:data:`HOLDS` with ``reason_ok`` if ``ok``, else :data:`FAILS` with ``reason_not``.

    Parameters
    ----------
    ok : bool
        The criterion's outcome.
    measured : str
        As in :class:`Verdict`.
    reason_ok, reason_not : str
        The reason in either case.
    **values
        The numbers for the JSON file.
    """
    return Verdict(HOLDS if ok else FAILS, measured, reason_ok if ok else reason_not, values=values)


@dataclass(frozen=True)
class Claim:
    """One statement of a study and how it is decided.

    Attributes
    ----------
    id : str
        Short id, unique in its study (``"C1"``, ``"R-agree"``, ``"S3"``).
    statement : str
        The statement, in this project's words.
    criterion : str
        The criterion, in words (its numbers are named constants of the study's module).
    check : callable
        ``check(tables) -> Verdict``; it may raise :class:`NotComparableError`.
    needs : tuple of str
        Attributes of the tables the check reads; a claim whose attribute is None is
        "not comparable" without running the check.
    quote : str
        The source's words (the paper's), ``""`` for this project's own questions.
    section, figures : str
        Where in the source (``"V-B"``, ``"Fig. 11"``), ``""`` if none.
    slug : str
        Stable short name for anchors and tests (default: the id in lower case).
    artifacts : tuple of Path
        Files that show the evidence, relative to the study's folder.
    explain : callable, optional
        ``explain(verdict.values) -> list of str``: notes shown with the evidence of a claim
        that does not hold.
    """

    id: str
    statement: str
    criterion: str
    check: Callable[[Any], Verdict]
    needs: tuple[str, ...] = ()
    quote: str = ""
    section: str = ""
    figures: str = ""
    slug: str = ""
    artifacts: tuple[Path, ...] = ()
    explain: Callable[[dict], list[str]] | None = None

    @property
    def anchor(self) -> str:
        """The claim's stable name: :attr:`slug`, or the id in lower case."""
        return self.slug or self.id.lower()

    def notes(self, verdict: Verdict) -> list[str]:
        """The explanatory notes of ``verdict`` (empty without :attr:`explain`).

        Parameters
        ----------
        verdict : Verdict
            This claim's verdict.
        """
        return self.explain(verdict.values) if self.explain is not None else []


@dataclass(frozen=True)
class ClaimResult:
    """A claim with its verdict."""

    claim: Claim
    verdict: Verdict

    def row(self) -> dict[str, str]:
        """The claim as a flat text row (the ``claims.csv`` columns).

        Returns
        -------
        dict
            ``id, slug, section, figures, statement, quote, criterion, measured, verdict,
            reason``.
        """
        c, v = self.claim, self.verdict
        return {
            "id": c.id,
            "slug": c.anchor,
            "section": c.section,
            "figures": c.figures,
            "statement": c.statement,
            "quote": c.quote,
            "criterion": c.criterion,
            "measured": v.measured,
            "verdict": v.verdict,
            "reason": v.reason,
        }

    def record(self) -> dict[str, Any]:
        """:meth:`row` with the numbers and the evidence (the study's JSON file)."""
        v = self.verdict
        return dict(
            self.row(),
            values=v.values,
            evidence_table=v.evidence_table,
            evidence_rows=list(v.evidence_rows),
        )


def evaluate(tables: Any, claims: Sequence[Claim]) -> list[ClaimResult]:
    """Check every claim on ``tables``.

    Parameters
    ----------
    tables : object
        What the checks read.
    claims : sequence of Claim
        The study's claims.

    Returns
    -------
    list of ClaimResult
        In the order of ``claims``; a claim whose tables are missing is "not comparable".
    """
    out = []
    for c in claims:
        missing = [n for n in c.needs if getattr(tables, n) is None]
        if missing:
            v = Verdict(
                NOT_COMPARABLE, NOT_AVAILABLE, f"not measured in this run: {', '.join(missing)}"
            )
        else:
            v = check(c.check)(tables)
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
    """The claims as plain text for the terminal: each with its statement, measured numbers
    and reason, then the counts.

    Parameters
    ----------
    results : sequence of ClaimResult
        The verdicts.
    width : int
        Line width of the wrapped text.
    """
    w_id = max([4, *(len(r.claim.id) for r in results)])
    lines = [f"{'id':<{w_id}} {'verdict':<15} statement", f"{'-' * w_id} {'-' * 15} {'-' * 60}"]
    indent = " " * (w_id + 17)
    for r in results:
        c, v = r.claim, r.verdict
        where = f" [{c.figures}]" if c.figures else ""
        lines.append(f"{c.id:<{w_id}} {v.verdict:<15} {c.statement}{where}")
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
