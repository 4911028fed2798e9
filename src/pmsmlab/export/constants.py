"""The design constants of a built-in controller, as one named mapping per family.

The C step is generated from these numbers only; they are read from the controller object
that the registry's factory built (:func:`pmsmlab.control.registry.make_controller`), so the
exported C and the Python controller share one design: no gain is derived twice. One small
adapter per controller family turns the object into the mapping (:func:`pi_constants`,
:func:`mpc_constants`, :func:`qp_constants`); when a controller family gets a named
coefficient record, its adapter reads that record instead.

What each family's mapping holds (SI units):

- ``pi`` (:class:`~pmsmlab.control.pi.CascadedPI`): the discrete coefficients of the three
  PIs in the state-space form ``u = kpe e + x + ff``, ``x += kit e`` (``kpe_w, kit_w``,
  ``kpe_d, kit_d``, ``kpe_q, kit_q``), the limits ``i_q_max`` (A), ``v_max`` (V), the
  feed-forward constants ``npLd, npLq`` (H), ``k_e`` (V s/rad), and with saliency the MTPA
  map's ``ke15 = 1.5 k_e``, ``lambda_m`` (V s), ``dL = L_q − L_d`` (H), ``c_T = 1.5 n_p`` and
  its Newton tolerance and iteration limit.
- ``mpc`` (:class:`~pmsmlab.control.mpc.MPC`, :class:`~pmsmlab.control.mpc_delay.
  DelayCompensatedMPC`): the parameter vector of the prediction model and weights
  (:data:`~pmsmlab.control.mpc_model.PARAMS_ORDER`), ``n_p``, the horizons ``N, M``,
  ``v_max`` (V) and, with saliency, ``lambda_m`` and ``dL``. The gain is not a constant:
  the model depends on the measured speed and is rebuilt every sample, in C as in Python.
- ``mpc-qp`` (:class:`~pmsmlab.control.mpc_qp.ConstrainedMPC`): the ``mpc`` constants plus
  the QP's weights ``[λ_id, λ_ω, γ_vd, γ_vq, ρ_q, ρ_l]``, the hexagon's edge distance
  ``hex_b`` (V) and normal angles (rad), the current polygon's rows and bound ``poly_b``
  (A), and the computation delay ``n_delay``.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pmsmlab.control.base import Controller
from pmsmlab.control.constraints import HEX_NORMAL_ANGLES
from pmsmlab.control.mpc import MPC
from pmsmlab.control.mpc_delay import DelayCompensatedMPC
from pmsmlab.control.mpc_model import PARAMS_ORDER, pack_params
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
    """

    family: str
    name: str
    constants: dict[str, Any] = field(default_factory=dict)
    ref_offset: int = 0
    n_ref: int = 1
    n_state: int = 0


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
    tol, max_iter = _mtpa_defaults()
    c = ctrl.__dict__  # the discrete coefficients the constructor computed
    constants: dict[str, Any] = {
        "kpe_w": c["_kpe_w"],
        "kit_w": c["_kit_w"],
        "kpe_d": c["_kpe_i"],
        "kit_d": c["_kit_i"],
        "kpe_q": c["_kpe_q"],
        "kit_q": c["_kit_q"],
        "i_q_max": ctrl.i_q_max,
        "v_max": ctrl.v_max,
        "feedforward": int(ctrl.feedforward),
        "npLd": c["_npLd"],
        "npLq": c["_npLq"],
        "k_e": c["_ke"],
        "mtpa": int(ctrl.mtpa),
        "ke15": c["_ke15"],
        "lambda_m": c["_lam_m"],
        "dL": c["_dL"],
        "c_T": c["_c_T"],
        "mtpa_tol": tol,
        "mtpa_max_iter": max_iter,
    }
    # Field weakening: when the PI gains a field-weakening reference, its constants join
    # this mapping and the template's i_d* block (marked there) reads them.
    return ExportSpec("pi", ctrl.name, constants, ref_offset=0, n_ref=1, n_state=4)


def mpc_constants(ctrl: MPC) -> ExportSpec:
    """The design constants of the unconstrained MPC, with or without delay compensation.

    Parameters
    ----------
    ctrl : MPC
        ``mpc-1``, ``mpc-2`` (:class:`~pmsmlab.control.mpc.MPC`) or ``mpc-1d``, ``mpc-2d``
        (:class:`~pmsmlab.control.mpc_delay.DelayCompensatedMPC`).
    """
    _check_euler(ctrl)
    delay = isinstance(ctrl, DelayCompensatedMPC)
    constants = _model_constants(ctrl) | {"v_max": ctrl.v_max, "delay": int(delay)}
    offset = (2 if delay else 1) if ctrl.use_preview else 0
    n_ref = ctrl.N if ctrl.use_preview else 1
    return ExportSpec(
        "mpc", ctrl.name, constants, ref_offset=offset, n_ref=n_ref, n_state=8 if delay else 6
    )


def qp_constants(ctrl: ConstrainedMPC) -> ExportSpec:
    """The design constants of the constrained MPC and the sizes of its QP.

    Parameters
    ----------
    ctrl : ConstrainedMPC
        ``mpc-1c`` or ``mpc-2c``.
    """
    _check_euler(ctrl)
    c = ctrl.__dict__  # the QP data the constructor computed
    constants = _model_constants(ctrl) | {
        "weights": np.array(c["_weights"], dtype=float),
        "hex_b": float(c["_hex_b"]),
        "hex_angles": np.array(HEX_NORMAL_ANGLES, dtype=float),
        "poly": np.array(c["_poly"], dtype=float),
        "poly_b": float(c["_poly_b"]),
        "n_delay": ctrl.n_delay,
        "n_sides": ctrl.n_sides,
    }
    offset = 1 + ctrl.n_delay if ctrl.use_preview else 0
    n_ref = ctrl.N if ctrl.use_preview else 1
    n_state = 2 * (ctrl.n_delay + 1) + 4
    return ExportSpec("mpc-qp", ctrl.name, constants, offset, n_ref, n_state)


def _check_euler(ctrl: MPC) -> None:
    if ctrl.prediction != "euler":
        raise ParameterError(
            "mpc.prediction",
            f"export supports the Euler prediction model only, got {ctrl.prediction!r}",
        )


def _model_constants(ctrl: MPC) -> dict[str, Any]:
    m = ctrl.motor
    params = pack_params(
        m.R,
        m.L_d,
        m.J,
        m.B_m,
        m.k_e,
        m.n_p,
        ctrl.T_s,
        ctrl.lam_id,
        ctrl.lam_w,
        ctrl.gam_vd,
        ctrl.gam_vq,
        L_q=m.L_q,
    )
    out: dict[str, Any] = {f"p_{k}": float(v) for k, v in zip(PARAMS_ORDER, params, strict=True)}
    out |= {
        "n_p": float(m.n_p),
        "N": ctrl.N,
        "M": ctrl.M,
        "mtpa": int(ctrl.mtpa),
        "lambda_m": float(m.lambda_m),
        "dL": float(m.L_q - m.L_d),
    }
    return out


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
    if type(ctrl) in (MPC, DelayCompensatedMPC):
        return mpc_constants(ctrl)  # type: ignore[arg-type]
    raise ParameterError(
        "controller",
        f"{type(ctrl).__name__} {getattr(ctrl, 'name', '')!r} has no C template "
        f"(exportable: {', '.join(EXPORTABLE)})",
    )
