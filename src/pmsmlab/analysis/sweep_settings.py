"""What a sinestream sweep is and what it yields: its settings (the paper's defaults per
kind), the frequency grid, the point and result records, and the checks made before any
simulation (Nyquist, memory). The procedure is in :mod:`pmsmlab.analysis.sweep`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pmsmlab.control.base import (
    LIMIT_CURRENT,
    LIMIT_OVERMODULATION,
    LIMIT_VOLTAGE,
    QP_FAILED,
)
from pmsmlab.engine.budget import check_memory, logged_intervals, memory_limit, run_bytes
from pmsmlab.errors import ParameterError
from pmsmlab.params import (
    InverterParams,
    SensorParams,
    SimulationParams,
)
from pmsmlab.params.simulation import default_integrator
from pmsmlab.params.validation import positive

KINDS = ("stiffness", "bode")


#: Paper defaults per kind: operating speed (rad/s), load (N m), excitation amplitude.
DEFAULTS = {
    "stiffness": {"w_m": 10.0, "T_L": 20.0, "amplitude": 5.0},
    "bode": {"w_m": 5.0, "T_L": 20.0, "amplitude": 1.0},
}


LIMITER_NAMES = (
    (LIMIT_VOLTAGE, "voltage"),
    (LIMIT_CURRENT, "i_q*"),
    (LIMIT_OVERMODULATION, "overmodulation"),
    (QP_FAILED, "qp-failed"),
)


#: Fit residual over fundamental (``thd``) above which an effect the prediction leaves out
#: is taken to dominate a point.
NONLINEAR_THD = 0.1


def prediction_leaves_out(
    inverter: InverterParams, sensors: SensorParams | None = None
) -> tuple[str, ...]:
    """The effects that are on and that the linear prediction does not model (module
    docstring), by name.

    Parameters
    ----------
    inverter : InverterParams
        Dead time ``dead_time`` and threshold drop ``V_0``.
    sensors : SensorParams, optional
        Encoder, speed filter, ADC, noise.
    """
    out = []
    if inverter.dead_time > 0.0:
        out.append(f"dead time {inverter.dead_time:g} s")
    if inverter.V_0 > 0.0:
        out.append(f"device drop {inverter.V_0:g} V")
    if sensors is not None:
        if sensors.N_lines:
            out.append(f"encoder quantization ({sensors.N_lines} lines)")
        if sensors.adc_bits:
            out.append(f"ADC {sensors.adc_bits} bits")
        if sensors.sigma_i:
            out.append(f"current noise {sensors.sigma_i:g} A")
    return tuple(out)


def limiter_names(flags: int) -> str:
    """``"voltage+i_q*"``-style names of the limiter bits in ``flags`` ("" if none).

    Parameters
    ----------
    flags : int
        OR of ``LIMIT_*`` bits.
    """
    return "+".join(name for bit, name in LIMITER_NAMES if flags & bit)


def log_frequencies(fmin: float = 2.0, fmax: float = 200.0, points: int = 30) -> list[float]:
    """``points`` log-spaced frequencies from ``fmin`` to ``fmax`` (Hz).

    Parameters
    ----------
    fmin : float
        Lowest frequency (Hz).
    fmax : float
        Highest frequency (Hz).
    points : int
        Number of frequencies.
    """
    fmin = positive("fmin", fmin)
    fmax = positive("fmax", fmax)
    if fmax < fmin:
        raise ParameterError("fmax", f"must be >= fmin = {fmin:g} Hz, got {fmax:g} Hz")
    if isinstance(points, bool) or not isinstance(points, int) or points < 1:
        raise ParameterError("points", f"must be a whole number >= 1, got {points!r}")
    if points == 1:
        return [fmin]
    return [float(f) for f in np.geomspace(fmin, fmax, points)]


@dataclass(frozen=True)
class SweepSettings:
    """How a sinestream sweep is run (defaults: the paper's experiment of ``kind``).

    Parameters
    ----------
    kind : str
        ``"stiffness"`` (sinusoidal load torque) or ``"bode"`` (sinusoidal speed reference).
    frequencies : tuple of float
        Excitation frequencies (Hz), each below half the control rate.
    amplitude : float
        Excitation amplitude: N m (stiffness) or rad/s (bode).
    w_m : float
        Operating speed ``ω̂`` (rad/s).
    T_L : float
        Constant load torque at the operating point (N m).
    modulation : str
        ``"switched"`` or ``"average"``.
    integrator : str
        ``"exact"`` or ``"rk4"`` (:class:`pmsmlab.params.SimulationParams`); default
        ``"exact"``, or the environment variable ``PMSMLAB_INTEGRATOR``.
    window_periods, window_min : int, float
        Estimation window: at least this many whole periods and this long (s).
    settle_min_periods, settle_tol, settle_max : int, float, float
        Settling stretch (module docstring).
    op_time : float or None
        Time to reach the operating point (s); None = derived from the slowest pole.
    """

    kind: str
    frequencies: tuple[float, ...] = field(default_factory=lambda: tuple(log_frequencies()))
    amplitude: float | None = None
    w_m: float | None = None
    T_L: float | None = None
    modulation: str = "switched"
    integrator: str = field(default_factory=default_integrator)
    window_periods: int = 4
    window_min: float = 0.1
    settle_min_periods: int = 2
    settle_tol: float = 1e-3
    settle_max: float = 5.0
    op_time: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ParameterError(
                "sweep.kind", f"must be one of {', '.join(KINDS)}, got {self.kind!r}"
            )
        for name in ("amplitude", "w_m", "T_L"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, DEFAULTS[self.kind][name])
        positive("sweep.amplitude", self.amplitude)
        for name in ("w_m", "T_L"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v):
                raise ParameterError(f"sweep.{name}", f"must be a finite number, got {v!r}")
        SimulationParams(modulation=self.modulation, integrator=self.integrator)
        if isinstance(self.frequencies, str) or not hasattr(self.frequencies, "__iter__"):
            raise ParameterError(
                "sweep.frequencies",
                f"must be a sequence of frequencies in Hz, got {self.frequencies!r}",
            )
        if not self.frequencies:
            raise ParameterError("sweep.frequencies", "give at least one frequency")
        object.__setattr__(
            self, "frequencies", tuple(positive("sweep.frequency", f) for f in self.frequencies)
        )
        positive("sweep.window_min", self.window_min)
        positive("sweep.settle_tol", self.settle_tol)
        positive("sweep.settle_max", self.settle_max)
        for name in ("window_periods", "settle_min_periods"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ParameterError(f"sweep.{name}", f"must be a whole number >= 1, got {v!r}")
        if self.op_time is not None:
            positive("sweep.op_time", self.op_time)

    def operating_point(self) -> tuple[float, float]:
        """``(w_m, T_L)`` as resolved by ``__post_init__`` (rad/s, N m)."""
        assert self.w_m is not None and self.T_L is not None  # set in __post_init__
        return float(self.w_m), float(self.T_L)

    def check_nyquist(self, T_s: float) -> None:
        """Refuse frequencies at or above half the control rate ``1/(2 T_s)``.

        Parameters
        ----------
        T_s : float
            Control period (s).
        """
        f_n = 0.5 / T_s
        bad = [f for f in self.frequencies if f >= f_n]
        if bad:
            raise ParameterError(
                "sweep.frequency",
                f"{bad[0]:g} Hz is at or above half the control rate ({f_n:g} Hz): the loop "
                "samples at 1/T_s, so it can neither inject nor observe that frequency "
                "(it would alias to a lower one)",
            )


@dataclass
class SweepPoint:
    """One measured point beside its linear prediction."""

    controller: str
    frequency_hz: float
    measured: complex  # speed phasor per unit excitation (rad/s per N m, or 1)
    predicted: complex
    thd: float
    settling: float
    limiters: str  # active in the estimation window, "" if none
    t_settle: float
    window_s: float
    error: str | None = None
    trace: dict | None = None
    trace_only: bool = False  # an extra point run for its time traces (--save-traces)
    measured_load: complex | None = None  # load-side speed phasor (two-mass shaft)
    predicted_load: complex | None = None
    leaves_out: str = ""  # effects on that the prediction leaves out ("" if none)

    @property
    def quality(self) -> str:
        """ "" or a note that an effect the prediction leaves out dominates the point (its
        fit residual over the fundamental above :data:`NONLINEAR_THD`)."""
        if self.leaves_out and self.thd > NONLINEAR_THD:
            return f"nonlinear: residual {self.thd:.2g} of the fundamental with {self.leaves_out}"
        return ""


@dataclass
class SweepResult:
    """All points of a sweep, with its settings and the operating points reached."""

    settings: SweepSettings
    points: list[SweepPoint]
    operating: dict[str, dict[str, Any]]
    meta: dict[str, Any]


#: Memory per sweep point held by the parent (bytes): the point, its JSON copy sent to a
#: worker, its outcome. ``benchmarks/bench_memory.py`` measures about 1 kB for the first two
#: (tracemalloc, 1000 vs 5000 points of the paper's stiffness sweep); 8 kB leaves room for
#: the outcome, the result row and Python's allocator.
POINT_BYTES = 8192


def window_s(settings: SweepSettings, f: float) -> float:
    """The estimation window at ``f`` (s): whole periods, at least the minimum window.

    Parameters
    ----------
    settings : SweepSettings
        ``window_periods`` and ``window_min``.
    f : float
        Frequency (Hz).
    """
    return math.ceil(max(settings.window_periods, settings.window_min * f) - 1e-9) / f


def check_sweep_memory(
    settings: SweepSettings,
    n_controllers: int,
    inverter: InverterParams,
    workers: int | None = None,
    trace_frequencies: tuple = (),
) -> None:
    """Refuse a sweep whose points would exceed the memory limit, before any work.

    Parameters
    ----------
    settings : SweepSettings
        The frequencies, windows and the settling cap.
    n_controllers : int
        Controllers swept.
    inverter : InverterParams
        The control period and the phase-current rows a period logs (more with dead time
        or threshold drops, :func:`pmsmlab.engine.budget.logged_intervals`).
    workers : int, optional
        Points simulated at once (default: the cores).
    trace_frequencies : tuple of float
        Extra points whose time traces are kept (as Python lists: 8 signals).

    Raises
    ------
    ParameterError
        Naming the lowest frequency (the longest point) or the number of points, with the
        estimate.
    """
    n_int = logged_intervals(inverter, settings.modulation)
    freqs = [*settings.frequencies, *trace_frequencies]
    f_low = min(freqs)
    n = math.ceil((settings.settle_max + window_s(settings, f_low)) / inverter.T_s)
    per_point = run_bytes(n, n_int) + (8 * 32 * n if f_low in trace_frequencies else 0)
    if per_point > memory_limit():
        check_memory(
            per_point,
            f"one point at {f_low:g} Hz (a {window_s(settings, f_low):g} s "
            f"window of {settings.window_periods} periods after up to "
            f"{settings.settle_max:g} s of settling)",
            "raise --fmin",
            field="sweep.frequency",
        )
    n_points = n_controllers * len(freqs)
    at_once = min(workers or os.cpu_count() or 1, n_points)
    check_memory(
        n_points * POINT_BYTES + at_once * per_point,
        f"a sweep of {n_points} points ({n_controllers} controllers x "
        f"{len(freqs)} frequencies, {at_once} at once)",
        "give fewer --points or controllers, or fewer --workers",
        field="sweep.frequencies",
    )
