"""The sympy derivations, cached, the one source of every formula the book shows and runs (book/notation.md:
q1 from the +x axis, each later angle relative to the previous link, gravity along -y)."""

from collections import namedtuple
from functools import lru_cache
from types import MappingProxyType

import sympy as sp

from .._checks import integer

__all__ = ["planar_kinematics", "planar_dynamics", "christoffel_C", "two_link_parameters",
           "two_link_regressor", "pendulum_regressor", "vector_symbols", "matrix_symbols"]

Kinematics = namedtuple("Kinematics", "n q dq l lc m I gravity phi position jacobian com")
Dynamics = namedtuple("Dynamics", "kin H C g kinetic potential")


def _name(name) -> str:
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a non-empty string, got {name!r}")
    return name


def vector_symbols(name: str, n: int) -> sp.Matrix:
    """An n x 1 column of real symbols name1, ..., name<n>.

    Parameters
    ----------
    name : str
        The prefix, non-empty.
    n : int
        The length, at least 1.

    Returns
    -------
    sympy.Matrix

    Raises
    ------
    ValueError
        If name or n breaks its rule.
    """
    # one by one: sympy's range syntax would read "x21:3" (name "x2") as the empty range 21..2
    return sp.Matrix([sp.Symbol(f"{_name(name)}{i + 1}", real=True) for i in range(integer("n", n, 1))])


def matrix_symbols(name: str, rows: int, cols: int | None = None, symmetric: bool = False) -> sp.Matrix:
    """A rows x cols matrix of real symbols name_ij, indexed from 1.

    Parameters
    ----------
    name : str
        The prefix, non-empty.
    rows, cols : int
        The shape, at least 1 (``cols`` defaults to ``rows``); from 10 on, entries read ``name_1,11``.
    symmetric : bool
        Mirror the entries with i <= j (square only).

    Returns
    -------
    sympy.Matrix

    Raises
    ------
    ValueError
        If an argument breaks its rule.
    """
    name, rows = _name(name), integer("rows", rows, 1)
    cols = rows if cols is None else integer("cols", cols, 1)
    if symmetric and rows != cols:
        raise ValueError(f"a symmetric matrix must be square, got {rows} x {cols}")
    sep = "," if max(rows, cols) >= 10 else ""

    def entry(i, j):
        i, j = (min(i, j), max(i, j)) if symmetric else (i, j)
        return sp.Symbol(f"{name}_{i + 1}{sep}{j + 1}", real=True)

    return sp.Matrix(rows, cols, entry)


@lru_cache(maxsize=None, typed=True)  # typed: True (== 1) is refused, not served from the cache
def planar_kinematics(n: int) -> Kinematics:
    """Forward kinematics of an n-link planar arm and its Jacobian, ``phi_j = q_1 + ... + q_j``.

    Parameters
    ----------
    n : int
        The number of links, at least 1.

    Returns
    -------
    Kinematics
        Symbols (lc: joint to centre of mass, I: about it); position[k], jacobian[k] for k = 0 to n.

    Raises
    ------
    ValueError
        If n is not a positive integer.
    """
    integer("n", n, 1)
    q = sp.ImmutableMatrix(sp.symbols(f"q1:{n + 1}", real=True))
    dq = sp.ImmutableMatrix(sp.symbols(f"dq1:{n + 1}", real=True))
    l, lc, m, I = (sp.symbols(f"{s}1:{n + 1}", positive=True) for s in ("l", "lc", "m", "I"))
    phi = tuple(sum(q[:i + 1]) for i in range(n))
    position, com = [sp.zeros(2, 1)], []
    for i in range(n):
        u = sp.Matrix([sp.cos(phi[i]), sp.sin(phi[i])])
        com.append((position[i] + lc[i] * u).as_immutable())
        position.append(position[i] + l[i] * u)
    return Kinematics(n, q, dq, l, lc, m, I, sp.Symbol("g", positive=True), phi,
                      tuple(p.as_immutable() for p in position),
                      tuple(p.jacobian(q).as_immutable() for p in position), tuple(com))


def christoffel_C(H: sp.Matrix, q: sp.Matrix, dq: sp.Matrix) -> sp.Matrix:
    """C(q, q') of eq:model from the Christoffel symbols of H: dH/dt - 2C is skew-symmetric.

    Parameters
    ----------
    H : sympy.Matrix
        A symmetric n x n matrix in q.
    q, dq : sympy.Matrix
        The n x 1 joint angles and velocities.

    Returns
    -------
    sympy.Matrix
    """
    return sp.Matrix(H.shape[0], H.shape[0], lambda i, j: sum(
        sp.Rational(1, 2) * (H[i, j].diff(q[k]) + H[i, k].diff(q[j]) - H[j, k].diff(q[i])) * dq[k]
        for k in range(H.shape[0])))


@lru_cache(maxsize=None, typed=True)
def planar_dynamics(n: int) -> Dynamics:
    """H(q), C(q, q') (christoffel_C), g(q) = dP/dq of eq:model for an n-link planar arm.

    Parameters
    ----------
    n : int
        The number of links, at least 1.

    Returns
    -------
    Dynamics
        kin (the Kinematics), H, C, g, kinetic 1/2 q'^T H q', potential P = sum_k m_k g y_ck.

    Raises
    ------
    ValueError
        If n is not a positive integer.
    """
    kin = planar_kinematics(n)
    H = sp.zeros(n, n)
    for k in range(n):
        r = [kin.l[a] for a in range(k)] + [kin.lc[k]]
        cols = [{a: r[a] for a in range(j, k + 1)} for j in range(n)]  # column j of Jv_k, as {a: r_a}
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
    return Dynamics(kin, H.as_immutable(), C.as_immutable(), g.as_immutable(), T, P)


@lru_cache(maxsize=None)
def two_link_parameters():
    """The five grouped parameters a of the two-link arm in eq:regressor.

    Returns
    -------
    a : tuple of sympy.Symbol
        a1, ..., a5.
    defs : mapping
        Read-only, each a_i in the physical symbols, e.g. ``a3 = m2 l1 lc2``.
    eliminate : tuple of sympy.Symbol
        (I1, I2, lc2, lc1, g), the physical symbols they replace.
    """
    k = planar_kinematics(2)
    (m1, m2), (l1, _), (lc1, lc2), (I1, I2), g0 = k.m, k.l, k.lc, k.I, k.gravity
    a = sp.symbols("a1:6", real=True)
    defs = {a[0]: m1 * lc1**2 + m2 * l1**2 + I1, a[1]: m2 * lc2**2 + I2, a[2]: m2 * l1 * lc2,
            a[3]: (m1 * lc1 + m2 * l1) * g0, a[4]: m2 * lc2 * g0}
    return a, MappingProxyType(defs), (I1, I2, lc2, lc1, g0)


@lru_cache(maxsize=None)
def two_link_regressor():
    """Y(q, q', q'_r, q''_r) of eq:regressor for the two-link arm: ``Y a = H q''_r + C q'_r + g``.

    Returns
    -------
    Y, a, dqr, ddqr : sympy.ImmutableMatrix
        The 2 x 5 regressor, the symbols a1..a5, and those of q'_r and q''_r.
    """
    d = planar_dynamics(2)
    dqr = sp.Matrix(sp.symbols("dqr1:3", real=True))
    ddqr = sp.Matrix(sp.symbols("ddqr1:3", real=True))
    a_sym, defs, eliminate = two_link_parameters()
    a = sp.Matrix(a_sym)
    (solution,) = sp.solve([s - e for s, e in defs.items()], list(eliminate), dict=True)
    expr = (d.H * ddqr + d.C * dqr + d.g).subs(solution).applyfunc(lambda x: sp.expand(sp.cancel(x)))
    Y = expr.jacobian(a)
    return Y.as_immutable(), a.as_immutable(), dqr.as_immutable(), ddqr.as_immutable()


@lru_cache(maxsize=None)
def pendulum_regressor():
    """The pendulum's regressor Y of eq:p4-Y: ``Y a = J q''_r + b q'|q'| + mgl sin q``, a = (J, b, mgl).

    Returns
    -------
    Y, a : sympy.ImmutableMatrix
        1 x 3 and 3 x 1.
    symbols : tuple
        (q, dq, dqr, ddqr).
    """
    q, dq, dqr, ddqr = sp.symbols("q dq dqr ddqr", real=True)
    J, b, mgl = sp.symbols("J b mgl", positive=True)
    a = sp.ImmutableMatrix([J, b, mgl])
    Y = sp.ImmutableMatrix([J * ddqr + b * dq * sp.Abs(dq) + mgl * sp.sin(q)]).jacobian(a)
    return Y, a, (q, dq, dqr, ddqr)
