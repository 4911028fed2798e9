"""The constrained MPC in the compiled loop: DAQP's C solver called from compiled code
against :class:`daqp.Model` (the same library through its Python interface), on random QPs
and on the controller; the structures against DAQP's header; failures and their flags."""

from __future__ import annotations

import shutil
import subprocess
import warnings
from pathlib import Path

import daqp
import numpy as np
import pytest

import pmsmlab
from pmsmlab.control import daqp_c
from pmsmlab.control.base import QP_FAILED
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import large_step, tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.params import InverterParams, MotorParams

MOTOR = MotorParams()
#: DAQP's C headers, of the release the Python package is (vendored for the export).
DAQP_INCLUDE = Path(pmsmlab.__file__).parent / "export" / "daqp" / "include"

_LAYOUT_C = r"""
#include <stdio.h>
#include <stddef.h>
#include "api.h"
#define F(T, f) printf(#T " " #f " %zu\n", offsetof(T, f))
int main(void) {
    printf("DAQPProblem size %zu\n", sizeof(DAQPProblem));
    F(DAQPProblem, n); F(DAQPProblem, m); F(DAQPProblem, ms); F(DAQPProblem, H);
    F(DAQPProblem, f); F(DAQPProblem, A); F(DAQPProblem, bupper); F(DAQPProblem, blower);
    F(DAQPProblem, sense); F(DAQPProblem, break_points); F(DAQPProblem, nh);
    F(DAQPProblem, problem_type);
    printf("DAQPResult size %zu\n", sizeof(DAQPResult));
    F(DAQPResult, x); F(DAQPResult, lam); F(DAQPResult, fval); F(DAQPResult, soft_slack);
    F(DAQPResult, exitflag); F(DAQPResult, iter); F(DAQPResult, nodes);
    F(DAQPResult, solve_time); F(DAQPResult, setup_time);
    printf("DAQPSettings size %zu\n", sizeof(DAQPSettings));
    F(DAQPSettings, primal_tol); F(DAQPSettings, cycle_tol); F(DAQPSettings, iter_limit);
    F(DAQPSettings, fval_bound); F(DAQPSettings, time_limit); F(DAQPSettings, w_soft);
    F(DAQPSettings, eq_reduction); F(DAQPSettings, presolve);
    printf("DAQPWorkspace size %zu\n", sizeof(DAQPWorkspace));
    F(DAQPWorkspace, settings);
    return 0;
}
"""


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs a C compiler")
def test_structures_match_daqps_header(tmp_path) -> None:
    src = tmp_path / "layout.c"
    src.write_text(_LAYOUT_C)
    exe = tmp_path / "layout"
    subprocess.run(
        ["gcc", "-I", str(DAQP_INCLUDE), str(src), "-o", str(exe)],
        check=True,
        timeout=120,
    )
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True, timeout=60)
    dtypes = {"DAQPProblem": daqp_c.PROBLEM, "DAQPResult": daqp_c.RESULT}
    dtypes["DAQPSettings"] = daqp_c.SETTINGS
    seen = 0
    for line in out.stdout.splitlines():
        struct, field, value = line.split()
        if struct == "DAQPWorkspace":
            if field == "size":
                assert int(value) <= daqp_c.WORKSPACE_BYTES
            else:
                assert int(value) == daqp_c.SETTINGS_OFFSET
        elif field == "size":
            assert int(value) == dtypes[struct].itemsize, struct
        else:
            assert int(value) == dtypes[struct].fields[field][1], (struct, field)
        seen += 1
    assert seen == 34


def test_default_settings_are_the_python_models() -> None:
    defaults = daqp_c.default_settings()[0]
    for name, value in daqp.Model().settings.items():
        assert defaults[name] == value, name
    assert daqp_c.settings_of({"iter_limit": 3})[0]["iter_limit"] == 3


def _random_qp(rng: np.random.Generator, n: int, m_a: int, infeasible: bool):
    L = rng.normal(size=(n, n))
    H = L @ L.T + 0.1 * np.eye(n)
    f = rng.normal(size=n) * 3.0
    A = rng.normal(size=(m_a, n))
    bu = np.concatenate([rng.uniform(0.2, 2.0, n), rng.uniform(0.05, 1.0, m_a)])
    bl = np.concatenate([-rng.uniform(0.2, 2.0, n), np.full(m_a, -daqp_c.INF)])
    if infeasible:  # row 1 is minus row 0 with bounds that exclude each other
        A[1] = -A[0]
        bu[n] = -1.0
        bu[n + 1] = -1.0
    return H, f, A, bu, bl


def test_1000_random_qps_warm_and_cold_as_daqps_model() -> None:
    rng = np.random.default_rng(20261222)
    n_qp = n_failed = n_warm = 0
    for _ in range(100):  # 100 sequences of 10 QPs of one size, warm started as the MPC
        n = int(rng.integers(2, 9))
        m_a = int(rng.integers(2, 40))
        model = daqp.Model()
        problem, result, work, sense, meta = daqp_c.buffers(n + m_a)
        settings = daqp_c.default_settings()
        x, lam = np.zeros(n), np.zeros(n + m_a)
        ready = False
        for _ in range(10):
            H, f, A, bu, bl = _random_qp(rng, n, m_a, infeasible=rng.random() < 0.1)
            if ready:
                model.update(H=H, f=f, A=A, bupper=bu)
                daqp_c.update(H, f, A, bu, problem, work)
                n_warm += 1
            else:
                model.setup(H, f, A, bu, bl)
                assert daqp_c.setup(H, f, A, bu, bl, sense, settings, problem, work, meta) >= 0
            z, _, flag, info = model.solve()
            flag_c, iters_c = daqp_c.solve(x, lam, result, work)
            assert (flag_c, iters_c) == (flag, info["iterations"])
            if flag >= 1:
                np.testing.assert_allclose(x, z, rtol=0.0, atol=1e-9)
                np.testing.assert_allclose(lam, info["lam"], rtol=0.0, atol=1e-9)
            else:
                n_failed += 1
            ready = flag >= 1  # as the controller: a failure starts the next one cold
            n_qp += 1
        daqp_c.release(work, meta)
    assert n_qp == 1000 and 50 < n_failed < 200 and n_warm > 700


def _sample_state(rng: np.random.Generator, n_delay: int, x_fw: float = 0.0) -> np.ndarray:
    u = rng.uniform(-250.0, 250.0, size=2 * (n_delay + 1))
    x_prev = [rng.uniform(-15, 15), rng.uniform(-15, 15), rng.uniform(-40, 40)]
    return np.concatenate([u, x_prev, [float(rng.random() < 0.8), x_fw]])


@pytest.mark.parametrize("name, delay", [("mpc-1c", 0), ("mpc-2c", 1)])
def test_1000_random_samples_compiled_as_python(name: str, delay: int) -> None:
    """One step from a random state and sample: the Python step (daqp.Model) and the
    compiled step (DAQP's C from compiled code) give the same command and flags."""
    rng = np.random.default_rng(7 + delay)
    inv = InverterParams(delay=delay)
    py = make_controller(name, MOTOR, inv)
    cc = make_controller(name, MOTOR, inv)
    w_ref = rng.uniform(-40.0, 40.0, size=200)
    flags = set()
    for k in range(1000 // 2):
        state = _sample_state(rng, delay)
        i_d, i_q, w_m = rng.uniform(-15, 15), rng.uniform(-15, 15), rng.uniform(-40, 40)
        theta = rng.uniform(-np.pi, np.pi)
        py.set_state(state)
        cc.set_state(state)
        py.theta_e = theta
        v_py = py.step(k % 100, i_d, i_q, w_m, w_ref)
        step = cc.compiled_step()
        v_d, v_q, f = step.step(step.c, step.s, k % 100, i_d, i_q, w_m, theta, w_ref)
        step.finish()
        np.testing.assert_allclose((v_d, v_q), v_py, rtol=0.0, atol=1e-9)
        assert f == py.flags
        np.testing.assert_allclose(cc.get_state(), py.get_state(), rtol=0.0, atol=1e-9)
        flags.add(f)
    assert flags >= {0, 1, 2, 3}  # free, voltage, current and both limits seen
    assert cc.stats == py.stats


@pytest.mark.parametrize("name", ["mpc-1c", "mpc-2c"])
@pytest.mark.parametrize("delay", [0, 1])
def test_large_step_compiled_equals_python(name: str, delay: int) -> None:
    inv = InverterParams(delay=delay)
    sc = large_step()
    runs = {}
    for engine in ("python", "compiled"):
        ctrl = make_controller(name, MOTOR, inv)
        runs[engine] = (simulate(ctrl, sc, inverter=inv, engine=engine), ctrl)
    (rp, cp), (rc, c_c) = runs["python"], runs["compiled"]
    for sig in ("v_d", "v_q", "i_d", "i_q", "w_m"):
        np.testing.assert_allclose(getattr(rc, sig), getattr(rp, sig), rtol=0.0, atol=1e-9)
    assert np.array_equal(rc.flags, rp.flags)
    assert rc.settings["controller"]["qp_stats"] == rp.settings["controller"]["qp_stats"]
    assert rp.settings["controller"]["qp_stats"]["voltage_active"] > 10
    np.testing.assert_allclose(
        rc.snapshot.controller_state, rp.snapshot.controller_state, atol=1e-9
    )
    assert c_c.flags == cp.flags


@pytest.mark.parametrize("fw", ["voltage", "feedforward", "free"])
def test_field_weakening_laws_compiled_equal_python(fw: str) -> None:
    """Above the corner speed (an IPMSM of the library at 1.5x its rated speed, where
    without field weakening it ends near 225 rad/s), each law gives the same run on both
    paths."""
    from pmsmlab.params.library import load_motor

    motor = load_motor("motulator-ipmsm-2kw")
    sc = large_step(w_ref=1.5 * motor.w_rated, T_L=0.0)
    runs = {}
    for engine in ("python", "compiled"):
        ctrl = make_controller("mpc-1c", motor, fw=fw)
        runs[engine] = (simulate(ctrl, sc, motor=motor, engine=engine), ctrl)
    (rp, cp), (rc, c_c) = runs["python"], runs["compiled"]
    assert rp.w_m[-1] > 230.0  # the law acts: the speed is beyond what "off" reaches
    for sig in ("v_d", "v_q", "i_d", "i_q", "w_m"):
        np.testing.assert_allclose(getattr(rc, sig), getattr(rp, sig), rtol=0.0, atol=1e-9)
    assert np.array_equal(rc.flags, rp.flags)
    np.testing.assert_allclose(c_c.get_state(), cp.get_state(), rtol=0.0, atol=1e-9)
    assert (cp.get_state()[-1] != 0.0) == (fw == "voltage")  # the voltage law's state


def test_failed_solves_flagged_held_and_warned_as_python() -> None:
    """An iteration limit of 7 makes two thirds of the solves fail: the same samples are flagged
    QP_FAILED on both paths, the input is held, the next sample starts cold, and both warn
    once."""
    runs = {}
    for engine in ("python", "compiled"):
        ctrl = make_controller("mpc-1c", MOTOR)
        ctrl._model.settings = {"iter_limit": 7}
        with pytest.warns(RuntimeWarning, match="no optimum at sample"):
            runs[engine] = simulate(ctrl, large_step(), engine=engine)
    rp, rc = runs["python"], runs["compiled"]
    failed = (rp.flags & QP_FAILED) != 0
    assert 0 < failed.sum() < failed.size
    assert np.array_equal(rc.flags, rp.flags)
    np.testing.assert_allclose(rc.v_d, rp.v_d, rtol=0.0, atol=1e-9)
    held = np.flatnonzero(failed[1:]) + 1
    assert np.array_equal(rc.v_d[held], rc.v_d[held - 1])  # the previous input held
    assert np.array_equal(rc.v_q[held], rc.v_q[held - 1])
    sp, sc = rp.settings["controller"]["qp_stats"], rc.settings["controller"]["qp_stats"]
    assert sp == sc and sc["not_converged"] == failed.sum()
    assert sc["first_not_converged_k"] == int(np.flatnonzero(failed)[0])


def test_auto_runs_it_compiled_and_a_second_run_repeats_the_first() -> None:
    ctrl = make_controller("mpc-1c", MOTOR)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        a = simulate(ctrl, tracking(t_end=0.2))
        b = simulate(ctrl, tracking(t_end=0.2))
    assert np.array_equal(a.v_d, b.v_d) and np.array_equal(a.flags, b.flags)
    assert ctrl.compiled_step().step.py_func.__name__ == "qp_step"


def test_release_of_a_zeroed_workspace_is_harmless() -> None:
    problem, result, work, sense, meta = daqp_c.buffers(4)
    daqp_c.release(work, meta)
    daqp_c.release(work, meta)
    assert not work.any() and meta[0] == 0


@pytest.mark.parametrize("fw", ["voltage", "feedforward", "free"])
def test_field_weakening_compiled_as_python(fw: str) -> None:
    """On the 2.2 kW motor (the drive defaults: the motor's I_max, the hexagon at k_u) with
    each field-weakening law, from random states (the voltage law's Δi_d included) at
    speeds up to 2.5 p.u.: the same command, flags and state, Δi_d included."""
    from pmsmlab.params.library import load_motor

    motor = load_motor("motulator-ipmsm-2kw")
    rng = np.random.default_rng(11)
    inv = InverterParams(k_u=0.9)
    py = make_controller("mpc-1c", motor, inv, fw=fw)
    cc = make_controller("mpc-1c", motor, inv, fw=fw)
    w_ref = rng.uniform(0.0, 400.0, size=200)
    moved = 0
    for k in range(300):
        state = _sample_state(rng, 0, x_fw=-rng.uniform(0.0, 8.0))
        i_d, i_q, w_m = rng.uniform(-9, 2), rng.uniform(-9, 9), rng.uniform(0, 390)
        theta = rng.uniform(-np.pi, np.pi)
        py.set_state(state)
        cc.set_state(state)
        py.theta_e = theta
        v_py = py.step(k % 100, i_d, i_q, w_m, w_ref)
        step = cc.compiled_step()
        v_d, v_q, f = step.step(step.c, step.s, k % 100, i_d, i_q, w_m, theta, w_ref)
        step.finish()
        np.testing.assert_allclose((v_d, v_q), v_py, rtol=0.0, atol=1e-9)
        assert f == py.flags
        np.testing.assert_allclose(cc.get_state(), py.get_state(), rtol=0.0, atol=1e-9)
        moved += cc.get_state()[-1] != state[-1]
    assert (moved > 100) == (fw == "voltage")  # only the voltage law integrates its state
