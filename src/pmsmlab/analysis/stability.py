"""Closed-loop stability against speed: the spectral radius of the linearized loop.

For a controller with a linear model (:meth:`~pmsmlab.control.base.Controller.linearize`)
the loop is linearized at the steady state of each speed (exact sampled-data plant model,
:func:`pmsmlab.analysis.linear.linear_closed_loop`) and the largest pole modulus is taken;
below 1 the loop is locally stable there. :func:`stability_limit` finds by bisection the
speed at which it crosses 1.

Run as a module to print the table of the delay-compensated MPC with both predictions
(docs/results.md, "Delay compensation with the exact model")::

    python -m pmsmlab.analysis.stability
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence

import numpy as np

from pmsmlab.analysis.linear import linear_closed_loop
from pmsmlab.control.registry import make_controller
from pmsmlab.params import InverterParams, MotorParams


def spectral_radius(
    name: str,
    w_m: float,
    motor: MotorParams | None = None,
    inverter: InverterParams | None = None,
    T_L: float = 0.0,
    **options,
) -> float:
    """Largest closed-loop pole modulus of controller ``name`` at speed ``w_m``.

    Parameters
    ----------
    name : str
        Registry name (``"mpc-1d"``, ...).
    w_m : float
        Operating speed (rad/s).
    motor, inverter : optional
        Parameters (the paper's defaults).
    T_L : float
        Load torque (N m).
    **options
        Controller options (``prediction="exact"`` ...).

    Returns
    -------
    float
        ``max |z|`` of the linear closed loop.
    """
    motor = motor or MotorParams()
    inverter = inverter or InverterParams()
    ctrl = make_controller(name, motor, inverter, **options)
    loop = linear_closed_loop(ctrl, motor, inverter, w_m, T_L)
    return float(np.max(np.abs(loop.poles())))


def radius_table(
    name: str,
    speeds: Sequence[float],
    predictions: Sequence[str] = ("euler", "exact"),
    inverter: InverterParams | None = None,
    T_L: float = 0.0,
) -> dict[str, list[float]]:
    """:func:`spectral_radius` of ``name`` at each speed, for each prediction model.

    Parameters
    ----------
    name : str
        Registry name of an MPC preset.
    speeds : sequence of float
        Speeds (rad/s).
    predictions : sequence of str
        Prediction models.
    inverter : InverterParams, optional
        Default: one period of computation delay.
    T_L : float
        Load (N m).

    Returns
    -------
    dict
        ``{prediction: [radius per speed]}``.
    """
    inverter = inverter or InverterParams(delay=True)
    return {
        p: [spectral_radius(name, w, None, inverter, T_L, prediction=p) for w in speeds]
        for p in predictions
    }


def stability_limit(
    name: str,
    lo: float,
    hi: float,
    tol: float = 0.01,
    inverter: InverterParams | None = None,
    T_L: float = 0.0,
    **options,
) -> float:
    """Speed (rad/s) in ``[lo, hi]`` where the spectral radius crosses 1, by bisection.

    Parameters
    ----------
    name : str
        Registry name.
    lo, hi : float
        Speeds (rad/s) with the loop stable at ``lo`` and unstable at ``hi``.
    tol : float
        Width of the final bracket (rad/s).
    inverter : InverterParams, optional
        Default: one period of computation delay.
    T_L : float
        Load (N m).
    **options
        Controller options.

    Returns
    -------
    float
        The middle of the final bracket; NaN if ``[lo, hi]`` does not bracket a crossing.
    """
    inverter = inverter or InverterParams(delay=True)

    def rho(w: float) -> float:
        return spectral_radius(name, w, None, inverter, T_L, **options)

    if not (rho(lo) < 1.0 <= rho(hi)):
        return math.nan
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if rho(mid) < 1.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def main(argv: Sequence[str] | None = None) -> None:
    """Print the spectral radius of MPC-1d against speed with both predictions and the
    Euler prediction's stability limit.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments (``--controller``, ``--speeds``).
    """
    ap = argparse.ArgumentParser(
        description="Spectral radius of a controller's linear closed loop against speed."
    )
    ap.add_argument("--controller", default="mpc-1d")
    ap.add_argument("--speeds", default="5,10,15,20,21,22,25,30,40,50,60")
    args = ap.parse_args(argv)
    speeds = [float(v) for v in args.speeds.split(",")]
    table = radius_table(args.controller, speeds)
    print(f"{args.controller}, one period of delay, no load: max |z| of the linear loop")
    print("w_m rad/s  " + "  ".join(f"{w:6g}" for w in speeds))
    for p, radii in table.items():
        print(f"{p:<9}  " + "  ".join(f"{r:6.3f}" for r in radii))
    lim = stability_limit(args.controller, 5.0, 60.0, prediction="euler")
    print(f"euler prediction: stable below {lim:.2f} rad/s (bisection to 0.01 rad/s)")
    lim = stability_limit(args.controller, 5.0, 60.0, prediction="exact")
    print(
        "exact prediction: "
        + ("no crossing in 5-60 rad/s" if math.isnan(lim) else f"stable below {lim:.2f} rad/s")
    )


if __name__ == "__main__":
    main()
