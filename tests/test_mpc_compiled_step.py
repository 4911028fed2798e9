"""The compiled loop's Euler step for M = 2 (:func:`euler_step`) is :func:`mpc_step` laid out
for LLVM (scalars, one exit, no raise): the same results bit for bit, the same state, and
the same error when the Hessian is not positive definite."""

from __future__ import annotations

import numpy as np
import pytest

from pmsmlab.control.mpc_compiled import NOT_PD, euler_m2, euler_step, mpc_step
from pmsmlab.control.mpc_model import increment_work, pack_params
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import tracking
from pmsmlab.engine.simulate import simulate


def _opts(N, M, v_max, preview, mtpa, dL, exact=0.0, delay=0.0):
    return np.array([N, M, v_max, preview, mtpa, 4.0, 0.075, dL, exact, delay], dtype=float)


def test_euler_m2_selects_only_the_euler_prediction_with_m_2():
    assert euler_m2(_opts(8, 2, 300.0, 0.0, 0.0, 0.0))
    assert euler_m2(_opts(2, 2, 300.0, 1.0, 1.0, 0.01))
    assert not euler_m2(_opts(8, 1, 300.0, 0.0, 0.0, 0.0))
    assert not euler_m2(_opts(8, 3, 300.0, 0.0, 0.0, 0.0))
    assert not euler_m2(_opts(8, 2, 300.0, 0.0, 0.0, 0.0, exact=1.0))
    assert not euler_m2(_opts(8, 2, 300.0, 0.0, 0.0, 0.0, delay=1.0))


@pytest.mark.parametrize("N", [2, 3, 8])
@pytest.mark.parametrize("preview", [0.0, 1.0])
@pytest.mark.parametrize("saliency", [False, True])
def test_euler_step_equals_mpc_step_bit_for_bit(N, preview, saliency):
    rng = np.random.default_rng(N + 10 * int(preview) + 100 * int(saliency))
    L_d = 1.1e-3
    L_q = 1.6e-3 if saliency else L_d
    params = pack_params(0.5, L_d, 2.5e-3, 1e-3, 0.3, 4.0, 1e-4, 1.0, 10.0, 1e-3, 1e-3, L_q)
    # a low v_max so that some steps clip
    opts = _opts(N, 2, 150.0, preview, 1.0 if saliency else 0.0, L_q - L_d)
    w_ref = 10.0 + rng.normal(0.0, 2.0, 300 + N + 1)
    states = [np.zeros(8), np.zeros(8)]
    states[0][:5] = states[1][:5] = rng.normal(0.0, 5.0, 5)  # started = 0: the first step
    Ys = [np.zeros(2 * N), np.zeros(2 * N)]
    clipped = 0
    for k in range(300):
        i_d, i_q, w_m = rng.normal(0.0, 5.0), rng.normal(0.0, 5.0), 10.0 + rng.normal(0.0, 2.0)
        want = mpc_step(
            k, i_d, i_q, w_m, w_ref, states[0], params, opts, np.zeros(5), Ys[0],
            increment_work(N, 2),
        )  # fmt: skip
        got = euler_step(
            k, i_d, i_q, w_m, w_ref, states[1], params, opts, np.zeros(5), Ys[1],
            increment_work(N, 2),
        )  # fmt: skip
        assert got == want
        assert np.array_equal(states[0], states[1])
        assert np.array_equal(Ys[0], Ys[1])
        clipped += want[2] != 0
    assert 0 < clipped < 300


def test_not_positive_definite_same_state_and_error():
    N = 8
    params = pack_params(0.5, 1.1e-3, 2.5e-3, 1e-3, 0.3, 4.0, 1e-4, 1.0, 10.0, 1e-3, -1e3)
    opts = _opts(N, 2, 300.0, 0.0, 0.0, 0.0)
    w_ref = np.full(20, 10.0)
    s_raise = np.array([1.0, 2.0, 0.1, 0.2, 9.0, 0.0, 0.0, 0.0])
    s_flag = s_raise.copy()
    with pytest.raises(ValueError, match="positive definite"):
        mpc_step(0, 0.3, 0.4, 10.0, w_ref, s_raise, params, opts, np.zeros(5), np.zeros(16),
                 increment_work(N, 2))  # fmt: skip
    v_d, v_q, flags = euler_step(0, 0.3, 0.4, 10.0, w_ref, s_flag, params, opts, np.zeros(5),
                                 np.zeros(16), increment_work(N, 2))  # fmt: skip
    assert flags == NOT_PD and np.isnan(v_d) and np.isnan(v_q)
    assert np.array_equal(s_raise, s_flag)  # only `started` set, as before the raise


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_not_positive_definite_raises_on_either_path(engine):
    ctrl = make_controller("mpc-1")
    ctrl._params[10] = -1e3  # gam_vq < 0: the Hessian is not positive definite
    with pytest.raises(ValueError, match="positive definite"):
        simulate(ctrl, tracking(), engine=engine, progress=False)
