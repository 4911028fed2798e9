"""The one interface every controller implements, and the form of a compiled step.

The engine runs one step of the controller per control period, at the sample instant
``t_k = k T_s`` (the centre of the zero vector, so the samples carry no switching ripple),
and applies the returned dq voltage over the period (docs/model.md, "Inverter and modulation").

A built-in controller is a :class:`RecordController`: its settings dataclass
(:mod:`pmsmlab.control.settings`), a coefficient record and a state record (NamedTuples of
numbers, packed by :mod:`pmsmlab.packed`) and ONE compiled step function over them::

    step(c, s, k, i_d, i_q, w_m, theta_e, w_ref) -> (v_d, v_q, flags)

``c`` the packed coefficient record (read only, fields by name: ``c[0].kit_w``), ``s`` the
packed state record (advanced in place: ``s[0].x_w = ...``), ``k`` the sample index, the
measured currents ``i_d, i_q`` (A), speed ``w_m`` (rad/s) and electrical angle ``theta_e``
(rad), ``w_ref`` the speed reference at every sample (rad/s, padded by ``preview``); it
returns the command (V) and the ``LIMIT_*`` bits of this step (:data:`STEP_FAILED` with a
NaN command when it could not compute one). The engine's loop calls that function
(:mod:`pmsmlab.engine.loop`); :meth:`RecordController.step` calls the same function from
Python, so both paths give the same numbers by construction.

A controller written in Python implements :meth:`Controller.step` instead; the engine then
runs the same loop through the interpreter. A new controller is one new module with one
subclass, registered in :mod:`pmsmlab.control.registry`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numba as nb
import numpy as np

from pmsmlab.control.settings_fields import as_dict
from pmsmlab.packed import floats_of, pack, set_floats

#: ``flags`` bit: a voltage limiter (±v_max on v_d or v_q) clipped the output this step.
LIMIT_VOLTAGE = 1
#: ``flags`` bit: the i_q* limit clipped the speed controller's output this step.
LIMIT_CURRENT = 2
#: ``flags`` bit (set by the engine): the modulator limited the command to the hexagon.
LIMIT_OVERMODULATION = 4
#: ``flags`` bit: the controller's QP solver returned no optimum; the previous input was held.
QP_FAILED = 8
#: ``flags`` bit: the step could not compute a command (its own check failed, e.g. a
#: Hessian that is not positive definite); the command is NaN and the run stops there.
STEP_FAILED = 16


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

    def compiled_step(self) -> CompiledStep | None:
        """The compiled step and its records (module docstring), or None (the default): the
        engine then calls :meth:`step` once per period."""
        return None

    def describe(self) -> dict:
        """Settings as a JSON-able dict, written beside every result."""
        return {"name": self.name} | self.settings_record()

    def settings_record(self) -> dict:
        """``{"settings": {...}}``: the full settings object the registry built this
        controller from (:mod:`pmsmlab.control.settings`), or ``{}`` for one built directly."""
        return {} if self.settings is None else {"settings": as_dict(self.settings)}


class CompiledStep(NamedTuple):
    """What the engine's loop runs for a controller with a compiled step.

    Attributes
    ----------
    step : numba dispatcher
        ``step(c, s, k, i_d, i_q, w_m, theta_e, w_ref) -> (v_d, v_q, flags)`` (module
        docstring), compiled with ``cache=True``.
    c : numpy.ndarray
        The coefficients it reads (a packed record; the open loop: its voltage table).
    s : numpy.ndarray
        The packed state record it advances in place (the controller's own array, so a run
        leaves the controller in its final state).
    finish : callable or None
        Called without arguments after each compiled chunk of a run (an interrupted one
        too), for a controller that keeps part of its state outside ``s`` (None: nothing
        to do).
    """

    step: Any
    c: Any
    s: Any
    finish: Callable[[], None] | None = None


class RecordController(Controller):
    """A controller whose step is one compiled function over a coefficient record and a
    state record (module docstring).

    Subclasses set :attr:`step_function` and call :meth:`set_records` from their
    constructor. :meth:`step`, :meth:`reset`, :meth:`get_state` and :meth:`set_state` work
    on the records; the engine's loop runs :attr:`step_function` on the same arrays. A
    subclass that overrides :meth:`step` gets no compiled step (the engine calls its
    :meth:`step`).

    Attributes
    ----------
    step_function : numba dispatcher
        The controller's compiled step.
    step_failure : str
        What :data:`STEP_FAILED` means for this controller (the error :meth:`step` raises).
    state_field : str
        The field named when :meth:`set_state` is given a vector of the wrong length.
    """

    step_function: ClassVar[Any]
    step_failure: ClassVar[str] = "the step could not compute a command"
    state_field: ClassVar[str] = "controller.state"

    def set_records(self, coefficients: Any, state: NamedTuple) -> None:
        """Pack the coefficients (a record, or an array taken as it is) and the initial
        state record (all fields float); the state starts there. A subclass calls it from
        its constructor (a user controller too: docs/extending.md, "A compiled step").

        Parameters
        ----------
        coefficients : NamedTuple or numpy.ndarray
            The coefficient record (fields ``float``, ``int``, ``bool`` or records).
        state : NamedTuple
            The initial state record (fields ``float``).
        """
        self._set_records(coefficients, state)

    def _set_records(self, coefficients: Any, state: NamedTuple) -> None:
        """:meth:`set_records` (the name the built-ins call)."""
        self._c: Any = coefficients if isinstance(coefficients, np.ndarray) else pack(coefficients)
        self._s0 = pack(state)
        self._s: Any = self._s0.copy()
        self._entry: Callable[..., tuple[float, float, int]] | None = None

    @property
    def coefficients(self) -> Any:
        """The packed coefficient record (a copy)."""
        return self._c.copy()

    @property
    def state(self) -> Any:
        """The packed state record (a copy)."""
        return self._s.copy()

    def reset(self) -> None:
        self._s[:] = self._s0
        self.flags = 0

    def step(
        self, k: int, i_d: float, i_q: float, w_m: float, w_ref: np.ndarray
    ) -> tuple[float, float]:
        v_d, v_q, flags = self.step_with_flags(k, i_d, i_q, w_m, self.theta_e, w_ref)
        if flags & STEP_FAILED:
            raise ValueError(f"{self.name}: {self.step_failure}")
        return v_d, v_q

    def step_with_flags(
        self, k: int, i_d: float, i_q: float, w_m: float, theta_e: float, w_ref: np.ndarray
    ) -> tuple[float, float, int]:
        """:attr:`step_function` on the records, as the engine's loop calls it: the command
        (V) and the flags (also in :attr:`flags`), a failed step reported by
        :data:`STEP_FAILED` (with a NaN command) instead of an error.

        Parameters
        ----------
        k : int
            Sample index.
        i_d, i_q, w_m, theta_e : float
            The sample (A, A, rad/s, rad).
        w_ref : numpy.ndarray
            Speed reference (rad/s), padded by :attr:`preview`.
        """
        w = np.ascontiguousarray(w_ref, dtype=np.float64)
        entry = self._entry or self._resolve(w)
        v_d, v_q, flags = entry(
            self._c, self._s, int(k), float(i_d), float(i_q), float(w_m), float(theta_e), w
        )
        self.flags = int(flags)
        return v_d, v_q, self.flags

    def _resolve(self, w_ref: np.ndarray) -> Callable[..., tuple[float, float, int]]:
        """The step's compiled entry point for these arrays (numba's dispatch types every
        argument on every call, which costs more than the step)."""
        fn = self.compiled_function()
        sig = tuple(nb.typeof(a) for a in (self._c, self._s, 0, 0.0, 0.0, 0.0, 0.0, w_ref))
        if sig not in fn.overloads:
            fn.compile(sig)
        self._entry = fn.overloads[sig].entry_point
        return self._entry

    def __getstate__(self) -> dict:
        """Pickled without the resolved entry point (a process-local function)."""
        return self.__dict__ | {"_entry": None}

    def get_state(self) -> np.ndarray:
        """The state record's fields as a flat float array, in field order."""
        return floats_of(self._s)

    def set_state(self, state: np.ndarray) -> None:
        set_floats(self._s, state, self.state_field)

    def compiled_function(self) -> Any:
        """The compiled step this controller runs: :attr:`step_function`, or a variant of it
        without the branches its coefficients never take (:mod:`pmsmlab.variants`), so a
        run compiles only what it calls."""
        return type(self).step_function

    def compiled_step(self) -> CompiledStep | None:
        if type(self).step is not RecordController.step:
            return None
        return CompiledStep(self.compiled_function(), self._c, self._s)
