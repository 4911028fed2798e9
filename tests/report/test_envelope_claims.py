"""The envelope study's claims on small synthetic tables: each criterion holds, fails and is
not comparable where it should."""

from __future__ import annotations

import math
from types import SimpleNamespace

from pmsmlab.report.envelope_claims import (
    CHECK_DB,
    CURRENT_MARGIN,
    FRACTION_MIN,
    PU_MAX,
    check_current,
    check_fraction,
    check_holds,
    check_linear,
    envelope_claims,
)
from pmsmlab.report.study import FAILS, HOLDS, NOT_COMPARABLE

META = {"base_speed_rad_s": 100.0, "torque_mtpa_nm": 20.0, "I_max_A": 10.0}


def _m(w, fraction, peak=9.0, T_max=20.0, name="PI-1"):
    return {
        "controller": name,
        "speed_rad_s": w,
        "torque_nm": fraction * T_max,
        "torque_max_nm": T_max,
        "fraction": fraction,
        "peak_current_A": peak,
        "status": "ok",
    }


def _d(p, status="ok", checked=False, dev=math.nan, name="PI-1", limiters="", free=None):
    return {
        "controller": name,
        "per_unit": p,
        "speed_rad_s": 100.0 * p,
        "load_nm": 5.0,
        "status": status,
        "checked": checked,
        "check_max_dev_db": dev,
        "check_linear_max_dev_db": dev if free is None else free,
        "check_limiters": limiters,
    }


def _t(measured=(), dynamics=()):
    return SimpleNamespace(measured=list(measured), dynamics=list(dynamics), meta=META)


def test_fraction_holds_fails_and_ignores_speeds_outside_its_range():
    ok = _t([_m(0.0, 1.0), _m(200.0, FRACTION_MIN)])
    assert check_fraction(ok, "PI-1").verdict == HOLDS
    low = _t([_m(0.0, 1.0), _m(200.0, FRACTION_MIN - 0.01)])
    v = check_fraction(low, "PI-1")
    assert v.verdict == FAILS and v.evidence_rows[0]["speed_rad_s"] == 200.0
    # beyond PU_MAX base speeds, or an envelope torque below the floor: not judged
    beyond = _t([_m(0.0, 1.0), _m(PU_MAX * 100.0 + 1.0, 0.1), _m(50.0, 0.1, T_max=0.1)])
    assert check_fraction(beyond, "PI-1").verdict == HOLDS
    assert check_fraction(_t([_m(300.0, 1.0)]), "PI-1").verdict == NOT_COMPARABLE
    nan = _t([_m(0.0, math.nan)])
    assert check_fraction(nan, "PI-1").verdict == FAILS


def test_current_limit_at_its_margin():
    edge = CURRENT_MARGIN * META["I_max_A"]
    assert check_current(_t([_m(0.0, 1.0, peak=edge)]), "PI-1").verdict == HOLDS
    assert check_current(_t([_m(0.0, 1.0, peak=edge * 1.001)]), "PI-1").verdict == FAILS
    assert check_current(_t([_m(0.0, 1.0)]), "MPC-1").verdict == NOT_COMPARABLE


def test_holds_every_point():
    assert check_holds(_t(dynamics=[_d(0.5), _d(1.0)]), "PI-1").verdict == HOLDS
    v = check_holds(_t(dynamics=[_d(0.5), _d(2.0, "limited: voltage")]), "PI-1")
    assert v.verdict == FAILS and v.reason == "limited: voltage"


def test_linear_check_within_its_bound():
    assert check_linear(_t(dynamics=[_d(0.5, checked=True, dev=CHECK_DB)])).verdict == HOLDS
    v = check_linear(_t(dynamics=[_d(0.5, checked=True, dev=CHECK_DB + 0.01)]))
    assert v.verdict == FAILS
    assert check_linear(_t(dynamics=[_d(0.5)])).verdict == NOT_COMPARABLE
    # a limiter acting in the sweeps: those frequencies are reported, not judged
    lim = _d(0.5, checked=True, dev=3.1, limiters="voltage", free=0.01)
    v = check_linear(_t(dynamics=[lim]))
    assert v.verdict == HOLDS and "a limiter acts in the sweeps of 1 of them" in v.measured
    only = _d(0.5, checked=True, dev=3.1, limiters="voltage", free=math.nan)
    assert check_linear(_t(dynamics=[only])).verdict == NOT_COMPARABLE


def test_claims_per_controller():
    t = _t(
        [_m(0.0, 1.0), _m(0.0, 1.0, name="MPC-1")],
        [_d(0.5), _d(0.5, name="MPC-1")],
    )
    ids = [r.claim.id for r in envelope_claims(t)]
    assert ids == ["F1", "I1", "F2", "I2", "D1", "D2", "L1"]


def test_a_tripped_run_fails_both_claims_and_is_counted():
    t = _t([_m(0.0, 1.0), _m(50.0, math.nan, peak=math.nan)])
    for fn in (check_fraction, check_current):
        v = fn(t, "PI-1")
        assert v.verdict == FAILS
        assert "1 of 2 runs tripped or diverged" in v.measured
        assert "nan" not in v.measured
