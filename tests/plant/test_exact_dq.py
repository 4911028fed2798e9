"""The rotor-frame exact integrator (:mod:`pmsmlab.plant.exact_dq`, its rigid-shaft and
two-mass collocations) against analytic solutions and tighter integrations, one interval
at a time: the matrix exponential against ``scipy.linalg.expm``, the frozen-speed
solution (D2) against the exponential of the augmented linear system, a free interval
against ``solve_ivp`` at rtol 1e-13, and the surface motor through the rotor-frame path
against the stationary-frame one.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from pmsmlab.packed import pack
from pmsmlab.params import (
    InverterParams,
    MechanicsParams,
    MotorParams,
    SalientMotorParams,
    SimulationParams,
)
from pmsmlab.plant import exact_dq, exact_nodes, records
from pmsmlab.plant.kernel import integrate_interval
from pmsmlab.plant.load import LoadTorque
from pmsmlab.plant.state import initial_state
from pmsmlab.plant.transforms import park

IPM = SalientMotorParams(L_d=30e-3, L_q=50e-3)
FIELDS = ("i_d", "i_q", "w_m", "theta_e")


@pytest.mark.parametrize(
    "A, tau",
    [
        ([[-400.0, 300.0], [-150.0, -250.0]], 1e-4),  # complex eigenvalues (δ < 0)
        ([[-400.0, 30.0], [-5.0, -250.0]], 1e-4),  # real eigenvalues (δ > 0)
        ([[-400.0, 30.0], [-5.0, -250.0]], -3e-4),  # backwards in time
        ([[-300.0, 0.0], [0.0, -300.0]], 2e-4),  # δ = 0
        ([[-400.0, 9000.0], [-4000.0, -250.0]], 1e-3),  # |δ τ²| > 0.5: the library branch
        ([[-400.0, 20.0], [3000.0, -250.0]], 1e-2),  # δ τ² > 0.5: cosh, sinh
    ],
)
def test_matrix_exponential_is_scipys(A, tau):
    got = np.array(exact_dq.expm2(A[0][0], A[0][1], A[1][0], A[1][1], tau)).reshape(2, 2)
    want = expm(np.array(A) * tau)
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-15 * np.abs(want).max())


def _record(motor, sim, load=None, mechanics=None, force_dq=False):
    rec, steps = (load or LoadTorque()).packed()
    r = records.plant_record(motor, InverterParams(), sim, rec, mechanics)
    if force_dq:  # the rotor-frame path on a surface motor (the kernel picks exact.py there)
        r = r._replace(solver=r.solver._replace(exact=False, exact_dq=True))
    return pack(r)[0], steps, r.solver


def _interval(p, steps, x, span, v_ab, t=0.0):
    integrate_interval(x, t, span, v_ab[0], v_ab[1], p, steps)
    return x[0]


def test_frozen_speed_interval_is_the_exponential_of_the_augmented_system():
    """Rotor locked at 30 rad/s (the speed frozen): (D1) with the rotating voltage written
    as a linear oscillator ``(c, s)`` and the magnet term as a constant state is linear and
    time-invariant, ``e^{Mτ}`` its exact solution. One 0.8 ms interval (three steps)."""
    m = IPM
    w_m, th0, v_ab, span = 30.0, 0.7, (250.0, -120.0), 8e-4
    sim = SimulationParams(integrator="exact", lock_rotor=True)
    p, steps, _ = _record(m, sim)
    x = initial_state(i_d=-2.0, i_q=4.0, w_m=w_m, theta_e=th0)
    got = _interval(p, steps, x, span, v_ab)
    w_r = m.n_p * w_m
    ad, aq = m.R / m.L_d, m.R / m.L_q
    # state (i_d, i_q, c, s, 1) with c + j s = (v_α + j v_β) e^{−jθ_e(t)} = v_q − j v_d
    M = np.zeros((5, 5))
    M[0, :] = [-ad, w_r * m.L_q / m.L_d, 0.0, -1.0 / m.L_d, 0.0]
    M[1, :] = [-w_r * m.L_d / m.L_q, -aq, 1.0 / m.L_q, 0.0, -w_r * m.lambda_m / m.L_q]
    M[2, 3] = w_r
    M[3, 2] = -w_r
    z0 = complex(*v_ab) * complex(math.cos(th0), -math.sin(th0))
    y = expm(M * span) @ np.array([-2.0, 4.0, z0.real, z0.imag, 1.0])
    assert got["i_d"] == pytest.approx(y[0], abs=1e-12)
    assert got["i_q"] == pytest.approx(y[1], abs=1e-12)
    assert got["w_m"] == w_m
    assert got["theta_e"] == pytest.approx(th0 + w_r * span, rel=1e-15)


def _dq_rhs(m, v_ab, T_L):
    def rhs(t, y):
        i_d, i_q, w, th = y
        v_d, v_q = park(v_ab[0], v_ab[1], th)
        w_r = m.n_p * w
        T_e = 1.5 * m.n_p * (m.lambda_m * i_q + (m.L_d - m.L_q) * i_d * i_q)
        return [
            (v_d - m.R * i_d + w_r * m.L_q * i_q) / m.L_d,
            (v_q - m.R * i_q - w_r * m.L_d * i_d - w_r * m.lambda_m) / m.L_q,
            (T_e - m.B_m * w - T_L(t, w)) / m.J,
            w_r,
        ]

    return rhs


@pytest.mark.parametrize("span", [1e-4, 4e-4, 1e-3], ids=["0.1ms", "0.4ms", "1ms"])
def test_free_interval_matches_a_tight_integration(span):
    """A salient motor at speed with a 40 N m load, a sinusoid and both speed terms over
    one interval at 25 rad/s (ω_r = 600 rad/s): the collocation of (S1) against solve_ivp
    (DOP853, rtol 1e-13), to 5e-9 of each state's scale (10 A, 25 rad/s, 1 rad). Measured
    4e-14 (0.1 ms), 4.7e-10 (0.4 ms, ``h ρ`` = 0.32), 2.5e-9 (1 ms, two steps at 0.40): the
    collocation's local error ~(h ρ)^6, a 66-fold drop at half the step."""
    load = LoadTorque(T_0=40.0, A=3.0, f=37.0, phi=0.4, b_1=0.3, b_2=0.02)
    sim = SimulationParams(integrator="exact")
    p, steps, _ = _record(IPM, sim, load)
    x0 = dict(i_d=-3.0, i_q=6.0, w_m=25.0, theta_e=0.3)
    v_ab = (260.0, -180.0)
    got = _interval(p, steps, initial_state(**x0), span, v_ab, t=0.02)
    sol = solve_ivp(
        _dq_rhs(IPM, v_ab, lambda t, w: float(load(t, w))),
        (0.02, 0.02 + span),
        [x0[f] for f in FIELDS],
        method="DOP853",
        rtol=1e-13,
        atol=1e-15,
    )
    want = sol.y[:, -1]
    assert np.hypot(want[0], want[1]) > 5.0 and abs(want[2] - x0["w_m"]) > 1e-3
    for j, f in enumerate(FIELDS):
        assert got[f] == pytest.approx(want[j], abs=5e-9 * (10.0, 10.0, 25.0, 1.0)[j]), f


def test_rotor_frame_path_on_a_surface_motor_is_the_stationary_frame_one():
    """Both closed forms hold for ``L_d = L_q``: over a 2 ms sequence of intervals with a
    load step the rotor-frame path (forced) and exact.py agree: the state to 1e-11
    relative, the energy integrals (both by the Gauss quadrature of their own node values)
    to 1e-10 (measured 1.7e-11 on ``E_R``)."""
    load = LoadTorque(T_0=5.0, steps=((0.0011, 25.0),), b_1=0.2)
    sim = SimulationParams(integrator="exact")
    a_p, steps, a_s = _record(MotorParams(), sim, load)
    b_p, _, b_s = _record(MotorParams(), sim, load, force_dq=True)
    assert a_s.exact and b_s.exact_dq
    xa = initial_state(i_d=0.5, i_q=3.0, w_m=12.0, theta_e=1.0)
    xb = xa.copy()
    rng = np.random.default_rng(3)
    t = 0.0
    for _ in range(20):
        span = float(rng.uniform(1e-5, 2e-4))
        v_ab = tuple(rng.uniform(-300.0, 300.0, 2))
        _interval(a_p, steps, xa, span, v_ab, t)
        _interval(b_p, steps, xb, span, v_ab, t)
        t += span
    for f in FIELDS:
        assert xb[0][f] == pytest.approx(xa[0][f], rel=1e-11, abs=1e-12), f
    for f in ("E_in", "E_R", "E_B", "E_L"):
        assert xb[0][f] == pytest.approx(xa[0][f], rel=1e-10), f
    assert xa[0]["E_in"] > 0.1


def test_two_mass_interval_matches_a_tight_integration():
    """A salient motor on a stiff elastic shaft (ω_res ≈ 1900 rad/s: several steps per
    interval by the shaft's bound) over 0.5 ms with a twist and a slip at the start:
    against solve_ivp at rtol 1e-13, to 1e-10 of each state's scale."""
    m = SalientMotorParams(L_d=30e-3, L_q=50e-3, J=0.1066)
    sh = MechanicsParams(J_L=0.05, K_sh=1.2e5, D_sh=2.0, B_L=0.01)
    load = LoadTorque(T_0=10.0, A=2.0, f=50.0, b_1=0.1)
    p, steps, solver = _record(m, SimulationParams(integrator="exact"), load, sh)
    assert solver.exact_dq
    x0 = initial_state(i_d=-1.0, i_q=5.0, w_m=20.0, theta_e=0.2, w_L=19.0, theta_sh=2e-4)
    v_ab = (200.0, 150.0)
    span = 5e-4
    got = _interval(p, steps, x0.copy(), span, v_ab)

    def rhs(t, y):
        i_d, i_q, wM, th, wL, tw = y
        v_d, v_q = park(v_ab[0], v_ab[1], th)
        w_r = m.n_p * wM
        T_e = 1.5 * m.n_p * (m.lambda_m * i_q + (m.L_d - m.L_q) * i_d * i_q)
        T_sh = sh.K_sh * tw + sh.D_sh * (wM - wL)
        return [
            (v_d - m.R * i_d + w_r * m.L_q * i_q) / m.L_d,
            (v_q - m.R * i_q - w_r * m.L_d * i_d - w_r * m.lambda_m) / m.L_q,
            (T_e - T_sh - m.B_m * wM) / m.J,
            w_r,
            (T_sh - float(load(t, wL)) - sh.B_L * wL) / sh.J_L,
            wM - wL,
        ]

    names = (*FIELDS, "w_L", "theta_sh")
    y0 = [x0[0][f] for f in names]
    want = solve_ivp(rhs, (0.0, span), y0, method="DOP853", rtol=1e-13, atol=1e-16).y[:, -1]
    scale = (5.0, 5.0, 1.0, 1.0, 1.0, 1e-3)
    for j, f in enumerate(names):
        assert got[f] == pytest.approx(want[j], abs=1e-10 * scale[j]), f
    assert abs(want[4] - 19.0) > 1e-2  # the shaft did move the load side


def test_steps_follow_the_rate_and_the_phase_bounds():
    """One step while ``h ρ ≤ 0.4`` and the phase bound hold; more as the speed or the
    force grows; capped for a non-finite state."""
    m = exact_dq.motor_constants(records.motor_record(IPM))
    rho = math.hypot(IPM.R / IPM.L_d, 24 * 10.0)
    h1 = 0.4 / rho
    assert exact_nodes.n_steps(0.99 * h1, m, 24 * 10.0, 0.0, 1.0, 0.0)[0] == 1
    assert exact_nodes.n_steps(2.5 * h1, m, 24 * 10.0, 0.0, 1.0, 0.0)[0] == 3
    assert exact_nodes.n_steps(1e-4, m, 0.0, 1e9, 1.0, 0.0)[0] > 1
    assert exact_nodes.n_steps(1e-4, m, math.nan, 0.0, 1.0, 0.0)[0] == exact_dq.N_STEP_MAX
