"""The engine loops' plant period for the ideal switched bridge with the exact integrator
(:func:`pmsmlab.plant.kernel.exact_switched_step`): the same bits as
:func:`pmsmlab.plant.kernel.period_step` (state record, sample log, phase-current rows,
returns), over random commands including overmodulation, load steps inside periods, the
several-step branch and a computation delay; and when it applies.
"""

import numpy as np
import pytest

from pmsmlab.packed import pack
from pmsmlab.params import (
    InverterParams,
    MechanicsParams,
    MotorParams,
    SalientMotorParams,
    SimulationParams,
)
from pmsmlab.plant import records
from pmsmlab.plant.kernel import exact_switched, exact_switched_step, period_step
from pmsmlab.plant.load import LoadTorque
from pmsmlab.plant.state import initial_state


def _packed(load, inverter=None, motor=None, sim=None, mechanics=None):
    sim = sim or SimulationParams(modulation="switched", integrator="exact")
    rec, steps = load.packed()
    p = pack(
        records.plant_record(
            motor or MotorParams(), inverter or InverterParams(), sim, rec, mechanics
        )
    )
    return p, steps


def _run(step, p, steps, commands):
    n = len(commands)
    x = initial_state(w_m=20.0)
    fine = np.full((7 * n, 4), np.nan)
    log = np.zeros(n, dtype=x.dtype)
    out = []
    for k, (v_d, v_q) in enumerate(commands):
        out.append(step(k, float(v_d), float(v_q), x, p, steps, fine, log, k))
    return x.tobytes(), log.tobytes(), fine.tobytes(), out


@pytest.mark.parametrize(
    "load, delay",
    [
        (LoadTorque(T_0=2.0, steps=((0.01234, 20.0), (0.0306, 8.0)), A=3.0, f=37.0, b_1=0.3), 0),
        (LoadTorque(T_0=300.0), 0),  # the several-step branch of exact_period
        (LoadTorque(T_0=5.0, steps=((0.0105, -10.0),)), 2),
    ],
    ids=["steps-inside", "two-steps", "delay-2"],
)
def test_same_bits_as_period_step(load, delay):
    """60 periods of random commands (up to 1.5 V_dc: the hexagon limit too) give the same
    bytes in the state, the log and the phase rows, and the same returns."""
    p, steps = _packed(load, InverterParams(delay=delay))
    assert exact_switched(p)
    rng = np.random.default_rng(11)
    commands = rng.uniform(-810.0, 810.0, size=(60, 2))
    a = _run(exact_switched_step, p, steps, commands)
    b = _run(period_step, p, steps, commands)
    assert a[:3] == b[:3]
    assert [tuple(np.float64(v).tobytes() for v in r) for r in a[3]] == [
        tuple(np.float64(v).tobytes() for v in r) for r in b[3]
    ]


def test_applies_only_to_the_ideal_switched_exact_plant():
    load = LoadTorque()
    assert exact_switched(_packed(load)[0])
    rk4 = SimulationParams(modulation="switched", integrator="rk4")
    assert not exact_switched(_packed(load, sim=rk4)[0])
    average = SimulationParams(modulation="average", integrator="exact")
    assert not exact_switched(_packed(load, sim=average)[0])
    assert not exact_switched(_packed(load, InverterParams(dead_time=1e-6))[0])
    # a salient motor or a two-mass shaft: the rotor-frame closed form interval by interval
    # through period_step (the record's `exact` False, `exact_dq` True)
    salient = SalientMotorParams(L_d=30e-3, L_q=50e-3)
    assert not exact_switched(_packed(load, motor=salient)[0])
    assert not exact_switched(
        _packed(load, mechanics=MechanicsParams(J_L=0.15, K_sh=200.0, D_sh=0.05))[0]
    )
