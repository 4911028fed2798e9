"""MTPA and the controllers on an interior PMSM (docs/model.md, "Interior PMSM")."""

import json
import math

import numpy as np
import pytest

from pmsmlab.analysis.linear import linear_closed_loop, operating_point
from pmsmlab.analysis.sweep import SweepSettings, run_sweep
from pmsmlab.cli.main import main
from pmsmlab.control.mpc import mpc_coefficients
from pmsmlab.control.mpc_increment import first_increment
from pmsmlab.control.mpc_model import (
    augmented_model,
    discrete_model_dq,
    mpc_gain,
    prediction_matrices,
)
from pmsmlab.control.mtpa import mtpa_currents, mtpa_gains, mtpa_i_d, torque
from pmsmlab.control.pi_design import design_imc, design_table
from pmsmlab.control.registry import make_controller
from pmsmlab.control.settings import MPCSettings
from pmsmlab.engine.scenario import Scenario, SpeedReference
from pmsmlab.engine.simulate import simulate
from pmsmlab.packed import pack
from pmsmlab.params import InverterParams, MotorParams, SalientMotorParams
from pmsmlab.plant.load import LoadTorque
from pmsmlab.report.sweeps import TOL_DB, TOL_DEG, rows

IPM = SalientMotorParams(L_d=30e-3, L_q=50e-3)
LAM, DL = IPM.lambda_m, IPM.L_q - IPM.L_d


@pytest.mark.parametrize("i_q", [1e-4, 0.3, 3.6, 12.0, -7.0])
def test_mtpa_i_d_is_the_closed_form(i_q):
    a = LAM / (2 * DL)
    assert mtpa_i_d(i_q, LAM, DL) == pytest.approx(
        a - math.sqrt(a * a + i_q * i_q), rel=1e-9, abs=1e-15
    )


@pytest.mark.parametrize("amps", [2.0, 8.0, 25.0])
def test_mtpa_is_the_brute_force_maximum_of_torque_per_ampere(amps):
    """On the circle |i| = amps, the angle of largest torque (1e6-point grid, then the
    parabola through the best three) gives the closed form's i_d."""
    beta = np.linspace(0.0, math.pi, 1_000_001)  # current angle from the d axis
    i_d, i_q = amps * np.cos(beta), amps * np.sin(beta)
    T = 1.5 * IPM.n_p * (LAM * i_q + (IPM.L_d - IPM.L_q) * i_d * i_q)
    j = int(np.argmax(T))
    y0, y1, y2 = T[j - 1], T[j], T[j + 1]
    h = beta[1] - beta[0]
    b = beta[j] + 0.5 * h * (y0 - y2) / (y0 - 2 * y1 + y2)
    best_d, best_q = amps * math.cos(b), amps * math.sin(b)
    assert best_d == pytest.approx(mtpa_i_d(best_q, LAM, DL), abs=1e-7 * amps)
    assert best_d < 0.0


def test_torque_demand_maps_onto_the_curve():
    for T_ref in (0.5, 20.0, 30.0, 150.0, -30.0):
        i_d, i_q = mtpa_currents(T_ref, IPM)
        assert torque(i_d, i_q, IPM) == pytest.approx(T_ref, rel=1e-13)
        assert i_d == pytest.approx(mtpa_i_d(i_q, LAM, DL), rel=1e-15)
        assert abs(i_q) < abs(T_ref) / (1.5 * IPM.k_e)  # reluctance torque helps
    assert mtpa_currents(30.0, MotorParams()) == (0.0, 30.0 / (1.5 * 5.6 / 24 * 24))

    # the small-signal slopes against central differences of the map
    u, h = 3.0, 1e-6  # torque demand as the surface motor's q current (A)
    hi = mtpa_currents(1.5 * IPM.k_e * (u + h), IPM)
    lo = mtpa_currents(1.5 * IPM.k_e * (u - h), IPM)
    c_d, c_q = mtpa_gains(mtpa_currents(1.5 * IPM.k_e * u, IPM)[1], IPM)
    assert c_q == pytest.approx((hi[1] - lo[1]) / (2 * h), rel=1e-6)
    assert c_d == pytest.approx((hi[0] - lo[0]) / (2 * h), rel=1e-6)
    assert c_d < 0 < c_q < 1


def test_current_pis_are_designed_per_axis():
    d = design_imc(IPM)
    assert d.current.K_p == pytest.approx(628.0 * 30e-3)
    assert d.current_q.K_p == pytest.approx(628.0 * 50e-3)
    assert d.current.K_i == d.current_q.K_i == pytest.approx(628.0 * IPM.R)
    assert [r["loop"] for r in design_table(d)] == ["speed", "current_d", "current_q"]
    assert design_imc(MotorParams()).current_q is None


def test_tune_prints_per_axis_gains(tmp_path, capsys):
    f = tmp_path / "ipm.toml"
    f.write_text("[motor]\nL_d = 0.03\nL_q = 0.05\n")
    assert main(["tune", "--motor", str(f), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["PI_current_d"]["K_p"] == pytest.approx(18.84)
    assert out["PI_current_q"]["K_p"] == pytest.approx(31.4)
    f.write_text("[motor]\nL = 0.08\nL_q = 0.05\n")
    assert main(["tune", "--motor", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "motor.L_q: gives the saliency form" in err


def test_mpc_increment_equals_the_matrix_form_with_saliency():
    """The fused increment with L_d != L_q and the torque linearized at (i_d, i_q) equals
    eq. (19) built from :func:`discrete_model_dq`."""
    rng = np.random.default_rng(3)
    N, M, T_s = 8, 2, 1e-3
    settings = MPCSettings(N=N, M=M, lam_id=1.0, lam_w=0.1, gam_vd=1e-5, gam_vq=2e-5)
    c = pack(mpc_coefficients(IPM, T_s, settings, preview=False))[0]
    for _ in range(5):
        w_r, i_q0 = rng.uniform(-300, 300), rng.uniform(-10, 10)
        x = rng.normal(size=5)
        Y = rng.normal(size=2 * N)
        A, B, C = augmented_model(
            *discrete_model_dq(
                w_r, IPM.R, IPM.L_d, IPM.L_q, IPM.J, IPM.B_m, IPM.k_e, IPM.n_p, T_s, x[3], i_q0
            )
        )
        H, Phi = prediction_matrices(A, B, C, N, M)
        want = (mpc_gain(H, 1.0, 0.1, 1e-5, 2e-5, N) @ (Y - Phi @ x))[:2]
        dv_d, dv_q, ok = first_increment(c, w_r, tuple(x), Y, i_q0)
        assert ok
        np.testing.assert_allclose((dv_d, dv_q), want, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("name", ["pi-1", "mpc-1"])
def test_closed_loop_settles_on_the_mtpa_point(name):
    """10 rad/s, 30 N m: both controllers hold the speed with the MTPA currents, which equal
    the linear model's operating point."""
    sc = Scenario(
        name="op", t_end=3.0, speed_ref=SpeedReference(w_0=10.0), load=LoadTorque.constant(30.0)
    )
    res = simulate(make_controller(name, IPM, InverterParams()), sc, motor=IPM)
    op = operating_point(IPM, InverterParams(), 10.0, 30.0)
    assert op.i_d == pytest.approx(mtpa_i_d(op.i_q, LAM, DL), rel=1e-12)
    assert abs(res.w_m[-1] - 10.0) < 0.05
    assert res.i_q[-1] == pytest.approx(op.i_q, abs=0.02)
    assert res.i_d[-1] == pytest.approx(op.i_d, abs=0.02)
    assert op.i_d < -0.5


def test_ipmsm_sweeps_measured_equal_predicted():
    """The linear prediction (exact period-map Jacobian with the saliency terms, MTPA in the
    controllers' models) against switched-mode sinestream measurements."""
    for kind in ("stiffness", "bode"):
        s = SweepSettings(kind=kind, frequencies=(2.0, 10.0, 60.0))
        table = rows(run_sweep(s, ["pi-1", "mpc-1"], motor=IPM, executor="serial", progress=False))
        assert len(table) == 6
        for r in table:
            assert abs(r["delta_db"]) < 0.1 * TOL_DB and abs(r["delta_deg"]) < 0.2 * TOL_DEG, r
            assert not r["limiter_active"]
    cl = linear_closed_loop(
        make_controller("pi-1", IPM, InverterParams()), IPM, InverterParams(), 10.0, 20.0
    )
    cl_spm = linear_closed_loop(
        make_controller("pi-1"), MotorParams(), InverterParams(), 10.0, 20.0
    )
    assert abs(cl.speed_per_load(60.0) - cl_spm.speed_per_load(60.0)) > 0.0


def test_delay_compensated_mpc_on_an_ipmsm_measured_equals_predicted():
    """MPC-1d (one period of computation delay) with the saliency model: the linear
    prediction, with the MTPA reference slope and the torque linearization, against
    switched-mode sweeps with the delay."""
    inv = InverterParams(delay=True)
    for kind in ("stiffness", "bode"):
        s = SweepSettings(kind=kind, frequencies=(3.0, 30.0))
        for r in rows(
            run_sweep(s, ["mpc-1d"], motor=IPM, inverter=inv, executor="serial", progress=False)
        ):
            assert abs(r["delta_db"]) < 0.1 * TOL_DB and abs(r["delta_deg"]) < 0.1 * TOL_DEG, r
            assert not r["limiter_active"]


@pytest.mark.parametrize("name", ["pi-1", "mpc-1", "mpc-2"])
def test_saliency_form_without_saliency_is_the_paper_bit_for_bit(name):
    """L_d = L_q = L_e in the saliency form: the same run as the paper's form, every sample
    equal (the MTPA, per-axis and torque-linearization paths reduce exactly)."""
    paper = MotorParams()
    same = SalientMotorParams(L_d=paper.L_e, L_q=paper.L_e)
    sc = Scenario(
        name="t",
        t_end=1.5,
        speed_ref=SpeedReference(w_0=10.0),
        load=LoadTorque.step_profile([(0.5, 20.0), (1.0, 30.0)]),
    )
    a = simulate(make_controller(name, paper, InverterParams()), sc, motor=paper)
    b = simulate(make_controller(name, same, InverterParams()), sc, motor=same)
    for attr in ("w_m", "i_d", "i_q", "v_d", "v_q"):
        np.testing.assert_array_equal(getattr(a, attr), getattr(b, attr))
