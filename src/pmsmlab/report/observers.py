"""The observer protocol's report section on the study model: its claims, figures, files
and terminal summary (:mod:`pmsmlab.analysis.observer_protocol`).

Files: ``observers.csv`` (one row per run: observer, controller, mode, speed, load,
parameter error, angle error RMS and peak in electrical degrees, speed-estimate error,
mean speed, stable, convergence time, lowest stable speed, status), ``observers.json``
(settings, the lowest stable speeds, the claims). Figures (PNG and SVG), one per observer:
``angle_error_<observer>``, the steady angle error RMS against speed per controller and
load, unstable points marked.

Claims, each computed from the rows: the model-based observers' RMS angle error at the
anchor point (0.5 p.u., half the rated torque; :data:`ANCHOR_RMS_DEG`), the injection's
at standstill under load (:data:`INJECTION_RMS_DEG`), convergence from the initial error
within :data:`CONVERGE_S`, and an observer that cannot run on the motor reported unusable.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pmsmlab.analysis.observer_protocol import COLUMNS, ProtocolResult
from pmsmlab.analysis.observer_response import FREQUENCIES, MARGINAL, RESPONSE_COLUMNS
from pmsmlab.files import csv_rows_text, json_text
from pmsmlab.observers.config import MODEL_BASED
from pmsmlab.report.builder import DataFile, StudyFigure, StudyReport, rows_table
from pmsmlab.report.document import Section
from pmsmlab.report.study import (
    Claim,
    ClaimResult,
    NotComparableError,
    decide,
    evaluate,
    format_claims,
    number,
)
from pmsmlab.report.style import color, new_figure, save_figure

CSV = "observers.csv"
RESPONSE_CSV = "response.csv"
JSON = "observers.json"
#: The linear prediction with the observer against the simulated stiffness (dB), on the
#: loops whose largest pole is inside the unit circle (or on it: an unused integrator).
PREDICTION_DB = 1.0
#: The anchor point (p.u. speed, p.u. load) and the model-based observers' bound there
#: (electrical degrees RMS).
ANCHOR = (0.5, 0.5)
ANCHOR_RMS_DEG = 0.25
#: The injection's bound at standstill (electrical degrees RMS), at any load of the grid.
INJECTION_RMS_DEG = 1.0
#: Convergence from the initial error within this (s).
CONVERGE_S = 0.2


@dataclass(frozen=True)
class Tables:
    """What the checks read: the protocol's rows and its response table."""

    rows: list[dict[str, Any]]
    response: list[dict[str, Any]]


def _rows(t: Tables, **match: Any) -> list[dict[str, Any]]:
    rows = [r for r in t.rows if all(r[k] == v for k, v in match.items())]
    if not rows:
        raise NotComparableError(f"not in this protocol: {match}")
    return rows


def _anchor(t: Tables):
    rows = [
        r
        for r in _rows(t, mode="steady", parameter_error="none")
        if r["observer"] in MODEL_BASED and (r["speed_pu"], r["load_pu"]) == ANCHOR
    ]
    if not rows:
        raise NotComparableError("no model-based observer at 0.5 p.u., 0.5 p.u. load")
    worst = max(rows, key=lambda r: _num(r["angle_error_rms_deg"]))
    rms = _num(worst["angle_error_rms_deg"])
    return decide(
        rms <= ANCHOR_RMS_DEG and all(r["stable"] for r in rows),
        f"worst {number(rms, '.3g')}° RMS ({worst['observer']} with {worst['controller']})",
        f"every model-based observer within {ANCHOR_RMS_DEG}°",
        f"above {ANCHOR_RMS_DEG}° or unstable",
        rms=rms,
    )


def _injection(t: Tables):
    rows = [
        r
        for r in _rows(t, mode="steady", parameter_error="none", observer="injection")
        if r["speed_pu"] == 0.0 and r["load_pu"] > 0.0
    ]
    if not rows:
        raise NotComparableError("no injection row at zero speed under load")
    if any(not math.isfinite(_num(r["angle_error_rms_deg"])) for r in rows):
        return decide(False, rows[0]["status"], "", "the injection gave no estimate")
    worst = max(rows, key=lambda r: _num(r["angle_error_rms_deg"]))
    rms = _num(worst["angle_error_rms_deg"])
    return decide(
        rms <= INJECTION_RMS_DEG and all(r["stable"] for r in rows),
        f"worst {number(rms, '.3g')}° RMS ({worst['controller']}, load {worst['load_pu']:g} p.u.)",
        f"within {INJECTION_RMS_DEG}° at standstill",
        f"above {INJECTION_RMS_DEG}° or unstable",
        rms=rms,
    )


def _converge(t: Tables):
    rows = [r for r in _rows(t, mode="converge") if r["observer"] in MODEL_BASED]
    if not rows:
        raise NotComparableError("no model-based observer in the protocol")
    times = [_num(r["convergence_s"]) for r in rows]
    worst = max(times, key=lambda x: math.inf if not math.isfinite(x) else x)
    return decide(
        all(math.isfinite(x) and x <= CONVERGE_S for x in times),
        f"slowest {number(worst, '.3g')} s",
        f"every model-based observer within {CONVERGE_S} s",
        "one did not converge in time",
        worst=worst,
    )


def _unusable(t: Tables):
    rows = [r for r in t.rows if str(r["status"]).startswith("unusable")]
    steady = [r for r in t.rows if r["observer"] == "injection"]
    if not steady:
        raise NotComparableError("no injection in the protocol")
    if not rows:
        return decide(True, "the injection ran on this motor", "it has saliency", "")
    honest = all(not math.isfinite(_num(r["angle_error_rms_deg"])) for r in rows)
    return decide(
        honest,
        f"{len(rows)} rows reported unusable: {rows[0]['status'][:80]}",
        "no figure given for an observer that cannot work",
        "a figure was reported",
    )


def _prediction(t: Tables):
    rows = [r for r in t.response if r["max_pole"] < MARGINAL]
    if not rows:
        raise NotComparableError("no linearly stable loop in the response table")
    gaps = [
        (abs(r[f"stiffness_{f:g}Hz_sim_dB"] - r[f"stiffness_{f:g}Hz_pred_dB"]), r, f)
        for r in rows
        for f in FREQUENCIES
    ]
    worst = max(gaps, key=lambda g: g[0] if math.isfinite(g[0]) else math.inf)
    gap, r, f = worst
    unstable = [
        f"{x['controller']}/{x['observer']}" for x in t.response if x["max_pole"] >= MARGINAL
    ]
    tail = f"; linearly unstable: {', '.join(unstable)}" if unstable else ""
    return decide(
        math.isfinite(gap) and gap <= PREDICTION_DB,
        f"largest gap {number(gap, '.3g')} dB ({r['controller']} with {r['observer']} at "
        f"{f:g} Hz){tail}",
        f"every stable loop within {PREDICTION_DB} dB",
        f"a gap above {PREDICTION_DB} dB",
        gap=gap,
    )


def _num(x: Any) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def catalogue() -> list[Claim]:
    """The protocol's claims (module docstring)."""
    return [
        Claim(
            "O1",
            "The model-based observers keep the angle within 0.25° RMS at 0.5 p.u. under "
            "half the rated torque (motulator's flux observer: 0.11° RMS there).",
            f"largest RMS angle error of the steady rows at {ANCHOR} <= {ANCHOR_RMS_DEG}°",
            _anchor,
            slug="anchor",
        ),
        Claim(
            "O2",
            "The square-wave injection holds the angle at standstill under load within 1° "
            "(motulator's: 0.01-0.03°).",
            f"largest RMS angle error of its zero-speed loaded rows <= {INJECTION_RMS_DEG}°",
            _injection,
            slug="injection",
        ),
        Claim(
            "O3",
            "Each model-based observer recovers from the initial angle error at 0.5 p.u.",
            f"convergence time <= {CONVERGE_S} s",
            _converge,
            slug="converge",
        ),
        Claim(
            "O4",
            "An observer that cannot see the angle on this motor is reported unusable, "
            "not given a number.",
            "every 'unusable' row has no angle figure",
            _unusable,
            slug="unusable",
        ),
        Claim(
            "O5",
            "The linear loop with the observer's error dynamics predicts the sensorless "
            "stiffness the simulation measures.",
            f"|simulated - predicted| <= {PREDICTION_DB} dB at each frequency of every "
            "linearly stable loop of the response table",
            _prediction,
            needs=("response",),
            slug="prediction",
        ),
    ]


def error_figure(result: ProtocolResult, observer: str, stem: Path) -> list[Path]:
    """RMS angle error against speed for one observer, per controller and load.

    Parameters
    ----------
    result : ProtocolResult
        The protocol.
    observer : str
        The observer kind.
    stem : Path
        Output path without suffix.
    """
    fig, axes = new_figure(1, 1, figsize=(7, 3.6), layout="constrained")

    ax = np.atleast_1d(axes).ravel()[0]
    rows = [
        r
        for r in result.rows
        if r["observer"] == observer and r["mode"] == "steady" and r["parameter_error"] == "none"
    ]
    styles = ("-", "--", ":", "-.")
    for ctrl in result.settings.controllers:
        for i, ld in enumerate(result.settings.loads):
            pts = [r for r in rows if r["controller"] == ctrl and r["load_pu"] == ld]
            x = [r["speed_pu"] for r in pts]
            y = [max(_num(r["angle_error_rms_deg"]), 1e-4) for r in pts]
            c = color(ctrl.upper())
            ax.plot(
                x, y, styles[i % 4], color=c, marker="o", ms=3, label=f"{ctrl}, load {ld:g} p.u."
            )
            bad = [(a, b) for a, b, r in zip(x, y, pts, strict=True) if not r["stable"]]
            if bad:
                ax.plot(*zip(*bad, strict=True), "x", color=c, ms=7)
    ax.set_yscale("log")
    ax.set_xlabel("speed reference (p.u.)")
    ax.set_ylabel("angle error RMS (electrical °)")
    ax.set_title(f"{observer}: steady angle error (x: unstable; below 1e-4° drawn at 1e-4°)")
    ax.legend(fontsize=7)
    return save_figure(fig, stem)


def observers_report(result: ProtocolResult, command: str) -> tuple[StudyReport, list[ClaimResult]]:
    """The study report of the protocol and its evaluated claims.

    Parameters
    ----------
    result : ProtocolResult
        The protocol.
    command : str
        The command line that regenerates it.
    """
    claims = evaluate(Tables(result.rows, result.response), catalogue())
    lowest = [
        {k: r[k] for k in ("observer", "controller", "parameter_error", "lowest_stable_speed_pu")}
        | {"never_lost": r["stable"]}
        for r in result.lowest
    ]
    conv = [
        {k: r[k] for k in ("observer", "controller", "speed_pu", "convergence_s")}
        for r in result.rows
        if r["mode"] == "converge"
    ]
    meta = dict(result.meta, lowest=lowest, claims=[c.record() for c in claims])
    sections = (
        Section(
            "lowest",
            ("Lowest stable speed at rated torque",),
            [
                rows_table(
                    lowest,
                    (
                        "observer",
                        "controller",
                        "parameter_error",
                        "lowest_stable_speed_pu",
                        "never_lost",
                    ),
                    id="lowest",
                )
            ],
        ),
        Section(
            "convergence",
            ("Convergence from the initial angle error",),
            [rows_table(conv, ("observer", "controller", "speed_pu", "convergence_s"), id="conv")],
        ),
        Section(
            "response",
            ("Sensored against each observer: stiffness, bandwidth, tracking",),
            [rows_table(result.response, RESPONSE_COLUMNS, id="response")],
        ),
    )
    figures = tuple(
        StudyFigure(
            f"angle_error_{o}",
            f"{o}: RMS angle error against the speed reference, per controller and load "
            f"(rated torque {result.meta['rated_torque_Nm']:g} N m)",
            functools.partial(error_figure, result, o),
        )
        for o in result.settings.observers
    )
    study = StudyReport(
        title=("Observers: the sensorless protocol",),
        intro=(f"Regenerate with: {command}",),
        claims=tuple(claims),
        sections=sections,
        figures=figures,
        files=(
            DataFile(Path(CSV), "one row per run", csv_rows_text(result.rows, COLUMNS)),
            DataFile(
                Path(RESPONSE_CSV),
                "each controller sensored and with each observer",
                csv_rows_text(result.response, RESPONSE_COLUMNS),
            ),
            DataFile(
                Path(JSON), "settings, lowest stable speeds, claims", json_text(meta, default=str)
            ),
        ),
    )
    return study, claims


def terminal_summary(result: ProtocolResult, claims: list[ClaimResult], out: Path) -> str:
    """What the command prints: the rows' count, the lowest stable speeds, the claims.

    Parameters
    ----------
    result : ProtocolResult
        The protocol.
    claims : list of ClaimResult
        Its claims.
    out : Path
        Its folder.
    """
    lines = [f"pmsmlab observers: {len(result.rows)} runs in {out / CSV}", ""]
    lines.append("lowest stable speed at rated torque (p.u.; 'never lost': down to it):")
    for r in result.lowest:
        tag = "never lost" if r["stable"] else "lost"
        lines.append(
            f"  {r['observer']:<14} {r['controller']:<8} {r['parameter_error']:<10} "
            f"{_num(r['lowest_stable_speed_pu']):+.3f} ({tag})"
        )
    if result.response:
        lines += ["", f"sensored against each observer ({out / RESPONSE_CSV}):"]
        lines.append(
            f"  {'controller':<10} {'observer':<14} {'max|z|':>7} {'S2 pred':>8} {'S2 sim':>8} "
            f"{'S20 pred':>9} {'S20 sim':>8} {'bw Hz':>7} {'rise ms':>8} {'dip':>7} "
            f"{'angle°':>7}"
        )
        for r in result.response:
            lines.append(
                f"  {r['controller']:<10} {r['observer']:<14} {r['max_pole']:7.4f} "
                f"{r['stiffness_2Hz_pred_dB']:8.2f} {r['stiffness_2Hz_sim_dB']:8.2f} "
                f"{r['stiffness_20Hz_pred_dB']:9.2f} {r['stiffness_20Hz_sim_dB']:8.2f} "
                f"{_num(r['bandwidth_hz']):7.2f} {1e3 * _num(r['rise_time_s']):8.1f} "
                f"{_num(r['dip_rad_s']):7.3f} {_num(r['angle_rms_deg']):7.3f}"
            )
        lines.append("  (stiffness S in dB of |T_L/w_m| at 2 and 20 Hz; dip in rad/s)")
    lines += ["", format_claims(claims)]
    return "\n".join(lines)
