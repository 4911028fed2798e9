"""The plant versus the design model: controllers designed from the nominal motor, the
plant simulated from another (--plant-motor).

The independent reference is the PMSM in the stationary αβ frame (tests/reference.py's
``rhs_alpha_beta``, not the engine's dq form), integrated by SciPy's DOP853 (rtol 1e-10)
over each control period with the period's αβ voltage held, and the cascaded PI written out
again here (forward-Euler integrators, clamping), its gains designed from the NOMINAL motor.
That is the engine's average-modulation model, so the two agree to the integrators' error:
the tolerance 1e-6 rad/s on the speed is three orders above the DOP853/RK4 error measured
in tests/plant/test_exactness.py and three below the dip changes asserted (≈0.3-0.7 rad/s).
"""

import dataclasses
import math

import numpy as np
import pytest
from reference import rhs_alpha_beta
from scipy.integrate import solve_ivp

from pmsmlab.analysis.metrics import tracking_metrics
from pmsmlab.api import make_controller, run_simulation, simulate
from pmsmlab.cli.main import main
from pmsmlab.control.pi_design import design_imc
from pmsmlab.engine.scenario_refs import resolve_scenario
from pmsmlab.params import InverterParams, MotorParams, SimulationParams

NOMINAL = MotorParams()
PLANT = dataclasses.replace(NOMINAL, J=2 * NOMINAL.J, R=1.3 * NOMINAL.R)


def _pi(e, x, kp, kit, lim):
    u = kp * e + x
    if u > lim:
        return lim, (x + kit * e if e < 0 else x)
    if u < -lim:
        return -lim, (x + kit * e if e > 0 else x)
    return u, x + kit * e


def reference_tracking(plant, design, T_s, w_ref, T_L_steps, n):
    """PI-1 (gains ``design``) on ``plant``, average modulation; speed at the samples."""
    kp_w, kit_w = design.speed.K_p, design.speed.K_i * T_s
    kp_i, kit_i = design.current.K_p, design.current.K_i * T_s
    x_w = x_d = x_q = 0.0
    y = np.zeros(4)  # i_alpha, i_beta, w_m, theta_e
    w = np.zeros(n)
    for k in range(n):
        t = k * T_s
        s, c = math.sin(y[3]), math.cos(y[3])
        i_d, i_q = y[0] * s - y[1] * c, y[0] * c + y[1] * s
        w[k] = y[2]
        i_q_ref, x_w = _pi(w_ref - y[2], x_w, kp_w, kit_w, 20.0)
        v_d, x_d = _pi(-i_d, x_d, kp_i, kit_i, 200.0)
        v_q, x_q = _pi(i_q_ref - i_q, x_q, kp_i, kit_i, 200.0)
        th = y[3] + 0.5 * plant.n_p * y[2] * T_s
        v_al = v_d * math.sin(th) + v_q * math.cos(th)
        v_be = -v_d * math.cos(th) + v_q * math.sin(th)
        T_L = 0.0
        for t_i, v in T_L_steps:  # totals from t_i on; the steps fall on period starts
            T_L = v if t >= t_i - 1e-12 else T_L
        sol = solve_ivp(
            rhs_alpha_beta,
            (t, t + T_s),
            y,
            method="DOP853",
            rtol=1e-10,
            atol=1e-12,
            args=(v_al, v_be, plant, lambda t_, w_, T=T_L: T),
        )
        y = sol.y[:, -1]
    return w


def test_equal_plant_is_the_same_run_to_the_bit(tmp_path):
    a = run_simulation("tracking", "pi-1", tmp_path / "a", plot=False)
    b = run_simulation("tracking", "pi-1", tmp_path / "b", plot=False, plant_motor=MotorParams())
    assert a[0].read_bytes() == b[0].read_bytes()
    f = tmp_path / "plant.toml"
    f.write_text("[motor]\nR = 15.5\n")
    assert (
        main(
            [
                "simulate",
                "--controller",
                "mpc-1",
                "--plant-motor",
                str(f),
                "--out",
                str(tmp_path / "c"),
                "--no-plot",
                "--t-end",
                "1.5",
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "simulate",
                "--controller",
                "mpc-1",
                "--out",
                str(tmp_path / "d"),
                "--no-plot",
                "--t-end",
                "1.5",
            ]
        )
        == 0
    )
    assert (tmp_path / "c" / "simulation.csv").read_bytes() == (
        tmp_path / "d" / "simulation.csv"
    ).read_bytes()


@pytest.mark.slow
def test_mismatched_plant_dips_move_the_right_way_and_match_a_reference(tmp_path):
    sc = resolve_scenario("tracking")
    nominal = simulate(make_controller("pi-1", NOMINAL), sc, NOMINAL)
    drifted = simulate(make_controller("pi-1", NOMINAL), sc, PLANT)
    assert np.max(np.abs(drifted.w_m - nominal.w_m)) > 0.1
    m0, m1 = (tracking_metrics(r, sc.events) for r in (nominal, drifted))
    assert len(m0.dips_rad_s) == 2
    for d0, d1 in zip(m0.dips_rad_s, m1.dips_rad_s, strict=True):
        assert d1 < d0 - 0.1  # twice the inertia: a smaller dip (1.12 vs 1.34 rad/s at 1 s)
    # the design model is the nominal one: the gains do not follow the plant
    assert drifted.settings["controller"] == nominal.settings["controller"]
    assert drifted.settings["motor"]["J"] == PLANT.J

    avg = SimulationParams(modulation="average")
    engine = simulate(make_controller("pi-1", NOMINAL), sc, PLANT, sim=avg)
    T_s = InverterParams().T_s
    design = design_imc(NOMINAL, w_ci=628.0, w_cw=62.8, w_z_factor=6000.0, T_s=T_s)
    ref = reference_tracking(PLANT, design, T_s, 10.0, [(1.0, 20.0), (2.0, 30.0)], engine.t.size)
    assert np.max(np.abs(engine.w_m - ref)) < 1e-6
