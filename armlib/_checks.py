"""The validators, shared by every layer, and the mark of an immutable value. A validator takes an
argument's name and value, and returns the value checked, or raises a ValueError that names the argument,
states the rule it enforces and shows the value that broke it."""

import dataclasses
import functools
import math
import reprlib

import numpy as np


def real_array(name: str, x) -> np.ndarray:
    """``x`` as a float array of any shape; None, strings, bools and complex numbers are refused."""
    if type(x) is np.ndarray and x.dtype.kind in "iuf":  # the common case, as it is
        return x.astype(float, copy=False)
    error = ValueError(f"{name} must be a real number or an array of real numbers, got {reprlib.repr(x)}")
    try:
        arr = np.asarray(x, dtype=object)  # every entry as it is: sympy numbers, Fractions, bools, ...
    except ValueError as exc:  # a ragged nest of arrays
        raise error from exc
    if any(e is None or isinstance(e, (str, bytes, bool, complex))
           or (isinstance(e, (np.generic, np.ndarray)) and e.dtype.kind not in "iuf") for e in arr.flat):
        raise error
    try:
        return arr.astype(float)
    except (TypeError, ValueError) as exc:  # a ragged nest of lists, a sympy symbol, a dict
        raise error from exc


def vector(name: str, x, n: int | None = None) -> np.ndarray:
    """``x`` as a finite 1-D float array (of length ``n`` if given; a scalar when n = 1)."""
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
    """``x`` as a finite 1-D array of positive (or, with ``allow_zero``, non-negative) entries."""
    arr = vector(name, x, n)
    if np.any(arr < 0 if allow_zero else arr <= 0):
        raise ValueError(f"every entry of {name} must be {'non-negative' if allow_zero else 'positive'}, "
                         f"got {arr}")
    return arr


def finite_scalar(name: str, x) -> float:
    """``x`` as a finite float; None, strings, bools, complex numbers and arrays are refused."""
    if not (isinstance(x, float) or type(x) is int):  # floats and ints are the common case
        arr = real_array(name, x)
        if arr.ndim != 0:
            raise ValueError(f"{name} must be a single real number, got an array of shape {arr.shape}")
        x = arr
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    return x


def positive_scalar(name: str, x, *, allow_zero: bool = False) -> float:
    """``x`` as a finite float > 0 (or >= 0 with ``allow_zero``)."""
    x = finite_scalar(name, x)
    if x < 0 or (x == 0 and not allow_zero):
        raise ValueError(f"{name} must be {'non-negative' if allow_zero else 'positive'}, got {x}")
    return x


def spd_matrix(name: str, M, n: int, *, allow_semidefinite: bool = False) -> np.ndarray:
    """A gain as an n x n symmetric positive definite (or semidefinite) matrix; a scalar means ``M * I``,
    a length-n vector a diagonal matrix."""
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
    tol = 1e-14 * max(1.0, np.abs(eig).max())
    if eig.min() < -tol if allow_semidefinite else eig.min() <= tol:
        rule = f">= -{tol:.3g}" if allow_semidefinite else f"> {tol:.3g}"
        raise ValueError(f"{name} must be positive {'semi' if allow_semidefinite else ''}definite, every "
                         f"eigenvalue {rule} (1e-14 x max(1, |largest|)); its eigenvalues are {eig}")
    return arr


def flag(name: str, x) -> bool:
    """``x`` as a bool: only True or False (``bool("no")`` would be True)."""
    if not isinstance(x, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {reprlib.repr(x)}")
    return bool(x)


def integer(name: str, x, lowest: int, highest: int | None = None) -> int:
    """``x`` as an int in [lowest, highest]; bools and floats are refused."""
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {reprlib.repr(x)}")
    if x < lowest or (highest is not None and x > highest):
        span = f">= {lowest}" if highest is None else f"in {lowest}..{highest}"
        raise ValueError(f"{name} must be an integer {span}, got {x}")
    return int(x)


def tolerance(name: str, x, *, lowest: float = 0.0, highest: float = 0.1, size: int | None = None):
    """A solver tolerance in (lowest, highest]: a scalar, or with ``size`` also a vector of that length."""
    arr = vector(name, x, size) if size is not None and np.ndim(x) == 1 else finite_scalar(name, x)
    if np.any(arr <= lowest if lowest == 0 else arr < lowest) or np.any(arr > highest):
        floor = "> 0" if lowest == 0 else f">= {lowest:.3g}"
        raise ValueError(f"{name} must be {floor} and <= {highest:g}, got {reprlib.repr(x)}")
    return arr


def positive_or_inf(name: str, x) -> float:
    """A positive number, or ``inf`` for "no limit" (NaN, zero and negatives are refused)."""
    arr = x if type(x) is float else real_array(name, x)
    if np.ndim(arr) != 0 or not arr > 0:  # (NaN is not > 0)
        raise ValueError(f"{name} must be positive (or inf for no limit), got {reprlib.repr(x)}")
    return float(arr)


def time_grid(name: str, times, t_final: float, max_points: int) -> np.ndarray:
    """A strictly increasing grid of 1 to ``max_points`` times in [0, t_final] (4 ulp over reads as it)."""
    arr = vector(name, times)
    if not 1 <= arr.shape[0] <= max_points:
        raise ValueError(f"{name} must hold 1 to {max_points} times, got {arr.shape[0]}")
    if t_final < arr[-1] <= t_final + 4 * np.spacing(t_final):
        arr = np.concatenate((arr[:-1], [t_final]))
    rule = f"{name} must increase strictly within [0, t_final = {t_final!r}]"
    if arr[0] < 0 or arr[-1] > t_final:
        raise ValueError(f"{rule}, but it runs from {float(arr[0])!r} to {float(arr[-1])!r}")
    back = np.flatnonzero(np.diff(arr) <= 0)
    if back.size:
        i = back[0] + 1
        raise ValueError(f"{rule}, but {name}[{i}] = {float(arr[i])!r} follows {float(arr[i - 1])!r}")
    return arr


def returned(what: str, x, shape: tuple, like: str = "") -> np.ndarray:
    """``what`` a callable returned as a finite float array of exactly ``shape``; ``like`` says why."""
    arr = real_array(what, x)
    if arr.shape != shape:
        got = f"a scalar {reprlib.repr(x)}" if arr.ndim == 0 else f"shape {arr.shape}"
        raise ValueError(f"{what} must have shape {shape}{f' ({like})' if like else ''}, got {got}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{what} must be finite, got {arr}")
    return arr


def value(cls):
    """Class decorator: ``cls`` becomes an immutable value, a frozen dataclass whose ``__post_init__``
    checks the arguments and sets what it derives with :func:`derive`; it pickles as its arguments."""
    cls = dataclasses.dataclass(frozen=True, eq=False, repr="__repr__" not in cls.__dict__)(cls)
    cls.__setattr__ = cls.__delattr__ = _refuse
    cls.__reduce__ = lambda self: (functools.partial(type(self), **_arguments(self)), ())
    return cls


def readonly(arr, dtype=None):
    """A read-only copy of the array ``arr`` (anything else as it is): no entry can change under a check."""
    if not isinstance(arr, np.ndarray):
        return arr
    arr = np.array(arr, dtype=dtype)
    arr.flags.writeable = False
    return arr


def derive(obj, **attrs) -> None:
    """Set ``attrs`` on a value in its ``__post_init__``, arrays as read-only float copies."""
    for name, v in attrs.items():
        object.__setattr__(obj, name, readonly(v, float))


def _arguments(obj) -> dict:
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj) if f.init}


def _refuse(self, name, *_):
    args = list(_arguments(self))
    raise dataclasses.FrozenInstanceError(
        f"{type(self).__name__} is immutable, so {name} cannot change: make a new one, for example "
        f"dataclasses.replace(obj, {name if name in args else args[0]}=...), which checks it")
