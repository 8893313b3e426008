"""excitation_gram against closed forms."""

import numpy as np
import pytest

from armlib import Pendulum, Trajectory, TwoLinkArm
from armlib.models.damping import DampedModel
from armlib.laws.excitation import excitation_gram


def test_rest_gives_duration_times_the_gravity_block():
    # at rest Y_d = Y(q, 0, 0, 0) is constant: W = (t1 - t0) Y^T Y, exactly
    arm, q = TwoLinkArm(), [0.4, -1.1]
    W = excitation_gram(arm, Trajectory.constant(q), 1.0, 3.5, n=11)
    Y = arm.Y(q, [0, 0], [0, 0], [0, 0])
    assert np.allclose(W, 2.5 * Y.T @ Y, rtol=1e-13, atol=1e-13)
    assert np.linalg.matrix_rank(W) == 2


def test_pendulum_gram_matches_quadrature_of_its_entries():
    # q_d = sin t: Y_d = [-sin t, cos t |cos t|, sin(sin t)]; W_11 = int sin^2, W_22 = int cos^4
    p = Pendulum(J=1.0, b=0.1, mgl=2.0)
    W = excitation_gram(p, Trajectory.sinusoids([[1.0]], [[1.0]]), 0.0, 2 * np.pi, n=4001)
    assert W[0, 0] == pytest.approx(np.pi, rel=1e-6)
    assert W[1, 1] == pytest.approx(3 * np.pi / 4, rel=1e-6)
    assert np.allclose(W, W.T) and np.linalg.eigvalsh(W)[0] > 0


def test_damped_model_adds_its_columns():
    model = DampedModel(TwoLinkArm())
    W = excitation_gram(model, Trajectory.problem2(), 0.0, 2.0)
    assert W.shape == (8, 8) and np.allclose(W, W.T)
    assert np.allclose(W[:5, :5], excitation_gram(TwoLinkArm(), Trajectory.problem2(), 0.0, 2.0))
