"""Parameter projection onto known bounds (Problem 4, eq:p4-projection).

The nominal adaptation update ``u = -P Y^T s`` is kept component by component,
except where the estimate sits on (or beyond) one of its bounds and ``u`` points
out of the admissible set; that component's update is then zero. With ``P``
diagonal this gives ``a~^T P^-1 (project(u) - u) <= 0`` for every true ``a`` in
the set, which is all the Lyapunov argument needs, and an estimate that starts
in the set cannot leave it.

An estimate *beyond* a bound (a numerical integrator can overshoot by its local
error) counts as *on* the bound: it may move back but never further out.
"""

from __future__ import annotations

import numpy as np

from .._checks import positive_scalar, real_array

__all__ = ["project"]


def _array(name: str, x, n: int | None) -> np.ndarray:
    """``x`` as a 1-D float array (of length n if given; a scalar is length 1).
    NaN and inf are checked by the caller."""
    arr = real_array(name, x)
    if arr.ndim == 0 and n in (None, 1):
        arr = arr.reshape(1)
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        want = "be a 1-D array" if n is None else f"have shape ({n},) like a_hat"
        raise ValueError(f"{name} must {want}, got shape {arr.shape}")
    return arr


def _bound(name: str, x, n: int, forbidden: float) -> np.ndarray:
    """A length-n bound vector: no NaN, and never the infinity on the wrong side."""
    arr = _array(name, x, n)
    if np.isnan(arr).any() or (arr == forbidden).any():
        raise ValueError(f"{name} must contain no NaN and no {forbidden}, got {arr}")
    return arr


def _bounds(lower, upper, n: int):
    """(lower, upper or None) checked: shapes, NaN, upper >= lower."""
    lower = _bound("lower", lower, n, np.inf)
    if upper is None:
        return lower, None
    upper = _bound("upper", upper, n, -np.inf)
    if (upper < lower).any():
        bad = np.flatnonzero(upper < lower)
        raise ValueError(f"upper bound below lower bound in component(s) {bad.tolist()}: "
                         f"lower = {lower[bad]}, upper = {upper[bad]}")
    return lower, upper


def _excursion(a, lower, upper) -> float:
    """How far ``a`` lies outside [lower, upper] (0 inside), the largest component."""
    out = np.max(lower - a, initial=0.0)
    if upper is not None:
        out = max(out, np.max(a - upper, initial=0.0))
    return float(out)


def project(a_hat, u, lower, upper=None, *, tol=None) -> np.ndarray:
    """The projected update: ``u_i``, or 0 where a^_i is on a bound and u_i points out.

    ``lower`` (entries may be ``-inf``) and the optional ``upper`` (entries may
    be ``+inf``) have the length of ``a_hat``; a^_i <= lower_i counts as on the
    lower bound, a^_i >= upper_i as on the upper one. With ``tol`` given, an
    ``a_hat`` more than ``tol`` outside the set is a ``ValueError`` (the default
    ``None`` skips that check, as a solver's trial states may overshoot).

    >>> project([0.0, 1.0, 3.0], [-2.0, -2.0, 1.0], lower=[0.0, 0.0, 3.0])
    array([ 0., -2.,  1.])
    >>> project([0.5], [4.0], lower=[0.0], upper=[0.5])
    array([0.])
    """
    a_hat = _array("a_hat", a_hat, None)
    n = a_hat.shape[0]
    u = _array("u", u, n)
    if not (np.isfinite(a_hat).all() and np.isfinite(u).all()):
        raise ValueError(f"a_hat and u must be finite (no NaN or inf), got a_hat = {a_hat}, u = {u}")
    lower, upper = _bounds(lower, upper, n)
    if tol is not None:
        tol = positive_scalar("tol", tol, allow_zero=True)
        gap = _excursion(a_hat, lower, upper)
        if gap > tol:
            raise ValueError(f"a_hat = {a_hat} lies {gap:.3g} outside the admissible set "
                             f"(lower = {lower}, upper = {upper}), more than tol = {tol:.3g}")
    return _project(a_hat, u, lower, upper)


def _stopped(a_hat, u, lower, upper):
    """Where eq:p4-projection stops the update: (on the lower bound with u pointing
    out, on the upper bound with u pointing out), two boolean arrays."""
    on_lower = (a_hat <= lower) & (u < 0)
    if upper is None:
        return on_lower, np.zeros_like(on_lower)
    return on_lower, (a_hat >= upper) & (u > 0)


def _project(a_hat, u, lower, upper):
    """The law of :func:`project` without the checks, for arrays already checked
    (the controllers check their bounds once and call this in every right-hand side)."""
    on_lower, on_upper = _stopped(a_hat, u, lower, upper)
    return np.where(on_lower | on_upper, 0.0, u)
