"""A dynamometer: a speed-imposed shaft (docs/model.md, "The dynamometer").

A bench's second machine holds the shaft at a prescribed speed whatever torque the drive
makes (an infinite inertia on the load side): ``ω_m(t)`` is the profile, ``θ_e`` its
integral (exactly), and the dynamometer absorbs the shaft torque

    T_sh = T_e − B_M ω_m − J_M dω_m/dt

(what a torque transducer between the motor and the dynamometer reads), i.e. the power
``T_sh ω_m``, which the plant's ``E_L`` integral carries: the power balance
``E_in = E_R + E_B + E_L + ΔE_kin + ΔE_mag`` holds as with a load. A speed step gives the
rotor's change of kinetic energy to (or takes it from) the dynamometer at once:
``E_L −= ½ J_M (ω⁺² − ω⁻²)``.

The profile is ``ω(t) = w_j + s_j (t − t_j) + A sin(2π f t + φ)`` on segments ``[t_j,
t_{j+1})``: the steps, ramps and table of a scenario's profile are piecewise linear with
jumps (right-continuous), the sine is carried in closed form. The kernel reads the segments
from rows 2-4 of its ``steps`` table (start times, start values, slopes; rows 0-1 are the
load steps) and the sine from :class:`pmsmlab.plant.records.DynamometerRecord`; the currents
are integrated with the speed and angle known exactly at every instant: by the exact
integrator (``integrator = "exact"``, the default: :func:`pmsmlab.plant.exact_dyno.dyno_interval`,
the rotor-frame closed form for any motor) or by RK4 (:func:`pmsmlab.plant.rk4.rk4_dyno`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba as nb
import numpy as np

from pmsmlab.errors import ParameterError
from pmsmlab.params.validation import finite, non_negative
from pmsmlab.plant.exact_dyno import dyno_interval
from pmsmlab.plant.records import DynamometerRecord, dynamometer_record
from pmsmlab.plant.rk4 import rk4_dyno

#: Rows of the kernel's ``steps`` table that hold the dynamometer's segments.
DYNO_ROWS = (2, 3, 4)


@dataclass(frozen=True)
class Dynamometer:
    """A speed profile imposed on the shaft (mechanical, rad/s).

    Parameters
    ----------
    times : tuple of float
        Segment starts (s), strictly increasing, the first at or before 0.
    values : tuple of float
        The speed at each start (rad/s), the right limit.
    slopes : tuple of float
        The speed's slope over each segment (rad/s²).
    sine : tuple of (float, float, float)
        ``(A, f, φ)``: ``A sin(2π f t + φ)`` added (rad/s, Hz, rad).
    """

    times: tuple[float, ...] = (0.0,)
    values: tuple[float, ...] = (0.0,)
    slopes: tuple[float, ...] = (0.0,)
    sine: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        n = len(self.times)
        if n == 0 or len(self.values) != n or len(self.slopes) != n:
            raise ParameterError("dynamometer", "times, values and slopes must match")
        for name in ("times", "values", "slopes"):
            vals = tuple(finite(f"dynamometer.{name}", v) for v in getattr(self, name))
            object.__setattr__(self, name, vals)
        if any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)):
            raise ParameterError("dynamometer.times", "must increase strictly")
        if self.times[0] > 0.0:
            raise ParameterError("dynamometer.times", "the first segment must start at t <= 0")
        A, f, phi = self.sine
        sine = (
            finite("dynamometer.sine.amplitude", A),
            non_negative("dynamometer.sine.frequency", f),
            finite("dynamometer.sine.phase", phi),
        )
        object.__setattr__(self, "sine", sine)

    @classmethod
    def constant(cls, w: float) -> Dynamometer:
        """The shaft held at ``w`` (rad/s) throughout.

        Parameters
        ----------
        w : float
            Speed (rad/s), finite.
        """
        return cls(values=(finite("dynamometer.speed", w),))

    @classmethod
    def from_parts(
        cls,
        steps: Sequence[tuple[float, float]] = (),
        ramps: Sequence[tuple[float, float, float, float]] = (),
        sine: tuple[float, float, float] | None = None,
        table: tuple[Sequence[float], Sequence[float]] | None = None,
    ) -> Dynamometer:
        """The profile that sums a scenario profile's parts (the forms of ``[speed_ref]``).

        Parameters
        ----------
        steps : sequence of (t, value)
            From ``t`` (s) the step part is ``value`` (rad/s); 0 before the first.
        ramps : sequence of (t_start, t_end, from, to)
            0 before ``t_start``, linear from ``from`` to ``to`` until ``t_end``, then ``to``.
        sine : (A, f, φ), optional
            ``A sin(2π f t + φ)``.
        table : (times, values), optional
            Linear interpolation, held at the ends.
        """
        breaks = {0.0} | {float(t) for t, _ in steps}
        for t0, t1, _, _ in ramps:
            breaks |= {float(t0), float(t1)}
        if table is not None:
            breaks |= {float(t) for t in table[0]}
        times = sorted(breaks)
        return cls(
            times=tuple(times),
            values=tuple(_linear_value(t, steps, ramps, table) for t in times),
            slopes=tuple(_linear_slope(t, ramps, table) for t in times),
            sine=sine if sine is not None else (0.0, 0.0, 0.0),
        )

    def _segments(self, t: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, None)

    def speed(self, t: np.ndarray | float) -> np.ndarray:
        """The imposed speed (rad/s) at ``t`` (s), right-continuous.

        Parameters
        ----------
        t : float or numpy.ndarray
            Time(s) (s).
        """
        t = np.asarray(t, dtype=float)
        j = self._segments(t)
        A, f, phi = self.sine
        tj, wj, sj = (np.asarray(v)[j] for v in (self.times, self.values, self.slopes))
        return wj + sj * (t - tj) + A * np.sin(2.0 * math.pi * f * t + phi)

    def acceleration(self, t: np.ndarray | float) -> np.ndarray:
        """``dω/dt`` (rad/s²) at ``t`` (s), from the right (a step's impulse is not in it).

        Parameters
        ----------
        t : float or numpy.ndarray
            Time(s) (s).
        """
        t = np.asarray(t, dtype=float)
        A, f, phi = self.sine
        w = 2.0 * math.pi * f
        return np.asarray(self.slopes)[self._segments(t)] + A * w * np.cos(w * t + phi)

    def record(self) -> DynamometerRecord:
        """The kernel's record (on, and the sine)."""
        return dynamometer_record(True, *self.sine)

    def table(self, steps: np.ndarray) -> np.ndarray:
        """The kernel's ``steps`` table: the load steps ``steps`` (shape (2, m)) in rows 0-1
        and the segments in rows :data:`DYNO_ROWS` (start times, values, slopes), each row
        padded (+inf times, NaN values, zero slopes) to one width.

        Parameters
        ----------
        steps : numpy.ndarray
            The load's steps (:meth:`pmsmlab.plant.load.LoadTorque.packed`).
        """
        n = len(self.times)
        width = max(steps.shape[1], n + 1)
        out = np.full((5, width), math.nan)
        out[0, :] = math.inf
        out[:2, : steps.shape[1]] = steps
        out[2, :] = math.inf
        out[2, :n] = self.times
        out[3, :n] = self.values
        out[4, :] = 0.0
        out[4, :n] = self.slopes
        return out

    def describe(self) -> dict:
        """JSON-able description."""
        return {
            "times": list(self.times),
            "values": list(self.values),
            "slopes": list(self.slopes),
            "sine": list(self.sine),
        }


def _linear_value(t, steps, ramps, table) -> float:
    """The steps', ramps' and table's sum at ``t`` (s), right-continuous (rad/s)."""
    y = 0.0
    for t_i, v in steps:
        if t >= t_i:
            y = float(v)
    for t0, t1, a, b in ramps:
        if t >= t0:
            y += a + (b - a) * min(1.0, (t - t0) / (t1 - t0))
    if table is not None:
        y += float(np.interp(t, table[0], table[1]))
    return y


def _linear_slope(t, ramps, table) -> float:
    """The ramps' and table's slope (rad/s²) from ``t`` (s) to the next breakpoint."""
    s = 0.0
    for t0, t1, a, b in ramps:
        if t0 <= t < t1:
            s += (b - a) / (t1 - t0)
    if table is not None:
        ts, vs = table
        for i in range(len(ts) - 1):
            if ts[i] <= t < ts[i + 1]:
                s += (vs[i + 1] - vs[i]) / (ts[i + 1] - ts[i])
    return s


def shaft_torque(i_d, i_q, w_m, t, motor_record, mech_record, dyno: Dynamometer) -> np.ndarray:
    """The torque the dynamometer holds (N m) at the samples: ``T_e − B_M ω_m − J_M dω/dt``
    with the kernel's ``T_e = 1.5 (k_e i_q + n_p (L_d − L_q) i_d i_q)``.

    Parameters
    ----------
    i_d, i_q, w_m, t : numpy.ndarray
        Sampled currents (A), speed (rad/s) and times (s).
    motor_record, mech_record : NamedTuple
        The kernel's motor and mechanics records.
    dyno : Dynamometer
        The profile (its right derivative).
    """
    m = motor_record
    T_e = 1.5 * m.k_e * i_q + 1.5 * m.n_p * (m.L_d - m.L_q) * i_d * i_q
    return T_e - mech_record.B_M * w_m - mech_record.J_M * dyno.acceleration(t)


# --- compiled: what the kernel calls --------------------------------------------------------


@nb.njit(cache=True)
def _segment(t, steps):
    """Index of the segment holding ``t`` (right-continuous)."""
    j = np.searchsorted(steps[2], t, side="right") - 1
    return max(j, 0)


@nb.njit(cache=True)
def _linear_speed(t, j, steps):
    return steps[3, j] + steps[4, j] * (t - steps[2, j])


@nb.njit(cache=True)
def _jump(s, t, p, steps):
    """Set the state's speed to the profile's right value at ``t``; the dynamometer gives
    the kinetic energy of a jump (``E_L −= ½ J_M (ω⁺² − ω⁻²)``)."""
    j = _segment(t, steps)
    d = p.dyno
    w = _linear_speed(t, j, steps) + d.A * math.sin(2.0 * math.pi * d.f * t + d.phi)
    w_old = s["w_m"]
    if w != w_old:
        s["E_L"] -= 0.5 * p.mech.J_M * (w * w - w_old * w_old)
        s["w_m"] = w
        s["w_L"] = w


@nb.njit(cache=True)
def integrate_dyno(x, t0, dt, v_alpha, v_beta, p, steps):
    """Integrate the plant over ``[t0, t0+dt]`` (s) at constant αβ voltage (V) on the
    dynamometer, in place: split at the segments' starts, the speed set to the profile at
    each split (and at the end), the currents by the exact integrator
    (``p.solver.exact_dq``: :func:`pmsmlab.plant.exact_dyno.dyno_interval`) or by RK4 of
    ``ceil(span/h_max)`` steps, with the speed and angle exact at every stage.

    Parameters
    ----------
    x : numpy.ndarray
        State record array, advanced in place.
    t0, dt : float
        Interval start and length (s).
    v_alpha, v_beta : float
        Stationary-frame voltage held over the interval (V).
    p : PlantRecord
        Parameters (unpacked).
    steps : numpy.ndarray
        The kernel's table with the segments in rows 2-4 (:meth:`Dynamometer.table`).
    """
    s = x[0]
    h_max = p.solver.h_max
    t = t0
    t_end = t0 + dt
    while t_end - t > 1e-15:
        _jump(s, t, p, steps)
        j = _segment(t, steps)
        t_next = min(t_end, steps[2, j + 1]) if j + 1 < steps.shape[1] else t_end
        span = t_next - t
        if p.solver.exact_dq:
            dyno_interval(s, t, span, v_alpha, v_beta, p, steps[3, j], steps[4, j], steps[2, j])
        else:
            n = max(1, int(math.ceil(span / h_max - 1e-9)))
            rk4_dyno(s, t, span / n, n, v_alpha, v_beta, p, steps[3, j], steps[4, j], steps[2, j])
        t = t_next
    _jump(s, t_end, p, steps)
