"""Input checks shared by every public function: bad input raises ValueError
naming the argument, never a wrong number."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["real_array", "vector", "positive_vector", "spd_matrix", "positive_scalar", "finite_scalar",
           "flag", "integer", "tolerance", "positive_or_inf", "time_grid", "returned"]


#: what is never a real number here, though numpy would convert some of it (True -> 1.0,
#: "1" -> 1.0, None -> nan) or drop an imaginary part with only a warning
_NOT_REAL = (str, bytes, bool, np.bool_, complex, np.complexfloating)


def _show(x, limit: int = 60) -> str:
    text = repr(x)
    return text if len(text) <= limit else text[:limit - 5] + " ...)"


def _not_real(name, x) -> str:
    return f"{name} must be a real number or an array of real numbers, got {_show(x)}"


def real_array(name: str, x) -> np.ndarray:
    """``x`` as a float array of any shape; strings, None, bools and complex numbers are
    refused with a ValueError that names the argument and shows the value.

    >>> real_array("K_D", [1, 2])
    array([1., 2.])
    >>> real_array("K_D", [1, "a"])
    Traceback (most recent call last):
    ...
    ValueError: K_D must be a real number or an array of real numbers, got [1, 'a']
    """
    if type(x) is np.ndarray and x.dtype.kind == "f":  # the common case, as it is
        return x.astype(float, copy=False)
    if x is None or isinstance(x, _NOT_REAL):
        raise ValueError(_not_real(name, x))
    try:
        arr = np.asarray(x)
    except (TypeError, ValueError) as exc:  # e.g. a ragged nest of lists
        raise ValueError(_not_real(name, x)) from exc
    if arr.dtype.kind == "O":  # numbers numpy does not know (sympy, Fraction) or anything else
        if any(e is None or isinstance(e, _NOT_REAL) for e in arr.flat):
            raise ValueError(_not_real(name, x))
        try:
            arr = arr.astype(float)
        except (TypeError, ValueError) as exc:
            raise ValueError(_not_real(name, x)) from exc
    elif arr.dtype.kind not in "iuf":  # bool, complex, strings, dates, records
        raise ValueError(_not_real(name, x))
    elif isinstance(x, (list, tuple)) and _holds_bool(x):  # [True, 0] is an int array to numpy
        raise ValueError(_not_real(name, x))
    return arr.astype(float, copy=False)


def _holds_bool(x) -> bool:
    """Whether a nest of lists and tuples holds a bool (numpy reads [True, 0.5] as [1.0, 0.5])."""
    return any(isinstance(e, (bool, np.bool_)) or (isinstance(e, (list, tuple)) and _holds_bool(e))
               for e in x)


def vector(name: str, x, n: int | None = None) -> np.ndarray:
    """``x`` as a finite 1-D float array (of length ``n`` if given).

    >>> vector("q", [0.1, 0.2], 2)
    array([0.1, 0.2])
    """
    arr = real_array(name, x)
    if arr.ndim == 0 and n == 1:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name} must have length {n}, got length {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf), got {arr}")
    return arr


def positive_vector(name: str, x, n: int | None = None, *, allow_zero: bool = False) -> np.ndarray:
    """``x`` as a finite 1-D array of positive (or non-negative) entries."""
    arr = vector(name, x, n)
    bad = arr < 0 if allow_zero else arr <= 0
    if np.any(bad):
        which = "non-negative" if allow_zero else "positive"
        raise ValueError(f"every entry of {name} must be {which}, got {arr}")
    return arr


def finite_scalar(name: str, x) -> float:
    """``x`` as a finite float; strings, None, bools, complex numbers and arrays are refused."""
    if type(x) is not float and type(x) is not int:  # (bool is not int here; floats are the common case)
        arr = real_array(name, x)
        if arr.ndim != 0:
            raise ValueError(f"{name} must be a single real number, got an array of shape {arr.shape}")
        x = arr
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    return x


def positive_scalar(name: str, x, *, allow_zero: bool = False) -> float:
    x = finite_scalar(name, x)
    if x < 0 or (x == 0 and not allow_zero):
        which = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{name} must be {which}, got {x}")
    return x


def spd_matrix(name: str, M, n: int, *, allow_semidefinite: bool = False) -> np.ndarray:
    """A gain as an n x n symmetric positive definite matrix.

    A scalar means ``M * I``, a length-n vector a diagonal matrix.

    >>> spd_matrix("K_D", 10.0, 2)
    array([[10.,  0.],
           [ 0., 10.]])
    """
    arr = real_array(name, M)
    if arr.ndim == 0:
        arr = arr * np.eye(n)
    elif arr.ndim == 1:
        if arr.shape[0] != n:
            raise ValueError(f"{name} as a diagonal must have length {n}, got {arr.shape[0]}")
        arr = np.diag(arr)
    if arr.shape != (n, n):
        raise ValueError(f"{name} must be {n} x {n}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf), got\n{arr}")
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(arr).max())):
        raise ValueError(f"{name} must be symmetric, got\n{arr}")
    eig = np.linalg.eigvalsh(arr)
    if eig.min() < 0 or (eig.min() == 0 and not allow_semidefinite) or (
        not allow_semidefinite and eig.min() <= 1e-14 * max(1.0, eig.max())
    ):
        kind = "positive semidefinite" if allow_semidefinite else "positive definite"
        raise ValueError(f"{name} must be {kind}; its eigenvalues are {eig}")
    return arr


def flag(name: str, x) -> bool:
    """``x`` as a bool: only True or False (``bool("no")`` would be True)."""
    if not isinstance(x, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {_show(x)}")
    return bool(x)


def integer(name: str, x, lowest: int, highest: int | None = None) -> int:
    """``x`` as an int in [lowest, highest]; bools and floats are refused.

    >>> integer("n_out", 11, 2)
    11
    """
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {x!r}")
    if x < lowest or (highest is not None and x > highest):
        span = f">= {lowest}" if highest is None else f"in {lowest}..{highest}"
        raise ValueError(f"{name} must be an integer {span}, got {x}")
    return int(x)


def tolerance(name: str, x, *, lowest: float = 0.0, highest: float = 0.1, size: int | None = None):
    """A solver tolerance: a finite scalar (or, with ``size``, a vector of that length)
    with every entry above ``lowest`` (> 0) and at most ``highest``.

    A tolerance above 0.1 lets the solution err by the size of the state
    itself, so it is refused rather than returned as a plausible-looking result.

    >>> tolerance("rtol", 1e-8)
    1e-08
    """
    if size is not None and np.ndim(x) == 1:
        arr = vector(name, x, size)
        bad = np.any(arr <= lowest if lowest == 0 else arr < lowest) or np.any(arr > highest)
    else:
        arr = finite_scalar(name, x)
        bad = (arr <= lowest if lowest == 0 else arr < lowest) or arr > highest
    if bad:
        floor = "> 0" if lowest == 0 else f">= {lowest:.3g}"
        raise ValueError(f"{name} must be {floor} and <= {highest:g}, got {_show(x)}")
    return arr


def positive_or_inf(name: str, x) -> float:
    """A positive number, or ``inf`` for "no limit" (NaN, zero and negatives are refused).

    >>> positive_or_inf("max_step", float("inf"))
    inf
    """
    arr = x if type(x) is float else real_array(name, x)
    if np.ndim(arr) != 0 or not arr > 0:  # (NaN is not > 0)
        raise ValueError(f"{name} must be positive (or inf for no limit), got {_show(x)}")
    return float(arr)


def time_grid(name: str, times, t_final: float, max_points: int) -> np.ndarray:
    """A non-empty, strictly increasing grid of times in [0, t_final] of at most max_points."""
    arr = vector(name, times)
    if arr.shape[0] == 0:
        raise ValueError(f"{name} must hold at least one time, got none")
    if arr.shape[0] > max_points:
        raise ValueError(f"{name} may hold at most {max_points} times, got {arr.shape[0]}")
    if arr[0] < 0 or arr[-1] > t_final or np.any(np.diff(arr) <= 0):
        raise ValueError(f"{name} must increase strictly within [0, t_final = {t_final:g}], "
                         f"got values from {arr.min():g} to {arr.max():g}")
    return arr


def returned(what: str, x, shape: tuple, like: str = "") -> np.ndarray:
    """A value a callable returned, as a finite float array of exactly ``shape``.

    ``what`` says who returned it ("the controller's tau"); ``like`` what fixes the
    shape ("the plant's joints"). A scalar is never broadcast to a vector.

    >>> returned("the controller's tau", 1.0, (2,), "one per joint")
    Traceback (most recent call last):
    ...
    ValueError: the controller's tau must have shape (2,) (one per joint), got a scalar 1.0
    """
    arr = real_array(what, x)
    if arr.shape != shape:
        got = f"a scalar {_show(x)}" if arr.ndim == 0 else f"shape {arr.shape}"
        why = f" ({like})" if like else ""
        raise ValueError(f"{what} must have shape {shape}{why}, got {got}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{what} must be finite, got {arr}")
    return arr
