"""The MPC within the drive's limits: the inverter's round voltage limit with d-axis priority
on the unconstrained MPC's command, and the ``i_d`` reference with field weakening for every
MPC (docs/model.md, "Field weakening in the controllers").

The MPC predicts ``i_d`` against a reference; field weakening is that reference
(:func:`pmsmlab.control.envelope_control.mpc_id_reference`): the reference generator's
``i_d*`` for the model's torque at the measured currents and speed, by the voltage-feedback
law (its ``Δi_d`` in the state record, regulating ``|u|`` of the MPC's command to ``U_ref``)
or the feed-forward solve. The constrained MPC may instead free ``i_d`` while its voltage
constraint binds (:func:`free_weight`).

:func:`fw_references` and :func:`limit_command` are what the unconstrained MPCs' compiled
steps call around their increment; :class:`pmsmlab.control.mpc_qp.ConstrainedMPC` calls
:func:`qp_fw_reference`, :func:`free_weight` and
:func:`pmsmlab.control.envelope_control.fw_step` around its QP.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from pmsmlab.control.envelope_control import (
    FW_FREE,
    FW_OFF,
    FW_VOLTAGE,
    fw_step,
    limit_round,
    magnitude,
    mpc_id_reference,
)
from pmsmlab.control.operating_limits import DriveModel

#: The branches of :func:`fw_references` and :func:`limit_command` (a field-weakening law,
#: the round voltage limit): both here; :mod:`pmsmlab.control.mpc_variants` drops those an
#: MPC's coefficients never take (:mod:`pmsmlab.variants`).
MAY_FW = MAY_ROUND = True

#: The constrained MPC's ``i_d`` weight, as a fraction of ``λ_id``, while ``free`` releases it.
FREE_WEIGHT = 1e-3


@nb.njit(cache=True, inline="always")
def fw_references(c, s, Y, i_d, i_q, w_m):
    """Set the ``i_d`` entries of ``Y_ref`` (shape (2N,)) to the field-weakening reference
    when the MPC has a law (``c.fw`` not off); returns the voltage law's bound of
    ``Δi_d`` (A).

    Parameters
    ----------
    c, s : numba records
        :class:`pmsmlab.control.mpc.MPCCoefficients` and the state (``x_fw``).
    Y : numpy.ndarray
        The references, changed in place.
    i_d, i_q, w_m : float
        The sample (A, A, rad/s).
    """
    if not MAY_FW or c.fw == FW_OFF:
        return 0.0
    r, delta_min = mpc_id_reference(c.fw, i_d, i_q, c.drive.n_p * w_m, s.x_fw, c.drive)
    for j in range(Y.shape[0] // 2):
        Y[2 * j] = r
    return delta_min


@nb.njit(cache=True, inline="always")
def limit_command(c, s, v_d, v_q, w_m, delta_min):
    """The unconstrained MPC's command ``u(k−1) + Δu(k)`` (V) limited: to ``|v| <= U_max``
    with d-axis priority (``c.round``) or per axis to ``±v_max``; the voltage law's state
    advanced with the unlimited magnitude. Returns ``(v_d, v_q, limited)``.

    Parameters
    ----------
    c, s : numba records
        Coefficients and state (``x_fw`` advanced in place).
    v_d, v_q : float
        The unlimited command (V).
    w_m : float
        Measured speed (rad/s).
    delta_min : float
        The voltage law's bound (A), from :func:`fw_references`.
    """
    if MAY_FW and c.fw == FW_VOLTAGE:
        s.x_fw = fw_step(
            s.x_fw, magnitude(v_d, v_q), c.w_fw, c.drive.n_p * w_m, c.T_s, delta_min, c.drive
        )
    if MAY_ROUND and c.round:
        vd, vq, cd, cq = limit_round(v_d, v_q, c.v_max)
        return vd, vq, cd or cq
    vd = max(-c.v_max, min(c.v_max, v_d))
    vq = max(-c.v_max, min(c.v_max, v_q))
    return vd, vq, vd != v_d or vq != v_q


@nb.njit(cache=True)
def qp_fw_reference(
    mode: int, Y: np.ndarray, i_d: float, i_q: float, w_r: float, x_fw: float, m: DriveModel
) -> float:
    """The constrained MPC's ``i_d`` references (the even entries of ``Y``, in place) by the
    law ``mode``; returns the voltage law's bound of ``Δi_d`` (A). ``off`` and ``free`` leave
    ``Y`` as it is (the MTPA reference).

    Parameters
    ----------
    mode : int
        The law's code.
    Y : numpy.ndarray
        ``Y_ref`` (2N,).
    i_d, i_q : float
        Measured currents (A).
    w_r : float
        Measured electrical speed (rad/s).
    x_fw : float
        The voltage law's state (A).
    m : DriveModel
        The reference generator's model.
    """
    if mode == FW_OFF or mode == FW_FREE:
        return 0.0
    r, delta_min = mpc_id_reference(mode, i_d, i_q, w_r, x_fw, m)
    for j in range(Y.shape[0] // 2):
        Y[2 * j] = r
    return delta_min


@nb.njit(cache=True)
def free_weight(lam_id: float, v_prev: np.ndarray, U_ref: float) -> float:
    """The ``i_d`` weight of the ``free`` law: ``λ_id`` while the last command is inside
    ``U_ref``, :data:`FREE_WEIGHT` ``λ_id`` once it has reached it (the voltage constraint
    then decides ``i_d``: the cost trades it for speed, torque-optimally).

    Parameters
    ----------
    lam_id : float
        The ``i_d`` weight of the settings.
    v_prev : numpy.ndarray
        ``u(k−1)`` (V).
    U_ref : float
        The regulated voltage (V).
    """
    return lam_id * (FREE_WEIGHT if magnitude(v_prev[0], v_prev[1]) >= U_ref else 1.0)
