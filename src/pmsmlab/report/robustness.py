"""Files and figures of a robustness study (:mod:`pmsmlab.analysis.robustness`).

``robustness.csv``: one row per draw, delay and controller (drawn factors, the plant's
parameters, every figure, the linear curves at each frequency); ``checks.csv``: the check
sweeps, measured beside predicted; ``robustness.json``: settings, stable fractions, bands,
claims; figures (PNG and SVG): ``bands_delay<d>`` (stiffness and Bode gain bands per
controller over the nominal curve), ``scatter_delay<d>`` (the speed dip at the first load
step against each factor), ``stable_fraction``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from pmsmlab.analysis.robustness import RobustnessResult
from pmsmlab.analysis.robustness_checks import bands, settings_dict, stable_fractions
from pmsmlab.analysis.robustness_draws import PARAMETERS
from pmsmlab.files import atomic_savefig, atomic_write_text, csv_rows_text, json_text
from pmsmlab.report.layout import FORMATS
from pmsmlab.report.style import color, new_figure

#: The figure of merit of the scatter plots, and its label.
SCATTER = ("dip_1_rad_s", "speed dip at the first load step (rad/s)")
CSV = "robustness.csv"
CHECKS_CSV = "checks.csv"
JSON = "robustness.json"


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

    Returns
    -------
    list of Path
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
    return [atomic_savefig(fig, stem.with_suffix(f".{fmt}")) for fmt in FORMATS]


def scatter_figure(result: RobustnessResult, delay: int, stem: Path) -> list[Path]:
    """:data:`SCATTER` against each drawn factor, one colour per controller; unstable
    plants (linear verdict) as crosses.

    Parameters
    ----------
    result : RobustnessResult
        The study.
    delay : int
        Which delay's rows.
    stem : Path
        Output path without suffix.

    Returns
    -------
    list of Path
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
        if j == 0:
            ax.set_ylabel(label)
            ax.legend(loc="best", fontsize=7)
        ax.set_yscale("log")
    fig.suptitle(f"Delay {delay}: tracking scenario on the drawn plants")
    return [atomic_savefig(fig, stem.with_suffix(f".{fmt}")) for fmt in FORMATS]


def stable_figure(result: RobustnessResult, stem: Path) -> list[Path]:
    """Stable fraction of the drawn plants per controller and delay (bars).

    Parameters
    ----------
    result : RobustnessResult
        The study.
    stem : Path
        Output path without suffix.

    Returns
    -------
    list of Path
    """
    table = stable_fractions(result.rows)
    names = list(dict.fromkeys(r["controller"] for r in table))
    delays = list(result.settings.draws.delays)
    fig, axes = new_figure(1, 1, figsize=(7, 3.6), layout="constrained")
    ax = axes[0, 0]
    width = 0.8 / len(delays)
    for k, d in enumerate(delays):
        x = np.arange(len(names)) + (k - (len(delays) - 1) / 2) * width
        y = [
            next(
                (
                    r["stable_fraction"]
                    for r in table
                    if r["controller"] == n and r["delay_periods"] == d
                ),
                math.nan,
            )
            for n in names
        ]
        bars = ax.bar(
            x,
            [100 * v for v in y],
            width,
            color=[color(n) for n in names],
            alpha=1.0 if d == 0 else 0.5,
            edgecolor="k",
            label=f"delay {d}",
        )
        ax.bar_label(bars, fmt="%.0f %%", fontsize=7)
    ax.set_xticks(np.arange(len(names)), names)
    ax.set_ylabel("stable drawn plants (%)")
    ax.set_ylim(0, 110)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title("Closed-loop stability (spectral radius < 1) over the drawn plants")
    return [atomic_savefig(fig, stem.with_suffix(f".{fmt}")) for fmt in FORMATS]


def figures(result: RobustnessResult, out: Path) -> dict[str, Path]:
    """Draw every figure of the study into ``out``.

    Parameters
    ----------
    result : RobustnessResult
        The study.
    out : Path
        The folder.

    Returns
    -------
    dict
        ``{key: PNG path relative to out}``.
    """
    pngs: dict[str, Path] = {}
    for d in result.settings.draws.delays:
        band_figure(result, d, out / f"bands_delay{d}")
        scatter_figure(result, d, out / f"scatter_delay{d}")
        pngs[f"bands_delay{d}"] = Path(f"bands_delay{d}.png")
        pngs[f"scatter_delay{d}"] = Path(f"scatter_delay{d}.png")
    stable_figure(result, out / "stable_fraction")
    pngs["stable_fraction"] = Path("stable_fraction.png")
    return pngs


def summary(result: RobustnessResult, claims: list[dict[str, Any]]) -> dict[str, Any]:
    """The JSON document of a study: settings, meta, stable fractions, bands, claims.

    Parameters
    ----------
    result : RobustnessResult
        The study.
    claims : list of dict
        The evaluated claims (:func:`pmsmlab.report.robustness_claims.evaluate_claims`).

    Returns
    -------
    dict
    """
    fr = result.settings.frequencies
    band_doc = {}
    for key in ("stiffness_db", "bode_gain_db", "bode_phase_deg"):
        band_doc[key] = [
            {"controller": c, "delay_periods": d, **v}
            for (c, d), v in bands(result.rows, key, fr).items()
        ]
    return {
        "settings": settings_dict(result.settings),
        "meta": result.meta,
        "factors": result.factors,
        "stable_fractions": stable_fractions(result.rows),
        "frequencies_hz": list(fr),
        "bands": band_doc,
        "claims": claims,
    }


def write_robustness(
    result: RobustnessResult, out: str | Path, claims: list[dict[str, Any]]
) -> tuple[list[Path], dict[str, Path]]:
    """Write the CSV, JSON and figures of the study (atomically).

    Parameters
    ----------
    result : RobustnessResult
        The study.
    out : str or Path
        The folder.
    claims : list of dict
        The evaluated claims, for the JSON.

    Returns
    -------
    (list of Path, dict)
        The data files written, and the figures (:func:`figures`).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    columns = list(dict.fromkeys(k for r in result.rows for k in r))
    paths = [atomic_write_text(out / CSV, csv_rows_text(result.rows, columns))]
    if result.checks:
        paths.append(atomic_write_text(out / CHECKS_CSV, csv_rows_text(result.checks)))
    paths.append(atomic_write_text(out / JSON, json_text(summary(result, claims))))
    return paths, figures(result, out)
