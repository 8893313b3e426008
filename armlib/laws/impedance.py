"""Problem 1's impedance law: two virtual spring-dampers, joint damping, a posture term.

    F_e = K_pe x~_e + K_de x~_e',   F_2 = K_p2 x~_2 + K_d2 x~_2'        (eq:p1-forces)
    tau = g(q) - J_e^T F_e - J_2^T F_2 - K_q q'                         (eq:p1-law, eq:p1-fix)
          + N^T(q) (-K_n (q - q_0) - D_n q')                             (eq:p1-posture)

with x~ = x(q) - x_d and N^T = H n n^T / (n^T H n) projecting onto the self-motion direction n(q)
of a four-link arm (Khatib 1987). :func:`two_spring_law` runs on real, complex or sympy values.
"""

import dataclasses
from functools import lru_cache, partialmethod

import numpy as np
import sympy as sp

from ..models import symbolic
from ..models.symbolic import matrix_symbols, vector_symbols
from .._checks import derive, flag, real_array, spd_matrix, value, vector

__all__ = ["TwoSpringImpedance", "self_motion_direction", "two_spring_law"]


@lru_cache(maxsize=16)
def _arm(n: int, par: tuple, numeric: bool):
    """What the law reads of the model arm (x_e, x_2, J_e, J_2, H, g), its numbers substituted:
    sympy matrices in q (``numeric=False``) or their numpy code (q real or complex)."""
    d = symbolic.planar_dynamics(n)
    k = d.kin
    vals = {s_: sp.Float(v) for s_, v in zip((*k.l, *k.lc, *k.m, *k.I, k.gravity), par)}
    mats = (k.position[n], k.position[1], k.jacobian[n], k.jacobian[1], d.H, d.g)
    return _Arm(dict(zip(("x_e", "x_2", "J_e", "J_2", "H", "g"), (M.xreplace(vals) for M in mats))),
                k.q, k.dq, numeric)


class _Arm:
    def __init__(self, mats, q, dq, numeric):
        self.mats, self.q, self.dq = mats, q, dq
        self._fn = None if not numeric else {k: sp.lambdify(list(q), list(M), modules="numpy")
                                             for k, M in mats.items()}

    def get(self, name, q):
        M = self.mats[name]
        if self._fn is None:
            return M
        out = np.array(self._fn[name](*q), dtype=complex if np.iscomplexobj(q) else float)
        return out.reshape(M.shape) if M.shape[1] > 1 else out.reshape(M.shape[0])

    def points(self, q):
        return tuple(self.get(k, q) for k in ("x_e", "x_2", "J_e", "J_2"))

    H = partialmethod(get, "H")
    g = partialmethod(get, "g")

    def batch(self, name, Q):
        """``name`` ("x_e", "J_e", "H", ...) at every row of Q: an array (N, rows[, cols])."""
        r, c = self.mats[name].shape
        cols = self._fn[name](*Q.T)
        out = np.stack([np.broadcast_to(np.asarray(e, dtype=float), Q.shape[:1]) for e in cols], axis=-1)
        return out.reshape(Q.shape[0], r, c) if c > 1 else out


def _parameters(model) -> tuple:
    """The model's parameters in the order of _arm: l, lc, m, I, gravity."""
    return (*model.l, *model.lc, *model.m, *model.I, float(model.gravity))


def _scalar(x):
    """A 1 x 1 sympy matrix as its entry; a numpy scalar as itself."""
    return x[0, 0] if getattr(x, "shape", ()) == (1, 1) else x


def self_motion_direction(J_e):
    """w(q) with [J_e; J_2] w = 0 for a four-link arm, not normalised (numbers or symbols): w_1 = 0,
    (w_2, w_3, w_4) the cross product of J_e's rows' last three entries (zero if links 2-4 are in line).
    """
    a = [J_e[0, k] for k in (1, 2, 3)]
    b = [J_e[1, k] for k in (1, 2, 3)]
    w = [0, a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    return sp.Matrix(w) if isinstance(J_e, sp.MatrixBase) else np.array(w)


def _forces(q, dq, arm, G):
    """(F_e, F_2, J_e, J_2) of eq:p1-forces; numpy or sympy alike."""
    x_e, x_2, J_e, J_2 = arm.points(q)
    F_e = G["K_pe"] @ (x_e - G["x_ed"]) + G["K_de"] @ (J_e @ dq)
    F_2 = G["K_p2"] @ (x_2 - G["x_2d"]) + G["K_d2"] @ (J_2 @ dq)
    return F_e, F_2, J_e, J_2


def two_spring_law(q, dq, arm, G, gravity: bool = False):
    """tau of eq:p1-law (+ eq:p1-fix, eq:p1-posture): the law, written once, unchecked.

    Parameters
    ----------
    q, dq : array_like or sympy.Matrix
        The state (real, complex or symbolic).
    arm
        Gives ``points(q)`` = (x_e, x_2, J_e, J_2), and ``H(q)``, ``g(q)`` where needed.
    G : dict
        ``x_ed``, ``x_2d``, ``K_pe``, ``K_de``, ``K_p2``, ``K_d2``; optionally ``K_q``, ``K_n``
        with ``q_0``, ``D_n`` (a term is present when its key is).
    gravity : bool
        Add g(q).

    Returns
    -------
    The torque, of q's kind.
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
        w = self_motion_direction(J_e)  # N^T tau_0 = H w (w^T tau_0) / (w^T H w), dynamically consistent
        Hw = arm.H(q) @ w
        tau = tau + Hw * (_scalar(w.T @ tau_0) / _scalar(w.T @ Hw))
    if gravity:
        tau = tau + arm.g(q)
    return tau


@value
class TwoSpringImpedance:
    """tau = g(q) - J_e^T F_e - J_2^T F_2 - K_q q' + N^T (-K_n (q - q_0) - D_n q').

    Parameters
    ----------
    model : PlanarArm
        The arm the controller knows (kinematics; H and g for the posture term, ``gravity``).
    x_ed, x_2d : array_like
        Constant targets of the end-effector and of joint 2 (length 2).
    K_pe, K_de, K_p2, K_d2 : float or array_like
        2 x 2 SPD (a scalar k means k I, a vector a diagonal).
    K_q, K_n, D_n, q_0, gravity : optional
        n x n SPD joint damping, posture spring (to ``q_0``) and damper (four links); g(q) if ``gravity``.

    Raises
    ------
    ValueError
        For a gain not SPD, a target not of length 2, K_n without q_0, a posture term not on four links.

    Examples
    --------
    >>> from armlib import PlanarArm
    >>> arm = PlanarArm([1, 1], [1, 1], [0.5, 0.5], [0.1, 0.1], gravity=0)
    >>> ctrl = TwoSpringImpedance(arm, [2.0, 0.1], [1.0, 0.0], 10.0, 1.0, 5.0, 1.0)
    >>> ctrl.forces(np.zeros(2), np.zeros(2))      # x~_e = (0, -0.1); joint 2 on target
    (array([ 0., -1.]), array([0., 0.]))
    >>> ctrl(0.0, np.zeros(2), np.zeros(2), ctrl.z0, None)[0]       # -J_e^T F_e
    array([2., 1.])
    """

    model: object
    x_ed: object
    x_2d: object
    K_pe: object
    K_de: object
    K_p2: object
    K_d2: object
    _: dataclasses.KW_ONLY
    K_q: object = None
    K_n: object = None
    q_0: object = None
    D_n: object = None
    gravity: bool = False
    #: no state, no reference: simulate(arm, ctrl, T, q0)
    needs_reference = False
    symbolic_covers = ("__call__",)

    def __post_init__(self):
        model = self.model
        needed = ("n", "position", "jacobian", "H", "g", "l", "lc", "m", "I", "gravity")
        if not all(hasattr(model, a) for a in needed):
            raise ValueError(f"model must be a PlanarArm (kinematics, H and g), got {model!r}")
        n = model.n
        if n < 2:
            raise ValueError(f"model must have at least 2 links (joint 2 is the end of link 1), got {n}")
        if (self.K_n is None) != (self.q_0 is None):
            raise ValueError("K_n and q_0 go together: the posture spring needs its posture q_0, "
                             f"got K_n={self.K_n!r}, q_0={self.q_0!r}")
        if (self.K_n is not None or self.D_n is not None) and n != 4:
            raise ValueError(f"the posture term (K_n, D_n) needs a four-link arm (one self-motion "
                             f"direction), got {n} links")
        new = {"x_ed": vector("x_ed", self.x_ed, 2), "x_2d": vector("x_2d", self.x_2d, 2)}
        new.update({k: spd_matrix(k, getattr(self, k), 2) for k in ("K_pe", "K_de", "K_p2", "K_d2")})
        new.update({k: spd_matrix(k, getattr(self, k), n) for k in ("K_q", "K_n", "D_n")
                    if getattr(self, k) is not None})
        if self.q_0 is not None:
            new["q_0"] = vector("q_0", self.q_0, n)
        new["gravity"] = flag("gravity", self.gravity)
        derive(self, **new)

    n = property(lambda self: self.model.n)
    z0 = property(lambda self: np.zeros(0))
    _num = property(lambda self: _arm(self.n, _parameters(self.model), True))

    @property
    def gain_names(self) -> tuple:
        """The law's numeric inputs that are set, in the order the fused code takes them."""
        names = ("x_ed", "x_2d", "K_pe", "K_de", "K_p2", "K_d2", "K_q", "K_n", "q_0", "D_n")
        return tuple(k for k in names if getattr(self, k) is not None)

    gains = property(lambda self: {name: getattr(self, name) for name in self.gain_names})

    def __call__(self, t, q, dq, z, ref):
        return two_spring_law(q, dq, self._num, self.gains, self.gravity), z

    symbolic_key = property(lambda self: (type(self), self.n, self.gain_names, self.gravity,
                                          _parameters(self.model)))

    def symbolic_parts(self):
        return [("the controller", self, "symbolic_law", self.symbolic_covers)]

    def symbolic_law(self, q, dq, ref):
        """(tau, dz, z, inputs): the law on the symbolic arm in the symbols q, dq; no state."""
        arm = _arm(self.n, _parameters(self.model), False)
        G = {k: (vector_symbols(k, v.shape[0]) if v.ndim == 1 else matrix_symbols(k, *v.shape))
             for k, v in self.gains.items()}
        tau = two_spring_law(arm.q, arm.dq, arm, G, self.gravity)
        if list(q) != list(arm.q) or list(dq) != list(arm.dq):
            tau = tau.xreplace(dict(zip([*arm.q, *arm.dq], [*q, *dq])))
        return list(tau), [], [], [s for k in self.gain_names for s in G[k]]

    def symbolic_values(self) -> list:
        return [float(v) for k in self.gain_names for v in getattr(self, k).ravel()]

    def forces(self, q, dq):
        """(F_e, F_2) at one state (eq:p1-forces)."""
        q, dq = vector("q", q, self.n), vector("dq", dq, self.n)
        return _forces(q, dq, self._num, self.gains)[:2]

    def _trajectory(self, Q, name="Q"):
        Q = np.atleast_2d(real_array(name, Q))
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
        """eq:p1-V along a trajectory: 1/2 q'^T H q' + the springs' energies (no posture term)."""
        Q, dQ = self._without_posture("V", Q, dQ)
        ee, e2 = self.task_errors(Q)
        H = self._num.batch("H", Q)
        return 0.5 * (np.einsum("ti,tij,tj->t", dQ, H, dQ) + np.einsum("ti,ij,tj->t", ee, self.K_pe, ee)
                      + np.einsum("ti,ij,tj->t", e2, self.K_p2, e2))

    def V_dot(self, Q, dQ):
        """eq:p1-Vdot (with eq:p1-fix's -q'^T K_q q' if K_q is set) along a trajectory."""
        Q, dQ = self._without_posture("V_dot", Q, dQ)
        ve = np.einsum("tij,tj->ti", self._num.batch("J_e", Q), dQ)
        v2 = np.einsum("tij,tj->ti", self._num.batch("J_2", Q), dQ)
        out = -np.einsum("ti,ij,tj->t", ve, self.K_de, ve) - np.einsum("ti,ij,tj->t", v2, self.K_d2, v2)
        if self.K_q is not None:
            out -= np.einsum("ti,ij,tj->t", dQ, self.K_q, dQ)
        return out

    def _without_posture(self, what, Q, dQ):
        if self.K_n is not None or self.D_n is not None:
            raise ValueError(f"{what}: eq:p1-V is the storage function of the law without the "
                             "posture term (K_n, D_n); none is claimed with it")
        return self._trajectory(Q), self._trajectory(dQ, "dQ")

    def linearisation(self, q_eq):
        """(K, D) = (-d tau/dq, -d tau/dq') at (q_eq, q' = 0), for eq:p1-linear, by the complex step
        (h = 1e-30, exact to rounding). With ``gravity=True`` K contains -dg/dq. ValueError where the
        law is not finite (the posture projector is singular: links 2 to 4 and the tip in one line).
        """
        q_eq = vector("q_eq", q_eq, self.n)
        if self.K_n is not None or self.D_n is not None:
            self.self_motion(q_eq)  # the posture term's projector: a ValueError where it is singular
        h, eye = 1e-30, np.eye(self.n)
        with np.errstate(all="ignore"):
            zero = np.zeros(self.n, dtype=complex)
            K = np.column_stack([self(0, q_eq + 1j * h * e, zero, None, None)[0].imag / h for e in eye])
            D = np.column_stack([self(0, q_eq + 0j, 1j * h * e, None, None)[0].imag / h for e in eye])
        if not (np.isfinite(K).all() and np.isfinite(D).all()):
            raise ValueError(f"q_eq must be a posture where the law is differentiable; at q_eq = {q_eq} "
                             "it is not finite (links 2 to 4 and the tip in one line?)")
        return -K, -D
