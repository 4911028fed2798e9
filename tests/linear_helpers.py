"""Run a controller's LinearController on an input sequence (shared by the MPC tests)."""

from __future__ import annotations

import numpy as np

from pmsmlab.control.base import LinearController


def linear_inputs(w_ref: np.ndarray, x_D: np.ndarray, preview: int) -> np.ndarray:
    """Rows ``[w_ref(k), ..., w_ref(k+preview), i_d(k), i_q(k), w_m(k)]``."""
    refs = np.stack([w_ref[k : k + preview + 1] for k in range(x_D.shape[0])])
    return np.hstack([refs, x_D])


def simulate_linear(lin: LinearController, u: np.ndarray) -> np.ndarray:
    """Outputs ``[v_d, v_q]`` of ``lin`` from zero state for the input rows ``u``."""
    xc = np.zeros(lin.A.shape[0])
    y = np.empty((u.shape[0], 2))
    for k in range(u.shape[0]):
        y[k] = lin.C @ xc + lin.D @ u[k]
        xc = lin.A @ xc + lin.B @ u[k]
    return y
