"""The switching-frequency study's report section on the study model: its claims
(:mod:`pmsmlab.report.switching_claims`), figures, files and terminal summary.

``switching.csv``: one row per f_sw, controller and tuning
(:func:`pmsmlab.analysis.switching.study_point`); ``switching.json``: the settings, the rows
(with the bench-check points) and the claims; ``switching_<figure>.png/.svg``: each figure
of merit against f_sw (log x), one colour per controller, solid for the re-designed tuning,
dashed for the paper's gains held, the MPC's 1 kHz value as a dotted line where the PIs are
held against it, a cross on the bottom edge at the rate of each invalid or unstable design;
``report.html`` / ``report.md`` with ``--report``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from pathlib import Path

from pmsmlab.analysis.bandwidth import RESONANT_DB, bandwidth_text, bench_text
from pmsmlab.analysis.switching import COLUMNS, StudyResult
from pmsmlab.files import csv_rows_text, json_text
from pmsmlab.report.builder import DataFile, StudyFigure, StudyReport, cells
from pmsmlab.report.document import Paragraph, Section, Styled, Table
from pmsmlab.report.study import ClaimResult, NotComparableError, format_claims, number
from pmsmlab.report.style import color, new_figure, plant_note, save_figure
from pmsmlab.report.switching_claims import reference_row, switching_claims

#: The figures: column, axis label, log y, whether the MPC-1 1 kHz line is drawn.
FIGURES = (
    ("bandwidth_hz", "small-signal speed bandwidth, −3 dB (Hz)", True, True),
    ("bench_bandwidth_hz", "speed bandwidth at ±1 rad/s, −3 dB (Hz)", True, True),
    ("stiffness_2hz_db", "dynamic stiffness at 2 Hz (dB re 1 N m s/rad)", False, True),
    ("stiffness_20hz_db", "dynamic stiffness at 20 Hz (dB re 1 N m s/rad)", False, True),
    ("ripple_rms_a", "current ripple RMS (A)", True, False),
    ("loss_proxy_w_per_s", "switching-loss proxy f_sw V_dc mean|i| (W/s)", True, False),
    ("budget_fraction", "controller step time / T_s", True, False),
)
STYLE = {"redesigned": "-", "held": "--"}
CSV = Path("switching.csv")
JSON = Path("switching.json")


def _finite(rows: Sequence[dict], key: str) -> list[dict]:
    return [r for r in rows if isinstance(r[key], float) and math.isfinite(r[key])]


def plot_figure(
    rows: Sequence[dict], key: str, label: str, logy: bool, ref: dict | None, note: str, stem: Path
) -> list[Path]:
    """One figure of merit against f_sw (module docstring); the legend outside, right.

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
    note : str
        The plant, when it is not the paper's (:func:`~pmsmlab.report.style.plant_note`).
    stem : Path
        Output path without suffix.
    """
    fig, axes = new_figure(1, 1, figsize=(7.5, 4.0), layout="constrained")
    ax = axes[0, 0]
    plotted = False
    for name in dict.fromkeys(r["controller"] for r in rows):
        for tuning in ("redesigned", "held"):
            rs = _finite(
                [r for r in rows if r["controller"] == name and r["tuning"] == tuning], key
            )
            if rs:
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
    if key == "bandwidth_hz":  # a bandwidth above a resonance: its peak beside the point
        for r in _finite(rows, key):
            if r["resonance_peak_db"] > RESONANT_DB:
                ax.annotate(
                    f"peak {r['resonance_peak_db']:+.1f} dB",
                    (r["f_sw_hz"], r[key]),
                    xytext=(-6, 6),
                    textcoords="offset points",
                    ha="right",
                    fontsize=7,
                    color=color(r["controller"]),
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
    if note:
        ax.set_title(note, fontsize=9)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, handlelength=3.5)
    return save_figure(fig, stem)


def _reference(rows: Sequence[dict]) -> dict | None:
    try:
        return dict(reference_row(rows))
    except NotComparableError:  # no MPC-1 at 1 kHz in this study
        return None


def _points_table(rows: Sequence[dict]) -> Table:
    head = (
        "f_sw (Hz)",
        "controller",
        "tuning",
        "small-signal bandwidth",
        "at the bench amplitude",
        "stiffness 2 Hz (dB)",
        "stiffness 20 Hz (dB)",
        "ripple RMS (A)",
        "loss / 1 kHz",
        "step (µs)",
        "step / T_s",
        "status",
    )
    body = tuple(
        cells(
            f"{r['f_sw_hz']:g}",
            r["controller"],
            r["tuning"],
            bandwidth_text(r["bandwidth_hz"], r["resonance_peak_db"], r["resonance_hz"]),
            bench_text(r),
            number(r["stiffness_2hz_db"], ".1f"),
            number(r["stiffness_20hz_db"], ".1f"),
            number(r["ripple_rms_a"], ".4f"),
            number(r["loss_relative_1khz"], ".2f"),
            number(r["step_median_us"], ".1f"),
            number(r["budget_fraction"], ".3f"),
            r["status"],
        )
        for r in rows
    )
    return Table(head, body, id="points")


def switching_report(result: StudyResult, command: str) -> tuple[StudyReport, list[ClaimResult]]:
    """The study on the study model: its report and its evaluated claims.

    Parameters
    ----------
    result : StudyResult
        The study.
    command : str
        The command that made it.
    """
    rows = result.rows
    claims = switching_claims(rows)
    ref, note = _reference(rows), plant_note(result.meta.get("motor"))
    figures = tuple(
        StudyFigure(
            f"switching_{key}",
            f"{label} against the switching frequency; solid "
            "re-designed, dashed the paper's gains held.",
            functools.partial(plot_figure, rows, key, label, logy, ref if with_ref else None, note),
        )
        for key, label, logy, with_ref in FIGURES
    )
    meta = dict(result.meta, rows=rows, claims=[c.record() for c in claims])
    files = (
        DataFile(CSV, "one row per f_sw, controller and tuning", csv_rows_text(rows, COLUMNS)),
        DataFile(JSON, "settings, rows with their bench-check points, claims", json_text(meta)),
    )
    intro = (
        "Control rate = switching frequency. Each controller with the paper's gains held and "
        "re-designed for the rate (PI: IMC bandwidths scaled with f_sw; MPC: the same horizon "
        "time). Bandwidth (with its resonance peak) and stiffness from the exact sampled-data "
        "linearization; the bandwidth again from a simulated sweep at the bench amplitude "
        "(±1 rad/s), with where a limiter acts; ripple, loss proxy and step time from a "
        "switched run at 10 rad/s, 20 N m. " + (f"Plant: {note}. " if note else "") + "Command: ",
        Styled(command, "code"),
        ".",
    )
    table = Section(
        "table",
        ("Every point",),
        [
            Paragraph(("All columns in switching.csv; definitions in docs/methods.md.",)),
            _points_table(rows),
        ],
    )
    study = StudyReport(
        ("Switching-frequency study",), intro, tuple(claims), (table,), figures, files
    )
    return study, claims


def terminal_summary(result: StudyResult, claims: list[ClaimResult], out: Path) -> str:
    """What the command prints: a header, one line per point with its bandwidth (peak and
    bench check) and status, every claim with its statement.

    Parameters
    ----------
    result : StudyResult
        The study.
    claims : list of ClaimResult
        Its claims.
    out : Path
        Its folder.
    """
    s = result.meta.get("settings", {})
    rows = result.rows
    lines = [
        f"pmsmlab study switching-frequency: {len(s.get('f_sw', ()))} rates x "
        f"{len(s.get('controllers', ()))} controllers x {len(s.get('tunings', ()))} tunings = "
        f"{len(rows)} points -> {out / CSV}",
        "",
        "points (bandwidth: small signal, then at the bench amplitude):",
    ]
    for r in rows:
        bw = bandwidth_text(r["bandwidth_hz"], r["resonance_peak_db"], r["resonance_hz"])
        what = f"{bw}; {bench_text(r)}" if r["status"] == "ok" else r["status"]
        lines.append(f"  {r['f_sw_hz']:>6g} Hz {r['controller']:<6} {r['tuning']:<10} {what}")
    lines += ["", "claims:", format_claims(claims)]
    return "\n".join(lines)
