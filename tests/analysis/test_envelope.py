"""The physical envelope against brute force and closed forms: the largest torque within
both limits against a search over the current disc, the corner and maximum speeds against
their closed forms at R = 0, the MTPV points against a search of torque per volt."""

from __future__ import annotations

import math

import numpy as np
import pytest
from salient_motors import INVERSE, IPMSM, MTPV, SURFACE

from pmsmlab.analysis.envelope import (
    check_ratings,
    corner_speed,
    envelope_table,
    has_mtpv,
    lossless_speeds,
    max_speed,
    torque_envelope,
)
from pmsmlab.control.operating_limits import (
    REGION_FW,
    REGION_MTPA,
    REGION_MTPV,
    REGION_NONE,
    drive_model,
    mtpv_point,
)
from pmsmlab.control.trig2 import trig2_roots, trig2_value
from pmsmlab.errors import ParameterError
from pmsmlab.params import InverterParams, SalientMotorParams

INV = InverterParams(k_u=0.9)


def _voltage(i_d, i_q, w_r, m):
    return m.R * i_d - w_r * m.L_q * i_q, m.R * i_q + w_r * (m.L_d * i_d + m.psi_f)


def _torque(i_d, i_q, m):
    return 1.5 * m.n_p * i_q * (m.psi_f + (m.L_d - m.L_q) * i_d)


def brute_force(m, w_r, sign=1.0):
    """The largest ``sign``-torque over a polar grid of the current disc within the voltage
    limit, refined three times around the best cell: ``(T, i_d, i_q)`` or None."""
    r = np.linspace(0.0, m.I_max, 401)
    th = np.linspace(-math.pi, math.pi, 1441)
    best = None
    for _ in range(4):
        R_, TH = np.meshgrid(r, th, indexing="ij")
        i_d, i_q = R_ * np.cos(TH), R_ * np.sin(TH)
        v_d, v_q = _voltage(i_d, i_q, w_r, m)
        ok = (v_d**2 + v_q**2 <= m.U_max**2) & (i_d**2 + i_q**2 <= m.I_max**2)
        if not ok.any():
            return best
        T = np.where(ok, sign * _torque(i_d, i_q, m), -np.inf)
        k = np.unravel_index(np.argmax(T), T.shape)
        best = (sign * T[k], i_d[k], i_q[k])
        dr, dth = r[1] - r[0], th[1] - th[0]
        r = np.linspace(max(r[k[0]] - 3 * dr, 0.0), min(r[k[0]] + 3 * dr, m.I_max), 61)
        th = np.linspace(th[k[1]] - 3 * dth, th[k[1]] + 3 * dth, 61)
    return best


CASES = [
    (IPMSM, (0.3, 0.9, 1.1, 1.6, 2.2, 2.6)),
    (SURFACE, (0.5, 1.2, 1.6, 2.2, 2.8)),
    (MTPV, (0.5, 1.5, 2.5, 3.5, 5.0)),
    (INVERSE, (0.5, 1.3, 2.0, 3.0)),
]


@pytest.mark.parametrize("motor, fractions", CASES, ids=["ipmsm", "surface", "mtpv", "inverse"])
@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["motoring", "braking"])
def test_envelope_against_brute_force_over_the_disc(motor, fractions, sign):
    """At speeds across the regions (fractions of the corner speed), the largest torque is
    the brute-force optimum over the disc within 0.1 % (it is never beaten), its point obeys
    both limits, and its region is the set of active limits."""
    m = drive_model(motor, INV)
    w_m = np.array(fractions) * corner_speed(m)
    table = envelope_table(m, w_m, sign)
    for k, w in enumerate(w_m):
        T, i_d, i_q, v_d, v_q, region = table[k]
        bf = brute_force(m, w * m.n_p, sign)
        if region == REGION_NONE:
            assert bf is None or sign * bf[0] < 0.0
            continue
        assert bf is not None
        assert abs(T - bf[0]) <= 1e-3 * abs(bf[0])
        assert sign * T >= sign * bf[0] - 1e-9 * abs(bf[0])  # the search cannot beat it
        i_mag, v_mag = math.hypot(i_d, i_q), math.hypot(v_d, v_q)
        assert i_mag <= m.I_max * (1 + 1e-9) and v_mag <= m.U_max * (1 + 1e-9)
        current_on, voltage_on = i_mag > m.I_max * (1 - 1e-7), v_mag > m.U_max * (1 - 1e-7)
        expected = {(True, False): REGION_MTPA, (True, True): REGION_FW}.get(
            (current_on, voltage_on), REGION_MTPV
        )
        assert region == expected and (region != REGION_MTPV or voltage_on)


@pytest.mark.parametrize("motor", [IPMSM, SURFACE, MTPV, INVERSE], ids=lambda m: m.kind)
def test_corner_and_maximum_speed_at_zero_resistance_are_the_closed_forms(motor):
    """With R = 0 the envelope's corner (where its region leaves MTPA, found by bisection)
    and maximum speed (where its torque falls to zero) are ``U/|ψ_s|`` at the MTPA point of
    ``I_max`` and ``U/(ψ_f − L_d I_max)`` within 0.5 % (here to 1e-9); with an MTPV region
    the maximum is infinite."""
    m = drive_model(motor, INV)._replace(R=1e-12)
    w_c, w_max = lossless_speeds(m)
    lo, hi = 0.0, 10.0 * w_c
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if envelope_table(m, np.array([mid]))[0, 5] == REGION_MTPA else (lo, mid)
    assert lo == pytest.approx(w_c, rel=1e-9)
    assert corner_speed(m) == pytest.approx(w_c, rel=1e-9)
    assert has_mtpv(m) == (not math.isfinite(w_max))
    if math.isfinite(w_max):
        assert max_speed(m) == pytest.approx(w_max, rel=1e-9)
    else:
        assert max_speed(m) == math.inf
        assert envelope_table(m, np.array([50 * w_c]))[0, 0] > 0.0


def test_corner_speed_with_resistance_is_where_mtpa_meets_the_voltage_limit():
    """With R the corner speed's MTPA point needs exactly U_max, and the region turns from
    MTPA to FW across it; the maximum speed is where the largest torque crosses zero."""
    m = drive_model(IPMSM, INV)
    w_c = corner_speed(m)
    before, after = envelope_table(m, np.array([w_c * (1 - 1e-9), w_c * (1 + 1e-7)]))
    assert before[5] == REGION_MTPA and after[5] == REGION_FW
    assert math.hypot(before[3], before[4]) == pytest.approx(m.U_max, rel=1e-8)
    w_max = max_speed(m)
    below, above = envelope_table(m, np.array([w_max * (1 - 1e-7), w_max * (1 + 1e-7)]))
    assert 0.0 <= below[0] < 1e-4 * IPMSM.k_e * IPMSM.I_max
    assert above[5] == REGION_NONE or above[0] < 0.0
    assert w_max < lossless_speeds(m)[1]  # R costs speed


def test_the_ipmsm_numbers():
    """motulator's 2.2 kW IPMSM at k_u = 0.9 (540 V): T_MTPA(I_max) = 23.0 N m at
    i_d = −2.06 A; the lossless maximum speed 2.75 p.u. (1 p.u. = 2π 75/3 rad/s)."""
    e = torque_envelope(IPMSM, INV, [0.0])
    pu = 2 * math.pi * 75 / 3
    assert e.torque_mtpa_nm == pytest.approx(23.0, abs=0.05)
    assert e.i_d_A[0] == pytest.approx(-2.06, abs=0.01)
    assert lossless_speeds(drive_model(IPMSM, INV))[1] / pu == pytest.approx(2.75, abs=0.005)


def _mtpv_brute_force(m, w_r):
    """The largest torque over the filled voltage ellipse, whatever the current: a polar grid
    of the voltage disc mapped to currents, refined three times."""
    rho = np.linspace(0.0, 1.0, 401)
    phi = np.linspace(-math.pi, math.pi, 1441)
    det = m.R**2 + w_r**2 * m.L_d * m.L_q
    for _ in range(4):
        P, F = np.meshgrid(rho, phi, indexing="ij")
        v_d, v_q = m.U_max * P * np.cos(F), m.U_max * P * np.sin(F) - w_r * m.psi_f
        i_d = (m.R * v_d + w_r * m.L_q * v_q) / det
        i_q = (-w_r * m.L_d * v_d + m.R * v_q) / det
        T = _torque(i_d, i_q, m)
        k = np.unravel_index(np.argmax(T), T.shape)
        best = (T[k], i_d[k], i_q[k])
        dr, df = rho[1] - rho[0], phi[1] - phi[0]
        rho = np.linspace(max(rho[k[0]] - 3 * dr, 0.0), min(rho[k[0]] + 3 * dr, 1.0), 61)
        phi = np.linspace(phi[k[1]] - 3 * df, phi[k[1]] + 3 * df, 61)
    return best


@pytest.mark.parametrize("R", [18e-3, 0.0], ids=["R", "lossless"])
def test_mtpv_curve_is_the_brute_force_maximum_of_torque_per_volt(R):
    """On the MTPV motor above the speed where MTPV begins, the envelope's point is the
    largest torque on the voltage limit whatever the current (within 1e-4), inside the
    current limit, and along the curve the current falls with speed."""
    m = drive_model(MTPV, INV)._replace(R=R or 1e-12)
    w_m = np.array([6.0, 8.0, 12.0, 20.0]) * corner_speed(m)
    table = envelope_table(m, w_m)
    assert all(table[:, 5] == REGION_MTPV)
    for k, w in enumerate(w_m):
        T, i_d, i_q = _mtpv_brute_force(m, w * m.n_p)
        assert table[k, 0] == pytest.approx(T, rel=1e-4)
        assert table[k, 1] == pytest.approx(i_d, rel=1e-3)
        assert table[k, 2] == pytest.approx(i_q, rel=1e-3, abs=1e-3 * m.I_max)
        assert (table[k, 1], table[k, 2]) == pytest.approx(mtpv_point(w * m.n_p, 1.0, m))
    current = np.hypot(table[:, 1], table[:, 2])
    assert np.all(np.diff(current) < 0.0) and current[0] < m.I_max


def test_trig2_roots_finds_every_root():
    """Against the roots of the quartic in tan(θ/2) (NumPy's companion eigenvalues) for
    random coefficients, and a polynomial built from four known roots."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        a = rng.normal(size=5)
        n, roots = trig2_roots(*a)
        a0, a1, b1, a2, b2 = a
        quartic = [a0 - a1 + a2, 2 * b1 - 4 * b2, 2 * a0 - 6 * a2, 2 * b1 + 4 * b2, a0 + a1 + a2]
        t = np.roots(quartic)
        ref = np.sort(2 * np.arctan(t[np.abs(t.imag) < 1e-9].real))
        assert n == len(ref)
        assert np.allclose(np.sort(roots[:n]), ref, atol=1e-9)
        for r in roots[:n]:
            assert abs(trig2_value(r, *a)) < 1e-12 * np.abs(a).max()
    # (cos θ − cos α)(cos θ − cos β) has the roots ±α, ±β
    al, be = 0.3, 2.0
    ca, cb = math.cos(al), math.cos(be)
    n, roots = trig2_roots(ca * cb + 0.5, -(ca + cb), 0.0, 0.5, 0.0)
    assert n == 4
    assert np.allclose(np.sort(roots), np.sort([-be, -al, al, be]), atol=1e-13)


def test_check_ratings_refuses_a_rated_torque_above_the_envelope():
    """The rated torque and speed must lie inside the envelope; the line names the field."""
    ok = SalientMotorParams(**{**IPMSM.__dict__, "T_rated": 14.0, "w_rated": 2 * math.pi * 25})
    check_ratings(ok, INV)
    with pytest.raises(ParameterError, match=r"motor.T_rated: 30 N m is above the envelope"):
        check_ratings(SalientMotorParams(**{**IPMSM.__dict__, "T_rated": 30.0}), INV)
    fast = SalientMotorParams(**{**IPMSM.__dict__, "T_rated": 20.0, "w_rated": 250.0})
    with pytest.raises(ParameterError, match=r"motor.T_rated: .*at w_rated = 250 rad/s"):
        check_ratings(fast, INV)
    with pytest.raises(ParameterError, match=r"motor.w_rated: .*above the maximum speed"):
        check_ratings(SalientMotorParams(**{**IPMSM.__dict__, "w_rated": 600.0}), INV)
