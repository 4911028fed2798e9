"""The design constants of a built-in controller, read from its coefficient record.

The C step is generated from these numbers only, and they are the fields of the record the
Python step reads (:class:`~pmsmlab.control.pi.PICoefficients`,
:class:`~pmsmlab.control.mpc.MPCCoefficients`, with
:class:`~pmsmlab.control.mpc_qp_build.QPConstants` for the constrained MPC), taken from the
controller object the registry's factory built
(:func:`pmsmlab.control.registry.make_controller`). So the exported C and the Python
controller share one design: no gain is derived twice, and a field added to a record
reaches the templates by its name.

What each family's mapping holds (SI units; booleans as 0/1):

- ``pi`` (:class:`~pmsmlab.control.pi.CascadedPI`): every field of ``PICoefficients``
  (the three PIs' ``kpe_*, kit_*``, the limits ``i_q_max`` (A) and ``v_max`` (V), the
  ``mtpa`` and ``feedforward`` switches and the motor terms they use), plus the Newton
  tolerance ``mtpa_tol`` and iteration limit ``mtpa_max_iter`` of the MTPA solve the step
  calls (its defaults).
- ``mpc`` (:class:`~pmsmlab.control.mpc.MPC`, :class:`~pmsmlab.control.mpc_delay.
  DelayCompensatedMPC`): every field of ``MPCCoefficients`` (the motor, ``T_s``, the
  weights, ``N, M``, ``v_max``, ``preview``, ``mtpa`` with ``lambda_m`` and ``dL``), and
  ``delay`` (1 for the delay-compensated law). The gain is not a constant: the model
  depends on the measured speed and is rebuilt every sample, in C as in Python.
- ``mpc-qp`` (:class:`~pmsmlab.control.mpc_qp.ConstrainedMPC`): the ``mpc`` fields but
  ``v_max`` (the hexagon replaces the clip), the fields of ``QPConstants`` (``weights``,
  ``hex_b`` (V), ``poly``, ``poly_b`` (A)), the hexagon's normal angles ``hex_angles``
  (rad), ``n_delay`` and ``n_sides``.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pmsmlab.control.base import Controller
from pmsmlab.control.constraints import HEX_NORMAL_ANGLES
from pmsmlab.control.envelope_control import FW_CODES
from pmsmlab.control.mpc import MPC
from pmsmlab.control.mpc_delay import DelayCompensatedMPC
from pmsmlab.control.mpc_qp import ConstrainedMPC
from pmsmlab.control.mtpa import mtpa_solve
from pmsmlab.control.pi import CascadedPI
from pmsmlab.errors import ParameterError

#: The registry names that can be exported.
EXPORTABLE: tuple[str, ...] = (
    "pi-1",
    "pi-2",
    "mpc-1",
    "mpc-2",
    "mpc-1d",
    "mpc-2d",
    "mpc-1c",
    "mpc-2c",
)


@dataclass(frozen=True)
class ExportSpec:
    """What the generator needs of one controller.

    Parameters
    ----------
    family : str
        ``"pi"``, ``"mpc"`` or ``"mpc-qp"``: which template renders the step.
    name : str
        Display name (``"PI-1"``).
    constants : dict
        Constant name → number or array (module docstring).
    ref_offset : int
        The first speed-reference sample the step reads, relative to ``k``.
    n_ref : int
        How many reference samples it reads (``w_ref[k+ref_offset ...]``).
    n_state : int
        Length of the controller's state vector (``get_state``).
    n_pass : int
        Its last entries that the C keeps as set without using them (the field
        weakening's state, the law being off in an export).
    """

    family: str
    name: str
    constants: dict[str, Any] = field(default_factory=dict)
    ref_offset: int = 0
    n_ref: int = 1
    n_state: int = 0
    n_pass: int = 0


def record_constants(record: Any) -> dict[str, Any]:
    """The fields of a coefficient record as a mapping, booleans as 0/1 and numbers as
    Python floats and ints (arrays kept).

    Parameters
    ----------
    record : NamedTuple
        A coefficient record (``PICoefficients``, ``MPCCoefficients``, ``QPConstants``).
    """
    out: dict[str, Any] = {}
    for name, value in record._asdict().items():
        if isinstance(value, tuple):  # a nested record (the reference generator's model)
            continue
        if isinstance(value, bool | np.bool_):
            out[name] = int(value)
        elif isinstance(value, np.ndarray):
            out[name] = np.array(value, dtype=float)
        elif isinstance(value, int | np.integer):
            out[name] = int(value)
        else:
            out[name] = float(value)
    return out


def _mtpa_defaults() -> tuple[float, int]:
    """Newton tolerance and iteration limit of the MTPA solve the PI calls (its defaults)."""
    params = inspect.signature(getattr(mtpa_solve, "py_func", mtpa_solve)).parameters
    return float(params["tol"].default), int(params["max_iter"].default)


def pi_constants(ctrl: CascadedPI) -> ExportSpec:
    """The design constants of a cascaded PI (module docstring).

    Parameters
    ----------
    ctrl : CascadedPI
        Built by the registry (``pi-1``, ``pi-2``).
    """
    _check_clip(ctrl.coef, "pi")
    tol, max_iter = _mtpa_defaults()
    constants = record_constants(ctrl.coef) | {"mtpa_tol": tol, "mtpa_max_iter": max_iter}
    n_state = len(ctrl.get_state())
    return ExportSpec("pi", ctrl.name, constants, 0, 1, n_state, n_pass=n_state - 4)


def mpc_constants(ctrl: MPC) -> ExportSpec:
    """The design constants of the unconstrained MPC, with or without delay compensation.

    Parameters
    ----------
    ctrl : MPC
        ``mpc-1``, ``mpc-2`` (:class:`~pmsmlab.control.mpc.MPC`) or ``mpc-1d``, ``mpc-2d``
        (:class:`~pmsmlab.control.mpc_delay.DelayCompensatedMPC`).
    """
    _check_euler(ctrl)
    _check_clip(ctrl.coef, "mpc")
    delay = isinstance(ctrl, DelayCompensatedMPC)
    constants = record_constants(ctrl.coef) | {"delay": int(delay)}
    offset = (2 if delay else 1) if ctrl.use_preview else 0
    n_ref = ctrl.N if ctrl.use_preview else 1
    n_state = len(ctrl.get_state())
    n_pass = n_state - (8 if delay else 6)
    return ExportSpec("mpc", ctrl.name, constants, offset, n_ref, n_state, n_pass)


def qp_constants(ctrl: ConstrainedMPC) -> ExportSpec:
    """The design constants of the constrained MPC and the sizes of its QP.

    Parameters
    ----------
    ctrl : ConstrainedMPC
        ``mpc-1c`` or ``mpc-2c``.
    """
    _check_euler(ctrl)
    _check_fw_off(ctrl.coef, "mpc")
    constants = record_constants(ctrl.coef)
    del constants["v_max"]  # the hexagon replaces the clip (the record holds +inf)
    constants |= record_constants(ctrl.qp) | {
        "hex_angles": np.array(HEX_NORMAL_ANGLES, dtype=float),
        "n_delay": ctrl.n_delay,
        "n_sides": ctrl.n_sides,
    }
    offset = 1 + ctrl.n_delay if ctrl.use_preview else 0
    n_ref = ctrl.N if ctrl.use_preview else 1
    n_state = len(ctrl.get_state())
    n_pass = n_state - (2 * (ctrl.n_delay + 1) + 4)
    return ExportSpec("mpc-qp", ctrl.name, constants, offset, n_ref, n_state, n_pass)


def _check_fw_off(coef: Any, prefix: str) -> None:
    if coef.fw != FW_CODES["off"]:
        law = next(k for k, v in FW_CODES.items() if v == coef.fw)
        raise ParameterError(
            f"{prefix}.fw",
            f"export has no C template for field weakening yet, got {law!r} (give fw off)",
        )


def _check_clip(coef: Any, prefix: str) -> None:
    _check_fw_off(coef, prefix)
    if coef.round:
        raise ParameterError(
            f"{prefix}.v_max",
            "export has a C template for the per-axis clip |v_d|, |v_q| <= v_max only, not "
            "yet for the round limit |v| <= U_max with d-axis priority (give --v-max, e.g. "
            "the paper's 200 V)",
        )


def _check_euler(ctrl: MPC) -> None:
    if ctrl.coef.exact:
        raise ParameterError(
            "mpc.prediction",
            f"export supports the Euler prediction model only, got {ctrl.prediction!r}",
        )


def export_spec(ctrl: Controller) -> ExportSpec:
    """The :class:`ExportSpec` of a controller built by the registry.

    Parameters
    ----------
    ctrl : Controller
        A built-in controller of :data:`EXPORTABLE`.

    Raises
    ------
    ParameterError
        ``controller``: a controller class that has no C template (a subclass, a user
        controller, the open-loop source).
    """
    if type(ctrl) is CascadedPI:
        return pi_constants(ctrl)
    if type(ctrl) is ConstrainedMPC:
        return qp_constants(ctrl)
    if type(ctrl) is MPC or type(ctrl) is DelayCompensatedMPC:
        assert isinstance(ctrl, MPC)
        return mpc_constants(ctrl)
    raise ParameterError(
        "controller",
        f"{type(ctrl).__name__} {getattr(ctrl, 'name', '')!r} has no C template "
        f"(exportable: {', '.join(EXPORTABLE)})",
    )
