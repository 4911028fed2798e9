"""Warm the compiled kernels once, on import.

The sweep executor's forkserver imports this module before it forks the workers, so numba's
one-off start (target initialization and loading the cached kernels, about 1 s here) is
paid once in the server and inherited by every worker instead of once per worker. Importing
it anywhere else only costs that same second earlier.
"""

from __future__ import annotations

import numpy as np

from pmsmlab import compiling
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.packed import pack
from pmsmlab.params import InverterParams, MotorParams, SimulationParams
from pmsmlab.plant.paths import period_step_for
from pmsmlab.plant.records import load_record, plant_record
from pmsmlab.plant.state import STATE_DTYPE, initial_state


def warm() -> None:
    """One period of the paper's plant in both modulations (each its path's kernel:
    :mod:`pmsmlab.plant.paths`; another plant's path is compiled or loaded by the first
    worker that runs it), and two periods of the engine's loop compiled with the PI and
    with the MPC."""
    motor, inv = MotorParams(), InverterParams()
    steps = np.array([[np.inf], [np.nan]])
    for modulation in ("switched", "average"):
        p = plant_record(motor, inv, SimulationParams(modulation=modulation), load_record())
        period_step_for(p)(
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
    for name in ("pi-1", "mpc-1"):  # the compiled loops of the two controllers
        simulate(make_controller(name), tracking(t_end=2 * inv.T_s), progress=False)


compiling.watch_if_asked()  # a command asked its workers to say when they compile
warm()
