"""The exact interval integrator (``integrator = "exact"``, :mod:`pmsmlab.plant.exact`)
against tighter solutions, against RK4 at a small step, and its fallbacks and settings.

The 1e-6 exactness tests, the power balance and the locked-rotor closed form run with both
integrators in ``tests/plant/test_exactness.py``.
"""

import math

import numpy as np
import pytest
from reference import reference_run

from pmsmlab.control.open_loop import OpenLoop
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import Scenario, tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError
from pmsmlab.params import (
    InverterParams,
    MechanicsParams,
    MotorParams,
    SalientMotorParams,
    SimulationParams,
)
from pmsmlab.params.simulation import INTEGRATOR_ENV
from pmsmlab.plant import exact
from pmsmlab.plant.load import LoadTorque

MOTOR, INV = MotorParams(), InverterParams()
V_DQ = (0.0, 100.0)


def _err(res, ref):
    """Largest error of i_d, i_q, w_m as a fraction of the reference's range."""
    return [
        float(np.max(np.abs(getattr(res, n) - ref[:, j])) / np.ptp(ref[:, j]))
        for j, n in enumerate(("i_d", "i_q", "w_m"))
    ]


def test_collocation_constants_are_the_gauss_legendre_ones():
    """Nodes, weights and the Butcher matrix of the 3-stage Gauss method (order 6)."""
    r = math.sqrt(15.0)
    assert (exact.C1, exact.C2, exact.C3) == pytest.approx((0.5 - r / 10, 0.5, 0.5 + r / 10))
    assert (exact.W1, exact.W2, exact.W3) == pytest.approx((5 / 18, 4 / 9, 5 / 18))
    A = np.array(
        [
            [5 / 36, 2 / 9 - r / 15, 5 / 36 - r / 30],
            [5 / 36 + r / 24, 2 / 9, 5 / 36 - r / 24],
            [5 / 36 + r / 30, 2 / 9 + r / 15, 5 / 36],
        ]
    )
    np.testing.assert_allclose(exact.A_GL, A, rtol=0, atol=1e-15)
    # Ā integrates (c_k − y) against the basis: exact for y^0, y^1, y^2 → c_k^2/2, c_k^3/6, …
    c = np.array([exact.C1, exact.C2, exact.C3])
    for q in range(3):
        want = c ** (q + 2) / ((q + 1) * (q + 2))
        np.testing.assert_allclose(exact.AB_GL @ c**q, want, rtol=0, atol=1e-15)


@pytest.mark.slow
@pytest.mark.parametrize("modulation", ["switched", "average"])
def test_exact_matches_a_tighter_reference_with_every_load_term(modulation):
    """0.4 s from rest with load steps, a sinusoid and both speed terms: solve_ivp at rtol
    1e-12. The exact integrator is asserted to 1e-9 of range (it reaches ~1e-11); RK4 at
    the default h_max is only required to keep its 1e-6 (it reaches ~1e-8)."""
    load = LoadTorque(
        T_0=2.0, steps=((0.15, 20.0), (0.3, 8.0)), A=3.0, f=37.0, phi=0.4, b_1=0.3, b_2=0.02
    )
    sc = Scenario(name="loads", t_end=0.4, load=load)
    ref = reference_run(
        MOTOR,
        INV,
        V_DQ,
        lambda t, w: float(load(t, w)),
        400,
        switched=modulation == "switched",
        rtol=1e-12,
    )
    errors = {}
    for integrator in ("rk4", "exact"):
        sim = SimulationParams(modulation=modulation, integrator=integrator)
        errors[integrator] = _err(simulate(OpenLoop(*V_DQ), sc, sim=sim), ref)
    assert max(errors["exact"]) < 1e-9, errors
    assert max(errors["rk4"]) < 1e-6, errors


@pytest.mark.parametrize("controller", ["pi-1", "mpc-1"])
@pytest.mark.parametrize("modulation", ["switched", "average"])
def test_closed_loop_agrees_with_rk4_at_a_small_step(controller, modulation):
    """The tracking run in closed loop: exact against RK4 at h_max = 5 µs (whose own error
    is ~1e-10 of range); measured 1e-12 to 1.3e-10, asserted 1e-9."""
    sc = tracking(t_end=1.5, T_1=20.0, T_2=30.0)
    fine = simulate(
        make_controller(controller),
        sc,
        sim=SimulationParams(modulation=modulation, h_max=5e-6, integrator="rk4"),
    )
    res = simulate(
        make_controller(controller),
        sc,
        sim=SimulationParams(modulation=modulation, integrator="exact"),
    )
    for name in ("i_d", "i_q", "w_m"):
        a, b = getattr(res, name), getattr(fine, name)
        assert np.max(np.abs(a - b)) < 1e-9 * np.ptp(b), name


def test_locked_rotor_at_speed_is_the_rotating_rl_response():
    """ω_m held at 10 rad/s (average modulation): each period an RL circuit driven by
    ``v − ω_r λ_m e^{jθ}`` with θ linear in time, whose solution is (E2) — checked against
    solve_ivp of the dq model at rtol 1e-12."""
    from scipy.integrate import solve_ivp

    w_m = 10.0
    n = 30
    sc = Scenario(name="locked", t_end=n * INV.T_s)
    from pmsmlab.plant.state import initial_state

    res = simulate(
        OpenLoop(*V_DQ),
        sc,
        sim=SimulationParams(modulation="average", lock_rotor=True, integrator="exact"),
        x0=initial_state(w_m=w_m),
    )
    R, L, lam, n_p = MOTOR.R, MOTOR.L_e, MOTOR.lambda_m, MOTOR.n_p
    w_r = n_p * w_m

    def rhs(t, y, v_al, v_be):
        i_al, i_be = y
        th = w_r * t
        return [
            (v_al - R * i_al - w_r * lam * math.cos(th)) / L,
            (v_be - R * i_be - w_r * lam * math.sin(th)) / L,
        ]

    from pmsmlab.plant.transforms import inverse_park, park

    y = np.zeros(2)
    want = []
    for k in range(n):
        th = w_r * k * INV.T_s
        want.append(park(y[0], y[1], th))
        v_al, v_be = inverse_park(*V_DQ, th + 0.5 * w_r * INV.T_s)
        sol = solve_ivp(
            rhs,
            (k * INV.T_s, (k + 1) * INV.T_s),
            y,
            method="DOP853",
            rtol=1e-12,
            atol=1e-14,
            args=(v_al, v_be),
        )
        y = sol.y[:, -1]
    want = np.array(want)
    np.testing.assert_allclose(res.i_d, want[:, 0], rtol=0, atol=1e-10)
    np.testing.assert_allclose(res.i_q, want[:, 1], rtol=0, atol=1e-10)
    assert np.all(res.w_m == w_m)


#: The plants beyond the paper's: a salient motor, a two-mass shaft, dead time with device
#: drops (and both of the first on one drive).
EFFECTS = {
    "salient": {"motor": SalientMotorParams(L_d=30e-3, L_q=50e-3)},
    "two-mass": {
        "motor": MotorParams(J=0.1066),
        "mechanics": MechanicsParams(J_L=0.05, K_sh=500.0, D_sh=0.05),
    },
    "dead-time": {"inverter": InverterParams(dead_time=2e-6, V_0=1.0, r_on=0.1)},
    "salient+two-mass": {
        "motor": SalientMotorParams(L_d=30e-3, L_q=50e-3, J=0.1066),
        "mechanics": MechanicsParams(J_L=0.05, K_sh=2e4, D_sh=0.5),
    },
}


@pytest.mark.slow
@pytest.mark.parametrize("modulation", ["switched", "average"])
@pytest.mark.parametrize("effect", list(EFFECTS))
def test_every_plant_agrees_with_rk4_at_a_small_step(effect, modulation):
    """PI-1 closed loop, 1.5 s of tracking, on each plant beyond the paper's: the exact
    integrator (rotor-frame closed form and collocation, or the surface motor's through the
    dead-time intervals) against RK4 at h_max = 5 µs, within 1e-8 of range. Measured
    (largest of i_d, i_q, w_m): salient 3.6e-11 switched, 3.2e-10 average; two-mass 1.0e-11,
    3.3e-11; dead time 1.5e-11, 1.2e-10."""
    kw = EFFECTS[effect]
    sc = tracking(t_end=1.5, T_1=20.0, T_2=30.0)
    ctrl_kw = {"inverter": kw["inverter"]} if "inverter" in kw else {}
    fine = simulate(
        make_controller("pi-1", **ctrl_kw),
        sc,
        sim=SimulationParams(modulation=modulation, integrator="rk4", h_max=5e-6),
        **kw,
    )
    res = simulate(
        make_controller("pi-1", **ctrl_kw),
        sc,
        sim=SimulationParams(modulation=modulation, integrator="exact"),
        **kw,
    )
    names = ("i_d", "i_q", "w_m") + (("w_L",) if "mechanics" in kw else ())
    for name in names:
        a, b = getattr(res, name), getattr(fine, name)
        assert np.max(np.abs(a - b)) < 1e-8 * np.ptp(b), name
        assert not np.array_equal(a, b)  # a different integrator did run


@pytest.mark.parametrize("effect", ["salient", "two-mass", "salient+two-mass"])
def test_exact_selects_the_rotor_frame_closed_form(effect):
    """``integrator = "exact"`` on a salient motor or a two-mass shaft takes the rotor-frame
    closed form (the record's ``exact_dq``); the surface motor on a rigid shaft the
    stationary-frame one (``exact``); RK4 neither; on a dynamometer ``exact`` takes the
    rotor-frame closed form with the imposed speed, ``rk4`` stays RK4."""
    from pmsmlab.plant import records
    from pmsmlab.plant.dynamometer import Dynamometer

    kw = EFFECTS[effect]
    rec = LoadTorque().packed()[0]

    def solver(integrator, motor=None, mechanics=None, dyno=None):
        r = records.plant_record(
            motor or MOTOR, INV, SimulationParams(integrator=integrator), rec, mechanics, dyno=dyno
        )
        return r.solver.exact, r.solver.exact_dq

    assert solver("exact", kw["motor"], kw.get("mechanics")) == (False, True)
    assert solver("rk4", kw["motor"], kw.get("mechanics")) == (False, False)
    assert solver("exact") == (True, False)
    assert solver("exact", kw["motor"], dyno=Dynamometer.constant(10.0).record()) == (False, True)
    assert solver("rk4", kw["motor"], dyno=Dynamometer.constant(10.0).record()) == (False, False)


@pytest.mark.parametrize("effect", ["paper", "salient", "two-mass"])
def test_python_callable_load_reaches_the_exact_integrator(effect):
    """The interpreted kernel binds a Python load into the exact integrator too (both
    closed forms): a callable ``b_1 ω`` gives the built-in ``b_1`` term's run."""
    kw = EFFECTS.get(effect, {})
    sim = SimulationParams(modulation="switched", integrator="exact")
    built_in = Scenario(name="b", t_end=0.03, load=LoadTorque(T_0=1.0, b_1=0.4))
    func = Scenario(name="f", t_end=0.03, load=LoadTorque(T_0=1.0, func=lambda t, w: 0.4 * w))
    a = simulate(OpenLoop(*V_DQ), built_in, sim=sim, **kw)
    b = simulate(OpenLoop(*V_DQ), func, sim=sim, **kw)
    assert np.max(np.abs(a.w_m)) > 0.5
    np.testing.assert_allclose(b.w_m, a.w_m, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.i_q, a.i_q, rtol=0, atol=1e-10)


def test_integrator_setting_is_validated(monkeypatch):
    with pytest.raises(ParameterError, match="simulation.integrator"):
        SimulationParams(integrator="euler")
    monkeypatch.setenv(INTEGRATOR_ENV, "exact")
    assert SimulationParams().integrator == "exact"
    monkeypatch.setenv(INTEGRATOR_ENV, "rk5")
    with pytest.raises(ParameterError, match="simulation.integrator"):
        SimulationParams()
    monkeypatch.delenv(INTEGRATOR_ENV)
    assert SimulationParams().integrator == "exact"


def test_cli_integrator_option(tmp_path, capsys):
    """``--integrator exact`` reaches the run's record; a bad value is one line, exit 2."""
    import json

    from pmsmlab.cli.main import main

    out = tmp_path / "run"
    args = ["simulate", "--controller", "pi-1", "--t-end", "0.05", "--no-plot"]
    assert main([*args, "--integrator", "exact", "--out", str(out)]) == 0
    record = json.loads((out / "simulation.json").read_text())
    assert record["simulation"]["integrator"] == "exact"
    with pytest.raises(SystemExit) as exc:
        main([*args, "--integrator", "euler", "--out", str(tmp_path / "bad")])
    assert exc.value.code == 2
    assert "--integrator" in capsys.readouterr().err


@pytest.mark.parametrize("effect", ["paper", "salient", "two-mass"])
@pytest.mark.parametrize("i_q", [1e20, math.inf])
def test_absurd_state_trips_without_stalling(i_q, effect):
    """The step count grows with the current (the speed-change phase bound): it is capped,
    so a state far beyond the trip (or not finite) ends the run at once as for RK4, with
    either closed form."""
    from pmsmlab.errors import SimulationDiverged
    from pmsmlab.plant.state import initial_state

    sc = Scenario(name="s", t_end=0.01)
    with pytest.raises(SimulationDiverged) as exc:
        simulate(
            OpenLoop(*V_DQ),
            sc,
            sim=SimulationParams(integrator="exact"),
            x0=initial_state(i_q=i_q),
            **EFFECTS.get(effect, {}),
        )
    assert exc.value.result.t.size == 1


def test_linearized_second_pass_equals_the_full_pass():
    """Pass 2 is linearized at pass 1 in the compiled kernel; the interpreted kernel with a
    Python load (here zero) evaluates it in full. With the speed terms, a sinusoid and load
    steps (where the linearization carries the most: ∂T_L/∂ω and ∂T_e/∂θ), the two agree
    to rounding (measured 5e-14 to 9e-14 of range), and the linearized run keeps 1e-9 against
    solve_ivp (test_exact_matches_a_tighter_reference_with_every_load_term)."""
    kw = dict(T_0=2.0, steps=((0.05, 20.0), (0.1, 8.0)), A=3.0, f=37.0, phi=0.4, b_1=0.3, b_2=0.02)
    sim = SimulationParams(modulation="switched", integrator="exact")
    lin = simulate(OpenLoop(*V_DQ), Scenario(name="l", t_end=0.15, load=LoadTorque(**kw)), sim=sim)
    full = simulate(
        OpenLoop(*V_DQ),
        Scenario(name="f", t_end=0.15, load=LoadTorque(**kw, func=lambda t, w: 0.0)),
        sim=sim,
    )
    assert np.ptp(lin.w_m) > 1.0
    for name in ("i_d", "i_q", "w_m"):
        a, b = getattr(lin, name), getattr(full, name)
        assert np.max(np.abs(a - b)) < 1e-12 * np.ptp(b), name
