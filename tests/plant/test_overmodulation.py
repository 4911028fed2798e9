"""Overmodulation: a command beyond the SVM hexagon is projected onto it with its angle kept
(the least phase error), flagged, and the fundamental the plant receives is the projection,
in the switched and the average model alike."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pmsmlab.engine.scenario import tracking
from pmsmlab.packed import pack
from pmsmlab.params import InverterParams, MotorParams, SimulationParams
from pmsmlab.plant import records
from pmsmlab.plant.kernel import OVERMODULATION, period_step
from pmsmlab.plant.state import initial_state
from pmsmlab.plant.svm import limit_to_hexagon, svm_period

V_DC = 540.0


def hexagon_radius(theta: float) -> float:
    """Distance from the centre to the hexagon's edge in the direction ``theta``: the
    inscribed circle ``V_dc/√3`` at the edges' middles (30° + k 60°), ``2 V_dc/3`` at the
    vertices."""
    x = (theta % (math.pi / 3)) - math.pi / 6
    return V_DC / math.sqrt(3) / math.cos(x)


def _commands(n=400, seed=3):
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.2, 2.0, n) * V_DC / math.sqrt(3)
    th = rng.uniform(-math.pi, math.pi, n)
    return r * np.cos(th), r * np.sin(th)


def test_projection_keeps_the_angle_and_lands_on_the_hexagon():
    for a, b in zip(*_commands(), strict=True):
        pa, pb, limited = limit_to_hexagon(a, b, V_DC)
        theta = math.atan2(b, a)
        edge = hexagon_radius(theta)
        assert (
            limited == (math.hypot(a, b) > edge * (1 + 1e-12))
            or abs(math.hypot(a, b) - edge) < 1e-9 * edge
        )
        if limited:
            assert math.atan2(pb, pa) == pytest.approx(theta, abs=1e-14)
            assert math.hypot(pa, pb) == pytest.approx(edge, rel=1e-13)
        else:
            assert (pa, pb) == (a, b)


def test_the_switched_period_averages_to_the_projection():
    """The seven SVM intervals' mean αβ voltage is the projected command (to 1e-12 V_dc)."""
    T_s = 1e-3
    for a, b in zip(*_commands(), strict=True):
        pa, pb, limited = limit_to_hexagon(a, b, V_DC)
        lim, edges, v_a, v_b = svm_period(a, b, V_DC, T_s)
        dt = np.diff(edges)
        assert lim == limited
        assert np.dot(dt, v_a) / T_s == pytest.approx(pa, abs=1e-12 * V_DC)
        assert np.dot(dt, v_b) / T_s == pytest.approx(pb, abs=1e-12 * V_DC)


@pytest.mark.parametrize("modulation", ["average", "switched"])
def test_the_plant_receives_the_projection(modulation):
    """One period from a running state with a dq command far outside the hexagon integrates
    the same plant as the projected command (bit for bit in the average model, to 1e-12 of
    the state in the switched one), and the period is flagged."""
    sim = SimulationParams(modulation=modulation)
    load, steps = tracking().load.packed()
    p = pack(records.plant_record(MotorParams(), InverterParams(), sim, load))
    n_int = 7 if modulation == "switched" else 1
    runs = []
    for v_d, v_q in ((300.0, 700.0), (None, None)):
        x = initial_state(i_d=1.0, i_q=5.0, w_m=10.0, theta_e=0.7)
        if v_d is None:  # the projection of the same command, at the modulator's angle
            s = x[0]
            theta = s["theta_e"] + 0.5 * 24 * s["w_m"] * 1e-3
            a = 300.0 * math.sin(theta) + 700.0 * math.cos(theta)
            b = -300.0 * math.cos(theta) + 700.0 * math.sin(theta)
            pa, pb, _ = limit_to_hexagon(a, b, V_DC)
            v_d = pa * math.sin(theta) - pb * math.cos(theta)
            v_q = pa * math.cos(theta) + pb * math.sin(theta)
        fine, log = np.empty((n_int, 4)), np.empty(1, x.dtype)
        status = period_step(0, v_d, v_q, x, p, steps, fine, log, 0)[3]
        runs.append((x[0].copy(), status))
    (a, s_a), (b, _) = runs
    assert s_a & OVERMODULATION
    for name in ("i_d", "i_q", "w_m", "theta_e", "E_in"):
        assert a[name] == pytest.approx(b[name], rel=1e-12, abs=1e-12)
