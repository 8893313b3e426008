"""simulate's own checks: what the pieces return on every call, the output grid, the work cap over
the whole call, floating-point errors in the user's code left to the user, and the sampled loop."""

import time
import warnings

import numpy as np
import pytest

from armlib import AdaptiveTracking, Pendulum, Sensor, SimulationError, Trajectory, TwoLinkArm, simulate

ARM, REF = TwoLinkArm(), Trajectory.problem2()
CTRL = AdaptiveTracking(ARM, 5.0, 10.0, 0.1)


class After:
    """A reference, controller or disturbance that returns ``bad`` from time 0.5 s on."""

    def __init__(self, inner, bad, n=2):
        self.inner, self.bad, self.n = inner, bad, n
        self.z0 = getattr(inner, "z0", np.zeros(0))

    def __call__(self, t, *args):
        out = self.inner(t, *args)
        return out if t < 0.5 else self.bad(out)

    def evaluate(self, times):
        return self.inner.evaluate(times)


def _swap(i, value):
    return lambda out: tuple(value if j == i else v for j, v in enumerate(out))


@pytest.mark.parametrize("piece, bad, error, match", [
    ("reference", _swap(0, np.zeros(3)), ValueError, r"reference's q_d must have shape \(2,\).*got shape \(3,\)"),
    ("reference", lambda out: out[:2], ValueError, r"reference\(t\) must return \(q_d, q'_d, q''_d\)"),
    ("controller", _swap(0, np.ones(3)), ValueError, r"controller's tau must have shape \(2,\).*got shape \(3,\)"),
    ("controller", _swap(1, np.ones(4)), ValueError, r"controller's dz must have shape \(5,\).*got shape \(4,\)"),
    ("controller", _swap(0, np.array([1j, 0.0])), ValueError, r"controller's tau must be a real number"),
    ("controller", lambda out: None, ValueError, r"controller must return a pair \(tau, dz\), got None"),
    ("controller", _swap(0, np.array([np.inf, 0.0])), SimulationError, r"the controller returned a non-finite"),
    ("disturbance", lambda w: w + 1j, ValueError, r"disturbance must be a real number"),
    ("disturbance", lambda w: np.ones(3), ValueError, r"disturbance must have shape \(2,\).*got shape \(3,\)"),
    ("disturbance", lambda w: w * np.nan, SimulationError, r"the disturbance returned a non-finite"),
])
def test_what_a_piece_returns_mid_run_is_checked_on_every_call(piece, bad, error, match):
    kw = dict(reference=REF, controller=CTRL, disturbance=lambda t, q, dq: np.zeros(2))
    kw[piece] = After(kw[piece], bad)
    with pytest.raises(error, match=match) as info:
        simulate(ARM, kw.pop("controller"), 1.0, [0.0, 0.0], n_out=11, **kw)
    assert "t = 0.5" in str(info.value) or any("t = 0.5" in note for note in getattr(info.value, "__notes__", []))


def test_floating_point_errors_in_the_users_code_stay_the_users():
    """A friction compensation that divides by |q'| at q' = 0 warns as numpy does, and runs."""
    def friction(t, q, dq):
        return np.where(dq == 0, 0.0, 0.5 * dq / np.abs(dq))

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = simulate(ARM, CTRL, 0.5, [0.0, 0.0], reference=REF, n_out=11, disturbance=friction)
    assert np.all(np.isfinite(r.q))
    with pytest.warns(RuntimeWarning, match="invalid value"):
        simulate(ARM, CTRL, 0.5, [0.0, 0.0], reference=REF, n_out=11, disturbance=friction)


@pytest.mark.parametrize("t_eval, t_final, expect", [
    ([0.0], 0.3, [0.0]),
    (np.arange(0.0, 0.35, 0.1), 0.3, [0.0, 0.1, 0.2, 0.3]),     # the last point one ulp beyond t_final
    ([0.3], 0.3, [0.3]),
])
@pytest.mark.parametrize("method", ["odeint", "RK45"])
def test_time_grids_at_the_edges(t_eval, t_final, expect, method):
    r = simulate(ARM, CTRL, t_final, [0.1, 0.0], reference=REF, t_eval=t_eval, method=method)
    np.testing.assert_allclose(r.t, expect, rtol=0, atol=1e-15)
    assert r.q.shape == (len(expect), 2) and r.t[-1] <= t_final
    if expect == [0.0]:
        assert np.array_equal(r.q[0], [0.1, 0.0])


@pytest.mark.parametrize("t_eval", [[0.0, 0.3 + 1e-9], [0.0, 0.31]])
def test_a_grid_beyond_t_final_is_refused(t_eval):
    with pytest.raises(ValueError, match="t_eval"):
        simulate(ARM, CTRL, 0.3, [0.0, 0.0], reference=REF, t_eval=t_eval)


def test_n_out_with_t_eval_is_refused():
    with pytest.raises(ValueError, match="n_out must be None when t_eval is given"):
        simulate(ARM, CTRL, 0.3, [0.0, 0.0], reference=REF, t_eval=[0.0, 0.3], n_out=11)


def test_the_work_cap_covers_the_torques_on_the_output_grid():
    slow = After(CTRL, lambda out: out)           # a controller of the user's: the generic loop
    start = time.perf_counter()
    with pytest.raises(SimulationError, match="max_seconds"):
        simulate(ARM, slow, 1.0, [0.0, 0.0], reference=REF, n_out=10**6, max_seconds=2.0)
    assert time.perf_counter() - start < 30.0     # (a bound far above the cap: no timing is asserted)
    with pytest.raises(SimulationError, match="max_nfev"):
        simulate(ARM, slow, 1.0, [0.0, 0.0], reference=REF, n_out=20_000, max_nfev=15_000)


PEND = Pendulum(J=1.0, b=0.2, mgl=3.0)
LOWER = np.array([0.0, 0.0, 1.0])


@pytest.mark.parametrize("rate", [20.0, 100.0, 1000.0])
def test_a_sampled_loop_keeps_the_estimate_in_the_set(rate):
    ref = Trajectory.sinusoids([[1.0, 0.5]], [[1.0, 2.3]])
    kw = dict(Lambda=1.0, K_D=2.0, P=np.diag([5.0, 5.0, 20.0]), a_hat0=[0.0, 0.0, 8.0])
    free = simulate(PEND, AdaptiveTracking(PEND, **kw), 6.0, [0.0], reference=ref, n_out=601,
                    sensor=Sensor(rate))
    proj = simulate(PEND, AdaptiveTracking(PEND, **kw, bounds=(LOWER, None)), 6.0, [0.0], reference=ref,
                    n_out=601, sensor=Sensor(rate))
    assert np.min(free.a_hat - LOWER) < -0.1                 # without the bounds it leaves the set
    assert np.min(proj.a_hat - LOWER) == 0.0                 # with them it reaches the bound, never beyond
    held = np.isclose(proj.a_hat[:, 1], 0.0, atol=0)
    assert held.any() and not held.all()


def test_a_sampled_loop_reports_the_torque_applied_up_to_t_final():
    r = simulate(ARM, CTRL, 0.1, [0.0, 0.0], reference=REF, n_out=11, sensor=Sensor(100.0))
    np.testing.assert_array_equal(r.tau[-1], r.tau[-2])     # the hold from 0.09 s to 0.1 s


@pytest.mark.parametrize("rate, t_final", [(1e6, 1e-4), (1e9, 1e-8), (10.0, 1e-6)])
def test_a_sampled_loop_with_a_fast_sensor_or_a_short_run_integrates_it(rate, t_final):
    r = simulate(ARM, After(CTRL, lambda o: o), t_final, [0.5, 0.0], reference=REF, n_out=3,
                 sensor=Sensor(rate, max_step=t_final / 4))
    falling = simulate(ARM, CTRL, t_final, [0.5, 0.0], reference=REF, n_out=3, rtol=1e-12, atol=1e-14)
    assert r.nfev > 0 and np.all(r.dq[1:] != 0.0)
    np.testing.assert_allclose(r.q, falling.q, rtol=0, atol=1e-9)


def test_a_sensor_too_fast_for_the_run_is_refused_before_any_work():
    with pytest.raises(ValueError, match="at most 1e\\+07 samples"):
        simulate(ARM, CTRL, 1.0, [0.0, 0.0], reference=REF, sensor=Sensor(1e308))


def test_a_fixed_estimate_with_bounds_has_nothing_to_project():
    ctrl = AdaptiveTracking(PEND, 1.0, 2.0, [5.0, 5.0, 20.0], a_hat0=[1.0, 0.2, 3.0], adapt=False,
                            bounds=(LOWER, None))
    ref = Trajectory.sinusoids([[1.0, 0.5]], [[1.0, 2.3]])
    r = simulate(PEND, ctrl, 1.0, [0.0], reference=ref, n_out=11)
    assert r.z.shape == (11, 0) and np.array_equal(r.a_hat[-1], [1.0, 0.2, 3.0])
