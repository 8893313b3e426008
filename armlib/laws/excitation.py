"""Persistent excitation (Problems 2 and 3, prop-p2-pe): the Gram matrix of the desired regressor."""

import numpy as np

from .._checks import finite_scalar, integer

__all__ = ["excitation_gram"]


def excitation_gram(model, trajectory, t0: float, t1: float, n: int = 1001) -> np.ndarray:
    """The p x p ``W(t0, t1) = int Y_d^T Y_d dt`` of ``Y_d(t) = Y(q_d, q'_d, q'_d, q''_d)``, by the
    trapezoidal rule: Y_d is persistently exciting if ``W(t0, t0 + T) >= alpha I`` for some T, alpha > 0.

    Parameters
    ----------
    model, trajectory
        Provide ``regressor(q, dq, dqr, ddqr)`` (a TwoLinkArm, a DampedModel) and ``evaluate(times)``.
    t0, t1 : float
        Finite, t1 > t0.
    n : int
        The number of evenly spaced times, at least 2.

    Raises
    ------
    ValueError
        If an argument breaks its rule.

    Examples
    --------
    >>> from armlib import Trajectory, TwoLinkArm       # at rest Y_d has only its 2 gravity columns
    >>> ev = np.linalg.eigvalsh(excitation_gram(TwoLinkArm(), Trajectory.problem2(), 5.0, 10.0))
    >>> int(np.sum(ev > 1e-2 * ev[-1]))
    2
    """
    if not (hasattr(model, "regressor") and hasattr(trajectory, "evaluate")):
        raise ValueError(f"model must provide regressor(q, dq, dqr, ddqr) and trajectory evaluate(times), "
                         f"got model={model!r}, trajectory={trajectory!r}")
    t0, t1 = finite_scalar("t0", t0), finite_scalar("t1", t1)
    if not t1 > t0:
        raise ValueError(f"t1 must be greater than t0, got t0 = {t0}, t1 = {t1}")
    times = np.linspace(t0, t1, integer("n", n, 2))
    q_d, dq_d, ddq_d = trajectory.evaluate(times)
    Y = np.array([model.regressor(q, dq, dq, ddq) for q, dq, ddq in zip(q_d, dq_d, ddq_d)])
    G = np.einsum("tij,tik->tjk", Y, Y)                 # Y_d^T Y_d at each time
    return (G[1:] + G[:-1]).sum(axis=0) * ((times[1] - times[0]) / 2)
