"""Inverter non-idealities in the engine (docs/model.md, "Inverter non-idealities"): dead time with
its extra intervals and device drops against an independent solve_ivp reference, the power balance,
the PI's extra v_q, the N-period delay, and bad input."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pmsmlab.cli.main import main
from pmsmlab.control.open_loop import OpenLoop
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import Scenario, tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError
from pmsmlab.params import InverterParams, MotorParams, SimulationParams

MOTOR = MotorParams()
SQ3 = math.sqrt(3.0)


def _rhs(t, y, v_al, v_be, R, m, T_L):
    """The PMSM in the stationary frame (not the engine's dq form): magnet flux
    λ_αβ = λ_m [sin θ, −cos θ], so e_αβ = ω_r λ_m [cos θ, sin θ]."""
    i_al, i_be, w, th = y
    lam = m.k_e / m.n_p
    w_r = m.n_p * w
    T_e = 1.5 * m.k_e * (i_al * math.cos(th) + i_be * math.sin(th))
    return [
        (v_al - R * i_al - w_r * lam * math.cos(th)) / m.L_e,
        (v_be - R * i_be - w_r * lam * math.sin(th)) / m.L_e,
        (T_e - m.B_m * w - T_L(t, w)) / m.J,
        w_r,
    ]


def _phase(y):
    i_al, i_be = y[0], y[1]
    return (i_al, -0.5 * i_al + 0.5 * SQ3 * i_be, -0.5 * i_al - 0.5 * SQ3 * i_be)


def _sign(v):
    return 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)


class _Bridge:
    """One period of the two-level bridge with dead time, written independently of
    pmsmlab.plant.deadtime: commanded edges from min-max SVM duties, each actual edge
    decided by the sign of its phase current when its command comes."""

    def __init__(self, v_al, v_be, inv):
        v = (v_al, -0.5 * v_al + 0.5 * SQ3 * v_be, -0.5 * v_al - 0.5 * SQ3 * v_be)
        v0 = -0.5 * (max(v) + min(v))
        self.T = inv.T_s
        self.inv = inv
        duty = [min(1.0, max(0.0, 0.5 + (vx + v0) / inv.V_dc)) for vx in v]
        self.legs = [1 if d >= 1.0 else 0 for d in duty]
        self.cmds = sorted(
            [(0.5 * (1 - d) * self.T, x, 1) for x, d in enumerate(duty) if 0 < d < 1]
            + [(0.5 * (1 + d) * self.T, x, 0) for x, d in enumerate(duty) if 0 < d < 1],
            key=lambda c: (c[0], -c[2]),
        )
        self.pending = {}

    def advance(self, t, i_abc):
        for x, (tp, target) in list(self.pending.items()):
            if tp <= t:
                self.legs[x] = target
                del self.pending[x]
        while self.cmds and self.cmds[0][0] <= t:
            _, x, target = self.cmds.pop(0)
            if target == 0 and x in self.pending:
                del self.pending[x]
                continue
            if self.legs[x] == target:
                continue
            i = i_abc[x]
            rising = target == 1
            wait = (
                0.5 * self.inv.dead_time
                if i == 0
                else (self.inv.dead_time if (i > 0) == rising else 0.0)
            )
            t_act = min(t + wait, self.T)
            if t_act <= t:
                self.legs[x] = target
            else:
                self.pending[x] = (t_act, target)
        nxt = [self.T] + [c[0] for c in self.cmds[:1]] + [tp for tp, _ in self.pending.values()]
        return min(nxt)

    def voltage(self, i_abc):
        V_0 = self.inv.V_0
        v = [self.inv.V_dc * s - _sign(i) * V_0 for s, i in zip(self.legs, i_abc, strict=True)]
        return (2 * v[0] - v[1] - v[2]) / 3, (v[1] - v[2]) / SQ3


def reference_run(inv, v_dq, n_periods, T_L=lambda t, w: 0.0):
    """Open loop with a constant dq command, delay ``inv.delay``; one solve_ivp call (DOP853,
    rtol 1e-10) per interval. Returns [i_d, i_q, w_m] at the samples and the largest number
    of intervals in a period."""
    T_s, n_p = inv.T_s, MOTOR.n_p
    R = MOTOR.R + inv.r_on
    y = np.zeros(4)
    queue = [(0.0, 0.0)] * inv.delay
    out = np.zeros((n_periods, 3))
    most = 0
    for k in range(n_periods):
        s, c = math.sin(y[3]), math.cos(y[3])
        out[k] = y[0] * s - y[1] * c, y[0] * c + y[1] * s, y[2]
        th = y[3] + (inv.delay + 0.5) * n_p * y[2] * T_s
        queue.append(
            (
                v_dq[0] * math.sin(th) + v_dq[1] * math.cos(th),
                -v_dq[0] * math.cos(th) + v_dq[1] * math.sin(th),
            )
        )
        bridge = _Bridge(*queue.pop(0), inv)
        t, count = 0.0, 0
        while t < T_s:
            t_next = bridge.advance(t, _phase(y))
            v_al, v_be = bridge.voltage(_phase(y))
            if t_next > t:
                sol = solve_ivp(
                    _rhs,
                    (k * T_s + t, k * T_s + t_next),
                    y,
                    method="DOP853",
                    rtol=1e-10,
                    atol=1e-12,
                    args=(v_al, v_be, R, MOTOR, T_L),
                )
                y = sol.y[:, -1]
                count += 1
            t = t_next
        most = max(most, count)
    return out, most


@pytest.mark.slow
@pytest.mark.parametrize(
    "inv",
    [
        InverterParams(dead_time=20e-6),
        InverterParams(dead_time=5e-6, V_0=1.5, r_on=0.4),
        InverterParams(delay=2),
    ],
    ids=["dead-time", "dead-time+drops", "delay-2"],
)
@pytest.mark.parametrize("integrator", ["rk4", "exact"])
def test_switched_inverter_matches_an_independent_reference(inv, integrator, references):
    """Open loop from rest (the currents cross zero every electrical half period) for 0.3 s:
    the engine against solve_ivp on its own bridge, within 1e-6 of the range, with each
    interval integrator."""
    v_dq = (0.0, 100.0)
    n = 300
    sim = SimulationParams(integrator=integrator)
    res = simulate(OpenLoop(*v_dq), Scenario(name="s", t_end=n * inv.T_s), inverter=inv, sim=sim)
    key = (inv, v_dq, n)
    if key not in references:  # solve_ivp once for both integrators
        references[key] = reference_run(inv, v_dq, n)
    ref, most = references[key]
    for j, name in enumerate(("i_d", "i_q", "w_m")):
        err = np.max(np.abs(getattr(res, name) - ref[:, j])) / np.ptp(ref[:, j])
        assert err < 1e-6, (name, err)
    if inv.dead_time:
        assert most > 7  # the extra intervals of the dead time were there
        counts = np.bincount(np.floor(res.t_fine / inv.T_s + 1e-9).astype(int))
        assert counts.max() == most and counts.max() <= 13


@pytest.fixture(scope="module")
def references():
    """The solve_ivp references by their inputs, shared by the integrators' runs."""
    return {}


def _energy(x, name):
    return float(x[0][name])


@pytest.mark.parametrize("integrator", ["rk4", "exact"])
@pytest.mark.parametrize("modulation", ["switched", "average"])
def test_power_balance_with_dead_time_and_drops(modulation, integrator):
    """E_in (at the motor terminals, after the drops) = copper and device-resistance losses
    + magnetic + kinetic energy + friction + load work, to 1e-6 of E_in, with each interval
    integrator."""
    inv = InverterParams(dead_time=5e-6, V_0=1.5, r_on=0.4)
    sc = tracking(t_end=1.5)
    res = simulate(
        make_controller("pi-1", inverter=inv),
        sc,
        inverter=inv,
        sim=SimulationParams(modulation=modulation, integrator=integrator),
    )
    x = res.snapshot.x
    E_mag = 0.75 * MOTOR.L_e * (_energy(x, "i_d") ** 2 + _energy(x, "i_q") ** 2)
    E_kin = 0.5 * MOTOR.J * _energy(x, "w_m") ** 2
    E_in = _energy(x, "E_in")
    residual = E_in - (_energy(x, "E_R") + _energy(x, "E_B") + _energy(x, "E_L") + E_mag + E_kin)
    assert E_in > 50.0
    assert abs(residual) < 1e-6 * E_in


def test_pi_commands_about_4_over_pi_td_fsw_vdc_more_v_q():
    """PI-1 at the paper's 30 N m point (10 rad/s): 5 µs of dead time make it command
    about (4/π) t_d f_sw V_dc = 3.44 V more v_q on average
    (docs/model.md)."""
    t_d = 5e-6
    ideal, dead = InverterParams(), InverterParams(dead_time=t_d)
    runs = [
        simulate(make_controller("pi-1", inverter=inv), tracking(), inverter=inv)
        for inv in (ideal, dead)
    ]
    last = runs[0].t >= 2.5
    dv_q = runs[1].v_q[last].mean() - runs[0].v_q[last].mean()
    expected = 4 / math.pi * t_d * ideal.f_sw * ideal.V_dc
    assert expected == pytest.approx(3.44, abs=0.01)
    assert dv_q == pytest.approx(expected, rel=0.05)  # measured: 3.41 V
    # the speed is held all the same
    assert abs(runs[1].w_m[last].mean() - 10.0) < 0.05


def test_average_model_dead_time_agrees_with_switched_within_ripple():
    inv = InverterParams(dead_time=5e-6)
    sw, av = (
        simulate(
            make_controller("pi-1", inverter=inv),
            tracking(),
            inverter=inv,
            sim=SimulationParams(modulation=m),
        )
        for m in ("switched", "average")
    )
    last = sw.t >= 2.5
    assert abs(sw.v_q[last].mean() - av.v_q[last].mean()) < 0.5


@pytest.mark.parametrize("n_delay", [0, 1, 2, 3, 4, 5, 6, 7, 8])
def test_delay_applies_the_voltage_n_periods_later(n_delay):
    sc = Scenario(name="s", t_end=12e-3)
    res = simulate(OpenLoop(0.0, 100.0), sc, inverter=InverterParams(delay=n_delay))
    assert np.all(res.i_q[: n_delay + 1] == 0.0) and res.i_q[n_delay + 1] > 1.0
    base = simulate(OpenLoop(0.0, 100.0), sc)  # from rest: the first period is the same
    assert res.i_q[n_delay + 1] == pytest.approx(base.i_q[1], rel=1e-12)


def test_delay_one_keeps_the_compensated_mpc_working():
    inv = InverterParams(delay=1)
    assert inv.n_delay == 1
    res = simulate(make_controller("mpc-1d", inverter=inv), tracking(), inverter=inv)
    assert abs(res.w_m[res.t >= 2.5].mean() - 10.0) < 0.05


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"dead_time": -1e-6}, "inverter.dead_time"),
        ({"dead_time": 2.5e-4}, "inverter.dead_time"),
        ({"delay": 1.5}, "inverter.delay"),
        ({"delay": -1}, "inverter.delay"),
        ({"delay": 9}, "inverter.delay"),
        ({"V_0": -0.1}, "inverter.V_0"),
        ({"r_on": -1.0}, "inverter.r_on"),
    ],
)
def test_inverter_validation(kwargs, field):
    with pytest.raises(ParameterError) as exc:
        InverterParams(**kwargs)
    assert exc.value.field == field


def test_cli_dead_time_and_delay(tmp_path, capsys):
    import json

    out = tmp_path / "run"
    assert (
        main(
            [
                "simulate",
                "--controller",
                "pi-1",
                "--dead-time",
                "5e-6",
                "--delay",
                "--t-end",
                "0.05",
                "--no-plot",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    meta = json.loads((out / "simulation.json").read_text())
    assert meta["inverter"]["dead_time"] == 5e-6 and meta["inverter"]["delay"] == 1
    assert (
        main(
            [
                "simulate",
                "--delay",
                "2",
                "--t-end",
                "0.05",
                "--no-plot",
                "--out",
                str(out),
                "--force",
            ]
        )
        == 0
    )  # other settings: replace the first run
    assert json.loads((out / "simulation.json").read_text())["inverter"]["delay"] == 2
    capsys.readouterr()
    inv = tmp_path / "inv.toml"
    inv.write_text("[inverter]\ndead_time = 1e-6\ndeadtime = 2e-6\n")
    for argv, field in (
        (["--dead-time", "3e-4"], "inverter.dead_time"),
        (["--dead-time=-1e-6"], "inverter.dead_time"),
        (["--delay", "1.5"], "inverter.delay"),
        (["--inverter", str(inv)], "inverter.deadtime"),
    ):
        assert main(["simulate", *argv, "--no-plot", "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and field in err, err


def _clamped_reference(inv, v_dq, n_periods, clamp=True):
    """As :func:`reference_run` (no delay), but with zero-current clamping: in the dead
    window ``[t_cmd, t_cmd + t_d]`` after every commanded edge of leg x, a current reaching
    zero stays there (solve_ivp event) and the floating phase takes the voltage that holds
    it, ``v_x0 = 1.5 e_x + (v_y0 + v_z0)/2`` (isolated neutral, ``e_x`` its back-EMF), until
    the window ends. Returns the samples and the number of clamped windows."""
    T_s, n_p = inv.T_s, MOTOR.n_p
    lam = MOTOR.k_e / n_p
    R = MOTOR.R + inv.r_on
    y = np.zeros(4)
    out = np.zeros((n_periods, 3))
    clamps = 0
    for k in range(n_periods):
        s, c = math.sin(y[3]), math.cos(y[3])
        out[k] = y[0] * s - y[1] * c, y[0] * c + y[1] * s, y[2]
        th = y[3] + 0.5 * n_p * y[2] * T_s
        bridge = _Bridge(
            v_dq[0] * math.sin(th) + v_dq[1] * math.cos(th),
            -v_dq[0] * math.cos(th) + v_dq[1] * math.sin(th),
            inv,
        )
        windows = {}  # leg -> end of its dead window
        floating = set()
        t = 0.0
        while t < T_s:
            for x in [x for x, end in windows.items() if end <= t]:
                del windows[x]
                floating.discard(x)
            due = [cmd for cmd in bridge.cmds if cmd[0] <= t]
            t_next = bridge.advance(t, _phase(y))
            for _, x, _ in due:
                windows[x] = t + inv.dead_time
            t_next = min([t_next] + list(windows.values()))
            legs = list(bridge.legs)

            def rhs(tt, yy, legs=legs, floating=frozenset(floating)):
                th_ = yy[3]
                e = (
                    math.cos(th_),
                    -0.5 * math.cos(th_) + 0.5 * SQ3 * math.sin(th_),
                    -0.5 * math.cos(th_) - 0.5 * SQ3 * math.sin(th_),
                )
                e = [n_p * yy[2] * lam * ex for ex in e]
                i_abc = _phase(yy)
                v = [inv.V_dc * legs[x] - _sign(i_abc[x]) * inv.V_0 for x in range(3)]
                for x in floating:
                    others = [v[j] for j in range(3) if j != x]
                    v[x] = 1.5 * e[x] + 0.5 * sum(others)
                v_al, v_be = (2 * v[0] - v[1] - v[2]) / 3, (v[1] - v[2]) / SQ3
                return _rhs(tt, yy, v_al, v_be, R, MOTOR, lambda *_: 0.0)

            events = []
            for x in windows if clamp else ():
                if x not in floating:

                    def ev(tt, yy, x=x):
                        return _phase(yy)[x]

                    ev.terminal = True
                    events.append((x, ev))
            sol = solve_ivp(
                rhs,
                (k * T_s + t, k * T_s + t_next),
                y,
                method="DOP853",
                rtol=1e-10,
                atol=1e-12,
                events=[e for _, e in events] or None,
            )
            y = sol.y[:, -1]
            hit = [
                x
                for (x, _), te in zip(events, sol.t_events or [], strict=False)
                if len(te) and te[0] > k * T_s + t + 1e-12
            ]
            if sol.status == 1 and hit:
                floating.add(hit[0])
                clamps += 1
                t = sol.t[-1] - k * T_s
            else:
                t = t_next
    return out, clamps


@pytest.mark.slow
def test_zero_current_clamping_left_out_costs_little():
    """The engine holds the sign read at each edge through its dead window (docs/model.md).
    Against a reference with zero-current clamping (open loop from rest, 0.3 s, 5 µs, 36
    clamped windows): measured 1.6 %, 0.54 %, 0.066 % of the range of i_d, i_q, w_m, against
    a dead-time effect of 13 %, 3.6 %, 1.5 %: the approximation keeps at least 80 % of the
    effect. The same reference without clamping is the engine to 1e-8."""
    inv = InverterParams(dead_time=5e-6)
    v_dq = (0.0, 100.0)
    n = 300
    sc = Scenario(name="s", t_end=n * inv.T_s)
    res = simulate(OpenLoop(*v_dq), sc, inverter=inv)
    ideal = simulate(OpenLoop(*v_dq), sc)
    ref, clamps = _clamped_reference(inv, v_dq, n)
    plain, none = _clamped_reference(inv, v_dq, n, clamp=False)
    assert clamps > 10 and none == 0
    for j, name in enumerate(("i_d", "i_q", "w_m")):
        rng = np.ptp(ref[:, j])
        err = np.max(np.abs(getattr(res, name) - ref[:, j])) / rng
        effect = np.max(np.abs(getattr(ideal, name) - ref[:, j])) / rng
        assert err < 0.2 * effect and err < 2e-2, (name, err, effect)
        assert np.max(np.abs(getattr(res, name) - plain[:, j])) / rng < 1e-8


@pytest.mark.slow
def test_dead_time_on_an_interior_pmsm_matches_the_flux_model():
    """The same bridge on the saliency motor (L_d 30 mH, L_q 50 mH): the engine, with each
    interval integrator, against the stationary-frame flux model (tests/flux_model.py)
    (ψ_αβ as state) with this file's bridge, solve_ivp per interval, 0.3 s open loop from
    rest, within 1e-6 of range."""
    from flux_model import IPM, axes, dq_of, flux_rhs, initial_flux

    inv = InverterParams(dead_time=10e-6, V_0=1.0)
    v_dq, n = (-40.0, 120.0), 300
    runs = {
        integrator: simulate(
            OpenLoop(*v_dq),
            Scenario(name="s", t_end=n * inv.T_s),
            motor=IPM,
            inverter=inv,
            sim=SimulationParams(integrator=integrator),
        )
        for integrator in ("rk4", "exact")
    }

    def phase(y):
        i_d, i_q = dq_of(y, IPM)
        d, q = axes(y[3])
        return _phase((i_d * d[0] + i_q * q[0], i_d * d[1] + i_q * q[1]))

    y = initial_flux(IPM)
    ref = np.zeros((n, 3))
    for k in range(n):
        ref[k] = (*dq_of(y, IPM), y[2])
        d, q = axes(y[3] + 0.5 * IPM.n_p * y[2] * inv.T_s)
        bridge = _Bridge(v_dq[0] * d[0] + v_dq[1] * q[0], v_dq[0] * d[1] + v_dq[1] * q[1], inv)
        t = 0.0
        while t < inv.T_s:
            t_next = bridge.advance(t, phase(y))
            v_al, v_be = bridge.voltage(phase(y))
            if t_next > t:
                y = solve_ivp(
                    flux_rhs,
                    (k * inv.T_s + t, k * inv.T_s + t_next),
                    y,
                    method="DOP853",
                    rtol=1e-10,
                    atol=1e-12,
                    args=(v_al, v_be, IPM, lambda *_: 0.0),
                ).y[:, -1]
            t = t_next
    for integrator, res in runs.items():
        for j, name in enumerate(("i_d", "i_q", "w_m")):
            err = np.max(np.abs(getattr(res, name) - ref[:, j])) / np.ptp(ref[:, j])
            assert err < 1e-6, (integrator, name, err)
