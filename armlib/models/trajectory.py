"""Reference trajectories q_d(t) with q'_d and q''_d differentiated by sympy."""

from __future__ import annotations

import numpy as np
import sympy as sp

from .._checks import real_array, vector

__all__ = ["Trajectory", "t"]

#: the time symbol used in every trajectory expression
t = sp.Symbol("t", real=True)


def _expression(name: str, e) -> sp.Expr:
    """One joint's q_d(t) as a real sympy expression in armlib's ``t``.

    A string is parsed with ``t`` meaning armlib's t; a user's own symbol named
    ``t`` (whatever its assumptions) is replaced by it. Any other symbol, an
    undefined function, an imaginary unit, or something that is not an
    expression is a ValueError naming it.
    """
    if e is None or isinstance(e, (bool, np.bool_)):
        raise ValueError(f"{name} must be an expression in t, got {e!r}")
    try:
        expr = sp.parse_expr(e, local_dict={"t": t}) if isinstance(e, str) else sp.sympify(e, strict=True)
    except (sp.SympifyError, SyntaxError, TypeError, ValueError) as exc:
        raise ValueError(f"{name} = {e!r} is not an expression in t ({type(exc).__name__}: {exc})") from None
    if not isinstance(expr, sp.Expr):
        raise ValueError(f"{name} must be an expression in t, got {expr!r} ({type(expr).__name__})")
    expr = expr.xreplace({s: t for s in expr.free_symbols if s.name == "t" and s != t})
    extra = sorted(str(s) for s in expr.free_symbols - {t})
    if extra:
        raise ValueError(f"{name} = {expr} may depend only on the time t, but it also has "
                         f"{', '.join(extra)}: substitute numbers for them, e.g. expr.subs({extra[0]}, 1.0)")
    undefined = expr.atoms(sp.core.function.AppliedUndef)
    if undefined:
        raise ValueError(f"{name} = {expr} uses the undefined function(s) {', '.join(map(str, undefined))}")
    if expr.has(sp.I) or expr.is_real is False:
        raise ValueError(f"{name} = {expr} is not real")
    return expr


class Trajectory:
    """q_d(t), q'_d(t), q''_d(t) from sympy expressions in ``armlib.models.trajectory.t``.

    The derivatives are taken by sympy, so only q_d is ever written down. An
    expression may also be a string (``"2*(1 - exp(-t))"``) or use a symbol of
    its own named ``t``: either is read in armlib's ``t``.

    >>> from sympy import exp
    >>> ref = Trajectory([2 * (1 - exp(-t)), 3 * (1 - exp(-2 * t))])
    >>> qd, dqd, ddqd = ref(0.0)
    >>> dqd, ddqd
    (array([2., 6.]), array([ -2., -12.]))
    >>> Trajectory("t**2")(3.0)[0]
    array([9.])
    """

    def __init__(self, exprs, name: str = ""):
        if isinstance(exprs, (sp.MatrixBase, np.ndarray)):
            exprs = list(exprs) if 1 in exprs.shape or np.ndim(exprs) == 1 else [exprs]
        elif not isinstance(exprs, (list, tuple)):
            exprs = [exprs]
        if not exprs:
            raise ValueError("exprs must hold one expression per joint, got none")
        if not isinstance(name, str):
            raise ValueError(f"name must be a string, got {name!r}")
        exprs = [_expression(f"exprs[{i}]", e) for i, e in enumerate(exprs)]
        self.n = len(exprs)
        self.name = name
        self.q_d = sp.Matrix(exprs)
        self.dq_d = self.q_d.diff(t)
        self.ddq_d = self.dq_d.diff(t)
        flat = [*self.q_d, *self.dq_d, *self.ddq_d]  # flat: cse does not enter nested lists
        self._scalar = sp.lambdify(t, flat, modules="math", cse=True)
        self._vector = sp.lambdify(t, flat, modules="numpy", cse=True)

    def __call__(self, time: float):
        """(q_d, q'_d, q''_d) at one time, each of shape (n,)."""
        try:
            v = np.array(self._scalar(time))
        except (ArithmeticError, ValueError) as exc:  # 1/t at 0, log or sqrt of a negative number
            raise ValueError(self._undefined(time, f"{type(exc).__name__}: {exc}")) from None
        if v.dtype.kind not in "iuf":  # (-1.0)**0.5 is complex in Python
            raise ValueError(self._undefined(time, f"not real: {v}"))
        v = v.astype(float, copy=False)
        n = self.n
        return v[:n], v[n:2 * n], v[2 * n:]

    def evaluate(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, q'_d, q''_d) on a time grid, each of shape (len(times), n); ValueError
        where the trajectory is not finite."""
        times = vector("times", times)
        with np.errstate(all="ignore"):
            cols = [np.broadcast_to(np.asarray(v), times.shape) for v in self._vector(times)]
        if any(c.dtype.kind not in "iuf" for c in cols):
            raise ValueError(self._undefined(times[0], "not real on this grid"))
        n = self.n
        out = tuple(np.column_stack(cols[i * n:(i + 1) * n]).astype(float, copy=False) for i in range(3))
        for v in out:
            if not np.isfinite(v).all():
                i = int(np.argmax(~np.isfinite(v).all(axis=1)))
                raise ValueError(self._undefined(times[i], f"q_d, q'_d, q''_d = {[w[i] for w in out]}"))
        return out

    def _undefined(self, time, why) -> str:
        label = f"{self.name!r} " if self.name else ""
        return f"the trajectory {label}is not finite at t = {time:g} s ({why}); q_d = {list(self.q_d)}"

    # -- the trajectories the book uses -----------------------------------
    @classmethod
    def problem2(cls) -> "Trajectory":
        """theta_d1 = 2 (1 - e^-t), theta_d2 = 3 (1 - e^-2t) of Problem 2."""
        return cls([2 * (1 - sp.exp(-t)), 3 * (1 - sp.exp(-2 * t))], name="problem 2")

    @classmethod
    def constant(cls, q) -> "Trajectory":
        """A set point: q_d constant, q'_d = q''_d = 0."""
        q = vector("q", q)
        return cls([sp.Float(v) for v in q], name="set point")

    @classmethod
    def sinusoids(cls, amplitudes, frequencies, offsets=None) -> "Trajectory":
        """q_d,i = offset_i + sum_k A_ik sin(w_ik t): one row of A and w per joint."""
        A = np.atleast_2d(real_array("amplitudes", amplitudes))
        w = np.atleast_2d(real_array("frequencies", frequencies))
        if A.shape != w.shape:
            raise ValueError(f"amplitudes {A.shape} and frequencies {w.shape} must have one shape")
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(w))):
            raise ValueError("amplitudes and frequencies must be finite")
        off = np.zeros(A.shape[0]) if offsets is None else vector("offsets", offsets, A.shape[0])
        exprs = [
            sp.Float(off[i]) + sum(sp.Float(A[i, k]) * sp.sin(sp.Float(w[i, k]) * t) for k in range(A.shape[1]))
            for i in range(A.shape[0])
        ]
        return cls(exprs, name="sum of sinusoids")
