"""Constrained MPC (MPC-1c, MPC-2c): the QP against eq. (19), a second solver and KKT; the
constraint geometry; the controller on the engine; bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pmsmlab.control.base import LIMIT_CURRENT, LIMIT_VOLTAGE, QP_FAILED, Controller
from pmsmlab.control.constraints import (
    hexagon_bound,
    hexagon_rows,
    hexagon_use,
    polygon_bound,
    polygon_rows,
)
from pmsmlab.control.mpc_model import augmented_model, discrete_model
from pmsmlab.control.mpc_qp import ConstrainedMPC
from pmsmlab.control.mpc_qp_build import INF, build_qp
from pmsmlab.control.mpc_qp_step import start_state
from pmsmlab.control.registry import make_controller
from pmsmlab.engine.scenario import tracking
from pmsmlab.engine.simulate import simulate
from pmsmlab.errors import ParameterError
from pmsmlab.params import InverterParams, MotorParams
from pmsmlab.plant.svm import limit_to_hexagon
from pmsmlab.plant.transforms import inverse_park

MOTOR = MotorParams()
T_S = 1e-3


class Twin(Controller):
    """Wraps a constrained MPC and, at every step, computes the unconstrained law's
    increment from the same stored state (the paper's eq. 19, :class:`MPC` with no clip)."""

    def __init__(self, ctrl: ConstrainedMPC) -> None:
        self.ctrl = ctrl
        self.free = ctrl.unconstrained()
        self.name, self.preview, self.reads_angle = ctrl.name, ctrl.preview, True
        self.theta_e = 0.0
        self.rows: list[tuple[int, float, float, float, float]] = []

    def reset(self) -> None:
        self.ctrl.reset()
        self.free.reset()

    def step(self, k, i_d, i_q, w_m, w_ref):
        s = self.ctrl.get_state()
        self.free.set_state(s)  # same layout: u(k-1) [, u(k-2)], x_D(k-1), started
        u_prev = s[:2].copy()
        vf = self.free.step(k, i_d, i_q, w_m, w_ref)
        self.ctrl.theta_e = self.theta_e
        v = self.ctrl.step(k, i_d, i_q, w_m, w_ref)
        self.flags = self.ctrl.flags
        self.rows.append((self.flags, *(np.subtract(v, u_prev)), *(np.subtract(vf, u_prev))))
        return v

    def get_state(self):
        return self.ctrl.get_state()

    def set_state(self, s):
        self.ctrl.set_state(s)

    def describe(self):
        return self.ctrl.describe()


# --------------------------------------------------------------------------------------
# Geometry
# --------------------------------------------------------------------------------------


def test_hexagon_rows_agree_with_the_modulator() -> None:
    """A dq command is inside the rotated hexagon iff the modulator does not limit it, and
    the use fraction is the modulator's phase span over V_dc."""
    rng = np.random.default_rng(1)
    rows = np.empty((6, 2))
    V_dc = 540.0
    for _ in range(500):
        th = rng.uniform(-10, 10)
        u = rng.uniform(-400, 400, 2)
        hexagon_rows(th, rows)
        inside = np.max(rows @ u) <= hexagon_bound(V_dc)
        a, b = inverse_park(u[0], u[1], th)
        _, _, limited = limit_to_hexagon(a, b, V_dc)
        assert inside == (not limited)
        frac = hexagon_use(np.array([u[0]]), np.array([u[1]]), np.array([th]), V_dc)[0]
        va = a
        vb = -0.5 * a + 0.5 * math.sqrt(3) * b
        vc = -0.5 * a - 0.5 * math.sqrt(3) * b
        assert frac == pytest.approx((max(va, vb, vc) - min(va, vb, vc)) / V_dc, rel=1e-12)


def test_polygon_is_inscribed() -> None:
    """Vertices on the circle, every point of the polygon within it, and the circle of
    radius I_max cos(π/12) inside the polygon."""
    rows = polygon_rows(12)
    b = polygon_bound(20.0, 12)
    assert b == pytest.approx(20.0 * math.cos(math.pi / 12))
    vert = 20.0 * np.array([np.cos(np.pi / 12), np.sin(np.pi / 12)])
    assert np.max(rows @ vert) == pytest.approx(b, rel=1e-12)
    p = np.random.default_rng(2).uniform(-25, 25, (20000, 2))
    inside = np.max(p @ rows.T, axis=1) <= b
    assert inside.any() and np.all(np.hypot(*p[inside].T) <= 20.0 + 1e-9)
    assert np.all(inside[np.hypot(*p.T) <= b])


# --------------------------------------------------------------------------------------
# The QP: random problems from the builder, DAQP against Clarabel, KKT
# --------------------------------------------------------------------------------------


def random_qp(rng: np.random.Generator, N: int = 8, M: int = 2):
    """One QP of the constrained MPC at a random operating state: speed, angle, currents,
    previous input and references drawn so that constraints are often active."""
    w_m = rng.uniform(-35, 35)
    w_r = MOTOR.n_p * w_m
    A, B, _ = augmented_model(
        *discrete_model(w_r, MOTOR.R, MOTOR.L_e, MOTOR.J, MOTOR.B_m, MOTOR.k_e, 24.0, T_S)
    )
    i = rng.uniform(-15, 15, 2)
    x0 = np.array([*rng.normal(0, 0.5, 3), i[0], w_m])
    Y = np.zeros(2 * N)
    Y[1::2] = w_m + rng.normal(0, 15)
    u_prev = rng.uniform(-250, 250, 2)
    nz, rows = 2 * M + 1, 6 * M + 12 * N
    G, f = np.zeros((nz, nz)), np.zeros(nz)
    Ac, bu = np.zeros((rows, nz)), np.zeros(nz + rows)
    w = np.array([1.0, 0.1, 0.5 / 200**2, 0.5 / 200**2, 1e4, 1e5])
    build_qp(
        A,
        B,
        x0,
        i,
        Y,
        u_prev,
        rng.uniform(-np.pi, np.pi),
        w_r * T_S,
        w,
        hexagon_bound(540.0),
        polygon_rows(12),
        polygon_bound(20.0, 12),
        N,
        M,
        G,
        f,
        Ac,
        bu,
    )
    bl = np.full(nz + rows, -INF)
    bl[0] = 0.0
    return G, f, Ac, bu, bl


def clarabel_solve(G, f, Ac, bu, bl):
    """The same QP by Clarabel (interior point), on the equivalent problem with the
    variables scaled to a unit Hessian diagonal and the rows to unit norm."""
    import clarabel
    from scipy import sparse

    nz = G.shape[0]
    D = 1.0 / np.sqrt(np.diag(G))
    A = np.vstack([Ac, -np.eye(nz)[:1]]) * D  # rows: Ac z <= bu[nz:], -s <= 0
    b = np.concatenate([bu[nz:], [0.0]])
    r = 1.0 / np.linalg.norm(A, axis=1)
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.tol_gap_abs = st.tol_gap_rel = st.tol_feas = 1e-12
    st.presolve_enable = False
    st.static_regularization_constant = 1e-12
    st.max_iter = 400
    Gs = sparse.triu(sparse.csc_matrix(G * D[:, None] * D[None, :])).tocsc()
    sol = clarabel.DefaultSolver(
        Gs, f * D, sparse.csc_matrix(A * r[:, None]), b * r, [clarabel.NonnegativeConeT(len(b))], st
    ).solve()
    assert str(sol.status) in ("Solved", "AlmostSolved")
    return np.array(sol.x) * D


def kkt_residuals(G, f, Ac, bu, bl, z, lam):
    """Stationarity, primal and dual feasibility, complementarity (DAQP's sign convention:
    λ > 0 on an active upper bound, < 0 on an active lower one; bounds first)."""
    nz = G.shape[0]
    grad = G @ z + f + lam[:nz] + Ac.T @ lam[nz:]
    val = np.concatenate([z, Ac @ z])
    primal = max(np.max(val - bu), np.max(bl - val), 0.0)
    on_upper = np.abs(val - bu) <= 1e-6 * np.maximum(1.0, np.abs(bu))
    on_lower = np.abs(val - bl) <= 1e-6 * np.maximum(1.0, np.abs(bl))
    bad_sign = ((lam > 0) & ~on_upper) | ((lam < 0) & ~on_lower)
    return np.max(np.abs(grad)), primal, int(bad_sign.sum())


def test_daqp_matches_clarabel_and_kkt_on_random_problems() -> None:
    import daqp

    rng = np.random.default_rng(12345)
    n_active = 0
    for _ in range(300):
        G, f, Ac, bu, bl = random_qp(rng)
        z, _, flag, info = daqp.solve(G, f, Ac, bu, bl)
        assert flag >= 1
        lam = info["lam"]
        n_active += int(np.any(lam[G.shape[0] :] != 0))
        zc = clarabel_solve(G, f, Ac, bu, bl)
        # 1e-6 relative to the solution's size (increments of up to ~500 V): the
        # interior-point answer is the less accurate of the two (measured worst absolute
        # difference 1.5e-6 V on this set, DAQP's cost the lower)
        assert np.max(np.abs(z - zc)) <= 1e-6 * max(1.0, np.max(np.abs(z)))
        stat, primal, bad_sign = kkt_residuals(G, f, Ac, bu, bl, z, lam)
        assert stat <= 1e-9 * max(1.0, np.max(np.abs(f)))
        assert primal <= 1e-6
        assert bad_sign == 0
    assert n_active >= 100  # the set exercises the constraints, not only eq. (19)


# --------------------------------------------------------------------------------------
# No constraint active: the QP's increment is eq. (19)
# --------------------------------------------------------------------------------------


def _free_rows(rows, start: int = 0) -> np.ndarray:
    r = np.array(rows[start:])
    return r[r[:, 0] == 0]


@pytest.mark.parametrize(
    ("name", "delay", "prediction"),
    [
        ("mpc-1c", False, "euler"),
        ("mpc-2c", False, "euler"),
        ("mpc-1c", True, "euler"),
        ("mpc-2c", True, "exact"),
    ],
)
def test_unconstrained_increment_on_tracking_after_start_up(name, delay, prediction) -> None:
    """Eq. (19) of the unconstrained twin (MPC-1/2, or MPC-1d/2d with the delay) from the
    same stored state, at every sample without an active constraint."""
    inv = InverterParams(delay=delay)
    twin = Twin(make_controller(name, MOTOR, inv, prediction=prediction))
    simulate(twin, tracking(), inverter=inv)
    free = _free_rows(twin.rows, start=50)
    assert free.shape[0] >= 2900  # constraints act only at start-up
    err = np.abs(free[:, 1:3] - free[:, 3:5])
    assert np.max(err) <= 1e-9
    assert np.max(np.abs(free[:, 3:5])) > 1.0  # real increments (load steps), not 0


def test_start_state_across_two_periods_of_delay() -> None:
    """n_delay = 2: x(k+2|k) is two steps of the model with the two committed increments,
    and the base of the current predictions the currents of that state."""
    c = ConstrainedMPC(MOTOR, T_S, n_delay=2)
    assert c.preview == 0 and c.get_state().shape == (11,)
    h = np.array([[10.0, 50.0], [4.0, 30.0], [1.0, 20.0]])  # u(k-1), u(k-2), u(k-3)
    A, B, _ = c._augmented(240.0)
    x = np.array([0.1, -0.2, 0.05, 0.3, 10.0])
    i_base = np.zeros(2)
    x0 = start_state(A, B, x, h, 2, 0.3, 2.0, i_base)
    x1 = A @ x + B @ np.array([3.0, 10.0])  # u(k-2) - u(k-3)
    x2 = A @ x1 + B @ np.array([6.0, 20.0])  # u(k-1) - u(k-2)
    assert np.allclose(x0, x2, rtol=1e-14, atol=1e-12)
    assert np.allclose(i_base, [0.3 + x1[0] + x2[0], 2.0 + x1[1] + x2[1]], rtol=1e-14)
    with pytest.raises(NotImplementedError):
        c.linearize(0.0, 0.0, 10.0)


def test_unconstrained_increment_at_a_sweep_point() -> None:
    """A stiffness-sweep point (10 rad/s, 20 N m, ±2 N m at 10 Hz) from rest."""
    from pmsmlab.engine.scenario import Scenario, SpeedReference
    from pmsmlab.plant.load import LoadTorque

    sc = Scenario("point", 1.5, SpeedReference(w_0=10.0), LoadTorque(T_0=20.0, A=2.0, f=10.0))
    twin = Twin(make_controller("mpc-1c", MOTOR))
    simulate(twin, sc)
    free = _free_rows(twin.rows, start=500)
    assert free.shape[0] == 1000
    assert np.max(np.abs(free[:, 1:3] - free[:, 3:5])) <= 1e-9


# --------------------------------------------------------------------------------------
# The controller on the engine
# --------------------------------------------------------------------------------------


def test_registry_describe_and_flags() -> None:
    c1 = make_controller("mpc-1c", MOTOR, i_max=15.0, margin=0.05, prediction="exact")
    c2 = make_controller("mpc-2c", MOTOR, InverterParams(delay=True))
    assert isinstance(c1, ConstrainedMPC) and (c1.name, c2.name) == ("MPC-1c", "MPC-2c")
    assert (c1.i_max, c1.margin, c1.prediction, c1.n_delay) == (15.0, 0.05, "exact", 0)
    assert c2.n_delay == 1 and c2.preview == c2.N + 1
    r = simulate(c1, tracking(t_end=0.3))
    d = r.settings["controller"]
    assert d["type"] == "mpc-qp" and d["qp_stats"]["samples"] == 300
    assert d["qp_stats"]["not_converged"] == 0
    assert np.all(np.hypot(r.i_d, r.i_q) <= 15.0 * 1.01)
    from pmsmlab.analysis.large_signal import voltage_use

    assert np.max(voltage_use(r)) == pytest.approx(0.95, abs=1e-6)  # the margin binds
    assert r.flags[0] & LIMIT_VOLTAGE or r.flags[1] & LIMIT_VOLTAGE
    assert np.any(r.flags & LIMIT_CURRENT)


def test_not_converged_holds_the_previous_input() -> None:
    c = make_controller("mpc-1c", MOTOR)
    w_ref = np.full(20, 10.0)
    c.reset()
    v0 = c.step(0, 0.0, 0.0, 0.0, w_ref)
    c.solver_settings(iter_limit=1)
    c.theta_e = 0.3
    with pytest.warns(RuntimeWarning, match="no optimum at sample 1"):
        v1 = c.step(1, 5.0, 12.0, 0.5, w_ref)  # needs several active-set changes
    assert c.flags == QP_FAILED and v1 == v0
    assert c.stats["not_converged"] == 1 and c.stats["first_not_converged_k"] == 1
    assert c.describe()["qp_stats"]["not_converged"] == 1
    c.solver_settings()  # the defaults; the next sample starts cold and solves
    c.step(2, 5.0, 12.0, 0.5, w_ref)
    assert c.flags != QP_FAILED and c.stats["not_converged"] == 1


def test_state_round_trip() -> None:
    c = make_controller("mpc-1c", MOTOR, InverterParams(delay=True))
    r = simulate(c, tracking(t_end=0.2), inverter=InverterParams(delay=True))
    s = c.get_state()
    c2 = make_controller("mpc-1c", MOTOR, InverterParams(delay=True))
    c2.set_state(s)
    assert np.array_equal(c2.get_state(), s)
    with pytest.raises(ParameterError, match="mpc.state"):
        c2.set_state(s[:-1])
    assert r.status == "ok"


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"i_max": 0.0}, "mpc.i_max"),
        ({"i_max": -3.0}, "mpc.i_max"),
        ({"margin": 1.0}, "mpc.margin"),
        ({"margin": -0.1}, "mpc.margin"),
        ({"margin": float("nan")}, "mpc.margin"),
        ({"M": 21, "N": 30}, "mpc.M"),
        ({"N": 90, "M": 2}, "mpc.N"),
        ({"prediction": "rk4"}, "mpc.prediction"),
    ],
)
def test_bad_input(kwargs: dict, field: str) -> None:
    with pytest.raises(ParameterError, match=field):
        ConstrainedMPC(MOTOR, T_S, **kwargs)


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["--i-max", "0"], "mpc.i_max"),
        (["--i-max", "-5"], "mpc.i_max"),
        (["--margin", "1"], "mpc.margin"),
        (["--margin", "-0.2"], "mpc.margin"),
        (["--horizon-n", "40", "--horizon-m", "25"], "mpc.M"),
        (["--horizon-n", "100"], "mpc.N"),
    ],
)
def test_cli_bad_input_one_line_exit_2(args, field, tmp_path, capsys) -> None:
    from pmsmlab.cli.main import main

    code = main(["simulate", "--controller", "mpc-1c", "--out", str(tmp_path), "--no-plot", *args])
    err = capsys.readouterr().err.strip()
    assert code == 2 and field in err and len(err.splitlines()) == 1, err


def test_cli_large_step_compare(tmp_path, capsys) -> None:
    """The command line's ``compare`` of MPC-1c on ``large-step`` writes the large-signal
    figures the Python API computes for the same run (their values are checked in
    ``tests/analysis/test_large_step.py``: hexagon use 1.0, the current limit, rise time)."""
    import csv

    from pmsmlab.cli.main import main
    from pmsmlab.params import SimulationParams
    from pmsmlab.report.compare import compare

    assert (
        main(
            [
                "compare",
                "--scenario",
                "large-step",
                "--controllers",
                "mpc-1c",
                "--modulation",
                "average",
                "--out",
                str(tmp_path),
                "--i-max",
                "15",
                "--prediction",
                "exact",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "hexagon use max" in out
    with (tmp_path / "limits.csv").open() as fh:
        (row,) = csv.DictReader(fh)
    api = compare(
        ["mpc-1c"],
        "large-step",
        tmp_path / "api",
        sim=SimulationParams(modulation="average"),
        formats=("png",),
        i_max=15.0,
        prediction="exact",
    )
    lim = api.limits["mpc-1c"]
    assert float(row["hexagon_use_max"]) == pytest.approx(lim.hexagon_use_max, abs=1e-9)
    assert float(row["peak_i_A"]) == pytest.approx(lim.peak_i_A, rel=1e-6)
    assert float(row["t_90_s"]) == pytest.approx(lim.t_90_s, rel=1e-6)
    assert float(row["peak_i_A"]) <= 15.0 * 1.01
