"""The shared lemmas of book/lemmas.md, checked where they are checkable.

lem-skew is an identity: checked with sympy for a generic symmetric H(q) of
three joints, through armlib's own christoffel_C. lem-filter is a bound:
checked along solutions of q~' = -Lambda q~ + s for random SPD Lambda.
"""

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from armlib.models.symbolic import christoffel_C, vector_symbols


def _generic_H(q, n):
    """A symmetric n x n matrix of unknown functions of q."""
    f = {}
    for i in range(n):
        for j in range(i, n):
            f[i, j] = sp.Function(f"H{i + 1}{j + 1}", real=True)(*q)
    return sp.Matrix(n, n, lambda i, j: f[min(i, j), max(i, j)])


def test_skew_symmetry_for_a_generic_symmetric_H():
    n = 3
    q, dq = vector_symbols("q", n), vector_symbols("dq", n)
    H = _generic_H(q, n)
    C = christoffel_C(H, q, dq)
    Hdot = sum((H.diff(q[k]) * dq[k] for k in range(n)), sp.zeros(n, n))
    N = Hdot - 2 * C
    assert (N + N.T).applyfunc(sp.expand) == sp.zeros(n, n)
    assert (Hdot - C - C.T).applyfunc(sp.expand) == sp.zeros(n, n)
    assert N.applyfunc(sp.expand) != sp.zeros(n, n)  # skew, not zero


def test_skew_symmetry_fails_for_another_valid_C():
    """The lemma is about the Christoffel C: another C with the same C q' breaks it."""
    q, dq = vector_symbols("q", 2), vector_symbols("dq", 2)
    H = sp.Matrix([[3 + 2 * sp.cos(q[1]), 1 + sp.cos(q[1])], [1 + sp.cos(q[1]), 1]])
    C = christoffel_C(H, q, dq)
    h = sp.sin(q[1])
    # -h [[2 q2', q2'], [-q1', 0]] q' equals C q', but it is not the Christoffel matrix
    C_other = -h * sp.Matrix([[2 * dq[1], dq[1]], [-dq[0], 0]])
    assert sp.simplify(C * dq - C_other * dq) == sp.zeros(2, 1)
    Hdot = sum((H.diff(q[k]) * dq[k] for k in range(2)), sp.zeros(2, 2))
    N = Hdot - 2 * C_other
    assert sp.simplify(N + N.T) != sp.zeros(2, 2)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_filter_bound(seed):
    rng = np.random.default_rng(seed)
    n = 3
    A = rng.standard_normal((n, n))
    Lam = A @ A.T + 0.5 * np.eye(n)
    lam = np.linalg.eigvalsh(Lam).min()
    w = rng.uniform(0.5, 3.0, n)

    def s(t):
        return np.sin(w * t) * np.exp(-0.2 * t) + 0.3 * np.cos(2 * w * t)

    qt0 = rng.standard_normal(n) * 2
    t = np.linspace(0, 15, 3001)
    sol = solve_ivp(lambda t_, x: -Lam @ x + s(t_), (0, t[-1]), qt0, t_eval=t,
                    rtol=1e-10, atol=1e-12)
    qt = sol.y.T
    s_t = np.array([s(ti) for ti in t])
    sup_s = np.maximum.accumulate(np.linalg.norm(s_t, axis=1))
    bound = np.exp(-lam * t) * np.linalg.norm(qt0) + sup_s / lam
    assert np.all(np.linalg.norm(qt, axis=1) <= bound * (1 + 1e-8) + 1e-10)
    # the bound is not vacuous: somewhere it is within a factor 3 of |q~|
    assert np.min(bound / np.maximum(np.linalg.norm(qt, axis=1), 1e-300)) < 3


def test_filter_with_the_wrong_sign_is_unstable():
    """lemmas.md's closing remark: q~' = +Lambda q~ + s grows even for s = 0."""
    Lam = np.diag([1.0, 2.0])
    sol = solve_ivp(lambda t_, x: Lam @ x, (0, 5), [1e-3, 0.0], rtol=1e-10)
    assert np.linalg.norm(sol.y[:, -1]) > 1e-3 * np.exp(4.9)
