"""Checks of a Lyapunov argument along a simulated trajectory.

Every chapter proves dV/dt = (a formula) <= 0 and then checks it numerically:
V(t) must not increase beyond solver noise, and the numerical derivative of
V(t) must match the formula evaluated on the same samples.
"""

from __future__ import annotations

import numpy as np

from .._checks import vector

__all__ = ["max_increase", "derivative_mismatch"]


def max_increase(V) -> float:
    """Largest rise of V between consecutive samples (0 if V never increases).

    >>> max_increase([3.0, 2.0, 2.0, 1.0])
    0.0
    """
    V = vector("V", V)
    return float(max(0.0, np.max(np.diff(V)))) if V.size > 1 else 0.0


def derivative_mismatch(t, V, dV_formula) -> tuple[float, float]:
    """(largest |dV/dt numerical - formula|, largest |formula|) on interior samples.

    The numerical derivative is the second-order central difference
    ``numpy.gradient(V, t)``; its error is O(dt^2 * V'''), so use a fine grid.

    >>> t = np.linspace(0, 1, 2001)
    >>> err, scale = derivative_mismatch(t, np.exp(-t), -np.exp(-t))
    >>> err < 1e-6, round(scale, 3)
    (True, 1.0)
    """
    t = vector("t", t)
    V = vector("V", V, t.shape[0])
    f = vector("dV_formula", dV_formula, t.shape[0])
    if t.shape[0] < 3:
        raise ValueError("t needs at least 3 samples")
    num = np.gradient(V, t)
    inner = slice(1, -1)
    return float(np.max(np.abs(num[inner] - f[inner]))), float(np.max(np.abs(f)))
