"""Checks of the dynamic stiffness sweep (paper section V-A, Figs. 6-8)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from pmsmlab.report.claims.criteria import (
    HIGH_FREQ_MIN_HZ,
    INERTIA_TOL_DB,
    LOW_BAND_HZ,
    MID_BAND_HZ,
    MORE_ATTENUATION_DB,
    SLIGHTLY_DB,
)
from pmsmlab.report.claims.selection import (
    band_text,
    common,
    inertia_db,
    measured_common,
    rows_at,
    value_range,
)
from pmsmlab.report.study import FAILS, HOLDS, Verdict, check, not_measured

Rows = Sequence[Mapping]


# ---------------------------------------------------------------- checks: stiffness
@check
def check_mpc_10hz(stiffness_traces: Sequence[Mapping], mpc: str = "MPC-1") -> Verdict:
    """Holds if at 10 Hz stiffness_db(MPC) − stiffness_db(PI-1) >= :data:`MORE_ATTENUATION_DB`
    (a smaller speed oscillation for the same 5 N m).

    Parameters
    ----------
    stiffness_traces : sequence of mapping
        Rows of the 10 Hz stiffness trace points.
    mpc : str
        The MPC's display name.
    """
    pts = measured_common(
        stiffness_traces, ("PI-1", mpc), "stiffness_db", f"10 Hz stiffness traces of PI-1 and {mpc}"
    )
    f, v = next(iter(pts.items()))
    d = v[mpc] - v["PI-1"]
    measured = f"{f:g} Hz: {mpc} {v[mpc]:.1f} dB, PI-1 {v['PI-1']:.1f} dB"
    if d >= MORE_ATTENUATION_DB:
        return Verdict(
            HOLDS,
            measured,
            f"{mpc} {d:.1f} dB stiffer: its speed oscillation is {10 ** (d / 20):.1f}× smaller",
            values={"difference_db": d},
        )
    return Verdict(
        FAILS,
        measured,
        f"{mpc} only {d:+.1f} dB against PI-1",
        rows_at(stiffness_traces, ("PI-1", mpc), [f], ("stiffness_db",)),
        "stiffness_traces",
    )


@check
def check_low_frequency_stiffness(
    stiffness: Sequence[Mapping], mpc: str = "MPC-1", band: tuple[float, float] = LOW_BAND_HZ
) -> Verdict:
    """Holds if stiffness_db(MPC) > stiffness_db(PI-1) > stiffness_db(PI-2) at every measured
    frequency in ``band`` (default :data:`LOW_BAND_HZ`).

    Parameters
    ----------
    stiffness : sequence of mapping
        Stiffness sweep rows (``controller``, ``frequency_hz``, ``stiffness_db`` ...).
    mpc : str
        The MPC's display name.
    band : (float, float)
        The frequency band (Hz).
    """
    names = (mpc, "PI-1", "PI-2")
    pts = measured_common(
        stiffness,
        names,
        "stiffness_db",
        f"stiffness of {', '.join(names)} in {band[0]:g}-{band[1]:g} Hz",
        band,
    )
    fs = list(pts)
    measured = f"{band[0]:g}-{band[1]:g} Hz ({band_text(fs)}): " + ", ".join(
        f"{n} {value_range([pts[f][n] for f in fs])}" for n in names
    )
    bad = [f for f in fs if not pts[f][mpc] > pts[f]["PI-1"] > pts[f]["PI-2"]]
    # Where does the order first break above the band (information for the reason)?
    above = common(stiffness, names, "stiffness_db", (band[1], math.inf))
    breaks = next((f for f, v in above.items() if not v[mpc] > v["PI-1"] > v["PI-2"]), None)
    tail = f"; above the band the order holds up to {breaks:.3g} Hz (exclusive)" if breaks else ""
    if bad:
        return Verdict(
            FAILS,
            measured,
            f"order MPC > PI-1 > PI-2 broken at {', '.join(f'{f:.3g}' for f in bad)} Hz",
            rows_at(stiffness, names, bad, ("stiffness_db",)),
            "stiffness",
        )
    return Verdict(
        HOLDS,
        measured,
        f"MPC > PI-1 > PI-2 at every measured frequency in the band{tail}",
        values={"order_breaks_hz": breaks},
    )


@check
def check_mid_frequency_stiffness(
    stiffness: Sequence[Mapping], mpc: str = "MPC-1", band: tuple[float, float] = MID_BAND_HZ
) -> Verdict:
    """Holds if at every measured frequency in ``band`` both PIs are stiffer than the MPC
    and by at most :data:`SLIGHTLY_DB` ("slightly greater").

    Parameters
    ----------
    stiffness : sequence of mapping
        Stiffness sweep rows (``controller``, ``frequency_hz``, ``stiffness_db`` ...).
    mpc : str
        The MPC's display name.
    band : (float, float)
        The frequency band (Hz).
    """
    names = ("PI-1", "PI-2", mpc)
    pts = measured_common(
        stiffness, names, "stiffness_db", f"stiffness in {band[0]:g}-{band[1]:g} Hz", band
    )
    fs = list(pts)
    diffs = {
        f: (min(v["PI-1"], v["PI-2"]) - v[mpc], max(v["PI-1"], v["PI-2"]) - v[mpc])
        for f, v in pts.items()
    }
    measured = (
        f"{band[0]:g}-{band[1]:g} Hz ({band_text(fs)}): PI − MPC from "
        f"{min(d[0] for d in diffs.values()):+.1f} to "
        f"{max(d[1] for d in diffs.values()):+.1f} dB"
    )
    not_stiffer = [f for f in fs if not diffs[f][0] > 0.0]
    too_much = [f for f in fs if diffs[f][1] > SLIGHTLY_DB]
    if not_stiffer or too_much:
        parts = []
        if not_stiffer:
            where = (
                f"{min(not_stiffer):.3g} Hz"
                if len(not_stiffer) == 1
                else f"{min(not_stiffer):.3g}-{max(not_stiffer):.3g} Hz"
            )
            parts.append(
                f"{mpc} as stiff or stiffer at {where} ({len(not_stiffer)} of "
                f"{len(fs)} frequencies, by up to "
                f"{max(-diffs[f][0] for f in not_stiffer):.1f} dB)"
            )
        if too_much:
            parts.append(
                f"PIs more than {SLIGHTLY_DB:g} dB stiffer at "
                f"{', '.join(f'{f:.3g}' for f in too_much)} Hz"
            )
        bad = sorted(set(not_stiffer) | set(too_much))
        return Verdict(
            FAILS,
            measured,
            "; ".join(parts),
            rows_at(stiffness, names, bad, ("stiffness_db", "predicted_stiffness_db", "flag")),
            "stiffness",
        )
    return Verdict(
        HOLDS, measured, f"both PIs stiffer than {mpc} by 0-{SLIGHTLY_DB:g} dB throughout the band"
    )


@check
def check_high_frequency_inertia(
    stiffness: Sequence[Mapping],
    J: float,
    B_m: float,
    names: Sequence[str] = ("PI-1", "PI-2", "MPC-1"),
) -> Verdict:
    """Holds if at the highest measured frequency (>= :data:`HIGH_FREQ_MIN_HZ`) every
    controller's stiffness is within :data:`INERTIA_TOL_DB` of |jωJ + B_m|.

    Parameters
    ----------
    stiffness : sequence of mapping
        Stiffness sweep rows (``controller``, ``frequency_hz``, ``stiffness_db`` ...).
    J : float
        Inertia (kg m²).
    B_m : float
        Viscous friction (N m s/rad).
    names : sequence of str
        The controllers compared (display names).
    """
    pts = common(stiffness, names, "stiffness_db")
    if not pts or max(pts) < HIGH_FREQ_MIN_HZ:
        raise not_measured(f"stiffness of every controller at >= {HIGH_FREQ_MIN_HZ:g} Hz")
    f = max(pts)
    ref = inertia_db(f, J, B_m)
    dev = {n: pts[f][n] - ref for n in names}
    measured = f"{f:.3g} Hz: |jωJ+B_m| {ref:.1f} dB; " + ", ".join(
        f"{n} {pts[f][n]:.1f} dB ({dev[n]:+.1f})" for n in names
    )
    bad = [n for n in names if abs(dev[n]) > INERTIA_TOL_DB]
    if bad:
        worst = max(abs(dev[n]) for n in bad)
        return Verdict(
            FAILS,
            measured,
            f"{', '.join(bad)} still {worst:.1f} dB off the "
            f"inertia line at {f:.3g} Hz (the controller still acts)",
            rows_at(stiffness, names, [f], ("stiffness_db", "predicted_stiffness_db")),
            "stiffness",
            values={"deviation_db": dev},
        )
    return Verdict(
        HOLDS,
        measured,
        f"all within {INERTIA_TOL_DB:g} dB of the bare inertia",
        values={"deviation_db": dev},
    )
