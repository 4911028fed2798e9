"""The result's signals out of the run's sample log, in one compiled pass.

The sample log holds one state record per period (:data:`pmsmlab.plant.state.STATE_DTYPE`,
232 bytes); the result keeps the speed, currents, voltages, angle and energies as arrays of
their own. Taken out field by field (``log["w_m"].copy()`` ...), that is eight passes
over the log, each with NumPy's per-call work on a structured array; :func:`collect`
copies them in one loop, and :func:`any_nan_time` scans the phase-current log's time
column for the rows a run left unused (dead time: NaN), stopping at the first.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _copy_fields(log, w_m, i_d, i_q, theta_e, v_d, v_q, w_L, energy, two_mass):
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


class Signals(NamedTuple):
    """The per-sample signals of a run's log (float64, C-ordered, each its own array):
    speed ``w_m`` (rad/s), currents ``i_d, i_q`` (A), angle ``theta_e`` (rad), command
    ``v_d, v_q`` (V), load-side speed ``w_L`` (rad/s; None on a rigid shaft) and
    ``energy`` (shape (m, 4): ``E_in, E_R, E_B, E_L``, J)."""

    w_m: np.ndarray
    i_d: np.ndarray
    i_q: np.ndarray
    theta_e: np.ndarray
    v_d: np.ndarray
    v_q: np.ndarray
    w_L: np.ndarray | None
    energy: np.ndarray


def collect(log: np.ndarray, two_mass: bool) -> Signals:
    """The per-sample signals of the log, each a new array (values as the fields').

    Parameters
    ----------
    log : numpy.ndarray
        State records of the samples (C-ordered), one per period.
    two_mass : bool
        Take the load-side speed ``w_L`` too (else it is None).
    """
    m = log.shape[0]
    w_L = np.empty(m) if two_mass else None
    w_m, i_d, i_q, theta_e, v_d, v_q = (np.empty(m) for _ in range(6))
    out = Signals(w_m, i_d, i_q, theta_e, v_d, v_q, w_L, np.empty((m, 4)))
    spare = np.empty(0) if w_L is None else w_L
    _copy_fields(log, w_m, i_d, i_q, theta_e, v_d, v_q, spare, out.energy, two_mass)
    return out


@nb.njit(cache=True)
def _any_nan(col):
    for i in range(col.shape[0]):
        if math.isnan(col[i]):
            return True
    return False


def any_nan_time(fine: np.ndarray) -> bool:
    """``np.isnan(fine[:, 0]).any()``: whether some phase-current row was left unused.

    Parameters
    ----------
    fine : numpy.ndarray
        Rows ``[t, i_a, i_b, i_c]`` (shape (m, 4)).
    """
    return bool(_any_nan(fine[:, 0]))
