"""armlib.sim.events: the projection's switching located as events.

Scalar cases with exact solutions (a^' = u(t) projected onto a box is the
reflection of the integral of u), and Problem 4's transient through
``simulate`` at every rtol from 1e-5 to 1e-9.
"""

import numpy as np
import pytest

from armlib import AdaptiveTracking, Pendulum, Trajectory, simulate
from armlib.sim.events import solve_projected
from armlib.laws.projection import excursion as _excursion


def _scalar(u, a0, lower, upper=None, t_final=30.0, rtol=1e-9, **kw):
    t = np.linspace(0.0, t_final, 3001)
    sol = solve_projected(lambda t_, y: [u(t_)], (0.0, t_final), [a0], 0,
                          ([lower], None if upper is None else [upper]), t_eval=t,
                          rtol=rtol, atol=rtol / 100, **kw)
    assert sol.status == 0, sol.message
    return t, sol


@pytest.mark.parametrize("rtol", [1e-5, 1e-7, 1e-9])
def test_many_crossings_of_a_lower_bound_match_the_reflected_solution(rtol):
    """a^' = -0.2 + cos 3t from 0.2, a^ >= 0: it reaches the bound 14 times in 30 s.
    The exact solution is F(t) - min(0, min_{s<=t} F(s)), F(t) = 0.2 + int_0^t u;
    F's local minima are where u turns positive, which is where a^ is released."""
    t, sol = _scalar(lambda t_: -0.2 + np.cos(3 * t_), 0.2, 0.0, rtol=rtol)
    a = sol.y[0]
    assert a.min() >= -1e-12                 # never outside the set
    F = lambda t_: 0.2 - 0.2 * t_ + np.sin(3 * t_) / 3
    k = np.arange(1, 20)
    t_release = (2 * np.pi * k - np.arccos(0.2)) / 3          # u = 0, turning positive
    t_release = t_release[t_release < 30.0]
    running_min = np.array([min(F(ti), 0.2, *F(t_release[t_release <= ti])) for ti in t])
    exact = F(t) - np.minimum(0.0, running_min)
    assert np.abs(a - exact).max() < 200 * rtol
    holds = [s for s in sol.switches if s.kind == "hold"]
    releases = np.array([s.t for s in sol.switches if s.kind == "release"])
    assert len(holds) == len(releases) == len(t_release) == 14
    np.testing.assert_allclose(releases, t_release, atol=1e-9)
    assert all(s.bound == "lower" and s.i == 0 for s in sol.switches)
    # held means exactly on the bound: between a hold and its release a^ is 0.0
    for h, r in zip(holds, releases):
        inside = (t > h.t) & (t < r)
        assert inside.any() and np.all(a[inside] == 0.0)


def test_two_bounds_alternate_at_the_exact_times():
    """a^' = 2 cos t in [-0.5, 0.5] from 0: stopped at 0.5 when sin t = 1/4, released at
    t = pi/2, stopped at -0.5 when sin t = 1/2 (t = 5pi/6), released at 3pi/2, ..."""
    _, sol = _scalar(lambda t_: 2 * np.cos(t_), 0.0, -0.5, 0.5, t_final=10.0)
    assert np.abs(sol.y).max() <= 0.5 + 1e-12
    want = [(np.arcsin(0.25), "hold", "upper"), (np.pi / 2, "release", "upper"),
            (5 * np.pi / 6, "hold", "lower"), (3 * np.pi / 2, "release", "lower"),
            (11 * np.pi / 6, "hold", "upper"), (5 * np.pi / 2, "release", "upper"),
            (5 * np.pi / 6 + 2 * np.pi, "hold", "lower")]
    got = [(s.t, s.kind, s.bound) for s in sol.switches]
    assert [g[1:] for g in got] == [w[1:] for w in want]
    np.testing.assert_allclose([g[0] for g in got], [w[0] for w in want], atol=1e-9)


def test_a_touching_update_is_released_only_when_it_turns():
    """u = (t-1)^3 from the bound: held until t = 1, then a^ = (t-1)^4 / 4.
    u = -(t-1)^2 only touches zero at t = 1: never released.
    u = (t-1)^2 from the bound points in (or is zero) throughout: never held."""
    t, sol = _scalar(lambda t_: (t_ - 1.0) ** 3, 0.0, 0.0, t_final=3.0)
    assert [(s.kind, round(s.t, 6)) for s in sol.switches] == [("release", 1.0)]
    np.testing.assert_allclose(sol.y[0], np.where(t > 1, (t - 1) ** 4 / 4, 0.0), atol=1e-8)
    t, sol = _scalar(lambda t_: -((t_ - 1.0) ** 2), 0.0, 0.0, t_final=3.0)
    assert sol.switches == [] and np.all(sol.y[0] == 0.0)
    t, sol = _scalar(lambda t_: (t_ - 1.0) ** 2, 0.0, 0.0, t_final=3.0)
    assert sol.switches == []
    np.testing.assert_allclose(sol.y[0], ((t - 1) ** 3 + 1) / 3, atol=1e-8)


def test_a_release_between_sparse_outputs_is_found():
    """u = (t-1.2)(1.7-t) from the bound, output only at 0 and 1.9: the held estimate
    does not limit the steps, but the solver's stages see u turn inward. Released at
    t = 1.2, a^(1.9) = x^2/4 - x^3/3 with x = 0.7, still above the bound."""
    sol = solve_projected(lambda t, y: [(t - 1.2) * (1.7 - t)], (0.0, 1.9), [0.0], 0, ([0.0], None),
                          t_eval=[0.0, 1.9], rtol=1e-9, atol=1e-11)
    assert sol.status == 0 and [(s.kind, round(s.t, 9)) for s in sol.switches] == [("release", 1.2)]
    np.testing.assert_allclose(sol.y[0], [0.0, 0.7**2 / 4 - 0.7**3 / 3], atol=1e-12)


@pytest.mark.parametrize("d, n_out", [(0.1, 2), (0.1, 31), (0.01, 31), (0.01, 3001)])
def test_released_and_stopped_again_within_one_interval(d, n_out):
    """u = (t-1.2)(1.2+d-t) from the bound: released at 1.2, a^ rises while u > 0 and is
    back on the bound at 1.2 + 1.5 d (where the integral of u from 1.2 is zero), held
    from then on; also when both switches fall between two output times."""
    t = np.linspace(0.0, 3.0, n_out)
    sol = solve_projected(lambda t_, y: [(t_ - 1.2) * (1.2 + d - t_)], (0.0, 3.0), [0.0], 0,
                          ([0.0], None), t_eval=t, rtol=1e-9, atol=1e-11)
    assert sol.status == 0, sol.message
    assert [s.kind for s in sol.switches] == ["release", "hold"]
    np.testing.assert_allclose([s.t for s in sol.switches], [1.2, 1.2 + 1.5 * d], atol=1e-9)
    x = np.clip(t - 1.2, 0.0, 1.5 * d)
    np.testing.assert_allclose(sol.y[0], d * x**2 / 2 - x**3 / 3, atol=1e-12)


def test_two_components_stopped_in_one_step_in_the_order_they_arrive():
    """Constant updates (-1, -2) from (0.3, 0.4): both cross their bounds before the
    first output time, 0.35; component 1 is stopped at t = 0.2, component 0 at 0.3,
    each exactly on its bound."""
    sol = solve_projected(lambda t, y: [-1.0, -2.0], (0.0, 1.0), [0.3, 0.4], 0, ([0.0, 0.0], None),
                          t_eval=[0.0, 0.35, 1.0], rtol=1e-9, atol=1e-11)
    assert [(s.i, s.kind) for s in sol.switches] == [(1, "hold"), (0, "hold")]
    np.testing.assert_allclose([s.t for s in sol.switches], [0.2, 0.3], atol=1e-12)
    assert np.array_equal(sol.y, [[0.3, 0.0, 0.0], [0.4, 0.0, 0.0]])


def test_sliding_on_a_bound_is_reported_as_chattering():
    """u = +1 on the bound and -1 above it: every release is followed at once by a new
    stop (a sliding motion on the bound), and the cap on switches ends the run."""
    sol = solve_projected(lambda t, y: [1.0 if y[0] <= 0.0 else -1.0], (0.0, 1.0), [0.0], 0,
                          ([0.0], None), t_eval=np.linspace(0, 1, 11), rtol=1e-9, atol=1e-11,
                          max_switches=50)
    assert sol.status == -1 and "more than 50 times" in sol.message
    assert {s.kind for s in sol.switches} == {"hold", "release"}


def test_chattering_is_reported_not_looped():
    sol = solve_projected(lambda t, y: [np.cos(50 * t) - 0.1], (0.0, 10.0), [0.0], 0, ([0.0], None),
                          t_eval=np.linspace(0, 10, 11), rtol=1e-8, atol=1e-10, max_switches=20)
    assert sol.status == -1 and "more than 20 times" in sol.message


def test_bad_method_and_layout_are_rejected():
    with pytest.raises(ValueError, match="method"):
        solve_projected(lambda t, y: [1.0], (0.0, 1.0), [0.0], 0, ([0.0], None), t_eval=[0.0, 1.0],
                        method="odeint")
    with pytest.raises(ValueError, match="does not fit"):
        solve_projected(lambda t, y: [1.0], (0.0, 1.0), [0.0], 1, ([0.0], None), t_eval=[0.0, 1.0])


PEND = Pendulum(J=1.0, b=0.2, mgl=3.0)
LOWER = np.array([0.0, 0.0, 1.0])
REF = Trajectory.sinusoids([[1.0, 0.5]], [[1.0, 2.3]])


def _transient(t_final=30.0, **kw):
    ctrl = AdaptiveTracking(PEND, Lambda=1.0, K_D=2.0, P=np.diag([5.0, 5.0, 20.0]),
                            a_hat0=[0.0, 0.0, 8.0], bounds=(LOWER, None))
    return simulate(PEND, ctrl, t_final, [0.0], reference=REF, n_out=int(100 * t_final) + 1, **kw)


def test_problem4_transient_stays_in_the_set_at_every_tolerance():
    """Problem 4's test case: the returned estimate never leaves the set by more than
    1e-10 for rtol 1e-5 ... 1e-9, and the tracking is that of a tight solution."""
    tight = _transient(method="DOP853", rtol=1e-12, atol=1e-14)
    for rtol in (1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        r = _transient(method="DOP853", rtol=rtol, atol=rtol / 100)
        assert max(_excursion(a, LOWER, None) for a in r.a_hat) <= 1e-10, rtol
        assert len(r.extra["switches"]) >= 6
        assert np.abs(r.q - tight.q).max() < 1e3 * rtol
        assert 2.1e-4 < abs(r.q_tilde[-1, 0]) < 2.4e-4      # the final error of the chapter


def test_problem4_transient_fused_generic_and_methods_agree():
    """The first 8 s hold six switches; the generic loop (controller.nominal) and
    the fused one switch alike, and so do other solve_ivp methods."""
    tight = _transient(8.0, method="DOP853", rtol=1e-10, atol=1e-12)
    generic = _transient(8.0, method="DOP853", rtol=1e-10, atol=1e-12, fused=False)
    assert tight.extra["fused"] and not generic.extra["fused"]
    assert np.abs(tight.q - generic.q).max() < 1e-8
    kinds = [(s.i, s.kind) for s in tight.extra["switches"]]
    assert len(kinds) >= 6 and kinds == [(s.i, s.kind) for s in generic.extra["switches"]]
    for method in ("RK45", "LSODA"):
        r = _transient(8.0, method=method, rtol=1e-8, atol=1e-10)
        assert np.min(r.a_hat - LOWER) >= -1e-10 and np.abs(r.q - tight.q).max() < 1e-5


@pytest.mark.parametrize("method", ["RK23", "RK45", "Radau", "BDF", "LSODA"])
def test_problem4_transient_at_a_loose_tolerance_with_every_method(method):
    """At rtol 1e-5, RK45's and Radau's dense output dipped below the bound just
    after a release, and the run stopped ("switched 7 times without advancing"):
    the step is now retried shorter. Every method switches as DOP853 does."""
    ref_sw = [(s.i, s.kind) for s in _transient(8.0, method="DOP853", rtol=1e-10,
                                                 atol=1e-12).extra["switches"]]
    r = _transient(8.0, method=method, rtol=1e-5, atol=1e-7)
    assert max(_excursion(a, LOWER, None) for a in r.a_hat) <= 1e-10
    assert [(s.i, s.kind) for s in r.extra["switches"]] == ref_sw


def test_simulate_rejects_odeint_for_a_projected_law():
    with pytest.raises(ValueError, match="method.*'odeint'"):
        _transient(method="odeint")


def test_a_failed_solver_is_reported():
    """y' = 1 + y^2 from 0 blows up at pi/2: the status says so, and where."""
    sol = solve_projected(lambda t, y: [1.0 + y[0] ** 2], (0.0, 3.0), [0.0], 0, ([-1.0], None),
                          t_eval=np.linspace(0, 3, 4), rtol=1e-8, atol=1e-10)
    assert sol.status == -1 and sol.message.startswith("DOP853 failed at t = 1.57")
