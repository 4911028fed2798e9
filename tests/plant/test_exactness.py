"""The engine against exact or tighter solutions (issue: exactness)."""

import math

import numpy as np
import pytest
from reference import reference_run

from pmsmlab.control.open_loop import OpenLoop
from pmsmlab.engine.scenario import Scenario, tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.params import InverterParams, MotorParams, SimulationParams
from pmsmlab.plant.svm import switching_intervals

MOTOR, INV = MotorParams(), InverterParams()
V_DQ = (0.0, 100.0)


@pytest.fixture(scope="module", params=["rk4", "exact"])
def tracking_runs(request):
    """The open-loop tracking run, switched and average, with each interval integrator."""
    sc = tracking()
    integrator = request.param
    sw = simulate(
        OpenLoop(*V_DQ), sc, sim=SimulationParams(modulation="switched", integrator=integrator)
    )
    av = simulate(
        OpenLoop(*V_DQ), sc, sim=SimulationParams(modulation="average", integrator=integrator)
    )
    return sc, sw, av


@pytest.fixture(scope="module")
def tracking_reference():
    """solve_ivp on the open-loop tracking run (computed once for both integrators)."""
    sc = tracking()
    n = round(sc.t_end / INV.T_s)
    return reference_run(MOTOR, INV, V_DQ, lambda t, w: float(sc.load(t, w)), n)


@pytest.mark.slow
def test_switched_run_matches_tight_reference(tracking_runs, tracking_reference):
    """3 s of the tracking load profile, open-loop voltage, switched: solve_ivp (DOP853,
    rtol 1e-10, one call per switching interval) on the αβ-frame model."""
    sc, sw, _ = tracking_runs
    ref = tracking_reference
    assert ref.shape[0] == sw.t.size
    for j, name in enumerate(("i_d", "i_q", "w_m")):
        got = getattr(sw, name)
        err = np.max(np.abs(got - ref[:, j])) / np.ptp(ref[:, j])
        assert err < 1e-6, (name, err)


@pytest.mark.slow
def test_power_balance_closes(tracking_runs):
    """1.5(v_d i_d + v_q i_q) = 1.5R|i|² + d/dt(0.75 L_e|i|²) + B ω² + T_L ω + d/dt(½Jω²)."""
    _, sw, _ = tracking_runs
    x = sw.snapshot.x[0]
    E_in, E_R, E_B, E_L = (x[name] for name in ("E_in", "E_R", "E_B", "E_L"))
    E_mag = 0.75 * MOTOR.L_e * (x["i_d"] ** 2 + x["i_q"] ** 2)
    E_kin = 0.5 * MOTOR.J * x["w_m"] ** 2
    residual = E_in - (E_R + E_mag + E_B + E_L + E_kin)
    assert E_in > 100.0
    assert abs(residual) < 1e-6 * E_in


@pytest.mark.parametrize("integrator", ["rk4", "exact"])
@pytest.mark.parametrize("modulation", ["average", "switched"])
def test_locked_rotor_step_is_the_rl_response(modulation, integrator):
    """ω_m held at 0: each phase is an RL circuit; with the period-constant (average) or
    piecewise-constant (switched) voltage the response is known in closed form."""
    v_d = 120.0
    n = 20
    sc = Scenario(name="locked", t_end=n * INV.T_s)
    sim = SimulationParams(modulation=modulation, lock_rotor=True, integrator=integrator)
    res = simulate(OpenLoop(v_d, 0.0), sc, sim=sim)
    tau = MOTOR.L_e / MOTOR.R
    if modulation == "average":
        k = np.arange(n)
        expected = v_d / MOTOR.R * (1 - np.exp(-k * INV.T_s / tau))
        np.testing.assert_allclose(res.i_d, expected, rtol=0, atol=1e-9 * expected.max())
        np.testing.assert_allclose(res.i_q, 0.0, atol=1e-9)
        return
    # switched: exact exponential per interval, in αβ (θ_e = 0, so the d axis is -β)
    dt, v_ab = np.zeros(7), np.zeros((7, 2))
    switching_intervals(0.0, -v_d, INV.V_dc, INV.T_s, dt, v_ab)
    i = np.zeros(2)
    expected = []
    for _ in range(n):
        expected.append(-i[1])
        for d, v in zip(dt, v_ab, strict=True):
            a = math.exp(-d / tau)
            i = a * i + (1 - a) * v / MOTOR.R
    np.testing.assert_allclose(res.i_d, expected, atol=1e-9 * v_d / MOTOR.R)


@pytest.mark.slow
def test_average_and_switched_agree_within_ripple(tracking_runs):
    """Sampled at the zero-vector centre, the switched currents stay within the ripple of
    the average model's."""
    _, sw, av = tracking_runs
    ia_fine = sw.i_abc[:, 0].reshape(-1, 7)
    t_fine = sw.t_fine.reshape(-1, 7)
    # ripple: deviation of the intra-period phase current from the line between samples
    ia_next = np.append(ia_fine[1:, 0], ia_fine[-1, 0])
    frac = (t_fine - t_fine[:, :1]) / INV.T_s
    line = ia_fine[:, :1] + frac * (ia_next - ia_fine[:, 0])[:, None]
    ripple = np.max(np.abs(ia_fine - line)[:-1])
    assert 0.05 < ripple < 5.0
    assert np.max(np.abs(sw.i_q - av.i_q)) < ripple
    assert np.max(np.abs(sw.i_d - av.i_d)) < ripple
    assert np.max(np.abs(sw.w_m - av.w_m)) < 1e-2 * np.ptp(av.w_m)


def test_delay_applies_the_voltage_one_period_later():
    sc = Scenario(name="s", t_end=5e-3)
    now = simulate(OpenLoop(*V_DQ), sc)
    late = simulate(OpenLoop(*V_DQ), sc, inverter=InverterParams(delay=True))
    assert now.i_q[1] > 1.0
    assert late.i_q[1] == 0.0 and late.i_q[2] > 1.0
