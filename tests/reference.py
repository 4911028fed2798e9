"""An independent reference integrator for the exactness tests.

The PMSM written in the stationary αβ frame (not the engine's dq form), with the magnet
flux ``λ_αβ = λ_m [sin θ_e, −cos θ_e]`` of the paper's convention, integrated by SciPy's
``solve_ivp`` (DOP853, rtol 1e-10) with one call per switching interval.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from pmsmlab.plant.svm import switching_intervals
from pmsmlab.plant.transforms import inverse_park, park


def rhs_alpha_beta(t, y, v_alpha, v_beta, motor, T_L):
    i_al, i_be, w_m, th = y
    lam = motor.lambda_m
    w_r = motor.n_p * w_m
    e_al = w_r * lam * math.cos(th)
    e_be = w_r * lam * math.sin(th)
    T_e = 1.5 * motor.k_e * (i_al * math.cos(th) + i_be * math.sin(th))
    return [
        (v_alpha - motor.R * i_al - e_al) / motor.L_e,
        (v_beta - motor.R * i_be - e_be) / motor.L_e,
        (T_e - motor.B_m * w_m - T_L(t, w_m)) / motor.J,
        w_r,
    ]


def reference_run(motor, inverter, v_dq, T_L, n_periods, switched=True, rtol=1e-10):
    """Open-loop run of ``n_periods`` with constant dq command ``v_dq`` (V).

    Returns arrays sampled at the period starts: ``i_d, i_q, w_m, theta_e``.
    """
    T_s = inverter.T_s
    y = np.zeros(4)
    out = np.zeros((n_periods, 4))
    dt = np.zeros(7)
    v_ab = np.zeros((7, 2))
    for k in range(n_periods):
        i_d, i_q = park(y[0], y[1], y[3])
        out[k] = i_d, i_q, y[2], y[3]
        theta_mod = y[3] + 0.5 * motor.n_p * y[2] * T_s
        v_al, v_be = inverse_park(v_dq[0], v_dq[1], theta_mod)
        if switched:
            switching_intervals(v_al, v_be, inverter.V_dc, T_s, dt, v_ab)
            segments = [(dt[i], v_ab[i, 0], v_ab[i, 1]) for i in range(7) if dt[i] > 0]
        else:
            segments = [(T_s, v_al, v_be)]
        t = k * T_s
        for d, va, vb in segments:
            sol = solve_ivp(
                rhs_alpha_beta,
                (t, t + d),
                y,
                method="DOP853",
                rtol=rtol,
                atol=1e-12,
                args=(va, vb, motor, T_L),
            )
            y = sol.y[:, -1]
            t += d
    return out
