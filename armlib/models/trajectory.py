"""Reference trajectories q_d(t), with q'_d and q''_d differentiated by sympy."""

import numpy as np
import sympy as sp

from .._checks import derive, finite_scalar, real_array, value, vector

__all__ = ["Trajectory", "t"]

#: the time symbol of every trajectory expression
t = sp.Symbol("t", real=True)

#: the functions a trajectory may use: smooth where defined, and printable by lambdify for math and numpy
FUNCTIONS = (sp.exp, sp.log, sp.sin, sp.cos, sp.tan, sp.sinh, sp.cosh, sp.tanh, sp.asin, sp.acos, sp.atan,
             sp.asinh, sp.acosh, sp.atanh)
_ALLOWED = (sp.Symbol, sp.Rational, sp.Float, sp.Add, sp.Mul, sp.Pow, type(sp.pi), type(sp.E), *FUNCTIONS)


def _expression(name: str, e) -> sp.Expr:
    """One joint's q_d(t) as a sympy expression in armlib's ``t`` (also a string's or a symbol named t)."""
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
    other = sorted({type(x).__name__ for x in sp.preorder_traversal(expr) if not isinstance(x, _ALLOWED)})
    if other:
        allowed = ", ".join(f.__name__ for f in FUNCTIONS)
        raise ValueError(f"{name} = {expr} uses {', '.join(other)}; a trajectory may use real numbers, pi, "
                         f"E, t, +, -, *, /, ** and only the functions {allowed}, smooth ones whose "
                         "derivatives lambdify can print")
    return expr


@value
class Trajectory:
    """q_d(t), q'_d(t), q''_d(t) from sympy expressions of q_d in ``armlib.models.trajectory.t``; it has
    ``n`` and the sympy matrices ``q_d``, ``dq_d``, ``ddq_d``.

    Parameters
    ----------
    exprs : expression, str, or sequence of them
        q_d, one per joint, in t (a string's t, or a symbol named t, is read as armlib's t).
    name : str
        A label for messages.

    Raises
    ------
    ValueError
        If an expression has another symbol or a function outside FUNCTIONS.

    Examples
    --------
    >>> Trajectory(["2*(1 - exp(-t))", "3*(1 - exp(-2*t))"])(0.0)[1:]
    (array([2., 6.]), array([ -2., -12.]))
    """

    exprs: tuple
    name: str = ""

    def __post_init__(self):
        exprs = self.exprs
        if isinstance(exprs, (sp.MatrixBase, np.ndarray)):
            exprs = list(exprs) if 1 in exprs.shape or np.ndim(exprs) == 1 else [exprs]
        elif not isinstance(exprs, (list, tuple)):
            exprs = [exprs]
        if not exprs:
            raise ValueError("exprs must hold one expression per joint, got none")
        if not isinstance(self.name, str):
            raise ValueError(f"name must be a string, got {self.name!r}")
        q_d = sp.ImmutableMatrix([_expression(f"exprs[{i}]", e) for i, e in enumerate(exprs)])
        dq_d = q_d.diff(t)
        ddq_d = dq_d.diff(t)
        flat = [*q_d, *dq_d, *ddq_d]  # flat: cse does not enter nested lists
        derive(self, exprs=tuple(q_d), n=len(q_d), q_d=q_d, dq_d=dq_d, ddq_d=ddq_d,
               _scalar=sp.lambdify(t, flat, modules="math", cse=True),
               _vector=sp.lambdify(t, flat, modules="numpy", cse=True))

    def __call__(self, t: float):
        """(q_d, q'_d, q''_d) at one time t, each of shape (n,); ValueError where not finite."""
        t = finite_scalar("t", t)
        try:
            v = np.array(self._scalar(t))
        except (ArithmeticError, ValueError) as exc:  # 1/t at 0, log or sqrt of a negative number
            raise ValueError(self._undefined(t, f"{type(exc).__name__}: {exc}")) from None
        if v.dtype.kind not in "iuf":  # (-1.0)**0.5 is complex in Python
            raise ValueError(self._undefined(t, f"not real: {v}"))
        v = v.astype(float, copy=False)
        n = self.n
        return v[:n], v[n:2 * n], v[2 * n:]

    def evaluate(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, q'_d, q''_d) on a grid of times, each (len(times), n); ValueError where not finite."""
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

    @classmethod
    def problem2(cls) -> "Trajectory":
        """theta_d1 = 2 (1 - e^-t), theta_d2 = 3 (1 - e^-2t), the trajectory of Problem 2."""
        return cls([2 * (1 - sp.exp(-t)), 3 * (1 - sp.exp(-2 * t))], name="problem 2")

    @classmethod
    def constant(cls, q) -> "Trajectory":
        """A set point q: q_d = q, q'_d = q''_d = 0; ValueError unless q is a 1-D array of finite reals."""
        return cls([sp.Float(v) for v in vector("q", q)], name="set point")

    @classmethod
    def sinusoids(cls, amplitudes, frequencies, offsets=None) -> "Trajectory":
        """q_d,i = offset_i + sum_k A_ik sin(w_ik t): one row of A and of w per joint.

        Parameters
        ----------
        amplitudes, frequencies : array_like
            A and w (rad/s), finite, non-empty, of one shape (n, K); a 1-D array is one joint.
        offsets : array_like, optional
            n offsets, default zero.

        Raises
        ------
        ValueError
            If A or w is empty, not finite, or the shapes disagree.
        """
        A = np.atleast_2d(real_array("amplitudes", amplitudes))
        w = np.atleast_2d(real_array("frequencies", frequencies))
        if A.shape != w.shape or A.ndim != 2 or A.size == 0:
            raise ValueError(f"amplitudes and frequencies must be non-empty arrays of one shape (n joints, "
                             f"K terms), got shapes {A.shape} and {w.shape}")
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(w))):
            raise ValueError(f"amplitudes and frequencies must be finite, got {A.tolist()} and {w.tolist()}")
        off = np.zeros(A.shape[0]) if offsets is None else vector("offsets", offsets, A.shape[0])
        return cls([sp.Float(off[i]) + sum(sp.Float(A[i, k]) * sp.sin(sp.Float(w[i, k]) * t)
                    for k in range(A.shape[1])) for i in range(A.shape[0])], name="sum of sinusoids")
