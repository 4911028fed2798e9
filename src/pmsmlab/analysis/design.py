"""Continuous-time analysis of the paper's PI cascade design (python-control).

The speed loop of section III with the current loop replaced by what the IMC design makes
of it, ``ω_ci/(s + ω_ci)``:

* speed PI ``K_p + K_i/s``, ``K_p = ω_cω J/(1.5 k_e)``, ``K_i = K_p ω_z``,
  ``ω_z = w_z_factor B_m/J`` (eq. 8, Table II);
* mechanics ``1.5 k_e/(sJ + B_m)`` (eq. 6);
* optionally a pure delay ``e^{−s τ}`` in the loop.

:func:`speed_loop` is the open loop ``L(s)`` as a :class:`control.TransferFunction`,
:func:`closed_loop` its unity-feedback closure ``T = L/(1 + L)`` (:func:`control.feedback`),
:func:`ct_closed_loop` the frequency response of ``T`` (with the delay, which no rational
transfer function holds exactly, applied to ``L(jω)`` before the loop is closed),
:func:`ct_peak` the peak of ``|T|`` and :func:`peak_analysis` what the design gives for
PI-1's closed-loop peak and what would give the paper's 7.88 dB (evidence of claim C18).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    import control as ct

#: The PI-1 closed-loop peak printed in the paper (Fig. 11, section V-B), dB.
PAPER_PEAK_DB = 7.88


def speed_loop(
    J: float, B_m: float, k_e: float, w_ci: float, w_cw: float, w_z_factor: float
) -> ct.TransferFunction:
    """Open speed loop ``L(s)`` of the paper's cascade with an ideal current loop.

    Parameters
    ----------
    J : float
        Inertia (kg m²).
    B_m : float
        Viscous friction (N m s/rad).
    k_e : float
        Flux-linkage constant: torque ``1.5 k_e i_q`` (N m/A, eq. 6).
    w_ci : float
        Current-loop bandwidth (rad/s).
    w_cw : float
        Speed-loop crossover ω_cω (rad/s).
    w_z_factor : float
        The speed PI's zero as a multiple of ``B_m/J`` (6000 for PI-1, 300 for PI-2).

    Returns
    -------
    control.TransferFunction
        ``(K_p + K_i/s) · ω_ci/(s + ω_ci) · 1.5 k_e/(sJ + B_m)``.
    """
    import control as ct  # here, not at the top: importing it (and scipy.signal) costs ~1 s

    K_p = w_cw * J / (1.5 * k_e)
    K_i = K_p * w_z_factor * B_m / J
    pi = ct.tf([K_p, K_i], [1.0, 0.0])
    current = ct.tf([w_ci], [1.0, w_ci])
    mechanics = ct.tf([1.5 * k_e], [J, B_m])
    return pi * current * mechanics


def closed_loop(
    J: float, B_m: float, k_e: float, w_ci: float, w_cw: float, w_z_factor: float
) -> ct.TransferFunction:
    """``ω_m/ω_ref = L/(1 + L)`` of :func:`speed_loop` (no delay).

    Parameters
    ----------
    J, B_m, k_e, w_ci, w_cw, w_z_factor : float
        As for :func:`speed_loop`.

    Returns
    -------
    control.TransferFunction
        The unity-feedback closed loop.
    """
    import control as ct

    return ct.feedback(speed_loop(J, B_m, k_e, w_ci, w_cw, w_z_factor), 1)


def ct_closed_loop(
    f_hz: ArrayLike,
    J: float,
    B_m: float,
    k_e: float,
    w_ci: float,
    w_cw: float,
    w_z_factor: float,
    delay_s: float = 0.0,
) -> np.ndarray:
    """Frequency response of the closed speed loop, ``T(j2πf)``.

    Parameters
    ----------
    f_hz : float or sequence of float
        Frequencies (Hz).
    J, B_m, k_e, w_ci, w_cw, w_z_factor : float
        As for :func:`speed_loop`.
    delay_s : float
        Pure delay in the loop (s); 0 uses :func:`closed_loop`, otherwise
        ``L e^{−sτ}/(1 + L e^{−sτ})`` on the frequency response.

    Returns
    -------
    numpy.ndarray
        Complex ``T`` at ``f_hz`` (0-d for a scalar).
    """
    response = _response(J, B_m, k_e, w_ci, w_cw, w_z_factor, delay_s)
    return response(2j * np.pi * np.asarray(f_hz, dtype=float))


def _response(
    J: float, B_m: float, k_e: float, w_ci: float, w_cw: float, w_z_factor: float, delay_s: float
) -> Callable[[Any], np.ndarray]:
    """``s -> T(s)`` of :func:`ct_closed_loop`, the transfer functions built once."""
    if delay_s == 0.0:
        T = closed_loop(J, B_m, k_e, w_ci, w_cw, w_z_factor)
        return lambda s: np.asarray(T(s))
    L = speed_loop(J, B_m, k_e, w_ci, w_cw, w_z_factor)

    def delayed(s: Any) -> np.ndarray:
        loop = np.asarray(L(s)) * np.exp(-s * delay_s)
        return loop / (1.0 + loop)

    return delayed


def ct_peak(
    J: float,
    B_m: float,
    k_e: float,
    w_ci: float,
    w_cw: float,
    w_z_factor: float,
    delay_s: float = 0.0,
    f_range: tuple[float, float] = (0.05, 500.0),
) -> tuple[float, float]:
    """Peak gain of :func:`ct_closed_loop` and its frequency.

    The maximum on a 2000-point log grid, refined by a bounded scalar search between the
    grid neighbours.

    Parameters
    ----------
    J, B_m, k_e, w_ci, w_cw, w_z_factor : float
        As for :func:`speed_loop`.
    delay_s : float
        As for :func:`ct_closed_loop`.
    f_range : (float, float)
        The searched band (Hz).

    Returns
    -------
    (float, float)
        Peak gain (dB) and its frequency (Hz).
    """
    from scipy.optimize import minimize_scalar

    response = _response(J, B_m, k_e, w_ci, w_cw, w_z_factor, delay_s)

    def gain_db(f: Any) -> Any:
        return 20.0 * np.log10(np.abs(response(2j * np.pi * np.asarray(f, dtype=float))))

    grid = np.geomspace(*f_range, 2000)
    g = gain_db(grid)
    i = int(np.argmax(g))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    res = minimize_scalar(
        lambda f: -float(gain_db(f)), bounds=(lo, hi), method="bounded", options={"xatol": 1e-6}
    )
    if -res.fun >= g[i]:
        return float(-res.fun), float(res.x)
    return float(g[i]), float(grid[i])


def _solve_monotone(fn: Callable[[float], float], lo: float, hi: float, n: int = 60) -> float:
    """Smallest root of ``fn`` on [lo, hi] found by scanning ``n`` log/lin-spaced points
    and refining the first sign change with brentq; NaN if there is none."""
    from scipy.optimize import brentq

    xs = np.geomspace(lo, hi, n) if lo > 0 else np.linspace(lo, hi, n)
    vals = [fn(float(x)) for x in xs]
    for a, b, fa, fb in zip(xs[:-1], xs[1:], vals[:-1], vals[1:], strict=True):
        if fa == 0.0:
            return float(a)
        if fa < 0.0 < fb or fb < 0.0 < fa:
            return float(brentq(fn, a, b, xtol=1e-9 * max(1.0, abs(b))))
    return math.nan


def peak_analysis(
    J: float,
    B_m: float,
    k_e: float,
    w_ci: float = 628.0,
    w_cw: float = 62.8,
    w_z_factor: float = 6000.0,
    target_db: float = PAPER_PEAK_DB,
) -> dict[str, float]:
    """What the paper's PI-1 design gives for the closed-loop peak in continuous time, and
    what it would take to reach ``target_db``.

    Parameters
    ----------
    J, B_m, k_e : float
        As for :func:`speed_loop`.
    w_ci, w_cw, w_z_factor : float
        The design (default: PI-1 of Table II).
    target_db : float
        The peak to explain (default :data:`PAPER_PEAK_DB`).

    Returns
    -------
    dict
        ``ct_peak_db``, ``ct_peak_hz``: :func:`ct_peak` of the design as printed;
        ``zero_factor_for_target``: the ω_z/(B_m/J) that gives ``target_db`` (other settings
        unchanged) and ``zero_factor_peak_hz``, where that peak lies;
        ``delay_for_target_s``: the extra pure loop delay that gives it, and
        ``delay_peak_hz``; ``target_db``; and the design inputs. NaN where no value in the
        searched range (factor up to 50×, delay up to 50 ms) reaches the target.
    """
    peak_db, peak_hz = ct_peak(J, B_m, k_e, w_ci, w_cw, w_z_factor)

    def by_factor(x: float) -> float:
        return ct_peak(J, B_m, k_e, w_ci, w_cw, x)[0] - target_db

    def by_delay(d: float) -> float:
        return ct_peak(J, B_m, k_e, w_ci, w_cw, w_z_factor, delay_s=d)[0] - target_db

    factor = _solve_monotone(by_factor, w_z_factor, 50.0 * w_z_factor, 40)
    delay = _solve_monotone(by_delay, 0.0, 0.05, 51)
    f_factor = ct_peak(J, B_m, k_e, w_ci, w_cw, factor)[1] if math.isfinite(factor) else math.nan
    f_delay = (
        ct_peak(J, B_m, k_e, w_ci, w_cw, w_z_factor, delay_s=delay)[1]
        if math.isfinite(delay)
        else math.nan
    )
    return {
        "ct_peak_db": peak_db,
        "ct_peak_hz": peak_hz,
        "target_db": target_db,
        "zero_factor_for_target": factor,
        "zero_factor_peak_hz": f_factor,
        "delay_for_target_s": delay,
        "delay_peak_hz": f_delay,
        "J": J,
        "B_m": B_m,
        "k_e": k_e,
        "w_ci": w_ci,
        "w_cw": w_cw,
        "w_z_factor": w_z_factor,
    }
