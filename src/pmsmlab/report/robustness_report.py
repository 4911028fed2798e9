"""``report.html`` and ``report.md`` of a robustness study, through the report's document
model (:mod:`pmsmlab.report.document`, :mod:`pmsmlab.report.render`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pmsmlab.analysis.robustness import RobustnessResult
from pmsmlab.analysis.robustness_checks import stable_fractions
from pmsmlab.files import atomic_write_text
from pmsmlab.report.document import (
    Block,
    Document,
    Figure,
    Paragraph,
    Section,
    Styled,
    Table,
    file_link,
)
from pmsmlab.report.render import render_html, render_markdown
from pmsmlab.report.report_tables import VERDICT_STYLE
from pmsmlab.report.robustness import CHECKS_CSV, CSV, JSON

CAPTIONS = {
    "stable_fraction": "Share of the drawn plants on which each controller's sampled-data "
    "closed loop is stable (spectral radius < 1), per computation delay.",
    "bands_delay": "Linear dynamic stiffness (left) and closed-loop speed gain (right) over "
    "the stable drawn plants: 5-95 % band, worst case (lowest stiffness, highest gain) and the "
    "nominal plant, delay {d}.",
    "scatter_delay": "Speed dip at the first load step of the tracking scenario (simulated) "
    "against each drawn factor, delay {d}; crosses: plants the linear verdict calls unstable.",
}


def _caption(key: str) -> str:
    for stem, text in CAPTIONS.items():
        if key.startswith(stem):
            return text.format(d=key[len(stem) :]) if "{d}" in text else text
    return key


def build_document(
    result: RobustnessResult, claims: list[dict[str, Any]], pngs: dict[str, Path], command: str
) -> Document:
    """The study's report as a document.

    Parameters
    ----------
    result : RobustnessResult
        The study.
    claims : list of dict
        The evaluated claims (:func:`pmsmlab.report.robustness_claims.evaluate_claims`).
    pngs : dict
        ``{figure key: PNG path relative to the report}``.
    command : str
        The command that made the study.

    Returns
    -------
    Document
    """
    s = result.settings
    ranges = ", ".join(f"{p} x {lo:g}..{hi:g}" for p, (lo, hi) in s.draws.ranges.items())
    how = "full grid" if s.draws.grid else f"Latin hypercube, seed {s.draws.seed}"
    intro: list[Block] = [
        Paragraph(
            (
                f"{len(result.factors) - 1} drawn plants ({how}; {ranges}) plus the nominal one, "
                f"delays {', '.join(map(str, s.draws.delays))} periods, controllers "
                f"{', '.join(s.controllers)} designed from the nominal motor. Command: ",
                Styled(command, "code"),
                ".",
            )
        )
    ]
    rows = tuple(
        (
            (c["id"],),
            (c["statement"],),
            (c["criterion"],),
            (Styled(c["verdict"], VERDICT_STYLE[c["verdict"]]),),
            (c["measured"] or c["reason"],),
        )
        for c in claims
    )
    sec_claims = Section(
        "claims",
        ("Statements",),
        [
            Paragraph(
                (
                    "Each statement is decided from the rows of ",
                    file_link(Path(CSV)),
                    " (and ",
                    file_link(Path(CHECKS_CSV)),
                    " for the check sweeps) by the criterion beside it.",
                )
            ),
            Table(
                ("id", "statement", "criterion", "verdict", "measured"),
                rows,
                id="claims-table",
                numeric_from=5,
            ),
        ],
    )
    fr = stable_fractions(result.rows)
    t_fr = Table(
        (
            "controller",
            "delay",
            "drawn plants",
            "stable",
            "stable %",
            "settle in simulation",
            "verdicts agree",
        ),
        tuple(
            (
                (r["controller"],),
                (str(r["delay_periods"]),),
                (str(r["draws"]),),
                (str(r["stable"]),),
                (f"{100 * r['stable_fraction']:.1f}",),
                (str(r["sim_settles"]),),
                (str(r["verdicts_agree"]),),
            )
            for r in fr
        ),
        id="stable-table",
        numeric_from=1,
    )
    figs: list[Block] = [Figure(k, p, _caption(k), data=(Path(CSV),)) for k, p in pngs.items()]
    sec_fig = Section("results", ("Stability, bands and scatter",), [t_fr, *figs])
    files = Section(
        "files",
        ("Files",),
        [
            Paragraph(
                (
                    file_link(Path(CSV)),
                    ": one row per draw, delay and controller; ",
                    file_link(Path(JSON)),
                    ": settings, bands, stable fractions, claims; ",
                    file_link(Path(CHECKS_CSV)),
                    ": the check sweeps (measured beside predicted).",
                )
            )
        ],
    )
    return Document(
        ("pmsmlab robustness: controllers designed from the nominal motor on drawn plants",),
        intro,
        [sec_claims, sec_fig, files],
    )


def write_report(
    result: RobustnessResult,
    claims: list[dict[str, Any]],
    pngs: dict[str, Path],
    out: str | Path,
    command: str,
) -> list[Path]:
    """Write ``report.html`` and ``report.md`` into ``out``.

    Parameters
    ----------
    result : RobustnessResult
        The study.
    claims : list of dict
        The evaluated claims.
    pngs : dict
        ``{figure key: PNG path relative to out}``.
    out : str or Path
        The folder (the figures are there).
    command : str
        The command that made the study.

    Returns
    -------
    list of Path
    """
    out = Path(out)
    doc = build_document(result, claims, pngs, command)
    return [
        atomic_write_text(out / "report.html", render_html(doc, out)),
        atomic_write_text(out / "report.md", render_markdown(doc)),
    ]
