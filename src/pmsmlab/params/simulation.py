"""Simulation settings."""

from __future__ import annotations

from dataclasses import dataclass

from pmsmlab.errors import ParameterError
from pmsmlab.params.validation import check_fields

MODULATIONS = ("switched", "average")


@dataclass(frozen=True)
class SimulationParams:
    """How the engine integrates the plant.

    Parameters
    ----------
    modulation : str
        ``"switched"`` (the seven switching intervals of each period) or ``"average"``
        (the period's mean stationary-frame voltage).
    h_max : float
        Largest RK4 sub-step inside a switching interval (s). 20 µs keeps the error far
        below 1e-6 of the signal range on the paper's motor (see ``tests/test_exactness.py``).
    i_trip : float
        Trip limit on the current magnitude ``sqrt(i_d² + i_q²)`` (A); the run stops there.
    lock_rotor : bool
        Hold ``ω_m`` at its initial value (locked-rotor test; with a two-mass shaft the
        motor side, the load side stays free).
    """

    modulation: str = "switched"
    h_max: float = 50e-6
    i_trip: float = 200.0
    lock_rotor: bool = False

    def __post_init__(self) -> None:
        if self.modulation not in MODULATIONS:
            raise ParameterError(
                "simulation.modulation",
                f"must be one of {', '.join(MODULATIONS)}, got {self.modulation!r}",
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
    from pmsmlab.params.validation import positive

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
