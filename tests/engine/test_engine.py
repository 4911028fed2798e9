"""Engine behaviour a user relies on: replay, loads, trips, snapshots."""

import math

import numpy as np
import pytest

from pmsmlab.control.base import Controller
from pmsmlab.control.open_loop import OpenLoop
from pmsmlab.engine.scenario import Scenario, SpeedReference, tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError, PmsmlabError, SimulationDiverged
from pmsmlab.params import SimulationParams
from pmsmlab.plant.load import LoadTorque

SHORT = Scenario(name="short", t_end=0.05, load=LoadTorque.constant(5.0))


def test_replay_sequence_equals_constant_and_csv(tmp_path):
    base = simulate(OpenLoop(10.0, 100.0), SHORT)
    seq = np.tile([10.0, 100.0], (50, 1))
    rep = simulate(OpenLoop(sequence=seq), SHORT)
    np.testing.assert_array_equal(base.w_m, rep.w_m)
    f = tmp_path / "v.csv"
    base.write(tmp_path, "run")
    rep_csv = simulate(OpenLoop.from_csv(tmp_path / "run.csv"), SHORT)
    np.testing.assert_allclose(rep_csv.i_q, base.i_q, rtol=1e-7)
    f.write_text("a,b\n1,2\n")
    with pytest.raises(PmsmlabError, match="v_d_V and v_q_V"):
        OpenLoop.from_csv(f)
    with pytest.raises(ParameterError, match="open_loop.sequence"):
        OpenLoop(sequence=np.zeros((3, 3)))


def test_callable_load_equals_builtin_terms():
    """A Python callable runs through the same integrator, interpreted."""
    sc_b = Scenario(name="b", t_end=0.02, load=LoadTorque(T_0=2.0, A=5.0, f=30.0, b_1=0.1))
    sc_c = Scenario(
        name="c",
        t_end=0.02,
        load=LoadTorque(func=lambda t, w: 2.0 + 5.0 * math.sin(2 * math.pi * 30.0 * t) + 0.1 * w),
    )
    a = simulate(OpenLoop(0.0, 150.0), sc_b)
    b = simulate(OpenLoop(0.0, 150.0), sc_c)
    np.testing.assert_allclose(b.w_m, a.w_m, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b.T_L, a.T_L, rtol=1e-12)


def test_load_steps_are_totals_and_logged():
    res = simulate(OpenLoop(), tracking(t_end=2.5))
    assert res.T_L[999] == 0.0 and res.T_L[1000] == 20.0 and res.T_L[2000] == 30.0


def test_current_trip_keeps_partial_results():
    with pytest.raises(SimulationDiverged) as exc:
        simulate(OpenLoop(0.0, 100.0), SHORT, sim=SimulationParams(i_trip=1.0))
    msg = str(exc.value)
    assert "t = 0.001 s" in msg and "i_trip = 1 A" in msg
    assert exc.value.result.t.size == 1


class _Nan(Controller):
    name = "nan"

    def reset(self):
        pass

    def step(self, k, i_d, i_q, w_m, w_ref):
        return (0.0, math.nan) if k >= 3 else (0.0, 10.0)


def test_nan_reports_time_and_quantity():
    msg = r"t = 0.003 s: controller nan returned a non-finite v_q"
    with pytest.raises(SimulationDiverged, match=msg) as exc:
        simulate(_Nan(), SHORT)
    assert exc.value.result.t.size == 4


def test_snapshot_continuation_is_seamless():
    sc = Scenario(
        name="s",
        t_end=0.4,
        speed_ref=SpeedReference(w_0=3.0),
        load=LoadTorque.step_profile([(0.3, 10.0)]),
    )
    whole = simulate(OpenLoop(), sc)
    half = simulate(OpenLoop(), Scenario(name="s", t_end=0.2, load=sc.load))
    rest = simulate(
        OpenLoop(),
        Scenario(name="s", t_end=0.2, speed_ref=sc.speed_ref, load=sc.load),
        start=half.snapshot,
    )
    np.testing.assert_array_equal(np.concatenate([half.w_m, rest.w_m]), whole.w_m)
    np.testing.assert_array_equal(rest.t, whole.t[200:])


def test_long_simulation_shows_progress(monkeypatch, terminal):
    import pmsmlab.engine.chunks as chunks
    from pmsmlab.api import make_controller, simulate, tracking

    term = terminal()
    monkeypatch.setattr(chunks, "PROGRESS_PERIODS", 1000)
    simulate(make_controller("pi-1"), tracking(t_end=10.0))
    assert "simulate" in term.getvalue() and "period" in term.getvalue()
