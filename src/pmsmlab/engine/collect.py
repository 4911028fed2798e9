"""The result's signals out of the run's sample log, in one compiled call.

The sample log holds one state record per period (:data:`pmsmlab.plant.state.STATE_DTYPE`,
232 bytes); the result keeps the speed, currents, voltages, angle and energies as arrays of
their own. :func:`collect` copies them in one pass over the log (not one NumPy call per
field), and in the same call tells whether the
phase-current log's time column holds a NaN (the rows a run with dead time left unused).
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _collect(log, fine, w_m, i_d, i_q, theta_e, v_d, v_q, w_L, energy, two_mass):
    for k in range(log.shape[0]):
        s = log[k]
        w_m[k] = s["w_m"]
        i_d[k] = s["i_d"]
        i_q[k] = s["i_q"]
        theta_e[k] = s["theta_e"]
        v_d[k] = s["v_d"]
        v_q[k] = s["v_q"]
        if two_mass:
            w_L[k] = s["w_L"]
        energy[k, 0] = s["E_in"]
        energy[k, 1] = s["E_R"]
        energy[k, 2] = s["E_B"]
        energy[k, 3] = s["E_L"]
    nan_time = False
    for i in range(fine.shape[0]):  # no early exit: a branch-free OR is twice as fast
        nan_time |= fine[i, 0] != fine[i, 0]
    return nan_time


class Signals(NamedTuple):
    """The per-sample signals of a run's log (float64, C-ordered, each its own array):
    speed ``w_m`` (rad/s), currents ``i_d, i_q`` (A), angle ``theta_e`` (rad), command
    ``v_d, v_q`` (V), load-side speed ``w_L`` (rad/s; None on a rigid shaft) and
    ``energy`` (shape (m, 4): ``E_in, E_R, E_B, E_L``, J); ``nan_time``:
    ``np.isnan(fine[:, 0]).any()``."""

    w_m: np.ndarray
    i_d: np.ndarray
    i_q: np.ndarray
    theta_e: np.ndarray
    v_d: np.ndarray
    v_q: np.ndarray
    w_L: np.ndarray | None
    energy: np.ndarray
    nan_time: bool


def collect(log: np.ndarray, fine: np.ndarray, two_mass: bool) -> Signals:
    """The per-sample signals of the log, each a new array (values as the fields'), and
    the check of :class:`Signals`.

    Parameters
    ----------
    log : numpy.ndarray
        State records of the samples (C-ordered), one per period.
    fine : numpy.ndarray
        The phase-current rows ``[t, i_a, i_b, i_c]`` (shape (r, 4)).
    two_mass : bool
        Take the load-side speed ``w_L`` too (else it is None).
    """
    m = log.shape[0]
    w_m, i_d, i_q, theta_e, v_d, v_q = (np.empty(m) for _ in range(6))
    w_L = np.empty(m) if two_mass else None
    energy = np.empty((m, 4))
    nan_time = _collect(
        log,
        fine,
        w_m,
        i_d,
        i_q,
        theta_e,
        v_d,
        v_q,
        np.empty(0) if w_L is None else w_L,
        energy,
        two_mass,
    )
    return Signals(w_m, i_d, i_q, theta_e, v_d, v_q, w_L, energy, bool(nan_time))
