"""The one closed-loop simulator: plant, controller and reference integrated together."""

from .sampled import Sensor
from .simulate import SimResult, SimulationError, simulate

__all__ = ["Sensor", "SimResult", "SimulationError", "simulate"]
