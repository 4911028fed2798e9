"""simulate_many: one result per job in job order, the same bit for bit whatever the
number of workers, and equal to the run made directly."""

from __future__ import annotations

import numpy as np
import pytest

from pmsmlab.analysis.batch import Job, simulate_many
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError
from pmsmlab.params import MotorParams, SimulationParams

SC = tracking(t_end=1.2)
JOBS = [
    Job("pi-1", SC),
    Job("mpc-1", SC, plant_motor=MotorParams(R=1.3 * MotorParams().R)),
    Job("mpc-2", "tracking", sim=SimulationParams(modulation="average")),
    Job("pi-2", SC, options={"discretization": "tustin"}, engine="python"),
    Job("mpc-1", SC, sim=SimulationParams(i_trip=2.0)),  # trips: returned, not raised
]


@pytest.mark.slow
def test_batch_is_deterministic_over_workers():
    serial = simulate_many(JOBS, workers=1)
    parallel = simulate_many(JOBS, workers=2)
    assert len(serial) == len(parallel) == len(JOBS)
    for a, b in zip(serial, parallel, strict=True):
        assert a.status == b.status
        for sig in ("w_m", "i_d", "i_q", "v_d", "v_q", "i_abc", "flags"):
            assert np.array_equal(getattr(a, sig), getattr(b, sig)), sig
    assert serial[-1].status.startswith("current trip")
    assert serial[2].t.size == 3000  # the named scenario, full length
    direct = simulate(make_controller("mpc-1"), SC, MotorParams(R=1.3 * MotorParams().R))
    assert np.array_equal(direct.w_m, serial[1].w_m)
    # the jobs differ, so the comparison above is not between copies of one run
    assert not np.array_equal(serial[0].w_m, serial[1].w_m)


def test_batch_refuses_bad_input():
    with pytest.raises(ParameterError, match="workers"):
        simulate_many(JOBS, workers=0)
    with pytest.raises(ParameterError, match=r"jobs\[1\]"):
        simulate_many([JOBS[0], ("pi-1", SC)], workers=1)
