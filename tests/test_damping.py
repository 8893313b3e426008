"""The damped regressor of Problem 3: Y a = H q''_r + C q'_r + D q'_r + g."""

import numpy as np
import pytest
import sympy as sp

from armlib import AdaptivePD, TwoLinkArm, Trajectory, simulate
from armlib.models.damping import DampedModel, damping_regressor

D_FULL = np.array([[2.0, 0.5], [0.5, 1.0]])


@pytest.mark.parametrize("kind, p", [("symmetric", 3), ("diagonal", 2)])
def test_damping_columns_reproduce_D_dqr_symbolically(kind, p):
    Y_D, d, D, dqr = damping_regressor(2, kind)
    assert Y_D.shape == (2, p) and len(d) == p
    assert D == D.T
    assert (Y_D * d - D * dqr).expand() == sp.zeros(2, 1)
    assert not (Y_D.free_symbols & set(d))


def test_symmetric_count_for_three_links():
    Y_D, d, D, _ = damping_regressor(3, "symmetric")
    assert Y_D.shape == (3, 6) and [str(s) for s in d] == ["d11", "d12", "d13", "d22", "d23", "d33"]


@pytest.mark.parametrize("kind, D", [("symmetric", D_FULL), ("diagonal", np.diag([2.0, 1.0]))])
def test_regressor_times_a_is_the_damped_model(rng, kind, D):
    arm = TwoLinkArm(D=D)
    model = DampedModel(arm, kind)
    assert model.n == 2 and model.n_params == 5 + (3 if kind == "symmetric" else 2)
    for _ in range(20):
        q, dq, dqr, ddqr = (rng.normal(size=2) for _ in range(4))
        lhs = model.Y(q, dq, dqr, ddqr) @ model.a
        rhs = arm.H(q) @ ddqr + arm.C(q, dq) @ dqr + D @ dqr + arm.g(q)
        np.testing.assert_allclose(lhs, rhs, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(model.regressor(q, dq, dqr, ddqr), model.Y(q, dq, dqr, ddqr))


def test_parameters_for_another_D_and_for_an_undamped_base():
    model = DampedModel(TwoLinkArm())
    np.testing.assert_array_equal(model.a[5:], np.zeros(3))
    np.testing.assert_array_equal(model.parameters(D_FULL)[5:], [2.0, 0.5, 1.0])


def test_exact_estimate_tracks_perfectly_on_the_damped_plant():
    """a^ = a (not adapting) and a start on the trajectory: q~ stays 0 with the D columns."""
    arm, ref = TwoLinkArm(D=D_FULL), Trajectory.problem2()
    model = DampedModel(arm)
    q0, dq0, _ = ref(0.0)
    exact = AdaptivePD(model, 5.0, 50.0, 10.0, 1.0, a_hat0=model.a, adapt=False)
    r = simulate(arm, exact, 3.0, q0, dq0, reference=ref, n_out=31)
    assert np.abs(r.q_tilde).max() < 1e-6
    # without the damping columns the same start does not track exactly
    undamped = AdaptivePD(arm, 5.0, 50.0, 10.0, 1.0, a_hat0=arm.a, adapt=False)
    r2 = simulate(arm, undamped, 3.0, q0, dq0, reference=ref, n_out=31)
    assert np.abs(r2.q_tilde).max() > 1e-3


def test_symbolic_regressor_matches_the_numeric_one(rng):
    """The fused simulator (armlib.sim.fused) uses symbolic_regressor: it must be the same Y."""
    model = DampedModel(TwoLinkArm(D=D_FULL))
    Y_expr, (q, dq, dqr, ddqr) = model.symbolic_regressor()
    assert Y_expr.shape == (2, 8)
    f = sp.lambdify([*q, *dq, *dqr, *ddqr], Y_expr, modules="numpy")
    for _ in range(10):
        x = rng.normal(size=8)
        np.testing.assert_allclose(np.array(f(*x), dtype=float),
                                   model.regressor(x[0:2], x[2:4], x[4:6], x[6:8]), rtol=1e-12, atol=1e-12)
    assert DampedModel(TwoLinkArm(), "diagonal").symbolic_key != model.symbolic_key
