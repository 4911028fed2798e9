"""Current ripple and the switching-loss proxy of a switched run, from the refined log.

The engine logs the phase currents only at the seven switching instants of each period
(:mod:`pmsmlab.plant.kernel`), where a piecewise-linear interpolation is not exact enough at
low switching frequencies (the interval is a sizeable part of ``τ_e = L_e/R``). So the
period is replayed: from each logged sample ``[i_d, i_q, ω_m, θ_e]`` and command
``[v_d, v_q]`` the modulator's seven intervals are rebuilt
(:func:`pmsmlab.plant.svm.switching_intervals` at the kernel's modulator angle) and the
plant is integrated across each interval with the kernel's own integrator
(:func:`pmsmlab.plant.kernel.integrate_interval`), stopping at the four Gauss-Legendre
nodes of the interval. That gives ``i_a, i_b, i_c`` and ``θ_e`` at nodes that integrate
every smooth function of the interval to quadrature error (degree 7), and the end state
of each period, which must equal the next logged sample (the ``max_mismatch_A`` returned).

Definitions (docs/methods.md, "Switching-frequency study")::

    fundamental of phase x:  the least-squares fit a_x cos θ_e(t) + b_x sin θ_e(t)
                             over the window (synchronous with the rotor)
    ripple RMS:              sqrt( (1/3) Σ_x (1/T_w) ∫ (i_x − fundamental_x)² dt )
    mean |i|:                (1/T_w) ∫ Σ_x |i_x| dt
    switching-loss proxy:    P_sw = f_sw · V_dc · mean|i|   (W per s of switching time)

The proxy is the hard-switching loss ``f_sw Σ_x (E_on + E_off)`` with a switching energy
proportional to the blocking voltage and the switched current, ``E = t_sw V_dc |i_x|``;
``t_sw`` (s), a property of the device, is left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from pmsmlab.engine.result import SimulationResult
from pmsmlab.errors import ParameterError
from pmsmlab.packed import pack
from pmsmlab.params import InverterParams, MotorParams, SimulationParams
from pmsmlab.plant import kernel
from pmsmlab.plant.records import load_record, plant_record
from pmsmlab.plant.state import initial_state
from pmsmlab.plant.svm import switching_intervals
from pmsmlab.plant.transforms import inverse_clarke, inverse_park

#: Gauss-Legendre nodes and weights on [0, 1] (4 points).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(4)
GL_NODES = 0.5 * (_GL_X + 1.0)
GL_WEIGHTS = 0.5 * _GL_W


@nb.njit(cache=True)
def _replay(log, k0, k1, T_s, n_p, V_dc, x, p, steps, nodes, weights, sums):
    """Replay periods ``k0 .. k1-1`` (see the module docstring); accumulates into ``sums``.

    ``sums`` (length 22): per phase x (3 blocks of 6) ``∫i², ∫i cos, ∫i sin, ∫cos², ∫sin²,
    ∫sin cos``; then ``∫Σ|i|``, ``T_w``, the largest end-of-period mismatch (A) and unused.
    Returns nothing; ``log`` rows are ``[i_d, i_q, w_m, theta_e, E.., v_d, v_q]``; ``x`` is
    a plant state record (:func:`pmsmlab.plant.state.initial_state`) restarted from each
    logged sample, ``p`` the unpacked plant record.
    """
    dt = np.empty(7)
    v_ab = np.empty((7, 2))
    s = x[0]
    for k in range(k0, k1):
        s["i_d"] = log[k, 0]
        s["i_q"] = log[k, 1]
        s["w_m"] = log[k, 2]
        s["theta_e"] = log[k, 3]
        theta_mod = kernel.modulator_angle(log[k, 3], n_p * log[k, 2], T_s, 0)
        v_al, v_be = inverse_park(log[k, 8], log[k, 9], theta_mod)
        switching_intervals(v_al, v_be, V_dc, T_s, dt, v_ab)
        t = k * T_s
        for i in range(7):
            if dt[i] <= 0.0:
                continue
            t_now = t
            for g in range(nodes.shape[0]):
                t_node = t + nodes[g] * dt[i]
                if t_node > t_now:
                    kernel.integrate_interval(
                        x, t_now, t_node - t_now, v_ab[i, 0], v_ab[i, 1], p, steps
                    )
                t_now = t_node
                w = weights[g] * dt[i]
                i_al, i_be = inverse_park(s["i_d"], s["i_q"], s["theta_e"])
                i_abc = inverse_clarke(i_al, i_be)
                for ph in range(3):
                    c_ph = math.cos(s["theta_e"] - 2.0 * math.pi * ph / 3.0)
                    s_ph = math.sin(s["theta_e"] - 2.0 * math.pi * ph / 3.0)
                    cur = i_abc[ph]
                    b = 6 * ph
                    sums[b] += w * cur * cur
                    sums[b + 1] += w * cur * c_ph
                    sums[b + 2] += w * cur * s_ph
                    sums[b + 3] += w * c_ph * c_ph
                    sums[b + 4] += w * s_ph * s_ph
                    sums[b + 5] += w * s_ph * c_ph
                    sums[18] += w * abs(cur)
            t_end = t + dt[i]
            if t_end > t_now:
                kernel.integrate_interval(x, t_now, t_end - t_now, v_ab[i, 0], v_ab[i, 1], p, steps)
            t = t_end
        sums[19] += T_s
        if k + 1 < log.shape[0]:
            err = max(abs(s["i_d"] - log[k + 1, 0]), abs(s["i_q"] - log[k + 1, 1]))
            if err > sums[20]:
                sums[20] = err


@dataclass(frozen=True)
class Ripple:
    """Current ripple of a window of a switched run (module docstring).

    Attributes
    ----------
    ripple_rms_A : float
        RMS of the phase current minus its fundamental, averaged over the three phases (A).
    fundamental_A : float
        Amplitude of the fundamental, averaged over the three phases (A).
    mean_abs_A : float
        ``(1/T_w) ∫ Σ_x |i_x| dt`` (A).
    window_s : float
        Length of the window (s).
    max_mismatch_A : float
        Largest difference between a replayed period's end and the next logged sample (A):
        the replay's own error.
    """

    ripple_rms_A: float
    fundamental_A: float
    mean_abs_A: float
    window_s: float
    max_mismatch_A: float


def window_periods(T_s: float, w_m: float, n_p: int, fundamentals: int) -> int:
    """Whole control periods closest to ``fundamentals`` electrical periods at ``w_m``.

    Parameters
    ----------
    T_s : float
        Control period (s).
    w_m : float
        Mechanical speed (rad/s), not 0.
    n_p : int
        Pole pairs.
    fundamentals : int
        Electrical periods wanted.
    """
    if w_m == 0.0:
        raise ParameterError("ripple.w_m", "the fundamental needs a non-zero speed")
    T_1 = 2.0 * math.pi / abs(n_p * w_m)
    return max(1, round(fundamentals * T_1 / T_s))


def current_ripple(
    result: SimulationResult,
    motor: MotorParams,
    inverter: InverterParams,
    sim: SimulationParams,
    n_periods: int,
) -> Ripple:
    """Ripple, fundamental and mean |i| over the last ``n_periods`` control periods.

    Parameters
    ----------
    result : SimulationResult
        A switched run without computation delay, with a constant load (no sine, no
        callable), as :func:`pmsmlab.engine.simulate.simulate` returns it.
    motor : MotorParams
        The plant that was simulated.
    inverter : InverterParams
        Its inverter (``delay`` must be False).
    sim : SimulationParams
        Its settings (``modulation`` must be ``"switched"``; ``h_max`` is reused).
    n_periods : int
        Window length in control periods (the run's last ones, excluding the final sample).
    """
    if sim.modulation != "switched" or inverter.delay or not inverter.ideal:
        raise ParameterError(
            "ripple", "needs a switched run of an ideal inverter without computation delay"
        )
    n = result.t.size
    if not 1 <= n_periods < n:
        raise ParameterError("ripple.n_periods", f"must be in 1..{n - 1}, got {n_periods}")
    log = np.column_stack(
        [result.i_d, result.i_q, result.w_m, result.theta_e, result.energy, result.v_d, result.v_q]
    )
    T_L = float(result.T_L[-1])
    rec = plant_record(motor, inverter, sim, load_record(T_L), i_trip=np.inf)
    steps = np.array([[np.inf], [np.nan]])
    sums = np.zeros(22)
    k1 = n - 1
    _replay(
        log,
        k1 - n_periods,
        k1,
        inverter.T_s,
        float(motor.n_p),
        inverter.V_dc,
        initial_state(),
        pack(rec)[0],
        steps,
        GL_NODES,
        GL_WEIGHTS,
        sums,
    )
    T_w = sums[19]
    ripple_sq, amp = 0.0, 0.0
    for ph in range(3):
        s = sums[6 * ph : 6 * ph + 6]
        G = np.array([[s[3], s[5]], [s[5], s[4]]])
        c = np.array([s[1], s[2]])
        ab = np.linalg.solve(G, c)
        ripple_sq += max(0.0, s[0] - float(c @ ab))
        amp += float(np.hypot(*ab))
    return Ripple(
        ripple_rms_A=math.sqrt(ripple_sq / (3.0 * T_w)),
        fundamental_A=amp / 3.0,
        mean_abs_A=float(sums[18] / T_w),
        window_s=float(T_w),
        max_mismatch_A=float(sums[20]),
    )


def switching_loss_proxy(f_sw: float, V_dc: float, mean_abs_A: float) -> float:
    """``P_sw / t_sw = f_sw V_dc Σ_x mean|i_x|`` (W/s; module docstring).

    Parameters
    ----------
    f_sw : float
        Switching frequency (Hz).
    V_dc : float
        DC-link voltage (V).
    mean_abs_A : float
        ``(1/T_w) ∫ Σ_x |i_x| dt`` (A), from :func:`current_ripple`.
    """
    return f_sw * V_dc * mean_abs_A
