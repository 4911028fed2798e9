"""Tracking and sweep-trace metrics: the rebound past the reference after a load step and
the statistics of a trace's estimation window, on signals with known answers."""

import math

import numpy as np
import pytest

from pmsmlab.analysis.metrics import load_step_rebounds, trace_stats


def test_rebound_is_the_swing_past_the_reference_after_the_dip():
    t = np.arange(0, 3, 1e-3)
    w_ref = np.full_like(t, 10.0)
    w = w_ref.copy()
    w[(t > 0.9) & (t < 1.0)] += 0.3  # above the reference *before* the dip: ignored
    w[(t >= 1.0) & (t < 1.1)] -= 1.0  # dip
    w[(t >= 1.2) & (t < 1.3)] += 0.2  # rebound
    w[(t >= 2.0) & (t < 2.2)] -= 0.5  # creeps back, no rebound
    assert load_step_rebounds(t, w, w_ref, [1.0, 2.0]) == pytest.approx([0.2, 0.0])
    assert math.isnan(load_step_rebounds(t, w, w_ref, [5.0])[0])


def test_trace_stats_use_the_window_only():
    t = np.arange(0, 1, 1e-3)
    tr = {
        "time_s": t,
        "window_start_s": 0.5,
        "i_d_A": np.where(t < 0.5, 5.0, 0.1),
        "i_q_A": np.full_like(t, 2.0),
        "speed_rad_s": np.sin(2 * np.pi * 10 * t),
    }
    s = trace_stats(tr)
    assert s["rms_i_d_A"] == pytest.approx(0.1) and s["max_abs_i_d_A"] == pytest.approx(0.1)
    assert s["rms_i_q_A"] == pytest.approx(2.0) and s["speed_pp_rad_s"] == pytest.approx(2, 1e-3)
