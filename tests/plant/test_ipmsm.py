"""Interior PMSM (saliency) in the plant, against independent solutions.

The references here are written in the stationary frame with the *flux linkage* as state
(``dψ_αβ/dt = v_αβ − R i_αβ``, currents from the flux through the rotor-frame inductances),
not the engine's dq current form, and integrated by SciPy.
"""

import math

import numpy as np
import pytest
from flux_model import IPM, axes, dq_of, flux_rhs, initial_flux
from scipy.integrate import solve_ivp

from pmsmlab.control.open_loop import OpenLoop
from pmsmlab.engine.scenario import Scenario
from pmsmlab.engine.simulate import simulate
from pmsmlab.params import InverterParams, SimulationParams
from pmsmlab.plant.load import LoadTorque
from pmsmlab.plant.svm import switching_intervals

INV = InverterParams()
LOAD = LoadTorque.step_profile([(0.2, 15.0), (0.4, -10.0)], T_0=5.0)


def flux_reference(m, v_seq, n, segments_of, rtol=1e-10):
    """Sampled ``i_d, i_q, ω_m`` of the flux model under the dq commands ``v_seq``; the
    period's αβ segments come from ``segments_of(v_alpha, v_beta)``."""
    T_s = INV.T_s
    y = initial_flux(m)
    out = np.zeros((n, 3))
    for k in range(n):
        i_d, i_q = dq_of(y, m)
        out[k] = i_d, i_q, y[2]
        th = y[3] + 0.5 * m.n_p * y[2] * T_s
        d, q = axes(th)
        v_d, v_q = v_seq[k]
        v_al, v_be = v_d * d[0] + v_q * q[0], v_d * d[1] + v_q * q[1]
        t = k * T_s
        for dur, va, vb in segments_of(v_al, v_be):
            sol = solve_ivp(
                flux_rhs,
                (t, t + dur),
                y,
                method="DOP853",
                rtol=rtol,
                atol=1e-12,
                args=(va, vb, m, lambda t_, w: float(LOAD(t_, w))),
            )
            y = sol.y[:, -1]
            t += dur
    return out


def engine_segments(v_al, v_be):
    dt, v_ab = np.zeros(7), np.zeros((7, 2))
    switching_intervals(v_al, v_be, INV.V_dc, INV.T_s, dt, v_ab)
    return [(dt[i], v_ab[i, 0], v_ab[i, 1]) for i in range(7) if dt[i] > 0]


def carrier_segments(v_al, v_be):
    """An independent modulator: min-max injection compared with a symmetric triangular
    carrier, phase x high for ``d_x T_s`` centred in the period (written from the textbook,
    not from the package)."""
    V_dc, T_s = INV.V_dc, INV.T_s
    v = [v_al, -0.5 * v_al + math.sqrt(3) / 2 * v_be, -0.5 * v_al - math.sqrt(3) / 2 * v_be]
    v0 = -0.5 * (max(v) + min(v))
    duty = [min(1.0, max(0.0, 0.5 + (vx + v0) / V_dc)) for vx in v]
    events = sorted(
        {0.0, T_s} | {0.5 * (1 - dx) * T_s for dx in duty} | {0.5 * (1 + dx) * T_s for dx in duty}
    )
    segs = []
    for a, b in zip(events[:-1], events[1:], strict=True):
        if b - a <= 0.0:
            continue
        mid = 0.5 * (a + b)
        s = [1.0 if abs(mid - 0.5 * T_s) < 0.5 * dx * T_s else 0.0 for dx in duty]
        mean = sum(s) / 3
        vn = [V_dc * (sx - mean) for sx in s]
        segs.append((b - a, (2 * vn[0] - vn[1] - vn[2]) / 3, (vn[1] - vn[2]) / math.sqrt(3)))
    return segs


@pytest.fixture(scope="module", params=["rk4", "exact"])
def ipm_run(request):
    """The open-loop IPMSM run with each interval integrator (the exact one by the
    rotor-frame closed form, :mod:`pmsmlab.plant.exact_salient`)."""
    n = 600
    seq = np.tile([-40.0, 120.0], (n, 1))
    sc = Scenario(name="ipm", t_end=n * INV.T_s, load=LOAD)
    sim = SimulationParams(integrator=request.param)
    return seq, simulate(OpenLoop(sequence=seq), sc, motor=IPM, sim=sim)


@pytest.mark.slow
def test_ipmsm_switched_matches_flux_model(ipm_run):
    """0.6 s of open-loop IPMSM (L_d 30 mH, L_q 50 mH) with load steps, switched SVM:
    solve_ivp (DOP853, rtol 1e-10, one call per switching interval) on the flux model."""
    seq, res = ipm_run
    ref = flux_reference(IPM, seq, res.t.size, engine_segments)
    for j, name in enumerate(("i_d", "i_q", "w_m")):
        got = getattr(res, name)
        err = np.max(np.abs(got - ref[:, j])) / np.ptp(ref[:, j])
        assert err < 1e-6, (name, err)
    assert np.ptp(res.i_d) > 1.0 and np.ptp(res.w_m) > 10.0  # a real transient


def test_ipmsm_power_balance_closes(ipm_run):
    """E_in = E_R + 0.75 (L_d i_d² + L_q i_q²) + E_B + E_L + ½ J ω² (reluctance torque
    included in the shaft power)."""
    _, res = ipm_run
    x = res.snapshot.x[0]
    E_mag = 0.75 * (IPM.L_d * x["i_d"] ** 2 + IPM.L_q * x["i_q"] ** 2)
    E_kin = 0.5 * IPM.J * x["w_m"] ** 2
    residual = x["E_in"] - (x["E_R"] + E_mag + x["E_B"] + x["E_L"] + E_kin)
    assert x["E_in"] > 100.0
    assert abs(residual) < 1e-6 * x["E_in"]


@pytest.mark.slow
def test_ipmsm_replay_matches_an_independent_simulator():
    """A replayed, varying dq voltage sequence through an independent modulator (carrier
    comparison) and the flux model agrees with the engine within the SVM ripple (1 % of
    range for the currents)."""
    n = 300
    k = np.arange(n)
    seq = np.column_stack(
        [-30.0 + 20.0 * np.sin(2 * np.pi * k / 97), 80.0 + 60.0 * np.sin(2 * np.pi * k / 151)]
    )
    res = simulate(
        OpenLoop(sequence=seq), Scenario(name="replay", t_end=n * INV.T_s, load=LOAD), motor=IPM
    )
    ref = flux_reference(IPM, seq, n, carrier_segments, rtol=1e-8)
    for j, name in enumerate(("i_d", "i_q", "w_m")):
        err = np.max(np.abs(getattr(res, name) - ref[:, j])) / np.ptp(ref[:, j])
        assert err < 1e-2, (name, err)


def test_ipmsm_torque_at_a_known_point():
    """``T_e = 1.5 n_p (λ_m i_q + (L_d − L_q) i_d i_q)`` at (i_d, i_q) = (−2, 4) A by hand
    (8.4 · 4 magnet + 5.76 reluctance = 39.36 N m), and in the plant: from rest with those
    currents held by ``v = R i``, the first period's speed gain is ``T_e T_s / J``."""
    from pmsmlab.control.mtpa import torque
    from pmsmlab.plant.state import initial_state

    T = torque(-2.0, 4.0, IPM)
    assert T == pytest.approx(
        1.5 * 5.6 * 4.0 + 1.5 * 24 * (30e-3 - 50e-3) * (-2.0) * 4.0, rel=1e-14
    )
    assert T == pytest.approx(39.36, rel=1e-12)
    sc = Scenario(name="t", t_end=INV.T_s)
    res = simulate(
        OpenLoop(IPM.R * -2.0, IPM.R * 4.0),
        sc,
        motor=IPM,
        sim=SimulationParams(modulation="average", h_max=1e-6),
        x0=initial_state(-2.0, 4.0),
    )
    w1 = res.snapshot.x[0]["w_m"]
    # the speed rises to 0.25 rad/s in the period; the back-EMF it induces moves the
    # currents by < 0.1 %, hence the tolerance
    assert w1 * IPM.J / INV.T_s == pytest.approx(T, rel=2e-3)
