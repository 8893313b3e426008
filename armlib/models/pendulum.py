"""The pendulum of Problem 4: J q'' + b q'|q'| + mgl sin q = tau."""

from functools import lru_cache

import numpy as np
import sympy as sp

from . import symbolic
from .arm import _Regressor
from .._checks import derive, positive_scalar, value

__all__ = ["Pendulum"]


@lru_cache(maxsize=None)
def _symbolic_forward():
    Y, a, (q, dq, _, ddqr) = symbolic.pendulum_regressor()
    tau = sp.Symbol("tau", real=True)
    (ddq,) = sp.solve(sp.Eq((Y * a)[0], tau), ddqr)
    return sp.Matrix([ddq]), ([q], [dq], [tau]), tuple(a)


@lru_cache(maxsize=None)
def _numeric():
    Y, _, syms = symbolic.pendulum_regressor()
    ddq, (qs, dqs, taus), par = _symbolic_forward()
    return (sp.lambdify(syms, list(Y), modules="math"),
            sp.lambdify([*qs, *dqs, *taus, *par], ddq[0], modules="math"))


@value
class Pendulum(_Regressor):
    """``J q'' + b q'|q'| + mgl sin q = tau`` with a = [J, b, mgl] (eq:p4-model), an immutable value.

    Parameters
    ----------
    J, b, mgl : float
        Inertia about the pivot (positive), quadratic damping and gravity coefficients (non-negative).

    Raises
    ------
    ValueError
        If a parameter breaks these rules, or a method's q, dq, ... is not one finite real.

    Examples
    --------
    >>> p = Pendulum(J=1.0, b=0.5, mgl=3.0)
    >>> p.Y([np.pi / 2], [2.0], [0.0], [1.0]) @ p.a     # 1 + 0.5 * 4 + 3
    array([6.])
    """

    J: float
    b: float
    mgl: float
    n = 1
    n_params = 3

    def __post_init__(self):
        derive(self, J=positive_scalar("J", self.J), b=positive_scalar("b", self.b, allow_zero=True),
               mgl=positive_scalar("mgl", self.mgl, allow_zero=True), _fn=_numeric())
        derive(self, a=np.array([self.J, self.b, self.mgl]))

    def regressor(self, q, dq, dqr, ddqr) -> np.ndarray:
        """``Y`` unchecked, on float arrays: the simulator's path."""
        return np.array(self._fn[0](q[0], dq[0], dqr[0], ddqr[0])).reshape(1, 3)

    def symbolic_regressor(self):
        """(Y expression, (q, q', q'_r, q''_r) symbols) of eq:p4-Y, for armlib.sim.fused."""
        Y, _, syms = symbolic.pendulum_regressor()
        return Y, tuple([s] for s in syms)

    def symbolic_forward(self):
        """(q'' expression, (q, q', tau) symbols, parameter symbols, their values), for armlib.sim.fused."""
        return (*_symbolic_forward(), (self.J, self.b, self.mgl))

    def forward(self, q, dq, tau) -> np.ndarray:
        """q'' from the model, generated from the same expression as Y; unchecked, the simulator's path."""
        return np.array([self._fn[1](q[0], dq[0], tau[0], self.J, self.b, self.mgl)])
