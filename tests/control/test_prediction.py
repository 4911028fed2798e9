"""Exact (ZOH, rotating-voltage) prediction model and the MPC option that uses it: checked
against scipy's expm and a tight ODE integration; the Euler default unchanged; with one
period of delay the exact-prediction compensated MPC is stable and offset-free where the
Euler one is not."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from pmsmlab.analysis.linear import linear_closed_loop
from pmsmlab.control.mpc import MPC
from pmsmlab.control.mpc_model import discrete_model
from pmsmlab.control.prediction import continuous_matrix, exact_model_dq, expm_taylor
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.params import InverterParams, MotorParams

MOTOR = MotorParams()
T_S = 1e-3
DELAY = InverterParams(delay=True)
ARGS = (MOTOR.R, MOTOR.L_e, MOTOR.J, MOTOR.B_m, MOTOR.k_e)
#: The generator's parameters: the surface motor as L_d = L_q = L_e.
CM_ARGS = (MOTOR.R, MOTOR.L_e, MOTOR.L_e, MOTOR.J, MOTOR.B_m, MOTOR.k_e)


@pytest.mark.parametrize("w_r", [0.0, 120.0, -480.0, 720.0, 2400.0])
def test_taylor_expm_equals_scipy(w_r: float) -> None:
    X = T_S * continuous_matrix(w_r, *CM_ARGS)
    E = expm(X)
    assert np.max(np.abs(expm_taylor(X) - E)) <= 1e-13 * max(1.0, np.max(np.abs(E)))


@pytest.mark.parametrize("w_r", [0.0, 240.0, -600.0, 960.0])
def test_exact_model_against_ode_with_the_voltage_held_in_alpha_beta(w_r: float) -> None:
    """The reference: the dq model at frozen speed driven by the command held in the
    stationary frame at the mid-period angle (so turning at −ω_r in dq), integrated at
    rtol 1e-12."""
    A_D, B_D, _ = exact_model_dq(w_r, *CM_ARGS, 24.0, T_S, 0.0, 0.0)
    Ac = continuous_matrix(w_r, *CM_ARGS)[:3, :3]
    rng = np.random.default_rng(int(abs(w_r)))
    for _ in range(3):
        x0 = rng.normal(0, [5.0, 5.0, 10.0])
        u = rng.uniform(-200, 200, 2)

        def rhs(t, x, u=u):
            phi = w_r * (t - 0.5 * T_S)
            v = np.array(
                [np.cos(phi) * u[0] + np.sin(phi) * u[1], -np.sin(phi) * u[0] + np.cos(phi) * u[1]]
            )
            return Ac @ x + np.array([v[0], v[1], 0.0]) / MOTOR.L_e

        ref = solve_ivp(rhs, (0, T_S), x0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
        assert np.max(np.abs(A_D @ x0 + B_D @ u - ref)) <= 1e-9 * max(1.0, np.max(abs(ref)))


def test_exact_model_is_euler_to_first_order() -> None:
    """Halving T_s divides the Euler model's one-step error by about four (second order)."""
    errs = []
    for h in (1e-4, 5e-5):
        Ae, Be, _ = exact_model_dq(600.0, *CM_ARGS, 24.0, h, 0.0, 0.0)
        Ad, Bd, _ = discrete_model(600.0, *ARGS, 24.0, h)
        errs.append(max(np.max(np.abs(Ae - Ad)), np.max(np.abs(Be - Bd)) / h * 1e-3))
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.05)


def test_euler_default_is_unchanged() -> None:
    """prediction='euler' is the compiled fused path of the paper: bit-identical."""
    a = simulate(MPC(MOTOR, T_S), tracking(t_end=0.5))
    b = simulate(make_controller("mpc-1", MOTOR, prediction="euler"), tracking(t_end=0.5))
    assert np.array_equal(a.v_d, b.v_d) and np.array_equal(a.v_q, b.v_q)
    assert a.settings["controller"]["prediction"] == "euler"


def test_exact_prediction_step_is_eq19_with_the_exact_model() -> None:
    """The first step of the exact-prediction MPC is ``K₁ (Y_ref − Φ x)`` with ``K, Φ`` of
    eqs. (19)-(21) built on :func:`exact_model_dq` (the matrices the linear model uses)."""
    c = make_controller("mpc-1", MOTOR, prediction="exact", v_max=1e9)
    w_m, i_d = 20.0, 0.3
    v = c.step(0, i_d, 1.0, w_m, np.full(20, 21.0))
    mats = c.matrices(24.0 * w_m)
    A_D, _, _ = exact_model_dq(24.0 * w_m, *CM_ARGS, 24.0, T_S, 0.0, 0.0)
    assert np.array_equal(mats["A_D"], A_D)
    Y = np.zeros(16)
    Y[1::2] = 21.0
    du = mats["K"][:2] @ (Y - mats["Phi"] @ np.array([0, 0, 0, i_d, w_m]))
    assert np.allclose(v, du, rtol=1e-12, atol=1e-9)


def _radius(name: str, w_m: float, prediction: str) -> float:
    ctrl = make_controller(name, MOTOR, DELAY, prediction=prediction)
    return float(np.max(np.abs(linear_closed_loop(ctrl, MOTOR, DELAY, w_m, 0.0).poles())))


@pytest.mark.parametrize("w_m", [10.0, 20.0, 30.0])
def test_exact_delay_compensation_stable_and_offset_free(w_m: float) -> None:
    """With one period of delay, no load: the exact-prediction MPC-1d is linearly stable
    (measured |z| 0.780, 0.794, 0.792) and settles on the reference (switched SVM)."""
    assert _radius("mpc-1d", w_m, "exact") < 0.85
    r = simulate(
        make_controller("mpc-1d", MOTOR, DELAY, prediction="exact"),
        tracking(t_end=1.5, w_ref=w_m, T_1=0.0, T_2=0.0),
        inverter=DELAY,
    )
    tail = r.w_m[-500:]
    assert abs(np.mean(tail) - w_m) <= 1e-4 * w_m  # offset-free
    assert np.max(np.abs(tail - w_m)) <= 5e-5 * w_m  # ripple only (switching)
    assert not np.any(r.flags[-1000:])


def test_euler_delay_compensation_limit() -> None:
    """The Euler-prediction MPC-1d loses stability at 21.47 rad/s (measured by bisection;
    0.990 at 21, 1.011 at 22, 1.212 at 30 rad/s); the exact one stays near 0.79 up to the
    end of the motor's voltage range (back-EMF 5.6 V s/rad × 55 rad/s = 312 V = V_dc/√3)."""
    from pmsmlab.analysis.stability import radius_table, stability_limit

    assert stability_limit("mpc-1d", 5.0, 60.0, prediction="euler") == pytest.approx(
        21.47, abs=0.02
    )
    assert np.isnan(stability_limit("mpc-1d", 5.0, 60.0, prediction="exact"))
    table = radius_table("mpc-1d", [25.0, 40.0, 55.0])
    assert min(table["euler"]) > 1.05
    assert max(table["exact"]) < 0.8
