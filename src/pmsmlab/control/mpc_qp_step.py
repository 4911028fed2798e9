"""The constrained MPC's step compiled, with DAQP's C solver called from it.

:class:`pmsmlab.control.mpc_qp.ConstrainedMPC` states the controller (its QP, the warm
start, the failure flag) and runs it in Python through :class:`daqp.Model`.
:func:`qp_step` is the same step in the convention of :mod:`pmsmlab.control.base`, so that
the engine runs it in its compiled loop: the same prediction model
(:func:`~pmsmlab.control.mpc_model.discrete_model_dq` or
:func:`~pmsmlab.control.prediction.exact_model_dq`, then
:func:`~pmsmlab.control.mpc_model.augmented_model`), the same QP
(:func:`~pmsmlab.control.mpc_qp_build.build_qp`) and the same solver calls
(:mod:`pmsmlab.control.daqp_c`: setup on a cold sample, else an update that keeps the
working set, then the solve). A sample whose solve returns no optimum (exit flag < 1) holds
the previous input, is flagged ``QP_FAILED``, counted, and the next sample starts cold.

The records (:func:`compiled_step`): ``c = (MPC coefficients, QPRecord, polygon rows,
weights)``, ``s = (QPState, history, counters, QP arrays, DAQP settings and buffers)``; the
history, the counters and the QP arrays are the controller's own arrays and the settings
those of its :class:`daqp.Model`, so the Python step and this one work on one state, and
:func:`finish` brings the controller's scalars up to date after a compiled run (the first
failed sample's ``RuntimeWarning`` included).
"""

from __future__ import annotations

import warnings
import weakref
from typing import Any, NamedTuple

import numba as nb
import numpy as np

from pmsmlab.control import daqp_c
from pmsmlab.control.base import LIMIT_CURRENT, LIMIT_VOLTAGE, QP_FAILED, CompiledStep
from pmsmlab.control.envelope_control import FW_FREE, FW_VOLTAGE, fw_step, magnitude
from pmsmlab.control.mpc import references
from pmsmlab.control.mpc_envelope import free_weight, qp_fw_reference
from pmsmlab.control.mpc_model import augmented_model, discrete_model_dq
from pmsmlab.control.mpc_qp_build import active_summary, build_qp
from pmsmlab.control.prediction import exact_model_dq
from pmsmlab.packed import pack


class QPRecord(NamedTuple):
    """The constrained MPC's own coefficients: the computation delay ``n_delay`` (periods),
    the hexagon edge ``hex_b`` (V, margin applied) and the polygon bound ``poly_b`` (A)."""

    n_delay: int
    hex_b: float
    poly_b: float


class QPState(NamedTuple):
    """The scalars of the constrained MPC's state: the previous measurement ``x_D(k−1)``
    (A, A, rad/s), ``started`` (1.0 once a step has run), ``ready`` (1.0 while DAQP's
    workspace holds the previous sample's working set), ``first_failed`` (the first
    sample without an optimum, −1 if none) and the voltage law's ``Δi_d`` ``x_fw`` (A)."""

    i_d: float = 0.0
    i_q: float = 0.0
    w_m: float = 0.0
    started: float = 0.0
    ready: float = 0.0
    first_failed: float = -1.0
    x_fw: float = 0.0


@nb.njit(cache=True, inline="always")
def _prediction(mc, w_r, i_d, i_q):
    """``A, B`` of the augmented model (eq. 14) of the chosen prediction model at ``w_r``
    (rad/s), the torque linearized at ``(i_d, i_q)`` (A)."""
    if mc.exact:
        A_D, B_D, C_D = exact_model_dq(
            w_r, mc.R, mc.L_d, mc.L_q, mc.J, mc.B_m, mc.k_e, mc.n_p, mc.T_s, i_d, i_q
        )
    else:
        A_D, B_D, C_D = discrete_model_dq(
            w_r, mc.R, mc.L_d, mc.L_q, mc.J, mc.B_m, mc.k_e, mc.n_p, mc.T_s, i_d, i_q
        )
    A, B, _ = augmented_model(A_D, B_D, C_D)
    return A, B


@nb.njit(cache=True)
def start_state(A, B, x, h, d, i_d, i_q, i_base):
    """``x(k+d|k)``: the measured augmented state ``x`` advanced by the model ``A, B`` with
    the ``d`` committed increments (the increment applied during ``[k+j, k+j+1]`` is
    ``u(k−d+j) − u(k−d+j−1)``, rows of the history ``h``: ``u(k−1), u(k−2), ...``);
    ``i_base`` is set to ``i(k+d|k)``, the measured ``i_d, i_q`` (A) plus the predicted Δ
    currents. The Python step and :func:`qp_step` both call it.

    Parameters
    ----------
    A, B : numpy.ndarray
        Augmented model (5×5, 5×2, eq. 14).
    x : numpy.ndarray, shape (5,)
        ``x(k)``.
    h : numpy.ndarray, shape (d + 1, 2)
        Applied commands (V), newest first.
    d : int
        Periods of computation delay.
    i_d, i_q : float
        Measured currents (A).
    i_base : numpy.ndarray, shape (2,)
        Output.
    """
    i_base[0] = i_d
    i_base[1] = i_q
    x0 = x.copy()
    xn = np.empty(5)
    for j in range(d):
        du0 = h[d - 1 - j, 0] - h[d - j, 0]
        du1 = h[d - 1 - j, 1] - h[d - j, 1]
        for r in range(5):
            acc = 0.0
            for cc in range(5):
                acc += A[r, cc] * x0[cc]
            xn[r] = acc + (B[r, 0] * du0 + B[r, 1] * du1)
        x0[:] = xn
        i_base[0] += x0[0]
        i_base[1] += x0[1]
    return x0


@nb.njit(cache=True)
def qp_step(c, s, k, i_d, i_q, w_m, theta_e, w_ref):
    """One step of the constrained MPC (module docstring; the convention of
    :mod:`pmsmlab.control.base`).

    Parameters
    ----------
    c : tuple
        ``(MPC coefficients, QPRecord, polygon rows (n, 2))``, packed.
    s : tuple
        ``(QPState, history (d+1, 2), counters (7,), weights (6,), G, f, A_c, b_u, b_l, z,
        λ, solver settings, problem, result, workspace, sense, meta)``, advanced in place
        (the ``free`` law writes the ``i_d`` weight, as the Python step does).
    k : int
        Sample index into ``w_ref``.
    i_d, i_q, w_m, theta_e : float
        The sample (A, A, rad/s, rad).
    w_ref : numpy.ndarray
        Speed reference (rad/s), padded by the preview.

    Returns
    -------
    v_d, v_q : float
        ``u(k)`` (V), the previous one when the solver gave no optimum.
    flags : int
        ``LIMIT_VOLTAGE`` / ``LIMIT_CURRENT`` for active constraints, ``QP_FAILED``.
    """
    mc, qc, poly = c
    st, h, counts, weights, G, f, Acon, bu, bl, z, lam, settings, problem, result, work = s[:15]
    sense, meta = s[15], s[16]
    st = st[0]
    mc = mc[0]
    qc = qc[0]
    N = mc.N
    M = mc.M
    d = qc.n_delay
    # the augmented state x(k) (eq. 14)
    x = np.empty(5)
    if st.started != 0.0:
        x[0] = i_d - st.i_d
        x[1] = i_q - st.i_q
        x[2] = w_m - st.w_m
    else:
        x[0] = x[1] = x[2] = 0.0
        st.started = 1.0
    x[3] = i_d
    x[4] = w_m
    w_r = mc.n_p * w_m
    A, B = _prediction(mc, w_r, i_d, i_q)
    # x(k+d|k) with the d committed commands, and i(k+d|k)
    i_base = np.empty(2)
    x0 = start_state(A, B, x, h, d, i_d, i_q, i_base)
    Y = references(mc, w_ref, k, k + 1 + d, i_q)
    u_prev = np.empty(2)
    u_prev[0] = h[0, 0]
    u_prev[1] = h[0, 1]
    delta_min = qp_fw_reference(mc.fw, Y, i_d, i_q, w_r, st.x_fw, mc.drive)  # field weakening
    if mc.fw == FW_FREE:
        weights[0] = free_weight(mc.lam_id, u_prev, mc.drive.U_max)
    dtheta = w_r * mc.T_s
    theta0 = theta_e + (d + 0.5) * dtheta
    build_qp(
        A,
        B,
        x0,
        i_base,
        Y,
        u_prev,
        theta0,
        dtheta,
        weights,
        qc.hex_b,
        poly,
        qc.poly_b,
        N,
        M,
        G,
        f,
        Acon,
        bu,
    )
    # the solve: cold (setup) or warm (update keeps the working set)
    if st.ready == 0.0:
        flag = daqp_c.setup(G, f, Acon, bu, bl, sense, settings, problem, work, meta)
        st.ready = 1.0
    else:
        flag = daqp_c.update(G, f, Acon, bu, problem, work)
    if flag < 0 and meta[0] == 0:
        exitflag, iters = flag, 0
    else:
        exitflag, iters = daqp_c.solve(z, lam, result, work)
    counts[0] += 1
    counts[1] += iters
    if iters > counts[2]:
        counts[2] = iters
    if exitflag < 1:
        st.ready = 0.0  # next sample starts cold
        counts[6] += 1
        if st.first_failed < 0.0:
            st.first_failed = float(k)
        flags = QP_FAILED
        v_d = h[0, 0]
        v_q = h[0, 1]
    else:
        n_v, n_i = active_summary(lam, f.shape[0], 6 * M)
        flags = (LIMIT_VOLTAGE if n_v else 0) | (LIMIT_CURRENT if n_i else 0)
        if flags:
            counts[3] += 1 if n_v > 0 else 0
            counts[4] += 1 if n_i > 0 else 0
            counts[5] += 1 if z[0] > 1e-9 else 0
        v_d = h[0, 0] + z[1]
        v_q = h[0, 1] + z[2]
        if mc.fw == FW_VOLTAGE:
            v = magnitude(v_d, v_q)
            st.x_fw = fw_step(st.x_fw, v, mc.w_fw, w_r, mc.T_s, delta_min, mc.drive)
    for r in range(h.shape[0] - 1, 0, -1):
        h[r, 0] = h[r - 1, 0]
        h[r, 1] = h[r - 1, 1]
    h[0, 0] = v_d
    h[0, 1] = v_q
    st.i_d = i_d
    st.i_q = i_q
    st.w_m = w_m
    return v_d, v_q, flags


def compiled_step(ctrl: Any) -> CompiledStep:
    """The compiled step of a :class:`~pmsmlab.control.mpc_qp.ConstrainedMPC` on its own
    arrays, its scalars packed into a :class:`QPState` (starting cold, as the Python step
    after a reset), with :func:`finish` to call after the run.

    Parameters
    ----------
    ctrl : ConstrainedMPC
        The controller; it keeps the DAQP buffers (freed with it).
    """
    if getattr(ctrl, "_daqp_c", None) is None:
        bufs = daqp_c.buffers(ctrl._bu.shape[0])
        ctrl._daqp_c = bufs
        weakref.finalize(ctrl, daqp_c.release, bufs[2], bufs[4])
    problem, result, work, sense, meta = ctrl._daqp_c
    first = -1.0 if ctrl._first_failed is None else float(ctrl._first_failed)
    st = pack(
        QPState(ctrl._i_d, ctrl._i_q, ctrl._w_m, float(ctrl._started), 0.0, first, ctrl._x_fw)
    )
    nz = ctrl._f.shape[0]
    rec = pack(QPRecord(int(ctrl.n_delay), float(ctrl._hex_b), float(ctrl._poly_b)))
    c = (ctrl._c, rec, ctrl._poly)
    z = np.zeros(nz)
    lam = np.zeros(ctrl._bu.shape[0])
    s = (
        st,
        ctrl._hist,
        ctrl._counts,
        ctrl._weights,
        ctrl._G,
        ctrl._f,
        ctrl._Acon,
        ctrl._bu,
        ctrl._bl,
        z,
        lam,
        daqp_c.settings_of(ctrl._model.settings),
        problem,
        result,
        work,
        sense,
        meta,
    )
    return CompiledStep(qp_step, c, s, lambda: finish(ctrl, st))


def finish(ctrl: Any, packed_state: np.ndarray) -> None:
    """After a compiled run: the controller's scalars from the state record (the next
    Python solve starts cold), and the ``RuntimeWarning`` of the first failed sample.

    Parameters
    ----------
    ctrl : ConstrainedMPC
        The controller.
    packed_state : numpy.ndarray
        The packed :class:`QPState` the run advanced.
    """
    st = packed_state[0]
    ctrl._i_d, ctrl._i_q, ctrl._w_m = float(st["i_d"]), float(st["i_q"]), float(st["w_m"])
    ctrl._started = bool(st["started"])
    ctrl._x_fw = float(st["x_fw"])
    ctrl._v_d, ctrl._v_q = float(ctrl._hist[0, 0]), float(ctrl._hist[0, 1])
    ctrl._ready = False
    first = int(st["first_failed"])
    if first >= 0 and ctrl._first_failed is None:
        ctrl._first_failed = first
        warnings.warn(
            f"{ctrl.name}: the QP solver returned no optimum at sample {first} "
            "(previous input held; every such sample is flagged "
            "qp-failed and counted in qp_stats)",
            RuntimeWarning,
            stacklevel=2,
        )
