"""Frozen, validated parameter dataclasses with the paper's values as defaults."""

from pmsmlab.params.inverter import InverterParams
from pmsmlab.params.mechanics import MechanicsParams
from pmsmlab.params.motor import Motor, MotorParams, SalientMotorParams
from pmsmlab.params.sensors import SensorParams
from pmsmlab.params.simulation import SimulationParams, check_duration
from pmsmlab.params.toml_io import from_mapping, load_toml

__all__ = [
    "InverterParams",
    "MechanicsParams",
    "Motor",
    "MotorParams",
    "SalientMotorParams",
    "SensorParams",
    "SimulationParams",
    "check_duration",
    "from_mapping",
    "load_toml",
]
