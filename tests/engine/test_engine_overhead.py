"""The shortcuts simulate() takes outside the compiled loop give what the long way gives.

Each is checked against the computation it replaces: the settings dicts against
``dataclasses.asdict``, the skipped sinusoid and speed terms against the full formula (bit
for bit, signed zeros and non-finite inputs included), the one-pass signal copy against the
field copies; and two results never share an array.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from pmsmlab.control.base import Controller
from pmsmlab.control.registry import make_controller
from pmsmlab.control.settings import MPCSettings
from pmsmlab.engine import run_result
from pmsmlab.engine.collect import collect
from pmsmlab.engine.plan import run_plan
from pmsmlab.engine.scenario import Scenario, SpeedReference, tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import SimulationDiverged
from pmsmlab.params import (
    InverterParams,
    MechanicsParams,
    MotorParams,
    SalientMotorParams,
    SensorParams,
    SimulationParams,
)
from pmsmlab.params.plain import plain_dict
from pmsmlab.plant.load import LoadTorque
from pmsmlab.plant.state import STATE_DTYPE

_ARRAYS = ("t", "w_ref", "w_m", "i_d", "i_q", "v_d", "v_q", "T_L", "theta_e", "flags", "energy")


@pytest.mark.parametrize(
    "obj",
    [
        MotorParams(),
        SalientMotorParams(),
        InverterParams(dead_time=1e-6),
        SimulationParams(integrator="exact"),
        MechanicsParams(K_sh=100.0, J_L=1e-3),
        SensorParams(N_lines=1024, seed=4),
        MPCSettings(),
        LoadTorque(T_0=1.0, steps=((1.0, 2.0),)),  # a tuple: the asdict fallback
    ],
)
def test_plain_dict_is_asdict(obj):
    d = plain_dict(obj)
    ref = dataclasses.asdict(obj)
    assert d == ref and list(d) == list(ref)
    assert [type(v) for v in d.values()] == [type(v) for v in ref.values()]
    assert plain_dict(obj) is not d  # a new dict per call


def _bits(a) -> bytes:
    return np.asarray(a, dtype=float).tobytes()


def _full_load(load: LoadTorque, t, w_m):
    """LoadTorque.__call__ without the shortcut: every term evaluated."""
    t = np.asarray(t, dtype=float)
    w_m = np.asarray(w_m, dtype=float)
    T = np.full(np.broadcast(t, w_m).shape, load.T_0)
    for t_i, T_i in load.steps:
        T = np.where(t >= t_i, T_i, T)
    T = T + load.A * np.sin(2 * math.pi * load.f * t + load.phi)
    return T + load.b_1 * w_m + load.b_2 * w_m * np.abs(w_m)


def _full_speed(ref: SpeedReference, t):
    t = np.asarray(t, dtype=float)
    w = np.full(t.shape, ref.w_0)
    for t_i, w_i in ref.steps:
        w = np.where(t >= t_i, w_i, w)
    return w + ref.A * np.sin(2 * math.pi * ref.f * t + ref.phi)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_skipped_terms_change_no_bit():
    rng = np.random.default_rng(7)
    times = [
        np.arange(301) * 1e-3,
        np.array([]),
        0.5,
        np.array(2.0),
        np.array([0.0, -0.0, 1.0, np.inf, np.nan]),
        rng.normal(size=(3, 4)),
    ]
    speeds = [0.0, -0.0, rng.normal(size=301), np.array([1.0, np.inf, np.nan, -0.0, 0.0])]
    for T_0, steps, A, f, phi, b in itertools.product(
        [0.0, -0.0, 3.0],
        [(), ((0.1, -0.0), (0.2, 30.0))],
        [0.0, 1.0],
        [0.0, 50.0],
        [0.0, 1.2],
        [0.0, 0.1],
    ):
        load = LoadTorque(T_0, steps, A, f, phi, b, -b)
        ref = SpeedReference(T_0, steps, A, f, phi)
        for t in times:
            got, want = ref(t), _full_speed(ref, t)
            assert type(got) is type(want) and _bits(got) == _bits(want)
            for w in speeds:
                try:
                    want = _full_load(load, t, w)
                except ValueError:  # shapes that do not broadcast
                    continue
                got = load(t, w)
                assert type(got) is type(want) and np.shape(got) == np.shape(want)
                assert _bits(got) == _bits(want), (load, t, w)


def test_collect_is_the_field_copies():
    rng = np.random.default_rng(3)
    log = rng.normal(size=50 * len(STATE_DTYPE.names)).view(STATE_DTYPE)
    log["E_R"][5] = np.nan
    fine = np.zeros((350, 4))
    for two_mass in (True, False):
        got = collect(log, fine, two_mass)
        for name in ("w_m", "i_d", "i_q", "theta_e", "v_d", "v_q"):
            assert getattr(got, name).tobytes() == log[name].copy().tobytes()
        assert (got.w_L is None) is not two_mass
        if got.w_L is not None:
            assert got.w_L.tobytes() == log["w_L"].copy().tobytes()
        energy = np.column_stack([log[n] for n in ("E_in", "E_R", "E_B", "E_L")])
        assert got.energy.tobytes() == energy.tobytes() and got.energy.flags.c_contiguous
        assert not got.nan_time
    fine[213, 0] = np.nan
    assert collect(log, fine, False).nan_time and not collect(log, fine[:213], False).nan_time


def _arrays(r):
    return [getattr(r, n) for n in _ARRAYS] + [r.t_fine, r.i_abc, r.snapshot.x]


def test_results_never_share_memory():
    sc = tracking(0.05)
    first = simulate(make_controller("mpc-1"), sc, progress=False)
    second = simulate(make_controller("mpc-1"), sc, progress=False)
    for a, b in itertools.product(_arrays(first), _arrays(second)):
        assert not np.shares_memory(a, b)
    for name in _ARRAYS:  # the same run twice: the same numbers
        assert getattr(first, name).tobytes() == getattr(second, name).tobytes()
    first.w_ref[:] = -1.0  # a result's arrays are its own
    third = simulate(make_controller("mpc-1"), sc, progress=False)
    assert np.array_equal(third.w_ref, second.w_ref)


class _NaNAtStep(Controller):
    """Zero voltage, then a NaN command at step 5 (the run stops: BAD_COMMAND)."""

    name = "nan-at-5"

    def reset(self) -> None:
        pass

    def step(self, k, i_d, i_q, w_m, w_ref):
        return (math.nan, 0.0) if k == 5 else (0.0, 1.0)


_RUNS = {
    "mpc-1 exact": (
        lambda: make_controller("mpc-1"),
        {"sim": SimulationParams(integrator="exact")},
    ),
    "mpc-1 python": (lambda: make_controller("mpc-1"), {"engine": "python"}),
    "pi-1 average": (
        lambda: make_controller("pi-1"),
        {"sim": SimulationParams(modulation="average")},
    ),
    "pi-2 sensors": (lambda: make_controller("pi-2"), {"sensors": SensorParams(N_lines=512)}),
    "mpc-1 delay": (lambda: make_controller("mpc-1"), {"inverter": InverterParams(delay=2)}),
    "pi-1 shaft": (
        lambda: make_controller("pi-1"),
        {"mechanics": MechanicsParams(K_sh=300.0, J_L=1e-3)},
    ),
    "pi-1 dead time": (
        lambda: make_controller("pi-1"),
        {"inverter": InverterParams(dead_time=2e-6)},
    ),
    "pi-1 trip": (lambda: make_controller("pi-1"), {"sim": SimulationParams(i_trip=2.0)}),
    "bad command": (_NaNAtStep, {}),
    "bad command average": (_NaNAtStep, {"sim": SimulationParams(modulation="average")}),
}


@pytest.mark.parametrize("run", sorted(_RUNS))
def test_every_row_a_result_reads_is_written(run, monkeypatch):
    """The logs start uninitialized: filled with NaN instead of zeros, no result changes."""
    make, kw = _RUNS[run]

    def result(fill):
        monkeypatch.setattr(
            run_result,
            "_uninitialized",
            lambda shape, dtype: (
                np.full(shape + (np.dtype(dtype).itemsize // 8,), fill).view(dtype).reshape(shape)
            ),
        )
        try:
            return simulate(make(), tracking(0.02), progress=False, **kw)
        except SimulationDiverged as stop:
            return stop.result

    zeros, nans = result(0.0), result(np.nan)
    for name in _ARRAYS + ("t_fine", "i_abc", "w_L", "measured"):
        a, b = getattr(zeros, name), getattr(nans, name)
        assert (a is None) == (b is None)
        if a is not None:
            assert a.shape == b.shape and a.tobytes() == b.tobytes(), name
    assert zeros.status == nans.status


def test_plan_keeps_the_sign_of_zero():
    """``LoadTorque(T_0=-0.0) == LoadTorque(T_0=0.0)``, yet each run keeps its own zero."""
    args = (MotorParams(), InverterParams(), SimulationParams(), None, SensorParams())
    plus = Scenario("s", 0.01, SpeedReference(-0.0), LoadTorque(T_0=0.0))
    minus = Scenario("s", 0.01, SpeedReference(-0.0), LoadTorque(T_0=-0.0))
    assert plus == minus
    p_plus = run_plan(*args, plus, 10, 0, 0)
    p_minus = run_plan(*args, minus, 10, 0, 0)
    assert (
        math.copysign(1.0, p_plus.record.load.T_0) > 0 > math.copysign(1.0, p_minus.record.load.T_0)
    )
    d = p_plus.settings_of("motor")
    d["R"] = -1.0
    assert p_plus.settings_of("motor")["R"] == MotorParams().R


def test_default_simulation_settings_follow_the_environment(monkeypatch):
    sc = tracking(0.01)
    for integrator in ("exact", "rk4"):
        monkeypatch.setenv("PMSMLAB_INTEGRATOR", integrator)
        r = simulate(make_controller("pi-1"), sc, progress=False)
        assert r.settings["simulation"]["integrator"] == integrator
    monkeypatch.delenv("PMSMLAB_INTEGRATOR")
    assert simulate(make_controller("pi-1"), sc).settings["simulation"]["integrator"] == "exact"


def test_results_settings_are_their_own():
    sc = tracking(0.02)
    a = simulate(make_controller("pi-1"), sc, mechanics=MechanicsParams(), progress=False)
    a.settings["motor"]["R"] = -1.0
    a.settings["mechanics"]["J_L"] = -1.0
    b = simulate(make_controller("pi-1"), sc, mechanics=MechanicsParams(), progress=False)
    assert b.settings["motor"]["R"] == MotorParams().R
    assert b.settings["mechanics"]["J_L"] == MechanicsParams().J_L
