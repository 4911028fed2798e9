"""Sensor parameters (docs/model.md, "Sensors"; the models are in :mod:`pmsmlab.plant.sensors`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from pmsmlab.errors import ParameterError
from pmsmlab.params.validation import check_fields, whole


@dataclass(frozen=True)
class SensorParams:
    """Encoder, speed filter and current sensing; every default is the ideal sensor.

    Parameters
    ----------
    N_lines : int
        Encoder lines per mechanical revolution, counted in quadrature (``4 N_lines``
        counts); 0 = ideal position and speed.
    tau_w : float
        Time constant of the first-order low-pass on the M-method speed (s); 0 = none.
    adc_bits : int
        Current ADC resolution (bits, 1..32); 0 = no quantization.
    I_range : float
        ADC full scale ``±I_range`` (A).
    sigma_i : float
        Standard deviation of the Gaussian noise on each current sensor (A).
    seed : int
        Seed of the noise generator (>= 0).
    """

    N_lines: int = 0
    tau_w: float = 0.0
    adc_bits: int = 0
    I_range: float = 50.0
    sigma_i: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        check_fields(
            self,
            "sensors",
            {"tau_w": "non_negative", "I_range": "positive", "sigma_i": "non_negative"},
        )
        for name in ("N_lines", "adc_bits", "seed"):
            object.__setattr__(self, name, whole(f"sensors.{name}", getattr(self, name)))
        if self.adc_bits > 32:
            raise ParameterError("sensors.adc_bits", f"must be <= 32, got {self.adc_bits}")

    @property
    def enabled(self) -> bool:
        """True if any sensor differs from the ideal one."""
        return bool(self.N_lines or self.tau_w or self.adc_bits or self.sigma_i)

    def speed_quantum(self, T_s: float) -> float:
        """M-method speed resolution ``2π / (4 N_lines T_s)`` (rad/s); 0 for the ideal
        encoder.

        Parameters
        ----------
        T_s : float
            Sample period (s).
        """
        return 2.0 * math.pi / (4.0 * self.N_lines * T_s) if self.N_lines else 0.0
