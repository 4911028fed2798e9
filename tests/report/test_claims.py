"""The paper's claims: every criterion on small synthetic tables (holds, does not hold, not
comparable) and the helpers they use."""

import math
import os
import re
from pathlib import Path

import numpy as np
import pytest

from pmsmlab.report import claims as cl

#: The paper's text (not shipped: it is the authors'); ``PMSMLAB_PAPER_TEXT=FILE`` runs the
#: verbatim-quote check, which is skipped without it.
PAPER = Path(os.environ.get("PMSMLAB_PAPER_TEXT", "/nonexistent"))
J, B_M, K_E = 0.1566, 0.98e-3, 5.6


# ---------------------------------------------------------------- table builders
def sweep(key: str, curves: dict[str, dict[float, float]], **cols) -> list[dict]:
    """Rows ``{controller, frequency_hz, key, limiters, flag, ...}``."""
    rows = []
    for name, pts in curves.items():
        for f, v in pts.items():
            rows.append(
                {"controller": name, "frequency_hz": f, key: v, "limiters": "", "flag": "", **cols}
            )
    return rows


def bode(
    gains: dict[str, dict[float, float]], phases: dict[str, dict[float, float]] | None = None
) -> list[dict]:
    rows = sweep("gain_db", gains)
    for r in rows:
        r["phase_deg"] = (phases or {}).get(r["controller"], {}).get(r["frequency_hz"], 0.0)
        r["predicted_gain_db"] = r["gain_db"]
    return rows


def first_order(fc: float, freqs) -> dict[float, float]:
    return {f: -10 * math.log10(1 + (f / fc) ** 2) for f in freqs}


def track(**kw) -> dict:
    """A tracking row with harmless defaults."""
    row = {
        "rise_time_s": 0.015,
        "overshoot_pct": 0.0,
        "settling_time_s": 0.03,
        "dip_1_rad_s": 0.5,
        "recovery_1_s": 0.05,
        "dip_2_rad_s": 0.3,
        "recovery_2_s": 0.04,
        "peak_i_q_1_A": 3.0,
        "peak_v_1_V": 100.0,
        "peak_i_q_2_A": 4.0,
        "peak_v_2_V": 120.0,
        "rebound_1_rad_s": 0.0,
        "rebound_2_rad_s": 0.0,
        "rms_i_d_A": 0.02,
        "peak_i_q_A": 10.0,
        "w_ref_rad_s": 10.0,
    }
    row.update(kw)
    return row


def verdict(v: cl.Verdict) -> str:
    assert v.reason and v.measured
    return v.verdict


HOLDS, FAILS, NC = cl.HOLDS, cl.FAILS, cl.NOT_COMPARABLE


# ---------------------------------------------------------------- the list itself
def test_claims_are_numbered_in_order_with_unique_slugs():
    ids = [c.id for c in cl.CLAIMS]
    assert ids == [f"C{i}" for i in range(1, len(ids) + 1)]
    assert len({c.slug for c in cl.CLAIMS}) == len(ids)
    for c in cl.CLAIMS:
        assert c.quote and c.criterion.startswith(("holds if", "PI-1 swept")) and c.needs


def _normalize(text: str) -> str:
    text = text.replace(r"\widehat{\omega}_m", "ω̂_m").replace(r"\omega_z", "ω_z")
    text = text.replace("$", "")
    return " ".join(text.split())


@pytest.mark.skipif(not PAPER.exists(), reason="PMSMLAB_PAPER_TEXT not set")
def test_every_quote_is_verbatim_from_the_paper():
    paper = _normalize(PAPER.read_text(encoding="utf-8"))
    for c in cl.CLAIMS:
        assert _normalize(c.quote) in paper, (c.id, c.quote)


def test_evaluate_with_nothing_measured_is_not_comparable_everywhere():
    results = cl.evaluate(cl.Measured(), cl.CLAIMS)
    assert [r.claim.id for r in results] == [c.id for c in cl.CLAIMS]
    assert all(r.verdict.verdict == NC for r in results)
    assert cl.counts(results) == {HOLDS: 0, FAILS: 0, NC: len(cl.CLAIMS)}
    text = cl.format_claims(results)
    for c in cl.CLAIMS:
        assert re.search(rf"^{c.id}\s+not comparable", text, re.M)


def test_verdict_refuses_unknown_words():
    with pytest.raises(ValueError):
        cl.Verdict("maybe", "-", "-")


# ---------------------------------------------------------------- helpers
def test_bandwidth_interpolates_in_log_frequency():
    f = np.geomspace(1, 200, 25)
    g = [first_order(20.0, [x])[x] for x in f]
    bw, kind = cl.bandwidth_hz(f, g)
    assert kind == "=" and bw == pytest.approx(20.0, rel=0.02)
    assert cl.bandwidth_hz(f, np.zeros_like(f)) == (200.0, ">")
    assert cl.bandwidth_hz(f, np.full_like(f, -10.0)) == (1.0, "<")
    assert cl.bandwidth_hz([], [])[1] == ""


def test_unwrap_ambiguity_on_coarse_grids():
    assert not cl.unwrap_ambiguous([0, -40, -80, -120, -160, 160])
    assert cl.unwrap_ambiguous([0, -150])


# ---------------------------------------------------------------- Table II
def test_table2():
    rows = [
        {
            "loop": "PI_i",
            "quantity": "K_p",
            "computed": 23.864,
            "printed": 23.88,
            "rel_diff": 23.864 / 23.88 - 1,
        }
    ]
    assert verdict(cl.check_table2(rows)) == HOLDS
    rows.append(
        {
            "loop": "PI-1_ω",
            "quantity": "K_i",
            "computed": 50.0,
            "printed": 43.973,
            "rel_diff": 50 / 43.973 - 1,
        }
    )
    v = cl.check_table2(rows)
    assert v.verdict == FAILS and len(v.evidence_rows) == 1
    assert cl.check_table2([]).verdict == NC


# ---------------------------------------------------------------- tracking
def test_pi_id_zero():
    ok = {"PI-1": track(rms_i_d_A=0.03), "PI-2": track(rms_i_d_A=0.09)}
    assert verdict(cl.check_pi_id_zero(ok)) == HOLDS
    bad = {"PI-1": track(), "PI-2": track(rms_i_d_A=0.2)}
    assert verdict(cl.check_pi_id_zero(bad)) == FAILS
    assert cl.check_pi_id_zero({"PI-1": track()}).verdict == NC


def test_pi1_faster():
    ok = {
        "PI-1": track(rise_time_s=0.016, settling_time_s=0.157),
        "PI-2": track(rise_time_s=0.030, settling_time_s=math.nan),
    }
    assert verdict(cl.check_pi1_faster(ok)) == HOLDS
    close = {"PI-1": track(rise_time_s=0.025), "PI-2": track(rise_time_s=0.030)}
    assert verdict(cl.check_pi1_faster(close)) == FAILS
    slower_settle = {
        "PI-1": track(rise_time_s=0.01, settling_time_s=math.nan),
        "PI-2": track(rise_time_s=0.03, settling_time_s=0.5),
    }
    assert verdict(cl.check_pi1_faster(slower_settle)) == FAILS


def test_pi1_peaks():
    ok = {
        "PI-1": track(peak_i_q_1_A=3.0, peak_v_1_V=101, peak_i_q_2_A=3.9, peak_v_2_V=119),
        "PI-2": track(peak_i_q_1_A=2.4, peak_v_1_V=94, peak_i_q_2_A=3.6, peak_v_2_V=115),
    }
    assert verdict(cl.check_pi1_peaks(ok)) == HOLDS
    ok["PI-2"]["peak_v_2_V"] = 125
    assert verdict(cl.check_pi1_peaks(ok)) == FAILS


def test_pi1_oscillations():
    ok = {
        "PI-1": track(rebound_1_rad_s=0.11, rebound_2_rad_s=0.06),
        "PI-2": track(rebound_1_rad_s=0.0, rebound_2_rad_s=0.0),
    }
    assert verdict(cl.check_pi1_oscillations(ok)) == HOLDS
    ok["PI-2"]["rebound_2_rad_s"] = 0.1
    assert verdict(cl.check_pi1_oscillations(ok)) == FAILS


def test_pi2_slow():
    ok = {
        "PI-1": track(recovery_1_s=0.11, recovery_2_s=0.07),
        "PI-2": track(recovery_1_s=math.nan, recovery_2_s=0.5),
    }
    assert verdict(cl.check_pi2_slow(ok)) == HOLDS
    ok["PI-2"]["recovery_2_s"] = 0.1
    assert verdict(cl.check_pi2_slow(ok)) == FAILS


def test_mpc_similar():
    ok = {"PI-1": track(rise_time_s=0.0165), "MPC-1": track(rise_time_s=0.0147)}
    assert verdict(cl.check_mpc_similar(ok)) == HOLDS
    ok["MPC-1"]["rise_time_s"] = 0.008
    assert verdict(cl.check_mpc_similar(ok)) == FAILS
    assert cl.check_mpc_similar({"PI-1": track()}).verdict == NC


def test_mpc_smaller_oscillations():
    ok = {
        "PI-1": track(dip_1_rad_s=1.3, dip_2_rad_s=0.67, rebound_1_rad_s=0.11),
        "MPC-1": track(dip_1_rad_s=0.23, dip_2_rad_s=0.11),
    }
    assert verdict(cl.check_mpc_smaller_oscillations(ok)) == HOLDS
    ok["MPC-1"]["dip_2_rad_s"] = 0.7
    assert verdict(cl.check_mpc_smaller_oscillations(ok)) == FAILS


def test_mpc_lower_peaks():
    ok = {
        "PI-1": track(peak_i_q_1_A=3.0, peak_v_1_V=101, peak_i_q_2_A=3.9, peak_v_2_V=119),
        "MPC-1": track(peak_i_q_1_A=2.9, peak_v_1_V=95, peak_i_q_2_A=3.8, peak_v_2_V=110),
    }
    assert verdict(cl.check_mpc_lower_peaks(ok)) == HOLDS
    ok["MPC-1"]["peak_v_1_V"] = 128.6  # as measured: voltage higher
    v = cl.check_mpc_lower_peaks(ok)
    assert v.verdict == FAILS and "voltage peak higher at step(s) [1]" in v.reason


# ---------------------------------------------------------------- stiffness
def test_mpc_10hz():
    rows = sweep("stiffness_db", {"PI-1": {10.0: 19.7}, "MPC-1": {10.0: 45.8}})
    assert verdict(cl.check_mpc_10hz(rows)) == HOLDS
    rows = sweep("stiffness_db", {"PI-1": {10.0: 19.7}, "MPC-1": {10.0: 20.0}})
    assert verdict(cl.check_mpc_10hz(rows)) == FAILS
    assert cl.check_mpc_10hz([]).verdict == NC


def test_low_frequency_stiffness():
    f = (2.0, 3.0, 3.9, 6.0)
    good = {
        "MPC-1": dict.fromkeys(f, 55.0),
        "PI-1": dict.fromkeys(f, 25.0),
        "PI-2": {2.0: 20, 3.0: 20, 3.9: 20, 6.0: 30},
    }  # breaks only above the band
    v = cl.check_low_frequency_stiffness(sweep("stiffness_db", good))
    assert verdict(v) == HOLDS and v.values["order_breaks_hz"] == 6.0
    bad = {k: dict(v) for k, v in good.items()}
    bad["PI-2"][3.0] = 26.0
    v = cl.check_low_frequency_stiffness(sweep("stiffness_db", bad))
    assert verdict(v) == FAILS and {r["frequency_hz"] for r in v.evidence_rows} == {3.0}
    only_high = {k: {6.0: x[6.0]} for k, x in good.items()}
    assert cl.check_low_frequency_stiffness(sweep("stiffness_db", only_high)).verdict == NC


def test_mid_frequency_stiffness():
    f = (35.0, 60.0, 90.0)
    good = {
        "PI-1": dict.fromkeys(f, 38.0),
        "PI-2": dict.fromkeys(f, 38.5),
        "MPC-1": dict.fromkeys(f, 37.0),
    }
    assert verdict(cl.check_mid_frequency_stiffness(sweep("stiffness_db", good))) == HOLDS
    mpc_stiffer = {**good, "MPC-1": {35.0: 40.0, 60.0: 37.0, 90.0: 37.0}}
    v = cl.check_mid_frequency_stiffness(sweep("stiffness_db", mpc_stiffer))
    assert verdict(v) == FAILS and "as stiff or stiffer at 35 Hz" in v.reason
    far = {**good, "MPC-1": dict.fromkeys(f, 30.0)}  # PIs 8 dB stiffer: not "slightly"
    v = cl.check_mid_frequency_stiffness(sweep("stiffness_db", far))
    assert verdict(v) == FAILS and "more than 3 dB" in v.reason
    assert (
        cl.check_mid_frequency_stiffness(sweep("stiffness_db", {"PI-1": {10.0: 1}})).verdict == NC
    )


def test_high_frequency_inertia():
    ref = cl.inertia_db(200.0, J, B_M)
    good = {n: {200.0: ref - 0.2} for n in ("PI-1", "PI-2", "MPC-1")}
    assert verdict(cl.check_high_frequency_inertia(sweep("stiffness_db", good), J, B_M)) == HOLDS
    bad = {**good, "MPC-1": {200.0: ref - 3.4}}
    v = cl.check_high_frequency_inertia(sweep("stiffness_db", bad), J, B_M)
    assert verdict(v) == FAILS and "MPC-1" in v.reason
    low = {n: {50.0: 30.0} for n in ("PI-1", "PI-2", "MPC-1")}
    assert cl.check_high_frequency_inertia(sweep("stiffness_db", low), J, B_M).verdict == NC


# ---------------------------------------------------------------- Bode
def _trace_row(name, gain, rms_i_d, rms_i_q=1.5):
    return {
        "controller": name,
        "frequency_hz": 15.0,
        "gain_db": gain,
        "phase_deg": -30.0,
        "rms_i_d_A": rms_i_d,
        "max_abs_i_d_A": 2 * rms_i_d,
        "rms_i_q_A": rms_i_q,
    }


def test_id_zero_15hz():
    ok = [_trace_row("MPC-1", -0.5, 0.005), _trace_row("PI-1", 3.0, 0.045)]
    assert verdict(cl.check_id_zero_15hz(ok)) == HOLDS
    bad = [_trace_row("MPC-1", -0.5, 0.005), _trace_row("PI-1", 3.0, 0.3)]
    assert verdict(cl.check_id_zero_15hz(bad)) == FAILS
    assert cl.check_id_zero_15hz(ok[:1]).verdict == NC


def test_unit_gain_15hz():
    ok = [_trace_row("MPC-1", -0.5, 0.0), _trace_row("PI-1", 4.0, 0.0)]
    assert verdict(cl.check_unit_gain_15hz(ok)) == HOLDS
    pi_attenuates = [_trace_row("MPC-1", -0.48, 0.0), _trace_row("PI-1", -2.17, 0.0)]
    v = cl.check_unit_gain_15hz(pi_attenuates)
    assert verdict(v) == FAILS and "attenuates" in v.reason
    mpc_off = [_trace_row("MPC-1", -3.0, 0.0), _trace_row("PI-1", 4.0, 0.0)]
    assert verdict(cl.check_unit_gain_15hz(mpc_off)) == FAILS


def test_bandwidth():
    f = np.geomspace(2, 200, 30)
    good = {
        "MPC-1": first_order(40, f),
        "MPC-2": first_order(34, f),
        "PI-1": first_order(16, f),
        "PI-2": first_order(11, f),
    }
    v = cl.check_bandwidth(bode(good))
    assert verdict(v) == HOLDS
    assert v.values["MPC-2"]["bandwidth_hz"] == pytest.approx(34, rel=0.03)
    bad = {**good, "MPC-2": first_order(12, f)}
    assert verdict(cl.check_bandwidth(bode(bad))) == FAILS
    wide = {n: first_order(1000, f) for n in good}  # nobody reaches -3 dB
    assert cl.check_bandwidth(bode(wide)).verdict == NC


def test_pi1_starts_higher():
    ok = {"PI-1": {2.0: 0.56, 5.0: 2.5}, "PI-2": {2.0: 0.11, 5.0: -0.7}}
    assert verdict(cl.check_pi1_starts_higher(bode(ok))) == HOLDS
    bad = {"PI-1": {2.0: 0.0}, "PI-2": {2.0: 0.11}}
    assert verdict(cl.check_pi1_starts_higher(bode(bad))) == FAILS


def test_pi1_peak():
    f = np.geomspace(2, 50, 20)
    peaked = {"PI-1": {x: 7.5 - 10 * math.log10(x / 8) ** 2 for x in f}}
    assert verdict(cl.check_pi1_peak(bode(peaked))) == HOLDS
    low = {"PI-1": {x: 2.8 - 10 * math.log10(x / 7) ** 2 for x in f}}
    peak = {
        "ct_peak_db": 2.71,
        "linear_peak_db": 2.80,
        "zero_factor_for_target": 24841.0,
        "zero_factor_peak_hz": 15.7,
        "delay_for_target_s": 0.008,
        "delay_peak_hz": 11.3,
    }
    amp = [
        {
            "controller": "PI-1",
            "frequency_hz": 7.0,
            "gain_db": 2.8,
            "limiters": "",
            "amplitude_rad_s": 5.0,
        }
    ]
    v = cl.check_pi1_peak(bode(low), peak, amp)
    assert verdict(v) == FAILS and v.evidence_rows
    assert "24841" in v.reason and "8.0 ms" in v.reason and "no limiter acts at 1 or 5" in v.reason
    amp[0]["limiters"] = "voltage"
    assert "limiter active: voltage" in cl.check_pi1_peak(bode(low), peak, amp).reason
    assert cl.check_pi1_peak([]).verdict == NC


def test_pi_alike_above_30():
    f = (10.0, 35.0, 100.0, 200.0)
    ok = {
        "PI-1": {10.0: 3.0, 35.0: -10.0, 100.0: -22.0, 200.0: -32.5},
        "PI-2": {10.0: -2.0, 35.0: -10.4, 100.0: -22.1, 200.0: -32.4},
    }
    assert set(f) == set(ok["PI-1"])
    assert verdict(cl.check_pi_alike_above_30(bode(ok))) == HOLDS  # 10 Hz does not count
    bad = {**ok, "PI-2": {**ok["PI-2"], 100.0: -20.0}}
    assert verdict(cl.check_pi_alike_above_30(bode(bad))) == FAILS
    assert cl.check_pi_alike_above_30(bode({"PI-1": {10.0: 1}, "PI-2": {10.0: 1}})).verdict == NC


def test_mpc2_less_lag():
    f = (2.0, 10.0, 30.0, 48.0, 100.0)
    g = {"MPC-1": dict.fromkeys(f, 0.0), "MPC-2": dict.fromkeys(f, 0.0)}
    ph = {
        "MPC-1": {2.0: -4, 10.0: -20, 30.0: -59, 48.0: -88, 100.0: -140},
        "MPC-2": {2.0: 0, 10.0: 0, 30.0: 3, 48.0: 12, 100.0: 80},
    }
    assert verdict(cl.check_mpc2_less_lag(bode(g, ph))) == HOLDS
    ph_bad = {**ph, "MPC-2": {**ph["MPC-2"], 30.0: -40}}
    v = cl.check_mpc2_less_lag(bode(g, ph_bad))
    assert verdict(v) == FAILS and [r["frequency_hz"] for r in v.evidence_rows][0] == 30.0


def test_pi_phase_path():
    f = (2.0, 10.0, 30.0, 80.0, 150.0, 200.0)
    g = {"PI-1": dict.fromkeys(f, 0.0), "PI-2": dict.fromkeys(f, 0.0)}
    ph = {
        n: {2.0: -1, 10.0: -55, 30.0: -99, 80.0: -140, 150.0: -175, 200.0: 167} for n in g
    }  # 167 = -193 wrapped
    v = cl.check_pi_phase_path(bode(g, ph))
    assert verdict(v) == HOLDS and v.values["PI-1"]["end_deg"] == pytest.approx(-193)
    ph_bad = {**ph, "PI-2": {**ph["PI-2"], 2.0: -40}}
    assert verdict(cl.check_pi_phase_path(bode(g, ph_bad))) == FAILS
    short = {n: {2.0: 0.0, 50.0: 0.0} for n in g}
    assert cl.check_pi_phase_path(bode(short, {n: {2.0: 0, 50.0: -90} for n in g})).verdict == NC


def test_mpc2_phase_rises():
    ph = {
        "MPC-2": {
            20.0: 1,
            56.0: 18,
            77.0: 41,
            90.0: 59,
            106.0: 85,
            124.0: 122,
            146.0: 180,
            171.0: -97,
            200.0: -16,
        }
    }  # as measured, wrapped
    g = {"MPC-2": dict.fromkeys(ph["MPC-2"], -10.0)}
    assert verdict(cl.check_mpc2_phase_rises(bode(g, ph))) == HOLDS
    ph_bad = {"MPC-2": {**ph["MPC-2"], 124.0: 80}}
    assert verdict(cl.check_mpc2_phase_rises(bode(g, ph_bad))) == FAILS
    coarse = {"MPC-2": {20.0: 1, 56.0: 18, 104.0: 160, 200.0: -16}}  # 160 -> -16: ambiguous
    assert (
        cl.check_mpc2_phase_rises(
            bode({"MPC-2": dict.fromkeys(coarse["MPC-2"], 0.0)}, coarse)
        ).verdict
        == NC
    )


def test_mpc2_attenuation():
    assert verdict(cl.check_mpc2_attenuation(bode({"MPC-2": {10.0: 0, 200.0: -36.8}}))) == HOLDS
    assert verdict(cl.check_mpc2_attenuation(bode({"MPC-2": {10.0: 0, 200.0: -6.0}}))) == FAILS
    assert cl.check_mpc2_attenuation(bode({"MPC-2": {10.0: 0.0}})).verdict == NC


def test_high_speed_instability():
    clean = bode({"PI-1": {10.0: 1.3, 25.0: -6.9}})
    for r in clean:
        r["speed_rad_s"] = 10.0
    v = cl.check_high_speed_instability(clean)
    assert verdict(v) == FAILS and "10 rad/s" in v.measured
    saturated = [dict(r) for r in clean]
    saturated[0].update(
        limiters="voltage",
        flag="differs from linear prediction: voltage limiter active (nonlinear)",
    )
    assert verdict(cl.check_high_speed_instability(saturated)) == HOLDS
    diverged = [dict(r) for r in clean]
    diverged[1].update(flag="failed: SimulationDiverged: current trip", gain_db=math.nan)
    assert verdict(cl.check_high_speed_instability(diverged)) == HOLDS
    odd = [dict(r) for r in clean]
    odd[0]["flag"] = "differs from linear prediction: unexplained"
    assert cl.check_high_speed_instability(odd).verdict == NC
    assert cl.check_high_speed_instability([]).verdict == NC
