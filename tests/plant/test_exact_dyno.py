"""The exact integrator on the dynamometer (:mod:`pmsmlab.plant.exact_dyno`): one interval
against ``solve_ivp`` of the dq equations with the profile's speed (currents, angle and the
energy integrals), whole runs against RK4 at a 5 µs step, and the record's choice."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.engine.simulate import simulate
from pmsmlab.packed import pack
from pmsmlab.params import InverterParams, MotorParams, SalientMotorParams, SimulationParams
from pmsmlab.plant import records
from pmsmlab.plant.dynamometer import Dynamometer
from pmsmlab.plant.kernel import integrate_interval
from pmsmlab.plant.load import LoadTorque
from pmsmlab.plant.state import initial_state
from pmsmlab.plant.transforms import park

IPM = SalientMotorParams(L_d=30e-3, L_q=50e-3)
FIELDS = ("i_d", "i_q", "theta_e", "E_in", "E_R", "E_B", "E_L")


def _record(motor, dyno, integrator="exact"):
    load, steps = LoadTorque().packed()
    sim = SimulationParams(integrator=integrator)
    r = records.plant_record(motor, InverterParams(), sim, load, dyno=dyno.record())
    return pack(r)[0], dyno.table(steps), r.solver


def _rhs(m, v_ab, dyno):
    """The dq equations with ``ω_m`` the profile, the angle, and the energy integrals'
    integrands (input, copper, friction, what the dynamometer absorbs)."""

    def rhs(t, y):
        i_d, i_q, th = y[:3]
        w = float(dyno.speed(t))
        acc = float(dyno.acceleration(t))
        v_d, v_q = park(v_ab[0], v_ab[1], th)
        w_r = m.n_p * w
        T_e = 1.5 * m.n_p * (m.lambda_m * i_q + (m.L_d - m.L_q) * i_d * i_q)
        return [
            (v_d - m.R * i_d + w_r * m.L_q * i_q) / m.L_d,
            (v_q - m.R * i_q - w_r * m.L_d * i_d - w_r * m.lambda_m) / m.L_q,
            w_r,
            1.5 * (v_d * i_d + v_q * i_q),
            1.5 * m.R * (i_d * i_d + i_q * i_q),
            m.B_m * w * w,
            (T_e - m.B_m * w - m.J * acc) * w,
        ]

    return rhs


@pytest.mark.parametrize("motor", [IPM, MotorParams()], ids=["ipm", "spm"])
@pytest.mark.parametrize("span", [1e-4, 4e-4, 1e-3], ids=["0.1ms", "0.4ms", "1ms"])
def test_interval_matches_a_tight_integration(motor, span):
    """A ramp of 400 rad/s² with a 3 rad/s sine at 60 Hz from 25 rad/s, one interval of
    constant αβ voltage: the currents, the angle and the energy integrals against
    solve_ivp (DOP853, rtol 1e-13) to 5e-9 of each one's scale (10 A, 1 rad, the interval's
    input energy), and the speed at the end is the profile's."""
    dyno = Dynamometer(times=(0.0,), values=(25.0,), slopes=(400.0,), sine=(3.0, 60.0, 0.4))
    p, steps, solver = _record(motor, dyno)
    assert solver.exact_dq and not solver.exact
    t0, v_ab = 0.02, (260.0, -180.0)
    x0 = {"i_d": -3.0, "i_q": 6.0, "theta_e": 0.3}
    x = initial_state(w_m=float(dyno.speed(t0)), **x0)
    integrate_interval(x, t0, span, v_ab[0], v_ab[1], p, steps)
    got = x[0]
    y0 = [x0["i_d"], x0["i_q"], x0["theta_e"], 0.0, 0.0, 0.0, 0.0]
    sol = solve_ivp(
        _rhs(motor, v_ab, dyno), (t0, t0 + span), y0, method="DOP853", rtol=1e-13, atol=1e-15
    )
    want = sol.y[:, -1]
    E = abs(want[3])
    assert E > 0.01 and abs(want[6]) > 1e-3 * E
    scale = (10.0, 10.0, 1.0, E, E, E, E)
    for j, f in enumerate(FIELDS):
        assert got[f] == pytest.approx(want[j], abs=5e-9 * scale[j]), f
    assert got["w_m"] == pytest.approx(float(dyno.speed(t0 + span)), rel=1e-15)
    assert got["w_L"] == got["w_m"]


def test_constant_speed_interval_is_the_frozen_speed_solution():
    """At a constant profile speed the speed change is zero, so the closed form (D2) is the
    whole solution: the interval against solve_ivp to 1e-11 A over a 3 ms interval."""
    dyno = Dynamometer.constant(40.0)
    p, steps, _ = _record(IPM, dyno)
    v_ab = (150.0, 90.0)
    x = initial_state(i_d=1.0, i_q=-2.0, w_m=40.0, theta_e=-0.5)
    integrate_interval(x, 0.0, 3e-3, v_ab[0], v_ab[1], p, steps)
    sol = solve_ivp(
        _rhs(IPM, v_ab, dyno), (0.0, 3e-3), [1.0, -2.0, -0.5, 0, 0, 0, 0], method="DOP853",
        rtol=1e-13, atol=1e-15,
    )  # fmt: skip
    assert x[0]["i_d"] == pytest.approx(sol.y[0, -1], abs=1e-11)
    assert x[0]["i_q"] == pytest.approx(sol.y[1, -1], abs=1e-11)
    assert x[0]["theta_e"] == pytest.approx(sol.y[2, -1], abs=1e-12)


PARTS = {
    "steps": [(0.0, 5.0), (0.1005, 12.0)],  # a jump between two samples
    "ramps": [(0.15, 0.25, 0.0, -8.0)],
    "sine": (1.5, 7.0, 0.4),
    "table": ((0.05, 0.3), (0.0, 6.0)),
}


@pytest.mark.parametrize("motor", [IPM, MotorParams()], ids=["ipm", "spm"])
def test_runs_match_rk4_at_a_small_step(motor):
    """PI-1 switched on a profile with a jump, a ramp, a sine and a table (0.3 s): the exact
    integrator against RK4 at ``h_max`` = 5 µs, the currents and the energy integrals to
    1e-8 of their range, the speed identical (both the profile)."""
    dyno = Dynamometer.from_parts(**PARTS)
    sc = Scenario(name="dyno", t_end=0.3, speed_ref=SpeedReference(w_0=30.0), dynamometer=dyno)
    runs = {
        i: simulate(
            make_controller("pi-1", motor=motor),
            sc,
            motor=motor,
            sim=SimulationParams(integrator=i, **({"h_max": 5e-6} if i == "rk4" else {})),
        )
        for i in ("exact", "rk4")
    }
    a, b = runs["exact"], runs["rk4"]
    for f in ("i_d", "i_q"):
        ya, yb = getattr(a, f), getattr(b, f)
        assert np.ptp(yb) > 1.0
        assert np.abs(ya - yb).max() <= 1e-8 * np.ptp(yb), f
    for j in range(4):
        ea, eb = a.energy[:, j], b.energy[:, j]
        assert np.abs(ea - eb).max() <= 1e-8 * max(np.ptp(eb), 1e-3), j
    np.testing.assert_allclose(a.w_m, b.w_m, rtol=0, atol=1e-12 * np.ptp(b.w_m))
    assert not np.array_equal(a.i_q, b.i_q)  # two integrators, not one path twice


def test_dyno_takes_the_rotor_frame_closed_form_and_rk4_stays_rk4():
    dyno = Dynamometer.constant(10.0)
    for integrator, want in (("exact", (False, True)), ("rk4", (False, False))):
        solver = _record(MotorParams(), dyno, integrator)[2]
        assert (solver.exact, solver.exact_dq) == want, integrator
    assert math.isfinite(solver.h_max)


@pytest.mark.parametrize("x", [1e-8, -1e-3, 0.1, 0.3, -0.5, 0.7, 2.0])
def test_one_minus_cos_and_sin_minus_x_have_no_cancellation(x):
    """``(1 − cos x, sin x − x)`` of the step's sine offsets (series to ``|x| = 0.5``, the
    library beyond) against their Taylor sums in exact rational arithmetic, to 1e-15
    relative (the library branch to its own rounding, 1e-13 at 0.7)."""
    from fractions import Fraction
    from math import factorial

    from pmsmlab.plant.exact_dyno import one_minus_cos_sin

    q = Fraction(x)
    c_ref = -sum((-1) ** k * q ** (2 * k) / factorial(2 * k) for k in range(1, 30))
    s_ref = sum((-1) ** k * q ** (2 * k + 1) / factorial(2 * k + 1) for k in range(1, 30))
    c, s = one_minus_cos_sin(x)
    rel = 1e-15 if abs(x) <= 0.5 else 1e-13
    assert c == pytest.approx(float(c_ref), rel=rel)
    assert s == pytest.approx(float(s_ref), rel=rel)
