"""The plants of a robustness study: relative parameter ranges, their draws, and the one
function that applies a draw to the nominal motor.

A draw is a set of *factors* relative to the design (nominal) model, one per uncertain
parameter (the uncertainty a drive faces in service):

``R``
    Stator resistance ``R`` (temperature: copper +0.39 %/K).
``L``
    dq inductance ``L_e = L − L_m`` (saturation); ``L`` and ``L_m`` are scaled together so
    that ``L_e`` scales by the factor.
``k_e``
    Torque / back-EMF coefficient (magnet temperature).
``J``
    Inertia (an unknown coupled load).

and a computation delay (0 or 1 period) taken as a grid: every draw is run with each delay.
Draws are a seeded Latin hypercube (:class:`scipy.stats.qmc.LatinHypercube`) over the
ranges, or (``grid=True``) the largest full factorial grid with at most ``draws`` points.
Draw 0 is always the nominal plant (all factors 1), the reference of every band.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from pmsmlab.errors import ParameterError
from pmsmlab.params import InverterParams, MotorParams

#: The uncertain parameters, in the order of the hypercube's columns.
PARAMETERS = ("R", "L", "k_e", "J")
#: The issue's default ranges (relative to the design model).
DEFAULT_RANGES: dict[str, tuple[float, float]] = {
    "R": (0.7, 1.3),
    "L": (0.8, 1.2),
    "k_e": (0.9, 1.1),
    "J": (0.5, 3.0),
}
#: Computation delays (control periods) the inverter model supports today.
DELAYS = (0, 1)


def check_range(name: str, lo: float, hi: float) -> tuple[float, float]:
    """Refuse a relative range that is inverted, not finite or makes the parameter <= 0.

    Parameters
    ----------
    name : str
        Parameter name (one of :data:`PARAMETERS`), used in the message.
    lo, hi : float
        Lower and upper factor (relative to the design model).

    Returns
    -------
    (float, float)
        The range as floats.
    """
    if name not in PARAMETERS:
        raise ParameterError(name, f"unknown parameter (valid: {', '.join(PARAMETERS)})")
    for v in (lo, hi):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ParameterError(name, f"range bounds must be finite numbers, got {v!r}")
    if lo > hi:
        raise ParameterError(name, f"range {lo:g}:{hi:g} is inverted (give low:high)")
    if lo <= 0.0:
        raise ParameterError(
            name,
            f"range {lo:g}:{hi:g} makes the parameter non-physical "
            f"({name} x {lo:g} <= 0); factors must be > 0",
        )
    return float(lo), float(hi)


@dataclass(frozen=True)
class DrawSettings:
    """How the plants are drawn.

    Parameters
    ----------
    draws : int
        Number of drawn plants (besides the nominal draw 0), >= 1.
    seed : int
        Seed of the Latin hypercube (and of the check subset).
    ranges : mapping
        ``{parameter: (lo, hi)}`` factors; parameters not given keep their default range.
    delays : tuple of int
        Computation delays (periods), each run with every draw.
    grid : bool
        A full factorial grid instead of the hypercube.
    """

    draws: int = 1000
    seed: int = 1
    ranges: Mapping[str, tuple[float, float]] = dataclasses.field(
        default_factory=lambda: dict(DEFAULT_RANGES)
    )
    delays: tuple[int, ...] = (0, 1)
    grid: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.draws, bool) or not isinstance(self.draws, int) or self.draws < 1:
            raise ParameterError("draws", f"must be a whole number >= 1, got {self.draws!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError("seed", f"must be a whole number >= 0, got {self.seed!r}")
        full = dict(DEFAULT_RANGES)
        for name, bounds in self.ranges.items():
            lo, hi = bounds
            full[name] = check_range(name, lo, hi)
        object.__setattr__(self, "ranges", full)
        if not self.delays:
            raise ParameterError("delay", "give at least one delay (0 or 1)")
        for d in self.delays:
            if isinstance(d, bool) or d not in DELAYS:
                raise ParameterError(
                    "delay",
                    f"must be 0 or 1 control periods (the inverter model has no longer "
                    f"delay yet), got {d!r}",
                )
        object.__setattr__(self, "delays", tuple(dict.fromkeys(int(d) for d in self.delays)))


def grid_levels(draws: int, n_free: int) -> int:
    """Levels per free parameter of the largest full grid with at most ``draws`` points.

    Parameters
    ----------
    draws : int
        Largest number of grid points.
    n_free : int
        Parameters whose range is not a single value.

    Returns
    -------
    int
        ``L`` with ``L**n_free <= draws`` (at least 1).
    """
    if n_free == 0:
        return 1
    levels = max(1, int(math.floor(draws ** (1.0 / n_free) + 1e-9)))
    while levels**n_free > draws:
        levels -= 1
    return max(1, levels)


def draw_factors(settings: DrawSettings) -> list[dict[str, float]]:
    """The factors of every draw; element 0 is the nominal plant (all 1).

    Parameters
    ----------
    settings : DrawSettings
        Number of draws, seed, ranges, hypercube or grid.

    Returns
    -------
    list of dict
        ``[{"R": f_R, "L": f_L, "k_e": f_ke, "J": f_J}, ...]``, ``1 + n`` entries: ``n =
        settings.draws`` for the hypercube, the grid's size for ``grid=True``.
    """
    lo = np.array([settings.ranges[p][0] for p in PARAMETERS])
    hi = np.array([settings.ranges[p][1] for p in PARAMETERS])
    if settings.grid:
        free = [i for i in range(len(PARAMETERS)) if hi[i] > lo[i]]
        levels = grid_levels(settings.draws, len(free))
        axes = [
            np.linspace(lo[i], hi[i], levels) if i in free else np.array([lo[i]])
            for i in range(len(PARAMETERS))
        ]
        mesh = np.meshgrid(*axes, indexing="ij")
        values = np.stack([m.ravel() for m in mesh], axis=1)
    else:
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=len(PARAMETERS), seed=settings.seed).random(settings.draws)
        values = lo + u * (hi - lo)
    nominal = {p: 1.0 for p in PARAMETERS}
    return [nominal] + [
        {p: float(v) for p, v in zip(PARAMETERS, row, strict=True)} for row in values
    ]


def check_subset(n_draws: int, k: int, seed: int) -> list[int]:
    """A seeded choice of ``k`` of the drawn plants ``1..n_draws`` (sorted).

    Parameters
    ----------
    n_draws : int
        Drawn plants (besides the nominal draw 0).
    k : int
        How many to choose (all if ``k >= n_draws``).
    seed : int
        Seed (the study's).
    """
    k = min(max(int(k), 0), n_draws)
    rng = np.random.default_rng([seed, 11])
    return sorted(int(i) + 1 for i in rng.choice(n_draws, size=k, replace=False))


def perturbed_motor(nominal: MotorParams, factors: Mapping[str, float]) -> MotorParams:
    """The plant's motor: the nominal one with a draw's factors applied.

    This is the only place a draw meets the motor model (module docstring for the meaning
    of each factor); a factor not given is 1.

    Parameters
    ----------
    nominal : MotorParams
        The design model (Table I by default).
    factors : mapping
        ``{"R", "L", "k_e", "J"}`` relative factors.
    """
    f = {p: float(factors.get(p, 1.0)) for p in PARAMETERS}
    unknown = set(factors) - set(PARAMETERS)
    if unknown:
        raise ParameterError(sorted(unknown)[0], f"unknown factor (valid: {', '.join(PARAMETERS)})")
    return dataclasses.replace(
        nominal,
        R=nominal.R * f["R"],
        L=nominal.L * f["L"],
        L_m=nominal.L_m * f["L"],
        k_e=nominal.k_e * f["k_e"],
        J=nominal.J * f["J"],
    )


def delayed_inverter(nominal: InverterParams, delay: int) -> InverterParams:
    """The inverter with ``delay`` periods of computation delay (0 or 1).

    The delay is a property of the implementation the designer knows: controllers are
    designed with this inverter too (only the motor is mismatched).

    Parameters
    ----------
    nominal : InverterParams
        The inverter (V_dc, f_sw).
    delay : int
        Computation delay in control periods.
    """
    if delay not in DELAYS:
        raise ParameterError("delay", f"must be 0 or 1 control periods, got {delay!r}")
    return dataclasses.replace(nominal, delay=bool(delay))
