"""Numerical checks of a Lyapunov argument (eq:p2-dV, eq:p3-dV, eq:p4-dV) along a simulated run."""

import numpy as np

from .._checks import vector

__all__ = ["max_increase", "derivative_mismatch"]


def max_increase(V) -> float:
    """The largest rise of V between consecutive samples, 0 if V never increases.

    Parameters
    ----------
    V : array_like
        Finite samples of V(t) (else ValueError).

    Examples
    --------
    >>> max_increase([3.0, 2.0, 2.5, 1.0])
    0.5
    """
    V = vector("V", V)
    return float(max(0.0, np.max(np.diff(V)))) if V.size > 1 else 0.0


def derivative_mismatch(t, V, dV_formula) -> tuple[float, float]:
    """(largest |dV/dt - formula|, largest |formula|) on the interior samples, with dV/dt the central
    difference ``numpy.gradient(V, t)``, whose error is O(dt^2 V'''): use a fine grid.

    Parameters
    ----------
    t, V, dV_formula : array_like
        Times (at least 3), V(t) and the proof's dV/dt on them; finite, of one length (else ValueError).

    Examples
    --------
    >>> t = np.linspace(0, 1, 2001)
    >>> err, scale = derivative_mismatch(t, np.exp(-t), -np.exp(-t))
    >>> bool(err < 1e-6), round(scale, 3)
    (True, 1.0)
    """
    t = vector("t", t)
    V, f = vector("V", V, t.shape[0]), vector("dV_formula", dV_formula, t.shape[0])
    if t.shape[0] < 3:
        raise ValueError(f"t must hold at least 3 samples, got {t.shape[0]}")
    err = np.gradient(V, t)[1:-1] - f[1:-1]
    return float(np.max(np.abs(err))), float(np.max(np.abs(f)))
