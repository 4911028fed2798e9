"""Warm the compiled kernels once, on import.

The sweep executor's forkserver imports this module before it forks the workers, so numba's
one-off start (target initialization and loading the cached kernels, about 1 s here) is
paid once in the server and inherited by every worker instead of once per worker. Importing
it anywhere else only costs that same second earlier.
"""

from __future__ import annotations

import numpy as np

from pmsmlab import compiling
from pmsmlab.control.mpc_model import mpc_increment, pack_params
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.params import InverterParams, MechanicsParams, MotorParams, SimulationParams
from pmsmlab.plant import kernel
from pmsmlab.plant.records import load_record, pack, plant_record
from pmsmlab.plant.state import STATE_DTYPE, initial_state


def warm() -> None:
    """One period of the plant (both modulations), one MPC increment, and two periods of
    the compiled PI and MPC loops."""
    motor, inv = MotorParams(), InverterParams()
    steps = np.array([[np.inf], [np.nan]])
    shafts = (None, MechanicsParams(J_L=0.1, K_sh=1e3))
    for modulation in ("switched", "average"):
        for mech in shafts:
            p = plant_record(
                motor, inv, SimulationParams(modulation=modulation), load_record(), mech
            )
            kernel.period_step(
                0,
                0.0,
                0.0,
                initial_state(),
                pack(p),
                steps,
                np.zeros((7, 4)),
                np.zeros(1, dtype=STATE_DTYPE),
                0,
            )
    N, M = 8, 2
    params = pack_params(
        motor.R, motor.L_d, motor.J, motor.B_m, motor.k_e, motor.n_p, inv.T_s, 1.0, 0.1, 1e-5, 1e-5
    )
    mpc_increment(0.0, params, np.zeros(5), np.zeros(2 * N), N, M, 0.0)
    for name in ("pi-1", "mpc-1"):  # the compiled control loops (issue 11)
        simulate(make_controller(name), tracking(t_end=2 * inv.T_s), progress=False)


compiling.watch_if_asked()  # a command asked its workers to say when they compile
warm()
