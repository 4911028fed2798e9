"""What the reproduction report says: :func:`build_document` gathers what
:func:`pmsmlab.report.reproduce.reproduce` measured into a :class:`~.document.Document`, in
this order:

1. what was run: version, date, command, settings, stage times;
2. Table II as computed against the paper's printed values, with the relative difference;
3. every figure with a caption naming the paper's figure (PNG shown, SVG and data linked);
4. the claims table: the paper's words, this project's numbers, the verdict and a one-line
   reason; rows that do not hold link to their evidence;
5. the evidence: the rows of the measured tables behind each "does not hold", with the
   figures and files the claim cites and the notes of its check;
6. the data files.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from pmsmlab.report import claims as cl
from pmsmlab.report import layout
from pmsmlab.report.captions import FILES, figures
from pmsmlab.report.document import (
    Block,
    BulletList,
    Document,
    Figure,
    Link,
    Paragraph,
    Section,
    Styled,
    Table,
    file_link,
)
from pmsmlab.report.report_tables import (
    VERDICT_STYLE,
    claims_table,
    rows_table,
    settings_table,
    table2_table,
    tracking_table,
)

TITLE = (
    "Reproduction of Negri et al. (2018), ",
    Styled(
        "Frequency Response Comparison of PI-Based and Cascade-Free MPC Field Oriented "
        "Control Using 1 kHz SVM Applied to a PMSM Drive",
        "em",
    ),
)


def _evidence(results: Sequence[cl.ClaimResult], figs: Sequence[Figure]) -> list[Block]:
    by_png = {f.png: f for f in figs}
    shown = [r for r in results if r.verdict.verdict != cl.HOLDS]
    if not shown:
        return [Paragraph(("Every statement holds.",))]
    out: list[Block] = []
    for r in shown:
        c, v = r.claim, r.verdict
        blocks: list[Block] = [Paragraph((v.reason + ".",))]
        links = [file_link(p) for p in c.artifacts]
        cited = [by_png[p] for p in c.artifacts if p in by_png]
        if links:
            fig_links: list[Link | str] = [
                Link(f.paper or f.key, anchor=f"fig-{f.key}") for f in cited
            ]
            parts: list[Link | str] = [
                "Files: ",
                *_join(links),
                "; figures: ",
                *(_join(fig_links) if fig_links else ["none"]),
                ".",
            ]
            blocks.append(Paragraph(tuple(parts)))
        if v.evidence_rows:
            blocks.append(
                Paragraph(("Rows of ", Styled(v.evidence_table, "code"), " behind the verdict:"))
            )
            blocks.append(rows_table(v.evidence_rows))
        notes = c.notes(v)
        if notes:
            blocks.append(BulletList(tuple((n,) for n in notes)))
        out.append(
            Section(
                f"evidence-{c.slug}",
                (f"{c.id}: {c.statement} — ", Styled(v.verdict, VERDICT_STYLE[v.verdict])),
                blocks,
                level=3,
            )
        )
    return out


def _join(parts: Sequence[Link | str], sep: str = ", ") -> list[Link | str]:
    out: list[Link | str] = []
    for i, p in enumerate(parts):
        out += [sep, p] if i else [p]
    return out


def build_document(
    meta: Mapping[str, Any],
    table2: Sequence[Mapping[str, Any]],
    claims: Sequence[cl.ClaimResult],
    tracking: Mapping[str, Mapping[str, Any]] | None = None,
    stages: Mapping[str, float] | None = None,
) -> Document:
    """The report's content from the pipeline's results (module docstring).

    Parameters
    ----------
    meta : mapping
        The content of ``run.json`` (version, settings ...); ``meta["quick"]`` marks a quick
        run.
    table2 : sequence of mapping
        The wide rows of ``table2.csv``.
    claims : sequence of ClaimResult
        Every claim with its verdict.
    tracking : mapping, optional
        The tracking rows by controller.
    stages : mapping, optional
        Wall time of each stage (s).

    Returns
    -------
    Document
    """
    n = cl.counts(claims)
    intro: list[Block] = [
        Paragraph(
            (
                f"{len(claims)} statements of the paper checked: ",
                Styled(f"{n[cl.HOLDS]} hold", "v-holds"),
                ", ",
                Styled(f"{n[cl.FAILS]} do not hold", "v-fails"),
                ", ",
                Styled(f"{n[cl.NOT_COMPARABLE]} not comparable", "v-nc"),
                " (",
                Link("claims table", anchor="claims"),
                ").",
            )
        )
    ]
    if meta.get("quick"):
        intro.append(
            Paragraph(
                (
                    "This is a ",
                    Styled("quick", "strong"),
                    " run (smoke test): "
                    "8 frequencies per sweep, short windows and settling; the "
                    "numbers are rough and some verdicts may differ from the full "
                    "run.",
                ),
                style="note",
            )
        )
    run: list[Block] = [
        Paragraph(
            (
                "Every experiment of the paper with its defaults (model.md): the Table I "
                "motor, switched SVM at 1 kHz, the PI-1, PI-2, MPC-1 and MPC-2 presets. All "
                "settings are in ",
                file_link(layout.RUN_JSON),
                ".",
            )
        ),
        settings_table(meta),
    ]
    if stages:
        run.append(
            Table(
                ("stage", "wall time (s)"), tuple(((k,), (f"{v:.1f}",)) for k, v in stages.items())
            )
        )
    figs = figures(meta)
    fig_blocks: list[Block] = []
    if tracking:
        fig_blocks += [
            Paragraph(
                (
                    "Tracking figures of merit (definitions: ",
                    file_link(layout.TRACKING_METRICS_JSON),
                    "):",
                )
            ),
            tracking_table(tracking),
        ]
    fig_blocks += figs
    sections = [
        Section("run", ("1. What was run",), run),
        Section(
            "table2",
            ("2. Table II: PI design, computed against the paper",),
            [
                Paragraph(
                    (
                        "IMC design of section III (pmsmlab.control.pi_design.design_imc) from "
                        "the Table I parameters; Δ = computed/printed − 1. Data: ",
                        file_link(layout.TABLE2_CSV),
                        ".",
                    )
                ),
                table2_table(table2),
            ],
        ),
        Section("figures", ("3. Figures",), fig_blocks),
        Section(
            "claims",
            ("4. Claims: the paper's statements against the measurements",),
            [
                Paragraph(
                    (
                        "Each verdict is computed from the measured tables by the criterion in "
                        "its row (pmsmlab/report/claims/; constants in ",
                        file_link(layout.CLAIMS_JSON),
                        "). ",
                        Styled("Not comparable", "em"),
                        ": the data needed were not in this run.",
                    )
                ),
                claims_table(claims),
            ],
        ),
        Section("evidence", ("5. Evidence",), _evidence(claims, figs)),
        Section(
            "files",
            ("6. Data files",),
            [
                BulletList(tuple((file_link(p), f": {what}") for p, what in FILES)),
                Paragraph(
                    (
                        "Every file written is listed in ",
                        file_link(layout.RUN_JSON),
                        " (key ",
                        Styled("files", "code"),
                        ").",
                    ),
                    style="small",
                ),
            ],
        ),
    ]
    return Document(TITLE, intro, sections)
