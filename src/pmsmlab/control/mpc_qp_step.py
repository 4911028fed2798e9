"""The constrained MPC's one step, compiled, with DAQP's C solver called from it.

:class:`pmsmlab.control.mpc_qp.ConstrainedMPC` states the controller (its QP, the warm
start, the failure flag); :func:`qp_step` is its step in the convention of
:mod:`pmsmlab.control.base`, which its Python ``step()`` and the engine's compiled loop both
run: the prediction model (:func:`~pmsmlab.control.mpc_model.discrete_model_dq` or
:func:`~pmsmlab.control.prediction.exact_model_dq`, then
:func:`~pmsmlab.control.mpc_model.augmented_model`), the QP
(:func:`~pmsmlab.control.mpc_qp_build.build_qp`) and DAQP's calls
(:mod:`pmsmlab.control.daqp_c`: setup on a cold sample, else an update that keeps the
working set, then the solve). A sample whose solve returns no optimum (exit flag < 1) holds
the previous input, is flagged ``QP_FAILED``, counted, and the next sample starts cold.

The records (:func:`qp_records`): the coefficients :class:`QPCoefficients` (the MPC's
record, :class:`QPRecord`, the polygon rows, DAQP's settings) and the state
:class:`QPArrays` (the scalars :class:`QPState`, the command history, the counters, the
QP's arrays and DAQP's workspace).
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from pmsmlab.control import daqp_c
from pmsmlab.control.base import LIMIT_CURRENT, LIMIT_VOLTAGE, QP_FAILED
from pmsmlab.control.envelope_control import FW_FREE, FW_VOLTAGE, fw_step, magnitude
from pmsmlab.control.mpc import references
from pmsmlab.control.mpc_envelope import free_weight, qp_fw_reference
from pmsmlab.control.mpc_model import augmented_model, discrete_model_dq
from pmsmlab.control.mpc_qp_build import INF, QPConstants, active_summary, build_qp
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
    (rad/s), the torque linearized at ``(i_d, i_q)`` (A).

    Parameters
    ----------
    mc : record
        :class:`~pmsmlab.control.mpc_records.MPCCoefficients` (``exact`` picks the model).
    w_r : float
        Measured electrical speed (rad/s).
    i_d, i_q : float
        Measured currents (A).
    """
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


class QPCoefficients(NamedTuple):
    """What the constrained MPC's step reads: the MPC's packed
    :class:`~pmsmlab.control.mpc_records.MPCCoefficients` ``mpc``, the packed
    :class:`QPRecord` ``qp``, the current polygon's unit normals ``poly`` (n × 2) and DAQP's
    settings ``settings`` (one :data:`pmsmlab.control.daqp_c.SETTINGS` record, read when a
    cold sample sets the workspace up)."""

    mpc: np.ndarray
    qp: np.ndarray
    poly: np.ndarray
    settings: np.ndarray


class QPArrays(NamedTuple):
    """The constrained MPC's state, advanced in place by :func:`qp_step`: the packed
    :class:`QPState` ``state``, the applied commands ``hist`` (``(d+1) × 2``, V, newest
    first: ``u(k−1), u(k−2), ...``), the counters ``counts`` (samples, iterations, max
    iterations, samples with a voltage / current row active, with the slack used, not
    converged), the cost weights ``weights`` (``[λ_id, λ_ω, γ_vd, γ_vq, ρ_q, ρ_l]``, the
    ``free`` law writes ``λ_id``), the QP ``G, f, A, bu, bl`` of the last sample
    (:func:`~pmsmlab.control.mpc_qp_build.build_qp`), its solution ``z`` and multipliers
    ``lam``, and DAQP's ``problem, result, work, sense, meta``
    (:func:`pmsmlab.control.daqp_c.buffers`: the workspace keeps pointers to ``G, f, A,
    bu, bl, sense``, which therefore stay where they are)."""

    state: np.ndarray
    hist: np.ndarray
    counts: np.ndarray
    weights: np.ndarray
    G: np.ndarray
    f: np.ndarray
    A: np.ndarray
    bu: np.ndarray
    bl: np.ndarray
    z: np.ndarray
    lam: np.ndarray
    problem: np.ndarray
    result: np.ndarray
    work: np.ndarray
    sense: np.ndarray
    meta: np.ndarray


def qp_records(
    mpc: np.ndarray, n_delay: int, qp: QPConstants, N: int, M: int, settings: np.ndarray
) -> tuple[QPCoefficients, QPArrays]:
    """The coefficient and state records of a constrained MPC, the state at rest (cold: the
    first sample sets DAQP's workspace up).

    Parameters
    ----------
    mpc : numpy.ndarray
        The packed MPC coefficient record.
    n_delay : int
        Periods of computation delay.
    qp : QPConstants
        The QP's constant data.
    N, M : int
        Horizons.
    settings : numpy.ndarray
        DAQP's settings (:func:`pmsmlab.control.daqp_c.settings_of`).
    """
    nz = 2 * M + 1
    rows = 6 * M + qp.poly.shape[0] * N
    c = QPCoefficients(
        mpc, pack(QPRecord(int(n_delay), float(qp.hex_b), float(qp.poly_b))), qp.poly, settings
    )
    bl = np.full(nz + rows, -INF)
    bl[0] = 0.0  # s >= 0
    s = QPArrays(
        pack(QPState()),
        np.zeros((n_delay + 1, 2)),
        np.zeros(7, dtype=np.int64),
        qp.weights.copy(),
        np.zeros((nz, nz)),
        np.zeros(nz),
        np.zeros((rows, nz)),
        np.zeros(nz + rows),
        bl,
        np.zeros(nz),
        np.zeros(nz + rows),
        *daqp_c.buffers(nz + rows),
    )
    return c, s


@nb.njit(cache=True)
def build_sample(c, s, k, i_d, i_q, w_m, theta_e, w_ref):
    """The QP of sample ``k`` into ``s.G, s.f, s.A, s.bu`` (the ``free`` law's weight into
    ``s.weights``): the augmented state (eq. 14), ``x(k+d|k)``, the references with the
    field weakening's ``i_d``, the hexagons' angles; returns ``(ω_r, Δi_d bound)`` (rad/s,
    A: the voltage law's, :func:`~pmsmlab.control.mpc_envelope.qp_fw_reference`).

    Parameters
    ----------
    c, s, k, i_d, i_q, w_m, theta_e, w_ref
        As for :func:`qp_step`.
    """
    mc = c.mpc[0]
    qc = c.qp[0]
    st = s.state[0]
    h = s.hist
    d = qc.n_delay
    x = np.empty(5)  # the augmented state x(k) (eq. 14)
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
    i_base = np.empty(2)  # x(k+d|k) with the d committed commands, and i(k+d|k)
    x0 = start_state(A, B, x, h, d, i_d, i_q, i_base)
    Y = references(mc, w_ref, k, k + 1 + d, i_q)
    u_prev = h[0].copy()
    delta_min = qp_fw_reference(mc.fw, Y, i_d, i_q, w_r, st.x_fw, mc.drive)
    if mc.fw == FW_FREE:
        s.weights[0] = free_weight(mc.lam_id, u_prev, mc.drive.U_max)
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
        s.weights,
        qc.hex_b,
        c.poly,
        qc.poly_b,
        mc.N,
        mc.M,
        s.G,
        s.f,
        s.A,
        s.bu,
    )
    return w_r, delta_min


@nb.njit(cache=True)
def solve_sample(c, s):
    """DAQP on the QP in ``s``: a cold sample (``ready`` 0) sets the workspace up, any other
    updates its data keeping the working set; then the solve into ``s.z, s.lam``. Returns
    ``(exit flag, iterations)`` (a failed setup: its flag, 0).

    Parameters
    ----------
    c : QPCoefficients
        The coefficients (DAQP's settings).
    s : QPArrays
        The state.
    """
    st = s.state[0]
    if st.ready == 0.0:
        flag = daqp_c.setup(
            s.G, s.f, s.A, s.bu, s.bl, s.sense, c.settings, s.problem, s.work, s.meta
        )
        st.ready = 1.0
    else:
        flag = daqp_c.update(s.G, s.f, s.A, s.bu, s.problem, s.work)
    if flag < 0 and s.meta[0] == 0:
        return flag, 0
    return daqp_c.solve(s.z, s.lam, s.result, s.work)


@nb.njit(cache=True)
def qp_step(c, s, k, i_d, i_q, w_m, theta_e, w_ref):
    """One step of the constrained MPC (module docstring; the convention of
    :mod:`pmsmlab.control.base`): :func:`build_sample`, :func:`solve_sample`, the command
    and the counters.

    Parameters
    ----------
    c : QPCoefficients
        The coefficients.
    s : QPArrays
        The state, advanced in place.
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
    mc = c.mpc[0]
    st = s.state[0]
    h, counts, z = s.hist, s.counts, s.z
    w_r, delta_min = build_sample(c, s, k, i_d, i_q, w_m, theta_e, w_ref)
    exitflag, iters = solve_sample(c, s)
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
        n_v, n_i = active_summary(s.lam, z.shape[0], 6 * mc.M)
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
