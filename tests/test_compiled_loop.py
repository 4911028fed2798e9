"""The compiled control loop (controller step and plant period in one numba function) gives
the same run as the Python loop, for every controller and option it covers."""

from __future__ import annotations

import numpy as np
import pytest

from pmsmlab.cli.main import main
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.compiled import ENGINE_ENV
from pmsmlab.engine.scenario import tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError, SimulationDiverged
from pmsmlab.params import InverterParams, SalientMotorParams, SimulationParams

IPM = SalientMotorParams(L_d=30e-3, L_q=50e-3)
SIGNALS = ("w_m", "i_d", "i_q", "v_d", "v_q", "theta_e", "flags", "energy", "i_abc")

CASES = {
    "pi-1": ("pi-1", None, {}),
    "pi-2": ("pi-2", None, {}),
    "pi-1 ff backward": ("pi-1", None, {"feedforward": True, "discretization": "backward"}),
    "pi-2 tustin": ("pi-2", None, {"discretization": "tustin"}),
    "pi-1 limits": ("pi-1", None, {"v_max": 60.0, "i_q_max": 2.0}),
    "pi-1 ipmsm": ("pi-1", IPM, {}),
    "mpc-1": ("mpc-1", None, {}),
    "mpc-2": ("mpc-2", None, {}),
    "mpc-1 clipped": ("mpc-1", None, {"v_max": 60.0}),
    "mpc-2 ipmsm": ("mpc-2", IPM, {}),
}


def _pair(name, motor, options, inverter=None, **kw):
    runs = {}
    for engine in ("python", "compiled"):
        ctrl = make_controller(name, motor, inverter, **options)
        runs[engine] = (
            simulate(ctrl, tracking(), motor=motor, inverter=inverter, engine=engine, **kw),
            ctrl,
        )
    return runs["python"], runs["compiled"]


def _assert_same(a, b):
    for sig in SIGNALS:
        x, y = getattr(a, sig), getattr(b, sig)
        assert x.shape == y.shape, sig
        # the arithmetic is the same operations in the same order: bit for bit (the issue
        # asks for 1e-9; equality is what holds)
        assert np.array_equal(x, y), (sig, np.max(np.abs(x - y)))
    assert np.array_equal(a.snapshot.x, b.snapshot.x)
    assert np.array_equal(a.snapshot.controller_state, b.snapshot.controller_state)


DELAY = InverterParams(delay=1)


@pytest.mark.parametrize("motor", [None, IPM], ids=["spm", "ipmsm"])
@pytest.mark.parametrize("name", ["mpc-1d", "mpc-2d"])
def test_compiled_delay_compensated_equals_python(name, motor):
    """mpc-1d/2d on a one-period delay: the one-step prediction included, bit for bit."""
    (a, ca), (b, cb) = _pair(name, motor, {}, DELAY)
    _assert_same(a, b)
    assert np.array_equal(ca.get_state(), cb.get_state())


@pytest.mark.parametrize("motor", [None, IPM], ids=["spm", "ipmsm"])
@pytest.mark.parametrize("name", ["mpc-1", "mpc-2", "mpc-1d"])
def test_compiled_exact_prediction_agrees(name, motor):
    """The exact prediction's matrix-vector products are numba's, not NumPy's: the last
    bits may differ, so the two runs agree to 1e-9 of each signal's range, not exactly."""
    inverter = DELAY if name.endswith("d") else None
    (a, _), (b, _) = _pair(name, motor, {"prediction": "exact"}, inverter)
    for sig in ("w_m", "i_d", "i_q", "v_d", "v_q"):
        x, y = getattr(a, sig), getattr(b, sig)
        assert np.max(np.abs(x - y)) <= 1e-9 * np.ptp(x), sig
    assert np.array_equal(a.flags, b.flags)


@pytest.mark.parametrize("case", CASES)
def test_compiled_equals_python_on_tracking(case):
    name, motor, options = CASES[case]
    (a, ca), (b, cb) = _pair(name, motor, options)
    _assert_same(a, b)
    assert ca.flags == cb.flags
    if case.endswith("limits") or case.endswith("clipped"):
        assert (a.flags & 1).any()  # the limiters did act, so their branches are compared
    if "pi" in name:
        assert ca.i_d_ref == cb.i_d_ref and ca.i_q_ref == cb.i_q_ref


def test_compiled_equals_python_average_modulation():
    (a, _), (b, _) = _pair("mpc-1", None, {}, sim=SimulationParams(modulation="average"))
    _assert_same(a, b)


def test_compiled_snapshot_continues_on_either_path():
    sc = tracking()
    full = simulate(make_controller("pi-2"), sc, engine="python")
    half = tracking(t_end=1.5)  # the continuation runs 1.5 s on from the snapshot
    ctrl = make_controller("pi-2")
    first = simulate(ctrl, half, engine="compiled")
    rest = simulate(make_controller("pi-2"), half, start=first.snapshot, engine="python")
    n = first.w_m.size
    assert np.array_equal(full.w_m[:n], first.w_m)
    assert np.array_equal(full.w_m[n:], rest.w_m)


def test_compiled_divergence_reports_the_same_run():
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


@pytest.mark.parametrize(
    "name,options",
    [("mpc-1c", {}), ("mpc-2c", {}), ("open-loop", {})],
)
def test_python_only_controllers(name, options):
    inverter = InverterParams()
    ctrl = make_controller(name, None, inverter, **options)
    assert getattr(ctrl, "compiled", lambda: None)() is None
    with pytest.raises(ParameterError, match="engine"):
        simulate(ctrl, tracking(), inverter=inverter, engine="compiled")


def test_engine_refused():
    with pytest.raises(ParameterError, match="engine"):
        simulate(make_controller("pi-1"), tracking(), engine="numba")


def test_auto_takes_the_compiled_loop_and_env_forces_python(monkeypatch):
    calls = []
    ctrl = make_controller("mpc-1")
    original = ctrl.compiled
    monkeypatch.setattr(ctrl, "compiled", lambda: calls.append(1) or original())
    simulate(ctrl, tracking())
    assert calls == [1]
    monkeypatch.setenv(ENGINE_ENV, "python")
    simulate(ctrl, tracking())
    assert calls == [1]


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
    from pmsmlab.engine import simulate as engine_simulate
    from pmsmlab.errors import RunInterrupted

    monkeypatch.setattr(engine_simulate, "_CHUNK", 1000)
    full = simulate(make_controller(name), tracking(), engine="python")
    ctrl = make_controller(name)
    real = ctrl.compiled

    def interrupting():
        fused = real()
        run = fused.run

        def run_then_interrupt(*args):
            run(*args)  # the chunk completes, then the signal is seen
            raise KeyboardInterrupt

        fused.run = run_then_interrupt
        return fused

    monkeypatch.setattr(ctrl, "compiled", interrupting)
    with pytest.raises(RunInterrupted) as exc:
        simulate(ctrl, tracking())
    part = exc.value.result
    assert part.t.size == 1000 and part.snapshot.k == 1000
    assert np.array_equal(part.w_m, full.w_m[:1000])
    rest = simulate(
        make_controller(name), tracking(t_end=2.0), start=part.snapshot, engine="python"
    )
    assert np.array_equal(rest.w_m, full.w_m[1000:])
    assert np.array_equal(rest.snapshot.controller_state, full.snapshot.controller_state)
