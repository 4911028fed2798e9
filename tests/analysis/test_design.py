"""Continuous-time analysis of the PI design (python-control) against the transfer function
built by hand, with and without a loop delay, and the search for the paper's peak."""

import numpy as np
import pytest
from scipy import signal

from pmsmlab.analysis import design

J, B_M, K_E = 0.1566, 0.98e-3, 5.6


def test_ct_closed_loop_matches_the_transfer_function_built_by_hand():
    w_ci, w_cw, fac = 628.0, 62.8, 6000.0
    K_p = w_cw * J / (1.5 * K_E)
    K_i = K_p * fac * B_M / J
    # L = (K_p s + K_i) w_ci 1.5 k_e / (s (s + w_ci)(J s + B_m))
    num = np.polymul([K_p, K_i], [w_ci * 1.5 * K_E])
    den = np.polymul(np.polymul([1.0, 0.0], [1.0, w_ci]), [J, B_M])
    f = np.geomspace(0.1, 300, 400)
    _, h = signal.freqs(num, np.polyadd(den, num), worN=2 * np.pi * f)
    got = design.ct_closed_loop(f, J, B_M, K_E, w_ci, w_cw, fac)
    assert np.allclose(got, h, rtol=1e-9)
    peak_db, peak_hz = design.ct_peak(J, B_M, K_E, w_ci, w_cw, fac)
    assert peak_db == pytest.approx(np.max(20 * np.log10(np.abs(h))), abs=2e-3)
    assert peak_db == pytest.approx(2.71, abs=0.01) and 6 < peak_hz < 7.5


def test_peak_analysis_finds_what_would_give_the_papers_peak():
    a = design.peak_analysis(J, B_M, K_E)
    assert a["ct_peak_db"] == pytest.approx(2.71, abs=0.01)
    assert 20000 < a["zero_factor_for_target"] < 30000
    assert 0.005 < a["delay_for_target_s"] < 0.01
    assert design.ct_peak(J, B_M, K_E, 628, 62.8, a["zero_factor_for_target"])[0] == pytest.approx(
        7.88, abs=1e-3
    )
    assert design.ct_peak(J, B_M, K_E, 628, 62.8, 6000, a["delay_for_target_s"])[
        0
    ] == pytest.approx(7.88, abs=1e-3)
    assert a["zero_factor_peak_hz"] > a["ct_peak_hz"]


def test_ct_closed_loop_with_a_delay_matches_the_formula():
    w_ci, w_cw, fac, tau = 628.0, 62.8, 6000.0, 0.004
    K_p = w_cw * J / (1.5 * K_E)
    K_i = K_p * fac * B_M / J
    f = np.geomspace(0.1, 300, 50)
    s = 2j * np.pi * f
    loop = (K_p + K_i / s) * w_ci / (s + w_ci) * 1.5 * K_E / (s * J + B_M) * np.exp(-s * tau)
    got = design.ct_closed_loop(f, J, B_M, K_E, w_ci, w_cw, fac, delay_s=tau)
    assert np.allclose(got, loop / (1 + loop), rtol=1e-12)
    # the delay-free closure by control.feedback is L/(1 + L) exactly
    T = design.closed_loop(J, B_M, K_E, w_ci, w_cw, fac)
    L = design.speed_loop(J, B_M, K_E, w_ci, w_cw, fac)
    assert np.allclose(np.asarray(T(s)), np.asarray(L(s)) / (1 + np.asarray(L(s))), rtol=1e-12)
