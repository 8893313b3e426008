"""Adaptive controllers in the sign convention of book/notation.md.

q~ = q - q_d, q'_r = q'_d - Lambda q~, s = q' - q'_r = q~' + Lambda q~.

Every controller is a callable ``(t, q, dq, z, ref) -> (tau, dz)`` where ``z``
is its own state (here the estimate a^) and ``ref = (q_d, q'_d, q''_d)``;
``armlib.sim.simulate`` integrates plant and controller together.

Each law is written once, in ``_law``, with operations that numpy arrays and
sympy matrices share; :mod:`armlib.sim.fused` runs the same code on symbols to
generate the fused closed-loop right-hand side the simulator uses.
"""

from __future__ import annotations

import numpy as np

from .._checks import flag, spd_matrix, vector
from .projection import _bounds, _excursion, _project

__all__ = ["AdaptiveTracking", "AdaptivePD"]


class _SlidingAdaptive:
    """What the adaptive laws share: q_r, s, the regressor and a^' = -P Y^T s.

    ``bounds = (lower, upper or None)`` projects a^' componentwise onto the
    admissible set (:func:`armlib.laws.projection.project`); it needs a diagonal P
    and an a_hat0 inside the set.
    """

    #: names of the gain matrices, in the order the fused code takes them
    gain_names: tuple = ("Lambda", "P")
    #: the law needs (q_d, q'_d, q''_d): simulate refuses to run it without a reference
    needs_reference = True

    def __init__(self, model, Lambda, P, a_hat0=None, adapt: bool = True, bounds=None):
        if not hasattr(model, "regressor") or not hasattr(model, "n_params"):
            raise ValueError(f"model must provide regressor() and n_params, got {model!r}")
        self.model = model
        n, p = model.n, model.n_params
        self.n = n
        self.Lambda = spd_matrix("Lambda", Lambda, n)
        self.P = spd_matrix("P", P, p)
        self.adapt = flag("adapt", adapt)
        self.a_hat0 = np.zeros(p) if a_hat0 is None else vector("a_hat0", a_hat0, p)
        # the estimate is the controller's state when adapting; a constant otherwise
        self.z0 = self.a_hat0.copy() if self.adapt else np.zeros(0)
        self._a_fixed = self.a_hat0.copy()
        self.bounds = None
        if bounds is not None:
            if not isinstance(bounds, (tuple, list)) or len(bounds) != 2:
                raise ValueError(f"bounds must be a pair (lower, upper or None), got {bounds!r}")
            lower, upper = _bounds(bounds[0], bounds[1], p)
            if np.count_nonzero(self.P - np.diag(np.diag(self.P))):
                raise ValueError(f"the componentwise projection needs a diagonal P, got\n{self.P}")
            gap = _excursion(self.a_hat0, lower, upper)
            if gap > 0:
                raise ValueError(f"a_hat0 = {self.a_hat0} lies {gap:.3g} outside the admissible set "
                                 f"(lower = {lower}, upper = {upper})")
            self.bounds = (lower, upper)

    @property
    def gains(self) -> dict:
        return {name: getattr(self, name) for name in self.gain_names}

    @staticmethod
    def _errors(q, dq, ref, Lambda):
        """q~, q~', q'_r, q''_r, s (eq:sliding); numpy or sympy alike.

        This is the one place the error convention lives: a subclass that
        overrides it changes both the generic and the fused loop.
        """
        q_d, dq_d, ddq_d = ref
        qt = q - q_d
        dqt = dq - dq_d
        dqr = dq_d - Lambda @ qt
        ddqr = ddq_d - Lambda @ dqt
        s = dqt + Lambda @ qt
        return qt, dqt, dqr, ddqr, s

    def _feedback(self, qt, dqt, s, G):  # pragma: no cover - abstract
        raise NotImplementedError

    def _law(self, q, dq, a_hat, ref, regressor, G):
        """(tau, a^') from the law; ``regressor`` and gains ``G`` are passed in
        so that the same lines run on numbers and on symbols."""
        qt, dqt, dqr, ddqr, s = self._errors(q, dq, ref, G["Lambda"])
        Y = regressor(q, dq, dqr, ddqr)
        tau = Y @ a_hat + self._feedback(qt, dqt, s, G)
        da = -(G["P"] @ (Y.T @ s))
        return tau, da

    def law(self, q, dq, a_hat, ref, regressor, G):
        """The law, ``_law``, on values of the caller's choosing: the lines the
        simulator runs, for example on generic sympy symbols in a proof check.

        ``regressor(q, dq, q'_r, q''_r)`` returns Y and ``G`` maps
        :attr:`gain_names` to the gains.
        """
        missing = [name for name in self.gain_names if name not in G]
        if missing:
            raise ValueError(f"G must hold the gains {self.gain_names}, missing {missing}")
        return self._law(q, dq, a_hat, ref, regressor, G)

    def nominal(self, t, q, dq, z, ref):
        """(tau, u): the law with the nominal update u = -P Y^T s, not projected.

        ``armlib.sim.simulate`` integrates a projected law on this and locates the
        projection's switching itself (:mod:`armlib.sim.events`)."""
        a_hat = z if self.adapt else self._a_fixed
        tau, da = self._law(q, dq, a_hat, ref, self.model.regressor, self.gains)
        return tau, (da if self.adapt else z)

    def __call__(self, t, q, dq, z, ref):
        tau, da = self.nominal(t, q, dq, z, ref)
        if self.adapt and self.bounds is not None:
            # armlib.laws.projection.project's law; the bounds were checked in __init__
            da = _project(z, da, *self.bounds)
        return tau, da

    def sliding(self, q_tilde, dq_tilde):
        """s = q~' + Lambda q~ on arrays of shape (N, n)."""
        return dq_tilde + q_tilde @ self.Lambda.T


class AdaptiveTracking(_SlidingAdaptive):
    """tau = Y a^ - K_D s,  a^' = -P Y^T s  (Slotine and Li; eq:adaptive-law).

    >>> from armlib import TwoLinkArm
    >>> ctrl = AdaptiveTracking(TwoLinkArm(), Lambda=5.0, K_D=10.0, P=0.1)
    >>> tau, da = ctrl(0.0, np.zeros(2), np.zeros(2), np.zeros(5),
    ...                (np.array([0.1, 0.0]), np.zeros(2), np.zeros(2)))
    >>> tau        # a^ = 0: only -K_D s, with s = Lambda q~ = (-0.5, 0)
    array([5., 0.])
    """

    gain_names = ("Lambda", "P", "K_D")

    def __init__(self, model, Lambda, K_D, P, a_hat0=None, adapt: bool = True, bounds=None):
        super().__init__(model, Lambda, P, a_hat0, adapt, bounds)
        self.K_D = spd_matrix("K_D", K_D, self.n)

    def _feedback(self, qt, dqt, s, G):
        return -(G["K_D"] @ s)


class AdaptivePD(_SlidingAdaptive):
    """tau = Y a^ - K_d q~' - K_p q~,  a^' = -P Y^T s  (Problem 3; eq:adaptive-pd).

    With K_d = K_D and K_p = Lambda K_D this is exactly ``AdaptiveTracking``.
    """

    gain_names = ("Lambda", "P", "K_p", "K_d")

    def __init__(self, model, Lambda, K_p, K_d, P, a_hat0=None, adapt: bool = True, bounds=None):
        super().__init__(model, Lambda, P, a_hat0, adapt, bounds)
        self.K_p = spd_matrix("K_p", K_p, self.n)
        self.K_d = spd_matrix("K_d", K_d, self.n)

    def _feedback(self, qt, dqt, s, G):
        return -(G["K_d"] @ dqt) - G["K_p"] @ qt
