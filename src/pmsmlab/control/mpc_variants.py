"""The unconstrained MPC's compiled step with only the branches its coefficients take.

:func:`pmsmlab.control.mpc.horizon_step` (and the delay-compensated
:func:`pmsmlab.control.mpc_delay.delayed_horizon_step`) reach the exact prediction model,
the Euler model's general horizon, the field-weakening laws and the round voltage limit
through branches on the coefficient record; compiled as they are, every branch is compiled.
:func:`step_for` rebuilds the step and the functions it inlines
(:func:`pmsmlab.control.mpc_increment.first_increment`,
:func:`pmsmlab.control.mpc_envelope.fw_references`,
:func:`pmsmlab.control.mpc_envelope.limit_command`) with the flags of the branches the record
never takes false (:mod:`pmsmlab.variants`): the same operations on the branches kept.
"""

from __future__ import annotations

import functools
import sys
from typing import Any

from pmsmlab.control import mpc_envelope, mpc_increment
from pmsmlab.control.envelope_control import FW_OFF
from pmsmlab.variants import rebuild


def step_for(module: str, name: str, coef: Any) -> Any:
    """The step ``name`` of ``module`` compiled for coefficient records like ``coef``.

    Parameters
    ----------
    module : str
        The step's module (``"pmsmlab.control.mpc"``, ``"pmsmlab.control.mpc_delay"``).
    name : str
        The step (``"horizon_step"``, ``"delayed_horizon_step"``).
    coef : MPCCoefficients
        The record (its ``exact``, ``M``, ``N``, ``fw`` and ``round`` are read).
    """
    if coef.exact:
        increment = "exact"
    elif coef.M == 2 and coef.N >= 2:
        increment = "m2"
    else:
        increment = "general"
    return _step(module, name, increment, bool(coef.fw != FW_OFF), bool(coef.round))


@functools.cache
def _step(module: str, name: str, increment: str, fw: bool, round_limit: bool) -> Any:
    flags = {
        "MAY_EXACT": increment == "exact",
        "MAY_M2": increment == "m2",
        "MAY_GENERAL": increment == "general",
    }
    first = rebuild(mpc_increment, ("first_increment",), flags, increment)
    limits = f"{'fw' if fw else 'nofw'}_{'round' if round_limit else 'axes'}"
    envelope = rebuild(
        mpc_envelope,
        ("fw_references", "limit_command"),
        {"MAY_FW": fw, "MAY_ROUND": round_limit},
        limits,
    )
    callees = first | envelope
    return rebuild(sys.modules[module], (name,), {}, f"{increment}_{limits}", callees)[name]
