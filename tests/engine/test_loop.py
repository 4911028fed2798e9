"""The engine's one loop: its compiled and interpreted forms, the choice between them, a
run continued from a snapshot, divergence, Ctrl-C, and the compiled loop's cache."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from pmsmlab.cli.main import main
from pmsmlab.control.base import Controller
from pmsmlab.control.registry import make_controller
from pmsmlab.engine import loop as engine_loop
from pmsmlab.engine.loop import ENGINE_ENV
from pmsmlab.engine.scenario import tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError, SimulationDiverged
from pmsmlab.params import InverterParams, SensorParams, SimulationParams

SIGNALS = ("w_m", "i_d", "i_q", "v_d", "v_q", "theta_e", "flags", "energy", "i_abc")


def _assert_same(a, b):
    for sig in SIGNALS:
        x, y = getattr(a, sig), getattr(b, sig)
        assert x.shape == y.shape, sig
        assert np.array_equal(x, y), (sig, np.max(np.abs(x - y)))
    assert np.array_equal(a.snapshot.x, b.snapshot.x)
    assert np.array_equal(a.snapshot.controller_state, b.snapshot.controller_state)


def test_a_snapshot_continues_into_the_uninterrupted_run_in_either_form():
    sc = tracking()
    full = simulate(make_controller("pi-2"), sc, engine="python")
    half = tracking(t_end=1.5)  # the continuation runs 1.5 s on from the snapshot
    ctrl = make_controller("pi-2")
    first = simulate(ctrl, half, engine="compiled")
    rest = simulate(make_controller("pi-2"), half, start=first.snapshot, engine="python")
    n = first.w_m.size
    assert np.array_equal(full.w_m[:n], first.w_m)
    assert np.array_equal(full.w_m[n:], rest.w_m)


def test_a_divergence_reports_the_run_up_to_the_trip_in_either_form():
    out = []
    for engine in ("python", "compiled"):
        with pytest.raises(SimulationDiverged) as exc:
            simulate(
                make_controller("mpc-1"),
                tracking(),
                sim=SimulationParams(i_trip=2.0),
                engine=engine,
            )
        out.append(exc.value)
    assert str(out[0]) == str(out[1])
    _assert_same(out[0].result, out[1].result)


class _PythonOnly(Controller):
    """A controller with a Python step only."""

    name = "python-only"

    def reset(self):
        pass

    def step(self, k, i_d, i_q, w_m, w_ref):
        return 0.0, 0.0


def test_a_python_step_refuses_the_compiled_loop():
    ctrl = _PythonOnly()
    assert ctrl.compiled_step() is None
    with pytest.raises(ParameterError, match="has no compiled step"):
        simulate(ctrl, tracking(t_end=0.01), engine="compiled")
    assert simulate(ctrl, tracking(t_end=0.01)).status == "ok"


def test_every_built_in_has_a_compiled_step():
    names = ("open-loop", "pi-1", "pi-2", "mpc-1", "mpc-2", "mpc-1d", "mpc-2d", "mpc-1c", "mpc-2c")
    for name in names:
        assert make_controller(name, inverter=InverterParams(delay=1)).compiled_step(), name


def test_engine_refused():
    with pytest.raises(ParameterError, match="engine"):
        simulate(make_controller("pi-1"), tracking(), engine="numba")


def test_auto_takes_the_compiled_loop_and_env_forces_python(monkeypatch):
    built = []
    real = engine_loop.compiled_loop
    monkeypatch.setattr(
        "pmsmlab.engine.simulate.compiled_loop",
        lambda step, *a, **kw: built.append(step) or real(step, *a, **kw),
    )
    ctrl = make_controller("mpc-1")
    simulate(ctrl, tracking(t_end=0.01))
    assert built == [ctrl.compiled_function()]  # the step's code, its record's branches
    assert built[0].py_func.__code__ is type(ctrl).step_function.py_func.__code__
    monkeypatch.setenv(ENGINE_ENV, "python")
    simulate(ctrl, tracking(t_end=0.01))
    assert len(built) == 1


def test_cli_python_loop_flag(tmp_path, monkeypatch):
    monkeypatch.delenv(ENGINE_ENV, raising=False)
    monkeypatch.setenv(ENGINE_ENV, "")  # restored after the test
    files = {}
    for flag in ([], ["--python-loop"]):
        out = tmp_path / ("py" if flag else "c")
        assert (
            main(
                [
                    "simulate",
                    "--controller",
                    "mpc-1",
                    "--t-end",
                    "0.2",
                    "--no-plot",
                    "--out",
                    str(out),
                    *flag,
                ]
            )
            == 0
        )
        files[bool(flag)] = {p.name: p.read_bytes() for p in out.glob("*.csv")}
    import os

    assert os.environ[ENGINE_ENV] == "python"
    assert files[True] and files[True] == files[False]


@pytest.mark.parametrize("name", ["pi-1", "mpc-1"])
def test_ctrl_c_during_a_compiled_chunk_keeps_a_consistent_run(name, monkeypatch):
    """Ctrl-C surfaces when the compiled chunk returns: the result holds the periods that
    chunk completed, and its snapshot continues exactly into the uninterrupted run."""
    from pmsmlab.engine import chunks
    from pmsmlab.engine import simulate as engine_simulate
    from pmsmlab.errors import RunInterrupted

    monkeypatch.setattr(chunks, "CHUNK", 1000)
    full = simulate(make_controller(name), tracking(), engine="python")
    real = engine_loop.compiled_loop

    def interrupting(step, *a, **kw):
        loop = real(step, *a, **kw)

        def run_then_interrupt(*args):
            loop(*args)  # the chunk completes, then the signal is seen
            raise KeyboardInterrupt

        return run_then_interrupt

    monkeypatch.setattr(engine_simulate, "compiled_loop", interrupting)
    with pytest.raises(RunInterrupted) as exc:
        simulate(make_controller(name), tracking())
    part = exc.value.result
    assert part.t.size == 1000 and part.snapshot.k == 1000
    assert np.array_equal(part.w_m, full.w_m[:1000])
    rest = simulate(
        make_controller(name), tracking(t_end=2.0), start=part.snapshot, engine="python"
    )
    assert np.array_equal(rest.w_m, full.w_m[1000:])
    assert np.array_equal(rest.snapshot.controller_state, full.snapshot.controller_state)


def test_the_compiled_loop_is_one_per_step_and_cached():
    """One loop per compiled step, from the one source, each under its own name in numba's
    cache (a jitted function passed as an argument would be recompiled by every process)."""
    pi, mpc = (make_controller(n).compiled_step().step for n in ("pi-1", "mpc-1"))
    a, b = engine_loop.compiled_loop(pi), engine_loop.compiled_loop(mpc)
    assert a is engine_loop.compiled_loop(pi) and a is not b
    assert a.py_func.__code__ is b.py_func.__code__ is engine_loop.run_periods.__code__
    assert a.py_func.__qualname__ != b.py_func.__qualname__


@pytest.mark.slow
def test_a_second_process_loads_the_loop_from_the_cache():
    """The loop compiled with a step here (or loaded from the cache) is loaded from numba's
    cache by a fresh process, not compiled again."""
    simulate(make_controller("open-loop"), tracking(t_end=0.002))
    code = (
        "from pmsmlab.control.registry import make_controller;"
        "from pmsmlab.engine.loop import compiled_loop;"
        "from pmsmlab.engine.scenario import tracking;"
        "from pmsmlab.engine.simulate import simulate;"
        "c = make_controller('open-loop'); simulate(c, tracking(t_end=0.002));"
        "from pmsmlab.params import InverterParams, MotorParams, SimulationParams;"
        "from pmsmlab.plant.paths import path_of;"
        "from pmsmlab.plant.records import load_record, plant_record;"
        "r = plant_record(MotorParams(), InverterParams(), SimulationParams(), load_record());"
        "s = compiled_loop(c.compiled_step().step, path=path_of(r), sensed=False).stats;"
        "print(sum(s.cache_hits.values()), sum(s.cache_misses.values()))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=dict(os.environ), capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["1", "0"]


_SENSORS = SensorParams(N_lines=1024, adc_bits=12, sigma_i=0.01, seed=3)


@pytest.mark.parametrize(
    "name, options, inverter, sensors",
    [
        ("open-loop", {}, InverterParams(), None),
        ("pi-1", {}, InverterParams(), _SENSORS),
        ("mpc-1", {"prediction": "exact"}, InverterParams(), None),
        ("mpc-2", {}, InverterParams(), _SENSORS),
        ("mpc-1d", {}, InverterParams(delay=1), None),
        ("mpc-2d", {"prediction": "exact"}, InverterParams(delay=1), _SENSORS),
    ],
)
def test_compiled_loop_gives_the_python_loops_bits(name, options, inverter, sensors):
    """The open loop, the delay-compensated and exact-prediction MPCs and the sensors in the
    compiled loop: the same bits as the interpreted loop."""
    runs = []
    for engine in ("python", "compiled"):
        ctrl = make_controller(name, None, inverter, **options)
        kw = {} if sensors is None else {"sensors": sensors}
        runs.append(simulate(ctrl, tracking(t_end=0.3), inverter=inverter, engine=engine, **kw))
    _assert_same(runs[0], runs[1])
    if sensors is not None:
        assert np.array_equal(runs[0].measured, runs[1].measured)
