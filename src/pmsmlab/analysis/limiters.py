"""How much of a run the limiters (voltage, i_q*, overmodulation) were active.

A design that cannot work often still runs to the end: the limiter then does the control.
:func:`limiter_usage` measures it, :func:`limiter_summary` says it in one line, and a
limiter active in more than :data:`MOSTLY` of the periods is worth a warning.
"""

from __future__ import annotations

import numpy as np

from pmsmlab.analysis.metrics import FLAG_NAMES
from pmsmlab.control.base import Controller

#: Fraction of the periods above which a limiter counts as active "in most of the run".
MOSTLY = 0.5


def limiter_usage(flags: np.ndarray) -> dict[str, float]:
    """Fraction of the periods each limiter was active.

    Parameters
    ----------
    flags : numpy.ndarray
        The per-period ``LIMIT_*`` bits of a run (``SimulationResult.flags``).

    Returns
    -------
    dict
        Limiter name to the fraction (0..1) of the periods it was active; only the limiters
        that acted at all.
    """
    flags = np.asarray(flags, dtype=np.int64)
    if flags.size == 0:
        return {}
    out = {}
    for bit, name in FLAG_NAMES:
        frac = float(np.count_nonzero(flags & bit)) / flags.size
        if frac > 0.0:
            out[name] = frac
    return out


def limiter_summary(name: str, flags: np.ndarray) -> tuple[str, bool]:
    """One line on the limiters of a run, and whether one was active in most of it.

    Parameters
    ----------
    name : str
        The controller, named in the line.
    flags : numpy.ndarray
        The per-period ``LIMIT_*`` bits.

    Returns
    -------
    line : str
        ``"PI-1: limiters: voltage 0.4 % of 500 periods"``, or ``"...: no limiter active"``.
    mostly : bool
        True if a limiter was active in more than :data:`MOSTLY` of the periods.
    """
    usage = limiter_usage(flags)
    n = int(np.size(flags))
    if not usage:
        return f"{name}: no limiter active in {n} periods", False
    parts = ", ".join(f"{k} {100 * v:.3g} %" for k, v in usage.items())
    mostly = max(usage.values()) > MOSTLY
    line = f"{name}: limiters active: {parts} of {n} periods"
    if mostly:
        line += (
            "; the limiter, not the design, controls most of the run (check the "
            "bandwidths and limits)"
        )
    return line, mostly


def unstable_design(controller, motor, inverter, w_m: float, T_L: float) -> str | None:
    """Why the linear closed loop of ``controller`` is unstable at an operating point, or None.

    A design that cannot work is often only seen at the end of a run (limiters active,
    growing oscillation); the linear model says it before the run.

    Parameters
    ----------
    controller : Controller
        A controller with a linear model (others: None).
    motor, inverter : MotorParams, InverterParams
        The plant.
    w_m, T_L : float
        The operating point: speed (rad/s) and load torque (N m).

    Returns
    -------
    str or None
        ``"... pole |z| = 1.2 ..."`` if a closed-loop pole lies on or outside the unit circle.
    """
    if type(controller).linearize is Controller.linearize:
        return None
    # here, not at the top: the linear models bring scipy, which a run of a controller
    # without one (the open loop) does not need
    from pmsmlab.analysis.linear import linear_closed_loop

    try:
        cl = linear_closed_loop(controller, motor, inverter, w_m, T_L)
        z_max = float(np.max(np.abs(cl.poles())))
    except (ValueError, ArithmeticError, np.linalg.LinAlgError):
        return None
    if z_max < 1.0:
        return None
    return (
        f"{controller.name}: its linear closed loop is unstable at w_m = {w_m:g} rad/s, "
        f"T_L = {T_L:g} N m (pole |z| = {z_max:.4g}); expect the limiters to act or the "
        "run to diverge"
    )
