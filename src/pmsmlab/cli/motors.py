"""The shipped motors on the command line: ``--motor NAME|FILE`` and ``pmsmlab motors``."""

from __future__ import annotations

import argparse
import math


def motor_from_args(ref: str | None, inverter=None):
    """The motor of a ``--motor`` value (the paper's Table I when None), its ratings checked
    against its envelope on ``inverter`` (:func:`pmsmlab.analysis.envelope.check_ratings`).

    Parameters
    ----------
    ref : str or None
        A shipped name or a TOML file.
    inverter : InverterParams, optional
        The inverter the ratings must be reachable on (default :class:`InverterParams`).
    """
    from pmsmlab.params import MotorParams

    if ref is None:
        return MotorParams()
    # the envelope (numba) only for a motor to check: the paper's needs none
    from pmsmlab.analysis.envelope import check_ratings
    from pmsmlab.params.library import load_motor

    motor = load_motor(ref)
    check_ratings(motor, inverter)
    return motor


def _speed(w: float) -> str:
    return "inf" if not math.isfinite(w) else f"{w:.0f}"


def cmd_motors(args: argparse.Namespace) -> int:
    """Print the shipped motors: name, kind, current limit, ratings, the envelope's
    ``T_MTPA(I_max)``, corner and maximum speed on the default inverter, and the source. A
    motor whose ``R I_max`` already exceeds ``U_max`` has no corner speed (the MTPA point
    at ``I_max`` is outside the voltage limit at standstill): shown ``none*`` with a note
    giving the envelope's torque at standstill.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options (none used).
    """
    from pmsmlab.analysis.envelope import torque_envelope
    from pmsmlab.params import InverterParams
    from pmsmlab.params.library import about, load_motor, motor_library

    inv = InverterParams()
    print(
        f"{'name':<20} {'kind':<8} {'I_max/A':>8} {'T_rated/Nm':>10} {'w_rated':>8} "
        f"{'T_MTPA/Nm':>9} {'w_corner':>8} {'w_max':>6}  source "
        f"(speeds in rad/s at V_dc = {inv.V_dc:g} V, k_u = {inv.k_u:g})"
    )
    notes = []
    for name, path in motor_library().items():
        motor = load_motor(path)
        env = torque_envelope(motor, inv, [0.0])
        T = "-" if motor.T_rated is None else f"{motor.T_rated:g}"
        w = "-" if motor.w_rated is None else f"{motor.w_rated:.0f}"
        corner = _speed(env.corner_speed_rad_s)
        if motor.R * motor.I_max >= env.U_max:  # the MTPA point at I_max is never reachable
            corner = "none*"
            notes.append(
                f"* {name}: R I_max = {motor.R * motor.I_max:.4g} V >= U_max = "
                f"{env.U_max:.4g} V: the voltage limit binds from standstill, no corner "
                f"speed; the envelope at standstill is {env.torque_max_nm[0]:.4g} N m"
            )
        print(
            f"{name:<20} {motor.kind:<8} {motor.I_max:>8.4g} {T:>10} {w:>8} "
            f"{env.torque_mtpa_nm:>9.4g} {corner:>8} "
            f"{_speed(env.max_speed_rad_s):>6}  {about(path).get('source', '')}"
        )
    for line in notes:
        print(line)
    return 0
