"""The linear prediction against exact solutions and the nonlinear engine."""

import numpy as np
import pytest
from scipy.linalg import expm

from pmsmlab.analysis.linear import (
    linear_closed_loop,
    linearize_plant,
    operating_point,
)
from pmsmlab.control.registry import make_controller
from pmsmlab.params import InverterParams, MotorParams

M, INV = MotorParams(), InverterParams()


def _A_c(w_m):
    w_r = M.n_p * w_m
    return np.array([[-M.R / M.L_e, w_r, 0.0],
                     [-w_r, -M.R / M.L_e, -M.k_e / M.L_e],
                     [0.0, 1.5 * M.k_e / M.J, -M.B_m / M.J]])


def test_plant_at_standstill_is_the_exact_zoh_discretization():
    """At ω = 0 the rotor-frame voltage is constant over the period, so the period map's
    Jacobian must be expm(A_c T_s) and its ZOH input matrix; the load input at f → 0 the
    ZOH of E = [0, 0, -1/J]."""
    op = operating_point(M, INV, 0.0, 0.0)
    pl = linearize_plant(M, INV, op)
    B = np.array([[1 / M.L_e, 0], [0, 1 / M.L_e], [0, 0]])
    E = np.array([[0.0], [0.0], [-1.0 / M.J]])
    big = np.zeros((6, 6))
    big[:3, :3] = _A_c(0.0)
    big[:3, 3:5] = B
    big[:3, 5:] = E
    ex = expm(big * INV.T_s)
    np.testing.assert_allclose(pl.Phi, ex[:3, :3], atol=1e-8)
    np.testing.assert_allclose(pl.Gamma, ex[:3, 3:5], atol=1e-9)
    np.testing.assert_allclose(pl.G_d(1e-9).real, ex[:3, 5], atol=1e-9)


def test_operating_point_is_a_fixed_point():
    op = operating_point(M, INV, 10.0, 20.0)
    pl = linearize_plant(M, INV, op)
    x = np.array([op.i_d, op.i_q, op.w_m])
    np.testing.assert_allclose(pl.fmap(x, np.array([op.v_d, op.v_q]), op.T_L), x, atol=1e-10)
    # The *mean* torque over the period balances the load; the sample at the period start
    # differs from the mean because the held voltage turns by ω_r T_s = 0.24 rad in the
    # rotor frame during the period (here by 0.5 %).
    i_q_balance = (20.0 + M.B_m * 10) / (1.5 * M.k_e)
    assert op.i_q == pytest.approx(i_q_balance, rel=1e-2)
    assert op.i_q != pytest.approx(i_q_balance, rel=1e-4)


def test_linear_plant_predicts_small_perturbations():
    op = operating_point(M, INV, 10.0, 20.0)
    pl = linearize_plant(M, INV, op)
    x0, u0 = np.array([op.i_d, op.i_q, op.w_m]), np.array([op.v_d, op.v_q])
    dx, du = np.array([1e-4, -2e-4, 1e-4]), np.array([5e-3, -3e-3])
    nl = pl.fmap(x0 + dx, u0 + du, op.T_L) - x0
    np.testing.assert_allclose(nl, pl.Phi @ dx + pl.Gamma @ du, rtol=1e-3, atol=1e-10)


def test_python_control_agrees_with_the_direct_evaluation():
    cl = linear_closed_loop(make_controller("pi-1"), M, INV, 5.0, 20.0)
    sys = cl.ss_reference()
    for f in (2.0, 20.0, 150.0):
        z = np.exp(2j * np.pi * f * INV.T_s)
        assert complex(sys(z)) == pytest.approx(cl.speed_per_reference(f), rel=1e-9)
    assert np.all(np.abs(cl.poles()) < 1)
