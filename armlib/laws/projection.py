"""Parameter projection onto known bounds (Problem 4, eq:p4-projection).

The nominal update ``u = -P Y^T s`` is zeroed in each component where the estimate is on (or beyond)
a bound and ``u`` points out; with ``P`` diagonal, ``a~^T P^-1 (project(u) - u) <= 0`` for every
true ``a`` in the set, all the Lyapunov argument needs.
"""

import numpy as np

from .._checks import positive_scalar, real_array

__all__ = ["project", "check_bounds", "excursion", "stopped", "held"]


def _array(name: str, x, n: int | None) -> np.ndarray:
    arr = real_array(name, x)
    if arr.ndim == 0 and n in (None, 1):
        arr = arr.reshape(1)
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        want = "be a 1-D array" if n is None else f"have shape ({n},) like a_hat"
        raise ValueError(f"{name} must {want}, got shape {arr.shape}")
    return arr


def check_bounds(lower, upper, n: int):
    """``(lower, upper or None)`` as length-n arrays: no NaN, no +inf in lower nor -inf in upper,
    upper >= lower (else a ValueError naming the bad one).

    >>> check_bounds(0.0, None, 1)
    (array([0.]), None)
    """
    out = []
    for name, x, forbidden in (("lower", lower, np.inf), ("upper", upper, -np.inf)):
        arr = None if x is None and name == "upper" else _array(name, x, n)
        if arr is not None and (np.isnan(arr).any() or (arr == forbidden).any()):
            raise ValueError(f"{name} must contain no NaN and no {forbidden}, got {arr}")
        out.append(arr)
    lower, upper = out
    if upper is not None and (upper < lower).any():
        bad = np.flatnonzero(upper < lower)
        raise ValueError(f"upper must be >= lower in every component; in component(s) {bad.tolist()} "
                         f"lower = {lower[bad]}, upper = {upper[bad]}")
    return lower, upper


def excursion(a, lower, upper) -> float:
    """How far ``a`` lies outside [lower, upper] (0 inside): the largest component's distance."""
    out = np.max(lower - a, initial=0.0)
    if upper is not None:
        out = max(out, np.max(a - upper, initial=0.0))
    return float(out)


def stopped(a_hat, u, lower, upper):
    """Where eq:p4-projection stops the update (unchecked): (a^ <= lower and u < 0, a^ >= upper and u > 0)."""
    on_lower = (a_hat <= lower) & (u < 0)
    if upper is None:
        return on_lower, np.zeros_like(on_lower)
    return on_lower, (a_hat >= upper) & (u > 0)


def held(a_hat, u, dt, lower, upper):
    """a^ after ``dt`` of the projected a^' with ``u`` held constant, from a^ in the set (unchecked):
    exactly ``clip(a^ + dt u, lower, upper)``.

    >>> held(np.array([0.5, 2.0]), np.array([-1.0, 1.0]), 1.0, np.zeros(2), None)
    array([0., 3.])
    """
    return np.clip(a_hat + dt * u, lower, np.inf if upper is None else upper)


def project(a_hat, u, lower, upper=None, *, tol=None) -> np.ndarray:
    """The projected update: ``u_i``, or 0 where a^_i is on a bound and u_i points out.

    Parameters
    ----------
    a_hat, u : array_like
        The estimate and the nominal update, of one length p.
    lower, upper : array_like
        The bounds, length p (``lower`` may hold -inf, ``upper`` +inf or be None).
    tol : float, optional
        If given, an ``a_hat`` more than ``tol`` outside the set is refused.

    Returns
    -------
    numpy.ndarray
        The update of eq:p4-projection.

    Raises
    ------
    ValueError
        For shapes that differ, NaN or inf in a_hat or u, bad bounds, or an a_hat beyond ``tol``.

    Examples
    --------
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
    lower, upper = check_bounds(lower, upper, n)
    if tol is not None:
        tol = positive_scalar("tol", tol, allow_zero=True)
        gap = excursion(a_hat, lower, upper)
        if gap > tol:
            raise ValueError(f"a_hat must lie within tol = {tol:.3g} of the admissible set (lower = "
                             f"{lower}, upper = {upper}); a_hat = {a_hat} lies {gap:.3g} outside")
    on_lower, on_upper = stopped(a_hat, u, lower, upper)
    return np.where(on_lower | on_upper, 0.0, u)
