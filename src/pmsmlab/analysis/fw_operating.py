"""The operating point of a drive whose controller field-weakens: the sampled plant's
equilibrium at the d current the controller's reference generator settles to
(docs/model.md, "Field weakening in the controllers").

:func:`pmsmlab.analysis.plant_linear.operating_point` solves the equilibrium at a fixed d
current (by default the MTPA one). With field weakening the d current is the one at which the
controller's law is at rest:

- ``voltage`` (feedback): the command's magnitude equals the regulated ``U_ref`` whenever
  the MTPA point needs more (``|v| = U_ref``, a root in ``i_d`` between the MTPA value and
  ``−I_max``);
- ``feedforward``: ``i_d`` is the reference of the model's solve for the equilibrium's torque
  at its speed (a fixed point ``i_d = i_d*(T_e(i_d), ω_r)``).

Below the voltage limit both are the MTPA point.
"""

from __future__ import annotations

import math

from pmsmlab.analysis.plant_linear import OperatingPoint, operating_point
from pmsmlab.control.current_reference import feedforward_reference
from pmsmlab.control.operating_limits import DriveModel, steady_torque
from pmsmlab.errors import ParameterError
from pmsmlab.params.inverter import InverterParams
from pmsmlab.params.mechanics import MechanicsParams
from pmsmlab.params.motor import Motor

#: Tolerance of the root in ``i_d`` (A).
I_D_TOL = 1e-10


def fw_operating_point(
    motor: Motor,
    inverter: InverterParams,
    w_m: float,
    T_L: float,
    law: str,
    model: DriveModel,
    mechanics: MechanicsParams | None = None,
) -> OperatingPoint:
    """The equilibrium at speed ``w_m`` (rad/s) and load ``T_L`` (N m) with the field
    weakening ``law`` of a controller whose reference generator reads ``model`` (its
    ``U_max`` the regulated voltage ``U_ref``, V).

    Parameters
    ----------
    motor : Motor
        The plant's motor.
    inverter : InverterParams
        Period and DC link.
    w_m, T_L : float
        Speed (rad/s) and load (N m).
    law : str
        ``"off"``, ``"voltage"`` or ``"feedforward"`` (``"free"``: as ``"off"``).
    model : DriveModel
        The controller's model and limits.
    mechanics : MechanicsParams, optional
        The shaft.

    Raises
    ------
    ParameterError
        ``operating point`` when the law has no equilibrium within ``|i| <= I_max`` there.
    """
    from scipy.optimize import brentq

    if law not in ("voltage", "feedforward"):
        return operating_point(motor, inverter, w_m, T_L, mechanics=mechanics)
    w_r = model.n_p * w_m
    failed = 1e3  # no equilibrium at this i_d: the voltage it needs is too high

    def at(i_d: float | None) -> OperatingPoint:
        return operating_point(motor, inverter, w_m, T_L, i_d=i_d, mechanics=mechanics)

    def g(i_d: float) -> float:
        try:
            p = at(i_d)
        except ParameterError:
            return failed
        if law == "voltage":
            return math.hypot(p.v_d, p.v_q) - model.U_max
        T = steady_torque(p.i_d, p.i_q, model)
        return i_d - feedforward_reference(T, w_r, model)[0]

    try:
        op = at(None)  # the MTPA point
        if law == "voltage" and math.hypot(op.v_d, op.v_q) <= model.U_max:
            return op
        hi = op.i_d
    except ParameterError:
        hi = feedforward_reference(T_L, 0.0, model._replace(U_max=math.inf))[0]
    lo = -model.I_max
    g_hi = g(hi)
    if law == "feedforward" and abs(g_hi) <= I_D_TOL:
        return at(hi)
    if g_hi * g(lo) > 0.0:
        raise ParameterError(
            "operating point",
            f"the {law} field weakening has no equilibrium at w_m = {w_m:g} rad/s, "
            f"T_L = {T_L:g} N m within I_max = {model.I_max:g} A, U_ref = "
            f"{model.U_max:.4g} V (beyond the envelope)",
        )
    return at(brentq(g, lo, hi, xtol=I_D_TOL))
