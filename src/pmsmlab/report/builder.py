"""The one document builder: the report of any study as a
:class:`~pmsmlab.report.document.Document`.

A study describes its report as a :class:`StudyReport`: a title, what was run, its claims
with their verdicts (:mod:`pmsmlab.report.study`), its own sections (tables, figures), its
figures to draw (:class:`StudyFigure`) and its data files (:class:`DataFile`).
:func:`build_document` turns it into the same document for every study:

1. the verdict counts and what was run;
2. the study's own sections, then its figures;
3. the claims table: statement (with the source's words where there are some), criterion,
   measured numbers, verdict and reason; a claim that does not hold links to its evidence;
4. the evidence: for each claim that does not hold, its reason, the files and figures it
   cites, the rows of the table behind the verdict and the check's notes;
5. the data files.

:mod:`pmsmlab.report.writer` writes the files and renders the document to HTML and Markdown.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from pmsmlab.report.document import (
    Block,
    BulletList,
    Document,
    Figure,
    Inline,
    Link,
    Paragraph,
    Section,
    Styled,
    Table,
    file_link,
)
from pmsmlab.report.study import FAILS, HOLDS, NOT_COMPARABLE, ClaimResult, counts, number

#: The HTML class of each verdict.
VERDICT_STYLE = {HOLDS: "v-holds", FAILS: "v-fails", NOT_COMPARABLE: "v-nc"}


def cells(*texts: str) -> tuple[Inline, ...]:
    """Plain-text table cells.

    Parameters
    ----------
    *texts : str
        One text per cell.
    """
    return tuple((t,) for t in texts)


def rows_table(
    rows: Sequence[Mapping[str, Any]], columns: Sequence[str] | None = None, id: str = ""
) -> Table:
    """Rows (dicts) as a table; numbers by :func:`~pmsmlab.report.study.number`.

    Parameters
    ----------
    rows : sequence of mapping
        E.g. a verdict's evidence rows.
    columns : sequence of str, optional
        The columns (default: every key, in order of first appearance).
    id : str
        Anchor id of the table.
    """
    cols = list(columns) if columns is not None else list(dict.fromkeys(k for r in rows for k in r))
    body = tuple(cells(*(number(r.get(c)) for c in cols)) for r in rows)
    return Table(tuple(cols), body, id=id)


@dataclass(frozen=True)
class DataFile:
    """A data file of a study.

    Attributes
    ----------
    path : Path
        Relative to the study's folder.
    what : str
        What it holds, one line (the report's file list).
    text : str or None
        Its content, written by :func:`pmsmlab.report.writer.write_study`; None for a file
        the study writes itself.
    """

    path: Path
    what: str
    text: str | None = None


@dataclass(frozen=True)
class StudyFigure:
    """A figure of a study, drawn by the writer into ``<folder>/<key>.png`` and ``.svg``.

    Attributes
    ----------
    key : str
        File stem and anchor (``fig-<key>``).
    caption : str
        The caption: what is plotted against what, and on which plant.
    draw : callable
        ``draw(stem) -> list of Path``: draws the figure into ``stem`` + each format.
    """

    key: str
    caption: str
    draw: Callable[[Path], list[Path]]


@dataclass(frozen=True)
class StudyReport:
    """A study's report before it is built (module docstring).

    Attributes
    ----------
    title : tuple
        :data:`~pmsmlab.report.document.Inline` title.
    intro : tuple
        What was run (settings, the command), inline.
    claims : tuple of ClaimResult
        The study's claims with their verdicts.
    sections : tuple of Section
        The study's own sections, in order (numbered by the builder).
    figures : tuple of StudyFigure
        Figures shown in a "Figures" section after ``sections``.
    files : tuple of DataFile
        The data files, listed last; the first CSV is the figures' data link.
    notes : tuple of Block
        Blocks after the intro (e.g. a quick-run warning).
    claims_title, claims_intro : str, tuple
        Title of the claims section and the paragraph before the table.
    files_note : tuple
        Inline paragraph after the file list.
    """

    title: Inline
    intro: Inline
    claims: tuple[ClaimResult, ...] = ()
    sections: tuple[Section, ...] = ()
    figures: tuple[StudyFigure, ...] = ()
    files: tuple[DataFile, ...] = ()
    notes: tuple[Block, ...] = ()
    claims_title: str = "Claims"
    claims_intro: Inline = (
        "Each verdict is computed from the study's tables by the criterion in its row. ",
        Styled("Not comparable", "em"),
        ": the tables lack what the criterion needs.",
    )
    files_note: Inline = ()


def counts_paragraph(results: Sequence[ClaimResult], what: str = "statements") -> Paragraph:
    """``"N statements checked: a hold, b do not hold, c not comparable"``, linked to the
    claims table.

    Parameters
    ----------
    results : sequence of ClaimResult
        The verdicts.
    what : str
        What the claims are called.
    """
    n = counts(results)
    return Paragraph(
        (
            f"{len(results)} {what} checked: ",
            Styled(f"{n[HOLDS]} hold", "v-holds"),
            ", ",
            Styled(f"{n[FAILS]} do not hold", "v-fails"),
            ", ",
            Styled(f"{n[NOT_COMPARABLE]} not comparable", "v-nc"),
            " (",
            Link("claims table", anchor="claims"),
            ").",
        )
    )


def claims_table(results: Sequence[ClaimResult]) -> Table:
    """The claims table: one row per statement with its verdict (module docstring).

    Parameters
    ----------
    results : sequence of ClaimResult
        The verdicts.
    """
    quoted = any(r.claim.quote for r in results)
    rows = []
    for r in results:
        c, v = r.claim, r.verdict
        statement: Inline = (c.statement,)
        if c.figures:
            statement += (" ", Styled(f"({c.figures}, sec. {c.section})", "small"))
        reason: Inline = (v.reason,)
        if v.verdict != HOLDS:
            reason += (" ", Link("evidence", anchor=f"evidence-{c.anchor}"))
        row: tuple[Inline, ...] = ((c.id,), statement)
        if quoted:
            row += ((Styled(f"“{c.quote}”", "quote"),) if c.quote else ("",),)
        row += ((c.criterion,), (v.measured,), (Styled(v.verdict, VERDICT_STYLE[v.verdict]),))
        rows.append((*row, reason))
    head = ("#", "statement", *(("the paper's words",) if quoted else ()), "criterion")
    return Table(
        (*head, "measured", "verdict", "reason"), tuple(rows), id="claims-table", numeric_from=99
    )


def _join(parts: Iterable[Link | str], sep: str = ", ") -> list[Link | str]:
    out: list[Link | str] = []
    for i, p in enumerate(parts):
        out += [sep, p] if i else [p]
    return out


def evidence_blocks(results: Sequence[ClaimResult], figures: Sequence[Figure]) -> list[Block]:
    """One subsection per claim that does not hold: reason, cited files and figures, the
    rows behind the verdict and the check's notes.

    Parameters
    ----------
    results : sequence of ClaimResult
        The verdicts.
    figures : sequence of Figure
        The document's figures (a claim's artifacts link to the ones they show).
    """
    by_png = {f.png: f for f in figures}
    shown = [r for r in results if r.verdict.verdict != HOLDS]
    if not shown:
        return [Paragraph(("Every statement holds.",))]
    out: list[Block] = []
    for r in shown:
        c, v = r.claim, r.verdict
        blocks: list[Block] = [Paragraph((v.reason + ".",))]
        if c.artifacts:
            cited = [
                Link(f.paper or f.key, anchor=f"fig-{f.key}")
                for p in c.artifacts
                if (f := by_png.get(p)) is not None
            ]
            parts = ["Files: ", *_join(file_link(p) for p in c.artifacts), "; figures: "]
            blocks.append(Paragraph((*parts, *(_join(cited) if cited else ["none"]), ".")))
        if v.evidence_rows:
            blocks.append(
                Paragraph(("Rows of ", Styled(v.evidence_table, "code"), " behind the verdict:"))
            )
            blocks.append(rows_table(v.evidence_rows))
        notes = c.notes(v)
        if notes:
            blocks.append(BulletList(tuple((n,) for n in notes)))
        title = (f"{c.id}: {c.statement} — ", Styled(v.verdict, VERDICT_STYLE[v.verdict]))
        out.append(Section(f"evidence-{c.anchor}", title, blocks, level=3))
    return out


def figure_blocks(study: StudyReport) -> list[Block]:
    """The study's :class:`StudyFigure` as figure blocks, numbered, their data linked.

    Parameters
    ----------
    study : StudyReport
        The study.
    """
    data = tuple(f.path for f in study.files if f.path.suffix in (".csv", ".json"))
    return [
        Figure(f.key, Path(f"{f.key}.png"), f.caption, paper=f"Figure {i}", data=data)
        for i, f in enumerate(study.figures, start=1)
    ]


def build_document(study: StudyReport) -> Document:
    """The study's report (module docstring).

    Parameters
    ----------
    study : StudyReport
        The study.
    """
    intro: list[Block] = [counts_paragraph(study.claims)] if study.claims else []
    intro += [Paragraph(study.intro), *study.notes]
    sections = list(study.sections)
    if study.figures:
        sections.append(Section("figures", ("Figures",), figure_blocks(study)))
    claims: list[Block] = [Paragraph(study.claims_intro), claims_table(study.claims)]
    sections.append(Section("claims", (study.claims_title,), claims))
    draft = Document(study.title, intro, sections)
    sections.append(
        Section("evidence", ("Evidence",), evidence_blocks(study.claims, draft.figures()))
    )
    files: list[Block] = [
        BulletList(tuple((file_link(f.path), f": {f.what}") for f in study.files))
    ]
    if study.files_note:
        files.append(Paragraph(study.files_note, style="small"))
    sections.append(Section("files", ("Data files",), files))
    numbered = [replace(s, title=(f"{i}. ", *s.title)) for i, s in enumerate(sections, start=1)]
    return Document(study.title, intro, numbered)
