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
  ``mtpa`` and ``feedforward`` switches and the motor terms they use, the round limit
  ``round`` with ``U_max`` (V), the field-weakening law ``fw`` with its bandwidth ``w_fw``
  (rad/s)).
- ``mpc`` (:class:`~pmsmlab.control.mpc.MPC`, :class:`~pmsmlab.control.mpc_delay.
  DelayCompensatedMPC`): every field of ``MPCCoefficients`` (the motor, ``T_s``, the
  weights, ``N, M``, ``v_max``, ``preview``, ``mtpa`` with ``lambda_m`` and ``dL``,
  ``exact``, ``round``, ``fw``, ``w_fw``), and ``delay`` (1 for the delay-compensated law).
  The gain is not a constant: the model depends on the measured speed and is rebuilt every
  sample, in C as in Python.
- ``mpc-qp`` (:class:`~pmsmlab.control.mpc_qp.ConstrainedMPC`): the ``mpc`` fields but
  ``v_max`` (the hexagon replaces the clip), the fields of ``QPConstants`` (``weights``,
  ``hex_b`` (V), ``poly``, ``poly_b`` (A)), the hexagon's normal angles ``hex_angles``
  (rad), ``n_delay``, ``n_sides`` and the ``free`` law's weight fraction ``free_weight``.

Every family also holds the reference generator's model, the record's nested
``DriveModel`` as ``drive_R, drive_L_d, drive_L_q, drive_psi_f, drive_n_p, drive_I_max,
drive_U_max`` (its ``U_max`` the voltage the field weakening regulates to), the Newton
tolerance ``mtpa_tol`` and iteration limit ``mtpa_max_iter`` of the MTPA solve (its
defaults), the tolerance ``inside`` of a point on a limit
(:data:`pmsmlab.control.operating_limits.INSIDE`) and the fraction ``torque_cut_tol`` by
which a reference's torque is below the demand when a limit cut it
(:data:`pmsmlab.control.envelope_control.TORQUE_CUT_TOL`).
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pmsmlab.control.base import Controller
from pmsmlab.control.constraints import HEX_NORMAL_ANGLES
from pmsmlab.control.envelope_control import FW_CODES, TORQUE_CUT_TOL
from pmsmlab.control.mpc import MPC
from pmsmlab.control.mpc_delay import DelayCompensatedMPC
from pmsmlab.control.mpc_envelope import FREE_WEIGHT
from pmsmlab.control.mpc_qp import ConstrainedMPC
from pmsmlab.control.mtpa import mtpa_solve
from pmsmlab.control.operating_limits import INSIDE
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
    """

    family: str
    name: str
    constants: dict[str, Any] = field(default_factory=dict)
    ref_offset: int = 0
    n_ref: int = 1
    n_state: int = 0

    @property
    def fw_law(self) -> str:
        """The field-weakening law's setting name (``"off"``, ``"voltage"``, ...)."""
        code = self.constants["fw"]
        return next(k for k, v in FW_CODES.items() if v == code)


def record_constants(record: Any) -> dict[str, Any]:
    """The fields of a coefficient record as a mapping, booleans as 0/1 and numbers as
    Python floats and ints (arrays kept); a nested record's fields (the reference
    generator's ``DriveModel``) as ``<field>_<its field>``.

    Parameters
    ----------
    record : NamedTuple
        A coefficient record (``PICoefficients``, ``MPCCoefficients``, ``QPConstants``).
    """
    out: dict[str, Any] = {}
    for name, value in record._asdict().items():
        if isinstance(value, tuple):  # a nested record (the reference generator's model)
            out |= {f"{name}_{k}": v for k, v in record_constants(value).items()}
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


def _shared(record: Any) -> dict[str, Any]:
    """``record``'s fields (:func:`record_constants`) with the constants every family's
    reference generator reads: the MTPA solve's Newton tolerance and iteration limit (its
    defaults) and :data:`~pmsmlab.control.operating_limits.INSIDE`."""
    params = inspect.signature(getattr(mtpa_solve, "py_func", mtpa_solve)).parameters
    return record_constants(record) | {
        "mtpa_tol": float(params["tol"].default),
        "mtpa_max_iter": int(params["max_iter"].default),
        "inside": float(INSIDE),
        "torque_cut_tol": float(TORQUE_CUT_TOL),
    }


def pi_constants(ctrl: CascadedPI) -> ExportSpec:
    """The design constants of a cascaded PI (module docstring).

    Parameters
    ----------
    ctrl : CascadedPI
        Built by the registry (``pi-1``, ``pi-2``).
    """
    return ExportSpec("pi", ctrl.name, _shared(ctrl.coef), 0, 1, len(ctrl.get_state()))


def mpc_constants(ctrl: MPC) -> ExportSpec:
    """The design constants of the unconstrained MPC, with or without delay compensation.

    Parameters
    ----------
    ctrl : MPC
        ``mpc-1``, ``mpc-2`` (:class:`~pmsmlab.control.mpc.MPC`) or ``mpc-1d``, ``mpc-2d``
        (:class:`~pmsmlab.control.mpc_delay.DelayCompensatedMPC`).
    """
    delay = isinstance(ctrl, DelayCompensatedMPC)
    constants = _shared(ctrl.coef) | {"delay": int(delay)}
    offset = (2 if delay else 1) if ctrl.use_preview else 0
    n_ref = ctrl.N if ctrl.use_preview else 1
    return ExportSpec("mpc", ctrl.name, constants, offset, n_ref, len(ctrl.get_state()))


def qp_constants(ctrl: ConstrainedMPC) -> ExportSpec:
    """The design constants of the constrained MPC and the sizes of its QP.

    Parameters
    ----------
    ctrl : ConstrainedMPC
        ``mpc-1c`` or ``mpc-2c``.
    """
    constants = _shared(ctrl.coef)
    del constants["v_max"]  # the hexagon replaces the clip (the record holds +inf)
    constants |= record_constants(ctrl.qp) | {
        "hex_angles": np.array(HEX_NORMAL_ANGLES, dtype=float),
        "n_delay": ctrl.n_delay,
        "n_sides": ctrl.n_sides,
        "free_weight": float(FREE_WEIGHT),
    }
    offset = 1 + ctrl.n_delay if ctrl.use_preview else 0
    n_ref = ctrl.N if ctrl.use_preview else 1
    return ExportSpec("mpc-qp", ctrl.name, constants, offset, n_ref, len(ctrl.get_state()))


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
