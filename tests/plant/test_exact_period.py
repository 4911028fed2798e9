"""The switched period in one call (:func:`pmsmlab.plant.exact_period.exact_period`): the same
numbers as the seven intervals through ``integrate_interval`` one by one, the rotation
carried across the intervals and the phase-current rows taken from it.
"""

import numba as nb
import numpy as np
import pytest

from pmsmlab.engine.scenario import tracking
from pmsmlab.packed import pack
from pmsmlab.params import InverterParams, MotorParams, SimulationParams
from pmsmlab.plant import records
from pmsmlab.plant.exact_period import exact_period
from pmsmlab.plant.kernel import integrate_interval
from pmsmlab.plant.load import LoadTorque
from pmsmlab.plant.state import initial_state
from pmsmlab.plant.svm import svm_period
from pmsmlab.plant.transforms import inverse_clarke, inverse_park

INV = InverterParams()
FIELDS = ("i_d", "i_q", "w_m", "theta_e", "E_in", "E_R", "E_B", "E_L")


@nb.njit
def _loop(x, p, steps, n, fine, per_period):
    p = p[0]
    T_s, V_dc = p.inverter.T_s, p.inverter.V_dc
    for k in range(n):
        s = x[0]
        theta = s["theta_e"] + 0.5 * p.motor.n_p * s["w_m"] * T_s
        v_al, v_be = inverse_park(0.0, 100.0, theta)
        _, edges, v_a, v_b = svm_period(v_al, v_be, V_dc, T_s)
        t0 = k * T_s
        if per_period:
            exact_period(x, t0, edges, v_a, v_b, p, steps, fine, k)
            continue
        t = t0
        for i in range(7):
            dt = edges[i + 1] - edges[i]
            i_al, i_be = inverse_park(s["i_d"], s["i_q"], s["theta_e"])
            i_a, i_b, i_c = inverse_clarke(i_al, i_be)
            r = 7 * k + i
            fine[r, 0], fine[r, 1], fine[r, 2], fine[r, 3] = t, i_a, i_b, i_c
            if dt > 0.0:
                integrate_interval(x, t, dt, v_a[i], v_b[i], p, steps)
            t += dt


def _run(load, n, per_period):
    """``n`` periods under (0, 100) V dq at the modulator angle; state and phase rows."""
    sim = SimulationParams(modulation="switched", integrator="exact")
    rec, steps = load.packed()
    p = pack(records.plant_record(MotorParams(), INV, sim, rec))
    x = initial_state()
    fine = np.empty((7 * n, 4))
    _loop(x, p, steps, n, fine, per_period)
    return x[0], fine


@pytest.mark.slow
@pytest.mark.parametrize(
    "load",
    [
        tracking().load,
        # steps inside a period's intervals (0.01234 s, 0.0306 s), a sinusoid and b_1, b_2
        LoadTorque(
            T_0=2.0, steps=((0.01234, 20.0), (0.0306, 8.0)), A=3.0, f=37.0, b_1=0.3, b_2=0.02
        ),
        # 300 N m against the motor: |f| ~ 250 N m splits the longer intervals in two steps
        # (the speed-change phase bound), through the period's several-step branch
        LoadTorque(T_0=300.0),
    ],
    ids=["tracking", "steps-inside", "two-steps"],
)
def test_period_call_equals_the_interval_calls(load):
    """50 ms: the state (currents, speed, angle, energies) to ~1e-13 relative and the
    phase-current rows to ~1e-13 A, the times bit for bit. The carried rotation (a product
    of the steps' rotations, renewed at each period) and the rows from it differ from the
    per-interval trigonometry by rounding only."""
    a, fa = _run(load, 50, True)
    b, fb = _run(load, 50, False)
    for f in FIELDS:
        assert a[f] == pytest.approx(b[f], rel=1e-12, abs=1e-12), f
    np.testing.assert_allclose(fa[:, 0], fb[:, 0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(fa[:, 1:], fb[:, 1:], rtol=0, atol=1e-12)
    assert np.ptp(fb[:, 1]) > 1.0  # the rows carry a real current


def test_a_step_inside_an_interval_is_split_at_its_time():
    """A step at a time inside an interval changes the end state: the period call sees it
    (against the same run with the step moved to the period's end)."""
    inside = LoadTorque(T_0=0.0, steps=((0.0104, 20.0),))
    after = LoadTorque(T_0=0.0, steps=((0.011, 20.0),))
    a, _ = _run(inside, 11, True)
    b, _ = _run(after, 11, True)
    c, _ = _run(inside, 11, False)
    assert a["w_m"] < b["w_m"] - 1e-4  # 0.6 ms of 20 N m: about 0.08 rad/s slower
    assert a["w_m"] == pytest.approx(c["w_m"], rel=1e-12)
