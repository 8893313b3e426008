"""armlib: the thin shared package under the book's notebooks, in four layers.

``models`` (the sympy derivation, the arms, the pendulum, the references), ``laws``
(the control laws and the checks of their proofs), ``sim`` (the simulator) and
``notebook`` (gain-slider panels, glued numbers); each imports only those before it.
The chapters import everything from here.
"""

from .laws import (AdaptivePD, AdaptiveTracking, TwoSpringImpedance, derivative_mismatch, excitation_gram,
                   max_increase, project, self_motion_direction, two_spring_law)
from .models import DampedModel, Pendulum, PlanarArm, Trajectory, TwoLinkArm, damping_regressor, symbolic
from .models.symbolic import (matrix_symbols, pendulum_regressor, planar_dynamics, planar_kinematics,
                              two_link_parameters, two_link_regressor, vector_symbols)
from .notebook import GainPanel, glue_num, log_slider, slider
from .sim import Sensor, SimResult, SimulationError, simulate

__all__ = [
    "symbolic", "planar_kinematics", "planar_dynamics", "two_link_parameters", "two_link_regressor",
    "pendulum_regressor", "matrix_symbols", "vector_symbols",
    "PlanarArm", "TwoLinkArm", "Pendulum", "DampedModel", "damping_regressor", "Trajectory",
    "AdaptiveTracking", "AdaptivePD", "TwoSpringImpedance", "self_motion_direction", "two_spring_law",
    "project", "excitation_gram", "max_increase", "derivative_mismatch",
    "simulate", "SimResult", "SimulationError", "Sensor",
    "GainPanel", "slider", "log_slider", "glue_num",
]
