"""Simulation settings."""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from pmsmlab.errors import ParameterError
from pmsmlab.params.validation import check_fields, positive

MODULATIONS = ("switched", "average")
#: Interval integrators (:mod:`pmsmlab.plant.kernel`, :mod:`pmsmlab.plant.exact`).
INTEGRATORS = ("rk4", "exact")
#: Environment variable that sets the default integrator of every run of the process and
#: its workers (for checking a whole command, e.g. ``pmsmlab reproduce``, with the other
#: integrator: ``PMSMLAB_INTEGRATOR=rk4``); unset: ``"exact"``.
INTEGRATOR_ENV = "PMSMLAB_INTEGRATOR"


def default_integrator() -> str:
    """The default interval integrator: ``$PMSMLAB_INTEGRATOR``, else ``"exact"``."""
    return os.environ.get(INTEGRATOR_ENV, "exact")


@dataclass(frozen=True)
class SimulationParams:
    """How the engine integrates the plant.

    Parameters
    ----------
    modulation : str
        ``"switched"`` (the seven switching intervals of each period) or ``"average"``
        (the period's mean stationary-frame voltage).
    h_max : float
        Largest RK4 sub-step inside a switching interval (s; ``integrator = "rk4"`` only).
        20 µs keeps the error far below 1e-6 of the signal range on the paper's motor (see
        ``tests/plant/test_exactness.py``).
    i_trip : float
        Trip limit on the current magnitude ``sqrt(i_d² + i_q²)`` (A); the run stops there.
    lock_rotor : bool
        Hold ``ω_m`` at its initial value (locked-rotor test; with a two-mass shaft the
        motor side, the load side stays free).
    integrator : str
        ``"exact"`` (closed-form currents and a Gauss collocation of the shaft on every
        plant: :mod:`pmsmlab.plant.exact` for the surface motor on a rigid shaft,
        :mod:`pmsmlab.plant.exact_dq` for a salient motor, a two-mass shaft or the
        dynamometer's imposed speed)
        or ``"rk4"`` (classical RK4 on sub-steps of at most ``h_max``). Default
        ``"exact"``, or the environment variable ``PMSMLAB_INTEGRATOR``.
    """

    modulation: str = "switched"
    h_max: float = 50e-6
    i_trip: float = 200.0
    lock_rotor: bool = False
    integrator: str = field(default_factory=default_integrator)

    def __post_init__(self) -> None:
        if self.modulation not in MODULATIONS:
            raise ParameterError(
                "simulation.modulation",
                f"must be one of {', '.join(MODULATIONS)}, got {self.modulation!r}",
            )
        if self.integrator not in INTEGRATORS:
            raise ParameterError(
                "simulation.integrator",
                f"must be one of {', '.join(INTEGRATORS)}, got {self.integrator!r}",
            )
        check_fields(self, "simulation", {"h_max": "positive", "i_trip": "positive"})
        if not isinstance(self.lock_rotor, bool):
            raise ParameterError(
                "simulation.lock_rotor", f"must be true or false, got {self.lock_rotor!r}"
            )


def check_duration(t_end: float, T_s: float, field: str = "t_end") -> int:
    """Number of control periods in ``t_end``; refuses a ``t_end`` that is not a whole
    number of periods (to 1e-9 of a period) or shorter than one period.

    Parameters
    ----------
    t_end : float
        Simulated time (s).
    T_s : float
        Control period (s).
    field : str
        Name of the field in the error message.
    """
    t_end = positive(field, t_end)
    n = t_end / T_s
    n_round = round(n)
    if n_round < 1 or abs(n - n_round) > 1e-9 * max(1.0, n):
        raise ParameterError(
            field,
            f"must be a whole number of switching periods T_s = {T_s:g} s, "
            f"got {t_end:g} s = {n:g} periods",
        )
    return int(n_round)
