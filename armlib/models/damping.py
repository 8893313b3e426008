"""Viscous damping in the regressor (Problem 3): D's free entries d are parameters, Y_D(q'_r) d = D q'_r."""

from functools import lru_cache

import numpy as np
import sympy as sp

from .arm import _Regressor
from .._checks import derive, integer, spd_matrix, value

__all__ = ["damping_regressor", "DampedModel"]

KINDS = ("symmetric", "diagonal")


def _free_entries(n: int, kind: str) -> list[tuple[int, int]]:
    return [(i, j) for i in range(n) for j in range(i, n if kind == "symmetric" else i + 1)]


def damping_regressor(n: int, kind: str = "symmetric"):
    """The damping columns Y_D(q'_r) = (D q'_r).jacobian(d) of eq:p3-regressor.

    Parameters
    ----------
    n : int
        The number of joints, at least 1.
    kind : {"symmetric", "diagonal"}
        D = D^T, d its upper triangle row by row (p = n (n + 1) / 2), or diagonal (p = n).

    Returns
    -------
    Y_D, d, D, dqr : sympy.ImmutableMatrix
        n x p, p x 1, n x n, n x 1.

    Raises
    ------
    ValueError
        If n or kind breaks those rules.
    """
    if not isinstance(kind, str) or kind not in KINDS:  # checked before the cache sees it
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    return _damping_regressor(integer("n", n, 1), kind)


@lru_cache(maxsize=None)
def _damping_regressor(n: int, kind: str):
    dqr = sp.Matrix(sp.symbols(f"dqr1:{n + 1}", real=True))
    D = sp.zeros(n, n)
    for i, j in _free_entries(n, kind):
        D[i, j] = D[j, i] = sp.Symbol(f"d{i + 1}{j + 1}", real=True)
    d = sp.Matrix([D[i, j] for i, j in _free_entries(n, kind)])
    Y_D = (D * dqr).jacobian(d)
    return Y_D.as_immutable(), d.as_immutable(), D.as_immutable(), dqr.as_immutable()


@value
class DampedModel(_Regressor):
    """``base``'s regressor extended by the damping columns, Y = [Y_base, Y_D(q'_r)] (eq:p3-regressor).

    Parameters
    ----------
    base : model
        Provides ``n``, ``n_params``, ``a`` and ``regressor(q, dq, dqr, ddqr)``, e.g. a TwoLinkArm.
    kind : {"symmetric", "diagonal"}
        The damping matrices it represents, as for damping_regressor.

    Raises
    ------
    ValueError
        If base lacks one of those, or kind is not one of KINDS.

    Examples
    --------
    >>> from armlib import TwoLinkArm
    >>> DampedModel(TwoLinkArm(D=[[2.0, 0.5], [0.5, 1.0]])).a[5:]
    array([2. , 0.5, 1. ])
    """

    base: object
    kind: str = "symmetric"

    def __post_init__(self):
        for attr in ("n", "n_params", "regressor"):
            if not hasattr(self.base, attr):
                raise ValueError(f"base must provide {attr}, got {self.base!r}")
        Y_D, d, _, dqr = damping_regressor(self.base.n, self.kind)
        p0 = int(self.base.n_params)
        derive(self, n=self.base.n, _p0=p0, n_params=p0 + len(d),
               _Y_D=sp.lambdify(list(dqr), Y_D.tolist(), modules="math"))

    def parameters(self, D=None) -> np.ndarray:
        """[base.a, d(D)] for a damping matrix D (default ``base.D``, or zero), checked against kind."""
        n = self.n
        D = getattr(self.base, "D", None) if D is None else D
        D = np.zeros((n, n)) if D is None else spd_matrix("D", D, n, allow_semidefinite=True)
        if self.kind == "diagonal" and np.any(D[~np.eye(n, dtype=bool)]):
            raise ValueError(f"D must be diagonal for a diagonal damping model, got\n{D}")
        d = [D[i, j] for i, j in _free_entries(n, self.kind)]
        return np.concatenate((np.asarray(self.base.a, dtype=float), d))

    @property
    def a(self) -> np.ndarray:
        """``parameters()``: [base.a, d] with the damping of ``base.D``."""
        return self.parameters()

    def regressor(self, q, dq, dqr, ddqr) -> np.ndarray:
        """``Y`` unchecked, on float arrays: the simulator's path."""
        Y = np.empty((self.n, self.n_params))
        Y[:, :self._p0] = self.base.regressor(q, dq, dqr, ddqr)
        Y[:, self._p0:] = self._Y_D(*dqr)
        return Y

    @property
    def symbolic_key(self):
        """What the fused code of armlib.sim.fused depends on: the classes, n and kind."""
        return (type(self), getattr(self.base, "symbolic_key", type(self.base)), self.n, self.kind)

    def symbolic_regressor(self):
        """(Y expression, (q, q', q'_r, q''_r) symbols) of [Y_base, Y_D], for armlib.sim.fused."""
        Y_base, (q, dq, dqr, ddqr) = self.base.symbolic_regressor()
        Y_D, _, _, dqr_D = damping_regressor(self.n, self.kind)
        return Y_base.row_join(Y_D.xreplace(dict(zip(dqr_D, dqr)))), (q, dq, dqr, ddqr)
