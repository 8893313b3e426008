"""Viscous damping in the regressor (Problem 3): Y a = H q''_r + C q'_r + D q'_r + g.

A constant damping matrix D enters the model linearly, so its entries are
extra parameters. ``damping_regressor`` derives, with sympy, the columns
``Y_D(q'_r)`` with ``Y_D d = D q'_r`` as the Jacobian of ``D q'_r`` with
respect to the free entries ``d`` of D; ``DampedModel`` appends them to a
model's regressor, so the adaptive controllers of :mod:`armlib.laws.adaptive` use it
unchanged.

>>> from armlib import TwoLinkArm
>>> model = DampedModel(TwoLinkArm(D=[[2.0, 0.5], [0.5, 1.0]]))
>>> model.n_params, model.a[5:]
(8, array([2. , 0.5, 1. ]))
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

from .._checks import spd_matrix, vector

__all__ = ["damping_regressor", "DampedModel"]

KINDS = ("symmetric", "diagonal")


def _free_entries(n: int, kind: str) -> list[tuple[int, int]]:
    """The (i, j) of D's free entries, in the order of the parameters d: the upper triangle
    row by row (``"symmetric"``) or the diagonal (``"diagonal"``)."""
    return [(i, j) for i in range(n) for j in range(i, n if kind == "symmetric" else i + 1)]


def damping_regressor(n: int, kind: str = "symmetric"):
    """``(Y_D, d, D, dqr)``: the n x p damping columns, their parameters, D and q'_r.

    ``kind="symmetric"``: D = D^T has p = n (n + 1) / 2 free entries, the upper
    triangle row by row (d11, d12, ..., dnn). ``kind="diagonal"``: p = n, the
    entries d11, ..., dnn. ``Y_D`` is ``(D q'_r).jacobian(d)``, checked: it is free
    of d and ``Y_D d - D q'_r`` expands to zero.
    """
    # checked before the cache sees them: an unhashable kind gets a ValueError too
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    if not isinstance(kind, str) or kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    return _damping_regressor(n, kind)


@lru_cache(maxsize=None, typed=True)
def _damping_regressor(n: int, kind: str):
    dqr = sp.Matrix(sp.symbols(f"dqr1:{n + 1}", real=True))
    D = sp.zeros(n, n)
    d = []
    for i, j in _free_entries(n, kind):
        sym = sp.Symbol(f"d{i + 1}{j + 1}", real=True)
        d.append(sym)
        D[i, j] = D[j, i] = sym
    d = sp.Matrix(d)
    Y_D = (D * dqr).jacobian(d)
    if Y_D.free_symbols & set(d) or (Y_D * d - D * dqr).expand() != sp.zeros(n, 1):
        raise AssertionError("D q'_r is not linear in the entries of D")  # pragma: no cover
    return Y_D, d, D, dqr


class DampedModel:
    """``base``'s regressor extended by the damping columns: Y = [Y_base, Y_D(q'_r)].

    ``base`` provides ``n``, ``n_params``, ``a`` and ``regressor(q, dq, dqr, ddqr)``
    (e.g. a ``TwoLinkArm``). ``a`` is ``[base.a, d]`` with d the damping
    parameters of ``base.D`` (zero if the base has none); ``parameters(D)`` gives
    the vector for any other D. A ``"diagonal"`` model cannot represent a D with
    off-diagonal entries: ``parameters`` then raises ValueError.
    """

    def __init__(self, base, kind: str = "symmetric"):
        for attr in ("n", "n_params", "regressor"):
            if not hasattr(base, attr):
                raise ValueError(f"base must provide {attr}, got {base!r}")
        if not isinstance(kind, str) or kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
        self.base = base
        self.kind = kind
        self.n = base.n
        Y_D, d, _, dqr = damping_regressor(self.n, kind)
        self.damping_symbols = tuple(d)
        self.n_damping = len(d)
        self._p0 = int(base.n_params)
        self.n_params = self._p0 + self.n_damping
        self._Y_D = sp.lambdify(list(dqr), Y_D.tolist(), modules="math")

    def parameters(self, D=None) -> np.ndarray:
        """``[base.a, d(D)]``; D defaults to ``base.D`` (zero if absent)."""
        n = self.n
        if D is None:
            D = getattr(self.base, "D", None)
        D = np.zeros((n, n)) if D is None else spd_matrix("D", D, n, allow_semidefinite=True)
        if self.kind == "diagonal" and np.any(D[~np.eye(n, dtype=bool)]):
            raise ValueError(f"a diagonal damping model cannot represent D =\n{D}")
        d = np.array([D[i, j] for i, j in _free_entries(n, self.kind)])
        return np.concatenate((np.asarray(self.base.a, dtype=float), d))

    @property
    def a(self) -> np.ndarray:
        return self.parameters()

    def damping_columns(self, dqr) -> np.ndarray:
        """Y_D(q'_r), n x n_damping, with Y_D d = D q'_r."""
        return np.array(self._Y_D(*dqr), dtype=float)

    def regressor(self, q, dq, dqr, ddqr) -> np.ndarray:
        """Unchecked fast path: [Y_base(q, q', q'_r, q''_r), Y_D(q'_r)]."""
        Y = np.empty((self.n, self.n_params))
        Y[:, :self._p0] = self.base.regressor(q, dq, dqr, ddqr)
        Y[:, self._p0:] = self._Y_D(*dqr)
        return Y

    def Y(self, q, dq, dqr, ddqr) -> np.ndarray:
        """The regressor with its arguments checked."""
        n = self.n
        return self.regressor(vector("q", q, n), vector("dq", dq, n), vector("dqr", dqr, n),
                              vector("ddqr", ddqr, n))

    # -- symbolic form, for the fused closed loop of armlib.sim.fused -----------
    @property
    def symbolic_key(self):
        return (type(self), getattr(self.base, "symbolic_key", type(self.base)), self.n, self.kind)

    def symbolic_regressor(self):
        """(Y expression, (q, q', q'_r, q''_r) symbols): [Y_base, Y_D] on the base's symbols.

        AttributeError if the base has no symbolic regressor (armlib.sim.fused then
        uses the generic loop).
        """
        Y_base, (q, dq, dqr, ddqr) = self.base.symbolic_regressor()
        Y_D, _, _, dqr_D = damping_regressor(self.n, self.kind)
        Y_D = Y_D.xreplace(dict(zip(dqr_D, dqr)))
        return Y_base.row_join(Y_D), (q, dq, dqr, ddqr)

    def __repr__(self):
        return f"DampedModel({self.base!r}, kind={self.kind!r})"
