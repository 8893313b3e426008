"""Symbolic derivations, done once with sympy: the single source of every formula.

The book displays these expressions and the numeric models in :mod:`armlib.models.arm`
are generated from them, so no formula is typed twice.

Conventions (book/notation.md): q1 is measured from the +x axis, each later
angle relative to the previous link, gravity acts along -y.

Example
-------
>>> from armlib.models.symbolic import planar_kinematics
>>> kin = planar_kinematics(2)
>>> kin.position[2]          # end of link 2, (x, y)
Matrix([
[l1*cos(q1) + l2*cos(q1 + q2)],
[l1*sin(q1) + l2*sin(q1 + q2)]])
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

__all__ = [
    "planar_kinematics",
    "planar_dynamics",
    "christoffel_C",
    "two_link_parameters",
    "two_link_regressor",
    "pendulum_regressor",
    "linear_regressor",
    "vector_symbols",
    "matrix_symbols",
]


def _check_size(name: str, value) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return value


def vector_symbols(name: str, n: int) -> sp.Matrix:
    """An n x 1 column of real symbols name1, ..., name<n>: a generic vector for an identity.

    >>> vector_symbols("q", 2).T
    Matrix([[q1, q2]])
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a non-empty string, got {name!r}")
    # named one by one: sympy's range syntax would read "x21:3" (name "x2") as the empty range 21..2
    return sp.Matrix([sp.Symbol(f"{name}{i + 1}", real=True) for i in range(_check_size("n", n))])


def matrix_symbols(name: str, rows: int, cols: int | None = None, symmetric: bool = False) -> sp.Matrix:
    """A rows x cols matrix of real symbols name_ij (1-based, as the book writes entries).

    ``cols`` defaults to ``rows``. ``symmetric=True`` (square only) names the
    entries with i <= j and mirrors them. From 10 rows or columns on the
    indices are separated (``name_1,11``), so no two entries share a name.

    >>> matrix_symbols("K", 2, symmetric=True)
    Matrix([
    [K_11, K_12],
    [K_12, K_22]])
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a non-empty string, got {name!r}")
    rows = _check_size("rows", rows)
    cols = rows if cols is None else _check_size("cols", cols)
    if symmetric and rows != cols:
        raise ValueError(f"a symmetric matrix must be square, got {rows} x {cols}")
    sep = "," if max(rows, cols) >= 10 else ""

    def entry(i, j):
        if symmetric:
            i, j = min(i, j), max(i, j)
        return sp.Symbol(f"{name}_{i + 1}{sep}{j + 1}", real=True)

    return sp.Matrix(rows, cols, entry)


@dataclass(frozen=True)
class Kinematics:
    """Symbols and forward kinematics of an n-link planar arm."""

    n: int
    q: sp.Matrix
    dq: sp.Matrix
    l: tuple
    lc: tuple
    m: tuple
    I: tuple
    gravity: sp.Symbol
    phi: tuple  # absolute link angles q1 + ... + qi
    position: dict  # k -> 2x1 position of the end of link k (k = 0 is the base)
    jacobian: dict  # k -> 2xn Jacobian of position[k]
    com: tuple  # 2x1 position of each link's centre of mass


@lru_cache(maxsize=None, typed=True)  # typed: True (== 1) is refused, not served from the cache
def planar_kinematics(n: int) -> Kinematics:
    """Forward kinematics of an n-link planar arm, eq. (eq:fk) of book/notation.md.

    ``position[k] = sum_{j<=k} l_j (cos phi_j, sin phi_j)`` with
    ``phi_j = q_1 + ... + q_j``; ``jacobian[k]`` is its derivative with
    respect to q, obtained with ``sympy.Matrix.jacobian`` (never typed).
    """
    _check_size("n", n)
    q = sp.Matrix(sp.symbols(f"q1:{n + 1}", real=True))
    dq = sp.Matrix(sp.symbols(f"dq1:{n + 1}", real=True))
    pos = dict(positive=True)
    l = sp.symbols(f"l1:{n + 1}", **pos)
    lc = sp.symbols(f"lc1:{n + 1}", **pos)
    m = sp.symbols(f"m1:{n + 1}", **pos)
    I = sp.symbols(f"I1:{n + 1}", **pos)
    g0 = sp.Symbol("g", positive=True)
    phi = tuple(sum(q[:i + 1]) for i in range(n))
    position = {0: sp.zeros(2, 1)}
    com = []
    for i in range(n):
        u = sp.Matrix([sp.cos(phi[i]), sp.sin(phi[i])])
        com.append(position[i] + lc[i] * u)
        position[i + 1] = position[i] + l[i] * u
    jacobian = {k: position[k].jacobian(q) for k in position}
    return Kinematics(n, q, dq, l, lc, m, I, g0, phi, position, jacobian, tuple(com))


def christoffel_C(H: sp.Matrix, q: sp.Matrix, dq: sp.Matrix) -> sp.Matrix:
    """C(q, q') from the Christoffel symbols of H (eq:christoffel).

    ``C_ij = sum_k 1/2 (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i) q'_k``; with this
    choice dH/dt - 2C is skew-symmetric.
    """
    n = H.shape[0]
    C = sp.zeros(n, n)
    for i in range(n):
        for j in range(n):
            C[i, j] = sum(
                sp.Rational(1, 2)
                * (H[i, j].diff(q[k]) + H[i, k].diff(q[j]) - H[j, k].diff(q[i]))
                * dq[k]
                for k in range(n)
            )
    return C


@dataclass(frozen=True)
class Dynamics:
    kin: Kinematics
    H: sp.Matrix
    C: sp.Matrix
    g: sp.Matrix
    kinetic: sp.Expr
    potential: sp.Expr


def _com_jacobian_columns(kin: Kinematics, k: int):
    """Column j of the Jacobian of link k's centre of mass, as {a: r_a}.

    c_k = sum_{a<k} l_a u_a + lc_k u_k with u_a = (cos phi_a, sin phi_a), and
    d phi_a / d q_j = 1 for j <= a, so dc_k/dq_j = sum_{j<=a<=k} r_a u_a^perp
    with r_a = l_a (a < k), r_k = lc_k. (Indices from 0.)
    """
    r = [kin.l[a] for a in range(k)] + [kin.lc[k]]
    return [{a: r[a] for a in range(j, k + 1)} for j in range(kin.n)]


@lru_cache(maxsize=None, typed=True)
def planar_dynamics(n: int) -> Dynamics:
    """H(q), C(q, q'), g(q) of an n-link planar arm in the vertical plane.

    H is assembled from the links' Jacobians (eq:H-jacobians),
    ``H = sum_k m_k Jv_k^T Jv_k + I_k Jw_k^T Jw_k``, with Jv_k the Jacobian of
    link k's centre of mass and Jw_k = [1 ... 1 0 ... 0] its angular-velocity
    row. The columns of Jv_k are sums of the perpendicular unit vectors
    u_a^perp of the links, and u_a^perp . u_b^perp = cos(phi_a - phi_b), which
    gives H in compact form without a trigonometric simplification. C follows
    from the Christoffel symbols and g = dP/dq with P = sum_k m_k g y_ck.
    (tests/test_models.py checks all three against an independent
    Euler-Lagrange derivation and the Jacobians against finite differences.)
    """
    kin = planar_kinematics(n)
    H = sp.zeros(n, n)
    for k in range(n):
        cols = _com_jacobian_columns(kin, k)
        for i in range(n):
            for j in range(n):
                dot = sum(ra * rb * sp.cos(kin.phi[a] - kin.phi[b])
                          for a, ra in cols[i].items() for b, rb in cols[j].items())
                H[i, j] += kin.m[k] * dot + (kin.I[k] if i <= k and j <= k else 0)
    H = H.applyfunc(lambda e: sp.collect(sp.expand(e), [sp.cos(x) for x in kin.q], sp.factor_terms))
    C = christoffel_C(H, kin.q, kin.dq).applyfunc(sp.factor_terms)
    P = sum(kin.m[k] * kin.gravity * kin.com[k][1] for k in range(n))
    g = sp.Matrix([P]).jacobian(kin.q).T
    T = sp.Rational(1, 2) * (kin.dq.T * H * kin.dq)[0, 0]
    return Dynamics(kin, H, C, g, T, P)


def linear_regressor(expr: sp.Matrix, a_defs: dict, eliminate) -> tuple[sp.Matrix, sp.Matrix]:
    """Factor ``expr`` as ``Y a`` for grouped parameters ``a`` (eq:regressor).

    ``a_defs`` maps each grouped-parameter symbol to its definition in physical
    parameters; ``eliminate`` lists as many physical symbols, which are solved
    for and substituted. The result is checked, not trusted: Y must be free of
    every physical symbol and ``expr - Y a`` must simplify to zero.
    """
    a = sp.Matrix(list(a_defs))
    eqs = [sym - d for sym, d in a_defs.items()]
    sols = sp.solve(eqs, list(eliminate), dict=True)
    if len(sols) != 1:
        raise ValueError(f"grouping is not uniquely invertible: {len(sols)} solutions")
    e = expr.subs(sols[0]).applyfunc(lambda x: sp.expand(sp.cancel(x)))
    Y = e.jacobian(a)
    physical = set().union(*(d.free_symbols for d in a_defs.values()))
    left = Y.free_symbols & physical
    if left:
        raise ValueError(f"expr is not linear in the grouped parameters: Y contains {left}")
    if (e - Y * a).applyfunc(sp.expand) != sp.zeros(*e.shape):
        raise ValueError("expr - Y a does not simplify to zero")
    return Y, a


@lru_cache(maxsize=None)
def two_link_parameters():
    """The five grouped parameters of the problem set, as (symbols, definitions)."""
    d = planar_dynamics(2)
    k = d.kin
    m1, m2 = k.m
    l1, _ = k.l
    lc1, lc2 = k.lc
    I1, I2 = k.I
    g0 = k.gravity
    a = sp.symbols("a1:6", real=True)
    defs = {
        a[0]: m1 * lc1**2 + m2 * l1**2 + I1,
        a[1]: m2 * lc2**2 + I2,
        a[2]: m2 * l1 * lc2,
        a[3]: (m1 * lc1 + m2 * l1) * g0,
        a[4]: m2 * lc2 * g0,
    }
    return a, defs, (I1, I2, lc2, lc1, g0)


@lru_cache(maxsize=None)
def two_link_regressor():
    """Y(q, q', q'_r, q''_r) with Y a = H q''_r + C q'_r + g (eq:regressor).

    Returns ``(Y, a, dqr, ddqr)``: the 2 x 5 regressor, the symbols a1..a5 and
    the symbols of q'_r and q''_r.
    """
    d = planar_dynamics(2)
    dqr = sp.Matrix(sp.symbols("dqr1:3", real=True))
    ddqr = sp.Matrix(sp.symbols("ddqr1:3", real=True))
    expr = d.H * ddqr + d.C * dqr + d.g
    a, defs, eliminate = two_link_parameters()
    Y, a_vec = linear_regressor(expr, defs, eliminate)
    return Y, a_vec, dqr, ddqr


@lru_cache(maxsize=None)
def pendulum_regressor():
    """Pendulum J q'' + b q'|q'| + mgl sin q = tau: Y = [q''_r, q'|q'|, sin q].

    Returns ``(Y, a, symbols)`` with ``symbols = (q, dq, dqr, ddqr)``; Y is
    obtained as the Jacobian of J q''_r + b q'|q'| + mgl sin q in (J, b, mgl).
    """
    q, dq, dqr, ddqr = sp.symbols("q dq dqr ddqr", real=True)
    J, b, mgl = sp.symbols("J b mgl", positive=True)
    expr = sp.Matrix([J * ddqr + b * dq * sp.Abs(dq) + mgl * sp.sin(q)])
    a = sp.Matrix([J, b, mgl])
    Y = expr.jacobian(a)
    return Y, a, (q, dq, dqr, ddqr)
