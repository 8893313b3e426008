"""Adaptive controllers (book/notation.md): q~ = q - q_d, q'_r = q'_d - Lambda q~, s = q~' + Lambda q~.

Each law is written once, in ``_law``, on numbers and on sympy symbols (:mod:`armlib.sim.protocol`).
"""

import numpy as np
import sympy as sp

from .._checks import derive, flag, readonly, spd_matrix, value, vector
from ..models.symbolic import matrix_symbols
from .projection import check_bounds, excursion

__all__ = ["AdaptiveTracking", "AdaptivePD"]


class _SlidingAdaptive:
    """What the adaptive laws share: q_r, s, the regressor and a^' = -P Y^T s. The call returns
    the nominal update; with ``bounds`` the simulator projects it (eq:p4-projection)."""

    #: the law needs (q_d, q'_d, q''_d): simulate refuses to run it without a reference
    needs_reference = True
    #: the methods the symbolic form stands for (a subclass overriding one is not fused)
    symbolic_covers = ("__call__", "_law", "_errors", "_feedback")

    def __post_init__(self):
        model = self.model
        if not hasattr(model, "regressor") or not hasattr(model, "n_params"):
            raise ValueError(f"model must provide regressor() and n_params, got {model!r}")
        n, p = model.n, model.n_params
        new = {name: spd_matrix(name, getattr(self, name), p if name == "P" else n)
               for name in self.gain_names}
        new["adapt"] = flag("adapt", self.adapt)
        new["a_hat0"] = np.zeros(p) if self.a_hat0 is None else vector("a_hat0", self.a_hat0, p)
        if self.bounds is not None:
            if not isinstance(self.bounds, (tuple, list)) or len(self.bounds) != 2:
                raise ValueError(f"bounds must be a pair (lower, upper or None), got {self.bounds!r}")
            lower, upper = check_bounds(self.bounds[0], self.bounds[1], p)
            P = new["P"]
            if np.count_nonzero(P - np.diag(np.diag(P))):
                raise ValueError(f"P must be diagonal for the componentwise projection (bounds), got\n{P}")
            gap = excursion(new["a_hat0"], lower, upper)
            if gap > 0:
                raise ValueError(f"a_hat0 must lie in the admissible set (lower = {lower}, upper = {upper}); "
                                 f"a_hat0 = {new['a_hat0']} lies {gap:.3g} outside")
            new["bounds"] = (readonly(lower), readonly(upper))
        derive(self, **new)

    n = property(lambda self: self.model.n)
    #: the initial state: the estimate a^(0) when adapting, else empty (a^ stays a_hat0)
    z0 = property(lambda self: self.a_hat0.copy() if self.adapt else np.zeros(0))
    gains = property(lambda self: {name: getattr(self, name) for name in self.gain_names})

    @staticmethod
    def _errors(q, dq, ref, Lambda):
        """q~, q~', q'_r, q''_r, s (eq:sliding); numpy or sympy alike."""
        q_d, dq_d, ddq_d = ref
        qt = q - q_d
        dqt = dq - dq_d
        dqr = dq_d - Lambda @ qt
        ddqr = ddq_d - Lambda @ dqt
        s = dqt + Lambda @ qt
        return qt, dqt, dqr, ddqr, s

    def _law(self, q, dq, a_hat, ref, regressor, G):
        """(tau, a^'); ``regressor`` and the gains ``G`` passed in, to run on numbers or symbols."""
        qt, dqt, dqr, ddqr, s = self._errors(q, dq, ref, G["Lambda"])
        Y = regressor(q, dq, dqr, ddqr)
        tau = Y @ a_hat + self._feedback(qt, dqt, s, G)
        da = -(G["P"] @ (Y.T @ s))
        return tau, da

    def law(self, q, dq, a_hat, ref, regressor, G):
        """The law on values of the caller's choosing (numbers, or generic sympy symbols).

        Parameters
        ----------
        q, dq, a_hat, ref
            The state, the estimate and (q_d, q'_d, q''_d).
        regressor : callable
            ``regressor(q, dq, q'_r, q''_r) -> Y``.
        G : dict
            The gains, one per name of :attr:`gain_names` (else ValueError).

        Returns
        -------
        (tau, a^'), a^' the nominal update -P Y^T s.
        """
        missing = [name for name in self.gain_names if name not in G]
        if missing:
            raise ValueError(f"G must hold the gains {self.gain_names}, missing {missing}")
        return self._law(q, dq, a_hat, ref, regressor, G)

    def __call__(self, t, q, dq, z, ref):
        """(tau, dz): the law at the estimate z (or the fixed a_hat0), dz the nominal update."""
        a_hat = z if self.adapt else self.a_hat0
        tau, da = self._law(q, dq, a_hat, ref, self.model.regressor, self.gains)
        return tau, (da if self.adapt else z)

    def sliding(self, q_tilde, dq_tilde):
        """s = q~' + Lambda q~ on arrays of shape (N, n)."""
        return dq_tilde + q_tilde @ self.Lambda.T

    @property
    def symbolic_key(self):
        model = self.model
        return (type(self), self.adapt, getattr(model, "symbolic_key", type(model)), model.n, model.n_params)

    def symbolic_parts(self):
        """(label, piece, symbolic method, methods it stands for) of the controller and its model."""
        parts = [("the controller", self, "symbolic_law", self.symbolic_covers),
                 ("the controller's model", self.model, "symbolic_regressor", ("regressor",))]
        base = getattr(self.model, "base", None)
        if base is not None:
            parts.append(("the controller's model's base", base, "symbolic_regressor", ("regressor",)))
        return parts

    def symbolic_law(self, q, dq, ref):
        """(tau, dz, z, inputs): ``_law`` on symbols; z the estimate's (when adapting), inputs the
        symbols of :meth:`symbolic_values`."""
        Y_expr, (yq, ydq, ydqr, yddqr) = self.model.symbolic_regressor()
        a = sp.Matrix(sp.symbols(f"ahat_0:{self.model.n_params}", real=True))
        G = {name: matrix_symbols(name, *getattr(self, name).shape) for name in self.gain_names}

        def regressor(q_, dq_, dqr_, ddqr_):
            return Y_expr.xreplace(dict(zip([*yq, *ydq, *ydqr, *yddqr], [*q_, *dq_, *dqr_, *ddqr_])))

        tau, da = self._law(q, dq, a, ref, regressor, G)
        gains = [s for name in self.gain_names for s in G[name]]
        if self.adapt:
            return list(tau), list(da), list(a), gains
        return list(tau), [], [], list(a) + gains

    def symbolic_values(self) -> list:
        """The numbers that :meth:`symbolic_law`'s inputs stand for, in their order."""
        out = [] if self.adapt else list(self.a_hat0)
        for name in self.gain_names:
            out.extend(getattr(self, name).ravel())
        return [float(v) for v in out]


@value
class AdaptiveTracking(_SlidingAdaptive):
    """tau = Y a^ - K_D s,  a^' = -P Y^T s  (Slotine and Li; eq:adaptive-law).

    Parameters
    ----------
    model
        What the controller knows of the plant: ``n``, ``n_params``, ``regressor``.
    Lambda, K_D, P : float or array_like
        SPD gains, n x n and n_params x n_params (a scalar k means k I, a vector a diagonal).
    a_hat0, adapt, bounds
        The initial estimate (default 0); False holds a^ at a_hat0; (lower, upper or None) to project onto.

    Raises
    ------
    ValueError
        For a gain not SPD, an a_hat0 of the wrong length or outside the bounds, bad bounds, P not diagonal.

    Examples
    --------
    >>> from armlib import TwoLinkArm
    >>> ctrl = AdaptiveTracking(TwoLinkArm(), Lambda=5.0, K_D=10.0, P=0.1)
    >>> tau, da = ctrl(0.0, np.zeros(2), np.zeros(2), np.zeros(5),
    ...                (np.array([0.1, 0.0]), np.zeros(2), np.zeros(2)))
    >>> tau        # a^ = 0: only -K_D s, with s = Lambda q~ = (-0.5, 0)
    array([5., 0.])
    """

    model: object
    Lambda: object
    K_D: object
    P: object
    a_hat0: object = None
    adapt: bool = True
    bounds: object = None
    #: names of the gain matrices, in the order the fused code takes them
    gain_names = ("Lambda", "P", "K_D")

    def _feedback(self, qt, dqt, s, G):
        return -(G["K_D"] @ s)


@value
class AdaptivePD(_SlidingAdaptive):
    """tau = Y a^ - K_d q~' - K_p q~,  a^' = -P Y^T s  (Problem 3; eq:adaptive-pd).

    The parameters are those of :class:`AdaptiveTracking`, with the n x n SPD gains K_p, K_d
    in place of K_D. With K_d = K_D and K_p = Lambda K_D this is exactly ``AdaptiveTracking``.
    """

    model: object
    Lambda: object
    K_p: object
    K_d: object
    P: object
    a_hat0: object = None
    adapt: bool = True
    bounds: object = None
    gain_names = ("Lambda", "P", "K_p", "K_d")

    def _feedback(self, qt, dqt, s, G):
        return -(G["K_d"] @ dqt) - G["K_p"] @ qt

