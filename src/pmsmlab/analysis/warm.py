"""Warm the compiled kernels once, on import.

The sweep executor's forkserver imports this module before it forks the workers, so numba's
one-off start (target initialization and loading the cached kernels, about 1 s here) is
paid once in the server and inherited by every worker instead of once per worker. Importing
it anywhere else only costs that same second earlier.
"""

from __future__ import annotations

import numpy as np

from pmsmlab.control.mpc_model import mpc_increment, pack_params
from pmsmlab.engine.simulate import initial_state, motor_array
from pmsmlab.params import InverterParams, MotorParams
from pmsmlab.plant import kernel


def warm() -> None:
    """One period of the plant (both modulations) and one MPC increment."""
    motor, inv = MotorParams(), InverterParams()
    steps = np.array([[np.inf], [np.nan]])
    for switched in (True, False):
        p = kernel.pack_params(inv.T_s, inv.V_dc, switched, False, 50e-6, 1e9,
                               motor_array(motor), np.zeros(6))
        kernel.period_step(0, 0.0, 0.0, initial_state(), p, steps, np.zeros((7, 4)),
                           np.zeros((1, 10)), 0)
    N, M = 8, 2
    params = pack_params(motor.R, motor.L_e, motor.J, motor.B_m, motor.k_e, motor.n_p,
                         inv.T_s, 1.0, 0.1, 1e-5, 1e-5)
    mpc_increment(0.0, params, np.zeros(5), np.zeros(2 * N), N, M)


warm()
