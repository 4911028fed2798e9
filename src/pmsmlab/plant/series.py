"""Elementary functions of small arguments by short Taylor series, for the exact
integrator (:mod:`pmsmlab.plant.exact`): ``e^{jx}``, ``e^{−x}`` and their pairs, each with
its error bound in its docstring and the library function beyond its range. Inlined into
the compiled callers, with their fast-math flags (:data:`FASTMATH`).
"""

from __future__ import annotations

import math

import numba as nb

#: Fast-math flags of the exact integrator's functions: fused multiply-adds only
#: (``contract``: each ``a*b + c`` rounded once, as accurate or more; no reassociation).
#: With ``error_model="numpy"`` (no zero-division checks: a division by zero gives inf/nan,
#: which the kernel's finiteness check reports). The RK4 code keeps numba's defaults, so
#: its bits do not move.
FASTMATH = {"contract"}


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def rc(x: float, z: complex) -> complex:
    """``x z`` for a real ``x``: two multiplications (numba promotes ``x`` to a complex
    number and multiplies in full, four multiplications and two additions, the same bits
    for finite operands).

    Parameters
    ----------
    x : float
        The real factor.
    z : complex
        The complex factor.
    """
    return complex(x * z.real, x * z.imag)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def unit(x: float) -> complex:
    """``e^{jx}``.

    Parameters
    ----------
    x : float
        Angle (rad).
    """
    return complex(math.cos(x), math.sin(x))


#: Taylor coefficients ``1/k!`` (multiplications: a division by a constant is not folded
#: and costs ~15 cycles of latency each).
F2, F3, F4, F5, F6 = (1.0 / math.factorial(k) for k in range(2, 7))
F7, F8, F9, F10, F11, F12 = (1.0 / math.factorial(k) for k in range(7, 13))


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def unit_near(x: float) -> complex:
    """``e^{jx}`` for ``|x| ≤ 0.25`` rad by the Taylor series to ``x^10`` (error below
    ``|x|^11/11! < 3e-15 |x|``); larger angles by the library.

    Parameters
    ----------
    x : float
        Angle (rad).
    """
    if abs(x) > 0.25:
        return unit(x)
    x2 = x * x
    sn = x * (1.0 - x2 * (F3 - x2 * (F5 - x2 * (F7 - x2 * F9))))
    cs = 1.0 - x2 * (F2 - x2 * (F4 - x2 * (F6 - x2 * (F8 - x2 * F10))))
    return complex(cs, sn)


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def exp_near(x: float) -> float:
    """``e^{−x}`` for ``0 ≤ x ≤ 0.25`` by the Taylor series to ``x^12`` (error below
    ``x^13/13! < 3e-18``); other arguments by the library.

    Parameters
    ----------
    x : float
        Exponent (1).
    """
    if x > 0.25 or x < 0.0:
        return math.exp(-x)
    y = x * x
    even = 1.0 + y * (F2 + y * (F4 + y * (F6 + y * (F8 + y * (F10 + y * F12)))))
    odd = x * (1.0 + y * (F3 + y * (F5 + y * (F7 + y * (F9 + y * F11)))))
    return even - odd


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def exp_pair(x: float) -> tuple[float, float]:
    """``(e^{−x}, e^{x})`` for ``0 ≤ x ≤ 0.25`` from one pair of even/odd Taylor series to
    ``x^12`` (error below ``x^13/13! < 3e-18`` of each); other arguments by the library.

    Parameters
    ----------
    x : float
        Exponent (1).
    """
    if x > 0.25 or x < 0.0:
        return math.exp(-x), math.exp(x)
    y = x * x
    even = 1.0 + y * (F2 + y * (F4 + y * (F6 + y * (F8 + y * (F10 + y * F12)))))
    odd = x * (1.0 + y * (F3 + y * (F5 + y * (F7 + y * (F9 + y * F11)))))
    return even - odd, even + odd


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def unit_small(x: float) -> complex:
    """``e^{jx}`` for a small angle ``x`` (rad): Taylor to ``x^5``, error < ``x^6/720``
    (< 2e-15 at 1e-2 rad); larger angles by the library.

    Parameters
    ----------
    x : float
        Angle (rad).
    """
    if abs(x) > 1e-2:
        return unit(x)
    x2 = x * x
    return complex(1.0 - x2 * (F2 - x2 * F4), x * (1.0 - x2 * (F3 - x2 * F5)))


@nb.njit(cache=True, inline="always", error_model="numpy", fastmath=FASTMATH)
def unit_small_m1(x: float) -> complex:
    """``e^{jx} − 1`` for a small angle ``x`` (rad), Taylor to ``x^3`` (error below
    ``x^4/24``: 4e-14 at 1e-3 rad, the size :data:`pmsmlab.plant.exact.P_STEP` aims at).

    Parameters
    ----------
    x : float
        Angle (rad).
    """
    x2 = x * x
    return complex(-0.5 * x2, x * (1.0 - F3 * x2))
