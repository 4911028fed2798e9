"""The small-signal bandwidth and its resonance peak against a tighter solution (a dense
evaluation of the same closed loop), the bench check's crossing on synthetic departures, and
the text that names a resonance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pmsmlab.analysis import switching as sw
from pmsmlab.analysis.bandwidth import (
    Bandwidth,
    bandwidth_text,
    check_frequencies,
    gains_db,
    measured_crossing,
    speed_bandwidth,
)
from pmsmlab.analysis.linear import linear_closed_loop
from pmsmlab.control.registry import make_controller
from pmsmlab.params import InverterParams, MotorParams


def _loop(name: str, tuning: str, f_sw: float):
    m, inv = MotorParams(), InverterParams(f_sw=f_sw)
    ctrl = make_controller(name, m, inv, **sw.design_options(name, tuning, f_sw))
    return linear_closed_loop(ctrl, m, inv, 5.0, 20.0)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, tuning, f_sw", [("pi-1", "held", 1000.0), ("mpc-1", "held", 4000.0)]
)
def test_bandwidth_and_peak_match_a_dense_evaluation(name, tuning, f_sw):
    cl = _loop(name, tuning, f_sw)
    bw = speed_bandwidth(cl, f_sw / 2)
    f = np.geomspace(0.05, 0.999 * f_sw / 2, 200_000)
    g = gains_db(cl, f)
    k = int(np.argmax(g))
    assert bw.peak_db == pytest.approx(g[k], abs=2e-3)
    assert bw.peak_hz == pytest.approx(f[k], rel=2e-3)
    i = int(np.nonzero(g <= -3.0)[0][0])
    assert f[i - 1] <= bw.f_3db_hz <= f[i]
    # the batched gains are the closed loop's own speed_per_reference
    for fi in (1.0, bw.f_3db_hz, 0.4 * f_sw):
        assert gains_db(cl, np.array([fi]))[0] == pytest.approx(
            20 * math.log10(abs(cl.speed_per_reference(fi))), abs=1e-9
        )


def test_bench_crossing_is_the_linear_one_without_departure_and_moves_with_it():
    cl = _loop("pi-1", "held", 1000.0)
    bw = speed_bandwidth(cl, 500.0)
    f = check_frequencies(bw, 500.0)
    assert f[0] < bw.f_3db_hz < f[-1]
    assert measured_crossing(cl, f, [0.0] * len(f)) == pytest.approx(bw.f_3db_hz, rel=1e-9)
    # a uniform 1 dB loss moves the -3 dB point to the linear -2 dB point
    lower = measured_crossing(cl, f, [-1.0] * len(f))
    assert gains_db(cl, np.array([lower]))[0] == pytest.approx(-2.0, abs=1e-9)
    assert math.isnan(measured_crossing(cl, f, [-10.0] * len(f)))  # below at the start


def test_text_names_a_resonance_above_3_db_only():
    assert bandwidth_text(39.64, 1.2, 10.0) == "39.6 Hz"
    assert bandwidth_text(122.55, 11.77, 85.6) == "122.5 Hz (peak +11.8 dB at 85.6 Hz)"
    assert bandwidth_text(math.nan, 0.0, 1.0) == "none"
    assert Bandwidth(122.5, 11.8, 85.6).resonant and not Bandwidth(40.0, 2.9, 9.0).resonant
