"""The statements of a robustness study, each decided from its tables by an explicit
criterion (the study model of :mod:`pmsmlab.report.study`).

The paper makes no statement about parameter error, so these are this project's questions.
Shares are over the drawn plants (draw 0, the nominal plant, is left out). A statement about
a controller or delay that is not in the study is "not comparable".
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pmsmlab.analysis.bandwidth import RESONANT_DB
from pmsmlab.report.study import Claim, NotComparableError, Verdict, decide
from pmsmlab.report.sweeps import TOL_DB, TOL_DEG

Rows = list[dict[str, Any]]
#: Rank correlation below which a figure is said to fall with a factor.
FALLS_WITH = -0.5


@dataclass(frozen=True)
class Tables:
    """What the checks read: the study's rows, its check rows and its frequencies (Hz)."""

    rows: Rows
    checks: Rows
    frequencies: tuple[float, ...]


def _drawn(t: Tables, controller: str, delay: int) -> Rows:
    rows = [
        r
        for r in t.rows
        if r["draw"] > 0 and r["controller"] == controller and r["delay_periods"] == delay
    ]
    if not rows:
        raise NotComparableError(f"not in this study: {controller} with delay {delay}")
    return rows


def _stability(controller: str, delay: int, every: bool) -> Callable[[Tables], Verdict]:
    """Stable on every drawn plant (``every``) or on none."""

    def check(t: Tables) -> Verdict:
        rows = _drawn(t, controller, delay)
        s, n = sum(bool(r["stable"]) for r in rows), len(rows)
        measured = f"{controller} stable on {s} of {n} drawn plants ({100 * s / n:.1f} %)"
        if every:
            return decide(
                s == n,
                measured,
                "every spectral radius < 1",
                f"{n - s} plants with rho >= 1",
                stable=s,
                draws=n,
            )
        return decide(
            s == 0,
            measured,
            "every spectral radius >= 1",
            f"{s} plants with rho < 1",
            stable=s,
            draws=n,
        )

    return check


def check_agreement(t: Tables) -> Verdict:
    """Linear verdict against the simulated tracking run, on every drawn row.

    Parameters
    ----------
    t : Tables
        The study's tables.
    """
    rows = [r for r in t.rows if r["draw"] > 0]
    if not rows:
        raise NotComparableError("no drawn plants")
    bad = [r for r in rows if not r["verdicts_agree"]]
    keys = ("draw", "delay_periods", "controller", "rho", "sim_status", "sim_settles")
    v = decide(
        not bad,
        f"{len(rows) - len(bad)} of {len(rows)} rows agree",
        "every stable row settles and every unstable one does not",
        f"{len(bad)} rows disagree",
        disagree=len(bad),
        rows=len(rows),
    )
    ev = tuple({k: r[k] for k in keys} for r in bad[:10])
    return Verdict(v.verdict, v.measured, v.reason, ev, "robustness", v.values)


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
    v = decide(
        not bad,
        f"{len(pts)} points on {n_draws} drawn plants: largest |Δ| {d_db:.3f} dB, {d_deg:.2f}°",
        "every point within tolerance",
        f"{len(bad)} points outside",
        max_delta_db=d_db,
        max_delta_deg=d_deg,
        points=len(pts),
        outside=len(bad),
    )
    return Verdict(v.verdict, v.measured, v.reason, tuple(bad[:10]), "checks", v.values)


def _stable_rows(t: Tables, controller: str, delay: int) -> dict[int, dict[str, Any]]:
    return {r["draw"]: r for r in _drawn(t, controller, delay) if r["stable"]}


def _peaks(rows: Sequence[dict[str, Any]], controller: str) -> str:
    """``"; MPC-1's curve peaks up to +11.8 dB"`` when a bandwidth comes from a resonant
    curve, else ``""``."""
    worst = max((r["resonance_peak_db"] for r in rows), default=math.nan)
    return f"; {controller}'s curve peaks up to {worst:+.1f} dB" if worst > RESONANT_DB else ""


def _exceeds(a: str, b: str, delay: int, key: str, what: str) -> Callable[[Tables], Verdict]:
    """``a``'s ``key`` above ``b``'s on every drawn plant where both are stable."""

    def check(t: Tables) -> Verdict:
        k = key if key != "stiffness_low" else f"stiffness_db@{t.frequencies[0]:.4g}Hz"
        ra, rb = _stable_rows(t, a, delay), _stable_rows(t, b, delay)
        both = [
            i
            for i in sorted(set(ra) & set(rb))
            if not (math.isnan(ra[i][k]) or math.isnan(rb[i][k]))
        ]
        if not both:
            raise NotComparableError(f"no drawn plant on which {a} and {b} are both stable")
        n_ok = sum(ra[i][k] > rb[i][k] for i in both)
        margin = min(ra[i][k] - rb[i][k] for i in both)
        measured = f"{n_ok} of {len(both)} plants ({100 * n_ok / len(both):.1f} %)"
        if key == "bandwidth_hz":
            measured += _peaks([ra[i] for i in both], a) + _peaks([rb[i] for i in both], b)
        return decide(
            n_ok == len(both),
            measured,
            f"smallest margin {margin:.3g} ({what})",
            f"smallest margin {margin:.3g} ({what})",
            holds_on=n_ok,
            pairs=len(both),
            min_margin=margin,
        )

    return check


def rank_correlation(x: Sequence[float], y: Sequence[float]) -> float:
    """Spearman's rank correlation of ``x`` and ``y`` (no ties expected).

    Parameters
    ----------
    x, y : sequence of float
        Paired values.
    """
    rx = np.argsort(np.argsort(x)).astype(float)
    ry = np.argsort(np.argsort(y)).astype(float)
    return float(np.corrcoef(rx, ry)[0, 1])


def _falls_with_inertia(controller: str) -> Callable[[Tables], Verdict]:
    def check(t: Tables) -> Verdict:
        rows = [
            r for r in _stable_rows(t, controller, 0).values() if not math.isnan(r["bandwidth_hz"])
        ]
        if len(rows) < 3:
            raise NotComparableError(f"fewer than 3 stable plants of {controller}")
        rho = rank_correlation([r["J_factor"] for r in rows], [r["bandwidth_hz"] for r in rows])
        measured = f"rank correlation of J with the bandwidth {rho:.3f} ({len(rows)} plants)"
        reason = f"criterion < {FALLS_WITH:g}"
        return decide(
            rho < FALLS_WITH, measured + _peaks(rows, controller), reason, reason, spearman=rho
        )

    return check


def catalogue(controllers: Sequence[str]) -> list[Claim]:
    """The statements a study of ``controllers`` (display names) can decide.

    Parameters
    ----------
    controllers : sequence of str
        Display names in the study.

    Returns
    -------
    list of Claim
        Their checks read :class:`Tables`.
    """
    out = [
        Claim(
            f"R-stable-{c}",
            f"Without a computation delay, {c} stays stable on every drawn plant.",
            "spectral radius of the sampled-data closed loop < 1 on every drawn plant, delay 0",
            _stability(c, 0, every=True),
        )
        for c in controllers
        if c != "MPC-1d"
    ]
    out += [
        Claim(
            "R-mpc1-delay",
            "With a one-period delay, the paper's MPC (MPC-1) is unstable on every drawn plant.",
            "spectral radius >= 1 on every drawn plant, delay 1",
            _stability("MPC-1", 1, every=False),
        ),
        Claim(
            "R-mpc1d-delay",
            "With a one-period delay, the delay-compensated MPC "
            "(MPC-1d) stays stable on every drawn plant.",
            "spectral radius < 1 on every drawn plant, delay 1",
            _stability("MPC-1d", 1, every=True),
        ),
        Claim(
            "R-agree",
            "The linear stability verdict agrees with simulation: a plant called unstable "
            "trips, diverges or ends on a limiter; a stable one settles.",
            "verdicts_agree on every row (sim_settles as defined in pmsmlab.analysis.robustness)",
            check_agreement,
        ),
        Claim(
            "R-prediction",
            "On the check subset, the simulated stiffness sweep agrees with the linear prediction.",
            f"|Δ| <= {TOL_DB:g} dB and <= {TOL_DEG:g}° at every point without an active limiter",
            check_prediction,
        ),
    ]
    for pi in ("PI-1", "PI-2"):
        out += [
            Claim(
                f"R-stiffer-{pi}",
                f"The paper's verdict survives parameter error: MPC-1 is stiffer than {pi} at "
                "the lowest frequency on every drawn plant.",
                f"stiffness (dB) of MPC-1 > {pi} at the lowest frequency on every drawn plant "
                "on which both are stable, delay 0",
                _exceeds("MPC-1", pi, 0, "stiffness_low", "dB"),
            ),
            Claim(
                f"R-bandwidth-{pi}",
                f"MPC-1's closed-loop speed bandwidth exceeds {pi}'s on every drawn plant.",
                f"small-signal −3 dB bandwidth of MPC-1 > {pi} on every drawn plant on which "
                f"both are stable, delay 0 (resonance peaks above {RESONANT_DB:g} dB named)",
                _exceeds("MPC-1", pi, 0, "bandwidth_hz", "Hz"),
            ),
            Claim(
                f"R-inertia-{pi}",
                f"A larger plant inertia lowers {pi}'s closed-loop bandwidth.",
                f"rank correlation of J / J_nominal with the −3 dB bandwidth < {FALLS_WITH:g}, "
                "delay 0",
                _falls_with_inertia(pi),
            ),
        ]
    return out
