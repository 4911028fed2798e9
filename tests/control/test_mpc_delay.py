"""Delay-compensated MPC (MPC-1d, MPC-2d): linear model, closed-loop stability with one
period of computation delay, tracking and sweep on the engine, and what happens without the
delay it compensates.

The numbers in the comments were measured with the default parameters (switched SVM).
"""

from __future__ import annotations

import numpy as np
import pytest
from linear_helpers import linear_inputs, simulate_linear

from pmsmlab.analysis.linear import linear_closed_loop
from pmsmlab.analysis.metrics import tracking_metrics
from pmsmlab.analysis.sweep import SweepSettings, run_sweep
from pmsmlab.control.base import LIMIT_VOLTAGE
from pmsmlab.control.mpc_delay import DelayCompensatedMPC
from pmsmlab.control.mpc_model import discrete_model
from pmsmlab.control.registry import make_controller, names
from pmsmlab.engine.scenario import tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError, PmsmlabWarning
from pmsmlab.params import InverterParams, MotorParams
from pmsmlab.report.sweeps import TOL_DB, TOL_DEG, rows

MOTOR = MotorParams()
T_S = 1e-3
DELAY = InverterParams(delay=True)
NO_DELAY = InverterParams()
W_REF = 10.0
BAND = 0.01 * W_REF


def max_pole(name: str, inverter: InverterParams, w_m: float, T_L: float) -> float:
    ctrl = make_controller(name, MOTOR, inverter)
    return float(np.max(np.abs(linear_closed_loop(ctrl, MOTOR, inverter, w_m, T_L).poles())))


# --------------------------------------------------------------------------------------
# The controller and its linear model
# --------------------------------------------------------------------------------------


def test_registry_and_describe() -> None:
    assert {"mpc-1d", "mpc-2d"} <= set(names(closed_loop_only=True))
    c1 = make_controller("mpc-1d", MOTOR, DELAY, N=6, M=3)
    c2 = make_controller("mpc-2d", MOTOR, DELAY)
    assert isinstance(c1, DelayCompensatedMPC) and isinstance(c2, DelayCompensatedMPC)
    assert (c1.name, c2.name) == ("MPC-1d", "MPC-2d")
    assert (c1.N, c1.M, c1.preview) == (6, 3, 0)
    assert c2.preview == c2.N + 1 == 9  # reads w_ref[k+2 .. k+1+N]
    d = c2.describe()
    assert d["preview"] is True and d["N"] == 8 and "delay_compensation" in d


def test_first_step_predicts_from_the_committed_voltage() -> None:
    """At rest with nothing committed the prediction is the present state, so the first
    command is K₁ Y_ref, as for the parent; the clipped command is stored."""
    c = DelayCompensatedMPC(MOTOR, T_S)
    v = c.step(0, 0.0, 0.0, 0.0, np.full(10, 1.0))
    Y = np.tile([0.0, 1.0], 8)
    np.testing.assert_allclose(v, (c.matrices(0.0)["K"] @ Y)[:2], rtol=1e-9)
    c.reset()
    v = c.step(0, 0.0, 0.0, 0.0, np.full(10, 10.0))
    assert c.flags & LIMIT_VOLTAGE and abs(v[1]) == 200.0
    np.testing.assert_array_equal(c.get_state()[:2], v)
    np.testing.assert_array_equal(c.get_state()[2:4], 0.0)  # u(k−2): nothing before


def test_state_round_trip_and_bad_state() -> None:
    c = DelayCompensatedMPC(MOTOR, T_S, preview=True)
    w_ref = np.linspace(0.0, 5.0, 40)
    for k in range(10):
        c.step(k, 0.01 * k, 0.1 * k, 0.05 * k, w_ref)
    s = c.get_state()
    assert s.shape == (9,)
    a = [c.step(k, 0.1, 0.5, 1.0, w_ref) for k in range(10, 20)]
    c.set_state(s)
    b = [c.step(k, 0.1, 0.5, 1.0, w_ref) for k in range(10, 20)]
    assert a == b
    with pytest.raises(ParameterError, match="9 entries"):
        c.set_state(np.zeros(6))


OP = (0.0, 2.4, 10.0)


def steady(preview: bool) -> tuple[DelayCompensatedMPC, np.ndarray]:
    """A controller in the steady state of OP: the holding voltage committed twice."""
    m = MOTOR
    c = DelayCompensatedMPC(MOTOR, T_S, preview=preview)
    i_d, i_q, w_m = OP
    w_r = m.n_p * w_m
    u_op = np.array([m.R * i_d - w_r * m.L_e * i_q, m.R * i_q + w_r * m.L_e * i_d + m.k_e * w_m])
    c.set_state(np.array([*u_op, *u_op, i_d, i_q, w_m, 1.0, 0.0]))
    return c, u_op


#: Samples of the open-loop comparisons. Unlike the parent, the compensated law is unstable
#: on its own (controller eigenvalue |λ| = 1.44 at 10 rad/s: it relies on the plant to close
#: the loop), so fed with random "measurements" its output grows (about 100x in 10
#: samples); 10 samples keep it below the voltage limits and the comparisons meaningful.
N_OPEN = 10


def run_deviation(preview: bool, eps: float, n: int = N_OPEN) -> tuple[np.ndarray, np.ndarray]:
    """step(OP + eps·δ) − u_op beside the linear model's response to eps·δ."""
    c, u_op = steady(preview)
    lin = c.linearize(*OP)
    rng = np.random.default_rng(11)
    dx = eps * rng.normal(0.0, 1.0, (n, 3)) * [1.0, 1.0, 0.2]
    dw = eps * rng.normal(0.0, 0.2, n + c.preview + 1)
    x = np.array(OP) + dx
    got = np.array([c.step(k, *x[k], OP[2] + dw) for k in range(n)]) - u_op
    assert c.flags == 0
    return got, simulate_linear(lin, linear_inputs(dw, dx, lin.preview))


@pytest.mark.parametrize("preview", [False, True])
def test_linearize_matches_step(preview: bool) -> None:
    c = DelayCompensatedMPC(MOTOR, T_S, preview=preview)
    lin = c.linearize(*OP)
    n_ref = c.preview + 1
    assert lin.preview == c.preview
    assert lin.A.shape == (7, 7) and lin.B.shape == (7, n_ref + 3)
    assert lin.C.shape == (2, 7) and lin.D.shape == (2, n_ref + 3)
    if preview:  # MPC-2d reads w_ref(k+2) on
        np.testing.assert_array_equal(lin.D[:, :2], 0.0)
    # Measured: output up to 1e-2 V, residual 4e-11 V.
    got, y = run_deviation(preview, 1e-6)
    assert np.max(np.abs(y)) > 1e-3
    np.testing.assert_allclose(got, y, rtol=0, atol=1e-9)
    # The residual (gain and one-step model rebuilt at the measured speed) is second
    # order: 10x the signal, about 100x the residual.
    got2, y2 = run_deviation(preview, 1e-5)
    r1, r2 = np.max(np.abs(got - y)), np.max(np.abs(got2 - y2))
    assert 30.0 < r2 / r1 < 300.0


@pytest.mark.parametrize("preview", [False, True])
def test_linearize_exact_with_frozen_gain(preview: bool) -> None:
    """At any amplitude the linear model equals the law written with the parent's explicit
    matrices (eqs. 14, 19-21) at the operating point's speed."""
    c, u_op = steady(preview)
    lin = c.linearize(*OP)
    mats = c.matrices(MOTOR.n_p * OP[2])
    K1, Phi, A, B = mats["K"][:2], mats["Phi"], mats["A"], mats["B"]
    N, n = c.N, N_OPEN
    rng = np.random.default_rng(12)
    x = np.array(OP) + rng.normal(0.0, 1.0, (n, 3))
    w_ref = OP[2] + rng.normal(0.0, 1.0, n + N + 2)
    u1, u2, x_prev = u_op.copy(), u_op.copy(), np.array(OP)
    got = np.empty((n, 2))
    for k in range(n):
        Y = np.zeros(2 * N)
        Y[1::2] = w_ref[k + 2 : k + 2 + N] if preview else w_ref[k]
        xa = np.concatenate([x[k] - x_prev, [x[k, 0], x[k, 2]]])
        x_next = A @ xa + B @ (u1 - u2)
        u1, u2 = u1 + K1 @ (Y - Phi @ x_next), u1
        x_prev = x[k]
        got[k] = u1 - u_op
    y = simulate_linear(lin, linear_inputs(w_ref - OP[2], x - np.array(OP), lin.preview))
    assert np.max(np.abs(y)) > 1.0
    np.testing.assert_allclose(y, got, rtol=0, atol=1e-9)


@pytest.mark.parametrize("preview", [False, True])
def test_offset_free_on_the_delayed_euler_model(preview: bool) -> None:
    """On the controller's own model with the delay (x(k+1) = A_D x(k) + B_D u(k−1) minus
    the load), constant load steps leave no steady-state error."""
    m = MOTOR
    c = DelayCompensatedMPC(MOTOR, T_S, preview=preview)
    n = 3000
    T_L = np.where(np.arange(n) >= 1000, 20.0, 0.0)
    T_L[2000:] = 30.0
    w_ref = np.full(n + c.preview + 1, W_REF)
    x = np.zeros(3)
    u_applied = np.zeros(2)
    xs = np.empty((n, 3))
    for k in range(n):
        xs[k] = x
        u = np.array(c.step(k, *x, w_ref))
        A_D, B_D, _ = discrete_model(m.n_p * x[2], m.R, m.L_e, m.J, m.B_m, m.k_e, float(m.n_p), T_S)
        x = A_D @ x + B_D @ u_applied + np.array([0.0, 0.0, -T_S * T_L[k] / m.J])
        u_applied = u
    for k in (999, 1999, 2999):
        assert xs[k, 2] == pytest.approx(W_REF, abs=1e-6)
        assert xs[k, 0] == pytest.approx(0.0, abs=1e-6)


# --------------------------------------------------------------------------------------
# One period of computation delay: linear closed loop, engine, sweep
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("w_m, T_L", [(5.0, 20.0), (10.0, 20.0)])
def test_compensation_stabilizes_the_delayed_loop(w_m: float, T_L: float) -> None:
    # Measured max |z|: MPC-1 1.168 (5 rad/s), 1.232 (10 rad/s); MPC-1d 0.807, 0.835
    # (MPC-1 without delay: 0.688, 0.744).
    assert max_pole("mpc-1", DELAY, w_m, T_L) > 1.1
    for name in ("mpc-1d", "mpc-2d"):
        assert max_pole(name, DELAY, w_m, T_L) < 0.9


@pytest.fixture(scope="module")
def delayed_tracking():
    sc = tracking()
    r = simulate(make_controller("mpc-1d", MOTOR, DELAY), sc, MOTOR, DELAY)
    return r, tracking_metrics(r, sc.events)


def window(t: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return (t >= lo - 1e-9) & (t < hi - 1e-9)


def test_delayed_tracking_reaches_the_reference(delayed_tracking) -> None:
    r, m = delayed_tracking
    assert r.status == "ok"
    assert np.all(np.abs(r.w_m[window(r.t, 0.9, 1.0)] - W_REF) <= BAND)
    # Measured: rise 14.8 ms, no overshoot, settled (±1 %) at 27 ms.
    assert m.overshoot_pct < 1.0 and m.settling_time_s < 0.1


def test_delayed_tracking_recovers_before_the_next_event(delayed_tracking) -> None:
    r, m = delayed_tracking
    for i, (lo, hi) in enumerate(((1.0, 2.0), (2.0, 3.0))):
        assert m.recovered(i) and m.recoveries_s[i] < hi - lo
        assert np.all(np.abs(r.w_m[window(r.t, lo + m.recoveries_s[i] + T_S, hi)] - W_REF) <= BAND)
    # Measured: dips 0.329 and 0.164 rad/s, recoveries 10.5 and 7.3 ms (MPC-1 without
    # delay: 0.228 / 0.113 rad/s, 8.0 / 4.5 ms).
    assert m.recoveries_s[0] < 0.05 and m.recoveries_s[1] < 0.05
    assert m.dips_rad_s[0] < 0.5 and m.dips_rad_s[1] < 0.3


def test_delayed_tracking_limiter_only_at_start_up(delayed_tracking) -> None:
    r, m = delayed_tracking
    # Measured: the voltage limit in the first 13 periods (last at 12 ms), never after.
    assert m.limiter_flags == LIMIT_VOLTAGE
    assert not np.any(r.flags[r.t >= 0.05])


def test_delayed_sweep_agrees_with_the_linear_prediction() -> None:
    s = SweepSettings(kind="bode", frequencies=(5.0, 40.0))
    table = rows(
        run_sweep(s, ["mpc-1d", "mpc-2d"], MOTOR, DELAY, executor="serial", progress=False)
    )
    assert len(table) == 4
    # Measured: |Δ| <= 0.004 dB and 0.05°.
    for r in table:
        assert not r["limiter_active"], r
        assert abs(r["delta_db"]) < TOL_DB and abs(r["delta_deg"]) < TOL_DEG, r
        assert r["flag"] == "", r


# --------------------------------------------------------------------------------------
# Without the delay it compensates: the wrong controller
# --------------------------------------------------------------------------------------


def test_without_delay_the_compensation_destabilizes() -> None:
    """MPC-1d on an inverter without delay predicts a delay that is not there: its linear
    closed loop is unstable (measured max |z| = 2.47 at 5 rad/s, 2.39 at 10 rad/s) and the
    tracking run sits on the ±200 V limits, never reaching the reference (measured: speed
    5.7-6.6 rad/s before the first load step, limiter active in every period)."""
    with pytest.warns(PmsmlabWarning, match="predict a delay that is not there"):
        assert max_pole("mpc-1d", NO_DELAY, 5.0, 20.0) > 2.0
    assert max_pole("mpc-1", NO_DELAY, 5.0, 20.0) < 0.8
    sc = tracking(t_end=1.0)
    with pytest.warns(PmsmlabWarning, match="predict a delay that is not there"):
        ctrl = make_controller("mpc-1d", MOTOR, NO_DELAY)
    r = simulate(ctrl, sc, MOTOR, NO_DELAY)
    assert np.all(r.flags[r.t >= 0.05] & LIMIT_VOLTAGE)
    assert np.max(np.abs(r.w_m[window(r.t, 0.9, 1.0)] - W_REF)) > 1.0
