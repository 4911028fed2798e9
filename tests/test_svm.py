"""Symmetric SVM: volt-seconds, pattern, hexagon limit."""

import math

import numpy as np
import pytest

from pmsmlab.plant.svm import limit_to_hexagon, switching_intervals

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
