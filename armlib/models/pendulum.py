"""The pendulum of Problem 4: J q'' + b q'|q'| + mgl sin q = tau."""

from __future__ import annotations

from functools import lru_cache
import math

import numpy as np
import sympy as sp

from . import symbolic
from .._checks import positive_scalar, vector

__all__ = ["Pendulum"]


@lru_cache(maxsize=None)
def _regressor():
    Y, _, syms = symbolic.pendulum_regressor()
    return sp.lambdify(syms, list(Y), modules="math")


@lru_cache(maxsize=None)
def _symbolic_forward():
    """q'' solved by sympy from the model Y a = tau, with q''_r taken as q''."""
    Y, a, (q, dq, _, ddqr) = symbolic.pendulum_regressor()
    tau = sp.Symbol("tau", real=True)
    (ddq,) = sp.solve(sp.Eq((Y * a)[0], tau), ddqr)
    return sp.Matrix([ddq]), ([q], [dq], [tau]), tuple(a)


@lru_cache(maxsize=None)
def _forward():
    ddq, (qs, dqs, taus), par = _symbolic_forward()
    return sp.lambdify([*qs, *dqs, *taus, *par], ddq[0], modules="math")


class Pendulum:
    """J q'' + b q'|q'| + mgl sin q = tau with a = [J, b, mgl] (eq:pendulum).

    ``Y(q, dq, dqr, ddqr) = [q''_r, q'|q'|, sin q]`` (1 x 3), so that
    ``Y a = J q''_r + b q'|q'| + mgl sin q``. ``b`` may be zero.

    >>> p = Pendulum(J=1.0, b=0.5, mgl=3.0)
    >>> p.Y([np.pi / 2], [2.0], [0.0], [1.0]) @ p.a     # 1 + 0.5 * 4 + 3
    array([6.])
    """

    n = 1
    n_params = 3

    def __init__(self, J: float, b: float, mgl: float):
        self.J = positive_scalar("J", J)
        self.b = positive_scalar("b", b, allow_zero=True)
        self.mgl = positive_scalar("mgl", mgl, allow_zero=True)
        self.a = np.array([self.J, self.b, self.mgl])
        self._Y = _regressor()
        self._fwd = _forward()

    def Y(self, q, dq, dqr, ddqr) -> np.ndarray:
        """1 x 3 regressor, arguments checked (each a scalar or length-1 array)."""
        args = [vector(nm, v, 1)[0] for nm, v in zip(("q", "dq", "dqr", "ddqr"), (q, dq, dqr, ddqr))]
        return np.array(self._Y(*args)).reshape(1, 3)

    def regressor(self, q, dq, dqr, ddqr) -> np.ndarray:
        return np.array(self._Y(q[0], dq[0], dqr[0], ddqr[0])).reshape(1, 3)

    def symbolic_regressor(self):
        """(Y expression, (q, q', q'_r, q''_r) symbols): the regressor for armlib.sim.fused."""
        Y, _, syms = symbolic.pendulum_regressor()
        return Y, tuple([s] for s in syms)

    def symbolic_forward(self):
        """(q'' expression, (q, q', tau) symbols, parameter symbols, values) for armlib.sim.fused."""
        return (*_symbolic_forward(), (self.J, self.b, self.mgl))

    def H(self, q) -> np.ndarray:
        return np.array([[self.J]])

    def forward(self, q, dq, tau) -> np.ndarray:
        """q'' from the model, generated from the same expression as Y (unchecked fast path)."""
        return np.array([self._fwd(q[0], dq[0], tau[0], self.J, self.b, self.mgl)])

    def energy(self, q, dq) -> float:
        """1/2 J q'^2 + mgl (1 - cos q); dissipated by b q'|q'| at rate b |q'|^3."""
        q, dq = vector("q", q, 1)[0], vector("dq", dq, 1)[0]
        return 0.5 * self.J * dq**2 + self.mgl * (1 - math.cos(q))

    def __repr__(self):
        return f"Pendulum(J={self.J}, b={self.b}, mgl={self.mgl})"
