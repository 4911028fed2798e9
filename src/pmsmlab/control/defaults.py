"""The defaults of the built-in controllers on a motor: the paper's settings on the paper's
motor, the drive defaults on every other (docs/model.md, "The paper's settings and the drive
defaults").

The settings dataclasses (:mod:`pmsmlab.control.settings`) default to the paper's values;
:func:`defaults_for` gives what a controller takes on a motor, which the registry and the
controllers' constructors apply.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from pmsmlab.control.settings import ConstrainedMPCSettings, MPCSettings, PISettings

#: The defaults on every motor but the paper's (the fields' own defaults are the paper's
#: settings: ±200 V per axis, a 20 A clip of i_q* that does not bind in its experiments, the
#: constrained MPC's 20 A, no field weakening (its operating point, 10 rad/s, needs 56 V of
#: back-EMF), plain current PIs, the speed zero of its rule and the MPC's Euler prediction).
#: Elsewhere: the inverter's round limit ``k_u V_dc/√3`` with d-axis priority (the
#: constrained MPC: its hexagon tightened to that inscribed circle), the motor's ``I_max``,
#: voltage-feedback field weakening with the decoupling feed-forward (without it the coupled
#: current loops above ``ω_r = ω_ci`` make the field-weakening loop unstable),
#: the exact prediction (the Euler model's error grows with ``ω_r T_s``: 0.24 rad at the
#: paper's point, 0.94 at 2 p.u. of the 2.2 kW motor at 1 kHz), and the PI presets' speed zero
#: at the ratio ``ω_z/ω_cω`` their rule gives on the paper's motor (:func:`zero_ratio`).
DRIVE_DEFAULTS: dict[type, dict[str, Any]] = {
    PISettings: {"v_max": None, "i_q_max": None, "fw": "voltage", "feedforward": True},
    MPCSettings: {"v_max": None, "fw": "voltage", "prediction": "exact"},
    ConstrainedMPCSettings: {
        "i_max": None,
        "fw": "voltage",
        "prediction": "exact",
        "margin": None,
    },
}

#: The motor quantities that make a motor the paper's (either form).
PAPER_MOTOR_FIELDS = ("R", "L_d", "L_q", "J", "B_m", "n_p", "k_e", "I_max")


def is_paper_motor(motor: Any) -> bool:
    """Whether ``motor`` is the paper's Table I in either form: its resistance, inductances,
    inertia, friction, pole pairs, constant and current limit equal ``MotorParams()``'s.

    Parameters
    ----------
    motor : Motor or None
        Either motor form; None stands for the paper's.
    """
    from pmsmlab.params.motor import MotorParams

    if motor is None:
        return True
    paper = MotorParams()
    return all(getattr(motor, f) == getattr(paper, f) for f in PAPER_MOTOR_FIELDS)


def zero_ratio(factor: float) -> float:
    """``ω_z/ω_cω`` of the paper's rule ``ω_z = factor B_m/J`` on the paper's motor at the
    default speed bandwidth (PI-1: 0.598, PI-2: 0.0299).

    Parameters
    ----------
    factor : float
        The rule's factor (6000 for PI-1, 300 for PI-2).
    """
    from pmsmlab.params.motor import MotorParams

    paper = MotorParams()
    return factor * paper.B_m / paper.J / PISettings.w_cw


def defaults_for(settings: Any, motor: Any, given: Any = ()) -> Any:
    """The default settings of a controller on ``motor``: ``settings`` itself on the paper's
    motor (:func:`is_paper_motor`), else ``settings`` with :data:`DRIVE_DEFAULTS` but for the
    options in ``given``. A PI's ``w_z_ratio`` then keeps the ratio of its ``w_z_factor``
    (:func:`zero_ratio`) unless a ``w_z_factor`` is given (the rule asked for). On the paper's
    motor a field-weakening law asked for takes the round limits (``v_max``, ``i_q_max``
    None) unless they are given.

    Parameters
    ----------
    settings : Settings
        The defaults of the controller (one of :data:`BUILTIN_SETTINGS` or a class's).
    motor : Motor or None
        The controller's design motor.
    given : collection of str
        The options the caller gives (they override the defaults anyway).
    """
    drive = DRIVE_DEFAULTS.get(type(settings))
    if drive is None:
        return settings
    given_fw = given.get("fw", "off") if isinstance(given, dict) else "off"
    if is_paper_motor(motor):
        if given_fw == "off":
            return settings
        changes: dict[str, Any] = {k: None for k in ("v_max", "i_q_max") if hasattr(settings, k)}
    else:
        changes = dict(drive)
        if isinstance(settings, PISettings) and "w_z_factor" not in given:
            changes["w_z_ratio"] = zero_ratio(settings.w_z_factor)
    return dataclasses.replace(settings, **{k: v for k, v in changes.items() if k not in given})


def paper_options(name: str) -> dict[str, Any]:
    """The options that give controller ``name`` the paper's settings on any motor: the
    fields of :data:`DRIVE_DEFAULTS` at the preset's own (the paper's) values, and a PI's
    ``w_z_factor`` (the paper's rule).

    Parameters
    ----------
    name : str
        A built-in controller (``"pi-1"``, ``"mpc-1c"``, ...).
    """
    from pmsmlab.control.settings import BUILTIN_SETTINGS

    preset = BUILTIN_SETTINGS[name]
    keys = list(DRIVE_DEFAULTS.get(type(preset), {}))
    if isinstance(preset, PISettings):
        keys.append("w_z_factor")
    return {k: getattr(preset, k) for k in keys}
