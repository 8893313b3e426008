"""Reference trajectories q_d(t) with q'_d and q''_d differentiated by sympy."""

from __future__ import annotations

import numpy as np
import sympy as sp

from .checks import real_array, vector

__all__ = ["Trajectory", "t"]

#: the time symbol used in every trajectory expression
t = sp.Symbol("t", real=True)


class Trajectory:
    """q_d(t), q'_d(t), q''_d(t) from sympy expressions in ``armlib.trajectory.t``.

    The derivatives are taken by sympy, so only q_d is ever written down.

    >>> from sympy import exp
    >>> ref = Trajectory([2 * (1 - exp(-t)), 3 * (1 - exp(-2 * t))])
    >>> qd, dqd, ddqd = ref(0.0)
    >>> dqd, ddqd
    (array([2., 6.]), array([ -2., -12.]))
    """

    def __init__(self, exprs, name: str = ""):
        exprs = [sp.sympify(e) for e in (exprs if isinstance(exprs, (list, tuple)) else [exprs])]
        if not exprs:
            raise ValueError("exprs must hold one expression per joint, got none")
        for e in exprs:
            extra = e.free_symbols - {t}
            if extra:
                raise ValueError(f"trajectory expressions may depend on t only; {e} has {extra}")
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
        v = np.array(self._scalar(time))
        n = self.n
        return v[:n], v[n:2 * n], v[2 * n:]

    def evaluate(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, q'_d, q''_d) on a time grid, each of shape (len(times), n)."""
        times = vector("times", times)
        cols = [np.broadcast_to(np.asarray(v, float), times.shape) for v in self._vector(times)]
        n = self.n
        return tuple(np.column_stack(cols[i * n:(i + 1) * n]) for i in range(3))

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
