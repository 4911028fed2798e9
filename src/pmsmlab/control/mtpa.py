"""Maximum torque per ampere (MTPA) for a PMSM with saliency (docs/model.md, "Interior PMSM").

Torque of the dq model (amplitude-invariant Park, so the factor 1.5)::

    T_e = 1.5 n_p (λ_m i_q + (L_d − L_q) i_d i_q) = 1.5 n_p i_q (λ_m − ΔL i_d),
    ΔL = L_q − L_d

For a q current ``i_q`` the d current that maximizes torque per ampere is

    i_d = λ_m/(2ΔL) − sqrt((λ_m/(2ΔL))² + i_q²)
        = −2 ΔL i_q² / (λ_m + sqrt(λ_m² + 4 ΔL² i_q²))

(the second form is the same number without the cancellation at small ``i_q``, and is 0
at ``ΔL = 0``: the surface PMSM's ``i_d = 0``; for ``ΔL < 0`` it gives the other root,
``i_d > 0``, the MTPA of a motor with ``L_d > L_q``). A torque demand ``T*`` maps to the
point of that curve with ``T_e = T*``, found by Newton's method on ``i_q`` (the torque along
the curve is odd and strictly increasing in ``i_q``). The scalar functions are compiled
by numba: the PI solves once per period.
"""

from __future__ import annotations

import math

import numba as nb

from pmsmlab.params.motor import Motor


@nb.njit(cache=True)
def mtpa_i_d(i_q: float, lambda_m: float, dL: float) -> float:
    """MTPA d current (A) for the q current ``i_q`` (A).

    Parameters
    ----------
    i_q : float
        q current (A).
    lambda_m : float
        Magnet flux linkage (V s, electrical).
    dL : float
        Saliency ``ΔL = L_q − L_d`` (H); 0 gives ``i_d = 0``.
    """
    return (
        -2.0
        * dL
        * i_q
        * i_q
        / (lambda_m + math.sqrt(lambda_m * lambda_m + 4.0 * dL * dL * i_q * i_q))
    )


@nb.njit(cache=True)
def mtpa_slope(i_q: float, lambda_m: float, dL: float) -> float:
    """Derivative ``d i_d / d i_q`` of :func:`mtpa_i_d` (A/A).

    Parameters
    ----------
    i_q : float
        q current (A).
    lambda_m : float
        Magnet flux linkage (V s).
    dL : float
        ``L_q − L_d`` (H).
    """
    g = math.sqrt(lambda_m * lambda_m + 4.0 * dL * dL * i_q * i_q)
    den = lambda_m + g
    return -2.0 * dL * (2.0 * i_q * den - i_q * i_q * 4.0 * dL * dL * i_q / g) / (den * den)


def torque(i_d: float, i_q: float, motor: Motor) -> float:
    """Electromagnetic torque ``1.5 n_p (λ_m i_q + (L_d − L_q) i_d i_q)`` (N m).

    Parameters
    ----------
    i_d, i_q : float
        dq currents (A).
    motor : Motor
        Either motor form.
    """
    return 1.5 * motor.n_p * (motor.lambda_m * i_q + (motor.L_d - motor.L_q) * i_d * i_q)


def mtpa_currents(
    T_ref: float, motor: Motor, tol: float = 1e-12, max_iter: int = 30
) -> tuple[float, float]:
    """The MTPA currents ``(i_d*, i_q*)`` (A) that produce the torque ``T_ref`` (N m).

    Newton's method on ``f(i_q) = T_e(i_d(i_q), i_q) − T_ref`` from the surface-motor value
    ``i_q = T_ref / (1.5 n_p λ_m)``; ``f`` is odd, increasing and convex for ``i_q > 0``
    (``ΔL > 0``), so the iterates decrease monotonically onto the root (a few steps).

    Parameters
    ----------
    T_ref : float
        Torque demand (N m).
    motor : Motor
        Either motor form (uses ``L_d, L_q, λ_m, n_p``).
    tol : float
        Stop when the Newton step is below ``tol`` times ``|i_q|`` (or 1e-300 A).
    max_iter : int
        Most Newton steps.

    Returns
    -------
    i_d, i_q : float
        On the MTPA curve; ``(0, T_ref/(1.5 n_p λ_m))`` for a surface motor.
    """
    return mtpa_solve(
        T_ref, motor.lambda_m, motor.L_q - motor.L_d, 1.5 * motor.n_p, tol=tol, max_iter=max_iter
    )


@nb.njit(cache=True)
def mtpa_solve(
    T_ref: float,
    lambda_m: float,
    dL: float,
    c: float,
    i_q_start: float = 0.0,
    tol: float = 1e-12,
    max_iter: int = 30,
) -> tuple[float, float]:
    """:func:`mtpa_currents` on plain numbers, optionally warm-started (for controllers).

    Parameters
    ----------
    T_ref : float
        Torque demand (N m).
    lambda_m : float
        Magnet flux linkage (V s).
    dL : float
        ``L_q − L_d`` (H).
    c : float
        ``1.5 n_p``.
    i_q_start : float
        A start for Newton's method with the sign of the solution (e.g. the previous
        sample's ``i_q*``, A); 0 or the wrong sign: the surface-motor value, from which
        the iterates are monotone. Newton's method converges from any start of the right
        sign (``f`` convex there); the result agrees with the cold start to ``tol``.
    tol, max_iter : float, int
        As for :func:`mtpa_currents`.
    """
    i_q = T_ref / (c * lambda_m)
    if dL == 0.0:
        return 0.0, i_q
    if i_q_start * i_q > 0.0:
        i_q = i_q_start
    for _ in range(max_iter):
        i_d = mtpa_i_d(i_q, lambda_m, dL)
        f = c * i_q * (lambda_m - dL * i_d) - T_ref
        df = c * ((lambda_m - dL * i_d) - dL * i_q * mtpa_slope(i_q, lambda_m, dL))
        step = f / df
        i_q -= step
        if abs(step) <= tol * max(abs(i_q), 1e-300):
            break
    return mtpa_i_d(i_q, lambda_m, dL), i_q


def mtpa_gains(i_q: float, motor: Motor) -> tuple[float, float]:
    """Small-signal slopes of the MTPA map at the point with q current ``i_q`` (A): the
    change of ``(i_d*, i_q*)`` per unit change of ``T_ref / (1.5 k_e)`` (the torque demand
    expressed as the surface motor's q current, A/A).

    Parameters
    ----------
    i_q : float
        q current of the operating point (A).
    motor : Motor
        Either motor form.

    Returns
    -------
    c_d, c_q : float
        ``(0, 1)`` for a surface motor.
    """
    lam, dL = motor.lambda_m, motor.L_q - motor.L_d
    if dL == 0.0:
        return 0.0, 1.0
    i_d = mtpa_i_d(i_q, lam, dL)
    slope = mtpa_slope(i_q, lam, dL)
    dT_diq = 1.5 * motor.n_p * ((lam - dL * i_d) - dL * i_q * slope)
    c_q = 1.5 * motor.k_e / dT_diq
    return slope * c_q, c_q
