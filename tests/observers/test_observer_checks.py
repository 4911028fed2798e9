"""The observers against their linearized error dynamics, on real sampled currents of the
plant kernel (constant-speed shaft, average inverter, exact parameters unless said):
decay of a small angle error, the sampled model's steady-state error (exactness), a
resistance error at low speed, injection at standstill. docs/model.md, "Observers"."""

from __future__ import annotations

import math

import numpy as np
import pytest
from observer_plant import IPMSM, IPMSM_W_NOM, KernelPlant, run_steady, wrap

from pmsmlab.observers import injection, mechanical, ortega, reduced_order
from pmsmlab.observers.linear import resistance_forcing, sampled_steady_state
from pmsmlab.params import InverterParams, MotorParams, SalientMotorParams
from pmsmlab.plant.transforms import inverse_park

IPM = SalientMotorParams(**IPMSM)
INV = InverterParams()  # 1 kHz
FLUX = {"ortega": ortega, "reduced_order": reduced_order}
#: Three operating points of the decay check: p.u. speed (of 1500 r/min), i_d, i_q (A).
POINTS = [(0.2, -2.0, 5.0), (0.5, -2.0, 5.0), (1.0, -2.0, 5.0)]


@pytest.mark.parametrize("name", sorted(FLUX))
@pytest.mark.parametrize(("pu", "i_d", "i_q"), POINTS)
def test_decay_of_a_small_angle_error_matches_the_linearization(name, pu, i_d, i_q):
    """A 1° initial angle error decays as ``C A^k x_1`` predicts from the error state after
    the first sample (the difference to an unperturbed run removes the steady offset):
    within 10 % of its peak over the whole transient, angle and speed."""
    mod = FLUX[name]
    c = mod.coefficients(IPM, INV)
    w_m = pu * IPMSM_W_NOM
    ref, x_ref, _ = run_steady(mod, c, IPM, w_m, i_d, i_q, 600)
    per, x_per, _ = run_steady(mod, c, IPM, w_m, i_d, i_q, 600, delta0=math.radians(1.0))
    sim = per - ref
    lin = mod.error_dynamics(IPM, INV, None, w_m, i_d, i_q).response(x_per - x_ref, len(sim))
    for j in range(2):
        assert np.abs(sim[:, j] - lin[:, j]).max() < 0.10 * np.abs(lin[:, j]).max()
    assert np.abs(sim[-50:, 0]).max() < 1e-3 * np.abs(sim[:, 0]).max()  # it did decay


@pytest.mark.parametrize("name", sorted(FLUX))
@pytest.mark.parametrize(
    ("pu", "i_d", "i_q"), [(0.2, -2.0, 5.0), (0.5, -2.0, 5.0), (1.0, -2.0, 5.0), (2.0, -8.0, 2.0)]
)
def test_sampled_steady_state_error_is_the_predicted_one(name, pu, i_d, i_q):
    """Exact parameters, no noise, average inverter: the steady angle error is the
    trapezoid's (the only error of the sampled model) through the error dynamics,
    ``δ = G_δ f``, within 3 %; below the bound ``‖G_δ‖ |f|``, and a small fraction of
    ``ω_r T_s``. The speed is exact."""
    mod = FLUX[name]
    c = mod.coefficients(IPM, INV)
    w_m = pu * IPMSM_W_NOM
    err, _, _ = run_steady(mod, c, IPM, w_m, i_d, i_q, 700)
    delta = err[-1, 0]
    assert np.ptp(err[-50:, 0]) < 1e-9  # steady
    f = sampled_steady_state(IPM, IPM.n_p * w_m, i_d, i_q, INV.T_s).forcing
    G = mod.error_dynamics(IPM, INV, None, w_m, i_d, i_q).gain()
    assert delta == pytest.approx(G[0] @ f, rel=0.03)
    assert abs(delta) <= np.linalg.norm(G[0]) * np.linalg.norm(f)
    assert abs(delta) < 0.02 * IPM.n_p * w_m * INV.T_s
    assert abs(err[-1, 1]) < 1e-6


def test_sampled_error_is_second_order_in_T_s():
    """Halving T_s divides the sampled observer's steady angle error by about four."""
    w_m = IPMSM_W_NOM
    d = []
    for f_sw in (1000.0, 2000.0):
        inv = InverterParams(f_sw=f_sw)
        c = reduced_order.coefficients(IPM, inv)
        err, _, _ = run_steady(reduced_order, c, IPM, w_m, -2.0, 5.0, int(0.7 * f_sw), T_s=inv.T_s)
        d.append(err[-1, 0])
    assert d[0] / d[1] == pytest.approx(4.0, rel=0.15)


@pytest.mark.parametrize("name", sorted(FLUX))
@pytest.mark.parametrize("k_R", [0.7, 1.3])
def test_resistance_error_at_low_speed_matches_the_linearization(name, k_R):
    """R ±30 % in the observer at 0.1 p.u. (i_q = 0.8 A, 2 N m): the steady angle error
    has the sign and, within 20 %, the size of ``G_δ (f_R + f)``; both observers
    amplify the classical ``atan(ΔR i_q / (ω_r ψ_f))`` (by ``g/ω_r``, ``2σ/ω_r``)."""
    mod = FLUX[name]
    w_m, i_d, i_q = 0.1 * IPMSM_W_NOM, 0.0, 0.8
    w_r = IPM.n_p * w_m
    settings = (
        ortega.OrtegaSettings()
        if mod is ortega
        else reduced_order.ReducedOrderSettings(
            sigma_0=reduced_order.ReducedOrderSettings().sigma(IPM)
        )
    )
    model = SalientMotorParams(**{**IPMSM, "R": k_R * IPMSM["R"]})
    c = mod.coefficients(model, INV, settings)
    err, _, _ = run_steady(mod, c, IPM, w_m, i_d, i_q, 3000)
    delta = err[-1, 0]
    f = sampled_steady_state(IPM, w_r, i_d, i_q, INV.T_s).forcing
    f = f + resistance_forcing((k_R - 1.0) * IPM.R, w_r, i_d, i_q, INV.T_s)
    pred = mod.error_dynamics(IPM, INV, settings, w_m, i_d, i_q).steady_state(f)[0]
    assert np.sign(delta) == np.sign(pred) == -np.sign(k_R - 1.0)
    assert delta == pytest.approx(pred, rel=0.20)
    classical = math.atan((k_R - 1.0) * IPM.R * i_q / (w_r * IPM.lambda_m))
    assert abs(delta) > 1.5 * abs(classical)


def _injection_at_rest(theta, delta0, i_q, n=400):
    c = injection.coefficients(IPM, INV)
    pl = KernelPlant(IPM, w_m=0.0, theta_e=theta, i_q=i_q)
    ia, ib = pl.current()
    s = injection.initial_state(c, theta + delta0, 0.0, ia, ib)
    u_dc = inverse_park(0.0, IPM.R * i_q, theta)  # holds i_q (true frame)
    u = (u_dc[0] + s[0]["u_inj_a"], u_dc[1] + s[0]["u_inj_b"])
    pl.apply(*u)
    err = []
    for _ in range(1, n):
        ia, ib = pl.current()
        th, _w = injection.step(c, s, ia, ib, *u)
        err.append(wrap(th - pl.theta_e))
        u = (u_dc[0] + s[0]["u_inj_a"], u_dc[1] + s[0]["u_inj_b"])
        pl.apply(*u)
    return np.array(err), s


@pytest.mark.parametrize("i_q", [0.0, 4.0])
@pytest.mark.parametrize("delta0", [-1.2, -0.6, 0.6, 1.2])
def test_injection_converges_at_zero_speed(delta0, i_q):
    """On the 2.2 kW IPMSM at standstill (with or without a 4 A, 10 N m q current) the
    injection estimate converges to the true angle from ``|δ_0| < π/2``."""
    err, s = _injection_at_rest(1.0, delta0, i_q)
    assert abs(err[-1]) < 1e-6
    assert abs(err[0]) > 0.5
    assert s[0]["weight"] == 1.0


def test_injection_cannot_see_the_polarity():
    """From ``|δ_0| > π/2`` it settles at ``δ = π``: the start-up's polarity step exists
    for that."""
    err, _ = _injection_at_rest(1.0, 2.0, 0.0)
    assert abs(abs(err[-1]) - math.pi) < 1e-6


def test_injection_is_the_reduced_order_observer_above_the_crossover():
    """Above ``w_r_hi`` the injection stops and its estimate is the reduced-order
    observer's, bit for bit."""
    w_m = 0.5 * IPMSM_W_NOM
    a, _, s = run_steady(injection, injection.coefficients(IPM, INV), IPM, w_m, -2.0, 5.0, 300)
    b, _, _ = run_steady(
        reduced_order, reduced_order.coefficients(IPM, INV), IPM, w_m, -2.0, 5.0, 300
    )
    assert np.array_equal(a, b)
    assert s[0]["weight"] == 0.0 and s[0]["u_inj_a"] == 0.0


def test_surface_motor_flux_observers_converge():
    """The paper's surface motor at its 10 rad/s: both flux observers' steady errors are
    the predicted ones (its 15.5 Ω and ω_r T_s = 0.24 make the sampled error near 1°)."""
    m = MotorParams()
    for mod in FLUX.values():
        c = mod.coefficients(m, INV)
        err, _, _ = run_steady(mod, c, m, 10.0, 0.0, 2.38, 1500)
        f = sampled_steady_state(m, m.n_p * 10.0, 0.0, 2.38, INV.T_s).forcing
        pred = mod.error_dynamics(m, INV, None, 10.0, 0.0, 2.38).steady_state(f)[0]
        assert err[-1, 0] == pytest.approx(pred, rel=0.1)
        assert abs(err[-1, 0]) < math.radians(1.0)


def test_mechanical_observer_decays_as_placed():
    """Constant speed and torque (``T_e = T_L``): from wrong speed and load, the errors follow
    the placed triple pole exactly; the load torque estimate converges to ``T_e``."""
    c = mechanical.coefficients(IPM, INV)
    dyn = mechanical.error_dynamics(IPM, INV)
    w_m, i_q = 50.0, 4.0
    pl = KernelPlant(IPM, w_m=w_m, theta_e=0.3, i_q=i_q)
    ss = sampled_steady_state(IPM, IPM.n_p * w_m, 0.0, i_q, INV.T_s)
    x0 = np.array([0.0, -5.0, -3.0])  # predicted errors at the first sample
    T_e = 1.5 * IPM.n_p * IPM.lambda_m * i_q
    s = mechanical.initial_state(c, pl.theta_e, w_m + x0[1], T_e + x0[2])
    err = []
    for _ in range(300):
        ia, ib = pl.current()
        th, w = mechanical.step(c, s, pl.theta_e, ia, ib)
        err.append((wrap(th - pl.theta_e), w - w_m))
        pl.apply_dq(ss.v_d, ss.v_q)
    sim = np.array(err)
    lin = dyn.response(x0, len(sim))
    assert np.abs(sim - lin).max() < 1e-6 * np.abs(lin).max()
    assert s[0]["T_L_est"] == pytest.approx(T_e, abs=1e-6)
