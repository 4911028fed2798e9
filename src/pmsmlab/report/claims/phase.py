"""Checks of the phase of the closed-loop reference sweep (paper section V-B, Fig. 12)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from pmsmlab.report.claims.criteria import (
    END_PHASE_DEG,
    HIGH_FREQ_MIN_HZ,
    LAG_RATIO,
    LAG_UP_TO_HZ,
    PHASE_RISE_TOL_DEG,
    SLOPE_FROM_HZ,
    START_PHASE_DEG,
    UNWRAP_MAX_STEP_DEG,
)
from pmsmlab.report.claims.selection import (
    band_text,
    fkey,
    measured_curve,
    rows_at,
    unwrap_ambiguous,
    unwrap_deg,
    value_range,
)
from pmsmlab.report.study import FAILS, HOLDS, NOT_COMPARABLE, Verdict, check, not_measured

Rows = Sequence[Mapping]


# ---------------------------------------------------------------- checks: Bode
@check
def check_mpc2_less_lag(bode: Sequence[Mapping]) -> Verdict:
    """Holds if at every measured frequency up to :data:`LAG_UP_TO_HZ` MPC-1 lags and MPC-2
    lags at most :data:`LAG_RATIO` of MPC-1's lag (lag = −unwrapped phase; a lead counts as
    negative lag).

    Parameters
    ----------
    bode : sequence of mapping
        Bode sweep rows (``controller``, ``frequency_hz``, ``gain_db``, ``phase_deg`` ...).
    """
    f1, p1 = measured_curve(bode, "MPC-1", "phase_deg", "Bode phase of MPC-1 and MPC-2")
    f2, p2 = measured_curve(bode, "MPC-2", "phase_deg", "Bode phase of MPC-1 and MPC-2")
    if unwrap_ambiguous(p1[f1 <= LAG_UP_TO_HZ]) or unwrap_ambiguous(p2[f2 <= LAG_UP_TO_HZ]):
        return Verdict(NOT_COMPARABLE, "-", "frequency grid too coarse to unwrap the phase")
    lag1 = dict(zip(map(fkey, f1), -unwrap_deg(p1), strict=True))
    lag2 = dict(zip(map(fkey, f2), -unwrap_deg(p2), strict=True))
    fs = sorted(f for f in lag1 if f in lag2 and f <= LAG_UP_TO_HZ)
    if not fs:
        raise not_measured(f"MPC phases up to {LAG_UP_TO_HZ:g} Hz")
    measured = (
        f"up to {LAG_UP_TO_HZ:g} Hz ({band_text(fs)}): MPC-1 lags "
        f"{value_range([lag1[f] for f in fs], '°')}, "
        f"MPC-2 {value_range([lag2[f] for f in fs], '°')}"
        " (negative: a lead)"
    )
    bad = [f for f in fs if not (lag1[f] > 0.0 and lag2[f] <= LAG_RATIO * lag1[f])]
    if bad:
        return Verdict(
            FAILS,
            measured,
            f"MPC-2's lag not below {LAG_RATIO:g}× MPC-1's at "
            f"{', '.join(f'{f:.3g}' for f in bad)} Hz",
            rows_at(bode, ("MPC-1", "MPC-2"), bad, ("phase_deg",)),
            "bode",
        )
    return Verdict(
        HOLDS,
        measured,
        f"MPC-2 lags at most {LAG_RATIO:g}× MPC-1 (it leads from some frequency on)",
    )


@check
def check_pi_phase_path(
    bode: Sequence[Mapping], names: Sequence[str] = ("PI-1", "PI-2")
) -> Verdict:
    """Holds if for every PI the phase at the lowest measured frequency is within
    ±:data:`START_PHASE_DEG` of 0, the unwrapped phase never rises by more than
    :data:`PHASE_RISE_TOL_DEG` between neighbours, and at the highest measured frequency
    (>= :data:`HIGH_FREQ_MIN_HZ`) it is at most :data:`END_PHASE_DEG`.

    Parameters
    ----------
    bode : sequence of mapping
        Bode sweep rows (``controller``, ``frequency_hz``, ``gain_db``, ``phase_deg`` ...).
    names : sequence of str
        The controllers compared (display names).
    """
    parts, bad, values = [], [], {}
    for n in names:
        f, p = measured_curve(
            bode,
            n,
            "phase_deg",
            f"Bode phase of {n} up to >= {HIGH_FREQ_MIN_HZ:g} Hz",
            min_points=2,
            up_to_hz=HIGH_FREQ_MIN_HZ,
        )
        if unwrap_ambiguous(p):
            return Verdict(NOT_COMPARABLE, "-", f"frequency grid too coarse to unwrap {n}'s phase")
        u = unwrap_deg(p)
        rise = float(np.max(np.diff(u)))
        parts.append(f"{n} {u[0]:+.1f}° at {f[0]:.3g} Hz → {u[-1]:+.1f}° at {f[-1]:.3g} Hz")
        values[n] = {"start_deg": float(u[0]), "end_deg": float(u[-1]), "max_rise_deg": rise}
        if not (
            abs(u[0]) <= START_PHASE_DEG and rise <= PHASE_RISE_TOL_DEG and u[-1] <= END_PHASE_DEG
        ):
            bad.append(n)
    measured = "; ".join(parts)
    if bad:
        return Verdict(
            FAILS,
            measured,
            f"{', '.join(bad)}: does not start near 0° or does not fall towards −180°",
            values=values,
            evidence_table="bode",
            evidence_rows=tuple(dict(r) for r in bode if r["controller"] in bad),
        )
    return Verdict(
        HOLDS,
        measured,
        "both start within "
        f"±{START_PHASE_DEG:g}° of 0 and fall monotonically past {END_PHASE_DEG:g}°",
        values=values,
    )


@check
def check_mpc2_phase_rises(bode: Sequence[Mapping]) -> Verdict:
    """Holds if MPC-2's unwrapped phase increases between every pair of neighbouring measured
    frequencies from :data:`SLOPE_FROM_HZ` on (at least two of them).

    Parameters
    ----------
    bode : sequence of mapping
        Bode sweep rows (``controller``, ``frequency_hz``, ``gain_db``, ``phase_deg`` ...).
    """
    f, p = measured_curve(bode, "MPC-2", "phase_deg", "Bode phase of MPC-2")
    u = unwrap_deg(p)
    sel = f >= SLOPE_FROM_HZ
    if sel.sum() < 2:
        raise not_measured(f"two MPC-2 phases at >= {SLOPE_FROM_HZ:g} Hz")
    if unwrap_ambiguous(p):
        return Verdict(
            NOT_COMPARABLE,
            "-",
            "frequency grid too coarse to unwrap MPC-2's "
            "phase (a neighbouring step exceeds "
            f"{UNWRAP_MAX_STEP_DEG:g}°)",
        )
    fs, us = f[sel], u[sel]
    steps = np.diff(us)
    # Where does the rise start (first frequency from which it only increases)?
    start = f[0]
    for k in range(f.size - 1, 0, -1):
        if u[k] <= u[k - 1]:
            start = f[k]
            break
    measured = (
        f"MPC-2 phase {us[0]:+.1f}° at {fs[0]:.3g} Hz → {us[-1]:+.1f}° at "
        f"{fs[-1]:.3g} Hz (unwrapped)"
    )
    if np.all(steps > 0.0):
        return Verdict(
            HOLDS,
            measured,
            f"rising at every step above {SLOPE_FROM_HZ:g} Hz "
            f"(rising without a break from {start:.3g} Hz)",
            values={"rising_from_hz": float(start)},
        )
    bad = [float(fs[k + 1]) for k in range(steps.size) if steps[k] <= 0.0]
    return Verdict(
        FAILS,
        measured,
        f"phase falls at {', '.join(f'{x:.3g}' for x in bad)} Hz",
        rows_at(bode, ("MPC-2",), bad, ("phase_deg",)),
        "bode",
    )
