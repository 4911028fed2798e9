"""Claims of the switching-frequency study: the paper's motivation from the data.

The paper compares the controllers at 1 kHz because high-power drives switch that slowly.
The question it leaves open: at which switching frequency would each PI tuning reach what
the MPC reaches at 1 kHz? Each statement here is a :class:`~pmsmlab.report.study.Claim`
decided from the study's rows (:func:`pmsmlab.analysis.switching.study_point`) by an
explicit criterion. Every bandwidth a verdict quotes comes with its curve's resonance peak
when that peak exceeds :data:`~pmsmlab.analysis.bandwidth.RESONANT_DB`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from pmsmlab.analysis.bandwidth import bandwidth_text, bench_text
from pmsmlab.report.study import (
    FAILS,
    HOLDS,
    Claim,
    ClaimResult,
    Verdict,
    check,
    evaluate,
    not_measured,
)

Rows = Sequence[Mapping[str, Any]]

#: The rate the MPC is taken at (Hz): the paper's.
REFERENCE_F_SW = 1000.0
#: "Roughly as 1/f_sw": the exponent of the log-log fit of ripple against f_sw within this
#: band. The ideal ripple (R = 0, back-EMF frozen over a period) is exactly proportional to
#: T_s; the resistive decay over a period (T_s/τ_e = 0.8 at 500 Hz) and the rotation during
#: it change it by a few per cent at most, so ±0.1 separates 1/f_sw from 1/sqrt(f_sw) or
#: 1/f_sw² without being sensitive to them.
RIPPLE_EXPONENT_BAND = (-1.1, -0.9)
#: The figures a PI must reach: bandwidth (Hz, larger is better) and 2 Hz stiffness (dB).
MATCH_FIGURES = ("bandwidth_hz", "stiffness_2hz_db")


def _ok(rows: Rows, controller: str, tuning: str) -> list[Mapping[str, Any]]:
    sel = [
        r
        for r in rows
        if r["controller"] == controller and r["tuning"] == tuning and r["status"] == "ok"
    ]
    return sorted(sel, key=lambda r: r["f_sw_hz"])


def reference_row(rows: Rows, mpc: str = "MPC-1") -> Mapping[str, Any]:
    """The MPC's row at 1 kHz with the paper's gains.

    Parameters
    ----------
    rows : sequence of mapping
        Study rows.
    mpc : str
        The MPC's display name.

    Raises
    ------
    NotComparableError
        No such row, or its status is not ok.
    """
    for r in _ok(rows, mpc, "held"):
        if r["f_sw_hz"] == REFERENCE_F_SW:
            return r
    raise not_measured(f"{mpc} with the paper's gains at {REFERENCE_F_SW:g} Hz")


def crossing_f_sw(fs: Sequence[float], values: Sequence[float], target: float) -> float:
    """The f_sw (Hz) at which ``values`` first reach ``target``, interpolated linearly in
    log f_sw between the studied rates; NaN if they never do, the first rate if already.

    Parameters
    ----------
    fs : sequence of float
        Rates (Hz), increasing.
    values : sequence of float
        The figure at each rate.
    target : float
        The level to reach.
    """
    prev = None
    for f, v in zip(fs, values, strict=True):
        if math.isfinite(v) and v >= target:
            if prev is None:
                return float(f)
            f0, v0 = prev
            a = (target - v0) / (v - v0)
            return float(math.exp(math.log(f0) + a * (math.log(f) - math.log(f0))))
        prev = (f, v) if math.isfinite(v) else None
    return math.nan


@check
def check_pi_matches_mpc(rows: Rows, pi: str, tuning: str, mpc: str = "MPC-1") -> Verdict:
    """Holds if at some studied f_sw the PI (in ``tuning``) reaches both the bandwidth and
    the 2 Hz stiffness of the MPC with the paper's gains at 1 kHz: ``bandwidth_hz >=`` and
    ``stiffness_2hz_db >=`` the MPC's. The verdict names the lowest such rate and, for each
    figure, where it crosses the MPC's (log-interpolated).

    Parameters
    ----------
    rows : sequence of mapping
        Study rows.
    pi : str
        The PI's display name (``"PI-1"``).
    tuning : str
        ``"held"`` or ``"redesigned"``.
    mpc : str
        The MPC's display name.
    """
    ref = reference_row(rows, mpc)
    cand = _ok(rows, pi, tuning)
    if not cand:
        raise not_measured(f"{pi} ({tuning}) at a rate where its design is valid and stable")
    fs = [r["f_sw_hz"] for r in cand]
    cross = {k: crossing_f_sw(fs, [r[k] for r in cand], ref[k]) for k in MATCH_FIGURES}
    target = f"{mpc} at 1 kHz: {_bw(ref)} bandwidth, {ref['stiffness_2hz_db']:.1f} dB at 2 Hz"
    both = [r for r in cand if all(r[k] >= ref[k] for k in MATCH_FIGURES)]
    values = {
        "f_sw_match_hz": both[0]["f_sw_hz"] if both else math.nan,
        "bandwidth_crossing_f_sw_hz": cross["bandwidth_hz"],
        "stiffness_crossing_f_sw_hz": cross["stiffness_2hz_db"],
        "mpc_bandwidth_hz": ref["bandwidth_hz"],
        "mpc_stiffness_2hz_db": ref["stiffness_2hz_db"],
    }
    if both:
        r = both[0]
        return Verdict(
            HOLDS,
            f"{target}; {pi} ({tuning}) at {r['f_sw_hz']:g} Hz: "
            f"{_bw(r)}, {r['stiffness_2hz_db']:.1f} dB",
            f"{pi} ({tuning}) matches from f_sw = {r['f_sw_hz']:g} Hz (its bandwidth reaches "
            f"the MPC's from f_sw ≈ {cross['bandwidth_hz']:.0f} Hz, its 2 Hz stiffness from "
            f"f_sw ≈ {cross['stiffness_2hz_db']:.0f} Hz)",
            values=values,
        )
    best = cand[-1]
    return Verdict(
        FAILS,
        f"{target}; {pi} ({tuning}) at {best['f_sw_hz']:g} Hz: "
        f"{_bw(best)}, {best['stiffness_2hz_db']:.1f} dB",
        f"{pi} ({tuning}) reaches both at no studied rate up to {fs[-1]:g} Hz",
        tuple(_evidence(r) for r in cand),
        "switching",
        values,
    )


def ripple_exponent(rows: Rows, controller: str, tuning: str) -> float:
    """Slope of the least-squares line of log(ripple RMS) against log(f_sw) (NaN with fewer
    than three valid rates).

    Parameters
    ----------
    rows : sequence of mapping
        Study rows.
    controller, tuning : str
        The display name and the tuning.
    """
    sel = [r for r in _ok(rows, controller, tuning) if r["ripple_rms_a"] > 0]
    if len(sel) < 3:
        return math.nan
    x = np.log([r["f_sw_hz"] for r in sel])
    y = np.log([r["ripple_rms_a"] for r in sel])
    return float(np.polyfit(x, y, 1)[0])


@check
def check_ripple_scaling(rows: Rows, controller: str, tuning: str) -> Verdict:
    """Holds if :func:`ripple_exponent` lies in :data:`RIPPLE_EXPONENT_BAND`.

    Parameters
    ----------
    rows : sequence of mapping
        Study rows.
    controller, tuning : str
        The display name and the tuning.
    """
    e = ripple_exponent(rows, controller, tuning)
    if not math.isfinite(e):
        raise not_measured(f"the ripple of {controller} ({tuning}) at three or more rates")
    lo, hi = RIPPLE_EXPONENT_BAND
    measured = f"{controller} ({tuning}): ripple ∝ f_sw^{e:.3f}"
    if lo <= e <= hi:
        return Verdict(HOLDS, measured, f"exponent within [{lo:g}, {hi:g}]", values={"exponent": e})
    return Verdict(FAILS, measured, f"exponent outside [{lo:g}, {hi:g}]", values={"exponent": e})


#: The step must take less than this fraction of the period (the rest is the plant's I/O).
BUDGET_LIMIT = 1.0


@check
def check_budget(rows: Rows, controller: str, tuning: str) -> Verdict:
    """Holds if the median step time is below :data:`BUDGET_LIMIT` T_s at every studied rate
    where the design is valid and stable (this machine's Python implementation).

    Parameters
    ----------
    rows : sequence of mapping
        Study rows.
    controller, tuning : str
        The display name and the tuning.
    """
    sel = [r for r in _ok(rows, controller, tuning) if math.isfinite(r["budget_fraction"])]
    if not sel:
        raise not_measured(f"the step time of {controller} ({tuning})")
    worst = max(sel, key=lambda r: r["budget_fraction"])
    measured = (
        f"{controller} ({tuning}): at most {worst['budget_fraction']:.3g} T_s "
        f"({worst['step_median_us']:.3g} µs at {worst['f_sw_hz']:g} Hz)"
    )
    over = [r for r in sel if r["budget_fraction"] >= BUDGET_LIMIT]
    if not over:
        return Verdict(
            HOLDS,
            measured,
            f"below {BUDGET_LIMIT:g} T_s at every studied rate",
            values={"worst_fraction": worst["budget_fraction"]},
        )
    return Verdict(
        FAILS,
        measured,
        "over the period at " + ", ".join(f"{r['f_sw_hz']:g} Hz" for r in over),
        tuple(_evidence(r) for r in over),
        "switching",
        {"worst_fraction": worst["budget_fraction"]},
    )


#: The bench bandwidth agrees with the small-signal one within this fraction.
BENCH_TOL = 0.10


@check
def check_bench(rows: Rows, controller: str, tuning: str) -> Verdict:
    """Holds if at every studied rate the bandwidth measured at the bench amplitude is
    within :data:`BENCH_TOL` of the small-signal one; the verdict names where a limiter
    acts.

    Parameters
    ----------
    rows : sequence of mapping
        Study rows.
    controller, tuning : str
        The display name and the tuning.
    """
    sel = [r for r in _ok(rows, controller, tuning) if r.get("bench_points")]
    if not sel:
        raise not_measured(f"the bench-amplitude check of {controller} ({tuning})")
    off = []
    for r in sel:
        ratio = r["bench_bandwidth_hz"] / r["bandwidth_hz"]
        if not (math.isfinite(ratio) and abs(ratio - 1.0) <= BENCH_TOL):
            off.append(r)
    worst = off[0] if off else sel[-1]
    measured = (
        f"{controller} ({tuning}) at {worst['f_sw_hz']:g} Hz: small signal {_bw(worst)}; "
        f"{bench_text(worst)}"
    )
    if not off:
        return Verdict(HOLDS, measured, f"within {100 * BENCH_TOL:g} % at every studied rate")
    rates = ", ".join(f"{r['f_sw_hz']:g} Hz" for r in off)
    return Verdict(
        FAILS,
        measured,
        f"differs by more than {100 * BENCH_TOL:g} % at {rates}",
        tuple(_evidence(r) for r in off),
        "switching",
    )


def _bw(r: Mapping[str, Any]) -> str:
    """A row's small-signal bandwidth with its resonance peak (when resonant)."""
    return bandwidth_text(r["bandwidth_hz"], r["resonance_peak_db"], r["resonance_hz"])


#: The columns of a row shown as evidence.
EVIDENCE = (
    "f_sw_hz",
    "controller",
    "tuning",
    "bandwidth_hz",
    "resonance_peak_db",
    "resonance_hz",
    "bench_bandwidth_hz",
    "bench_limiters",
    "stiffness_2hz_db",
    "budget_fraction",
    "status",
)


def _evidence(r: Mapping[str, Any]) -> dict[str, Any]:
    return {k: r[k] for k in EVIDENCE if k in r}


def _bound(fn: Callable[..., Verdict], name: str, tuning: str) -> Callable[[Rows], Verdict]:
    """``fn`` with its controller and tuning bound: a check of the rows alone."""
    return lambda rows: fn(rows, name, tuning)


def catalogue(rows: Rows, mpc: str = "MPC-1") -> list[Claim]:
    """Every claim of the study on ``rows``: for each PI and tuning, whether (and from which
    f_sw) it matches the MPC at 1 kHz; for each controller and tuning, whether the ripple
    falls as 1/f_sw, whether its step fits in the period at every rate, and whether its
    small-signal bandwidth holds at the bench amplitude.

    Parameters
    ----------
    rows : sequence of mapping
        Study rows (the controllers and tunings they hold).
    mpc : str
        The MPC the PIs are held against.

    Returns
    -------
    list of Claim
        ``S1``, ``S2`` ...; each check reads the rows.
    """
    names = list(dict.fromkeys(r["controller"] for r in rows))
    tunings = list(dict.fromkeys(r["tuning"] for r in rows))
    lo, hi = RIPPLE_EXPONENT_BAND
    kinds: list[tuple[list[str], str, str, Callable[..., Verdict]]] = [
        (
            [n for n in names if n.startswith("PI")],
            "{n} ({t}) matches " + mpc + " at 1 kHz at some switching frequency",
            "small-signal bandwidth (−3 dB) and 2 Hz stiffness both at least the MPC's at "
            "1 kHz with the paper's gains, at a studied f_sw (linearization)",
            lambda rs, n, t: check_pi_matches_mpc(rs, n, t, mpc),
        ),
        (
            names,
            "{n} ({t}): the current ripple falls roughly as 1/f_sw",
            f"log-log slope of ripple RMS against f_sw within [{lo:g}, {hi:g}]",
            check_ripple_scaling,
        ),
        (
            names,
            "{n} ({t}): the controller step fits in the period at every f_sw",
            f"median step time (Python, this machine) below {BUDGET_LIMIT:g} T_s at "
            "every studied rate where the design is valid and stable",
            check_budget,
        ),
        (
            names,
            "{n} ({t}): the small-signal bandwidth holds at the bench amplitude",
            f"the −3 dB point of a simulated sweep at ±1 rad/s within {100 * BENCH_TOL:g} % "
            "of the small-signal one at every studied rate",
            check_bench,
        ),
    ]
    out: list[Claim] = []
    for controllers, statement, criterion, fn in kinds:
        for n in controllers:
            for t in tunings:
                out.append(
                    Claim(
                        f"S{len(out) + 1}",
                        statement.format(n=n, t=t),
                        criterion,
                        _bound(fn, n, t),
                    )
                )
    return out


def switching_claims(rows: Rows, mpc: str = "MPC-1") -> list[ClaimResult]:
    """:func:`catalogue` evaluated on ``rows``.

    Parameters
    ----------
    rows : sequence of mapping
        Study rows.
    mpc : str
        The MPC the PIs are held against.
    """
    return evaluate(rows, catalogue(rows, mpc))
