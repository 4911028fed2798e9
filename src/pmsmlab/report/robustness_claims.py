"""Statements about a robustness study, each decided from its rows by an explicit criterion.

The paper makes no statement about parameter error, so these are this project's questions,
in the claims discipline of :mod:`pmsmlab.report.claims`: a statement, the criterion in
words, and a pure check of the tables returning a
:class:`~pmsmlab.report.claims.model.Verdict` (``holds``, ``does not hold``, or ``not
comparable`` when the rows lack what the check needs, e.g. a controller not in the study).
Shares are over the drawn plants (draw 0, the nominal plant, is left out).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pmsmlab.report.claims.model import FAILS, HOLDS, NOT_COMPARABLE, NotComparableError, Verdict
from pmsmlab.report.sweeps import TOL_DB, TOL_DEG

Rows = list[dict[str, Any]]
#: Rank correlation below which a figure is said to fall with a factor.
FALLS_WITH = -0.5


@dataclass(frozen=True)
class Tables:
    """What the checks read: the study's rows, its check rows, its frequencies (Hz)."""

    rows: Rows
    checks: Rows
    frequencies: tuple[float, ...]


@dataclass(frozen=True)
class RobustnessClaim:
    """One statement and its check."""

    id: str
    statement: str
    criterion: str
    check: Callable[[Tables], Verdict]


def _drawn(t: Tables, controller: str, delay: int) -> Rows:
    rows = [
        r
        for r in t.rows
        if r["draw"] > 0 and r["controller"] == controller and r["delay_periods"] == delay
    ]
    if not rows:
        raise NotComparableError(f"not in this study: {controller} with delay {delay}")
    return rows


def _share(rows: Rows, key: str) -> tuple[int, int]:
    return sum(bool(r[key]) for r in rows), len(rows)


def _all_stable(controller: str, delay: int) -> Callable[[Tables], Verdict]:
    def check(t: Tables) -> Verdict:
        s, n = _share(_drawn(t, controller, delay), "stable")
        measured = f"{controller} stable on {s} of {n} drawn plants ({100 * s / n:.1f} %)"
        ok = s == n
        return Verdict(
            HOLDS if ok else FAILS,
            measured,
            "every spectral radius < 1" if ok else f"{n - s} plants with rho >= 1",
            values={"stable": s, "draws": n},
        )

    return check


def _none_stable(controller: str, delay: int) -> Callable[[Tables], Verdict]:
    def check(t: Tables) -> Verdict:
        s, n = _share(_drawn(t, controller, delay), "stable")
        measured = f"{controller} stable on {s} of {n} drawn plants ({100 * s / n:.1f} %)"
        return Verdict(
            HOLDS if s == 0 else FAILS,
            measured,
            "every spectral radius >= 1" if s == 0 else f"{s} plants with rho < 1",
            values={"stable": s, "draws": n},
        )

    return check


def check_agreement(t: Tables) -> Verdict:
    """Linear verdict against the simulated tracking run, on every row.

    Parameters
    ----------
    t : Tables
        The study's tables.
    """
    rows = [r for r in t.rows if r["draw"] > 0]
    if not rows:
        raise NotComparableError("no drawn plants")
    bad = [r for r in rows if not r["verdicts_agree"]]
    measured = f"{len(rows) - len(bad)} of {len(rows)} rows agree"
    ev = tuple(
        {
            k: r[k]
            for k in ("draw", "delay_periods", "controller", "rho", "sim_status", "sim_settles")
        }
        for r in bad[:10]
    )
    return Verdict(
        HOLDS if not bad else FAILS,
        measured,
        "every stable row settles and every unstable one does not"
        if not bad
        else f"{len(bad)} rows disagree",
        evidence_rows=ev,
        evidence_table="robustness",
        values={"disagree": len(bad), "rows": len(rows)},
    )


def check_prediction(t: Tables) -> Verdict:
    """Measured stiffness against the linear prediction on the check subset.

    Parameters
    ----------
    t : Tables
        The study's tables.
    """
    pts = [c for c in t.checks if not c["error"] and not c["limiters"]]
    if not pts:
        raise NotComparableError("no check sweep points without a limiter")
    d_db = max(abs(c["delta_db"]) for c in pts)
    d_deg = max(abs(c["delta_deg"]) for c in pts)
    bad = [c for c in pts if abs(c["delta_db"]) > TOL_DB or abs(c["delta_deg"]) > TOL_DEG]
    n_draws = len({c["draw"] for c in t.checks})
    measured = (
        f"{len(pts)} points on {n_draws} drawn plants: largest |Δ| {d_db:.3f} dB, {d_deg:.2f}°"
    )
    return Verdict(
        HOLDS if not bad else FAILS,
        measured,
        "every point within tolerance" if not bad else f"{len(bad)} points outside",
        evidence_rows=tuple(bad[:10]),
        evidence_table="checks",
        values={
            "max_delta_db": d_db,
            "max_delta_deg": d_deg,
            "points": len(pts),
            "outside": len(bad),
        },
    )


def _paired(t: Tables, a: str, b: str, delay: int, key: str) -> list[tuple[float, float]]:
    ra = {r["draw"]: r for r in _drawn(t, a, delay) if r["stable"]}
    rb = {r["draw"]: r for r in _drawn(t, b, delay) if r["stable"]}
    pairs = [(ra[i][key], rb[i][key]) for i in sorted(set(ra) & set(rb))]
    pairs = [(x, y) for x, y in pairs if not (math.isnan(x) or math.isnan(y))]
    if not pairs:
        raise NotComparableError(f"no drawn plant on which {a} and {b} are both stable")
    return pairs


def _exceeds(a: str, b: str, delay: int, key: str, what: str) -> Callable[[Tables], Verdict]:
    def check(t: Tables) -> Verdict:
        k = key if key != "stiffness_low" else f"stiffness_db@{t.frequencies[0]:.4g}Hz"
        pairs = _paired(t, a, b, delay, k)
        n_ok = sum(x > y for x, y in pairs)
        measured = f"{n_ok} of {len(pairs)} plants ({100 * n_ok / len(pairs):.1f} %)"
        margin = min(x - y for x, y in pairs)
        return Verdict(
            HOLDS if n_ok == len(pairs) else FAILS,
            measured,
            f"smallest margin {margin:.3g} ({what})",
            values={"holds_on": n_ok, "pairs": len(pairs), "min_margin": margin},
        )

    return check


def _rank_corr(x: Sequence[float], y: Sequence[float]) -> float:
    rx = np.argsort(np.argsort(x)).astype(float)
    ry = np.argsort(np.argsort(y)).astype(float)
    return float(np.corrcoef(rx, ry)[0, 1])


def _falls_with_inertia(controller: str) -> Callable[[Tables], Verdict]:
    def check(t: Tables) -> Verdict:
        rows = [
            r for r in _drawn(t, controller, 0) if r["stable"] and not math.isnan(r["bandwidth_hz"])
        ]
        if len(rows) < 3:
            raise NotComparableError(f"fewer than 3 stable plants of {controller}")
        rho = _rank_corr([r["J_factor"] for r in rows], [r["bandwidth_hz"] for r in rows])
        return Verdict(
            HOLDS if rho < FALLS_WITH else FAILS,
            f"rank correlation of J with the bandwidth {rho:.3f} ({len(rows)} plants)",
            f"criterion < {FALLS_WITH:g}",
            values={"spearman": rho},
        )

    return check


def catalogue(controllers: Sequence[str]) -> list[RobustnessClaim]:
    """The statements a study of ``controllers`` (display names) can decide.

    Parameters
    ----------
    controllers : sequence of str
        Display names in the study.

    Returns
    -------
    list of RobustnessClaim
    """
    out = [
        RobustnessClaim(
            f"R-stable-{c}",
            f"Without a computation delay, {c} stays stable on every drawn plant.",
            "spectral radius of the sampled-data closed loop < 1 on every drawn plant, delay 0",
            _all_stable(c, 0),
        )
        for c in controllers
        if c != "MPC-1d"
    ]
    out += [
        RobustnessClaim(
            "R-mpc1-delay",
            "With a one-period delay, the paper's MPC (MPC-1) is unstable on every drawn plant.",
            "spectral radius >= 1 on every drawn plant, delay 1",
            _none_stable("MPC-1", 1),
        ),
        RobustnessClaim(
            "R-mpc1d-delay",
            "With a one-period delay, the delay-compensated MPC "
            "(MPC-1d) stays stable on every drawn plant.",
            "spectral radius < 1 on every drawn plant, delay 1",
            _all_stable("MPC-1d", 1),
        ),
        RobustnessClaim(
            "R-agree",
            "The linear stability verdict agrees with simulation: a "
            "plant called unstable trips, diverges or ends on a limiter; a stable "
            "one settles.",
            "verdicts_agree on every row (sim_settles as defined in pmsmlab.analysis.robustness)",
            check_agreement,
        ),
        RobustnessClaim(
            "R-prediction",
            "On the check subset, the simulated stiffness sweep agrees with the linear prediction.",
            f"|Δ| <= {TOL_DB:g} dB and <= {TOL_DEG:g}° at every point without an active limiter",
            check_prediction,
        ),
    ]
    for pi in ("PI-1", "PI-2"):
        out.append(
            RobustnessClaim(
                f"R-stiffer-{pi}",
                f"The paper's verdict survives parameter error: MPC-1 is "
                f"stiffer than {pi} at the lowest frequency on every drawn plant.",
                f"stiffness (dB) of MPC-1 > {pi} at the lowest frequency on every drawn plant on "
                "which both are stable, delay 0",
                _exceeds("MPC-1", pi, 0, "stiffness_low", "dB"),
            )
        )
        out.append(
            RobustnessClaim(
                f"R-bandwidth-{pi}",
                f"MPC-1's closed-loop speed bandwidth exceeds {pi}'s on every drawn plant.",
                f"linear −3 dB bandwidth of MPC-1 > {pi} on every drawn plant on "
                "which both are stable, delay 0",
                _exceeds("MPC-1", pi, 0, "bandwidth_hz", "Hz"),
            )
        )
        out.append(
            RobustnessClaim(
                f"R-inertia-{pi}",
                f"A larger plant inertia lowers {pi}'s closed-loop bandwidth.",
                f"rank correlation of J / J_nominal with the −3 dB bandwidth < {FALLS_WITH:g}, "
                "delay 0",
                _falls_with_inertia(pi),
            )
        )
    return out


def evaluate_claims(rows: Rows, checks: Rows, frequencies: Sequence[float]) -> list[dict[str, Any]]:
    """Every statement of :func:`catalogue` with its verdict, as plain rows.

    Parameters
    ----------
    rows : list of dict
        The study's rows.
    checks : list of dict
        The check-sweep rows.
    frequencies : sequence of float
        The study's frequencies (Hz).

    Returns
    -------
    list of dict
        ``id, statement, criterion, verdict, measured, reason, values, evidence``.
    """
    t = Tables(rows, checks, tuple(frequencies))
    names = list(dict.fromkeys(r["controller"] for r in rows))
    out = []
    for c in catalogue(names):
        try:
            v = c.check(t)
        except NotComparableError as exc:
            v = Verdict(NOT_COMPARABLE, "", exc.reason)
        out.append(
            {
                "id": c.id,
                "statement": c.statement,
                "criterion": c.criterion,
                "verdict": v.verdict,
                "measured": v.measured,
                "reason": v.reason,
                "values": v.values,
                "evidence": list(v.evidence_rows),
            }
        )
    return out


__all__ = [
    "FAILS",
    "HOLDS",
    "NOT_COMPARABLE",
    "RobustnessClaim",
    "Tables",
    "catalogue",
    "check_agreement",
    "check_prediction",
    "evaluate_claims",
]
