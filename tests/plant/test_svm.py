"""Symmetric SVM: volt-seconds, pattern, hexagon limit."""

import math

import numpy as np
import pytest

from pmsmlab.plant.svm import leg_duties, limit_to_hexagon, switching_intervals

V_DC, T_S = 540.0, 1e-3


def _intervals(v_al, v_be):
    dt, v_ab = np.zeros(7), np.zeros((7, 2))
    limited = switching_intervals(v_al, v_be, V_DC, T_S, dt, v_ab)
    return dt, v_ab, limited


def test_volt_seconds_to_machine_precision():
    rng = np.random.default_rng(0)
    for _ in range(2000):
        r = rng.uniform(0, V_DC / math.sqrt(3))
        ang = rng.uniform(-np.pi, np.pi)
        v = np.array([r * math.cos(ang), r * math.sin(ang)])
        dt, v_ab, limited = _intervals(*v)
        assert not limited
        assert np.all(dt >= 0) and dt.sum() == pytest.approx(T_S, abs=1e-18)
        np.testing.assert_allclose(dt @ v_ab, T_S * v, atol=1e-12 * V_DC * T_S)


def test_pattern_is_symmetric_and_starts_on_zero_vector():
    dt, v_ab, _ = _intervals(150.0, 80.0)
    np.testing.assert_allclose(dt, dt[::-1], atol=1e-18)
    for i in (0, 3, 6):  # 000, 111, 000
        np.testing.assert_allclose(v_ab[i], 0.0, atol=1e-12)
    # active vectors have the SVM magnitude 2/3 V_dc
    for i in (1, 2, 4, 5):
        assert math.hypot(*v_ab[i]) == pytest.approx(2 * V_DC / 3)


def test_overmodulation_keeps_angle_and_flags():
    ang = 0.4
    v = 1000.0 * np.array([math.cos(ang), math.sin(ang)])
    al, be, limited = limit_to_hexagon(*v, V_DC)
    assert limited
    assert math.atan2(be, al) == pytest.approx(ang)
    dt, v_ab, limited = _intervals(*v)
    assert limited
    np.testing.assert_allclose(dt @ v_ab / T_S, [al, be], atol=1e-9)
    # at angle 0 the hexagon reaches the active vector 2/3 V_dc
    al0, _, _ = limit_to_hexagon(1000.0, 0.0, V_DC)
    assert al0 == pytest.approx(2 * V_DC / 3)
    # inside the hexagon nothing changes
    assert limit_to_hexagon(100.0, 50.0, V_DC) == (100.0, 50.0, False)


def _argsort_reference(v_al, v_be):
    """The seven intervals built as before ``svm_period``: the duties' order by a stable
    argsort, each interval's leg states in an array (plain Python, no numba)."""
    duty = np.empty(3)
    limited = leg_duties(v_al, v_be, V_DC, duty)
    order = np.argsort(-duty, kind="stable")
    d_hi, d_mid, d_lo = duty[order[0]], duty[order[1]], duty[order[2]]
    edges = (
        0.0,
        0.5 * (1.0 - d_hi) * T_S,
        0.5 * (1.0 - d_mid) * T_S,
        0.5 * (1.0 - d_lo) * T_S,
        0.5 * (1.0 + d_lo) * T_S,
        0.5 * (1.0 + d_mid) * T_S,
        0.5 * (1.0 + d_hi) * T_S,
        T_S,
    )
    dt, v_ab = np.empty(7), np.empty((7, 2))
    for i, n_on in enumerate((0, 1, 2, 3, 2, 1, 0)):
        dt[i] = edges[i + 1] - edges[i]
        s = [0.0, 0.0, 0.0]
        for r in range(n_on):
            s[order[r]] = 1.0
        mean = (s[0] + s[1] + s[2]) / 3.0
        a, b, c = (V_DC * (s[j] - mean) for j in range(3))
        v_ab[i] = (2.0 * a - b - c) / 3.0, (b - c) / math.sqrt(3.0)
    return dt, v_ab, limited


def test_intervals_equal_the_argsort_construction_bit_for_bit():
    rng = np.random.default_rng(3)
    cmds = [(0.0, 0.0), (1e-9, 0.0), (2000.0, 0.0), (0.0, 2000.0), (-700.0, 1212.4355652982)]
    for ang in np.arange(12) * np.pi / 6:  # along the phase axes and between: equal duties
        cmds += [(r * math.cos(ang), r * math.sin(ang)) for r in (50.0, 311.0, 900.0)]
    cmds += [tuple(rng.uniform(-500.0, 500.0, 2)) for _ in range(2000)]
    for v_al, v_be in cmds:
        dt, v_ab, limited = _intervals(v_al, v_be)
        ref_dt, ref_v_ab, ref_limited = _argsort_reference(v_al, v_be)
        assert limited == ref_limited
        assert np.array_equal(dt, ref_dt), (v_al, v_be)
        assert np.array_equal(v_ab, ref_v_ab), (v_al, v_be)  # ties: the same leg order
