"""Files, figures and report of the switching-frequency study.

``switching.csv``: one row per f_sw, controller and tuning
(:func:`pmsmlab.analysis.switching.study_point`); ``switching.json``: the settings, the rows
and the claims; ``switching_<figure>.png/.svg``: each figure of merit against f_sw (log x),
one colour per controller, solid for the re-designed tuning, dashed for the paper's gains
held, the MPC's 1 kHz value as a dotted line where the PIs are held against it, a cross on the
bottom edge at the rate of each invalid or unstable design;
``report.html`` / ``report.md`` with ``--report``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pmsmlab.analysis.switching import COLUMNS, StudyResult
from pmsmlab.files import atomic_savefig, atomic_write_text, csv_rows_text, json_text
from pmsmlab.report.claims.model import FAILS, HOLDS
from pmsmlab.report.claims.switching import StudyClaim, reference_row, switching_claims
from pmsmlab.report.document import (
    Block,
    BulletList,
    Document,
    Figure,
    Paragraph,
    Section,
    Styled,
    Table,
    file_link,
)
from pmsmlab.report.render import render_html, render_markdown
from pmsmlab.report.style import color, new_figure

#: The figures: column, axis label, log y, whether the MPC-1 1 kHz line is drawn.
FIGURES = (
    ("bandwidth_hz", "speed bandwidth, −3 dB (Hz)", True, True),
    ("stiffness_2hz_db", "dynamic stiffness at 2 Hz (dB re 1 N m s/rad)", False, True),
    ("stiffness_20hz_db", "dynamic stiffness at 20 Hz (dB re 1 N m s/rad)", False, True),
    ("ripple_rms_a", "current ripple RMS (A)", True, False),
    ("loss_proxy_w_per_s", "switching-loss proxy f_sw V_dc mean|i| (W/s)", True, False),
    ("budget_fraction", "controller step time / T_s", True, False),
)
STYLE = {"redesigned": "-", "held": "--"}


def _finite(rows: Sequence[dict], key: str) -> list[dict]:
    return [r for r in rows if isinstance(r[key], float) and math.isfinite(r[key])]


def plot_figure(
    rows: Sequence[dict],
    key: str,
    label: str,
    logy: bool,
    ref: dict | None,
    stem: Path,
    formats: Sequence[str] = ("png", "svg"),
) -> list[Path]:
    """One figure of merit against f_sw (module docstring).

    Parameters
    ----------
    rows : sequence of dict
        Study rows.
    key : str
        The column.
    label : str
        The y axis label.
    logy : bool
        Log y axis.
    ref : dict, optional
        The MPC's 1 kHz row, drawn as a dotted level.
    stem : Path
        Output path without suffix.
    formats : sequence of str
        Figure formats.
    """
    fig, axes = new_figure(1, 1, figsize=(6.4, 4.0), layout="constrained")
    ax = axes[0, 0]
    plotted = False
    for name in dict.fromkeys(r["controller"] for r in rows):
        for tuning in ("redesigned", "held"):
            rs = _finite(
                [r for r in rows if r["controller"] == name and r["tuning"] == tuning], key
            )
            if not rs:
                continue
            plotted = True
            ax.plot(
                [r["f_sw_hz"] for r in rs],
                [r[key] for r in rs],
                STYLE[tuning],
                marker="o",
                ms=4,
                color=color(name),
                label=f"{name} {tuning}",
            )
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:  # invalid or unstable designs: a cross on the bottom edge at their f_sw
        ax.plot(
            [r["f_sw_hz"] for r in bad],
            [0.03] * len(bad),
            "x",
            ms=7,
            color="k",
            transform=ax.get_xaxis_transform(),
            label="invalid or unstable (see CSV)",
        )
    if ref is not None and math.isfinite(ref[key]):
        ax.axhline(ref[key], color="0.3", ls=":", lw=1, label=f"{ref['controller']} at 1 kHz")
    ax.set_xscale("log")
    if logy and plotted:  # (nothing finite to plot: every design invalid or unstable)
        ax.set_yscale("log")
    if key == "budget_fraction":
        ax.axhline(1.0, color="k", lw=0.8, label="step time = T_s")
    ax.set_xlabel("switching frequency = control rate (Hz)")
    ax.set_ylabel(label)
    ax.legend(fontsize=7, ncol=2, handlelength=3.5)
    return [atomic_savefig(fig, stem.with_suffix(f".{fmt}")) for fmt in formats]


def write_study(
    result: StudyResult,
    out_dir: str | Path,
    report: bool = False,
    command: str = "",
    formats: Sequence[str] = ("png", "svg"),
) -> list[Path]:
    """Write the CSV, JSON, figures and (``report``) ``report.html``/``.md`` of a study.

    Parameters
    ----------
    result : StudyResult
        The study.
    out_dir : str or Path
        The folder.
    report : bool
        Also write the report.
    command : str
        The command line, shown in the report.
    formats : sequence of str
        Figure formats.
    """
    out = Path(out_dir)
    rows = result.rows
    claims = switching_claims(rows)
    paths = [atomic_write_text(out / "switching.csv", csv_rows_text(rows, COLUMNS))]
    meta = dict(result.meta, rows=rows, claims=[c.row() for c in claims])
    paths.append(atomic_write_text(out / "switching.json", json_text(meta)))
    ref = _reference(rows)
    figs = []
    for key, label, logy, with_ref in FIGURES:
        stem = out / f"switching_{key}"
        paths += plot_figure(rows, key, label, logy, ref if with_ref else None, stem, formats)
        figs.append((key, label, stem.with_suffix(".png").relative_to(out)))
    if report:
        doc = study_document(rows, claims, figs, command)
        paths.append(atomic_write_text(out / "report.html", render_html(doc, out)))
        paths.append(atomic_write_text(out / "report.md", render_markdown(doc)))
    return paths


def _reference(rows: Sequence[dict]) -> dict | None:
    try:
        return dict(reference_row(rows))
    except Exception:  # NotComparableError: no MPC-1 at 1 kHz in this study
        return None


def _cell(v: Any, fmt: str) -> tuple[str]:
    if isinstance(v, float):
        return ((format(v, fmt) if math.isfinite(v) else "–"),)
    return (str(v),)


VERDICT_STYLE = {HOLDS: "v-holds", FAILS: "v-fails"}


def study_document(
    rows: Sequence[dict],
    claims: Sequence[StudyClaim],
    figs: Sequence[tuple[str, str, Path]],
    command: str,
) -> Document:
    """The study's report as a :class:`~pmsmlab.report.document.Document`.

    Parameters
    ----------
    rows : sequence of dict
        Study rows.
    claims : sequence of StudyClaim
        :func:`pmsmlab.report.claims.switching.switching_claims` of ``rows``.
    figs : sequence of (str, str, Path)
        Column, label and PNG (relative to the report) of each figure.
    command : str
        The command line.
    """
    data = (Path("switching.csv"), Path("switching.json"))
    answer = [
        (
            f"{c.id}: {c.statement} — ",
            Styled(c.verdict.verdict, VERDICT_STYLE.get(c.verdict.verdict, "v-nc")),
            f". {c.verdict.reason}. Measured: {c.verdict.measured}.",
        )
        for c in claims
    ]
    claim_rows = tuple(
        (
            (c.id,),
            (c.statement,),
            (c.criterion,),
            (c.verdict.measured,),
            (Styled(c.verdict.verdict, VERDICT_STYLE.get(c.verdict.verdict, "v-nc")),),
            (c.verdict.reason,),
        )
        for c in claims
    )
    cols = (
        ("f_sw_hz", "g"),
        ("controller", ""),
        ("tuning", ""),
        ("bandwidth_hz", ".1f"),
        ("stiffness_2hz_db", ".1f"),
        ("stiffness_20hz_db", ".1f"),
        ("ripple_rms_a", ".4f"),
        ("loss_relative_1khz", ".2f"),
        ("step_median_us", ".1f"),
        ("budget_fraction", ".3f"),
        ("status", ""),
    )
    table_rows = tuple(tuple(_cell(r[k], f) for k, f in cols) for r in rows)
    intro: list[Block] = [
        Paragraph(
            (
                "Control rate = switching frequency. Each controller with the paper's "
                "gains held and re-designed for the rate (PI: IMC bandwidths scaled "
                "with f_sw; MPC: the same horizon time). Bandwidth and stiffness from "
                "the exact sampled-data linearization; ripple, loss proxy and step "
                "time from a switched run at 10 rad/s, 20 N m. Command: ",
                Styled(command, "code"),
                ".",
            )
        )
    ]
    sections = [
        Section(
            "answer",
            ("1. The answer to the paper's motivation",),
            [
                BulletList(tuple(answer)),
                Table(
                    ("id", "statement", "criterion", "measured", "verdict", "reason"),
                    claim_rows,
                    id="claims",
                    numeric_from=99,
                ),
            ],
        ),
        Section(
            "figures",
            ("2. Figures",),
            [
                Figure(
                    key,
                    png,
                    f"{label} against the switching frequency; solid "
                    "re-designed, dashed the paper's gains held.",
                    paper=f"Study figure {i}",
                    data=data,
                )
                for i, (key, label, png) in enumerate(figs, start=1)
            ],
        ),
        Section(
            "table",
            ("3. Every point",),
            [
                Paragraph(
                    ("All columns in ", file_link(data[0]), "; definitions in docs/methods.md.")
                ),
                Table(
                    (
                        "f_sw (Hz)",
                        "controller",
                        "tuning",
                        "bandwidth (Hz)",
                        "stiffness 2 Hz (dB)",
                        "stiffness 20 Hz (dB)",
                        "ripple RMS (A)",
                        "loss / 1 kHz",
                        "step (µs)",
                        "step / T_s",
                        "status",
                    ),
                    table_rows,
                    id="points",
                ),
            ],
        ),
    ]
    return Document(("Switching-frequency study",), intro, sections)
