"""The large-signal comparison: PI-1, the clipped MPC-1 and the constrained
MPC-1c on ``large-step``; and the small-signal sweeps of MPC-1c against MPC-1."""

from __future__ import annotations

import numpy as np
import pytest

from pmsmlab.analysis.sweep import SweepSettings, run_sweep
from pmsmlab.engine.scenario import get_scenario
from pmsmlab.params import MotorParams
from pmsmlab.report.compare import compare
from pmsmlab.report.sweeps import rows

I_MAX = 20.0


@pytest.fixture(scope="module")
def large(tmp_path_factory):
    return compare(
        ["pi-1", "mpc-1", "mpc-1c"],
        "large-step",
        tmp_path_factory.mktemp("large"),
        formats=("png",),
    )


def test_scenario() -> None:
    sc = get_scenario("large-step")
    assert sc.t_end == 1.5 and sc.events == (1.0,)
    assert sc.speed_ref(0.0) == 25.0 and sc.load(np.array([0.99, 1.0])).tolist() == [0, 30]


def test_constrained_mpc_uses_the_hexagon_without_overmodulating(large) -> None:
    """Measured: MPC-1c use of the hexagon 1.000 (MPC-1 0.733), no overmodulated period."""
    lim = large.limits
    assert lim["mpc-1c"].overmodulation_samples == 0
    assert not np.any(large.results["mpc-1c"].flags & 4)
    assert lim["mpc-1c"].hexagon_use_max == pytest.approx(1.0, abs=1e-6)
    assert lim["mpc-1"].hexagon_use_max < 0.75
    assert lim["mpc-1c"].qp_not_converged == 0


def test_constrained_mpc_keeps_the_current_limit(large) -> None:
    r = large.results["mpc-1c"]
    assert np.max(np.hypot(r.i_d, r.i_q)) <= 1.01 * I_MAX  # measured 18.38 A


def test_constrained_mpc_is_faster_without_overshoot(large) -> None:
    """Measured t_90: MPC-1c 31.6 ms, MPC-1 52.3 ms, PI-1 51.5 ms; overshoot 0.003 %."""
    lim, met = large.limits, large.metrics
    assert lim["mpc-1c"].t_90_s < 0.7 * lim["mpc-1"].t_90_s
    assert met["mpc-1c"].overshoot_pct <= 2.0
    assert met["mpc-1c"].dips_rad_s[0] < met["mpc-1"].dips_rad_s[0]


@pytest.mark.parametrize("kind", ["stiffness", "bode"])
def test_small_signal_sweeps_equal_mpc_1(kind: str) -> None:
    """Where no constraint is active in the window, MPC-1c's sweep is MPC-1's (0.05 dB);
    the limiters column says where one was."""
    s = SweepSettings(kind=kind, frequencies=(3.0, 20.0, 80.0))
    table = rows(
        run_sweep(s, ["mpc-1", "mpc-1c"], MotorParams(), executor="serial", progress=False)
    )
    by = {(r["controller"], r["frequency_hz"]): r for r in table}
    for f in s.frequencies:
        a, b = by[("MPC-1", f)], by[("MPC-1c", f)]
        assert b["limiters"] == "" and not b["limiter_active"]
        db = "stiffness_db" if kind == "stiffness" else "gain_db"
        assert abs(a[db] - b[db]) <= 0.05
        assert abs(a["phase_deg"] - b["phase_deg"]) <= 0.5


def test_sweep_reports_where_constraints_were_active() -> None:
    """A Bode point too large for the limits (10 rad/s at 20 Hz needs ~200 N m): the row's
    limiters name the constrained MPC's voltage and current constraints."""
    s = SweepSettings(kind="bode", frequencies=(20.0,), amplitude=10.0)
    (row,) = rows(run_sweep(s, ["mpc-1c"], MotorParams(), executor="serial", progress=False))
    assert row["limiter_active"]
    assert set(row["limiters"].split("+")) >= {"voltage", "i_q*"}


@pytest.mark.parametrize("prediction", ["euler", "exact"])
def test_constrained_mpc_with_delay_needs_the_exact_prediction(prediction: str) -> None:
    """With one period of delay at 25 rad/s (beyond the Euler compensation's 21.4 rad/s):
    the exact prediction settles (measured tail error 1.1e-3 rad/s, t_90 32.2 ms, on the
    hexagon's edge in 1.9 % of the periods); the Euler one rides the hexagon in a limit
    cycle (0.75 rad/s, on the edge 68 % of the time)."""
    from pmsmlab.analysis.large_signal import limit_metrics
    from pmsmlab.control.registry import make_controller
    from pmsmlab.engine.scenario import large_step
    from pmsmlab.engine.simulate import simulate
    from pmsmlab.params import InverterParams

    inv = InverterParams(delay=True)
    ctrl = make_controller("mpc-1c", MotorParams(), inv, prediction=prediction)
    r = simulate(ctrl, large_step(), inverter=inv)
    lim = limit_metrics(r)
    tail = np.max(np.abs(r.w_m[-300:] - 25.0))
    assert lim.overmodulation_samples == 0 and lim.peak_i_A <= 1.01 * I_MAX
    if prediction == "exact":
        assert tail < 5e-3 and lim.hexagon_edge_pct < 5.0 and lim.t_90_s < 0.04
    else:
        assert tail > 0.1 and lim.hexagon_edge_pct > 30.0
