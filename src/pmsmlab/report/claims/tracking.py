"""Checks of Table II and of the tracking runs (paper section III-IV, Figs. 2, 3, 5)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from pmsmlab.report.claims.criteria import (
    ID_ZERO_FRACTION,
    MUCH_FASTER_RATIO,
    SIMILAR_RISE_REL,
    SLOW_RECOVERY_RATIO,
    TABLE2_REL_TOL,
)
from pmsmlab.report.claims.selection import as_inf, events, finite, fmt, runs, tagged
from pmsmlab.report.study import Verdict, check, fails, holds, not_measured

Tracking = Mapping[str, Mapping]


def _step_peaks(
    tracking: Tracking, a: str, b: str
) -> tuple[list[float], list[float], list[float], list[float]]:
    """Peak ``|i_q|`` (A) and peak ``|v|`` (V) at each load step of runs ``a`` and ``b``:
    ``(i_a, i_b, v_a, v_b)``; not comparable if a run or its events are missing."""
    rows = runs(tracking, a, b)
    i_a, i_b = events(rows, "peak_i_q", "A", "load-step windows")
    v_a, v_b = events(rows, "peak_v", "V", "load-step windows")
    return i_a, i_b, v_a, v_b


def _peaks_text(
    i_1: Sequence[float], i_2: Sequence[float], v_1: Sequence[float], v_2: Sequence[float]
) -> str:
    """``"step 1: i_q 2.99 vs 2.44 A, |v| 101.5 vs 93.8 V; ..."``: the first run's peaks
    against the second's, per load step."""
    return "; ".join(
        f"step {i + 1}: i_q {i_1[i]:.2f} vs {i_2[i]:.2f} A, |v| {v_1[i]:.1f} vs {v_2[i]:.1f} V"
        for i in range(len(i_1))
    )


@check
def check_table2(table2: Sequence[Mapping]) -> Verdict:
    """Holds if every computed value of Table II is within :data:`TABLE2_REL_TOL` of the
    printed one (relative).

    Parameters
    ----------
    table2 : sequence of mapping
        Rows ``{"loop", "quantity", "computed", "printed", "rel_diff"}``.
    """
    rows = [r for r in table2 if finite(r.get("rel_diff"))]
    if not rows:
        raise not_measured("Table II")
    worst = max(rows, key=lambda r: abs(r["rel_diff"]))
    bad = [dict(r) for r in rows if abs(r["rel_diff"]) > TABLE2_REL_TOL]
    measured = (
        f"largest difference {100 * worst['rel_diff']:+.3f} % ({worst['loop']} "
        f"{worst['quantity']}: {worst['computed']:.5g} vs {worst['printed']:.5g})"
    )
    if bad:
        return fails(
            measured,
            f"{len(bad)} value(s) differ by more than {100 * TABLE2_REL_TOL:g} %",
            bad,
            "table2",
        )
    return holds(
        measured,
        f"all {len(rows)} values within {100 * TABLE2_REL_TOL:g} % of the printed ones",
        max_rel_diff=worst["rel_diff"],
    )


@check
def check_pi_id_zero(tracking: Tracking, names: Sequence[str] = ("PI-1", "PI-2")) -> Verdict:
    """Holds if, for every PI, RMS(i_d) over the run <= :data:`ID_ZERO_FRACTION` × peak |i_q|.

    Parameters
    ----------
    tracking : mapping
        ``{display name: tracking row}``.
    names : sequence of str
        The PIs.
    """
    rows = dict(zip(names, runs(tracking, *names), strict=True))
    frac = {
        n: r["rms_i_d_A"] / r["peak_i_q_A"] if r["peak_i_q_A"] else float("nan")
        for n, r in rows.items()
    }
    measured = "; ".join(
        f"{n} RMS i_d {r['rms_i_d_A']:.4f} A ({100 * frac[n]:.2f} % of peak "
        f"i_q {r['peak_i_q_A']:.2f} A)"
        for n, r in rows.items()
    )
    bad = [n for n in names if not frac[n] <= ID_ZERO_FRACTION]
    if bad:
        return fails(
            measured,
            f"{', '.join(bad)}: i_d RMS above {100 * ID_ZERO_FRACTION:g} % of the i_q peak",
            tagged(tracking, *bad),
            "tracking",
        )
    return holds(measured, f"i_d RMS below {100 * ID_ZERO_FRACTION:g} % of the i_q peak for both")


@check
def check_pi1_faster(tracking: Tracking) -> Verdict:
    """Holds if rise(PI-1) <= :data:`MUCH_FASTER_RATIO` × rise(PI-2) and PI-1 settles
    (±band) sooner than PI-2 (not settled = never).

    Parameters
    ----------
    tracking : mapping
        ``{display name: tracking row}``.
    """
    a, b = runs(tracking, "PI-1", "PI-2")
    ra, rb = as_inf(a["rise_time_s"]), as_inf(b["rise_time_s"])
    sa, sb = as_inf(a["settling_time_s"]), as_inf(b["settling_time_s"])
    measured = (
        f"rise PI-1 {fmt(1e3 * ra, '.1f')} ms vs PI-2 {fmt(1e3 * rb, '.1f')} ms; "
        f"settling {fmt(1e3 * sa, '.0f')} vs {fmt(1e3 * sb, '.0f')} ms"
    )
    ratio = ra / rb if finite(rb) and rb else float("nan")
    if ratio <= MUCH_FASTER_RATIO and sa < sb:
        return holds(
            measured, f"PI-1 rises in {ratio:.2f}× PI-2's time and settles sooner", rise_ratio=ratio
        )
    return fails(
        measured,
        f"rise-time ratio {fmt(ratio)} (needs <= {MUCH_FASTER_RATIO:.2f}) "
        "or PI-1 does not settle sooner",
        tagged(tracking, "PI-1", "PI-2"),
        "tracking",
    )


@check
def check_pi1_peaks(tracking: Tracking) -> Verdict:
    """Holds if at every load step PI-1's peak |i_q| and peak |v| exceed PI-2's.

    Parameters
    ----------
    tracking : mapping
        ``{display name: tracking row}``.
    """
    ia, ib, va, vb = _step_peaks(tracking, "PI-1", "PI-2")
    measured = _peaks_text(ia, ib, va, vb)
    bad = [i + 1 for i in range(len(ia)) if not (ia[i] > ib[i] and va[i] > vb[i])]
    if bad:
        return fails(
            measured,
            f"PI-1's peaks not above PI-2's at step(s) {bad}",
            tagged(tracking, "PI-1", "PI-2"),
            "tracking",
        )
    return holds(measured, "PI-1 draws more current and voltage than PI-2 at every load step")


@check
def check_pi1_oscillations(tracking: Tracking) -> Verdict:
    """Holds if at every load step PI-1's rebound past the reference (after the dip,
    :func:`pmsmlab.analysis.metrics.load_step_rebounds`) exceeds PI-2's.

    Parameters
    ----------
    tracking : mapping
        ``{display name: tracking row}``.
    """
    rows = runs(tracking, "PI-1", "PI-2")
    ra, rb = events(rows, "rebound", "rad_s", "load-step rebounds")
    da, db_ = events(rows, "dip", "rad_s", "load-step rebounds")
    measured = "; ".join(
        f"step {i + 1}: rebound {ra[i]:.3f} vs {rb[i]:.3f} rad/s (dip {da[i]:.2f} vs {db_[i]:.2f})"
        for i in range(len(ra))
    )
    bad = [i + 1 for i in range(len(ra)) if not ra[i] > rb[i]]
    if bad:
        return fails(
            measured,
            f"PI-1 does not swing past the reference more than PI-2 at step(s) {bad}",
            tagged(tracking, "PI-1", "PI-2"),
            "tracking",
        )
    extra = (
        "; PI-2's dip is the larger one"
        if all(d2 > d1 for d1, d2 in zip(da, db_, strict=True))
        else ""
    )
    return holds(
        measured, "PI-1 swings past the reference after each step, PI-2 less or not at all" + extra
    )


@check
def check_pi2_slow(tracking: Tracking) -> Verdict:
    """Holds if after every load step PI-2 does not recover (±band) before the next event,
    or takes at least :data:`SLOW_RECOVERY_RATIO` × PI-1's recovery time.

    Parameters
    ----------
    tracking : mapping
        ``{display name: tracking row}``.
    """
    ra, rb = events(runs(tracking, "PI-1", "PI-2"), "recovery", "s", "load-step recoveries")

    def ms(x: float) -> str:
        return "not recovered" if not finite(x) else f"{1e3 * x:.0f} ms"

    measured = "; ".join(
        f"step {i + 1}: PI-2 {ms(rb[i])} vs PI-1 {ms(ra[i])}" for i in range(len(rb))
    )
    bad = [
        i + 1
        for i in range(len(rb))
        if finite(rb[i]) and not rb[i] >= SLOW_RECOVERY_RATIO * as_inf(ra[i])
    ]
    if bad:
        return fails(
            measured,
            f"PI-2 recovers within {SLOW_RECOVERY_RATIO:g}× PI-1's time at step(s) {bad}",
            tagged(tracking, "PI-2"),
            "tracking",
        )
    return holds(
        measured,
        "PI-2 does not re-enter the ±1 % band before the next event, or "
        f"takes >= {SLOW_RECOVERY_RATIO:g}× PI-1's time",
    )


@check
def check_mpc_similar(tracking: Tracking, mpc: str = "MPC-1") -> Verdict:
    """Holds if the MPC's rise time is within :data:`SIMILAR_RISE_REL` of PI-1's.

    Parameters
    ----------
    tracking : mapping
        ``{display name: tracking row}``.
    mpc : str
        The MPC's display name.
    """
    a, m = runs(tracking, "PI-1", mpc)
    rel = m["rise_time_s"] / a["rise_time_s"] - 1.0
    measured = (
        f"rise {mpc} {1e3 * m['rise_time_s']:.1f} ms vs PI-1 "
        f"{1e3 * a['rise_time_s']:.1f} ms; overshoot {m['overshoot_pct']:.1f} vs "
        f"{a['overshoot_pct']:.1f} %; settling {fmt(1e3 * m['settling_time_s'], '.0f')}"
        f" vs {fmt(1e3 * a['settling_time_s'], '.0f')} ms"
    )
    if abs(rel) <= SIMILAR_RISE_REL:
        return holds(
            measured,
            f"rise times differ by {100 * rel:+.0f} % (the MPC without PI-1's overshoot)",
            rise_rel=rel,
        )
    return fails(
        measured,
        f"rise times differ by {100 * rel:+.0f} % (more than {100 * SIMILAR_RISE_REL:g} %)",
        tagged(tracking, "PI-1", mpc),
        "tracking",
    )


@check
def check_mpc_smaller_oscillations(tracking: Tracking, mpc: str = "MPC-1") -> Verdict:
    """Holds if at every load step the MPC's speed dip is smaller than PI-1's and its
    rebound past the reference no larger.

    Parameters
    ----------
    tracking : mapping
        ``{display name: tracking row}``.
    mpc : str
        The MPC's display name.
    """
    rows = runs(tracking, "PI-1", mpc)
    da, dm = events(rows, "dip", "rad_s", "load-step dips")
    ra, rm = events(rows, "rebound", "rad_s", "load-step dips")
    measured = "; ".join(
        f"step {i + 1}: dip {dm[i]:.3f} vs {da[i]:.3f} rad/s, rebound {rm[i]:.3f} vs {ra[i]:.3f}"
        for i in range(len(dm))
    )
    bad = [i + 1 for i in range(len(dm)) if not (dm[i] < da[i] and rm[i] <= ra[i])]
    if bad:
        return fails(
            measured,
            f"{mpc} does not deviate less than PI-1 at step(s) {bad}",
            tagged(tracking, "PI-1", mpc),
            "tracking",
        )
    ratio = max(dm[i] / da[i] for i in range(len(dm)))
    return holds(measured, f"{mpc}'s dips are at most {ratio:.2f}× PI-1's", max_dip_ratio=ratio)


@check
def check_mpc_lower_peaks(tracking: Tracking, mpc: str = "MPC-1") -> Verdict:
    """Holds if at every load step the MPC's peak |i_q| and peak |v| are below PI-1's.

    Parameters
    ----------
    tracking : mapping
        ``{display name: tracking row}``.
    mpc : str
        The MPC's display name.
    """
    ia, im, va, vm = _step_peaks(tracking, "PI-1", mpc)
    measured = _peaks_text(im, ia, vm, va)
    bad_i = [i + 1 for i in range(len(im)) if not im[i] < ia[i]]
    bad_v = [i + 1 for i in range(len(im)) if not vm[i] < va[i]]
    if not bad_i and not bad_v:
        return holds(measured, f"{mpc}'s current and voltage peaks below PI-1's at every load step")
    what = ([f"voltage peak higher at step(s) {bad_v}"] if bad_v else []) + (
        [f"current peak not lower at step(s) {bad_i}"] if bad_i else []
    )
    return fails(measured, f"{mpc}: " + "; ".join(what), tagged(tracking, "PI-1", mpc), "tracking")
