"""Load torque ``T_L(t, ω_m)``: constant, steps, sinusoid, speed-dependent terms, or any
callable.

The built-in forms are evaluated inside the compiled plant. A Python callable is evaluated
by the same integrator running interpreted (about two orders of magnitude slower); write
the load with the built-in terms when speed matters.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from pmsmlab.errors import ParameterError
from pmsmlab.params.validation import finite, non_negative
from pmsmlab.plant.records import LoadRecord, load_record

LoadFunction = Callable[[float, float], float]


def all_finite(a: np.ndarray) -> bool:
    """Whether every element of ``a`` is finite.

    Parameters
    ----------
    a : numpy.ndarray
        Float array.
    """
    return bool(np.isfinite(a).all())


def vanishing_sinusoid(A: float, f: float, values: Sequence[float], t: np.ndarray) -> bool:
    """Whether ``x + A sin(2π f t + φ)`` is exactly ``x`` (bit for bit) at every time of
    ``t`` for every ``x`` in ``values``, whatever the phase ``φ`` (finite): true when
    ``A = f = 0``, ``t`` is finite and no value is ``−0.0``.

    Then the argument ``0·t + φ`` is finite, its sine finite, and ``0 · sin`` is ``±0``;
    ``x + (±0)`` is ``x`` for every ``x`` except ``−0.0`` (``−0.0 + 0.0 = +0.0``). The
    speed reference and the load skip the sine in that case (the paper's scenarios have
    none): evaluating it over a run's samples costs more than the rest of the reference.
    The same argument covers the load's speed terms ``0·ω + 0·ω|ω|`` for finite ``ω``.

    Parameters
    ----------
    A, f : float
        Amplitude and frequency (Hz) of the sinusoid.
    values : sequence of float
        Every value ``x`` can take (the step levels).
    t : numpy.ndarray
        The times (s).
    """
    return (
        A == 0.0
        and f == 0.0
        and not any(x == 0.0 and math.copysign(1.0, x) < 0.0 for x in values)
        and all_finite(t)
    )


@dataclass(frozen=True)
class LoadTorque:
    """Load torque on the shaft (N m), opposing positive speed when positive.

    ``T_L(t, ω_m) = T_step(t) + A sin(2π f t + φ) + b_1 ω_m + b_2 ω_m |ω_m| + func(t, ω_m)``

    Parameters
    ----------
    T_0 : float
        Value before the first step (N m).
    steps : tuple of (float, float)
        ``(t_i, T_i)``: from time ``t_i`` (s) the step part *is* ``T_i`` (N m) — totals, not
        increments. Times strictly increasing.
    A, f, phi : float
        Sinusoid amplitude (N m), frequency (Hz) and phase (rad).
    b_1 : float
        Linear speed-dependent coefficient (N m s/rad).
    b_2 : float
        Quadratic (fan-like) coefficient (N m s²/rad²).
    func : callable, optional
        Any ``func(t, w_m) -> float`` (N m), added to the rest.
    """

    T_0: float = 0.0
    steps: tuple[tuple[float, float], ...] = ()
    A: float = 0.0
    f: float = 0.0
    phi: float = 0.0
    b_1: float = 0.0
    b_2: float = 0.0
    func: LoadFunction | None = None

    def __post_init__(self) -> None:
        for name in ("T_0", "A", "phi", "b_1", "b_2"):
            object.__setattr__(self, name, finite(f"load.{name}", getattr(self, name)))
        object.__setattr__(self, "f", non_negative("load.f", self.f))
        steps = tuple(
            (finite("load.steps time", t), finite("load.steps torque", T)) for t, T in self.steps
        )
        times = [t for t, _ in steps]
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ParameterError("load.steps", f"times must increase strictly, got {times}")
        object.__setattr__(self, "steps", steps)
        if self.func is not None and not callable(self.func):
            raise ParameterError("load.func", f"must be callable, got {self.func!r}")

    @classmethod
    def constant(cls, T: float) -> LoadTorque:
        """A constant load ``T`` (N m).

        Parameters
        ----------
        T : float
            Load torque (N m).
        """
        return cls(T_0=T)

    @classmethod
    def step_profile(cls, steps: Sequence[tuple[float, float]], T_0: float = 0.0) -> LoadTorque:
        """Piecewise-constant load: ``T_0`` then ``T_i`` from ``t_i``.

        Parameters
        ----------
        steps : sequence of (float, float)
            ``(t_i, T_i)``: time (s) and load from then on (N m).
        T_0 : float
            Load before the first step (N m).
        """
        return cls(T_0=T_0, steps=tuple((float(t), float(T)) for t, T in steps))

    @classmethod
    def sinusoid(cls, T_0: float, A: float, f: float, phi: float = 0.0) -> LoadTorque:
        """``T_0 + A sin(2π f t + φ)`` (N m).

        Parameters
        ----------
        T_0 : float
            Mean load (N m).
        A : float
            Amplitude (N m).
        f : float
            Frequency (Hz).
        phi : float
            Phase (rad).
        """
        return cls(T_0=T_0, A=A, f=f, phi=phi)

    def __call__(self, t: float | np.ndarray, w_m: float | np.ndarray = 0.0) -> np.ndarray:
        """Evaluate ``T_L`` (N m) at time(s) ``t`` (s) and speed ``w_m`` (rad/s)."""
        t = np.asarray(t, dtype=float)
        w_m = np.asarray(w_m, dtype=float)
        T = self._step_part(t, np.broadcast(t, w_m).shape)
        if self._speed_free(t) and all_finite(w_m):
            # the terms below are all ±0 and add nothing (vanishing_sinusoid); a 0-d
            # input gives a NumPy scalar, as the sums below do
            return T if T.ndim else T[()]
        T = T + self.A * np.sin(2 * math.pi * self.f * t + self.phi)
        T = T + self.b_1 * w_m + self.b_2 * w_m * np.abs(w_m)
        if self.func is not None:
            T = T + np.vectorize(self.func, otypes=[float])(t, w_m)
        return T

    def _step_part(self, t: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
        T = np.full(shape, self.T_0)
        for t_i, T_i in self.steps:
            T = np.where(t >= t_i, T_i, T)
        return T

    def _speed_free(self, t: np.ndarray) -> bool:
        """Whether the terms after the steps add nothing at ``t`` for every finite speed."""
        return (
            self.func is None
            and self.b_1 == 0.0
            and self.b_2 == 0.0
            and vanishing_sinusoid(self.A, self.f, (self.T_0, *(v for _, v in self.steps)), t)
        )

    def packed(self) -> tuple[LoadRecord, np.ndarray]:
        """The built-in terms for the compiled plant.

        Returns
        -------
        record : LoadRecord
            ``T_0, A, f, phi, b_1, b_2``.
        steps : numpy.ndarray
            Shape (2, m): step times (s) and values (N m), ending with a sentinel at +inf.
        """
        record = load_record(self.T_0, self.A, self.f, self.phi, self.b_1, self.b_2)
        steps = np.array(
            [[t for t, _ in self.steps] + [math.inf], [T for _, T in self.steps] + [math.nan]]
        )
        return record, steps

    def describe(self) -> dict:
        """JSON-able description."""
        d = {
            "T_0": self.T_0,
            "steps": [list(s) for s in self.steps],
            "A": self.A,
            "f": self.f,
            "phi": self.phi,
            "b_1": self.b_1,
            "b_2": self.b_2,
        }
        if self.func is not None:
            d["func"] = getattr(self.func, "__qualname__", repr(self.func))
        return d
