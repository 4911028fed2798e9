"""The reference generator: at steady state the feed-forward reference sits on the envelope
(or meets the demand at least current), the voltage-feedback law's fixed point is the
feed-forward solution, and both linearizations are the finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest
from salient_motors import IPMSM, MTPV, SURFACE

from pmsmlab.analysis.envelope import corner_speed, envelope_table, max_speed
from pmsmlab.control.current_reference import (
    feedforward_reference,
    feedforward_slopes,
    fw_delta_min,
    fw_feedback_reference,
    fw_feedback_slopes,
    fw_feedback_update,
)
from pmsmlab.control.mtpa import mtpa_currents, mtpa_i_d
from pmsmlab.control.operating_limits import (
    REGION_FW,
    REGION_MTPA,
    REGION_MTPV,
    drive_model,
    mtpa_at_current,
    steady_torque,
    steady_voltage,
)
from pmsmlab.params import InverterParams

INV = InverterParams(k_u=0.9)
MOTORS = [IPMSM, SURFACE, MTPV]
IDS = ["ipmsm", "surface", "mtpv"]


def _model(motor):
    return drive_model(motor, INV)


def _speeds(m):
    """Electrical speeds across the regions: below the corner, in FW, deep in FW (MTPV for
    the motors that have it), up to 0.97 of the maximum speed."""
    w = np.array([0.5, 1.3, 2.0, 2.6, 8.0]) * corner_speed(m)
    w_max = max_speed(m)
    if math.isfinite(w_max):
        w = np.append(w[w < 0.97 * w_max], 0.97 * w_max)
    return w * m.n_p


@pytest.mark.parametrize("motor", MOTORS, ids=IDS)
def test_mtpa_at_current_is_on_the_mtpa_curve(motor):
    m = _model(motor)
    for I in (0.1 * m.I_max, 0.5 * m.I_max, m.I_max):
        i_d, i_q = mtpa_at_current(I, 1.0, m)
        assert math.hypot(i_d, i_q) == pytest.approx(I, rel=1e-14)
        assert i_d == pytest.approx(mtpa_i_d(i_q, m.psi_f, m.L_q - m.L_d), rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("motor", MOTORS, ids=IDS)
def test_feedforward_beyond_the_envelope_sits_on_it(motor):
    """A demand above the envelope gets the envelope's point at every speed (limited), and
    the torque it gives is the envelope's ``T_max``."""
    m = _model(motor)
    for w_r in _speeds(m):
        env = envelope_table(m, np.array([w_r / m.n_p]))[0]
        i_d, i_q, region, limited = feedforward_reference(10.0 * env[0], w_r, m)
        assert limited and region == int(env[5])
        assert steady_torque(i_d, i_q, m) == pytest.approx(env[0], rel=1e-12)


@pytest.mark.parametrize("motor", MOTORS, ids=IDS)
def test_feedforward_within_the_envelope_meets_the_demand_at_least_current(motor):
    """Below the envelope the reference gives the demanded torque within both limits: the
    MTPA point where the voltage allows, else a point on the voltage limit whose current is
    the least of all the points with that torque within the voltage limit (a fine search
    along the constant-torque curve)."""
    m = _model(motor)
    c, D = 1.5 * m.n_p, m.L_d - m.L_q
    for w_r in _speeds(m):
        T_max = envelope_table(m, np.array([w_r / m.n_p]))[0, 0]
        for frac in (0.2, 0.6, 0.95):
            T = frac * T_max
            i_d, i_q, region, limited = feedforward_reference(T, w_r, m)
            assert not limited
            assert steady_torque(i_d, i_q, m) == pytest.approx(T, rel=1e-10)
            v = math.hypot(*steady_voltage(i_d, i_q, w_r, m))
            i = math.hypot(i_d, i_q)
            assert v <= m.U_max * (1 + 1e-9) and i <= m.I_max * (1 + 1e-9)
            if region == REGION_MTPA:
                assert (i_d, i_q) == pytest.approx(mtpa_currents(T, motor), rel=1e-12, abs=1e-12)
                continue
            assert region == REGION_FW and v == pytest.approx(m.U_max, rel=1e-9)
            x_d = np.linspace(-m.I_max, m.I_max, 400001)
            x_q = T / (c * (m.psi_f + D * x_d))
            v_d, v_q = steady_voltage(x_d, x_q, w_r, m)
            ok = v_d**2 + v_q**2 <= m.U_max**2
            assert ok.any()
            assert i <= np.hypot(x_d, x_q)[ok].min() * (1 + 1e-6)


def _fixed_point(T, w_r, m, k_fw=2.0, T_s=1e-3, periods=200000):
    """Iterate the feedback law with the steady-state voltage of its own reference."""
    delta = 0.0
    for _ in range(periods):
        delta_min, e_d, e_q = fw_delta_min(T, w_r, m)
        i_d, i_q = fw_feedback_reference(T, delta, m, e_d, e_q)
        v = math.hypot(*steady_voltage(i_d, i_q, w_r, m))
        new = fw_feedback_update(delta, v, m.U_max, k_fw, T_s, delta_min)
        if new == delta:
            break
        delta = new
    return i_d, i_q


@pytest.mark.parametrize("motor", MOTORS, ids=IDS)
def test_feedback_law_fixed_point_is_the_feedforward_solution(motor):
    """Integrating ``k_fw (U_max − |v*|)`` with the steady-state voltage of the reference, the
    law settles on the feed-forward solution: MTPA, FW below and at the current limit, MTPV
    (to 1e-7 of I_max)."""
    m = _model(motor)
    seen = set()
    for w_r in _speeds(m):
        T_max = envelope_table(m, np.array([w_r / m.n_p]))[0, 0]
        for T in (0.6 * T_max, 2.0 * T_max):
            ff_d, ff_q, region, _ = feedforward_reference(T, w_r, m)
            fb_d, fb_q = _fixed_point(T, w_r, m)
            seen.add(region)
            assert fb_d == pytest.approx(ff_d, abs=1e-7 * m.I_max)
            assert fb_q == pytest.approx(ff_q, abs=1e-7 * m.I_max)
    assert {REGION_MTPA, REGION_FW} <= seen
    if motor is MTPV:
        assert REGION_MTPV in seen


def _fd(f, x, h):
    return (np.asarray(f(x + h)) - np.asarray(f(x - h))) / (2 * h)


@pytest.mark.slow
@pytest.mark.parametrize("motor", MOTORS, ids=IDS)
def test_feedforward_slopes_are_the_finite_differences(motor):
    """In every region (MTPA, MTPA at the current limit, FW, FW at the current limit,
    MTPV) the implicit-function slopes match central differences to 1e-6."""
    m = _model(motor)
    for w_r in _speeds(m):
        T_max = envelope_table(m, np.array([w_r / m.n_p]))[0, 0]
        for T in (0.5 * T_max, 3.0 * T_max):
            S = feedforward_slopes(T, w_r, m)
            dT = _fd(lambda x, w_r=w_r: feedforward_reference(x, w_r, m)[:2], T, 1e-6 * T_max)
            dw = _fd(lambda x, T=T: feedforward_reference(T, x, m)[:2], w_r, 1e-6 * w_r)
            scale_T, scale_w = m.I_max / T_max, m.I_max / w_r
            assert np.allclose(S[:, 0], dT, atol=1e-6 * scale_T), (w_r, T, S, dT)
            assert np.allclose(S[:, 1], dw, atol=1e-6 * scale_w), (w_r, T, S, dw)


@pytest.mark.parametrize("motor", MOTORS, ids=IDS)
def test_feedback_slopes_are_the_finite_differences(motor):
    m = _model(motor)
    w_r = 2.0 * corner_speed(m) * m.n_p
    T_max = envelope_table(m, np.array([w_r / m.n_p]))[0, 0]
    _, e_d, e_q = fw_delta_min(T_max, w_r, m)
    for T, delta in ((0.5 * T_max, -0.1 * m.I_max), (0.9 * T_max, -0.3 * m.I_max)):
        S = fw_feedback_slopes(T, delta, m, e_d, e_q)
        dT = _fd(lambda x, d=delta: fw_feedback_reference(x, d, m, e_d, e_q), T, 1e-6 * T_max)
        dD = _fd(lambda x, T=T: fw_feedback_reference(T, x, m, e_d, e_q), delta, 1e-7 * m.I_max)
        assert np.allclose(S[:, 0], dT, atol=1e-6 * m.I_max / T_max)
        assert np.allclose(S[:, 1], dD, atol=1e-6)


def test_feedback_update_integrates_and_holds_its_bounds():
    assert fw_feedback_update(0.0, 300.0, 280.0, 2.0, 1e-3, -5.0) == pytest.approx(-0.04)
    assert fw_feedback_update(-1.0, 200.0, 280.0, 2.0, 1e-3, -5.0) == pytest.approx(-0.84)
    assert fw_feedback_update(-0.01, 200.0, 280.0, 2.0, 1e-3, -5.0) == 0.0
    assert fw_feedback_update(-4.99, 900.0, 280.0, 2.0, 1e-3, -5.0) == -5.0


def test_regions_along_the_speed_axis_of_the_mtpv_motor():
    """MTPA, then FW, then MTPV with rising speed at a demand above the envelope."""
    m = _model(MTPV)
    regions = [feedforward_reference(1e4, w, m)[2] for w in _speeds(m)]
    assert regions[0] == REGION_MTPA and REGION_FW in regions and regions[-1] == REGION_MTPV
