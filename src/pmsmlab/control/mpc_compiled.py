"""The MPC of :mod:`pmsmlab.control.mpc` and the plant period in one compiled loop.

:func:`mpc_loop` runs the periods ``[k_from, k_to)`` of a run without returning to Python:
per period the same operations as :meth:`pmsmlab.control.mpc.MPC.step` (the augmented
state of eq. 14 from the sample and the stored previous one, the reference over the
horizon, the MTPA ``i_d`` reference with saliency, the first increment of eq. 19 by
:func:`pmsmlab.control.mpc_model.mpc_increment_into`, ``u(k) = u(k−1) + Δu`` clipped at
``±v_max``), then :func:`pmsmlab.plant.kernel.period_step`. The arithmetic is the same
floating-point operations in the same order as the Python path, so the two paths give the
same numbers bit for bit (checked in ``tests/test_compiled_loop.py``).

For the Euler prediction with ``M = 2`` (MPC-1, MPC-2) the loop calls :func:`euler_step`,
the same step laid out so that its array arguments cost no reference counting per call
(the same bits as :func:`mpc_step`, checked in ``tests/test_mpc_compiled_step.py``).

The controller's state lives in a float array laid out as
:meth:`pmsmlab.control.mpc.MPC.get_state`: ``[v_d(k−1), v_q(k−1), i_d(k−1), i_q(k−1),
ω_m(k−1), started]``, so snapshots and sweeps see the same state on either path.

Both predictions are compiled: the paper's Euler one through the fused
:func:`~pmsmlab.control.mpc_model.mpc_increment` (bit for bit the Python path), the exact
one through the matrix path of :func:`pmsmlab.control.prediction.model_increment` (the
same compiled model, ``H``, ``Φ`` and gain; the two matrix-vector products are numba's
instead of NumPy's, so the last bits may differ: checked to 1e-9). The delay-compensated
and the constrained MPC (DAQP, a C library called from Python, which numba cannot call)
stay on the Python path.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from pmsmlab.control.base import LIMIT_OVERMODULATION, LIMIT_VOLTAGE
from pmsmlab.control.fused import FusedLoop
from pmsmlab.control.mpc import MPC, clip
from pmsmlab.control.mpc_delay import DelayCompensatedMPC
from pmsmlab.control.mpc_model import (
    NOT_POSITIVE_DEFINITE,
    _increment_m2,
    _model_entries,
    augmented_model,
    discrete_model_dq,
    increment_work,
    mpc_gain,
    mpc_increment_into,
    prediction_matrices,
)
from pmsmlab.control.mtpa import mtpa_i_d
from pmsmlab.control.prediction import exact_model_dq
from pmsmlab.plant.kernel import (
    OVERMODULATION,
    exact_switched,
    exact_switched_step,
    period_step,
)

__all__ = ["CompiledMPC", "compiled_mpc", "mpc_loop"]


#: :func:`pmsmlab.control.mpc.clip` compiled from its own source (one definition).
_clip = nb.njit(cache=True)(clip)

#: :func:`pmsmlab.control.mtpa.mtpa_i_d` from its own source, inlined into
#: :func:`euler_step` (compiled there without a zero-divisor branch: its divisor
#: ``λ_m + sqrt(...)`` is positive for a motor's ``λ_m > 0``).
_mtpa_i_d = nb.njit(cache=True, inline="always")(mtpa_i_d.py_func)

#: ``flags`` of :func:`euler_step` when the Hessian is not positive definite.
NOT_PD = -1


@nb.njit(cache=True)
def _reference(Y: np.ndarray, w_ref: np.ndarray, k: int, first: int, N: int, preview: bool) -> None:
    """Speed entries of ``Y_ref`` (as ``MPC._set_reference``): ``w_ref[first ..
    first+N-1]`` with preview (an unpadded end holds the last value), else ``w_ref[k]``."""
    n_w = w_ref.shape[0]
    for j in range(N):
        if preview:
            i = first + j
            Y[2 * j + 1] = w_ref[i] if i < n_w else w_ref[n_w - 1]
        else:
            Y[2 * j + 1] = w_ref[k]


@nb.njit(cache=True, inline="always")
def _model_dq(w_r, p, i_d, i_q, exact):
    """The discrete model ``A_D, B_D, C_D`` at ``w_r`` and the currents ``(i_d, i_q)``,
    from the array ``p`` of :func:`pmsmlab.control.mpc_model.pack_params` (``L_q`` is entry
    11 when present, else ``L_d``): :func:`pmsmlab.control.prediction.exact_model_dq` if
    ``exact``, else :func:`pmsmlab.control.mpc_model.discrete_model_dq` (eqs. 10, 11)."""
    L_q = p[11] if p.shape[0] > 11 else p[1]
    if exact:
        return exact_model_dq(w_r, p[0], p[1], L_q, p[2], p[3], p[4], p[5], p[6], i_d, i_q)
    return discrete_model_dq(w_r, p[0], p[1], L_q, p[2], p[3], p[4], p[5], p[6], i_d, i_q)


@nb.njit(cache=True)
def _exact_increment(w_r, params, x_aug, Y, N, M, i_q):
    """As :func:`pmsmlab.control.prediction.model_increment` on the exact model of
    :func:`pmsmlab.control.prediction.exact_model_dq` at ``w_r`` and the measured currents
    ``(x_aug[3], i_q)`` (the matrix path: eqs. 14, 19-21)."""
    A_D, B_D, C_D = _model_dq(w_r, params, x_aug[3], i_q, True)
    A, B, C = augmented_model(A_D, B_D, C_D)
    H, Phi = prediction_matrices(A, B, C, N, M)
    K = mpc_gain(H, params[7], params[8], params[9], params[10], N)
    r = Y - Phi @ x_aug
    du = np.ascontiguousarray(K[:2]) @ r
    return du[0], du[1]


@nb.njit(cache=True)
def _one_step(w_r, i_d, i_q, params, x_aug, cstate, exact):
    """The delay-compensated MPC's prediction across the delay (as
    :meth:`pmsmlab.control.mpc_delay.DelayCompensatedMPC.step`): ``x(k+1|k) = A x(k) +
    B (u(k−1) − u(k−2))`` with the augmented model at ``w_r`` and the measured currents."""
    A_D, B_D, C_D = _model_dq(w_r, params, i_d, i_q, exact)
    A, B, _ = augmented_model(A_D, B_D, C_D)
    du = np.empty(2)
    du[0] = cstate[0] - cstate[6]
    du[1] = cstate[1] - cstate[7]
    return A @ x_aug + B @ du


@nb.njit(cache=True)
def mpc_step(k, i_d, i_q, w_m, w_ref, cstate, params, opts, x_aug, Y, work):
    """One step of :meth:`pmsmlab.control.mpc.MPC.step` (Euler prediction) on the state
    array ``cstate``.

    Parameters
    ----------
    k : int
        Sample index into ``w_ref``.
    i_d, i_q, w_m : float
        The sample (A, A, rad/s).
    w_ref : numpy.ndarray
        Speed reference (rad/s), padded by the horizon with preview.
    cstate : numpy.ndarray
        Shape (8,): ``[v_d(k−1), v_q(k−1), i_d(k−1), i_q(k−1), ω_m(k−1), started,
        v_d(k−2), v_q(k−2)]`` (the last two used by the delay-compensated MPC only),
        updated in place.
    params : numpy.ndarray
        :func:`pmsmlab.control.mpc_model.pack_params` of the controller.
    opts : numpy.ndarray
        ``[N, M, v_max (V), preview, mtpa, n_p, λ_m (V s), L_q − L_d (H), exact, delay]``
        (``exact``: 1 for the exact prediction, 0 for the Euler one; ``delay``: 1 for the
        delay-compensated MPC).
    x_aug, Y : numpy.ndarray
        Work arrays of shapes (5,) and (2N,).
    work : tuple of numpy.ndarray
        :func:`pmsmlab.control.mpc_model.increment_work` for ``N, M`` (the Euler
        prediction's work arrays: no allocation per period).

    Returns
    -------
    v_d, v_q : float
        The command (V).
    flags : int
        ``LIMIT_VOLTAGE`` when clipped.
    """
    N = int(opts[0])
    M = int(opts[1])
    if cstate[5] != 0.0:
        x_aug[0] = i_d - cstate[2]
        x_aug[1] = i_q - cstate[3]
        x_aug[2] = w_m - cstate[4]
    else:
        x_aug[0] = 0.0
        x_aug[1] = 0.0
        x_aug[2] = 0.0
        cstate[5] = 1.0
    x_aug[3] = i_d
    x_aug[4] = w_m
    w_r = opts[5] * w_m
    delay = opts[9] != 0.0
    x_p = _one_step(w_r, i_d, i_q, params, x_aug, cstate, opts[8] != 0.0) if delay else x_aug
    _reference(Y, w_ref, k, k + 2 if delay else k + 1, N, opts[3] != 0.0)
    if opts[4] != 0.0:
        i_d_ref = mtpa_i_d(i_q, opts[6], opts[7])
        for j in range(N):
            Y[2 * j] = i_d_ref
    if opts[8] != 0.0:
        dv_d, dv_q = _exact_increment(w_r, params, x_p, Y, N, M, i_q)
    else:
        dv_d, dv_q = mpc_increment_into(w_r, params, x_p, Y, N, M, i_q, work)
    if delay:
        cstate[6] = cstate[0]
        cstate[7] = cstate[1]
    v_d, lim_d = _clip(cstate[0] + dv_d, opts[2])
    v_q, lim_q = _clip(cstate[1] + dv_q, opts[2])
    cstate[0] = v_d
    cstate[1] = v_q
    cstate[2] = i_d
    cstate[3] = i_q
    cstate[4] = w_m
    return v_d, v_q, LIMIT_VOLTAGE if (lim_d or lim_q) else 0


def euler_m2(opts: np.ndarray) -> bool:
    """Whether :func:`euler_step` applies to the options ``opts`` of :func:`mpc_step`: the
    Euler prediction, no delay compensation, ``M = 2`` and ``N >= 2``.

    Parameters
    ----------
    opts : numpy.ndarray
        As for :func:`mpc_step`.
    """
    return opts[8] == 0.0 and opts[9] == 0.0 and opts[1] == 2.0 and opts[0] >= 2.0


_euler_m2 = nb.njit(cache=True)(euler_m2)


@nb.njit(cache=True, error_model="numpy")
def euler_step(k, i_d, i_q, w_m, w_ref, cstate, params, opts, x_aug, Y, work):
    """:func:`mpc_step` for the options of :func:`euler_m2` (MPC-1 and MPC-2 of the paper):
    the same operations in the same order, so the same bits (``x_aug`` and ``work`` are not
    used: the augmented state stays in scalars and the increment is
    :func:`pmsmlab.control.mpc_model._increment_m2`).

    Why a second function: every array argument of a numba function is reference-counted
    on entry and exit (an atomic increment and decrement each) unless LLVM's reference-count
    pruning proves the pair redundant, which it cannot across a call that may raise (the
    exact prediction, the delay compensation) or a long chain of raising branches. This
    step has neither: no call that stays a call and, with ``error_model="numpy"``, no
    zero-divisor branch per division (the divisors are ``L_d, L_q, J > 0`` of a validated
    :class:`~pmsmlab.control.mpc.MPC` and the Cholesky pivots, each checked ``> 0`` before
    it divides), so its eleven arrays cost nothing per call.

    Parameters
    ----------
    k : int
        Sample index into ``w_ref``.
    i_d, i_q, w_m : float
        The sample (A, A, rad/s).
    w_ref : numpy.ndarray
        Speed reference (rad/s), padded by the horizon with preview.
    cstate : numpy.ndarray
        As for :func:`mpc_step` (entries 6, 7 not used), updated in place.
    params : numpy.ndarray
        :func:`pmsmlab.control.mpc_model.pack_params` of a validated controller.
    opts : numpy.ndarray
        As for :func:`mpc_step`, with :func:`euler_m2` true.
    x_aug : numpy.ndarray
        Not used (the signature of :func:`mpc_step`).
    Y : numpy.ndarray
        Work array of shape (2N,), written as by :func:`mpc_step`.
    work : tuple of numpy.ndarray
        Not used (the signature of :func:`mpc_step`).

    Returns
    -------
    v_d, v_q : float
        The command (V); NaN when the Hessian is not positive definite.
    flags : int
        ``LIMIT_VOLTAGE`` when clipped; ``NOT_PD`` when the Hessian is not positive
        definite, instead of raising, with ``cstate`` as :func:`mpc_step` leaves it when it
        raises (only ``started`` set): :func:`mpc_loop` raises.
    """
    # Every read of opts and cstate first, every write of cstate last, one exit: each array
    # then has one incref and one decref that LLVM's pruning removes.
    N = int(opts[0])
    v_max, preview, mtpa, n_p, lambda_m, dL = opts[2], opts[3], opts[4], opts[5], opts[6], opts[7]
    s0, s1, s2, s3, s4, started = cstate[0], cstate[1], cstate[2], cstate[3], cstate[4], cstate[5]
    if started != 0.0:
        x0 = i_d - s2
        x1 = i_q - s3
        x2 = w_m - s4
    else:
        x0 = 0.0
        x1 = 0.0
        x2 = 0.0
    w_r = n_p * w_m
    _reference(Y, w_ref, k, k + 1, N, preview != 0.0)
    if mtpa != 0.0:
        i_d_ref = _mtpa_i_d(i_q, lambda_m, dL)
        for j in range(N):
            Y[2 * j] = i_d_ref
    a, w = _model_entries(w_r, params, i_d, i_q)
    dv_d, dv_q, ok = _increment_m2(a, w, (x0, x1, x2, i_d, w_m), Y, N)
    v_d = v_q = np.nan
    flags = NOT_PD
    if ok:  # else cstate as mpc_step leaves it when it raises (only `started` set)
        v_d, lim_d = _clip(s0 + dv_d, v_max)
        v_q, lim_q = _clip(s1 + dv_q, v_max)
        s0, s1, s2, s3, s4 = v_d, v_q, i_d, i_q, w_m
        flags = LIMIT_VOLTAGE if (lim_d or lim_q) else 0
    cstate[0] = s0
    cstate[1] = s1
    cstate[2] = s2
    cstate[3] = s3
    cstate[4] = s4
    cstate[5] = 1.0 if started == 0.0 else started
    return v_d, v_q, flags


@nb.njit(cache=True)
def mpc_loop(k_from, k_to, k0, x, p, steps, fine, log, flags, w_ref, cstate, params, opts, done):
    """Run the periods ``[k_from, k_to)``: :func:`mpc_step` (:func:`euler_step` where
    :func:`euler_m2` holds), then the plant period.

    Parameters
    ----------
    k_from, k_to : int
        Periods of this chunk (indices into ``log``, ``flags``, ``w_ref``).
    k0 : int
        Sample index of period 0 (a run continued from a snapshot).
    x, p, steps, fine, log : numpy.ndarray
        As for :func:`pmsmlab.plant.kernel.period_step` (``p`` packed).
    flags : numpy.ndarray
        Per-period flags (int64), written.
    w_ref : numpy.ndarray
        Speed reference (rad/s).
    cstate, params, opts : numpy.ndarray
        As for :func:`mpc_step`.
    done : numpy.ndarray
        Shape (1,), int64: set to the number of periods completed after each one (what a
        Ctrl-C arriving during the call reports).

    Returns
    -------
    k : int
        The last period run.
    status : int
        Its kernel status (a stop status ends the chunk early).
    """
    N = int(opts[0])
    x_aug = np.zeros(5)
    Y = np.zeros(2 * N)
    work = increment_work(N, int(opts[1]))
    s = x[0]
    i_d, i_q, w_m = s["i_d"], s["i_q"], s["w_m"]
    status = 0
    k = k_from
    fast = _euler_m2(opts)
    exact_plant = exact_switched(p)
    for k in range(k_from, k_to):
        if fast:
            v_d, v_q, f = euler_step(k, i_d, i_q, w_m, w_ref, cstate, params, opts, x_aug, Y, work)
            if f == NOT_PD:
                raise ValueError(NOT_POSITIVE_DEFINITE)
        else:
            v_d, v_q, f = mpc_step(k, i_d, i_q, w_m, w_ref, cstate, params, opts, x_aug, Y, work)
        if exact_plant and math.isfinite(v_d) and math.isfinite(v_q):
            i_d, i_q, w_m, status = exact_switched_step(k0 + k, v_d, v_q, x, p, steps, fine, log, k)
        else:
            i_d, i_q, w_m, status = period_step(k0 + k, v_d, v_q, x, p, steps, fine, log, k)
        flags[k] = f | (LIMIT_OVERMODULATION if status & OVERMODULATION else 0)
        done[0] = k + 1
        if status > OVERMODULATION:
            break
    return k, status


def compiled_mpc(controller) -> CompiledMPC | None:
    """:class:`CompiledMPC` for the MPC and the delay-compensated MPC (not a subclass that
    may change the step, e.g. the constrained MPC), else None.

    Parameters
    ----------
    controller : MPC
        The controller.
    """
    if type(controller) not in (MPC, DelayCompensatedMPC):
        return None
    return CompiledMPC(controller)


class CompiledMPC(FusedLoop):
    """What the engine needs to run an :class:`~pmsmlab.control.mpc.MPC` compiled: the loop,
    the controller's parameters and its state as arrays.

    Parameters
    ----------
    controller : MPC or DelayCompensatedMPC
        The controller (either prediction); its state is read now and written back by
        :meth:`sync`.
    """

    def __init__(self, controller) -> None:
        self.controller = controller
        m = controller.motor
        self.delay = isinstance(controller, DelayCompensatedMPC)
        self.params = np.asarray(controller._params, dtype=float)
        self.opts = np.array(
            [
                controller.N,
                controller.M,
                controller.v_max,
                1.0 if controller.use_preview else 0.0,
                1.0 if controller.mtpa else 0.0,
                controller._n_p,
                m.lambda_m,
                m.L_q - m.L_d,
                1.0 if controller.prediction == "exact" else 0.0,
                1.0 if self.delay else 0.0,
            ]
        )
        if self.opts.shape != (10,):  # the loop reads opts[9] without a bounds check
            raise AssertionError("opts layout")
        self.done = np.zeros(1, dtype=np.int64)  # periods completed (Ctrl-C)
        s = controller.get_state()
        # the loop's layout: [v_d, v_q, i_d, i_q, w_m, started, v_d2, v_q2]
        self.state = s[[0, 1, 4, 5, 6, 7, 2, 3]] if self.delay else np.append(s, [0.0, 0.0])

    flag_mask = LIMIT_VOLTAGE

    def kernel(self):
        """The compiled loop and the arrays it takes after the engine's ones."""
        return mpc_loop, (self.state, self.params, self.opts, self.done)

    def write_back(self) -> None:
        """Write the loop's state arrays into the controller object."""
        s = self.state
        self.controller.set_state(s[[0, 1, 6, 7, 2, 3, 4, 5]] if self.delay else s[:6])
