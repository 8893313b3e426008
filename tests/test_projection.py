"""Parameter projection (Problem 4): the Lyapunov inequality, bad input, a simulated run."""

import numpy as np
import pytest

from armlib import AdaptiveTracking, Pendulum, Trajectory, project, simulate
from armlib.laws.projection import excursion as _excursion


def _random_case(rng):
    """Bounds (some one-sided, some infinite), an estimate in or just beyond the set with
    several components exactly on a bound, a nominal update, a diagonal P, true parameters."""
    n = int(rng.integers(1, 6))
    lower = rng.normal(size=n)
    lower[rng.random(n) < 0.15] = -np.inf
    if rng.random() < 0.5:
        upper = None
        hi = np.where(np.isfinite(lower), lower, -3.0) + 3.0
    else:
        upper = np.where(np.isfinite(lower), lower, -2.0) + rng.uniform(0.0, 3.0, n)
        upper[rng.random(n) < 0.15] = np.inf
        hi = np.where(np.isfinite(upper), upper, np.where(np.isfinite(lower), lower, -2.0) + 3.0)
    lo = np.where(np.isfinite(lower), lower, hi - 3.0)
    a_hat = rng.uniform(lo, hi)
    pick = rng.random(n)
    a_hat = np.where(pick < 0.3, lower, a_hat)
    if upper is not None:
        a_hat = np.where(pick > 0.7, upper, a_hat)
    a_hat = np.where(np.isfinite(a_hat), a_hat, rng.uniform(lo, hi))
    # an integrator's overshoot: slightly beyond a bound counts as on it
    over = rng.random(n) < 0.1
    a_hat = np.where(over & np.isfinite(lower) & (a_hat == lower), lower - 1e-9, a_hat)
    u = rng.normal(size=n) * rng.choice([0.0, 1.0, 100.0], size=n, p=[0.1, 0.7, 0.2])
    p = rng.uniform(0.01, 50.0, n)
    # true parameters in the set: interior points and points on the bounds
    trues = [rng.uniform(lo, hi) for _ in range(5)] + [np.where(np.isfinite(lower), lower, lo)]
    if upper is not None:
        trues.append(np.where(np.isfinite(upper), upper, hi))
    return a_hat, u, lower, upper, p, trues


def test_projection_never_adds_to_the_lyapunov_derivative(rng):
    """a~^T P^-1 (project(u) - u) <= 0 for every true a in the set, P diagonal."""
    active = 0
    for _ in range(3000):
        a_hat, u, lower, upper, p, trues = _random_case(rng)
        v = project(a_hat, u, lower, upper)
        d = v - u
        active += np.count_nonzero(d)
        # components are either untouched or zeroed, and only where u points out
        np.testing.assert_array_equal(v[d != 0], 0.0)
        out = (a_hat <= lower) & (u < 0)
        if upper is not None:
            out |= (a_hat >= upper) & (u > 0)
        np.testing.assert_array_equal(d != 0, out)
        for a in trues:
            assert _excursion(a, lower, upper) == 0.0
            assert np.sum((a_hat - a) * d / p) <= 0.0
    assert active > 500  # the projection was active often enough for the test to mean something


def test_non_diagonal_P_can_violate_the_inequality():
    """Why the componentwise law needs a diagonal P: a counterexample."""
    P = np.array([[1.0, 0.5], [0.5, 1.0]])
    a_hat, u, lower = np.array([0.0, 1.0]), np.array([-1.0, 0.0]), np.array([0.0, -np.inf])
    a = np.array([0.1, 2.0])                         # inside the set
    d = project(a_hat, u, lower) - u
    assert (a_hat - a) @ np.linalg.solve(P, d) > 0.0


def test_doctest_style_examples():
    np.testing.assert_array_equal(project([0.0, 1.0, 3.0], [-2.0, -2.0, 1.0], [0.0, 0.0, 3.0]), [0, -2, 1])
    np.testing.assert_array_equal(project([2.0], [1.0], [0.0], [2.0]), [0.0])
    np.testing.assert_array_equal(project([2.0], [-1.0], [0.0], [2.0]), [-1.0])
    np.testing.assert_array_equal(project([-1e-9], [-1.0], [0.0]), [0.0])   # beyond counts as on
    np.testing.assert_array_equal(project(0.5, 3.0, 0.0), [3.0])             # scalars for n = 1


@pytest.mark.parametrize("args, kw, match", [
    (([0.0, 1.0], [1.0], [0.0, 0.0]), {}, "u"),
    (([0.0, 1.0], [1.0, 1.0], [0.0]), {}, "lower"),
    (([0.0, 1.0], [1.0, 1.0], [0.0, 0.0], [1.0]), {}, "upper"),
    (([[0.0, 1.0]], [1.0, 1.0], [0.0, 0.0]), {}, "a_hat"),
    (([0.0, np.nan], [1.0, 1.0], [0.0, 0.0]), {}, "finite"),
    (([0.0, 1.0], [np.inf, 1.0], [0.0, 0.0]), {}, "finite"),
    (([0.0, 1.0], [1.0, 1.0], [0.0, np.nan]), {}, "lower"),
    (([0.0, 1.0], [1.0, 1.0], [0.0, np.inf]), {}, "lower"),
    (([0.0, 1.0], [1.0, 1.0], [0.0, 0.0], [np.nan, 2.0]), {}, "upper"),
    (([0.0, 1.0], [1.0, 1.0], [0.0, 0.0], [-np.inf, 2.0]), {}, "upper"),
    (([0.0, 1.0], [1.0, 1.0], [0.0, 0.0], [1.0, -1.0]), {}, "upper must be >= lower.*\\[1\\]"),
    (([0.0, 1.0], [1.0, 1.0], "low"), {}, "lower"),
    (([-0.1, 1.0], [1.0, 1.0], [0.0, 0.0]), {"tol": 0.01}, "lies .* outside"),
    (([0.0, 3.0], [1.0, 1.0], [0.0, 0.0], [1.0, 2.0]), {"tol": 0.0}, "lies .* outside"),
    (([0.0, 1.0], [1.0, 1.0], [0.0, 0.0]), {"tol": -1.0}, "tol"),
    (([0.0, 1.0], [1.0, 1.0], [0.0, 0.0]), {"tol": "small"}, "tol"),
])
def test_project_rejects_bad_input(args, kw, match):
    with pytest.raises(ValueError, match=match):
        project(*args, **kw)


def test_project_tolerance_accepts_a_small_overshoot():
    np.testing.assert_array_equal(project([-1e-9, 1.0], [-1.0, 1.0], [0.0, 0.0], tol=1e-8), [0.0, 1.0])


PEND = Pendulum(J=1.0, b=0.2, mgl=3.0)
GAINS = dict(Lambda=1.0, K_D=2.0, P=np.diag([5.0, 5.0, 20.0]))


@pytest.mark.parametrize("kw, match", [
    (dict(a_hat0=[0.0, 0.0, 8.0], bounds=([0, 0, 1.0], None), P=[[5, 1, 0], [1, 5, 0], [0, 0, 20]]),
     "P must be diagonal"),
    (dict(a_hat0=[0.0, 0.0, 0.5], bounds=([0, 0, 1.0], None)), "a_hat0.*outside"),
    (dict(a_hat0=None, bounds=([0, 0, 1.0], None)), "a_hat0.*outside"),      # default a^(0) = 0
    (dict(a_hat0=[0.0, 0.0, 8.0], bounds=([0, 0, 1.0], [5, 5, 5])), "a_hat0.*outside"),
    (dict(a_hat0=[0.0, 0.0, 8.0], bounds=([0, 0, 1.0], [5, -1, 10])), "upper must be >= lower"),
    (dict(a_hat0=[0.0, 0.0, 8.0], bounds=([0, 0], None)), "lower"),
    (dict(a_hat0=[0.0, 0.0, 8.0], bounds=[0, 0, 1.0]), "pair"),
])
def test_controller_rejects_bad_bounds(kw, match):
    with pytest.raises(ValueError, match=match):
        AdaptiveTracking(PEND, **{**GAINS, **kw})


def test_projected_run_stays_in_the_set_and_tracks():
    """From a^(0) = [0, 0, 8] the free estimate leaves {a1, a2 >= 0, a3 >= 1}; the projected
    one stays in it (armlib.sim.events locates the switching) and the tracking error still decays."""
    ref = Trajectory.sinusoids([[1.0, 0.5]], [[1.0, 2.3]])
    lower = np.array([0.0, 0.0, 1.0])
    runs = {}
    for name, bounds in (("free", None), ("projected", (lower, None))):
        ctrl = AdaptiveTracking(PEND, **GAINS, a_hat0=[0.0, 0.0, 8.0], bounds=bounds)
        runs[name] = simulate(PEND, ctrl, 20.0, [0.0], reference=ref, n_out=4001,
                              method="DOP853", rtol=1e-8, atol=1e-10)
    free, proj = runs["free"], runs["projected"]
    assert free.a_hat[:, 1].min() < -0.5 and free.a_hat[:, 2].min() < lower[2] - 0.5
    worst = np.max(lower - proj.a_hat)
    assert worst <= 1e-10, worst
    assert np.abs(proj.q_tilde[-400:]).max() < 5e-3
    # the Lyapunov function never increases along the projected run
    s = proj.s[:, 0]
    a_t = proj.a_hat - PEND.a
    V = 0.5 * PEND.J * s**2 + 0.5 * np.sum(a_t**2 / np.diag(GAINS["P"]), axis=1)
    assert np.max(np.diff(V)) <= 1e-8 * V[0]
