"""Checks of the closed-loop reference sweep: gains and the 15 Hz traces (paper section V-B,
Figs. 9-11)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from pmsmlab.report.claims.criteria import (
    ALIKE_DB,
    ALIKE_HZ,
    ALMOST_TOTAL_DB,
    AMPLIFIED_DB,
    HIGH_FREQ_MIN_HZ,
    ID_ZERO_TRACE_FRACTION,
    UNITY_TOL_DB,
)
from pmsmlab.report.claims.selection import (
    band_text,
    bandwidth_hz,
    bandwidth_text,
    common,
    curve,
    finite,
    measured_common,
    measured_curve,
    rows_at,
)
from pmsmlab.report.study import FAILS, HOLDS, NOT_COMPARABLE, Verdict, check, not_measured

Rows = Sequence[Mapping]


# ---------------------------------------------------------------- checks: stiffness
# ---------------------------------------------------------------- checks: Bode
@check
def check_id_zero_15hz(
    bode_traces: Sequence[Mapping], names: Sequence[str] = ("MPC-1", "PI-1")
) -> Verdict:
    """Holds if in every named 15 Hz trace RMS(i_d) <= :data:`ID_ZERO_TRACE_FRACTION` ×
    RMS(i_q) over the estimation window.

    Parameters
    ----------
    bode_traces : sequence of mapping
        Rows of the 15 Hz Bode trace points with their trace statistics.
    names : sequence of str
        The controllers compared (display names).
    """
    rows = {r["controller"]: r for r in bode_traces if r["controller"] in names}
    if any(n not in rows for n in names):
        raise not_measured("15 Hz Bode traces of " + ", ".join(names))
    frac = {n: rows[n]["rms_i_d_A"] / rows[n]["rms_i_q_A"] for n in names}
    measured = "; ".join(
        f"{n}: RMS i_d {rows[n]['rms_i_d_A']:.3f} A, max "
        f"{rows[n]['max_abs_i_d_A']:.3f} A ({100 * frac[n]:.1f} % of RMS i_q)"
        for n in names
    )
    bad = [n for n in names if not frac[n] <= ID_ZERO_TRACE_FRACTION]
    if bad:
        return Verdict(
            FAILS,
            measured,
            f"{', '.join(bad)}: i_d above {100 * ID_ZERO_TRACE_FRACTION:g} % of i_q",
            tuple(dict(rows[n]) for n in bad),
            "bode_traces",
        )
    return Verdict(HOLDS, measured, f"i_d below {100 * ID_ZERO_TRACE_FRACTION:g} % of i_q in both")


@check
def check_unit_gain_15hz(bode_traces: Sequence[Mapping], mpc: str = "MPC-1") -> Verdict:
    """Holds if at the trace frequency |gain_db(MPC)| <= :data:`UNITY_TOL_DB` and
    gain_db(PI-1) > :data:`AMPLIFIED_DB`.

    Parameters
    ----------
    bode_traces : sequence of mapping
        Rows of the 15 Hz Bode trace points with their trace statistics.
    mpc : str
        The MPC's display name.
    """
    pts = measured_common(
        bode_traces, (mpc, "PI-1"), "gain_db", f"15 Hz Bode traces of {mpc} and PI-1"
    )
    f, v = next(iter(pts.items()))
    measured = f"{f:g} Hz: {mpc} {v[mpc]:+.2f} dB, PI-1 {v['PI-1']:+.2f} dB"
    unit = abs(v[mpc]) <= UNITY_TOL_DB
    amp = v["PI-1"] > AMPLIFIED_DB
    if unit and amp:
        return Verdict(HOLDS, measured, f"{mpc} within ±{UNITY_TOL_DB:g} dB, PI-1 amplifies")
    parts = []
    if not unit:
        parts.append(f"{mpc} not within ±{UNITY_TOL_DB:g} dB")
    if not amp:
        parts.append(
            f"PI-1 {'attenuates' if v['PI-1'] < 0 else 'barely amplifies'} "
            f"({v['PI-1']:+.2f} dB): its resonance is lower than the paper's and "
            "below 15 Hz (see C18)"
        )
    return Verdict(
        FAILS,
        measured,
        "; ".join(parts),
        rows_at(bode_traces, (mpc, "PI-1"), [f], ("gain_db", "phase_deg")),
        "bode_traces",
    )


@check
def check_bandwidth(
    bode: Sequence[Mapping],
    mpcs: Sequence[str] = ("MPC-1", "MPC-2"),
    pis: Sequence[str] = ("PI-1", "PI-2"),
) -> Verdict:
    """Holds if min over the MPCs of the −3 dB bandwidth (:func:`bandwidth_hz`) exceeds the
    max over the PIs; "not comparable" if the bounds cannot decide.

    Parameters
    ----------
    bode : sequence of mapping
        Bode sweep rows (``controller``, ``frequency_hz``, ``gain_db``, ``phase_deg`` ...).
    mpcs : sequence of str
        The MPCs.
    pis : sequence of str
        The PIs.
    """
    bws = {n: bandwidth_hz(*curve(bode, n, "gain_db")) for n in (*mpcs, *pis)}
    if any(not k for _, k in bws.values()):
        raise not_measured("Bode gain of " + ", ".join(n for n, (_, k) in bws.items() if not k))
    measured = ", ".join(f"{n} {bandwidth_text(bws[n])}" for n in (*mpcs, *pis))
    lo_mpc = min(v for v, _ in (bws[n] for n in mpcs))
    hi_pi = max(v for v, _ in (bws[n] for n in pis))
    mpc_lower_known = all(k in ("=", ">") for _, k in (bws[n] for n in mpcs))
    pi_upper_known = all(k in ("=", "<") for _, k in (bws[n] for n in pis))
    values = {n: {"bandwidth_hz": v, "bound": k} for n, (v, k) in bws.items()}
    if mpc_lower_known and pi_upper_known and lo_mpc > hi_pi:
        return Verdict(
            HOLDS,
            measured,
            f"the narrowest MPC ({lo_mpc:.3g} Hz) is "
            f"{lo_mpc / hi_pi:.1f}× the widest PI ({hi_pi:.3g} Hz)",
            values=values,
        )
    mpc_upper_known = all(k in ("=", "<") for _, k in (bws[n] for n in mpcs))
    pi_lower_known = all(k in ("=", ">") for _, k in (bws[n] for n in pis))
    if mpc_upper_known and pi_lower_known and lo_mpc <= hi_pi:
        near = tuple(
            {k: r.get(k) for k in ("controller", "frequency_hz", "gain_db")}
            for r in bode
            if r["controller"] in (*mpcs, *pis)
            and finite(r.get("gain_db"))
            and -6.0 <= r["gain_db"] <= 0.0
        )
        return Verdict(
            FAILS,
            measured,
            "an MPC's bandwidth does not exceed a PI's",
            near,
            "bode",
            values=values,
        )
    return Verdict(
        NOT_COMPARABLE,
        measured,
        "the measured range does not bound the bandwidths tightly enough to compare",
        values=values,
    )


@check
def check_pi1_starts_higher(bode: Sequence[Mapping]) -> Verdict:
    """Holds if at the lowest measured frequency gain_db(PI-1) > gain_db(PI-2).

    Parameters
    ----------
    bode : sequence of mapping
        Bode sweep rows (``controller``, ``frequency_hz``, ``gain_db``, ``phase_deg`` ...).
    """
    pts = measured_common(bode, ("PI-1", "PI-2"), "gain_db", "Bode gain of PI-1 and PI-2")
    f = min(pts)
    v = pts[f]
    measured = f"{f:.3g} Hz: PI-1 {v['PI-1']:+.2f} dB, PI-2 {v['PI-2']:+.2f} dB"
    if v["PI-1"] > v["PI-2"]:
        return Verdict(HOLDS, measured, f"PI-1 {v['PI-1'] - v['PI-2']:.2f} dB above PI-2")
    return Verdict(
        FAILS,
        measured,
        "PI-1 not above PI-2 at the lowest frequency",
        rows_at(bode, ("PI-1", "PI-2"), [f], ("gain_db",)),
        "bode",
    )


@check
def check_pi_alike_above_30(bode: Sequence[Mapping]) -> Verdict:
    """Holds if |gain_db(PI-1) − gain_db(PI-2)| <= :data:`ALIKE_DB` at every measured frequency
    above :data:`ALIKE_HZ` (the sentence is about the gain curves, Fig. 11; the largest phase
    difference there is reported too).

    Parameters
    ----------
    bode : sequence of mapping
        Bode sweep rows (``controller``, ``frequency_hz``, ``gain_db``, ``phase_deg`` ...).
    """
    pts = common(bode, ("PI-1", "PI-2"), "gain_db", (ALIKE_HZ, math.inf))
    pts = {f: v for f, v in pts.items() if f > ALIKE_HZ}
    if not pts:
        raise not_measured(f"Bode gain of PI-1 and PI-2 above {ALIKE_HZ:g} Hz")
    d = {f: v["PI-1"] - v["PI-2"] for f, v in pts.items()}
    ph = common(bode, ("PI-1", "PI-2"), "phase_deg", (ALIKE_HZ, math.inf))
    dph = [
        abs((v["PI-1"] - v["PI-2"] + 180.0) % 360.0 - 180.0) for f, v in ph.items() if f > ALIKE_HZ
    ]
    measured = (
        f"> {ALIKE_HZ:g} Hz ({band_text(list(pts))}): gain difference up to "
        f"{max(abs(x) for x in d.values()):.2f} dB, phase up to "
        f"{max(dph) if dph else math.nan:.1f}°"
    )
    bad = [f for f, x in d.items() if abs(x) > ALIKE_DB]
    if bad:
        return Verdict(
            FAILS,
            measured,
            f"gains differ by more than {ALIKE_DB:g} dB at {', '.join(f'{f:.3g}' for f in bad)} Hz",
            rows_at(bode, ("PI-1", "PI-2"), bad, ("gain_db", "phase_deg")),
            "bode",
        )
    return Verdict(
        HOLDS, measured, f"gains within {ALIKE_DB:g} dB everywhere above {ALIKE_HZ:g} Hz"
    )


@check
def check_mpc2_attenuation(bode: Sequence[Mapping]) -> Verdict:
    """Holds if MPC-2's gain at the highest measured frequency (>= :data:`HIGH_FREQ_MIN_HZ`)
    is at most :data:`ALMOST_TOTAL_DB`.

    Parameters
    ----------
    bode : sequence of mapping
        Bode sweep rows (``controller``, ``frequency_hz``, ``gain_db``, ``phase_deg`` ...).
    """
    f, g = measured_curve(
        bode,
        "MPC-2",
        "gain_db",
        f"Bode gain of MPC-2 at >= {HIGH_FREQ_MIN_HZ:g} Hz",
        up_to_hz=HIGH_FREQ_MIN_HZ,
    )
    measured = f"MPC-2 {g[-1]:.1f} dB at {f[-1]:.3g} Hz ({100 * 10 ** (g[-1] / 20):.1f} %)"
    if g[-1] <= ALMOST_TOTAL_DB:
        return Verdict(HOLDS, measured, f"below {ALMOST_TOTAL_DB:g} dB")
    return Verdict(
        FAILS,
        measured,
        f"above {ALMOST_TOTAL_DB:g} dB",
        rows_at(bode, ("MPC-2",), [float(f[-1])], ("gain_db",)),
        "bode",
    )
