"""Linearized estimation-error dynamics of the observers, and the sampled steady state of the
motor that drives them (docs/model.md, "Observers: error dynamics").

Each observer's ``error_dynamics`` linearizes its own discrete step about an operating point
(constant electrical speed ``ω_r``, sampled dq current ``I = i_d + j i_q``, nominal
parameters) into an :class:`ErrorDynamics`::

    x_{k+1} = A x_k + B f_k,    y_k = C x_k + D f_k,

``x`` the error states at sample ``k`` (listed in ``states``), ``y = [δ, Δω_m]`` the angle
error (rad, estimate minus truth) and the mechanical speed error (rad/s). For the flux
observers ``f`` is a flux forcing per period in true rotor coordinates at ``t_{k+1}``
(V s, ``[d, q]``: what a model error adds to the flux estimate's error over one period) and
``D = 0``; the mechanical observer's inputs are its own (its ``error_dynamics``).

Two forcings are computed here: a resistance error (:func:`resistance_forcing`) and the
sampled model's own error with exact parameters (:func:`sampled_steady_state`): the
trapezoid of the resistive drop against the exact integral of the current between samples,
from the closed-form periodic steady state of the dq motor under the zero-order-hold
(stationary-frame) voltage of the average inverter.
"""

from __future__ import annotations

import cmath
import math
from typing import NamedTuple

import numpy as np

from pmsmlab.params.motor import Motor

__all__ = [
    "ErrorDynamics",
    "SampledSteadyState",
    "complex_matrix",
    "resistance_forcing",
    "rotation",
    "sampled_steady_state",
]


class ErrorDynamics(NamedTuple):
    """Discrete linear error system (module docstring).

    Attributes
    ----------
    A : numpy.ndarray
        Shape (n, n), the error map over one period.
    B : numpy.ndarray
        Shape (n, 2), input of the flux forcing ``f = [f_d, f_q]`` (V s).
    C : numpy.ndarray
        Shape (2, n), outputs ``[δ (rad), Δω_m (rad/s)]``.
    T_s : float
        Sampling period (s).
    states : tuple of str
        Names of the states.
    D : numpy.ndarray or None
        Shape (2, 2), direct feed-through of the inputs; None is zero.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    T_s: float
    states: tuple[str, ...]
    D: np.ndarray | None = None

    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A`` (the discrete poles)."""
        return np.linalg.eigvals(self.A)

    def poles_s(self) -> np.ndarray:
        """The poles as continuous-time rates ``ln(z)/T_s`` (1/s, complex)."""
        return np.log(self.poles().astype(complex)) / self.T_s

    def gain(self) -> np.ndarray:
        """Steady-state gain ``C (I − A)^{-1} B + D`` from a constant forcing to the outputs,
        shape (2, 2) (for a flux forcing: rad per V s, rad/s per V s)."""
        n = self.A.shape[0]
        G = self.C @ np.linalg.solve(np.eye(n) - self.A, self.B)
        return G if self.D is None else G + self.D

    def steady_state(self, f: np.ndarray) -> np.ndarray:
        """The outputs ``[δ, Δω_m]`` a constant forcing leaves in steady state.

        Parameters
        ----------
        f : numpy.ndarray
            Shape (2,): forcing ``[f_d, f_q]`` per period (V s).
        """
        return self.gain() @ np.asarray(f, dtype=float)

    def response(self, x0: np.ndarray, n: int) -> np.ndarray:
        """Free response: outputs ``y_k`` for ``k = 0 … n−1`` from ``x_0``, shape (n, 2).

        Parameters
        ----------
        x0 : numpy.ndarray
            Initial error state (``states`` order).
        n : int
            Number of samples.
        """
        x = np.asarray(x0, dtype=float).copy()
        out = np.empty((n, 2))
        for k in range(n):
            out[k] = self.C @ x
            x = self.A @ x
        return out


def complex_matrix(z: complex) -> np.ndarray:
    """The real 2×2 matrix of the multiplication by ``z`` on ``[re, im]``.

    Parameters
    ----------
    z : complex
        The multiplier.
    """
    return np.array([[z.real, -z.imag], [z.imag, z.real]])


def resistance_forcing(dR: float, w_r: float, i_d: float, i_q: float, T_s: float) -> np.ndarray:
    """Flux forcing per period of a resistance error ``dR = R̂ − R`` (V s, ``[d, q]``).

    The observer subtracts ``R̂ T_s (i_k + i_{k+1})/2`` where ``R T_s (i_k + i_{k+1})/2``
    belongs (the trapezoid's own error is :func:`sampled_steady_state`'s); in rotor
    coordinates at ``t_{k+1}`` the two samples are ``I e^{−jω_r T_s}`` and ``I``:
    ``f = −dR T_s I (1 + e^{−jω_r T_s})/2``.

    Parameters
    ----------
    dR : float
        Resistance error of the observer's model (Ω).
    w_r : float
        Electrical speed (rad/s).
    i_d, i_q : float
        Sampled dq current (A).
    T_s : float
        Period (s).
    """
    f = -dR * T_s * complex(i_d, i_q) * (1.0 + cmath.exp(-1j * w_r * T_s)) / 2.0
    return np.array([f.real, f.imag])


class SampledSteadyState(NamedTuple):
    """The periodic steady state of the dq motor at constant speed under a stationary-frame
    zero-order-hold voltage (:func:`sampled_steady_state`).

    Attributes
    ----------
    v_d, v_q : float
        The dq voltage at mid-period (V): the average inverter applies
        ``inverse_park(v_d, v_q, θ_e + ω_r T_s/2)`` over the period, as the plant does.
    forcing : numpy.ndarray
        Shape (2,): the sampled voltage model's flux error per period with exact
        parameters, ``R (∫ i dt − T_s (i_k + i_{k+1})/2)`` in rotor coordinates at
        ``t_{k+1}`` (V s).
    """

    v_d: float
    v_q: float
    forcing: np.ndarray


def sampled_steady_state(
    motor: Motor, w_r: float, i_d: float, i_q: float, T_s: float
) -> SampledSteadyState:
    """The voltage that holds the samples at ``i_d + j i_q`` and the trapezoid's error.

    Closed form: over one period (``τ`` from its start) the rotor-frame state
    ``[i_d, i_q, v_d, v_q, m_d, m_q, 1]`` obeys a linear system with constant coefficients
    (the motor's dq equations, ``dv/dτ = −jω_r v`` for a fixed αβ voltage,
    ``dm/dτ = i − jω_r m`` for the stationary-frame charge ``∫ i dt`` seen in the rotating
    frame), solved by one matrix exponential; periodicity of the samples fixes the voltage.

    Parameters
    ----------
    motor : Motor
        The motor (``R, L_d, L_q, lambda_m``).
    w_r : float
        Electrical speed (rad/s).
    i_d, i_q : float
        The sampled dq current (A).
    T_s : float
        Period (s).
    """
    R, L_d, L_q, psi_f, w = motor.R, motor.L_d, motor.L_q, motor.lambda_m, w_r
    F = np.zeros((7, 7))
    F[0, [0, 1, 2]] = [-R / L_d, w * L_q / L_d, 1.0 / L_d]
    F[1, [0, 1, 3, 6]] = [-w * L_d / L_q, -R / L_q, 1.0 / L_q, -w * psi_f / L_q]
    F[2, 3], F[3, 2] = w, -w
    F[4, [0, 5]] = [1.0, w]
    F[5, [1, 4]] = [1.0, -w]
    from scipy.linalg import expm  # heavy (0.4 s): imported by the analyses that use it

    P = expm(F * T_s)
    I = np.array([i_d, i_q])
    # i(T_s) = P_ii I + P_iv v0 + P_i1 = I
    v0 = np.linalg.solve(P[0:2, 2:4], I - P[0:2, 0:2] @ I - P[0:2, 6])
    m = P[4:6, 0:2] @ I + P[4:6, 2:4] @ v0 + P[4:6, 6]
    trap = T_s * complex(i_d, i_q) * (1.0 + cmath.exp(-1j * w * T_s)) / 2.0
    f = R * (complex(m[0], m[1]) - trap)
    v_mid = complex(v0[0], v0[1]) * cmath.exp(-0.5j * w * T_s)
    return SampledSteadyState(v_mid.real, v_mid.imag, np.array([f.real, f.imag]))


def rotation(phi: float) -> np.ndarray:
    """The 2×2 matrix of ``e^{−jφ}``: a rotor-frame vector seen one period later
    (``φ = ω_r T_s``).

    Parameters
    ----------
    phi : float
        Angle the rotor turns (rad).
    """
    return complex_matrix(complex(math.cos(phi), -math.sin(phi)))
