"""The cascaded PI of :mod:`pmsmlab.control.pi` and the plant period in one compiled loop.

:func:`pi_loop` runs the periods ``[k_from, k_to)`` of a run without returning to Python:
per period the same operations as :meth:`pmsmlab.control.pi.CascadedPI.step` (speed PI,
``i_q*`` clip, MTPA with saliency, current PIs with the optional feed-forward, clamping
anti-windup, any of the three discretizations: they differ only in the coefficients), then
:func:`pmsmlab.plant.kernel.period_step`. Same floating-point operations in the same order
as the Python path: the two paths agree bit for bit (``tests/test_compiled_loop.py``).

The controller's state is a float array ``[x_ω, x_d, x_q, i_q*, i_d*]``: the first four
are :meth:`pmsmlab.control.pi.CascadedPI.get_state`, the last the attribute ``i_d_ref``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from pmsmlab.control import pi
from pmsmlab.control.base import LIMIT_CURRENT, LIMIT_OVERMODULATION, LIMIT_VOLTAGE
from pmsmlab.control.fused import FusedLoop
from pmsmlab.control.mtpa import mtpa_solve
from pmsmlab.plant.kernel import (
    OVERMODULATION,
    exact_switched,
    exact_switched_step,
    period_step,
)

__all__ = ["CompiledPI", "pi_loop"]


#: :func:`pmsmlab.control.pi.pi_step` compiled from its own source (one definition).
_pi = nb.njit(cache=True, inline="always")(pi.pi_step)


@nb.njit(cache=True)
def pi_step(k, i_d, i_q, w_m, w_ref, cstate, c):
    """One step of :meth:`pmsmlab.control.pi.CascadedPI.step` on the state array.

    Parameters
    ----------
    k : int
        Sample index into ``w_ref``.
    i_d, i_q, w_m : float
        The sample (A, A, rad/s).
    w_ref : numpy.ndarray
        Speed reference (rad/s).
    cstate : numpy.ndarray
        Shape (5,): ``[x_ω, x_d, x_q, i_q*, i_d*]``, updated in place.
    c : numpy.ndarray
        Coefficients ``[kpe_w, kit_w, kpe_i, kit_i, kpe_q, kit_q, i_q_max (A), v_max (V),
        mtpa, feedforward, 1.5 k_e, λ_m, L_q − L_d, 1.5 n_p, n_p L_d, n_p L_q, k_e]``.

    Returns
    -------
    v_d, v_q : float
        The command (V).
    flags : int
        ``LIMIT_CURRENT`` and ``LIMIT_VOLTAGE`` bits.
    """
    u, cstate[0], lim_w = _pi(w_ref[k] - w_m, cstate[0], c[0], c[1], 0.0, c[6])
    if c[8] != 0.0:
        i_d_ref, u = mtpa_solve(c[10] * u, c[11], c[12], c[13], cstate[3])
        cstate[4] = i_d_ref
        e_d = i_d_ref - i_d
    else:
        e_d = -i_d
    cstate[3] = u
    if c[9] != 0.0:
        ff_d = -c[15] * w_m * i_q
        ff_q = c[14] * w_m * i_d + c[16] * w_m
    else:
        ff_d = 0.0
        ff_q = 0.0
    v_d, cstate[1], lim_d = _pi(e_d, cstate[1], c[2], c[3], ff_d, c[7])
    v_q, cstate[2], lim_q = _pi(u - i_q, cstate[2], c[4], c[5], ff_q, c[7])
    flags = (LIMIT_CURRENT if lim_w else 0) | (LIMIT_VOLTAGE if lim_d or lim_q else 0)
    return v_d, v_q, flags


@nb.njit(cache=True)
def pi_loop(k_from, k_to, k0, x, p, steps, fine, log, flags, w_ref, cstate, c, done):
    """Run the periods ``[k_from, k_to)``: :func:`pi_step`, then the plant period.

    Parameters
    ----------
    k_from, k_to : int
        Periods of this chunk (indices into ``log``, ``flags``, ``w_ref``).
    k0 : int
        Sample index of period 0 (a run continued from a snapshot).
    x, p, steps, fine, log : numpy.ndarray
        As for :func:`pmsmlab.plant.kernel.period_step` (``p`` packed).
    flags : numpy.ndarray
        Per-period flags (int64), written.
    w_ref : numpy.ndarray
        Speed reference (rad/s).
    cstate, c : numpy.ndarray
        As for :func:`pi_step`.
    done : numpy.ndarray
        Shape (1,), int64: set to the number of periods completed after each one (what a
        Ctrl-C arriving during the call reports).

    Returns
    -------
    k : int
        The last period run.
    status : int
        Its kernel status (a stop status ends the chunk early).
    """
    s = x[0]
    i_d, i_q, w_m = s["i_d"], s["i_q"], s["w_m"]
    status = 0
    k = k_from
    exact_plant = exact_switched(p)
    for k in range(k_from, k_to):
        v_d, v_q, f = pi_step(k, i_d, i_q, w_m, w_ref, cstate, c)
        if exact_plant and math.isfinite(v_d) and math.isfinite(v_q):
            i_d, i_q, w_m, status = exact_switched_step(k0 + k, v_d, v_q, x, p, steps, fine, log, k)
        else:
            i_d, i_q, w_m, status = period_step(k0 + k, v_d, v_q, x, p, steps, fine, log, k)
        flags[k] = f | (LIMIT_OVERMODULATION if status & OVERMODULATION else 0)
        done[0] = k + 1
        if status > OVERMODULATION:
            break
    return k, status


class CompiledPI(FusedLoop):
    """What the engine needs to run a :class:`~pmsmlab.control.pi.CascadedPI` compiled.

    Parameters
    ----------
    controller : CascadedPI
        The controller; its state is read now and written back after each chunk.
    """

    def __init__(self, controller) -> None:
        ct = controller
        self.controller = ct
        self.coef = np.array(
            [
                ct._kpe_w,
                ct._kit_w,
                ct._kpe_i,
                ct._kit_i,
                ct._kpe_q,
                ct._kit_q,
                ct.i_q_max,
                ct.v_max,
                1.0 if ct.mtpa else 0.0,
                1.0 if ct.feedforward else 0.0,
                ct._ke15,
                ct._lam_m,
                ct._dL,
                ct._c_T,
                ct._npLd,
                ct._npLq,
                ct._ke,
            ],
            dtype=float,
        )
        self.state = np.append(ct.get_state(), ct.i_d_ref)
        self.done = np.zeros(1, dtype=np.int64)  # periods completed (Ctrl-C)

    flag_mask = LIMIT_CURRENT | LIMIT_VOLTAGE

    def kernel(self):
        """The compiled loop and the arrays it takes after the engine's ones."""
        return pi_loop, (self.state, self.coef, self.done)

    def write_back(self) -> None:
        """Write the loop's state arrays into the controller object."""
        self.controller.set_state(self.state[:4])
        self.controller.i_d_ref = float(self.state[4])
