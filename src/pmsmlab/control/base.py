"""The one interface every controller implements.

The engine calls :meth:`Controller.step` once per control period, at the sample instant
``t_k = k T_s`` (the centre of the zero vector, so the samples carry no switching ripple),
and applies the returned dq voltage over the period (model.md, "Inverter and modulation").
A new controller is one new module with one subclass of :class:`Controller`, registered in
:mod:`pmsmlab.control.registry`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from pmsmlab.control.settings import as_dict

#: ``flags`` bit: a voltage limiter (±v_max on v_d or v_q) clipped the output this step.
LIMIT_VOLTAGE = 1
#: ``flags`` bit: the i_q* limit clipped the speed controller's output this step.
LIMIT_CURRENT = 2
#: ``flags`` bit (set by the engine): the modulator limited the command to the hexagon.
LIMIT_OVERMODULATION = 4
#: ``flags`` bit: the controller's QP solver returned no optimum; the previous input was held.
QP_FAILED = 8


@dataclass(frozen=True)
class LinearController:
    """A controller as the discrete-time LTI system it is when no limiter is active.

    ``xc(k+1) = A xc(k) + B u(k)``, ``[v_d, v_q](k) = C xc(k) + D u(k)`` with the input
    ``u(k) = [w_ref(k), w_ref(k+1), ..., w_ref(k+preview), i_d(k), i_q(k), w_m(k)]``
    (rad/s, A, A, rad/s), all deviations from the operating point, sample time ``T_s``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    T_s: float
    preview: int = 0


class Controller(ABC):
    """A discrete-time drive controller producing the dq voltage command.

    Attributes
    ----------
    name : str
        Display name, as the paper writes it (``"PI-1"``, ``"MPC-2"``, ...).
    preview : int
        How many future speed-reference samples :meth:`step` reads (``w_ref[k+1]`` to
        ``w_ref[k+preview]``); the engine pads the reference array beyond the end.
    flags : int
        After each step, the OR of the ``LIMIT_*`` bits that were active in it.
    reads_angle : bool
        True for a controller that needs the measured electrical angle: the engine then
        sets :attr:`theta_e` (rad) to ``θ_e(t_k)`` before each :meth:`step`.
    """

    name: str = "controller"
    preview: int = 0
    flags: int = 0
    reads_angle: bool = False
    theta_e: float = 0.0
    #: The settings object (:mod:`pmsmlab.control.settings`) ``make_controller`` built this
    #: controller from; None for one constructed directly.
    settings: Any = None

    @abstractmethod
    def reset(self) -> None:
        """Return to the initial (zero) internal state."""

    @abstractmethod
    def step(
        self, k: int, i_d: float, i_q: float, w_m: float, w_ref: np.ndarray
    ) -> tuple[float, float]:
        """One control step.

        Parameters
        ----------
        k : int
            Sample index; the present reference is ``w_ref[k]``.
        i_d, i_q : float
            Sampled dq currents (A).
        w_m : float
            Sampled mechanical speed (rad/s).
        w_ref : numpy.ndarray
            Mechanical speed reference at every sample (rad/s), padded by ``preview``.

        Returns
        -------
        v_d, v_q : float
            dq voltage command for the period (V).
        """

    def get_state(self) -> np.ndarray:
        """Internal state as a flat array (for snapshots); stateless controllers: empty."""
        return np.zeros(0)

    def set_state(self, state: np.ndarray) -> None:  # noqa: B027 - stateless default
        """Restore a state returned by :meth:`get_state`.

        Parameters
        ----------
        state : numpy.ndarray
            A state vector from :meth:`get_state`.
        """

    def linearize(self, i_d: float, i_q: float, w_m: float) -> LinearController:
        """The controller linearized at the operating point (A, A, rad/s).

        Controllers that are not LTI around an operating point raise ``NotImplementedError``.

        Parameters
        ----------
        i_d : float
            d-axis current of the operating point (A).
        i_q : float
            q-axis current of the operating point (A).
        w_m : float
            Mechanical speed of the operating point (rad/s).
        """
        raise NotImplementedError(f"{self.name} has no linear model")

    def compiled(self) -> object | None:
        """The compiled control loop of this controller (:mod:`pmsmlab.engine.compiled`), or
        None (the default): the engine then calls :meth:`step` once per period."""
        return None

    def describe(self) -> dict:
        """Settings as a JSON-able dict, written beside every result."""
        return {"name": self.name} | self.settings_record()

    def settings_record(self) -> dict:
        """``{"settings": {...}}``: the full settings object the registry built this
        controller from (:mod:`pmsmlab.control.settings`), or ``{}`` for one built directly."""
        return {} if self.settings is None else {"settings": as_dict(self.settings)}
