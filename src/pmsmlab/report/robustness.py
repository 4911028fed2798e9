"""The robustness study's report section on the study model: its claims
(:mod:`pmsmlab.report.robustness_claims`), its figures and files, its terminal summary.

Files: ``robustness.csv`` (one row per draw, delay and controller: the drawn factors, the
plant's parameters, every figure, the linear curves at each frequency), ``checks.csv`` (the
check sweeps, measured beside predicted), ``bench.csv`` (the nominal plant's small-signal
bandwidths against a simulated sweep at the bench amplitude), ``robustness.json`` (settings,
stable fractions, bands, claims). Figures (PNG and SVG): ``bands_delay<d>`` (stiffness and
Bode-gain bands per controller over the nominal curve), ``scatter_delay<d>`` (the speed dip
at the first load step against each factor), ``stable_fraction``.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Any

import numpy as np

from pmsmlab.analysis.bandwidth import bandwidth_text, bench_text
from pmsmlab.analysis.robustness import (
    RobustnessResult,
    bands,
    settings_dict,
    stable_fractions,
)
from pmsmlab.analysis.robustness_draws import PARAMETERS
from pmsmlab.files import csv_rows_text, json_text
from pmsmlab.report.builder import DataFile, StudyFigure, StudyReport, cells
from pmsmlab.report.document import Section, Styled, Table
from pmsmlab.report.layout import FORMATS
from pmsmlab.report.robustness_claims import Tables, catalogue
from pmsmlab.report.study import ClaimResult, evaluate, format_claims
from pmsmlab.report.style import color, new_figure, save_figure

#: The figure of merit of the scatter plots, and its label.
SCATTER = ("dip_1_rad_s", "speed dip at the first load step (rad/s)")
CSV = "robustness.csv"
CHECKS_CSV = "checks.csv"
BENCH_CSV = "bench.csv"
JSON = "robustness.json"
#: The columns of ``bench.csv``.
BENCH_COLUMNS = (
    "delay_periods",
    "controller",
    "bandwidth_hz",
    "resonance_peak_db",
    "resonance_hz",
    "bench_amplitude_rad_s",
    "bench_bandwidth_hz",
    "bench_gain_max_db",
    "bench_limiters",
    "bench_limiter_from_hz",
    "bench_limiter_to_hz",
)


def band_figure(result: RobustnessResult, delay: int, stem: Path) -> list[Path]:
    """Stiffness and Bode-gain bands (5-95 %), worst case and nominal curve per controller.

    Parameters
    ----------
    result : RobustnessResult
        The study.
    delay : int
        Which delay's rows.
    stem : Path
        Output path without suffix.
    """
    f = np.asarray(result.settings.frequencies)
    names = list(dict.fromkeys(r["controller"] for r in result.rows))
    kinds = (("stiffness_db", "dynamic stiffness (dB)"), ("bode_gain_db", "gain ω_m/ω_ref (dB)"))
    fig, axes = new_figure(
        len(names), 2, figsize=(9, 2.3 * len(names) + 0.8), layout="constrained", sharex=True
    )
    for key_i, (key, label) in enumerate(kinds):
        b = bands(result.rows, key, result.settings.frequencies)
        for i, n in enumerate(names):
            ax = axes[i, key_i]
            g = b.get((n, delay))
            if g is None:
                continue
            c = color(n)
            if g["n"] == 0:
                ax.text(
                    0.5,
                    0.5,
                    "no stable drawn plant",
                    transform=ax.transAxes,
                    ha="center",
                    va="center",
                    color="0.3",
                )
            ax.fill_between(f, g["p5"], g["p95"], color=c, alpha=0.3, lw=0, label="5-95 %")
            ax.semilogx(f, g["worst"], color=c, lw=1.0, ls="--", label="worst case")
            ax.semilogx(f, g["nominal"], color="k", lw=1.2, label="nominal plant")
            ax.set_title(f"{n}, delay {delay}: {g['n']} stable drawn plants", fontsize=9)
            ax.set_ylabel(label)
            if i == len(names) - 1:
                ax.set_xlabel("frequency (Hz)")
            if i == 0:
                ax.legend(loc="best", fontsize=7)
    fig.suptitle(f"Drawn plants ({_ranges(result)}), controllers designed from the nominal motor")
    return save_figure(fig, stem, FORMATS)


def _ranges(result: RobustnessResult) -> str:
    r = result.settings.draws.ranges
    return ", ".join(f"{p} x{lo:g}-{hi:g}" for p, (lo, hi) in r.items())


def scatter_figure(result: RobustnessResult, delay: int, stem: Path) -> list[Path]:
    """:data:`SCATTER` against each drawn factor, one colour per controller; unstable
    plants (linear verdict) as crosses; the legend outside the panels.

    Parameters
    ----------
    result : RobustnessResult
        The study.
    delay : int
        Which delay's rows.
    stem : Path
        Output path without suffix.
    """
    key, label = SCATTER
    fig, axes = new_figure(1, len(PARAMETERS), figsize=(11, 3.4), layout="constrained", sharey=True)
    rows = [r for r in result.rows if r["delay_periods"] == delay and r["draw"] > 0]
    names = list(dict.fromkeys(r["controller"] for r in rows))
    for j, p in enumerate(PARAMETERS):
        ax = axes[0, j]
        for n in names:
            rs = [r for r in rows if r["controller"] == n]
            for stable, marker, ms, tag in ((True, ".", 3, n), (False, "x", 4, f"{n} unstable")):
                pts = [r for r in rs if bool(r["stable"]) is stable]
                if pts or stable:  # the stable series always (its legend entry)
                    xs = [r[f"{p}_factor"] for r in pts]
                    ax.plot(xs, [r[key] for r in pts], marker, ms=ms, color=color(n), label=tag)
        ax.set_xlabel(f"{p} / nominal")
        ax.set_yscale("log")
    axes[0, 0].set_ylabel(label)
    axes[0, -1].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, borderaxespad=0)
    fig.suptitle(f"Delay {delay}: tracking scenario on the drawn plants ({_ranges(result)})")
    return save_figure(fig, stem, FORMATS)


def stable_figure(result: RobustnessResult, stem: Path) -> list[Path]:
    """Stable share of the drawn plants per controller and delay (bars).

    Parameters
    ----------
    result : RobustnessResult
        The study.
    stem : Path
        Output path without suffix.
    """
    table = stable_fractions(result.rows)
    names = list(dict.fromkeys(r["controller"] for r in table))
    delays = list(result.settings.draws.delays)
    share = {(r["controller"], r["delay_periods"]): r["stable_fraction"] for r in table}
    fig, axes = new_figure(1, 1, figsize=(7, 3.6), layout="constrained")
    ax = axes[0, 0]
    width = 0.8 / len(delays)
    for k, d in enumerate(delays):
        x = np.arange(len(names)) + (k - (len(delays) - 1) / 2) * width
        y = [100 * share.get((n, d), math.nan) for n in names]
        bars = ax.bar(
            x,
            y,
            width,
            color=[color(n) for n in names],
            alpha=1.0 if d == 0 else 0.5,
            edgecolor="k",
            label=f"delay {d}",
        )
        ax.bar_label(bars, fmt="%.0f %%", fontsize=7)
    ax.set_xticks(np.arange(len(names)), names)
    ax.set_ylabel("stable drawn plants (%)")
    ax.set_ylim(0, 125)  # room above the bars for the legend
    ax.set_yticks(range(0, 101, 20))
    ax.legend(loc="upper center", ncol=len(delays), fontsize=8)
    ax.set_title("Closed-loop stability (spectral radius < 1) over the drawn plants")
    return save_figure(fig, stem, FORMATS)


def summary(result: RobustnessResult, claims: list[ClaimResult]) -> dict[str, Any]:
    """The JSON document of a study: settings, meta, stable fractions, bands, bench checks,
    claims.

    Parameters
    ----------
    result : RobustnessResult
        The study.
    claims : list of ClaimResult
        Its evaluated claims.
    """
    fr = result.settings.frequencies
    band_doc = {
        key: [
            {"controller": c, "delay_periods": d, **v}
            for (c, d), v in bands(result.rows, key, fr).items()
        ]
        for key in ("stiffness_db", "bode_gain_db", "bode_phase_deg")
    }
    return {
        "settings": settings_dict(result.settings),
        "meta": result.meta,
        "factors": result.factors,
        "stable_fractions": stable_fractions(result.rows),
        "frequencies_hz": list(fr),
        "bands": band_doc,
        "bench": result.bench,
        "claims": [c.record() for c in claims],
    }


def robustness_claims(result: RobustnessResult) -> list[ClaimResult]:
    """Every statement of :func:`~pmsmlab.report.robustness_claims.catalogue` on the study.

    Parameters
    ----------
    result : RobustnessResult
        The study.
    """
    names = list(dict.fromkeys(r["controller"] for r in result.rows))
    tables = Tables(result.rows, result.checks, tuple(result.settings.frequencies))
    return evaluate(tables, catalogue(names))


def _stable_table(result: RobustnessResult) -> Table:
    head = (
        "controller",
        "delay",
        "drawn plants",
        "stable",
        "stable %",
        "settle in simulation",
        "verdicts agree",
    )
    body = tuple(
        cells(
            r["controller"],
            str(r["delay_periods"]),
            str(r["draws"]),
            str(r["stable"]),
            f"{100 * r['stable_fraction']:.1f}",
            str(r["sim_settles"]),
            str(r["verdicts_agree"]),
        )
        for r in stable_fractions(result.rows)
    )
    return Table(head, body, id="stable-table")


def _bench_table(result: RobustnessResult) -> Table:
    head = ("controller", "delay", "small-signal bandwidth", "at the bench amplitude")
    body = tuple(
        cells(
            b["controller"],
            str(b["delay_periods"]),
            bandwidth_text(b["bandwidth_hz"], b["resonance_peak_db"], b["resonance_hz"]),
            bench_text(b) if "bench_points" in b else f"failed: {b.get('error')}",
        )
        for b in result.bench
    )
    return Table(head, body, id="bench-table", numeric_from=99)


def robustness_report(
    result: RobustnessResult, command: str
) -> tuple[StudyReport, list[ClaimResult]]:
    """The study on the study model: its report and its evaluated claims.

    Parameters
    ----------
    result : RobustnessResult
        The study.
    command : str
        The command that made it.
    """
    claims = robustness_claims(result)
    s = result.settings
    how = "full grid" if s.draws.grid else f"Latin hypercube, seed {s.draws.seed}"
    figures = [
        StudyFigure(
            "stable_fraction",
            "Share of the drawn plants on which each "
            "controller's sampled-data closed loop is stable (spectral radius "
            "< 1), per computation delay.",
            functools.partial(stable_figure, result),
        )
    ]
    for d in s.draws.delays:
        figures += [
            StudyFigure(
                f"bands_delay{d}",
                "Linear dynamic stiffness (left) and closed-loop "
                "speed gain (right) over the stable drawn plants: 5-95 % band, worst "
                "case (lowest stiffness, highest gain) and the nominal plant, delay "
                f"{d}.",
                functools.partial(band_figure, result, d),
            ),
            StudyFigure(
                f"scatter_delay{d}",
                "Speed dip at the first load step of the "
                "tracking scenario (simulated) against each drawn factor, delay "
                f"{d}; crosses: plants the linear verdict calls unstable.",
                functools.partial(scatter_figure, result, d),
            ),
        ]
    columns = list(dict.fromkeys(k for r in result.rows for k in r))
    files = [
        DataFile(
            Path(CSV), "one row per draw, delay and controller", csv_rows_text(result.rows, columns)
        )
    ]
    if result.checks:
        files.append(
            DataFile(
                Path(CHECKS_CSV),
                "the check sweeps, measured beside predicted",
                csv_rows_text(result.checks),
            )
        )
    if result.bench:
        files.append(
            DataFile(
                Path(BENCH_CSV),
                "the nominal plant's bandwidths at the bench amplitude",
                csv_rows_text(result.bench, BENCH_COLUMNS),
            )
        )
    files.append(
        DataFile(
            Path(JSON),
            "settings, stable fractions, bands, bench checks, claims",
            json_text(summary(result, claims)),
        )
    )
    study = StudyReport(
        title=("pmsmlab robustness: controllers designed from the nominal motor on drawn plants",),
        intro=(
            f"{len(result.factors) - 1} drawn plants ({how}; {_ranges(result)}) plus the "
            f"nominal one, delays {', '.join(map(str, s.draws.delays))} periods, controllers "
            f"{', '.join(s.controllers)} designed from the nominal motor. Command: ",
            Styled(command, "code"),
            ".",
        ),
        claims=tuple(claims),
        sections=(
            Section("stability", ("Stability",), [_stable_table(result)]),
            Section(
                "bench",
                ("Bandwidth at the bench amplitude (nominal plant)",),
                [_bench_table(result)],
            ),
        ),
        figures=tuple(figures),
        files=tuple(files),
    )
    return study, claims


def terminal_summary(result: RobustnessResult, claims: list[ClaimResult], out: Path) -> str:
    """What the command prints: a header, the stable shares, the bench checks, every claim
    with its statement.

    Parameters
    ----------
    result : RobustnessResult
        The study.
    claims : list of ClaimResult
        Its claims.
    out : Path
        Its folder.
    """
    s = result.settings
    n = len(result.factors)
    lines = [
        f"pmsmlab robustness: {n - 1} drawn plants + the nominal one, "
        f"{len(s.draws.delays)} delays, {len(s.controllers)} controllers -> "
        f"{len(result.rows)} rows ({n} plants x {s.rows_per_draw()} loops) in {out / CSV}",
        "",
        "stability on the drawn plants:",
    ]
    for r in stable_fractions(result.rows):
        lines.append(
            f"  {r['controller']:<8} delay {r['delay_periods']}: stable on {r['stable']} of "
            f"{r['draws']} ({100 * r['stable_fraction']:.1f} %), linear and simulated verdicts "
            f"agree on {r['verdicts_agree']}"
        )
    if result.bench:
        lines += ["", "bandwidth of the nominal plant, small signal and at the bench amplitude:"]
        for b in result.bench:
            bw = bandwidth_text(b["bandwidth_hz"], b["resonance_peak_db"], b["resonance_hz"])
            bench = bench_text(b) if "bench_points" in b else f"failed: {b.get('error')}"
            lines.append(f"  {b['controller']:<8} delay {b['delay_periods']}: {bw}; {bench}")
    lines += ["", "claims:", format_claims(claims)]
    return "\n".join(lines)
