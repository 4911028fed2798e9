"""Checks of PI-1's closed-loop peak and of PI-1 at a higher operating speed (paper section
V-B, Fig. 11), and the notes that explain the peak."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from pmsmlab.report.claims.criteria import (
    PAPER_PEAK_DB,
    PEAK_TOL_DB,
)
from pmsmlab.report.claims.selection import (
    band_text,
    finite,
    measured_curve,
    rows_at,
    value_range,
)
from pmsmlab.report.study import FAILS, HOLDS, NOT_COMPARABLE, Verdict, check, not_measured

Rows = Sequence[Mapping]


# ---------------------------------------------------------------- checks: stiffness
# ---------------------------------------------------------------- checks: Bode
@check
def check_pi1_peak(
    bode: Sequence[Mapping],
    peak: Mapping | None = None,
    bode_amplitude: Sequence[Mapping] | None = None,
) -> Verdict:
    """Holds if |max measured gain_db(PI-1) − 7.88| <= :data:`PEAK_TOL_DB`.

    The verdict rests on the measurement alone; ``peak`` (:func:`peak_analysis` plus
    ``linear_peak_db``/``linear_peak_hz``, the sampled-data linear prediction on a dense
    grid) and ``bode_amplitude`` (PI-1 rows at a larger amplitude) only explain it.

    Parameters
    ----------
    bode : sequence of mapping
        Bode sweep rows (``controller``, ``frequency_hz``, ``gain_db``, ``phase_deg`` ...).
    peak : mapping, optional
        The PI-1 peak analysis (:func:`pmsmlab.analysis.design.peak_analysis` plus
        ``linear_peak_db``/``linear_peak_hz``).
    bode_amplitude : sequence of mapping, optional
        PI-1 Bode rows at a larger amplitude around its peak.
    """
    f, g = measured_curve(bode, "PI-1", "gain_db", "Bode gain of PI-1")
    i = int(np.argmax(g))
    measured = f"measured peak {g[i]:.2f} dB at {f[i]:.3g} Hz"
    values: dict[str, Any] = {"measured_peak_db": float(g[i]), "measured_peak_hz": float(f[i])}
    notes = []
    if peak:
        values.update(peak)
        if finite(peak.get("linear_peak_db")):
            notes.append(f"linear prediction {peak['linear_peak_db']:.2f} dB")
        notes.append(f"continuous time, ideal current loop {peak['ct_peak_db']:.2f} dB")
        if finite(peak.get("zero_factor_for_target")):
            notes.append(
                f"{PAPER_PEAK_DB:g} dB needs ω_z ≈ {peak['zero_factor_for_target']:.0f}"
                f" B_m/J (peak at {peak.get('zero_factor_peak_hz', math.nan):.1f} Hz)"
            )
        if finite(peak.get("delay_for_target_s")):
            notes.append(
                f"or {1e3 * peak['delay_for_target_s']:.1f} ms extra loop delay "
                f"(peak at {peak.get('delay_peak_hz', math.nan):.1f} Hz)"
            )
    if bode_amplitude:
        lims = sorted({r["limiters"] for r in bode_amplitude if r.get("limiters")})
        amps = sorted(
            {
                float(r["amplitude_rad_s"])
                for r in bode_amplitude
                if r.get("amplitude_rad_s") is not None
            }
        )
        amp_txt = "/".join(f"{a:g}" for a in amps) or "larger"
        lim_main = sorted(
            {r["limiters"] for r in bode if r["controller"] == "PI-1" and r.get("limiters")}
        )
        if not lims and not lim_main:
            notes.append(f"no limiter acts at 1 or {amp_txt} rad/s")
        else:
            notes.append(f"limiter active: {', '.join(lim_main + lims)}")
        values["limiters_at_amplitude"] = lims
    if abs(g[i] - PAPER_PEAK_DB) <= PEAK_TOL_DB:
        return Verdict(
            HOLDS, measured, f"within {PEAK_TOL_DB:g} dB of {PAPER_PEAK_DB:g} dB", values=values
        )
    reason = f"{g[i] - PAPER_PEAK_DB:+.2f} dB from the paper's {PAPER_PEAK_DB:g} dB"
    if notes:
        reason += " (" + "; ".join(notes) + ")"
    near = [float(x) for x in f[max(i - 2, 0) : i + 3]]
    return Verdict(
        FAILS,
        measured,
        reason,
        rows_at(bode, ("PI-1",), near, ("gain_db", "predicted_gain_db", "limiters")),
        "bode",
        values=values,
    )


@check
def check_high_speed_instability(bode_high_speed: Sequence[Mapping]) -> Verdict:
    """Holds if at any measured frequency of the PI-1 sweep at the higher operating speed a
    point failed (diverged), or a limiter acted and the response departs from the linear
    prediction (flagged). Does not hold if every point is measured, no limiter acts and every
    point agrees with the linear (stable) prediction; otherwise not comparable.

    Parameters
    ----------
    bode_high_speed : sequence of mapping
        PI-1 Bode rows at the higher operating speed.
    """
    rows = [r for r in bode_high_speed if r["controller"] == "PI-1"]
    if not rows:
        raise not_measured("PI-1 Bode sweep at the higher operating speed")
    fs = sorted(r["frequency_hz"] for r in rows)
    speed = rows[0].get("speed_rad_s")
    where = f" at {speed:g} rad/s" if speed is not None else ""
    failed = [r for r in rows if str(r.get("flag", "")).startswith("failed")]
    sat = [r for r in rows if r.get("limiters") and r.get("flag")]
    gains = [r["gain_db"] for r in sorted(rows, key=lambda r: r["frequency_hz"])]
    lims = ", ".join(sorted({r["limiters"] for r in rows if r.get("limiters")})) or "none"
    measured = f"PI-1{where}, {band_text(fs)}: gains {value_range(gains)}; limiters: {lims}"
    if failed or sat:
        return Verdict(
            HOLDS, measured, f"{len(failed)} diverged, {len(sat)} saturated and nonlinear"
        )
    if all(not r.get("limiters") and not r.get("flag") for r in rows):
        return Verdict(
            FAILS,
            measured,
            "stable and linear: no limiter acts and every point matches the linear prediction",
            tuple(
                {
                    k: r.get(k)
                    for k in (
                        "controller",
                        "frequency_hz",
                        "gain_db",
                        "predicted_gain_db",
                        "limiters",
                        "flag",
                    )
                }
                for r in rows
            ),
            "bode_high_speed",
        )
    return Verdict(
        NOT_COMPARABLE,
        measured,
        "points differ from the linear prediction without a limiter or a divergence",
    )


def peak_notes(values: Mapping[str, Any]) -> list[str]:
    """What the PI-1 peak analysis says about C18's verdict, as sentences for the report.

    Parameters
    ----------
    values : mapping
        :attr:`Verdict.values` of :func:`check_pi1_peak` (the peak analysis merged in).

    Returns
    -------
    list of str
        Empty if the peak analysis was not measured.
    """
    if not finite(values.get("ct_peak_db")) or not finite(values.get("linear_peak_db")):
        return []
    v = values
    lines = [
        f"Measured PI-1 peak: see the claims table; the sampled-data linear prediction "
        f"(600 frequencies) peaks at {v['linear_peak_db']:.2f} dB at "
        f"{v['linear_peak_hz']:.2f} Hz, and the measurement agrees with it (bode.csv, "
        "column delta_db).",
        f"Continuous time, the paper's design (K_p = ω_cω J/(1.5 k_e), ω_z = "
        f"{v['w_z_factor']:g} B_m/J, ω_cω = {v['w_cw']:g} rad/s) with an ideal current "
        f"loop ω_ci/(s + ω_ci), ω_ci = {v['w_ci']:g} rad/s: peak {v['ct_peak_db']:.2f} dB "
        f"at {v['ct_peak_hz']:.2f} Hz (computed by pmsmlab.analysis.design.peak_analysis).",
    ]
    if finite(v.get("zero_factor_for_target")):
        lines.append(
            f"A {v['target_db']:g} dB peak needs the speed zero at ω_z ≈ "
            f"{v['zero_factor_for_target']:.0f} B_m/J "
            f"({v['zero_factor_for_target'] / v['w_z_factor']:.1f}× the "
            f"paper's), other settings unchanged; that peak lies at "
            f"{v.get('zero_factor_peak_hz', math.nan):.1f} Hz, where the paper's "
            "Fig. 10 shows PI-1 amplifying the 15 Hz reference,"
        )
    if finite(v.get("delay_for_target_s")):
        lines.append(
            f"or {1e3 * v['delay_for_target_s']:.1f} ms of extra pure delay in "
            f"the speed loop (peak at {v.get('delay_peak_hz', math.nan):.1f} Hz; "
            "the model has no delay by default, and one period of computation delay "
            "is 1 ms)."
        )
    amps = v.get("check_amplitude_rows") or []
    if amps:
        lim1 = v.get("limiters_at_1_rad_s") or []
        lim5 = v.get("limiters_at_check_amplitude") or []
        worst = max(
            abs(r["gain_db"] - r["predicted_gain_db"]) for r in amps if finite(r["gain_db"])
        )
        lines.append(
            f"Limiters: {'none' if not lim1 else ', '.join(lim1)} at ±1 rad/s over "
            f"the whole sweep; {'none' if not lim5 else ', '.join(lim5)} at the larger "
            f"amplitude around the peak ({len(amps)} frequencies), where the gain "
            f"stays within {worst:.2f} dB of the linear prediction: the saturation "
            "does not explain the difference."
        )
    return lines
