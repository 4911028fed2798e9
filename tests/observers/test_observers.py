"""The observers' settings, records and linear tools: validation, the sampled tracking
loop's poles, the closed-form sampled steady state against the plant kernel, and the
structure of the linearized error dynamics against the continuous theory."""

from __future__ import annotations

import math

import numpy as np
import pytest
from observer_plant import IPMSM, IPMSM_W_NOM, KernelPlant

from pmsmlab.errors import ParameterError
from pmsmlab.observers import if_start, injection, mechanical, ortega, position, reduced_order
from pmsmlab.observers.base import double_pole_gains, wrap
from pmsmlab.observers.linear import sampled_steady_state
from pmsmlab.params import InverterParams, MotorParams, SalientMotorParams

IPM = SalientMotorParams(**IPMSM)
INV = InverterParams()  # 1 kHz, 540 V
NYQUIST = math.pi / INV.T_s

MODULES = {
    "ortega": (ortega, ortega.OrtegaSettings),
    "reduced_order": (reduced_order, reduced_order.ReducedOrderSettings),
    "injection": (injection, injection.InjectionSettings),
    "mechanical": (mechanical, mechanical.MechanicalSettings),
    "position": (position, position.PositionSettings),
    "if_start": (if_start, if_start.IfSettings),
}


@pytest.mark.parametrize(
    ("settings", "field"),
    [
        (ortega.OrtegaSettings(w_pll=NYQUIST), "ortega.w_pll"),
        (ortega.OrtegaSettings(w_pll=2 * NYQUIST), "ortega.w_pll"),
        (ortega.OrtegaSettings(g_0=1.5 / INV.T_s), "ortega.g_0"),
        (reduced_order.ReducedOrderSettings(w_o=NYQUIST), "reduced_order.w_o"),
        (reduced_order.ReducedOrderSettings(sigma_0=600.0), "reduced_order.sigma_0"),
        (injection.InjectionSettings(u_h=INV.v_linear_max), "injection.u_h"),
        (injection.InjectionSettings(u_h=400.0), "injection.u_h"),
        (mechanical.MechanicalSettings(alpha=NYQUIST), "mechanical.alpha"),
        (position.PositionSettings(u_p=320.0), "position.u_p"),
        (if_start.IfSettings(alpha_c=4000.0), "if_start.alpha_c"),
    ],
)
def test_coefficients_refuse_what_the_sampled_step_cannot_do(settings, field):
    mod = {
        ortega.OrtegaSettings: ortega,
        reduced_order.ReducedOrderSettings: reduced_order,
        injection.InjectionSettings: injection,
        mechanical.MechanicalSettings: mechanical,
        position.PositionSettings: position,
        if_start.IfSettings: if_start,
    }[type(settings)]
    with pytest.raises(ParameterError) as exc:
        mod.coefficients(IPM, INV, settings)
    assert exc.value.field == field
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize(
    ("cls", "kwargs", "field"),
    [
        (ortega.OrtegaSettings, {"w_pll": -1.0}, "ortega.w_pll"),
        (ortega.OrtegaSettings, {"g_0": math.nan}, "ortega.g_0"),
        (ortega.OrtegaSettings, {"zeta": -0.1}, "ortega.zeta"),
        (reduced_order.ReducedOrderSettings, {"sigma_0": -1.0}, "reduced_order.sigma_0"),
        (reduced_order.ReducedOrderSettings, {"w_o": "fast"}, "reduced_order.w_o"),
        (injection.InjectionSettings, {"u_h": 0.0}, "injection.u_h"),
        (injection.InjectionSettings, {"w_r_lo": 50.0, "w_r_hi": 40.0}, "injection.w_r_hi"),
        (mechanical.MechanicalSettings, {"alpha": 0.0}, "mechanical.alpha"),
        (position.PositionSettings, {"n_pulse": 2.5}, "position.n_pulse"),
        (position.PositionSettings, {"n_rest": 0}, "position.n_rest"),
        (if_start.IfSettings, {"i_f": -2.0}, "if_start.i_f"),
        (if_start.IfSettings, {"n_ok": True}, "if_start.n_ok"),
    ],
)
def test_settings_name_the_bad_field(cls, kwargs, field):
    with pytest.raises(ParameterError) as exc:
        cls(**kwargs)
    assert exc.value.field == field


@pytest.mark.parametrize("name", sorted(MODULES))
def test_from_mapping_refuses_unknown_keys(name):
    cls = MODULES[name][1]
    assert cls.from_mapping({}) == cls()
    with pytest.raises(ParameterError) as exc:
        cls.from_mapping({"bandwidth": 1.0})
    assert exc.value.field == f"{cls.prefix}.bandwidth"
    assert "unknown key" in exc.value.reason


def test_nested_settings_from_tables():
    s = injection.InjectionSettings.from_mapping({"u_h": 30.0, "model": {"w_o": 200.0}})
    assert s.u_h == 30.0 and s.model.w_o == 200.0
    with pytest.raises(ParameterError) as exc:
        injection.InjectionSettings.from_mapping({"model": {"w_0": 200.0}})
    assert exc.value.field == "reduced_order.w_0"


def test_injection_refuses_the_surface_motor():
    surface = MotorParams()  # the paper's motor, L_d = L_q
    assert injection.usable(surface) is not None
    assert injection.usable(IPM) is None
    for mod in (injection, position):
        with pytest.raises(ParameterError) as exc:
            mod.coefficients(surface, INV)
        assert exc.value.field == "injection.motor"
        assert "salient" in exc.value.reason


@pytest.mark.parametrize("w_bw", [10.0, 200.0, 2000.0, 3000.0])
def test_tracking_loop_has_its_double_pole_at_exp(w_bw):
    T_s = INV.T_s
    k_1, k_2 = double_pole_gains(w_bw, T_s)
    A = np.array([[1.0 - T_s * k_1, T_s], [-T_s * k_2, 1.0]])  # error of θ, ω for a fixed θ̂
    z = np.linalg.eigvals(A)
    assert np.allclose(z, math.exp(-w_bw * T_s), atol=1e-6)
    if w_bw * T_s < 0.02:  # the continuous design in the limit
        assert k_1 == pytest.approx(2 * w_bw, rel=0.02)
        assert k_2 == pytest.approx(w_bw**2, rel=0.02)


def test_wrap():
    x = np.linspace(-20, 20, 401)
    w = np.array([wrap(v) for v in x])
    assert np.all((w >= -math.pi) & (w < math.pi))
    assert np.allclose(np.sin(w), np.sin(x)) and np.allclose(np.cos(w), np.cos(x))


@pytest.mark.parametrize(
    ("pu", "i_d", "i_q"), [(0.2, -2.0, 5.0), (1.0, -2.0, 5.0), (2.0, -8.0, 2.0)]
)
def test_sampled_steady_state_holds_the_plant_samples(pu, i_d, i_q):
    """The closed form's voltage keeps the kernel's samples at the operating point."""
    w_m = pu * IPMSM_W_NOM
    ss = sampled_steady_state(IPM, IPM.n_p * w_m, i_d, i_q, INV.T_s)
    pl = KernelPlant(IPM, w_m=w_m, theta_e=0.3, i_d=i_d, i_q=i_q)
    for _ in range(20):
        pl.apply_dq(ss.v_d, ss.v_q)
    assert pl.x[0]["i_d"] == pytest.approx(i_d, abs=1e-7)
    assert pl.x[0]["i_q"] == pytest.approx(i_q, abs=1e-7)


def test_sampled_steady_state_forcing_is_second_order():
    """The trapezoid's error per period shrinks as T_s³ (local), to its leading term
    ``R T_s φ (φ I + T_s L⁻¹ (j V))/12`` (docs/model.md)."""
    w_r, I = 3 * IPMSM_W_NOM, complex(-2.0, 5.0)
    f = {}
    for T_s in (1e-3, 1e-4, 5e-5, 1e-5):
        ss = sampled_steady_state(IPM, w_r, I.real, I.imag, T_s)
        phi = w_r * T_s
        jV = 1j * complex(ss.v_d, ss.v_q)
        lead = IPM.R * T_s * phi * (phi * I + T_s * complex(jV.real / IPM.L_d, jV.imag / IPM.L_q))
        f[T_s] = (complex(*ss.forcing), lead / 12)
    got, lead = f[1e-5]
    assert abs(got - lead) < 0.01 * abs(lead)
    assert abs(f[1e-4][0]) / abs(f[5e-5][0]) == pytest.approx(8.0, rel=0.02)
    got, lead = f[1e-3]  # at ω_r T_s = 0.47 the next order is a fifth of it
    assert 0.5 * abs(lead) < abs(got) < 1.5 * abs(lead)


@pytest.mark.parametrize("pu", [0.2, 1.0])
def test_surface_flux_poles_are_the_sampled_continuous_ones(pu):
    """On a surface motor both flux observers' flux-error poles are those of
    ``s² + 2a s + ω_r²`` (``2a = g`` for Ortega's, ``2σ`` for the reduced-order) to
    first order in ``T_s``, and the angle loop's double pole is at ``e^{−w T_s}``."""
    m = SalientMotorParams(R=IPM.R, L_d=0.04, L_q=0.04, J=IPM.J, P=6, k_e=IPM.k_e)
    w_m = pu * IPMSM_W_NOM
    w_r = 3 * w_m
    for mod, a in (
        (ortega, 0.5 * (50.0 + w_r)),
        (reduced_order, 0.25 * m.R * 2 / 0.04 + 0.2 * w_r),
    ):
        dyn = mod.error_dynamics(m, InverterParams(f_sw=20e3), None, w_m, 0.0, 3.0)
        s = np.sort_complex(dyn.poles_s())
        flux = np.roots([1.0, 2 * a, w_r**2])
        got = [p for p in s if abs(p.real + 2 * math.pi * 50) > 1.0]
        assert np.allclose(np.sort_complex(np.array(got)), np.sort_complex(flux), rtol=0.03)
        assert sum(abs(p + 2 * math.pi * 50) < 1.0 for p in s) == 2


def test_mechanical_poles_are_placed():
    dyn = mechanical.error_dynamics(IPM, INV)
    assert np.allclose(np.abs(dyn.poles()), math.exp(-2 * math.pi * 20 * INV.T_s), rtol=1e-4)


def test_step_equals_update_and_records_pack():
    c = reduced_order.coefficients(IPM, INV)
    s = reduced_order.initial_state(c, 0.4, 10.0, 1.0, -2.0)
    assert s.dtype.names == reduced_order.ReducedOrderState._fields
    assert c[0]["sigma_0"] == pytest.approx(0.25 * 3.6 * (1 / 0.036 + 1 / 0.051))
    th, w = reduced_order.step(c, s, 1.1, -1.9, 20.0, 5.0)
    assert th == s[0]["theta"] and w == pytest.approx(s[0]["w"] / 3)
