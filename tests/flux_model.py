"""An independent reference for the salient motor: the PMSM in the stationary frame with the
*flux linkage* as state (``dψ_αβ/dt = v_αβ − R i_αβ``, currents from the flux through the
rotor-frame inductances), not the engine's dq current form, for SciPy's ``solve_ivp``."""

import math

import numpy as np

from pmsmlab.params import SalientMotorParams

#: The interior PMSM of the flux-model checks.
IPM = SalientMotorParams(L_d=30e-3, L_q=50e-3)


def axes(th):
    """Unit d and q axes in αβ for the paper's Park convention (d at θ_e − π/2)."""
    s, c = math.sin(th), math.cos(th)
    return (s, -c), (c, s)


def flux_rhs(t, y, v_al, v_be, m, T_L):
    """State ``[ψ_α, ψ_β, ω_m, θ_e]``; currents from ψ_d = L_d i_d + λ_m, ψ_q = L_q i_q."""
    psi_a, psi_b, w_m, th = y
    d, q = axes(th)
    psi_d = psi_a * d[0] + psi_b * d[1]
    psi_q = psi_a * q[0] + psi_b * q[1]
    i_d = (psi_d - m.lambda_m) / m.L_d
    i_q = psi_q / m.L_q
    i_a = i_d * d[0] + i_q * q[0]
    i_b = i_d * d[1] + i_q * q[1]
    T_e = 1.5 * m.n_p * (psi_a * i_b - psi_b * i_a)
    return [
        v_al - m.R * i_a,
        v_be - m.R * i_b,
        (T_e - m.B_m * w_m - T_L(t, w_m)) / m.J,
        m.n_p * w_m,
    ]


def dq_of(y, m):
    d, q = axes(y[3])
    psi_d = y[0] * d[0] + y[1] * d[1]
    psi_q = y[0] * q[0] + y[1] * q[1]
    return (psi_d - m.lambda_m) / m.L_d, psi_q / m.L_q


def initial_flux(m):
    d, _ = axes(0.0)
    return np.array([m.lambda_m * d[0], m.lambda_m * d[1], 0.0, 0.0])
