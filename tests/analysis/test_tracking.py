"""Tracking experiment of the paper (Figs. 2, 3, 5) and the metrics that summarize it.

Part 1 checks the metrics of :mod:`pmsmlab.analysis.metrics` on synthetic signals with known
answers. Part 2 runs PI-1, PI-2 and MPC-1 once (module fixture, through
:func:`pmsmlab.report.compare.compare`, switched SVM) on the tracking scenario and asserts
what the engine measures. Part 3 checks that the unconstrained MPC is offset-free under a
constant load when no limiter acts.

The assertions state measured behaviour (the numbers in the comments were measured with the
default parameters, switched mode); no controller is tuned to pass them.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pmsmlab.analysis.metrics import (
    overshoot_pct,
    recovery_time,
    rise_time,
    speed_dip,
    tracking_metrics,
)
from pmsmlab.control.base import LIMIT_CURRENT, LIMIT_VOLTAGE
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.result import SimulationResult, Snapshot
from pmsmlab.engine.scenario import Scenario, SpeedReference, tracking
from pmsmlab.engine.simulate import initial_state, simulate
from pmsmlab.params import MotorParams, SimulationParams
from pmsmlab.plant.load import LoadTorque
from pmsmlab.report.compare import compare, format_table

T_S = 1e-3
W_REF = 10.0
BAND = 0.01 * W_REF  # ±1 % of 10 rad/s
#: Settled i_d threshold (A). i_d* = 0 and every controller integrates the i_d error, so the
#: sampled i_d only keeps the residue of the switching pattern at the sample instants
#: (measured <= 4.5 mA for the PIs, <= 2.6 mA for the MPC); 10 mA is 0.3 % of the 3.6 A of
#: i_q the 30 N m load needs, and 2 % of the largest i_d transient (0.56 A, PI-1 start-up).
I_D_SETTLED = 0.01
#: Windows (s) in which every controller's currents have settled: the last 0.5 s before each
#: load event and before the end.
SETTLED = ((0.5, 1.0), (1.5, 2.0), (2.5, 3.0))


# --------------------------------------------------------------------------------------
# Part 1: metrics on synthetic signals
# --------------------------------------------------------------------------------------


def synthetic(
    t: np.ndarray,
    w_m: np.ndarray,
    w_ref: np.ndarray | float = W_REF,
    i_d: np.ndarray | None = None,
    i_q: np.ndarray | None = None,
    v_d: np.ndarray | None = None,
    v_q: np.ndarray | None = None,
    flags: np.ndarray | None = None,
    status: str = "ok",
) -> SimulationResult:
    n = t.size
    z = np.zeros(n)
    return SimulationResult(
        t=t,
        w_ref=np.broadcast_to(w_ref, t.shape).astype(float),
        w_m=w_m,
        i_d=z if i_d is None else i_d,
        i_q=z if i_q is None else i_q,
        v_d=z if v_d is None else v_d,
        v_q=z if v_q is None else v_q,
        T_L=z,
        theta_e=z,
        flags=np.zeros(n, dtype=np.int64) if flags is None else flags,
        energy=np.zeros((n, 4)),
        t_fine=t,
        i_abc=np.zeros((n, 3)),
        snapshot=Snapshot(k=n, x=np.zeros(10), controller_state=np.zeros(0)),
        settings={"controller": {"name": "SYN"}},
        status=status,
    )


def test_rise_time_of_a_first_order_step_is_ln9_tau() -> None:
    tau = 0.05
    t = np.arange(0, 1.0, T_S)
    w = W_REF * (1 - np.exp(-t / tau))
    # Linear interpolation between 1 ms samples of a 50 ms lag: error << 1e-4 relative.
    assert rise_time(t, w, 0.0, W_REF) == pytest.approx(math.log(9) * tau, rel=1e-4)
    assert math.log(9) == pytest.approx(2.197, abs=5e-4)
    assert overshoot_pct(w, 0.0, W_REF) == 0.0
    # A downward step is the same shape mirrored.
    assert rise_time(t, W_REF - w, W_REF, 0.0) == pytest.approx(math.log(9) * tau, rel=1e-4)


def test_rise_time_nan_when_never_reached() -> None:
    t = np.arange(0, 0.1, T_S)
    assert math.isnan(rise_time(t, 0.5 * W_REF * np.ones_like(t), 0.0, W_REF))
    assert math.isnan(rise_time(t, t, 1.0, 1.0))


def test_overshoot_of_a_second_order_step() -> None:
    zeta, w_n = 0.3, 60.0
    t = np.arange(0, 1.0, 1e-5)
    w_d = w_n * math.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * w_n * t) * (
        np.cos(w_d * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(w_d * t)
    )
    expected = 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))  # 37.23 %
    assert overshoot_pct(W_REF * y, 0.0, W_REF) == pytest.approx(expected, rel=1e-6)


def test_dip_and_recovery_of_a_known_disturbance_response() -> None:
    # After an event at t_e the speed is w_ref - a (t - t_e) exp(-(t - t_e)/tau): the dip is
    # a tau / e at t_e + tau.
    a, tau, t_e = 40.0, 0.02, 1.0
    t = np.arange(t_e, 2.0, 1e-5)
    s = t - t_e
    w = W_REF - a * s * np.exp(-s / tau)
    w_ref = np.full_like(t, W_REF)
    assert speed_dip(w, w_ref) == pytest.approx(a * tau / math.e, rel=1e-8)
    # Pure exponential recovery from d: inside ±tol from tau ln(d / tol).
    d = 2.0
    w = W_REF - d * np.exp(-s / tau)
    expected = tau * math.log(d / BAND)
    assert recovery_time(t, w, w_ref, t_e) == pytest.approx(expected, abs=1e-8)
    # Sampled at 1 ms the interpolated crossing is still within a fraction of a sample.
    ts = t[::100]
    assert recovery_time(ts, w[::100], w_ref[::100], t_e) == pytest.approx(expected, abs=2e-5)


def test_recovery_requires_staying_in_the_band() -> None:
    t = np.arange(0, 1.0, T_S)
    w_ref = np.full_like(t, W_REF)
    w = w_ref.copy()
    assert recovery_time(t, w, w_ref, 0.0) == 0.0
    w[100] = W_REF - 0.2  # one excursion at 0.1 s
    assert recovery_time(t, w, w_ref, 0.0) == pytest.approx(0.1 + 0.5e-3, abs=1e-12)
    w[-1] = W_REF + 0.2  # outside at the very end: not recovered
    assert math.isnan(recovery_time(t, w, w_ref, 0.0))
    # Exactly on the edge counts as inside.
    w[-1] = W_REF - BAND
    assert recovery_time(t, w, w_ref, 0.0) == pytest.approx(0.1 + 0.5e-3, abs=1e-12)


def test_tracking_metrics_on_a_synthetic_run() -> None:
    tau = 0.05
    t = np.arange(0, 3.0, T_S)
    w = W_REF * (1 - np.exp(-t / tau))
    for t_e, d in ((1.0, 1.0), (2.0, 3.0)):  # dips of 1 and 3 rad/s, exponential recovery
        after = t >= t_e
        w[after] -= d * np.exp(-(t[after] - t_e) / tau)
    i_d = np.where(t < 0.5, 0.2, 0.0)
    i_q = np.where(t < 1.0, 1.0, np.where(t < 2.0, 2.0, -4.0))
    v_d = np.full_like(t, -30.0)
    v_q = np.full_like(t, 40.0)
    v_q[1500] = 200.0  # one peak at 1.5 s, after the first event
    flags = np.zeros(t.size, dtype=np.int64)
    flags[[10, 20]] = [LIMIT_VOLTAGE, LIMIT_CURRENT]
    m = tracking_metrics(
        synthetic(t, w, i_d=i_d, i_q=i_q, v_d=v_d, v_q=v_q, flags=flags), (1.0, 2.0)
    )
    assert m.controller == "SYN"
    assert m.rise_time_s == pytest.approx(math.log(9) * tau, rel=1e-4)
    assert m.overshoot_pct == 0.0
    # Inside ±0.1 rad/s (1 % of 10) from tau ln(10 / 0.1) on.
    assert m.settling_time_s == pytest.approx(tau * math.log(100), rel=1e-3)
    # The tail of the step (< 1e-7 rad/s at 1 s) adds nothing visible to the dips.
    assert m.dips_rad_s == pytest.approx((1.0, 3.0), abs=1e-6)
    assert m.recoveries_s == pytest.approx((tau * math.log(10), tau * math.log(30)), rel=1e-3)
    assert m.event_peak_i_q_A == (2.0, 4.0)
    assert m.peak_i_q_A == 4.0
    assert m.peak_v_V == pytest.approx(math.hypot(30, 200))
    assert m.event_peak_v_V == pytest.approx((math.hypot(30, 200), 50.0))
    assert (m.peak_v_d_V, m.peak_v_q_V) == (30.0, 200.0)
    assert m.rms_i_d_A == pytest.approx(0.2 * math.sqrt(500 / 3000))
    assert m.limiter_active and m.limiter_flags == LIMIT_VOLTAGE | LIMIT_CURRENT
    assert (m.limiter_samples, m.limiter_last_s) == (2, pytest.approx(0.02))
    d = m.as_dict()
    for key in (
        "rise_time_s",
        "overshoot_pct",
        "dip_1_rad_s",
        "recovery_1_s",
        "dip_2_rad_s",
        "recovery_2_s",
        "peak_v_V",
        "peak_i_q_A",
        "rms_i_d_A",
        "limiter_active",
    ):
        assert key in d
    assert d["dip_2_rad_s"] == m.dips_rad_s[1]


def test_tracking_metrics_of_a_stopped_run_do_not_claim_recovery() -> None:
    t = np.arange(0, 1.5, T_S)
    w = np.full_like(t, W_REF)
    ok = tracking_metrics(synthetic(t, w), (1.0, 2.0))
    assert ok.recoveries_s[0] == 0.0 and math.isnan(ok.recoveries_s[1])  # no samples
    stopped = tracking_metrics(synthetic(t, w, status="current trip"), (1.0, 2.0))
    assert math.isnan(stopped.recoveries_s[0])
    assert stopped.settling_time_s == 0.0


# --------------------------------------------------------------------------------------
# Part 2: the paper's tracking experiment on the engine
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    return compare(["pi-1", "pi-2", "mpc-1"], tracking(), out), out


def window(r: SimulationResult, lo: float, hi: float) -> np.ndarray:
    return (r.t >= lo - 1e-9) & (r.t < hi - 1e-9)


@pytest.mark.slow
def test_compare_writes_runs_figure_and_table(runs) -> None:
    res, out = runs
    assert res.ok
    for name in ("pi-1", "pi-2", "mpc-1"):
        for suffix in (".csv", ".json", "_phase_currents.csv"):
            assert (out / f"{name}{suffix}").is_file()
    for f in ("compare.png", "compare.svg", "metrics.csv", "metrics.json"):
        assert (out / f).stat().st_size > 0
    lines = (out / "metrics.csv").read_text().splitlines()
    head = lines[0].split(",")
    for col in (
        "controller",
        "rise_time_s",
        "overshoot_pct",
        "dip_1_rad_s",
        "recovery_1_s",
        "dip_2_rad_s",
        "recovery_2_s",
        "peak_v_V",
        "peak_i_q_A",
        "rms_i_d_A",
        "limiter_active",
    ):
        assert col in head
    assert [ln.split(",")[0] for ln in lines[1:]] == ["PI-1", "PI-2", "MPC-1"]
    doc = json.loads((out / "metrics.json").read_text())
    pi2 = doc["controllers"][1]
    assert pi2["controller"] == "PI-2" and pi2["recovery_1_s"] is None  # NaN -> null
    table = format_table(res.metrics.values())
    assert "PI-1" in table and "MPC-1" in table and res.table() == table


@pytest.mark.slow
@pytest.mark.parametrize("name", ["pi-1", "pi-2", "mpc-1"])
def test_every_controller_reaches_the_reference_with_i_d_near_zero(runs, name) -> None:
    r = runs[0].results[name]
    sel = window(r, 0.9, 1.0)  # last 100 ms before the first load step
    assert np.all(np.abs(r.w_m[sel] - W_REF) <= BAND)
    for lo, hi in SETTLED:
        assert np.max(np.abs(r.i_d[window(r, lo, hi)])) < I_D_SETTLED, (lo, hi)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["pi-1", "mpc-1"])
def test_pi1_and_mpc_recover_within_1pct_before_the_next_event(runs, name) -> None:
    m = runs[0].metrics[name]
    r = runs[0].results[name]
    for i, (lo, hi) in enumerate(((1.0, 2.0), (2.0, 3.0))):
        assert m.recovered(i) and m.recoveries_s[i] < hi - lo
        sel = window(r, lo + m.recoveries_s[i] + T_S, hi)
        assert np.all(np.abs(r.w_m[sel] - W_REF) <= BAND)
    # Measured: PI-1 113 ms and 67 ms; MPC-1 8 ms and 4 ms.
    assert m.recoveries_s[0] < 0.2 and m.recoveries_s[1] < 0.2


@pytest.mark.slow
def test_pi2_does_not_recover_within_the_second_after_a_load_step(runs) -> None:
    m = runs[0].metrics["pi-2"]
    r = runs[0].results["pi-2"]
    assert not m.recovered(0) and not m.recovered(1)
    # Still below the band at the next event (measured: 3.1 % before 2 s, 2.0 % at 3 s) and
    # still creeping up: the slow integral of ω_z = 300 B_m/J.
    for lo, hi in ((1.0, 2.0), (2.0, 3.0)):
        sel = window(r, lo, hi)
        w = r.w_m[sel]
        assert W_REF - w[-1] > BAND
        assert w[-1] > w[len(w) // 2]
    # PI-1, same current loops and proportional gain, recovers; PI-2 dips deeper too.
    pi1 = runs[0].metrics["pi-1"]
    assert all(d2 > d1 for d1, d2 in zip(pi1.dips_rad_s, m.dips_rad_s, strict=True))


@pytest.mark.slow
def test_mpc_dips_less_than_pi1_at_each_load_step(runs) -> None:
    mpc = runs[0].metrics["mpc-1"]
    pi1 = runs[0].metrics["pi-1"]
    # Measured: 0.23 vs 1.34 rad/s at 20 N m, 0.11 vs 0.67 rad/s at 30 N m.
    for d_mpc, d_pi in zip(mpc.dips_rad_s, pi1.dips_rad_s, strict=True):
        assert d_mpc < d_pi


@pytest.mark.slow
def test_limiters_bind_only_at_start_up(runs) -> None:
    # The voltage limit acts in the first periods of the 0 -> 10 rad/s step (PI-1 2, PI-2 1,
    # MPC-1 13 periods) and never at the load steps; the i_q limit (20 A) never.
    for name, m in runs[0].metrics.items():
        assert m.limiter_flags == LIMIT_VOLTAGE, name
        assert m.limiter_last_s < 0.05, name


# --------------------------------------------------------------------------------------
# Part 3: the unconstrained MPC is offset-free under a constant load
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["mpc-1", "mpc-2"])
@pytest.mark.parametrize("modulation", ["switched", "average"])
def test_mpc_has_no_steady_state_error_under_constant_load(name, modulation) -> None:
    """Start at the steady state of 10 rad/s under 20 N m (plant and controller memory), step
    the reference by +0.5 rad/s at 0.1 s, and look at the last 0.5 s of 2 s: no limiter acts
    and the speed error has no offset. The Δu formulation carries the output in its state,
    so at a steady state of the loop the predicted error must be zero whatever the load.
    The switched plant leaves a sampling ripple (measured max 3e-4 rad/s, mean 7e-7 rad/s);
    the average plant is exact to rounding.
    """
    m = MotorParams()
    T_L = 20.0
    i_q = (T_L + m.B_m * W_REF) / (1.5 * m.k_e)
    v_d = -m.n_p * W_REF * m.L_e * i_q
    v_q = m.R * i_q + m.k_e * W_REF
    sc = Scenario(
        "small-step",
        2.0,
        SpeedReference(w_0=W_REF, steps=((0.1, W_REF + 0.5),)),
        LoadTorque.constant(T_L),
    )
    start = Snapshot(
        k=0,
        x=initial_state(0.0, i_q, W_REF),
        controller_state=np.array([v_d, v_q, 0.0, i_q, W_REF, 1.0, 0.0]),
    )
    r = simulate(
        make_controller(name), sc, sim=SimulationParams(modulation=modulation), start=start
    )
    final = window(r, 1.5, 2.0)
    assert np.all(r.flags[final] == 0)
    assert np.all(r.flags == 0)  # nowhere, so the MPC is the linear law
    err = r.w_ref[final] - r.w_m[final]
    if modulation == "switched":
        assert abs(np.mean(err)) < 1e-5
        assert np.max(np.abs(err)) < 1e-3
    else:
        assert np.max(np.abs(err)) < 1e-9
    # For scale: the same 20 N m step dips the speed by 0.23 rad/s (tracking run).
