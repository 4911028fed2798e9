"""The constrained MPC's one compiled step: DAQP's C solver called from compiled code
against DAQP's Python package (:func:`daqp.solve`, :class:`daqp.Model`: the same library
through its Python interface) on random QPs, on the controller's QPs from random states and
on every sample of ``large-step``; the structures against DAQP's header; failures and their
flags."""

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
from pmsmlab.control.base import QP_FAILED, Controller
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


def _as_daqps_python_package(ctrl, z_py, flag_py, iters_py, tried: dict) -> None:
    """The controller's last solve against DAQP's Python package on the same QP (the one
    in its state record): the solution to 1e-9, the same exit flag and iterations."""
    s = ctrl.state
    assert int(s.result[0]["exitflag"]) == flag_py
    assert int(s.counts[1]) - tried["iterations"] == iters_py
    tried["iterations"] = int(s.counts[1])
    if flag_py >= 1:
        np.testing.assert_allclose(s.z, z_py, rtol=0.0, atol=1e-9)


@pytest.mark.parametrize(
    "name, delay, motor, fw",
    [
        ("mpc-1c", 0, "paper", "off"),
        ("mpc-2c", 1, "paper", "off"),
        ("mpc-1c", 0, "motulator-ipmsm-2kw", "voltage"),
        ("mpc-1c", 0, "motulator-ipmsm-2kw", "free"),
    ],
)
def test_random_samples_solve_as_daqps_python_package(name, delay, motor, fw) -> None:
    """From random states and samples (the voltage law's Δi_d included, on the 2.2 kW motor
    at speeds up to 2.5 p.u.), each step cold after ``set_state``: ``daqp.solve`` on the QP
    the step built gives its solution to 1e-9, with the same exit flag and iterations, and
    the command is ``u(k−1)`` plus the solution's first increment (500 samples each, so
    1000 per motor)."""
    from pmsmlab.params.library import load_motor

    rng = np.random.default_rng(7 + delay + 10 * (fw != "off"))
    m = MOTOR if motor == "paper" else load_motor(motor)
    ctrl = make_controller(name, m, InverterParams(delay=delay, k_u=0.9), fw=fw)
    w_ref = rng.uniform(-40.0, 40.0, 200) if motor == "paper" else rng.uniform(0.0, 400.0, 200)
    flags, moved = set(), 0
    tried = {"iterations": 0}
    for k in range(500):
        state = _sample_state(rng, delay, x_fw=0.0 if fw == "off" else -rng.uniform(0.0, 8.0))
        if motor == "paper":
            i_d, i_q, w_m = rng.uniform(-15, 15), rng.uniform(-15, 15), rng.uniform(-40, 40)
        else:
            i_d, i_q, w_m = rng.uniform(-9, 2), rng.uniform(-9, 9), rng.uniform(0, 390)
        ctrl.set_state(state)
        ctrl.theta_e = rng.uniform(-np.pi, np.pi)
        v = ctrl.step(k % 100, i_d, i_q, w_m, w_ref)
        s = ctrl.state
        z, _, flag, info = daqp.solve(s.G, s.f, s.A, s.bu, s.bl)
        _as_daqps_python_package(ctrl, z, flag, info["iterations"], tried)
        assert flag >= 1
        np.testing.assert_allclose(v, state[:2] + z[1:3], rtol=0.0, atol=1e-9)
        flags.add(ctrl.flags)
        moved += ctrl.get_state()[-1] != state[-1]
    assert flags >= ({0, 1, 2, 3} if motor == "paper" else {0, 1})
    assert (moved > 100) == (fw == "voltage")  # only the voltage law integrates its state


class _AgainstModel(Controller):
    """Runs a constrained MPC and, after every step, solves the QP of its state record with
    a :class:`daqp.Model` of its own, set up on the controller's cold samples and updated
    (warm) on the others, as DAQP's Python interface is used for a warm-started MPC."""

    def __init__(self, ctrl) -> None:
        self.ctrl, self.model = ctrl, daqp.Model()
        self.name, self.preview, self.reads_angle = ctrl.name, ctrl.preview, True
        self.tried = {"iterations": 0}
        self.solves = 0

    def reset(self) -> None:
        self.ctrl.reset()

    def step(self, k, i_d, i_q, w_m, w_ref):
        cold = self.ctrl.state.state[0]["ready"] == 0.0
        self.ctrl.theta_e = self.theta_e
        v = self.ctrl.step(k, i_d, i_q, w_m, w_ref)
        self.flags = self.ctrl.flags
        s = self.ctrl.state
        if cold:
            self.model.setup(s.G, s.f, s.A, s.bu, s.bl)
        else:
            self.model.update(H=s.G, f=s.f, A=s.A, bupper=s.bu)
        z, _, flag, info = self.model.solve()
        _as_daqps_python_package(self.ctrl, z, flag, info["iterations"], self.tried)
        self.solves += 1
        return v

    def get_state(self):
        return self.ctrl.get_state()

    def describe(self):
        return self.ctrl.describe()


@pytest.mark.parametrize("name", ["mpc-1c", "mpc-2c"])
@pytest.mark.parametrize("delay", [0, 1])
def test_large_step_solves_as_daqps_python_package(name: str, delay: int) -> None:
    """Every sample of ``large-step``: the step's QP solution equals a warm-started
    :class:`daqp.Model` on the same QP to 1e-9 with the same exit flags and iterations; and
    the engine's compiled loop gives that run."""
    inv = InverterParams(delay=delay)
    sc = large_step()
    checked = _AgainstModel(make_controller(name, MOTOR, inv))
    rp = simulate(checked, sc, inverter=inv, engine="python")
    assert checked.solves == rp.v_d.size
    ctrl = make_controller(name, MOTOR, inv)
    rc = simulate(ctrl, sc, inverter=inv, engine="compiled")
    for sig in ("v_d", "v_q", "i_d", "i_q", "w_m"):
        np.testing.assert_allclose(getattr(rc, sig), getattr(rp, sig), rtol=0.0, atol=1e-9)
    assert np.array_equal(rc.flags, rp.flags)
    assert ctrl.stats == checked.ctrl.stats
    assert ctrl.stats["voltage_active"] > 10


def test_field_weakening_laws_act_above_the_corner_speed() -> None:
    """On an IPMSM of the library at 1.5x its rated speed (without field weakening it ends
    near 225 rad/s) every law reaches beyond that, and only the voltage law keeps a
    state."""
    from pmsmlab.params.library import load_motor

    motor = load_motor("motulator-ipmsm-2kw")
    sc = large_step(w_ref=1.5 * motor.w_rated, T_L=0.0)
    for fw in ("voltage", "feedforward", "free"):
        ctrl = make_controller("mpc-1c", motor, fw=fw)
        r = simulate(ctrl, sc, motor=motor)
        assert r.w_m[-1] > 230.0, fw
        assert (ctrl.get_state()[-1] != 0.0) == (fw == "voltage")


def test_failed_solves_flagged_held_and_warned_on_both_loops() -> None:
    """An iteration limit of 7 makes two thirds of the solves fail: the same samples are
    flagged QP_FAILED by the compiled and the interpreted loop, the input is held, the next
    sample starts cold, and each warns once."""
    runs = {}
    for engine in ("python", "compiled"):
        ctrl = make_controller("mpc-1c", MOTOR)
        ctrl.solver_settings(iter_limit=7)
        with pytest.warns(RuntimeWarning, match="no optimum at sample") as seen:
            runs[engine] = simulate(ctrl, large_step(), engine=engine)
        assert len([w for w in seen if "no optimum" in str(w.message)]) == 1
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


def test_pickled_controller_starts_cold_and_runs_the_same() -> None:
    """A pickled controller (for a worker process) carries a zeroed DAQP workspace, and
    its run equals the original's."""
    import pickle

    ctrl = make_controller("mpc-1c", MOTOR)
    a = simulate(ctrl, tracking(t_end=0.1))
    copy = pickle.loads(pickle.dumps(ctrl))
    assert not copy.state.work.any() and copy.state.state[0]["ready"] == 0.0
    b = simulate(copy, tracking(t_end=0.1))
    assert np.array_equal(a.v_d, b.v_d) and copy.stats == ctrl.stats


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
