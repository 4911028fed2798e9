"""Mechanics: a rigid shaft (the paper) or two masses on an elastic shaft (docs/model.md)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from pmsmlab.errors import ParameterError
from pmsmlab.params.validation import finite, non_negative


@dataclass(frozen=True)
class MechanicsParams:
    """The shaft between the motor (inertia ``J``, friction ``B_m`` of the motor
    parameters) and the load (docs/model.md, "Two-mass mechanics")::

        J_M dω_M/dt = T_e − T_sh − B_M ω_M
        J_L dω_L/dt = T_sh − T_L − B_L ω_L
        T_sh = K_sh (θ_M − θ_L) + D_sh (ω_M − ω_L)

    ``K_sh = inf`` (the default) is the rigid shaft: one inertia ``J + J_L`` with friction
    ``B_m + B_L``, the load on it, exactly the paper's model when ``J_L = B_L = 0``.

    Parameters
    ----------
    J_L : float
        Load-side inertia (kg m²), >= 0; > 0 with a finite ``K_sh``.
    B_L : float
        Load-side viscous friction (N m s/rad), >= 0.
    K_sh : float
        Shaft stiffness (N m/rad), > 0, or ``inf`` for a rigid shaft.
    D_sh : float
        Shaft damping (N m s/rad), >= 0.
    """

    J_L: float = 0.0
    B_L: float = 0.0
    K_sh: float = math.inf
    D_sh: float = 0.0

    def __post_init__(self) -> None:
        for name in ("J_L", "B_L", "D_sh"):
            object.__setattr__(self, name, non_negative(f"mechanics.{name}", getattr(self, name)))
        K = self.K_sh
        if isinstance(K, bool) or not isinstance(K, int | float) or math.isnan(K):
            raise ParameterError("mechanics.K_sh", f"must be a number, got {K!r}")
        K = float(K)
        if K <= 0.0:
            raise ParameterError(
                "mechanics.K_sh", f"must be > 0 (or inf for a rigid shaft), got {K:g}"
            )
        object.__setattr__(self, "K_sh", K)
        if math.isfinite(K) and self.J_L <= 0.0:
            raise ParameterError(
                "mechanics.J_L",
                f"must be > 0 with an elastic shaft (K_sh = {K:g} N m/rad), got {self.J_L:g}",
            )
        finite("mechanics.D_sh", self.D_sh)

    def rigid_equivalent(self, motor: Any) -> Any:
        """The motor with the load side lumped in, ``J + J_L`` and ``B_m + B_L``: the
        model a controller for this drive is designed on (the controllers see one
        inertia), and exactly the plant of a rigid shaft.

        Parameters
        ----------
        motor : Motor
            Either motor form (motor-side ``J`` and ``B_m``).
        """
        if self.J_L == 0.0 and self.B_L == 0.0:
            return motor
        return dataclasses.replace(motor, J=motor.J + self.J_L, B_m=motor.B_m + self.B_L)

    @property
    def two_mass(self) -> bool:
        """True for an elastic shaft (finite ``K_sh``)."""
        return math.isfinite(self.K_sh)

    def resonances(self, J_M: float) -> tuple[float, float]:
        """Undamped anti-resonance ``sqrt(K_sh/J_L)`` and resonance
        ``sqrt(K_sh (J_M + J_L)/(J_M J_L))`` (rad/s) of the shaft (docs/model.md, "Two-mass
        mechanics").

        Parameters
        ----------
        J_M : float
            Motor-side inertia (kg m²).
        """
        K, J_L = self.K_sh, self.J_L
        return math.sqrt(K / J_L), math.sqrt(K * (J_M + J_L) / (J_M * J_L))
