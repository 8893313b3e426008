"""The control laws, each written once, and the checks of their Lyapunov arguments."""

from .adaptive import AdaptivePD, AdaptiveTracking
from .excitation import excitation_gram
from .impedance import TwoSpringImpedance, self_motion_direction, two_spring_law
from .lyapunov import derivative_mismatch, max_increase
from .projection import project

__all__ = ["AdaptivePD", "AdaptiveTracking", "excitation_gram", "TwoSpringImpedance", "self_motion_direction",
           "two_spring_law", "derivative_mismatch", "max_increase", "project"]
