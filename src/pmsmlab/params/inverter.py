"""Inverter and modulator parameters."""

from __future__ import annotations

import math
from dataclasses import dataclass

from pmsmlab.errors import ParameterError
from pmsmlab.params.validation import check_fields, whole

#: Longest computation delay (periods) the plant's state holds.
MAX_DELAY = 8

#: Largest voltage utilization ``k_u``: ``U_max = (2/√3) V_dc/√3 = 2 V_dc/3``, the hexagon's
#: vertices (six-step).
K_U_MAX = 2.0 / math.sqrt(3.0)


@dataclass(frozen=True)
class InverterParams:
    """Two-level bridge with symmetric SVM (docs/model.md, "Inverter and modulation"
    and "Inverter non-idealities").

    Parameters
    ----------
    V_dc : float
        DC-link voltage (V). Default 540 V puts the ±200 V corner (283 V) inside the linear
        range ``V_dc/√3`` of SVM.
    f_sw : float
        Switching frequency (Hz), one carrier period per control period: ``T_s = 1/f_sw``.
    delay : int
        Computation delay in whole periods ``N_delay`` (0, 1, 2, ...): the voltage computed
        at sample k is applied from sample k + N_delay, turned at the angle advanced by
        ``(N_delay + 0.5) ω_r T_s``; at most :data:`MAX_DELAY`. ``true``/``false`` mean
        1/0 (the earlier boolean).
    dead_time : float
        Dead time ``t_d`` inserted before every turn-on (s), ``0 <= t_d < T_s/4``.
    V_0 : float
        Threshold drop of each conducting device (switch or diode) (V).
    r_on : float
        On-state resistance of each conducting device (Ω).
    k_u : float
        Voltage utilization of the controllers' round voltage limit
        ``U_max = k_u V_dc/√3`` (:attr:`U_max`), in ``(0, 2/√3]``: 1 is the linear range's
        inscribed circle, above it the command overmodulates, ``2/√3`` reaches the
        hexagon's vertices. Default 0.95 (a margin for the current control). The paper's
        runs clip each axis to ±200 V instead and do not read it.
    """

    V_dc: float = 540.0
    f_sw: float = 1000.0
    delay: int = 0
    dead_time: float = 0.0
    V_0: float = 0.0
    r_on: float = 0.0
    k_u: float = 0.95

    def __post_init__(self) -> None:
        check_fields(
            self,
            "inverter",
            {
                "V_dc": "positive",
                "f_sw": "positive",
                "dead_time": "non_negative",
                "V_0": "non_negative",
                "r_on": "non_negative",
                "k_u": "positive",
            },
        )
        if self.k_u > K_U_MAX:
            raise ParameterError(
                "inverter.k_u",
                f"must be <= 2/sqrt(3) = {K_U_MAX:.6f} (the hexagon's vertices), got {self.k_u:g}",
            )
        delay = int(self.delay) if isinstance(self.delay, bool) else self.delay
        object.__setattr__(self, "delay", whole("inverter.delay", delay))
        if self.delay > MAX_DELAY:
            raise ParameterError(
                "inverter.delay", f"must be <= {MAX_DELAY} periods, got {self.delay}"
            )
        if self.dead_time >= 0.25 * self.T_s:
            raise ParameterError(
                "inverter.dead_time",
                f"must be < T_s/4 = {0.25 * self.T_s:g} s, got {self.dead_time:g} s",
            )

    @property
    def T_s(self) -> float:
        """Switching = control period ``1/f_sw`` (s)."""
        return 1.0 / self.f_sw

    @property
    def n_delay(self) -> int:
        """Computation delay in periods (the integer controllers compensate)."""
        return self.delay

    @property
    def ideal(self) -> bool:
        """True without dead time and device drops."""
        return self.dead_time == 0.0 and self.V_0 == 0.0 and self.r_on == 0.0

    @property
    def v_linear_max(self) -> float:
        """Radius of the linear range of SVM, ``V_dc/√3`` (V)."""
        return self.V_dc / math.sqrt(3.0)

    @property
    def U_max(self) -> float:
        """The controllers' round voltage limit ``|v_dq| <= k_u V_dc/√3`` (V)."""
        return self.k_u * self.V_dc / math.sqrt(3.0)
