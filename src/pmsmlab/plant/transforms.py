"""Frame transforms, in the paper's convention (eq. 4), defined once for the whole package.

The paper's Park transform puts ``sin`` in the d row and ``cos`` in the q row and is
amplitude-invariant (factor 2/3)::

    [f_d]         [sin θ_e   sin(θ_e − 2π/3)   sin(θ_e + 2π/3)] [f_a]
    [f_q] = 2/3 · [cos θ_e   cos(θ_e − 2π/3)   cos(θ_e + 2π/3)] [f_b]
                                                                 [f_c]

Split into Clarke (abc → αβ, amplitude-invariant, α on phase a) and a rotation::

    f_α = (2 f_a − f_b − f_c)/3,      f_β = (f_b − f_c)/√3
    f_d = f_α sin θ_e − f_β cos θ_e,  f_q = f_α cos θ_e + f_β sin θ_e

so the d axis lies at θ_e − π/2 in the αβ plane. A magnet flux linkage
``λ_abc = λ_m [sin θ_e, sin(θ_e − 2π/3), sin(θ_e + 2π/3)]`` maps to ``λ_d = λ_m, λ_q = 0``,
and ``k_e = n_p λ_m``. The plant (``kernel.py``) and the modulator (``svm.py``) both use
these functions.

All functions are scalar, numba-compiled, and also work on NumPy arrays from Python via
the ``*_array`` wrappers.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

SQRT3 = math.sqrt(3.0)


@nb.njit(cache=True, inline="always")
def clarke(f_a: float, f_b: float, f_c: float) -> tuple[float, float]:
    """abc → αβ, amplitude-invariant; the zero sequence is dropped.

    Parameters
    ----------
    f_a : float
        Phase a.
    f_b : float
        Phase b.
    f_c : float
        Phase c.
    """
    return (2.0 * f_a - f_b - f_c) / 3.0, (f_b - f_c) / SQRT3


@nb.njit(cache=True, inline="always")
def inverse_clarke(f_alpha: float, f_beta: float) -> tuple[float, float, float]:
    """αβ → abc with zero zero-sequence.

    Parameters
    ----------
    f_alpha : float
        α component.
    f_beta : float
        β component.
    """
    return (f_alpha, -0.5 * f_alpha + 0.5 * SQRT3 * f_beta, -0.5 * f_alpha - 0.5 * SQRT3 * f_beta)


@nb.njit(cache=True, inline="always")
def park(f_alpha: float, f_beta: float, theta_e: float) -> tuple[float, float]:
    """αβ → dq at electrical angle ``theta_e`` (rad), paper convention (eq. 4).

    Parameters
    ----------
    f_alpha : float
        α component.
    f_beta : float
        β component.
    theta_e : float
        Electrical angle (rad).
    """
    s = math.sin(theta_e)
    c = math.cos(theta_e)
    return f_alpha * s - f_beta * c, f_alpha * c + f_beta * s


@nb.njit(cache=True, inline="always")
def inverse_park(f_d: float, f_q: float, theta_e: float) -> tuple[float, float]:
    """dq → αβ at electrical angle ``theta_e`` (rad), the inverse of :func:`park`.

    Parameters
    ----------
    f_d : float
        d component.
    f_q : float
        q component.
    theta_e : float
        Electrical angle (rad).
    """
    s = math.sin(theta_e)
    c = math.cos(theta_e)
    return f_d * s + f_q * c, -f_d * c + f_q * s


def abc_to_dq(f_abc: np.ndarray, theta_e: np.ndarray | float) -> np.ndarray:
    """Paper's eq. (4) on arrays: ``f_abc`` of shape (..., 3) → (..., 2) ``[f_d, f_q]``.

    Parameters
    ----------
    f_abc : numpy.ndarray
        Phase quantities, shape (..., 3).
    theta_e : numpy.ndarray or float
        Electrical angle(s) (rad).
    """
    f_abc = np.asarray(f_abc, dtype=float)
    th = np.asarray(theta_e, dtype=float)
    rows = np.stack(
        [
            np.sin(th),
            np.sin(th - 2 * np.pi / 3),
            np.sin(th + 2 * np.pi / 3),
            np.cos(th),
            np.cos(th - 2 * np.pi / 3),
            np.cos(th + 2 * np.pi / 3),
        ],
        axis=-1,
    ).reshape(th.shape + (2, 3))
    return 2.0 / 3.0 * np.einsum("...ij,...j->...i", rows, f_abc)


def dq_to_abc(f_dq: np.ndarray, theta_e: np.ndarray | float) -> np.ndarray:
    """Inverse of :func:`abc_to_dq` (zero zero-sequence): (..., 2) → (..., 3).

    Parameters
    ----------
    f_dq : numpy.ndarray
        dq quantities, shape (..., 2).
    theta_e : numpy.ndarray or float
        Electrical angle(s) (rad).
    """
    f_dq = np.asarray(f_dq, dtype=float)
    th = np.asarray(theta_e, dtype=float)[..., None]
    shifts = np.array([0.0, -2 * np.pi / 3, 2 * np.pi / 3])
    return f_dq[..., :1] * np.sin(th + shifts) + f_dq[..., 1:2] * np.cos(th + shifts)
