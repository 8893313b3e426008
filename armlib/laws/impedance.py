"""Problem 1's impedance law: two virtual spring-dampers, joint damping, a posture term.

For a planar n-link arm with a spring-damper at the end-effector and one at
joint 2 (the end of link 1), book chapter P1:

    F_e = K_pe x~_e + K_de x~_e',   F_2 = K_p2 x~_2 + K_d2 x~_2'        (eq:p1-forces)
    tau = g(q) - J_e^T F_e - J_2^T F_2                                   (eq:p1-law)
          - K_q q'                                                       (eq:p1-fix)
          + N^T(q) (-K_n (q - q_0) - D_n q')                             (eq:p1-posture)

with x~ = x(q) - x_d (actual minus desired) and constant targets, so
x~' = J q'. N^T = H n n^T / (n^T H n) is the dynamically consistent projector
onto the one self-motion direction n(q) of a four-link arm ([J_e; J_2] n = 0):
a torque N^T tau_0 gives no acceleration to x_e or x_2, because
J_e H^-1 H n = J_e n = 0 and likewise for J_2 (Khatib 1987). The joint
damping, the posture spring and the null-space damper are optional, and so is
the gravity compensation g(q) of the controller's model arm.

The law is written once, in :func:`two_spring_law` (which
:meth:`TwoSpringImpedance._law` calls), with operations that numpy arrays and
sympy matrices share; :mod:`armlib.sim.fused` runs the same lines on symbols and
fuses the torque into the simulator's right-hand side,
:meth:`TwoSpringImpedance.linearisation` differentiates them on complex
numbers (complex step), and the chapter runs them on generic symbols to check
its proofs.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

from ..models import symbolic
from .._checks import flag, spd_matrix, vector

__all__ = ["TwoSpringImpedance", "self_motion_direction", "two_spring_law"]


# ----------------------------------------------------------------------------
# what the law needs from the arm (x_e, x_2, J_e, J_2, H, g), on symbols and on numbers
class _SymbolicArm:
    """Those quantities as sympy matrices in q = (q1, ..., qn), with the model's
    parameters substituted as numbers (the code generated from them is shorter)."""

    def __init__(self, n: int, par: tuple):
        d = symbolic.planar_dynamics(n)
        k = d.kin
        vals = {s_: sp.Float(v) for s_, v in zip((*k.l, *k.lc, *k.m, *k.I, k.gravity), par)}
        self.n, self.q, self.dq = n, k.q, k.dq
        self._points = tuple(M.xreplace(vals) for M in
                             (k.position[n], k.position[1], k.jacobian[n], k.jacobian[1]))
        self._H, self._g = d.H.xreplace(vals), d.g.xreplace(vals)

    def points(self, q):
        return self._points

    def H(self, q):
        return self._H

    def g(self, q):
        return self._g


@lru_cache(maxsize=8)
def _symbolic_arm(n: int, par: tuple) -> _SymbolicArm:
    return _SymbolicArm(n, par)


class _NumpyArm:
    """The symbolic arm as numpy code, for the law on numbers: q may be complex
    (complex-step derivatives), and ``batch`` evaluates a trajectory Q (N x n) at once."""

    def __init__(self, sym: _SymbolicArm):
        q = list(sym.q)
        self.n = sym.n
        mats = {"x_e": sym.points(None)[0], "x_2": sym.points(None)[1], "J_e": sym.points(None)[2],
                "J_2": sym.points(None)[3], "H": sym.H(None), "g": sym.g(None)}
        self._shape = {k: M.shape for k, M in mats.items()}
        self._fn = {k: sp.lambdify(q, list(M), modules="numpy") for k, M in mats.items()}

    def _one(self, name, q):
        r, c = self._shape[name]
        out = np.array(self._fn[name](*q), dtype=complex if np.iscomplexobj(q) else float)
        return out.reshape(r, c) if c > 1 else out.reshape(r)

    def points(self, q):
        return tuple(self._one(k, q) for k in ("x_e", "x_2", "J_e", "J_2"))

    def H(self, q):
        return self._one("H", q)

    def g(self, q):
        return self._one("g", q)

    def batch(self, name, Q):
        """``name`` ("x_e", "J_e", "H", ...) at every row of Q: an array (N, rows[, cols])."""
        r, c = self._shape[name]
        N = Q.shape[0]
        cols = [np.broadcast_to(np.asarray(e, dtype=float), (N,)) for e in self._fn[name](*Q.T)]
        out = np.stack(cols, axis=-1)
        return out.reshape(N, r, c) if c > 1 else out.reshape(N, r)


@lru_cache(maxsize=8)
def _numpy_arm(n: int, par: tuple) -> _NumpyArm:
    return _NumpyArm(_symbolic_arm(n, par))


def _parameters(model) -> tuple:
    """The model's parameters in the order of _SymbolicArm: l, lc, m, I, gravity."""
    return (*model.l, *model.lc, *model.m, *model.I, float(model.gravity))


def _scalar(x):
    """A 1 x 1 sympy matrix as its entry; a numpy scalar as itself."""
    return x[0, 0] if getattr(x, "shape", ()) == (1, 1) else x


def self_motion_direction(J_e):
    """w(q) with [J_e; J_2] w = 0 for a four-link arm, not normalised (numbers or symbols).

    J_2 = l1 [t 0 0 0] has only a first column, so w_1 = 0 and (w_2, w_3, w_4)
    is orthogonal to both rows of J_e's last three columns: their cross
    product. It vanishes where that 2 x 3 block loses rank (links 2 to 4 and
    the end-effector in one line), where the self-motion is two-dimensional.
    """
    a = [J_e[0, k] for k in (1, 2, 3)]
    b = [J_e[1, k] for k in (1, 2, 3)]
    w = [0, a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    return sp.Matrix(w) if isinstance(J_e, sp.MatrixBase) else np.array(w)


def _null_space_torque(J_e, H, tau_0):
    """N^T tau_0 = H w (w^T tau_0) / (w^T H w): tau_0 projected, dynamically consistent."""
    w = self_motion_direction(J_e)
    Hw = H @ w
    return Hw * (_scalar(w.T @ tau_0) / _scalar(w.T @ Hw))


def _forces(q, dq, arm, G):
    """(F_e, F_2, J_e, J_2) of eq:p1-forces; numpy or sympy alike."""
    x_e, x_2, J_e, J_2 = arm.points(q)
    F_e = G["K_pe"] @ (x_e - G["x_ed"]) + G["K_de"] @ (J_e @ dq)
    F_2 = G["K_p2"] @ (x_2 - G["x_2d"]) + G["K_d2"] @ (J_2 @ dq)
    return F_e, F_2, J_e, J_2


def two_spring_law(q, dq, arm, G, gravity: bool = False):
    """tau of eq:p1-law (+ eq:p1-fix, eq:p1-posture): the law, written once.

    ``arm`` gives ``points(q)`` = (x_e, x_2, J_e, J_2), and ``H(q)``, ``g(q)``
    where the posture term or ``gravity`` need them; ``G`` holds the targets
    ``x_ed``, ``x_2d`` and the gains ``K_pe``, ``K_de``, ``K_p2``, ``K_d2``,
    and optionally ``K_q``, ``K_n`` with ``q_0``, ``D_n`` (a term is present
    when its key is). Nothing is checked here: :class:`TwoSpringImpedance`
    validates its inputs and calls this on numbers; the same lines run on
    complex numbers and on sympy matrices (numeric or generic symbols).
    """
    F_e, F_2, J_e, J_2 = _forces(q, dq, arm, G)
    tau = -(J_e.T @ F_e) - J_2.T @ F_2
    if "K_q" in G:
        tau = tau - G["K_q"] @ dq
    if "K_n" in G or "D_n" in G:
        tau_0 = 0 * dq
        if "K_n" in G:
            tau_0 = tau_0 - G["K_n"] @ (q - G["q_0"])
        if "D_n" in G:
            tau_0 = tau_0 - G["D_n"] @ dq
        tau = tau + _null_space_torque(J_e, arm.H(q), tau_0)
    if gravity:
        tau = tau + arm.g(q)
    return tau


# ----------------------------------------------------------------------------
class TwoSpringImpedance:
    """tau = g(q) - J_e^T F_e - J_2^T F_2 - K_q q' + N^T (-K_n (q - q_0) - D_n q').

    ``model`` is the arm the controller knows (a PlanarArm): its kinematics,
    and its H and g where the posture term or ``gravity=True`` need them.
    ``x_ed``, ``x_2d``: constant targets of the end-effector and of joint 2
    (length 2). ``K_pe``, ``K_de``, ``K_p2``, ``K_d2``: 2 x 2 symmetric positive
    definite (a scalar k means k I, a vector a diagonal). Optional, each
    n x n SPD: ``K_q`` the joint damping; ``K_n`` with its posture ``q_0``, and
    ``D_n``, the null-space spring and damper (four-link arms only: one
    self-motion direction; the projector is defined where joints 2 to 4 and
    the tip are not in one line). The controller has no state (``z0`` is
    empty) and takes no reference: ``simulate(arm, ctrl, T, q0)``.

    >>> from armlib import PlanarArm
    >>> arm = PlanarArm([1, 1], [1, 1], [0.5, 0.5], [0.1, 0.1], gravity=0)
    >>> ctrl = TwoSpringImpedance(arm, [2.0, 0.1], [1.0, 0.0], 10.0, 1.0, 5.0, 1.0)
    >>> ctrl.forces(np.zeros(2), np.zeros(2))      # x~_e = (0, -0.1); joint 2 on target
    (array([ 0., -1.]), array([0., 0.]))
    >>> ctrl(0.0, np.zeros(2), np.zeros(2), ctrl.z0, None)[0]       # -J_e^T F_e
    array([2., 1.])
    """

    z0 = np.zeros(0)

    def __init__(self, model, x_ed, x_2d, K_pe, K_de, K_p2, K_d2, *, K_q=None, K_n=None,
                 q_0=None, D_n=None, gravity: bool = False):
        needed = ("n", "position", "jacobian", "H", "g", "l", "lc", "m", "I", "gravity")
        if not all(hasattr(model, a) for a in needed):
            raise ValueError(f"model must be a PlanarArm (kinematics, H and g), got {model!r}")
        n = model.n
        if n < 2:
            raise ValueError(f"model must have at least 2 links (joint 2 is the end of link 1), got {n}")
        self.model, self.n = model, n
        self.x_ed = vector("x_ed", x_ed, 2)
        self.x_2d = vector("x_2d", x_2d, 2)
        self.K_pe = spd_matrix("K_pe", K_pe, 2)
        self.K_de = spd_matrix("K_de", K_de, 2)
        self.K_p2 = spd_matrix("K_p2", K_p2, 2)
        self.K_d2 = spd_matrix("K_d2", K_d2, 2)
        names = ["x_ed", "x_2d", "K_pe", "K_de", "K_p2", "K_d2"]
        self.K_q = None if K_q is None else spd_matrix("K_q", K_q, n)
        if self.K_q is not None:
            names.append("K_q")
        if (K_n is None) != (q_0 is None):
            raise ValueError("K_n and q_0 go together: the posture spring needs its posture q_0, "
                             f"got K_n={K_n!r}, q_0={q_0!r}")
        if (K_n is not None or D_n is not None) and n != 4:
            raise ValueError(f"the posture term (K_n, D_n) needs a four-link arm (one self-motion "
                             f"direction), got {n} links")
        self.K_n = None if K_n is None else spd_matrix("K_n", K_n, n)
        self.q_0 = None if q_0 is None else vector("q_0", q_0, n)
        self.D_n = None if D_n is None else spd_matrix("D_n", D_n, n)
        if self.K_n is not None:
            names += ["K_n", "q_0"]
        if self.D_n is not None:
            names.append("D_n")
        self.gravity = flag("gravity", gravity)
        #: the law's numeric inputs, in the order the fused code takes them
        self.gain_names = tuple(names)
        self._num = _numpy_arm(n, _parameters(model))

    @property
    def gains(self) -> dict:
        return {name: getattr(self, name) for name in self.gain_names}

    @property
    def structure(self) -> tuple:
        """What the generated code depends on besides the gains' values."""
        return (self.n, self.gain_names, self.gravity, _parameters(self.model))

    # -- the law ----------------------------------------------------------------
    def _law(self, q, dq, arm, G):
        """tau of eq:p1-law (+ eq:p1-fix, eq:p1-posture): :func:`two_spring_law`."""
        return two_spring_law(q, dq, arm, G, self.gravity)

    def __call__(self, t, q, dq, z, ref):
        return self._law(q, dq, self._num, self.gains), z

    def symbolic_model(self) -> _SymbolicArm:
        """The arm as sympy matrices in q (parameters as numbers), for running ``_law`` on symbols."""
        return _symbolic_arm(self.n, _parameters(self.model))

    # -- what the chapter measures -------------------------------------------
    def forces(self, q, dq):
        """(F_e, F_2) at one state (eq:p1-forces)."""
        q, dq = vector("q", q, self.n), vector("dq", dq, self.n)
        return _forces(q, dq, self._num, self.gains)[:2]

    def _trajectory(self, Q, name="Q"):
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if Q.ndim != 2 or Q.shape[1] != self.n or not np.all(np.isfinite(Q)):
            raise ValueError(f"{name} must be a finite array of shape (N, {self.n}), got shape "
                             f"{np.shape(Q)}")
        return Q

    def task_errors(self, Q):
        """(x~_e, x~_2) along joint positions Q (N x n): arrays N x 2."""
        Q = self._trajectory(Q)
        return self._num.batch("x_e", Q) - self.x_ed, self._num.batch("x_2", Q) - self.x_2d

    def self_motion(self, q):
        """The unit self-motion direction n(q) (four-link arms; sign as the cross product)."""
        if self.n != 4:
            raise ValueError(f"the self-motion direction is one-dimensional for four links, got {self.n}")
        w = self_motion_direction(self.model.jacobian(vector("q", q, 4), 4))
        norm = np.linalg.norm(w)
        if norm < 1e-12:
            raise ValueError(f"at q = {q} links 2 to 4 are in line: the self-motion is two-dimensional")
        return w / norm

    def V(self, Q, dQ):
        """eq:p1-V along a trajectory: 1/2 q'^T H q' + the two springs' energies (N values).

        The storage function of the law without the posture term (H of the model)."""
        self._no_posture("V")
        Q, dQ = self._trajectory(Q), self._trajectory(dQ, "dQ")
        ee, e2 = self.task_errors(Q)
        H = self._num.batch("H", Q)
        return 0.5 * (np.einsum("ti,tij,tj->t", dQ, H, dQ) + np.einsum("ti,ij,tj->t", ee, self.K_pe, ee)
                      + np.einsum("ti,ij,tj->t", e2, self.K_p2, e2))

    def V_dot(self, Q, dQ):
        """eq:p1-Vdot (with eq:p1-fix's -q'^T K_q q' if K_q is set) along a trajectory."""
        self._no_posture("V_dot")
        Q, dQ = self._trajectory(Q), self._trajectory(dQ, "dQ")
        ve = np.einsum("tij,tj->ti", self._num.batch("J_e", Q), dQ)
        v2 = np.einsum("tij,tj->ti", self._num.batch("J_2", Q), dQ)
        out = -np.einsum("ti,ij,tj->t", ve, self.K_de, ve) - np.einsum("ti,ij,tj->t", v2, self.K_d2, v2)
        if self.K_q is not None:
            out -= np.einsum("ti,ij,tj->t", dQ, self.K_q, dQ)
        return out

    def _no_posture(self, what):
        if self.K_n is not None or self.D_n is not None:
            raise ValueError(f"{what}: eq:p1-V is the storage function of the law without the "
                             "posture term (K_n, D_n); none is claimed with it")

    def linearisation(self, q_eq):
        """(K, D) = (-d tau/dq, -d tau/dq') at (q_eq, q' = 0).

        Differentiated by the complex step: ``_law`` runs on complex numbers
        (the arm's sympy kinematics, H and g evaluated by numpy), and
        d tau/dx_i = Im tau(x + i h e_i) / h with h = 1e-30, exact to rounding
        since nothing is subtracted. At a rest pose of the closed loop
        without gravity the linearised motion is H(q_eq) dq'' + D dq' + K dq = 0
        (eq:p1-linear), and K is the Hessian of the spring energy (plus the
        posture term's stiffness). With ``gravity=True`` tau contains g(q), so
        K contains -dg/dq, which the plant's own g cancels: the closed loop's
        stiffness is then K + dg/dq(q_eq).
        """
        q_eq = vector("q_eq", q_eq, self.n)
        arm, G, h = self._num, self.gains, 1e-30
        zero = np.zeros(self.n, dtype=complex)
        K = np.column_stack([self._law(q_eq + 1j * h * e, zero, arm, G).imag / h
                             for e in np.eye(self.n)])
        D = np.column_stack([self._law(q_eq + 0j, 1j * h * e, arm, G).imag / h
                             for e in np.eye(self.n)])
        return -K, -D
