"""Dead-time edge logic and device drops (docs/model.md, "Inverter non-idealities"), as pure
functions: the period's actual edges for given phase-current signs, against the classic results."""

import math

import numpy as np
import pytest

from pmsmlab.plant import deadtime as dt_mod
from pmsmlab.plant.svm import leg_duties, switching_intervals
from pmsmlab.plant.transforms import clarke

T_S, V_DC = 1e-3, 540.0


def period_pattern(duty, i_abc, t_d, V_0=0.0):
    """Run the event machine over one period with the currents ``i_abc`` (a tuple, or a
    function of the time in the period); returns the intervals as (duration, leg states,
    v_alpha, v_beta)."""
    current = i_abc if callable(i_abc) else (lambda t: tuple(i_abc))
    ev_t, ev_leg, ev_kind = np.zeros(6), np.zeros(6, np.int64), np.zeros(6, np.int64)
    n_ev = dt_mod.commanded_edges(np.asarray(duty, float), T_S, ev_t, ev_leg, ev_kind)
    s, pend_t, pend_s = np.zeros(3), np.zeros(3), np.zeros(3)
    dt_mod.initial_legs(np.asarray(duty, float), s, pend_t)
    t, ie, out = 0.0, 0, []
    while t < T_S:
        ie = dt_mod.process_events(
            t, ie, n_ev, ev_t, ev_leg, ev_kind, s, pend_t, pend_s, current(t), t_d, T_S
        )
        t_next = dt_mod.next_time(ie, n_ev, ev_t, pend_t, T_S)
        va, vb = dt_mod.leg_voltage(s, current(t), V_DC, V_0)
        out.append((t_next - t, s.copy(), va, vb))
        t = t_next
    return out


def mean_legs(pattern):
    return sum(d * s for d, s, _, _ in pattern) / T_S


@pytest.mark.parametrize("i_abc", [(3.0, -1.0, -2.0), (-3.0, 1.0, 2.0), (1.0, 2.0, -3.0)])
def test_average_pole_voltage_loses_sign_i_td_fsw_vdc(i_abc):
    """Per leg, the mean pole voltage differs from the command by −sign(i_x) t_d f_sw V_dc."""
    duty = np.array([0.7, 0.45, 0.2])
    t_d = 5e-6
    pat = period_pattern(duty, i_abc, t_d)
    got = (mean_legs(pat) - duty) * V_DC
    want = -np.sign(i_abc) * t_d / T_S * V_DC
    np.testing.assert_allclose(got, want, atol=1e-9)
    # and in αβ, the period's mean equals average_error
    va = sum(d * a for d, _, a, _ in pat) / T_S
    vb = sum(d * b for d, _, _, b in pat) / T_S
    ideal = clarke(*(V_DC * duty))
    err = dt_mod.average_error(tuple(i_abc), t_d, T_S, V_DC, 0.0)
    np.testing.assert_allclose((va - ideal[0], vb - ideal[1]), err, atol=1e-9)


def test_edges_move_by_the_rule_and_a_period_has_up_to_13_intervals():
    duty = np.array([0.7, 0.45, 0.2])
    t_d = 20e-6
    pat = period_pattern(duty, (3.0, -1.0, -2.0), t_d)
    assert len(pat) == 10  # 6 commanded + 3 delayed edges (a: rise; b, c: fall)
    ev_t = np.zeros(6)
    n = dt_mod.commanded_edges(duty, T_S, ev_t, np.zeros(6, np.int64), np.zeros(6, np.int64))
    assert n == 6
    edges = np.cumsum([d for d, *_ in pat])[:-1]
    t_on = 0.5 * (1 - duty) * T_S
    t_off = 0.5 * (1 + duty) * T_S
    want = sorted([*t_on, *t_off, t_on[0] + t_d, t_off[1] + t_d, t_off[2] + t_d])
    np.testing.assert_allclose(edges, want, atol=1e-15)
    # the sign pattern with the most edges (only signs enter, so the currents need not sum
    # to zero here): positive at every turn-on, negative at every turn-off, both edges of
    # every leg delayed: 12 edges, 13 intervals, each leg's pulse shifted by t_d
    pat = period_pattern(
        duty, lambda t: (3.0, 1.0, 2.0) if t < T_S / 2 else (-3.0, -1.0, -2.0), t_d
    )
    assert len(pat) == 13
    np.testing.assert_allclose(mean_legs(pat), duty, atol=1e-12)
    assert dt_mod.actual_edge(1e-4, dt_mod.RISE, 1.0, t_d) == pytest.approx(1e-4 + t_d)
    assert dt_mod.actual_edge(1e-4, dt_mod.RISE, -1.0, t_d) == 1e-4
    assert dt_mod.actual_edge(1e-4, dt_mod.FALL, 1.0, t_d) == 1e-4
    assert dt_mod.actual_edge(1e-4, dt_mod.FALL, -1.0, t_d) == pytest.approx(1e-4 + t_d)
    assert dt_mod.actual_edge(1e-4, dt_mod.FALL, 0.0, t_d) == pytest.approx(1e-4 + t_d / 2)


def test_without_dead_time_the_pattern_is_the_seven_svm_intervals():
    v_al, v_be = 150.0, -80.0
    duty = np.zeros(3)
    leg_duties(v_al, v_be, V_DC, duty)
    pat = [p for p in period_pattern(duty, (1.0, -0.5, -0.5), 0.0) if p[0] > 0]
    dt, v_ab = np.zeros(7), np.zeros((7, 2))
    switching_intervals(v_al, v_be, V_DC, T_S, dt, v_ab)
    np.testing.assert_allclose([p[0] for p in pat], dt, atol=1e-15)
    np.testing.assert_allclose([(p[2], p[3]) for p in pat], v_ab, atol=1e-12)


def test_short_pulse_vanishes_and_a_late_fall_is_cut_at_the_period_end():
    t_d = 20e-6
    # leg a: pulse of 10 µs < t_d with i_a > 0: never turns on
    pat = period_pattern([0.01, 0.5, 0.5], (2.0, -1.0, -1.0), t_d)
    assert mean_legs(pat)[0] == 0.0
    # leg a: duty 0.99 with i_a < 0: the fall at 0.995 T_s + t_d is cut at T_s
    pat = period_pattern([0.99, 0.5, 0.5], (-2.0, 1.0, 1.0), t_d)
    assert mean_legs(pat)[0] == pytest.approx(1.0 - 0.005)
    # duties 0 and 1 do not switch
    pat = period_pattern([1.0, 0.0, 0.5], (2.0, -1.0, -1.0), t_d)
    np.testing.assert_allclose(mean_legs(pat)[:2], [1.0, 0.0])


def test_device_threshold_drop_opposes_each_current():
    s = np.array([1.0, 0.0, 1.0])
    i_abc = (2.0, -3.0, 1.0)
    va, vb = dt_mod.leg_voltage(s, i_abc, V_DC, 1.2)
    want = clarke(V_DC - 1.2, 1.2, V_DC - 1.2)
    np.testing.assert_allclose((va, vb), want, rtol=1e-14)
    err = dt_mod.average_error(i_abc, 0.0, T_S, V_DC, 1.2)
    np.testing.assert_allclose(err, clarke(-1.2, 1.2, -1.2), rtol=1e-14)
    assert math.isfinite(err[0])
