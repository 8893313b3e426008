"""Persistent excitation: the Gram matrix of the desired regressor (Problems 2 and 3).

``W(t0, t1) = int_{t0}^{t1} Y_d^T Y_d dt`` with ``Y_d(t) = Y(q_d, q'_d, q'_d, q''_d)``,
the regressor along the desired trajectory (at q~ = 0, where q'_r = q'_d and
q''_r = q''_d). ``Y_d`` is persistently exciting when ``W(t0, t0 + T) >= alpha I``
for some T, alpha > 0 and every t0 >= 0; under the hypotheses of Problem 2's
proposition (prop-p2-pe) the estimates then converge. The condition is sufficient,
not necessary: directions that Y_d keeps exciting converge without it.
"""

from __future__ import annotations

import numpy as np

from .._checks import finite_scalar

__all__ = ["excitation_gram"]


def excitation_gram(model, trajectory, t0: float, t1: float, n: int = 1001) -> np.ndarray:
    """W(t0, t1), p x p, by the trapezoidal rule on n evenly spaced times.

    ``model`` provides ``regressor(q, dq, dqr, ddqr)`` (a TwoLinkArm, a
    DampedModel, ...); ``trajectory`` provides ``evaluate(times)`` (a
    :class:`armlib.Trajectory`).

    On the Problem 2 trajectory the arm comes to rest, so Y_d tends to its
    gravity columns and W loses rank: three of its five eigenvalues are tiny.

    >>> from armlib import Trajectory, TwoLinkArm
    >>> W = excitation_gram(TwoLinkArm(), Trajectory.problem2(), 5.0, 10.0)
    >>> ev = np.linalg.eigvalsh(W)
    >>> W.shape, bool(np.allclose(W, W.T)), int(np.sum(ev > 1e-2 * ev[-1]))
    ((5, 5), True, 2)
    """
    if not hasattr(model, "regressor"):
        raise ValueError(f"model must provide regressor(q, dq, dqr, ddqr), got {model!r}")
    if not hasattr(trajectory, "evaluate"):
        raise ValueError(f"trajectory must provide evaluate(times), got {trajectory!r}")
    t0, t1 = finite_scalar("t0", t0), finite_scalar("t1", t1)
    if not t1 > t0:
        raise ValueError(f"t1 must be greater than t0, got t0 = {t0}, t1 = {t1}")
    if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 2:
        raise ValueError(f"n must be an integer >= 2, got {n!r}")
    times = np.linspace(t0, t1, int(n))
    q_d, dq_d, ddq_d = trajectory.evaluate(times)
    Y = np.array([model.regressor(q, dq, dq, ddq) for q, dq, ddq in zip(q_d, dq_d, ddq_d)])
    G = np.einsum("tij,tik->tjk", Y, Y)                 # Y_d^T Y_d at each time
    return (G[1:] + G[:-1]).sum(axis=0) * ((times[1] - times[0]) / 2)
