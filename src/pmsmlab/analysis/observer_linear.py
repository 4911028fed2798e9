"""The linear closed loop with an observer between the plant and the controller
(docs/model.md, "Observers in the loop").

The observer's estimation error, linearized at the operating point with exact parameters
(its :func:`error_dynamics`: ``ξ(k+1) = A_o ξ(k)``, outputs ``δ = C_δ ξ`` and
``Δω̂_m = C_ω ξ``), is driven by the change of the true speed: its angle and speed
tracking states (the last two, ``δ_θ`` and ``Δω_r``: the PLL's or the angle loop's)
were derived for a constant speed, and a speed that changes by ``Δω_r(k) = n_p (ω_m(k+1)
− ω_m(k))`` over a period adds ``−T_s Δω_r/2`` to the angle error (the trapezoid of the
true angle's increment) and ``−Δω_r`` to the speed error::

    ξ(k+1) = A_o ξ(k) + F_o n_p (ω_m(k+1) − ω_m(k)),   F_o = [0 … 0, −T_s/2, −1]

The flux-error states are not driven (the voltage model is exact for any trajectory with
exact parameters). The controller sees ``î_d = i_d + δ i_q0``, ``î_q = i_q − δ i_d0``
(the current in a frame turned by ``δ``) and ``ω̂_m = ω_m + Δω̂_m``; its command reaches
the plant turned back by ``Δ = δ + a Δω̂_m`` (``a = (N_delay + ½) n_p T_s``, the modulator's
angle advance at the estimated speed): ``v = v̂ + Δ (−v_q0, v_d0)``. ``i_0, v_0`` are the
operating point's current and voltage. Left out: the injection's square wave (its
blending weight is kept), parameter errors, sensors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pmsmlab.analysis.plant_linear import OperatingPoint, PlantModel, interconnect
from pmsmlab.control.base import LinearController
from pmsmlab.observers import injection, ortega, reduced_order

__all__ = ["ObserverModel", "closed_loop_with_observer", "observer_model"]


@dataclass(frozen=True)
class ObserverModel:
    """The observer's linear error model in the loop (module docstring): ``A`` (n_o, n_o),
    ``F`` (n_o,), outputs ``C_delta``, ``C_w`` (n_o,), the advance ``a`` (s), ``n_p``."""

    A: np.ndarray
    F: np.ndarray
    C_delta: np.ndarray
    C_w: np.ndarray
    a: float
    n_p: float


def observer_model(config, motor, inverter, op: OperatingPoint) -> ObserverModel:
    """The :class:`ObserverModel` of ``config`` at the operating point ``op``.

    Parameters
    ----------
    config : ObserverConfig
        The observer (its ``motor`` the model; ``encoder`` has no error dynamics).
    motor : Motor
        The observer's model when ``config.motor`` is None.
    inverter : InverterParams
        ``T_s`` and the delay.
    op : OperatingPoint
        The operating point (speed, sampled current).
    """
    m = config.motor or motor
    T_s = inverter.T_s
    a = (inverter.n_delay + 0.5) * m.n_p * T_s
    if config.kind == "encoder":
        z = np.zeros(0)
        return ObserverModel(np.zeros((0, 0)), z, z, z, a, float(m.n_p))
    module = {"ortega": ortega, "reduced-order": reduced_order, "injection": injection}
    dyn = module[config.kind].error_dynamics(m, inverter, config.settings, op.w_m, op.i_d, op.i_q)
    n = dyn.A.shape[0]
    F = np.zeros(n)
    F[-2], F[-1] = -0.5 * T_s, -1.0
    return ObserverModel(dyn.A, F, dyn.C[0].copy(), dyn.C[1].copy(), a, float(m.n_p))


def closed_loop_with_observer(
    plant: PlantModel,
    ctrl: LinearController,
    delay: int,
    obs: ObserverModel,
    op: OperatingPoint,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The closed loop's ``A``, reference input ``B_ref`` and the observer's load-input
    row: state ``[δx, controller, delay line (2 N), ξ]`` (module docstring).

    Parameters
    ----------
    plant : PlantModel
        The plant's sampled model.
    ctrl : LinearController
        The controller's linear model.
    delay : int
        Computation delay ``N`` (periods).
    obs : ObserverModel
        The observer's error model.
    op : OperatingPoint
        The operating point (``i_d, i_q, v_d, v_q``).

    Returns
    -------
    A : numpy.ndarray
        Shape (n, n).
    B_ref : numpy.ndarray
        Shape (n, preview + 1).
    load_row : numpy.ndarray
        Shape (n_o, n_x): the observer states' input from the plant's load vector
        ``G_d`` (``ξ`` gains ``F n_p e_ω^T G_d δT_L``).
    """
    n_x = plant.Phi.shape[0]
    n_o = obs.A.shape[0]
    o0 = n_x + ctrl.A.shape[0] + 2 * int(delay)
    n = o0 + n_o
    C_y = np.zeros((3, n))  # what the controller sees, as a function of the state
    C_y[:, :3] = np.eye(3)
    C_y[0, o0:] = op.i_q * obs.C_delta
    C_y[1, o0:] = -op.i_d * obs.C_delta
    C_y[2, o0:] = obs.C_w
    turn = obs.C_delta + obs.a * obs.C_w  # the command turned back by Δ
    U_add = np.zeros((2, n))
    U_add[0, o0:] = -op.v_q * turn
    U_add[1, o0:] = op.v_d * turn
    A, B, _, _ = interconnect(plant, ctrl, delay, C_y, U_add)
    dw = A[2] - np.eye(n)[2]  # ω_m(k+1) − ω_m(k)
    A[o0:, o0:] += obs.A
    A[o0:] += np.outer(obs.F * obs.n_p, dw)
    B[o0:] = np.outer(obs.F * obs.n_p, B[2])
    load_row = np.outer(obs.F * obs.n_p, np.eye(n_x)[2])
    return A, B, load_row
