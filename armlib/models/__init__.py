"""The models: the sympy derivation and the numeric plants generated from it, and the references."""

from . import symbolic
from .arm import PlanarArm, TwoLinkArm
from .damping import DampedModel, damping_regressor
from .pendulum import Pendulum
from .trajectory import Trajectory

__all__ = ["symbolic", "PlanarArm", "TwoLinkArm", "DampedModel", "damping_regressor", "Pendulum",
           "Trajectory"]
