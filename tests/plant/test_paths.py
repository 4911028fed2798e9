"""The plant kernel compiled per path (:mod:`pmsmlab.plant.paths`, :mod:`pmsmlab.variants`):
each record's path named by its modulation and integrator, each path's ``period_step``
giving the bits of the whole kernel's :func:`pmsmlab.plant.kernel.period_step` on records of
that path (state, sample log, phase-current rows, returns), and a first run compiling none
of the other paths' functions.
"""

import os
import subprocess
import sys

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
from pmsmlab.plant import kernel, records
from pmsmlab.plant.load import LoadTorque
from pmsmlab.plant.paths import flags_of, kernel_for, path_of
from pmsmlab.plant.state import initial_state

_LOAD = LoadTorque(T_0=2.0, steps=((0.01234, 20.0), (0.0306, 8.0)), A=3.0, f=37.0, b_1=0.3)
_TWO_MASS = MechanicsParams(J_L=0.1, K_sh=1e3)
_SALIENT = SalientMotorParams(L_d=30e-3, L_q=50e-3)

CASES = [  # (modulation, integrator, inverter, motor, mechanics, path)
    ("switched", "rk4", InverterParams(), None, None, "switched-rk4"),
    ("average", "rk4", InverterParams(), None, None, "average-rk4"),
    ("switched", "exact", InverterParams(delay=1), None, None, "switched-exact"),
    ("average", "exact", InverterParams(), None, None, "average-exact"),
    (
        "switched",
        "rk4",
        InverterParams(dead_time=2e-6, V_0=1.0),
        None,
        None,
        "switched-nonideal-rk4",
    ),
    ("average", "rk4", InverterParams(dead_time=2e-6), None, None, "average-nonideal-rk4"),
    ("switched", "rk4", InverterParams(), None, _TWO_MASS, "switched-two-mass"),
    ("switched", "exact", InverterParams(), None, _TWO_MASS, "switched-exact-two-mass"),
    ("switched", "exact", InverterParams(), _SALIENT, None, "switched-exact-salient"),
    ("average", "exact", InverterParams(), _SALIENT, None, "average-exact-salient"),
    ("switched", "rk4", InverterParams(), _SALIENT, None, "switched-rk4"),
    (
        "switched",
        "exact",
        InverterParams(dead_time=2e-6, V_0=1.0),
        _SALIENT,
        None,
        "switched-nonideal-exact-salient",
    ),
]


def _record(modulation, integrator, inverter, motor, mechanics):
    sim = SimulationParams(modulation=modulation, integrator=integrator)
    rec, steps = _LOAD.packed()
    return records.plant_record(motor or MotorParams(), inverter, sim, rec, mechanics), steps


def _run(step, p, steps, commands, rows):
    n = len(commands)
    x = initial_state(w_m=20.0)
    fine = np.full((rows * n, 4), np.nan)
    log = np.zeros(n, dtype=x.dtype)
    out = []
    for k, (v_d, v_q) in enumerate(commands):
        r = step(k, float(v_d), float(v_q), x, p, steps, fine, log, k)
        out.append(tuple(np.float64(v).tobytes() for v in r))
    return x.tobytes(), log.tobytes(), fine.tobytes(), out


@pytest.mark.parametrize("case", CASES, ids=[f"{c[-1]}-{i}" for i, c in enumerate(CASES)])
def test_a_paths_kernel_gives_the_whole_kernels_bits(case):
    """40 periods of random commands (up to 1.5 V_dc, a NaN command last) across two load
    steps: the same bytes as the kernel compiled with every branch."""
    *settings, path = case
    record, steps = _record(*settings)
    assert path_of(record) == path
    p = pack(record)
    rows = kernel.phase_current_rows(record.inverter.switched, record.inverter.nonideal)
    rng = np.random.default_rng(5)
    commands = np.vstack([rng.uniform(-810.0, 810.0, size=(40, 2)), [[np.nan, 0.0]]])
    variant = kernel_for(path).period_step
    assert variant.py_func.__name__ == f"period_step__{path.replace('-', '_')}"
    assert _run(variant, p, steps, commands, rows) == _run(
        kernel.period_step, p, steps, commands, rows
    )


def test_the_flags_keep_one_modulation_and_one_integrator():
    for modulation in ("average", "average-nonideal", "switched", "switched-nonideal"):
        for integrator in ("rk4", "exact", "exact-salient", "two-mass", "exact-two-mass", "dyno"):
            flags = flags_of(f"{modulation}-{integrator}")
            assert set(flags) == set(kernel.PATH_FLAGS)
            assert sum(flags[f] for f in ("MAY_NONIDEAL", "MAY_IDEAL", "MAY_AVERAGE")) == 1
            integ = (
                "MAY_DYNO",
                "MAY_RK4_TWO_MASS",
                "MAY_EXACT_TWO_MASS",
                "MAY_EXACT",
                "MAY_EXACT_SALIENT",
                "MAY_RK4",
            )
            assert sum(flags[f] for f in integ) == 1
            assert flags["MAY_TWO_MASS"] == ("two-mass" in integrator)
    assert all(getattr(kernel, f) is True for f in kernel.PATH_FLAGS)  # the whole kernel


@pytest.mark.parametrize("bad", ["switched", "rk4", "switched-euler", "pwm-rk4", ""])
def test_an_unknown_path_is_refused(bad):
    with pytest.raises(ValueError, match="not a plant path"):
        flags_of(bad)


@pytest.mark.slow
def test_a_first_run_compiles_only_its_path(tmp_path):
    """``simulate --controller pi-1`` from an empty numba cache compiles its path's kernel
    (the exact integrator's switched period) and PI's cascade without the round limit, and
    none of the whole kernel, RK4's two-mass shaft, the rotor-frame exact forms, the
    dynamometer, the dead-time bridge, the field weakening or the sensors (the linear check
    before the run compiles the average model's RK4 kernel)."""
    code = (
        "from numba.core import event\n"
        "from pmsmlab.cli.main import main\n"
        "with event.install_recorder('numba:compile') as rec:\n"
        "    main(['simulate', '--controller', 'pi-1', '--no-plot', '--out', 'o'])\n"
        "print(' '.join(sorted({e.data['dispatcher'].py_func.__name__ for _, e in rec.buffer})))\n"
    )
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    compiled = set(out.stdout.split())
    assert {"period_step__switched_exact", "exact_period", "cascade_step__axes"} <= compiled
    never = {
        "period_step",
        "integrate_interval",
        "exact_rigid",
        "salient_interval",
        "two_mass_interval",
        "rk4_two_mass",
        "integrate_dyno",
        "dyno_interval",
        "_switched_nonideal",
        "cascade_step",
        "envelope_cascade",
        "sample",
        "command",
    }
    assert compiled & never == set()
