"""MPC of section IV: model and prediction matrices, gain, linear model, closed loop."""

from __future__ import annotations

import numpy as np
import pytest
from linear_helpers import linear_inputs, simulate_linear

from pmsmlab.control.base import LIMIT_VOLTAGE
from pmsmlab.control.mpc import MPC, mpc_coefficients
from pmsmlab.control.mpc_increment import first_increment
from pmsmlab.control.mpc_model import (
    augmented_model,
    discrete_model,
    mpc_gain,
    prediction_matrices,
)
from pmsmlab.control.settings import MPCSettings
from pmsmlab.engine.scenario import tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError, SimulationDiverged
from pmsmlab.packed import pack
from pmsmlab.params.motor import MotorParams

MOTOR = MotorParams()
T_S = 1e-3
GAM = 0.5 / 200**2


def coefficients(motor, N, M, lam_id, lam_w, gam_vd, gam_vq):
    """The MPC's coefficient record (as its step reads it) for these horizons and weights."""
    s = MPCSettings(N=N, M=M, lam_id=lam_id, lam_w=lam_w, gam_vd=gam_vd, gam_vq=gam_vq)
    return pack(mpc_coefficients(motor, T_S, s, preview=False))[0]


def model(w_r: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    m = MOTOR
    return discrete_model(w_r, m.R, m.L_e, m.J, m.B_m, m.k_e, float(m.n_p), T_S)


def test_discrete_model_is_euler_of_a_c() -> None:
    m = MOTOR
    w_r = 240.0
    A_c = np.array(
        [
            [-m.R / m.L_e, w_r, 0.0],
            [-w_r, -m.R / m.L_e, -m.k_e / m.L_e],
            [0.0, 1.5 * m.k_e / m.J, -m.B_m / m.J],
        ]
    )
    B_c = np.array([[1 / m.L_e, 0.0], [0.0, 1 / m.L_e], [0.0, 0.0]])
    A_D, B_D, C_D = model(w_r)
    np.testing.assert_allclose(A_D, np.eye(3) + T_S * A_c, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(B_D, T_S * B_c, rtol=1e-15)
    np.testing.assert_array_equal(C_D, [[1, 0, 0], [0, 0, 1]])


def test_augmented_model_eq14() -> None:
    A_D, B_D, C_D = model(100.0)
    A, B, C = augmented_model(A_D, B_D, C_D)
    np.testing.assert_array_equal(A, np.block([[A_D, np.zeros((3, 2))], [C_D @ A_D, np.eye(2)]]))
    np.testing.assert_array_equal(B, np.vstack([B_D, C_D @ B_D]))
    np.testing.assert_array_equal(C, np.hstack([np.zeros((2, 3)), np.eye(2)]))


def test_prediction_matrices_by_hand() -> None:
    A, B, C = augmented_model(*model(240.0))
    H, Phi = prediction_matrices(A, B, C, 2, 1)
    np.testing.assert_allclose(H, np.vstack([C @ B, C @ A @ B]), rtol=1e-14, atol=1e-18)
    np.testing.assert_allclose(Phi, np.vstack([C @ A, C @ A @ A]), rtol=1e-14, atol=1e-18)
    # N = 3, M = 2: the last block column is C A^{N-M} B = C A B at the bottom.
    H, Phi = prediction_matrices(A, B, C, 3, 2)
    Z = np.zeros((2, 2))
    expected = np.block([[C @ B, Z], [C @ A @ B, C @ B], [C @ A @ A @ B, C @ A @ B]])
    np.testing.assert_allclose(H, expected, rtol=1e-14, atol=1e-18)
    np.testing.assert_allclose(
        Phi, np.vstack([C @ A, C @ A @ A, C @ A @ A @ A]), rtol=1e-14, atol=1e-18
    )


def lstsq_increment(
    H: np.ndarray, err: np.ndarray, N: int, M: int, lam: tuple, gam: tuple
) -> np.ndarray:
    """argmin |sqrt(Λ̄)(H ΔU − err)|² + |sqrt(Γ̄) ΔU|² by least squares on stacked rows."""
    sl = np.sqrt(np.tile(lam, N))
    sg = np.sqrt(np.tile(gam, M))
    A_ls = np.vstack([sl[:, None] * H, np.diag(sg)])
    b_ls = np.concatenate([sl * err, np.zeros(2 * M)])
    return np.linalg.lstsq(A_ls, b_ls, rcond=None)[0]


@pytest.mark.parametrize("N, M, w_r", [(8, 2, 240.0), (2, 1, 0.0), (5, 5, -100.0)])
def test_gain_is_least_squares_solution(N: int, M: int, w_r: float) -> None:
    A, B, C = augmented_model(*model(w_r))
    H, _ = prediction_matrices(A, B, C, N, M)
    lam, gam = (1.0, 0.1), (GAM, GAM)
    K = mpc_gain(H, lam[0], lam[1], gam[0], gam[1], N)
    assert K.shape == (2 * M, 2 * N)
    rng = np.random.default_rng(5)
    for _ in range(3):
        err = rng.normal(0.0, 1.0, 2 * N)
        np.testing.assert_allclose(
            K @ err, lstsq_increment(H, err, N, M, lam, gam), rtol=1e-7, atol=1e-9
        )


@pytest.mark.slow
@pytest.mark.parametrize("N, M", [(8, 2), (1, 1), (4, 3), (6, 6)])
def test_fused_increment_equals_matrix_formula(N: int, M: int) -> None:
    """The step's increment (the normal equations written out; for M = 2 in scalars)
    against eq. (19) built from H, Φ and the gain."""
    lam_id, lam_w, g_d, g_q = 1.0, 0.1, GAM, 2 * GAM
    c = coefficients(MOTOR, N, M, lam_id, lam_w, g_d, g_q)
    rng = np.random.default_rng(6)
    for w_r in (0.0, 240.0, -513.0):
        A, B, C = augmented_model(*model(w_r))
        H, Phi = prediction_matrices(A, B, C, N, M)
        K = mpc_gain(H, lam_id, lam_w, g_d, g_q, N)
        x = rng.normal(0.0, 1.0, 5)
        Y = rng.normal(0.0, 5.0, 2 * N)
        expected = (K @ (Y - Phi @ x))[:2]
        dv_d, dv_q, ok = first_increment(c, w_r, tuple(x), Y, 0.0)
        assert ok
        np.testing.assert_allclose((dv_d, dv_q), expected, rtol=1e-9, atol=1e-9)


def test_fused_increment_refuses_singular_hessian() -> None:
    c = coefficients(MOTOR, 1, 1, 1.0, 0.1, GAM, 0.0)
    assert not first_increment(c, 0.0, (0.0,) * 5, np.zeros(2), 0.0)[2]


def test_a_step_that_cannot_compute_stops_the_run_with_its_reason() -> None:
    """A Hessian that is not positive definite at the measured speed: the Python step
    raises, a run stops with the result so far and says why."""
    c = MPC(MOTOR, T_S)
    c._c[0]["gam_vq"] = -1e3  # past the constructor's check
    with pytest.raises(ValueError, match="positive definite"):
        c.step(0, 0.0, 0.0, 0.0, np.zeros(10))
    for engine in ("compiled", "python"):
        with pytest.raises(SimulationDiverged, match="MPC-1 could not compute") as exc:
            simulate(c, tracking(t_end=0.01), engine=engine)
        assert "positive definite" in str(exc.value) and exc.value.result.t.size == 1


def test_matrices_and_describe() -> None:
    c = MPC(MOTOR, T_S)
    mats = c.matrices(240.0)
    shapes = {
        "A_D": (3, 3),
        "B_D": (3, 2),
        "C_D": (2, 3),
        "A": (5, 5),
        "B": (5, 2),
        "C": (2, 5),
        "H": (16, 4),
        "Phi": (16, 5),
        "K": (4, 16),
    }
    assert {k: v.shape for k, v in mats.items()} == shapes
    d = c.describe()
    assert d["N"] == 8 and d["M"] == 2 and d["lam_id"] == 1.0 and d["lam_w"] == 0.1
    assert d["gam_vd"] == d["gam_vq"] == GAM and d["preview"] is False
    assert c.preview == 0 and MPC(MOTOR, T_S, preview=True).preview == 8


def test_first_step_and_saturation() -> None:
    c = MPC(MOTOR, T_S)
    w_ref = np.full(10, 1.0)
    v = c.step(0, 0.0, 0.0, 0.0, w_ref)
    assert c.flags == 0
    # First step: Δ states zero, u(k−1) = 0, so u = K₁ Y_ref.
    mats = c.matrices(0.0)
    Y = np.tile([0.0, 1.0], 8)
    np.testing.assert_allclose(v, (mats["K"] @ Y)[:2], rtol=1e-9)
    c.reset()
    v = c.step(0, 0.0, 0.0, 0.0, np.full(10, 10.0))  # the paper's step asks for 560 V
    assert c.flags & LIMIT_VOLTAGE and abs(v[1]) == 200.0
    np.testing.assert_array_equal(c.get_state()[:2], v)  # stored input is the applied one


def test_state_round_trip() -> None:
    c = MPC(MOTOR, T_S, preview=True)
    w_ref = np.linspace(0.0, 5.0, 40)
    for k in range(10):
        c.step(k, 0.01 * k, 0.1 * k, 0.05 * k, w_ref)
    s = c.get_state()
    a = [c.step(k, 0.1, 0.5, 1.0, w_ref) for k in range(10, 20)]
    c.set_state(s)
    b = [c.step(k, 0.1, 0.5, 1.0, w_ref) for k in range(10, 20)]
    assert a == b


def steady_mpc(preview: bool, op: tuple[float, float, float]) -> tuple[MPC, np.ndarray]:
    """An MPC in the steady state of the operating point (its plant voltages applied)."""
    m = MOTOR
    c = MPC(MOTOR, T_S, preview=preview)
    i_d, i_q, w_m = op
    w_r = m.n_p * w_m
    u_op = np.array([m.R * i_d - w_r * m.L_e * i_q, m.R * i_q + w_r * m.L_e * i_d + m.k_e * w_m])
    c.set_state(np.array([*u_op, i_d, i_q, w_m, 1.0, 0.0]))
    return c, u_op


def run_deviation(preview: bool, eps: float, n: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """step(op + eps·δ) − u_op and the linear model's response to eps·δ."""
    op = (0.0, 2.4, 10.0)
    c, u_op = steady_mpc(preview, op)
    lin = c.linearize(*op)
    rng = np.random.default_rng(7)
    dx = eps * rng.normal(0.0, 1.0, (n, 3)) * [1.0, 1.0, 0.2]
    dw = eps * rng.normal(0.0, 0.2, n + c.N + 1)
    w_ref = op[2] + dw
    x = np.array(op) + dx
    got = np.array([c.step(k, *x[k], w_ref) for k in range(n)]) - u_op
    assert c.flags == 0
    y = simulate_linear(lin, linear_inputs(dw, dx, lin.preview))
    return got, y


@pytest.mark.parametrize("preview", [False, True])
def test_linearize_matches_step(preview: bool) -> None:
    c = MPC(MOTOR, T_S, preview=preview)
    lin = c.linearize(0.0, 2.4, 10.0)
    n_ref = (8 if preview else 0) + 1
    assert lin.preview == c.preview
    assert lin.A.shape == (5, 5) and lin.B.shape == (5, n_ref + 3)
    assert lin.C.shape == (2, 5) and lin.D.shape == (2, n_ref + 3)
    if preview:
        np.testing.assert_array_equal(lin.D[:, 0], 0.0)  # MPC-2 ignores ω_ref(k)
    # Small signals: step() rebuilds the gain at the measured speed, which is a
    # second-order effect (it multiplies the predicted error, zero at the steady state).
    got, y = run_deviation(preview, 1e-5)
    assert np.max(np.abs(y)) > 1e-4
    np.testing.assert_allclose(got, y, rtol=0, atol=1e-9)
    # ... and the residual is second order: 10x the signal, about 100x the residual.
    got2, y2 = run_deviation(preview, 1e-4)
    r1, r2 = np.max(np.abs(got - y)), np.max(np.abs(got2 - y2))
    assert 30.0 < r2 / r1 < 300.0


@pytest.mark.parametrize("preview", [False, True])
def test_linearize_exact_with_frozen_gain(preview: bool) -> None:
    """At any amplitude the linear model equals the MPC law with the gain at ω_r0."""
    op = (0.0, 2.4, 10.0)
    c, u_op = steady_mpc(preview, op)
    lin = c.linearize(*op)
    mats = c.matrices(MOTOR.n_p * op[2])
    K1, Phi = mats["K"][:2], mats["Phi"]
    N, n = c.N, 30
    rng = np.random.default_rng(8)
    x = np.array(op) + rng.normal(0.0, 1.0, (n, 3))
    w_ref = op[2] + rng.normal(0.0, 1.0, n + N + 1)
    u_prev, x_prev = u_op.copy(), np.array(op)
    got = np.empty((n, 2))
    for k in range(n):
        refs = w_ref[k + 1 : k + N + 1] if preview else np.full(N, w_ref[k])
        Y = np.zeros(2 * N)
        Y[1::2] = refs
        xa = np.concatenate([x[k] - x_prev, [x[k, 0], x[k, 2]]])
        u_prev = u_prev + K1 @ (Y - Phi @ xa)
        x_prev = x[k]
        got[k] = u_prev - u_op
    y = simulate_linear(lin, linear_inputs(w_ref - op[2], x - np.array(op), lin.preview))
    assert np.max(np.abs(y)) > 1.0
    np.testing.assert_allclose(y, got, rtol=0, atol=1e-9)


def run_on_euler_model(c: MPC, w_ref: np.ndarray, T_L: np.ndarray) -> np.ndarray:
    """Closed loop on the MPC's own prediction model: x_D(k+1) = A_D(ω_r(k)) x_D + B_D u,
    plus the load torque in the speed equation. Returns x_D at every sample."""
    n = T_L.shape[0]
    xs = np.empty((n, 3))
    x = np.zeros(3)
    for k in range(n):
        xs[k] = x
        u = np.array(c.step(k, x[0], x[1], x[2], w_ref))
        A_D, B_D, _ = model(MOTOR.n_p * x[2])
        x = A_D @ x + B_D @ u + np.array([0.0, 0.0, -T_S * T_L[k] / MOTOR.J])
    return xs


@pytest.mark.parametrize("preview", [False, True])
def test_closed_loop_no_steady_state_error(preview: bool) -> None:
    n = 3000
    T_L = np.where(np.arange(n) >= 1000, 20.0, 0.0)
    T_L[2000:] = 30.0
    c = MPC(MOTOR, T_S, preview=preview)
    w_ref = np.full(n + c.preview, 10.0)
    xs = run_on_euler_model(c, w_ref, T_L)
    for k in (999, 1999, 2999):  # just before each load change and at the end
        assert xs[k, 2] == pytest.approx(10.0, abs=1e-6)
        assert xs[k, 0] == pytest.approx(0.0, abs=1e-6)
    i_q_ss = (30.0 + MOTOR.B_m * 10.0) / (1.5 * MOTOR.k_e)
    assert xs[-1, 1] == pytest.approx(i_q_ss, rel=1e-6)


def test_preview_reduces_ramp_lag() -> None:
    n = 1000
    t = np.arange(n + 8) * T_S
    w_ref = 20.0 * t  # 20 rad/s²
    T_L = np.full(n, 20.0)
    errs = {}
    for preview in (False, True):
        c = MPC(MOTOR, T_S, preview=preview)
        xs = run_on_euler_model(c, w_ref, T_L)
        errs[preview] = np.abs(w_ref[:n] - xs[:, 2])[200:]
    # Both follow the ramp; with the future references over the horizon the lag is smaller.
    assert errs[True].mean() < 0.1 * errs[False].mean()
    assert errs[False].max() < 1.0


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"N": 2, "M": 3}, "mpc.M"),
        ({"M": 0}, "mpc.M"),
        ({"N": 0}, "mpc.N"),
        ({"N": 2.5}, "mpc.N"),
        ({"lam_id": -1.0}, "mpc.lam_id"),
        ({"lam_w": -0.1}, "mpc.lam_w"),
        ({"gam_vd": -1e-6}, "mpc.gam_vd"),
        ({"gam_vq": -1e-6}, "mpc.gam_vq"),
        ({"v_max": 0.0}, "mpc.v_max"),
        ({"preview": 1}, "mpc.preview"),
        ({"N": 1, "M": 1, "gam_vq": 0.0}, "mpc.weights"),  # v_q cannot move y in one step
    ],
)
def test_bad_mpc_input(kwargs: dict, field: str) -> None:
    with pytest.raises(ParameterError) as exc:
        MPC(MOTOR, T_S, **kwargs)
    assert exc.value.field == field
    assert field in str(exc.value)


def test_zero_input_weights_allowed_when_hessian_definite() -> None:
    # N = 8, M = 2: H has full column rank, so H'ΛH is definite without input weights, the
    # controller is accepted and its gain is the unweighted-input least-squares solution.
    c = MPC(MOTOR, T_S, gam_vd=0.0, gam_vq=0.0)
    mats = c.matrices(240.0)
    H = mats["H"]
    assert np.linalg.matrix_rank(H) == H.shape[1] == 4
    err = np.random.default_rng(3).normal(0.0, 1.0, H.shape[0])
    np.testing.assert_allclose(
        mats["K"] @ err, lstsq_increment(H, err, 8, 2, (1.0, 0.1), (0.0, 0.0)), rtol=1e-7, atol=1e-9
    )
    v = c.step(0, 0.0, 0.0, 0.0, np.full(10, 0.01))
    assert np.all(np.isfinite(v))


def test_hessian_message_names_the_weight_to_change():
    from pmsmlab.api import make_controller

    with pytest.raises(ParameterError, match="ill-conditioned.*lower lam_w or raise gam_vd"):
        make_controller("mpc-1", lam_w=1e12)
