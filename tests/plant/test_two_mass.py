"""Two-mass mechanics: shaft between motor and load (docs/model.md, "Two-mass mechanics")."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pmsmlab.control.open_loop import OpenLoop
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import Scenario, tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.params import (
    InverterParams,
    MechanicsParams,
    MotorParams,
    SalientMotorParams,
    SimulationParams,
)
from pmsmlab.plant.load import LoadTorque
from pmsmlab.plant.state import initial_state
from pmsmlab.plant.svm import switching_intervals

INV = InverterParams()
MOTOR = SalientMotorParams(L_d=30e-3, L_q=50e-3, J=0.1)
SHAFT = MechanicsParams(J_L=0.05, B_L=0.01, K_sh=500.0, D_sh=0.2)
LOAD = LoadTorque.step_profile([(0.15, 12.0), (0.35, -6.0)], T_0=3.0)


def _zero_crossings(t, y):
    """Times where ``y`` changes sign (linear interpolation)."""
    s = np.signbit(y)
    idx = np.nonzero(s[1:] != s[:-1])[0]
    return t[idx] - y[idx] * (t[idx + 1] - t[idx]) / (y[idx + 1] - y[idx])


def _frequency(t, y):
    """Angular frequency (rad/s) of an oscillation from the mean spacing of its zero
    crossings."""
    z = _zero_crossings(t, y)
    return math.pi / np.mean(np.diff(z))


def two_mass_rhs(t, y, v_al, v_be, m, sh, T_L):
    """Independent right-hand side: stationary-frame flux linkages ``ψ_αβ`` as electrical
    state, the two inertias with their own angles ``θ_M, θ_L`` (mechanical)."""
    psi_a, psi_b, w_M, w_L, th_M, th_L, th_e = y
    s, c = math.sin(th_e), math.cos(th_e)
    psi_d, psi_q = psi_a * s - psi_b * c, psi_a * c + psi_b * s
    i_d, i_q = (psi_d - m.lambda_m) / m.L_d, psi_q / m.L_q
    i_a, i_b = i_d * s + i_q * c, -i_d * c + i_q * s
    T_e = 1.5 * m.n_p * (psi_a * i_b - psi_b * i_a)
    T_sh = sh.K_sh * (th_M - th_L) + sh.D_sh * (w_M - w_L)
    return [
        v_al - m.R * i_a,
        v_be - m.R * i_b,
        (T_e - T_sh - m.B_m * w_M) / m.J,
        (T_sh - T_L(t, w_L) - sh.B_L * w_L) / sh.J_L,
        w_M,
        w_L,
        m.n_p * w_M,
    ]


def reference(m, sh, v_dq, n):
    T_s = INV.T_s
    y = np.array([m.lambda_m * 0.0, -m.lambda_m, 0, 0, 0, 0, 0], dtype=float)
    out = np.zeros((n, 4))
    dt, v_ab = np.zeros(7), np.zeros((7, 2))
    for k in range(n):
        s, c = math.sin(y[6]), math.cos(y[6])
        psi_d, psi_q = y[0] * s - y[1] * c, y[0] * c + y[1] * s
        out[k] = (psi_d - m.lambda_m) / m.L_d, psi_q / m.L_q, y[2], y[3]
        th = y[6] + 0.5 * m.n_p * y[2] * T_s
        v_al = v_dq[0] * math.sin(th) + v_dq[1] * math.cos(th)
        v_be = -v_dq[0] * math.cos(th) + v_dq[1] * math.sin(th)
        switching_intervals(v_al, v_be, INV.V_dc, T_s, dt, v_ab)
        t = k * T_s
        for i in range(7):
            if dt[i] > 0:
                sol = solve_ivp(
                    two_mass_rhs,
                    (t, t + dt[i]),
                    y,
                    method="DOP853",
                    rtol=1e-10,
                    atol=1e-12,
                    args=(v_ab[i, 0], v_ab[i, 1], m, sh, lambda t_, w: float(LOAD(t_, w))),
                )
                y = sol.y[:, -1]
                t += dt[i]
    return out


@pytest.fixture(scope="module", params=["rk4", "exact"])
def open_loop_run(request):
    """The open-loop two-mass run with each interval integrator (the exact one by
    :mod:`pmsmlab.plant.exact_two_mass`)."""
    n = 500
    sc = Scenario(name="shaft", t_end=n * INV.T_s, load=LOAD)
    sim = SimulationParams(integrator=request.param)
    return simulate(OpenLoop(-30.0, 110.0), sc, motor=MOTOR, mechanics=SHAFT, sim=sim)


@pytest.mark.slow
def test_two_mass_switched_matches_solve_ivp(open_loop_run):
    """0.5 s, IPMSM on an elastic shaft, load steps on the load side, switched SVM: solve_ivp
    (DOP853, rtol 1e-10, one call per switching interval) on the independent model."""
    res = open_loop_run
    ref = reference(MOTOR, SHAFT, (-30.0, 110.0), res.t.size)
    for j, got in enumerate((res.i_d, res.i_q, res.w_m, res.w_L)):
        err = np.max(np.abs(got - ref[:, j])) / np.ptp(ref[:, j])
        assert err < 1e-6, (j, err)
    assert np.max(np.abs(res.w_m - res.w_L)) > 0.1  # the shaft does twist


def test_two_mass_power_balance_closes(open_loop_run):
    x = open_loop_run.snapshot.x[0]
    stored = (
        0.75 * (MOTOR.L_d * x["i_d"] ** 2 + MOTOR.L_q * x["i_q"] ** 2)
        + 0.5 * MOTOR.J * x["w_m"] ** 2
        + 0.5 * SHAFT.J_L * x["w_L"] ** 2
        + 0.5 * SHAFT.K_sh * x["theta_sh"] ** 2
    )
    residual = x["E_in"] - (x["E_R"] + x["E_B"] + x["E_L"] + x["E_D"] + stored)
    assert x["E_in"] > 100.0 and x["E_D"] > 0.0
    assert abs(residual) < 1e-6 * x["E_in"]


def test_locked_motor_side_rings_at_the_anti_resonance():
    """Motor side held still, shaft twisted: the load oscillates at sqrt(K_sh/J_L)."""
    sh = MechanicsParams(J_L=0.05, K_sh=500.0)
    sc = Scenario(name="ring", t_end=0.5)
    res = simulate(
        OpenLoop(0.0, 0.0),
        sc,
        motor=MOTOR,
        mechanics=sh,
        sim=SimulationParams(lock_rotor=True),
        x0=initial_state(theta_sh=0.01),
    )
    w = _frequency(res.t, res.w_L)
    assert w == pytest.approx(sh.resonances(MOTOR.J)[0], rel=0.02)
    assert np.all(res.w_m == 0.0)


def test_free_unpowered_pair_rings_at_the_resonance():
    """No motor torque (negligible magnet, zero voltage), no friction, shaft twisted: the
    pair rings at sqrt(K_sh (J_M + J_L)/(J_M J_L)); the momentum J_M ω_M + J_L ω_L stays
    zero."""
    m = MotorParams(k_e=1e-9, J=0.1, B_m=0.0)
    sh = MechanicsParams(J_L=0.05, K_sh=500.0)
    res = simulate(
        OpenLoop(0.0, 0.0),
        Scenario(name="ring", t_end=0.5),
        motor=m,
        mechanics=sh,
        x0=initial_state(theta_sh=0.01),
    )
    w = _frequency(res.t, res.w_m - res.w_L)
    assert w == pytest.approx(sh.resonances(m.J)[1], rel=0.02)
    momentum = m.J * res.w_m + sh.J_L * res.w_L
    assert np.max(np.abs(momentum)) < 1e-9 * np.max(np.abs(sh.J_L * res.w_L))


def test_stiff_shaft_tends_to_the_rigid_run():
    """K_sh → ∞: the tracking run of PI-1 on a stiffer and stiffer shaft tends to the rigid
    run with J = J_M + J_L, B = B_M + B_L (both speeds and the current); K_sh = inf is the
    rigid run itself, bit for bit."""
    J_L, B_L = 0.05, 2e-3
    m = MotorParams(J=0.1066)  # J_M + J_L = the paper's 0.1566
    sc = tracking()
    lumped_shaft = MechanicsParams(J_L=J_L, B_L=B_L)
    design = lumped_shaft.rigid_equivalent(m)  # the controllers see one inertia
    assert design == MotorParams(J=0.1066 + J_L, B_m=MotorParams().B_m + B_L)
    ref = simulate(make_controller("pi-1", design, INV), sc, motor=design)
    lumped = simulate(make_controller("pi-1", design, INV), sc, motor=m, mechanics=lumped_shaft)
    np.testing.assert_array_equal(lumped.w_m, ref.w_m)
    assert lumped.w_L is None and ref.w_L is None
    errors = []
    for K_sh in (2e5, 2e7):
        shaft = MechanicsParams(J_L=J_L, B_L=B_L, K_sh=K_sh, D_sh=50.0)
        r = simulate(make_controller("pi-1", design, INV), sc, motor=m, mechanics=shaft)
        errors.append(
            np.array(
                [
                    np.max(np.abs(r.w_m - ref.w_m)) / np.ptp(ref.w_m),
                    np.max(np.abs(r.w_L - ref.w_m)) / np.ptp(ref.w_m),
                    np.max(np.abs(r.i_q - ref.i_q)) / np.ptp(ref.i_q),
                ]
            )
        )
    assert np.all(errors[1] < errors[0] / 3)
    assert np.all(errors[1] < [2e-4, 1e-3, 2e-4]), errors[1]


def test_tracking_csv_has_both_speeds(tmp_path):
    res = simulate(OpenLoop(0.0, 50.0), Scenario(name="s", t_end=0.05), mechanics=SHAFT)
    res.write(tmp_path, "run")
    head = (tmp_path / "run.csv").read_text().splitlines()[0].split(",")
    assert head[:4] == ["time_s", "speed_ref_rad_s", "speed_rad_s", "load_speed_rad_s"]
    assert "mechanics" in res.settings


def test_closed_loop_stiffness_of_both_sides_equals_the_prediction():
    """Stiffness sweeps of a two-mass drive: ``T_L/ω_M`` and ``T_L/ω_L`` measured (switched,
    sinestream) against the linear prediction, whose period map includes the shaft; near the
    anti-resonance sqrt(K_sh/J_L) (15.9 Hz here) the load side is softer than the motor
    side."""
    from pmsmlab.analysis.sweep import SweepSettings, run_sweep
    from pmsmlab.report.sweeps import TOL_DB, TOL_DEG, rows

    m, sh = MotorParams(J=0.1066), MechanicsParams(J_L=0.05, K_sh=500.0, D_sh=0.5)
    s = SweepSettings(kind="stiffness", frequencies=(2.0, 16.0, 40.0))
    table = rows(
        run_sweep(s, ["pi-1", "mpc-1"], motor=m, mechanics=sh, executor="serial", progress=False)
    )
    for r in table:
        assert abs(r["delta_db"]) < 0.1 * TOL_DB and abs(r["delta_deg"]) < 0.1 * TOL_DEG, r
        assert abs(r["load_delta_db"]) < 0.1 * TOL_DB, r
        assert abs(r["load_delta_deg"]) < 0.1 * TOL_DEG, r
        assert r["flag"] == ""
    at16 = {
        r["controller"]: r["stiffness_db"] - r["load_stiffness_db"]
        for r in table
        if r["frequency_hz"] == 16.0
    }
    # the stiff MPC holds the motor side and the load rings on the shaft (about 29 dB
    # apart here); the softer PI-1 lets the pair move together (about 6 dB)
    assert at16["MPC-1"] > 20.0 and at16["PI-1"] > 3.0, at16


def test_linear_model_of_a_stiff_shaft_tends_to_the_rigid_one():
    from pmsmlab.analysis.linear import linear_closed_loop

    m = MotorParams(J=0.1066)
    design = MechanicsParams(J_L=0.05).rigid_equivalent(m)
    rigid = linear_closed_loop(make_controller("pi-1", design, INV), design, INV, 10.0, 20.0)
    stiff = linear_closed_loop(
        make_controller("pi-1", design, INV),
        m,
        INV,
        10.0,
        20.0,
        MechanicsParams(J_L=0.05, K_sh=1e7, D_sh=20.0),
    )
    for f in (2.0, 10.0, 50.0):
        want = rigid.speed_per_load(f)
        assert abs(stiff.speed_per_load(f) - want) < 1e-3 * abs(want)
        assert abs(stiff.load_speed(f, load=True) - want) < 1e-3 * abs(want)


@pytest.mark.slow
def test_cli_mechanics_file(tmp_path, capsys):
    from pmsmlab.cli.main import main

    shaft = tmp_path / "shaft.toml"
    shaft.write_text("[mechanics]\nJ_L = 0.05\nK_sh = 500.0\nD_sh = 0.5\n")
    motor = tmp_path / "motor.toml"
    motor.write_text("J = 0.1066\n")
    out = tmp_path / "st"
    assert (
        main(
            [
                "stiffness",
                "--motor",
                str(motor),
                "--mechanics",
                str(shaft),
                "--controllers",
                "pi-1",
                "--points",
                "1",
                "--fmin",
                "16",
                "--serial",
                "--quiet",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    head = (out / "stiffness.csv").read_text().splitlines()[0].split(",")
    assert "load_stiffness_db" in head and "predicted_load_stiffness_db" in head
    capsys.readouterr()
    for text, needle in (
        ("[mechanics]\nJ_L = 0.05\nKsh = 5.0\n", "mechanics.Ksh: unknown key"),
        ("[mechanics]\nJ_L = 0.05\nK_sh = 0\n", "mechanics.K_sh: must be > 0"),
        ("[mechanics]\nK_sh = 50.0\n", "mechanics.J_L: must be > 0"),
    ):
        shaft.write_text(text)
        assert (
            main(
                [
                    "simulate",
                    "--mechanics",
                    str(shaft),
                    "--no-plot",
                    "--t-end",
                    "0.01",
                    "--out",
                    str(tmp_path / "s"),
                ]
            )
            == 2
        )
        err = capsys.readouterr().err.strip()
        assert needle in err and "\n" not in err


def test_bode_and_compare_carry_the_load_side(tmp_path):
    from pmsmlab.analysis.sweep import SweepSettings, run_sweep
    from pmsmlab.report.compare import compare
    from pmsmlab.report.sweeps import TOL_DB, TOL_DEG, rows

    m, sh = MotorParams(J=0.1066), MechanicsParams(J_L=0.05, K_sh=500.0, D_sh=0.5)
    table = rows(
        run_sweep(
            SweepSettings(kind="bode", frequencies=(12.0,)),
            ["mpc-1"],
            motor=m,
            mechanics=sh,
            executor="serial",
            progress=False,
        )
    )
    r = table[0]
    assert abs(r["load_delta_db"]) < 0.1 * TOL_DB and abs(r["load_delta_deg"]) < 0.1 * TOL_DEG
    assert abs(r["load_gain_db"] - r["gain_db"]) > 1.0  # the shaft shows near 15.9 Hz
    res = compare(
        ["pi-1"], Scenario(name="s", t_end=0.2), tmp_path, motor=m, mechanics=sh, formats=()
    )
    assert res.results["pi-1"].w_L is not None
    head = (tmp_path / "pi-1.csv").read_text().splitlines()[0]
    assert "load_speed_rad_s" in head


def test_callable_load_on_the_load_side_equals_the_builtin_terms():
    """The interpreted kernel (a Python callable load) runs the two-mass path too, with the
    load evaluated at the load-side speed."""
    sc_b = Scenario(name="b", t_end=0.02, load=LoadTorque(T_0=2.0, b_1=0.3))
    sc_c = Scenario(name="c", t_end=0.02, load=LoadTorque(func=lambda t, w: 2.0 + 0.3 * w))
    a = simulate(OpenLoop(0.0, 150.0), sc_b, mechanics=SHAFT)
    b = simulate(OpenLoop(0.0, 150.0), sc_c, mechanics=SHAFT)
    np.testing.assert_allclose(b.w_L, a.w_L, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b.T_L, 2.0 + 0.3 * b.w_L, rtol=1e-12)


def test_settling_waits_for_the_load_side():
    """At high frequency the load side's response is tiny while the shaft mode still rings:
    the settling stretch must cover the load side too (else its fit is off by ~1 dB)."""
    from pmsmlab.analysis.linear import linear_closed_loop

    m, sh = MotorParams(J=0.1066), MechanicsParams(J_L=0.05, K_sh=500.0, D_sh=0.5)
    design = sh.rigid_equivalent(m)
    cl = linear_closed_loop(make_controller("mpc-1", design, INV), m, INV, 5.0, 20.0, sh)
    rigid_view = linear_closed_loop(make_controller("mpc-1", design, INV), design, INV, 5.0, 20.0)
    n = cl.transient_samples(120.0, load=False)
    assert n > 3 * rigid_view.transient_samples(120.0, load=False)
    z = cl._state_phasor(120.0, load=False)
    e = -z
    for _ in range(n):
        e = cl.A @ e
    assert abs(e[3]) < 1e-3 * abs(z[3])
