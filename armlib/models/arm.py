"""Numeric planar arms generated from the sympy derivation in armlib.models.symbolic.

``PlanarArm`` is the general n-link model; ``TwoLinkArm`` is the book's
reference plant with its grouped parameters ``a`` and regressor ``Y``.
Every numeric function here is produced by ``sympy.lambdify`` from the
expressions the book displays: none is typed by hand.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp
from scipy.linalg.lapack import dgesv as _gesv

from . import symbolic
from .._checks import positive_scalar, positive_vector, spd_matrix, vector

__all__ = ["PlanarArm", "TwoLinkArm"]


def _lambdify(args, expr):
    """Fast scalar code (``math`` module, common subexpressions shared).

    A matrix is generated as its flat row-major list of entries: sympy's
    ``cse`` does not look inside nested lists, so callers reshape.
    """
    if isinstance(expr, sp.MatrixBase):
        expr = list(expr)
    return sp.lambdify(args, expr, modules="math", cse=True)


def _parameter_symbols(k) -> list:
    """The arm's parameter symbols in the order of ``PlanarArm._par``: l, lc, m, I, gravity."""
    return [*k.l, *k.lc, *k.m, *k.I, k.gravity]


@lru_cache(maxsize=None)
def _numeric(n: int):
    """Generated numeric functions for an n-link arm (built once per n)."""
    d = symbolic.planar_dynamics(n)
    k = d.kin
    qs, dqs = list(k.q), list(k.dq)
    par = _parameter_symbols(k)
    bias = d.C * k.dq + d.g
    return {
        "position": {j: _lambdify(qs + list(k.l), k.position[j]) for j in range(1, n + 1)},
        "jacobian": {j: _lambdify(qs + list(k.l), k.jacobian[j]) for j in range(1, n + 1)},
        "H": _lambdify(qs + par, d.H),
        "C": _lambdify(qs + dqs + par, d.C),
        "g": _lambdify(qs + par, d.g),
        "bias": _lambdify(qs + dqs + par, bias),
        "potential": _lambdify(qs + par, d.potential),
    }


class PlanarArm:
    """n revolute links in the vertical plane (book/notation.md, eq:model).

    ``H(q) q'' + C(q, q') q' + D q' + g(q) = tau``. ``l``, ``m``, ``lc``, ``I``
    are sequences of equal length n: link lengths, masses, distances from
    joint i to link i's centre of mass, and moments of inertia about the
    centre of mass. ``D`` is an optional constant viscous-damping matrix
    (symmetric positive semidefinite; default zero).

    Example: a horizontal-free two-link arm, straight out along +x.

    >>> arm = PlanarArm(l=[1, 1], m=[1, 1], lc=[0.5, 0.5], I=[0.1, 0.1])
    >>> arm.position([0.0, 0.0], 2)
    array([2., 0.])
    >>> arm.g([0.0, 0.0])          # (m1 lc1 + m2 l1 + m2 lc2) g, m2 lc2 g
    array([19.62 ,  4.905])
    """

    def __init__(self, l, m, lc, I, gravity: float = 9.81, D=None):
        l_ = positive_vector("l", l)
        n = l_.shape[0]
        if not 1 <= n <= 6:
            raise ValueError(f"l must hold one length per link, 1 to 6 links (PlanarArm's range), got {n}")
        self.n = n
        self.l = l_
        self.m = _per_link("m", m, n)
        self.lc = _per_link("lc", lc, n, allow_zero=True)
        self.I = _per_link("I", I, n)
        self.gravity = positive_scalar("gravity", gravity, allow_zero=True)
        self.D = np.zeros((n, n)) if D is None else spd_matrix("D", D, n, allow_semidefinite=True)
        self._damped = bool(np.any(self.D))
        self._par = (*self.l, *self.lc, *self.m, *self.I, self.gravity)  # as _parameter_symbols
        self._fn = _numeric(n)
        self._spec = None  # parameter-specialised H and bias, built by forward()

    # -- argument checks ---------------------------------------------------
    def _q(self, q, name="q"):
        return vector(name, q, self.n)

    def _k(self, k):
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= self.n:
            raise ValueError(f"k must be an integer link index in 1..{self.n}, got {k!r}")
        return int(k)

    # -- kinematics --------------------------------------------------------
    def position(self, q, k: int | None = None) -> np.ndarray:
        """(x, y) of the end of link k (k = 1 is joint 2, k = n the end-effector)."""
        k = self.n if k is None else self._k(k)
        return np.array(self._fn["position"][k](*self._q(q), *self.l), dtype=float).reshape(2)

    def jacobian(self, q, k: int | None = None) -> np.ndarray:
        """2 x n Jacobian of ``position(q, k)`` (eq:jacobian)."""
        k = self.n if k is None else self._k(k)
        return np.array(self._fn["jacobian"][k](*self._q(q), *self.l), dtype=float).reshape(2, self.n)

    # -- dynamics ----------------------------------------------------------
    def H(self, q) -> np.ndarray:
        """Inertia matrix H(q), symmetric positive definite."""
        return np.array(self._fn["H"](*self._q(q), *self._par), dtype=float).reshape(self.n, self.n)

    def C(self, q, dq) -> np.ndarray:
        """Christoffel-form C(q, q'): dH/dt - 2C is skew-symmetric."""
        return np.array(self._fn["C"](*self._q(q), *self._q(dq, "dq"), *self._par),
                        dtype=float).reshape(self.n, self.n)

    def g(self, q) -> np.ndarray:
        """Gravity torques g(q) = dP/dq."""
        return np.array(self._fn["g"](*self._q(q), *self._par), dtype=float).reshape(self.n)

    def potential(self, q) -> float:
        return float(self._fn["potential"](*self._q(q), *self._par))

    def energy(self, q, dq) -> float:
        """Total energy 1/2 q'^T H q' + P(q)."""
        q, dq = self._q(q), self._q(dq, "dq")
        return float(0.5 * dq @ self.H(q) @ dq + self.potential(q))

    def forward(self, q, dq, tau) -> np.ndarray:
        """q'' from the model (eq:model), unchecked fast path for the simulator.

        Uses H and C q' + g generated with this arm's numbers substituted
        (built on the first call): shorter code than the parametric form.
        """
        if self._spec is None:
            self._spec = _specialised(self.n, self._par)
        H_fn, b_fn = self._spec
        qs = q.tolist()
        b = np.array(b_fn(*qs, *dq.tolist()))
        r = tau - b - self.D @ dq if self._damped else tau - b
        # LAPACK's gesv straight (what np.linalg.solve calls, the same numbers): a sixth of its
        # overhead, which is most of a right-hand side's cost for a small arm
        _, _, ddq, info = _gesv(np.array(H_fn(*qs)).reshape(self.n, self.n), r)
        if info:
            raise np.linalg.LinAlgError(f"H(q) is singular at q = {qs}")
        return ddq

    def forward_dynamics(self, q, dq, tau) -> np.ndarray:
        """q'' = H^-1 (tau - C q' - D q' - g), with the arguments checked."""
        return self.forward(self._q(q), self._q(dq, "dq"), vector("tau", tau, self.n))

    def symbolic_forward(self):
        """(q'' expression, (q, q', tau) symbols, parameter symbols, their values) or None.

        Used by armlib.sim.fused to fuse plant and controller into one generated
        right-hand side; only for n <= 2, where the symbolic solve is small.
        """
        if self.n > 2:
            return None
        expr, syms, par = _symbolic_forward(self.n)
        return expr, syms, par, (*self._par, *self.D.ravel())

    def __repr__(self):
        return f"{type(self).__name__}(n={self.n}, l={self.l.tolist()}, m={self.m.tolist()})"


@lru_cache(maxsize=None)
def _symbolic_forward(n):
    """q'' = H^-1 (tau - C q' - D q' - g) with symbolic parameters and D."""
    d = symbolic.planar_dynamics(n)
    k = d.kin
    tau = sp.Matrix(sp.symbols(f"tau1:{n + 1}", real=True))
    D = sp.Matrix(n, n, sp.symbols(f"D1:{n * n + 1}", real=True))
    rhs = tau - d.C * k.dq - D * k.dq - d.g
    ddq = d.H.LUsolve(rhs)
    par = (*_parameter_symbols(k), *D)
    return ddq, (list(k.q), list(k.dq), list(tau)), par


@lru_cache(maxsize=16)
def _specialised(n: int, par: tuple):
    """H(q) and C(q, q') q' + g(q) as code with the parameter values folded in."""
    d = symbolic.planar_dynamics(n)
    k = d.kin
    vals = {s_: sp.Float(v) for s_, v in zip(_parameter_symbols(k), par)}
    H = d.H.xreplace(vals)
    bias = (d.C * k.dq + d.g).xreplace(vals)
    return (_lambdify(list(k.q), H), _lambdify(list(k.q) + list(k.dq), list(bias)))


def _per_link(name, x, n, allow_zero=False):
    """One positive (or non-negative) entry per link, as many as l has."""
    arr = positive_vector(name, x, allow_zero=allow_zero)
    if arr.shape[0] != n:
        raise ValueError(f"{name} must have one entry per link, {n} like l, got {arr.shape[0]}")
    return arr


@lru_cache(maxsize=None)
def _two_link_numeric():
    Y, a, dqr, ddqr = symbolic.two_link_regressor()
    k = symbolic.planar_kinematics(2)
    args = list(k.q) + list(k.dq) + list(dqr) + list(ddqr)
    _, defs, _ = symbolic.two_link_parameters()
    par = list(k.l) + list(k.lc) + list(k.m) + list(k.I) + [k.gravity]
    return _lambdify(args, Y), _lambdify(par, sp.Matrix(list(defs.values())))


class TwoLinkArm(PlanarArm):
    """The book's reference plant: a two-link PlanarArm with grouped parameters.

    ``a = [m1 lc1^2 + m2 l1^2 + I1, m2 lc2^2 + I2, m2 l1 lc2,
    (m1 lc1 + m2 l1) g, m2 lc2 g]`` and ``Y(q, q', q'_r, q''_r)`` (2 x 5) with
    ``Y a = H q''_r + C q'_r + g`` (eq:regressor).

    >>> arm = TwoLinkArm()
    >>> arm.a.round(3)
    array([ 1.35 ,  0.35 ,  0.5  , 14.715,  4.905])
    >>> arm.Y([0, 0], [0, 0], [0, 0], [0, 0]) @ arm.a      # = g(0)
    array([19.62 ,  4.905])
    """

    n_params = 5

    def __init__(self, m1=1.0, m2=1.0, l1=1.0, l2=1.0, lc1=0.5, lc2=0.5, I1=0.1, I2=0.1,
                 gravity=9.81, D=None):
        for name, v in dict(m1=m1, m2=m2, l1=l1, l2=l2, I1=I1, I2=I2).items():
            positive_scalar(name, v)
        for name, v in dict(lc1=lc1, lc2=lc2).items():
            positive_scalar(name, v, allow_zero=True)
        super().__init__([l1, l2], [m1, m2], [lc1, lc2], [I1, I2], gravity, D)
        self._Y, a_fn = _two_link_numeric()
        self.a = np.array(a_fn(*self._par), dtype=float).reshape(5)

    def Y(self, q, dq, dqr, ddqr) -> np.ndarray:
        """2 x 5 regressor (eq:regressor), arguments checked."""
        return self.regressor(self._q(q), self._q(dq, "dq"), self._q(dqr, "dqr"), self._q(ddqr, "ddqr"))

    def regressor(self, q, dq, dqr, ddqr) -> np.ndarray:
        """Unchecked fast path of ``Y`` for the simulator."""
        return np.array(self._Y(q[0], q[1], dq[0], dq[1], dqr[0], dqr[1], ddqr[0], ddqr[1])).reshape(2, 5)

    def symbolic_regressor(self):
        """(Y expression, (q, q', q'_r, q''_r) symbols): the regressor for armlib.sim.fused."""
        Y, _, dqr, ddqr = symbolic.two_link_regressor()
        k = symbolic.planar_kinematics(2)
        return Y, (list(k.q), list(k.dq), list(dqr), list(ddqr))

    def forward(self, q, dq, tau) -> np.ndarray:
        # 2 x 2 solve in closed form: several times faster than np.linalg.solve
        h11, h12, _, h22 = self._fn["H"](q[0], q[1], *self._par)
        b1, b2 = self._fn["bias"](q[0], q[1], dq[0], dq[1], *self._par)
        r = tau - self.D @ dq if self._damped else tau
        r1, r2 = r[0] - b1, r[1] - b2
        det = h11 * h22 - h12 * h12
        return np.array([(h22 * r1 - h12 * r2) / det, (h11 * r2 - h12 * r1) / det])
