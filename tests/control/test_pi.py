"""Cascaded PI: difference equations, clamping anti-windup, limits, linear model."""

from __future__ import annotations

import numpy as np
import pytest

from pmsmlab.control.base import LIMIT_CURRENT, LIMIT_VOLTAGE, LinearController
from pmsmlab.control.pi import CascadedPI
from pmsmlab.control.pi_design import design_imc
from pmsmlab.errors import ParameterError
from pmsmlab.params.motor import MotorParams

MOTOR = MotorParams()
T_S = 1e-3
DESIGN = design_imc(MOTOR)
DISCS = ["forward", "backward", "tustin"]


def make(disc: str = "forward", **kw: object) -> CascadedPI:
    return CascadedPI(MOTOR, T_S, DESIGN, discretization=disc, **kw)


def reference_pi(e: np.ndarray, K_p: float, K_i: float, disc: str) -> np.ndarray:
    """The difference equations of the module docstring, in their natural form, no limit."""
    u = np.empty_like(e)
    integ = 0.0  # forward: I(k); backward/tustin: I(k-1)
    e_prev = 0.0
    for k, ek in enumerate(e):
        if disc == "forward":
            u[k] = K_p * ek + integ
            integ = integ + K_i * T_S * ek
        elif disc == "backward":
            integ = integ + K_i * T_S * ek
            u[k] = K_p * ek + integ
        else:
            integ = integ + K_i * T_S * (ek + e_prev) / 2
            u[k] = K_p * ek + integ
        e_prev = ek
    return u


def run(
    c: CascadedPI, i_d: np.ndarray, i_q: np.ndarray, w_m: np.ndarray, w_ref: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step the controller over the sequences; returns v (n, 2), i_q* (n,), flags (n,)."""
    n = len(i_d)
    v = np.empty((n, 2))
    iqr = np.empty(n)
    flags = np.empty(n, dtype=int)
    for k in range(n):
        v[k] = c.step(k, float(i_d[k]), float(i_q[k]), float(w_m[k]), w_ref)
        iqr[k] = c.i_q_ref
        flags[k] = c.flags
    return v, iqr, flags


@pytest.mark.parametrize("disc", DISCS)
def test_current_pi_matches_difference_equation(disc: str) -> None:
    """The d-axis PI alone (i_d* = 0, no feed-forward): v_d = PI(-i_d)."""
    n = 20
    rng = np.random.default_rng(1)
    for e in (np.full(n, 0.5), rng.uniform(-0.5, 0.5, n)):  # step, then a random error
        c = make(disc)
        z = np.zeros(n)
        v, _, flags = run(c, -e, z, z, z)
        expected = reference_pi(e, DESIGN.current.K_p, DESIGN.current.K_i, disc)
        np.testing.assert_allclose(v[:, 0], expected, rtol=0, atol=1e-12)
        assert not flags.any()


@pytest.mark.parametrize("disc", DISCS)
def test_speed_and_q_pi_match_difference_equations(disc: str) -> None:
    n = 20
    rng = np.random.default_rng(2)
    w_ref = np.full(n, 0.2)
    w_m = rng.uniform(-0.1, 0.1, n)
    i_q = rng.uniform(-0.2, 0.2, n)
    c = make(disc)
    v, iqr, flags = run(c, np.zeros(n), i_q, w_m, w_ref)
    expected_iqr = reference_pi(w_ref - w_m, DESIGN.speed.K_p, DESIGN.speed.K_i, disc)
    np.testing.assert_allclose(iqr, expected_iqr, rtol=0, atol=1e-12)
    expected_vq = reference_pi(iqr - i_q, DESIGN.current.K_p, DESIGN.current.K_i, disc)
    np.testing.assert_allclose(v[:, 1], expected_vq, rtol=0, atol=1e-10)
    np.testing.assert_array_equal(v[:, 0], 0.0)
    assert not flags.any()


def test_discretizations_differ() -> None:
    e = np.full(5, 0.5)
    outs = []
    for disc in DISCS:
        c = make(disc)
        z = np.zeros(5)
        outs.append(run(c, -e, z, z, z)[0][:, 0])
    # First sample: K_p e, (K_p + K_i T_s) e, (K_p + K_i T_s / 2) e.
    K_p, KiTs = DESIGN.current.K_p, DESIGN.current.K_i * T_S
    assert [o[0] for o in outs] == pytest.approx(
        [K_p * 0.5, (K_p + KiTs) * 0.5, (K_p + KiTs / 2) * 0.5]
    )


def saturated_run_then_reverse(
    c: CascadedPI, loop: str, e1: float, e2: float, n1: int, n2: int
) -> np.ndarray:
    """Error e1 for n1 samples, then e2 for n2 samples, on one loop; returns its output."""
    n = n1 + n2
    e = np.r_[np.full(n1, e1), np.full(n2, e2)]
    z = np.zeros(n)
    if loop == "d":
        v, _, _ = run(c, -e, z, z, z)
        return v[:, 0]
    _, iqr, _ = run(c, z, z, -e, z)  # speed loop: w_ref = 0, w_m = -e
    return iqr


def windup_samples(
    K_p: float, K_i: float, alpha: float, e1: float, e2: float, n1: int, limit: float, clamp: bool
) -> int:
    """Samples after the reversal for which the output stays at +limit, from the closed form
    of the state-space PI: u = (K_p + α K_i T_s) e + x, x += K_i T_s e (frozen if clamped)."""
    kit = K_i * T_S
    kpe = K_p + alpha * kit
    x = 0.0
    for _ in range(n1):
        if clamp and kpe * e1 + x > limit:
            continue
        x += kit * e1
    k = 0
    while kpe * e2 + x >= limit:
        k += 1
        x += kit * e2  # e2 < 0 pulls back: integrates with or without clamping
    return k


@pytest.mark.parametrize("disc", DISCS)
@pytest.mark.parametrize("loop", ["d", "speed"])
def test_anti_windup_leaves_saturation_at_once(disc: str, loop: str) -> None:
    alpha = {"forward": 0.0, "backward": 1.0, "tustin": 0.5}[disc]
    if loop == "d":
        gains, limit, e1, e2 = DESIGN.current, 200.0, 5.0, -2.0
    else:
        gains, limit, e1, e2 = DESIGN.speed, 20.0, 15.0, -1.0
    n1, n2 = 200, 10
    c = make(disc)
    out = saturated_run_then_reverse(c, loop, e1, e2, n1, n2)
    assert out[n1 - 1] == limit  # it was saturated
    after = out[n1:]
    left = int(np.argmax(after < limit))
    assert after[left] < limit and left <= 1  # out within two samples
    # Independent counts: with clamping 0 samples, without clamping hundreds.
    assert windup_samples(gains.K_p, gains.K_i, alpha, e1, e2, n1, limit, True) == left
    assert windup_samples(gains.K_p, gains.K_i, alpha, e1, e2, n1, limit, False) > 50


def test_anti_windup_frozen_integral_value() -> None:
    """Forward Euler, d loop, e = 5 A: u = 23.864*5 + 48.67 k crosses 200 V at k = 2, so the
    integral freezes at 2*48.67 V and the first reversed sample (e = -2 A) is
    -2*23.864 + 97.34 = 49.61 V."""
    c = make("forward")
    out = saturated_run_then_reverse(c, "d", 5.0, -2.0, 50, 1)
    K_p, kit = DESIGN.current.K_p, DESIGN.current.K_i * T_S
    assert out[:2] == pytest.approx([5 * K_p, 5 * K_p + 5 * kit])
    assert np.all(out[2:50] == 200.0)
    assert out[50] == pytest.approx(-2 * K_p + 2 * 5 * kit)


def test_limits_and_flags() -> None:
    c = make(i_q_max=3.0, v_max=50.0)
    v = c.step(0, 0.0, 0.0, 0.0, np.array([100.0]))
    assert c.i_q_ref == 3.0 and c.flags & LIMIT_CURRENT
    assert v[1] == 50.0 and c.flags & LIMIT_VOLTAGE
    v = c.step(0, 10.0, 0.0, 200.0, np.array([0.0]))
    assert c.i_q_ref == -3.0 and v == (-50.0, -50.0)
    c.reset()
    c.step(0, 0.0, 0.0, 0.0, np.array([0.1]))
    assert c.flags == 0


def test_feedforward_terms() -> None:
    c = make(feedforward=True)
    i_d, i_q, w_m = 0.0, 0.0, 5.0  # zero current errors
    v = c.step(0, i_d, i_q, w_m, np.array([5.0]))
    assert v == pytest.approx((0.0, MOTOR.k_e * w_m))
    c.reset()
    v2 = c.step(0, 1.0, 2.0, w_m, np.array([5.0]))
    c0 = make()
    v0 = c0.step(0, 1.0, 2.0, w_m, np.array([5.0]))
    w_r = MOTOR.n_p * w_m
    assert v2[0] - v0[0] == pytest.approx(-w_r * MOTOR.L_e * 2.0)
    assert v2[1] - v0[1] == pytest.approx(w_r * MOTOR.L_e * 1.0 + MOTOR.k_e * w_m)


def simulate_linear(lin: LinearController, u: np.ndarray) -> np.ndarray:
    xc = np.zeros(lin.A.shape[0])
    y = np.empty((u.shape[0], lin.C.shape[0]))
    for k in range(u.shape[0]):
        y[k] = lin.C @ xc + lin.D @ u[k]
        xc = lin.A @ xc + lin.B @ u[k]
    return y


def step_deviation(c: CascadedPI, op: np.ndarray, du: np.ndarray, state: np.ndarray) -> np.ndarray:
    """step(op + du) - step(op), both runs from the same state; u = [w_ref, i_d, i_q, w_m]."""
    outs = []
    for d in (du, np.zeros_like(du)):
        c.set_state(state)
        u = op + d
        w_ref = u[:, 0].copy()
        outs.append(
            np.array([c.step(k, u[k, 1], u[k, 2], u[k, 3], w_ref) for k in range(u.shape[0])])
        )
        assert c.flags == 0
    return outs[0] - outs[1]


@pytest.mark.parametrize("disc", DISCS)
@pytest.mark.parametrize("ff", [False, True])
def test_linearize_matches_step(disc: str, ff: bool) -> None:
    c = make(disc, feedforward=ff)
    i_d0, i_q0, w_m0 = 0.05, 2.4, 10.0
    op = np.array([w_m0, i_d0, i_q0, w_m0])
    state = np.array([i_q0, 0.0, 100.0, 0.0, 0.0, 0.0])
    lin = c.linearize(i_d0, i_q0, w_m0)
    assert lin.preview == 0 and lin.T_s == T_S
    assert lin.B.shape == (3, 4) and lin.D.shape == (2, 4)
    rng = np.random.default_rng(3)
    du = rng.normal(0.0, 0.05, (60, 4))
    got = step_deviation(c, op, du, state)
    y = simulate_linear(lin, du)
    if ff:
        # The feed-forward is bilinear: the linear model misses exactly n_p L_e δω_m δi.
        npLe = MOTOR.n_p * MOTOR.L_e
        y[:, 0] += -npLe * du[:, 3] * du[:, 2]
        y[:, 1] += npLe * du[:, 3] * du[:, 1]
    assert np.max(np.abs(y)) > 1.0
    np.testing.assert_allclose(got, y, rtol=0, atol=1e-9)


def test_linearize_feedforward_small_signal() -> None:
    c = make(feedforward=True)
    op = np.array([10.0, 0.3, 2.4, 10.0])
    lin = c.linearize(0.3, 2.4, 10.0)
    du = np.random.default_rng(4).normal(0.0, 1e-5, (40, 4))
    got = step_deviation(c, op, du, np.array([2.4, -20.0, 100.0, 0.0, 0.0, 0.0]))
    y = simulate_linear(lin, du)
    assert np.max(np.abs(y)) > 1e-5
    np.testing.assert_allclose(got, y, rtol=0, atol=1e-9)


def test_state_round_trip_and_describe() -> None:
    c = make("tustin", feedforward=True)
    w_ref = np.linspace(0, 5, 10)
    for k in range(5):
        c.step(k, 0.1, 0.5, 0.2 * k, w_ref)
    s = c.get_state()
    a = [c.step(k, 0.1, 0.5, 1.0, w_ref) for k in range(5, 10)]
    c.set_state(s)
    b = [c.step(k, 0.1, 0.5, 1.0, w_ref) for k in range(5, 10)]
    assert a == b
    d = c.describe()
    assert d["name"] == "PI-1" and d["discretization"] == "tustin"
    assert d["feedforward"] is True and d["anti_windup"] == "clamping"
    assert d["speed_K_p"] == DESIGN.speed.K_p and d["current_K_i"] == DESIGN.current.K_i
    for key in ("v_max", "i_q_max", "T_s", "w_ci", "w_cw", "w_z", "speed_K_i", "current_K_p"):
        assert key in d


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"discretization": "zoh"}, "pi.discretization"),
        ({"v_max": 0.0}, "pi.v_max"),
        ({"i_q_max": -1.0}, "pi.i_q_max"),
        ({"T_s": 0.0}, "pi.T_s"),
        ({"T_s": 0.01}, "design.w_ci"),  # 628 rad/s is above pi/0.01 = 314 rad/s
        ({"feedforward": 1}, "pi.feedforward"),
    ],
)
def test_bad_pi_input(kwargs: dict, field: str) -> None:
    args = {"T_s": T_S, **kwargs}
    T_s = args.pop("T_s")
    with pytest.raises(ParameterError) as exc:
        CascadedPI(MOTOR, T_s, DESIGN, **args)
    assert exc.value.field == field


def euler_plant_step(
    x: np.ndarray, v: tuple[float, float], T_L: float, n_sub: int = 20
) -> np.ndarray:
    """The bilinear dq model of docs/model.md, integrated over one period by sub-stepped Euler."""
    m = MOTOR
    h = T_S / n_sub
    i_d, i_q, w = x
    for _ in range(n_sub):
        w_r = m.n_p * w
        did = (v[0] - m.R * i_d + w_r * m.L_e * i_q) / m.L_e
        diq = (v[1] - m.R * i_q - w_r * m.L_e * i_d - m.k_e * w) / m.L_e
        dw = (1.5 * m.k_e * i_q - m.B_m * w - T_L) / m.J
        i_d, i_q, w = i_d + h * did, i_q + h * diq, w + h * dw
    return np.array([i_d, i_q, w])


@pytest.mark.parametrize("disc", DISCS)
def test_closed_loop_zero_speed_error_under_load(disc: str) -> None:
    c = make(disc)
    n = 3000
    w_ref = np.full(n, 10.0)
    x = np.zeros(3)
    for k in range(n):
        v = c.step(k, x[0], x[1], x[2], w_ref)
        x = euler_plant_step(x, v, 20.0 if k >= 1000 else 0.0)
    assert x[2] == pytest.approx(10.0, abs=1e-3)
    assert x[0] == pytest.approx(0.0, abs=1e-3)
    assert x[1] == pytest.approx((20.0 + MOTOR.B_m * 10.0) / (1.5 * MOTOR.k_e), abs=1e-3)
