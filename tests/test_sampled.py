"""armlib.sim.sampled: actuator torque limits and the sampled, noisy sensor, as simulate options."""

import math

import numpy as np
import pytest

from armlib import AdaptiveTracking, SimulationError, Trajectory, TwoLinkArm, simulate
from armlib.sim.sampled import Sensor, TorqueLimit

P = np.diag([1.0, 1.0, 1.0, 1000.0, 1000.0])


@pytest.fixture(scope="module")
def loop():
    arm, ref = TwoLinkArm(), Trajectory.problem2()
    return arm, ref, AdaptiveTracking(arm, Lambda=5.0, K_D=10.0, P=P)


class Recorder:
    """A controller with no state that applies ``tau(t)`` and records what it reads."""

    z0 = np.zeros(0)

    def __init__(self, tau=lambda t: np.zeros(2)):
        self.tau, self.seen = tau, []

    def __call__(self, t, q, dq, z, ref):
        self.seen.append((t, q.copy(), dq.copy()))
        return self.tau(t), z


def test_torque_limit_clips_and_rejects_bad_limits():
    lim = TorqueLimit([30.0, 5.0], 2)
    assert np.array_equal(lim(np.array([45.0, -10.0])), [30.0, -5.0])
    assert np.array_equal(lim(np.array([[1.0, 2.0], [-40.0, 7.0]])), [[1.0, 2.0], [-30.0, 5.0]])
    for bad in (-1.0, 0.0, [30.0, np.nan], [30.0, -1.0], [30.0, 30.0, 30.0], "30"):
        with pytest.raises(ValueError, match="tau_max"):
            TorqueLimit(bad, 2)


def test_saturated_run_applies_the_limit(loop):
    arm, ref, ctrl = loop
    free = simulate(arm, ctrl, 1.0, [0.0, 0.0], reference=ref, n_out=201)
    assert np.abs(free.tau).max() > 100.0                   # the start from rest needs > 100 N m
    sat = simulate(arm, ctrl, 1.0, [0.0, 0.0], reference=ref, n_out=201, tau_max=30.0)
    assert np.abs(sat.tau).max() == pytest.approx(30.0)     # the applied torque, clipped
    assert np.abs(sat.q - free.q).max() > 0.01               # and the plant felt the difference
    per_joint = simulate(arm, ctrl, 1.0, [0.0, 0.0], reference=ref, n_out=201, tau_max=[80.0, 30.0])
    assert np.abs(per_joint.tau[:, 0]).max() <= 80.0 and np.abs(per_joint.tau[:, 1]).max() <= 30.0
    assert np.abs(per_joint.tau[:, 0]).max() > 30.0


def test_a_limit_never_reached_changes_nothing(loop):
    arm, ref, ctrl = loop
    free = simulate(arm, ctrl, 1.0, [0.0, 0.0], reference=ref, n_out=201)
    wide = simulate(arm, ctrl, 1.0, [0.0, 0.0], reference=ref, n_out=201, tau_max=1e6)
    assert not wide.extra["fused"] and free.extra["fused"]
    assert np.abs(wide.q - free.q).max() < 1e-6
    assert np.abs(wide.tau - free.tau).max() < 1e-4


@pytest.mark.parametrize("kw, match", [
    (dict(rate=0.0), "rate"), (dict(rate=-100.0), "rate"), (dict(rate=np.nan), "rate"),
    (dict(rate=1000.0, sigma_q=np.nan), "sigma_q"), (dict(rate=1000.0, sigma_q=-1e-3), "sigma_q"),
    (dict(rate=1000.0, sigma_dq=[1e-2, np.inf]), "sigma_dq"), (dict(rate=1000.0, sigma_dq="big"), "sigma_dq"),
    (dict(rate=1000.0, seed=-1), "seed"), (dict(rate=1000.0, seed=1.5), "seed"),
    (dict(rate=1000.0, max_step=0.0), "max_step"),
])
def test_sensor_rejects_bad_input(kw, match):
    with pytest.raises(ValueError, match=match):
        Sensor(**kw)


def test_simulate_rejects_bad_plant_side_options(loop):
    arm, ref, ctrl = loop
    run = dict(reference=ref, n_out=11)
    with pytest.raises(ValueError, match="tau_max"):
        simulate(arm, ctrl, 0.1, [0.0, 0.0], tau_max=-30.0, **run)
    with pytest.raises(ValueError, match="sigma_q"):
        simulate(arm, ctrl, 0.1, [0.0, 0.0], sensor=Sensor(1000.0, sigma_q=[1e-3] * 3), **run)
    with pytest.raises(ValueError, match="method"):
        simulate(arm, ctrl, 0.1, [0.0, 0.0], sensor=Sensor(1000.0), method="RK45", **run)
    with pytest.raises(ValueError, match="rate"):                 # 1e9 samples
        simulate(arm, ctrl, 1.0, [0.0, 0.0], sensor=Sensor(1e9), **run)


def test_noise_is_seeded_and_has_the_stated_deviation():
    s = Sensor(1000.0, sigma_q=[1e-3, 2e-3], sigma_dq=1e-2, seed=7)
    n_q, n_dq = s.noise(20000, 2)
    assert np.allclose(n_q.std(axis=0), [1e-3, 2e-3], rtol=0.03)
    assert np.allclose(n_dq.std(axis=0), 1e-2, rtol=0.03)
    assert np.abs(n_q.mean(axis=0)).max() < 5e-5
    again, _ = Sensor(1000.0, sigma_q=[1e-3, 2e-3], seed=7).noise(20000, 2)
    other, _ = Sensor(1000.0, sigma_q=[1e-3, 2e-3], seed=8).noise(20000, 2)
    assert np.array_equal(again, n_q) and not np.allclose(other, n_q)
    quiet_q, quiet_dq = Sensor(1000.0).noise(10, 2)
    assert not quiet_q.any() and not quiet_dq.any()


def test_the_controller_reads_the_noisy_state_at_the_sample_times():
    arm = TwoLinkArm()
    ctrl = Recorder()
    sensor = Sensor(100.0, sigma_q=1e-3, sigma_dq=1e-2, seed=3)
    r = simulate(arm, ctrl, 0.2, [0.3, -0.2], t_eval=np.linspace(0.0, 0.2, 21), sensor=sensor)
    readings = ctrl.seen[-20:]            # (simulate may probe the controller first)
    times = np.array([t for t, _, _ in readings])
    assert np.allclose(times, np.arange(20) / 100.0)        # one reading per sample, none at the end
    n_q, n_dq = sensor.noise(20, 2)
    read_q = np.array([q for _, q, _ in readings])
    read_dq = np.array([dq for _, _, dq in readings])
    assert np.allclose(read_q - r.q[:20], n_q, atol=1e-12)   # t_eval = the sample times here
    assert np.allclose(read_dq - r.dq[:20], n_dq, atol=1e-12)


def test_torque_is_held_between_samples():
    arm = TwoLinkArm()
    ctrl = Recorder(tau=lambda t: np.array([t, -t]))
    t_eval = np.linspace(0.0, 0.1, 41)                       # four outputs per 10 ms sample
    r = simulate(arm, ctrl, 0.1, [0.0, 0.0], t_eval=t_eval, sensor=Sensor(100.0))
    held = np.minimum(np.floor(t_eval * 100.0 + 1e-9), 9) / 100.0   # at 0.1 s: the torque held up to it
    assert np.allclose(r.tau[:, 0], held) and np.allclose(r.tau[:, 1], -held)


def test_gravity_held_by_a_disturbance_keeps_the_arm_still():
    arm = TwoLinkArm()
    r = simulate(arm, Recorder(), 0.5, [0.4, 0.7], n_out=11, sensor=Sensor(200.0),
                 disturbance=lambda t, q, dq: arm.g(q))
    assert np.abs(r.q - [0.4, 0.7]).max() < 1e-12
    fall = simulate(arm, Recorder(), 0.5, [0.4, 0.7], n_out=11, sensor=Sensor(200.0))
    assert np.abs(fall.q - [0.4, 0.7]).max() > 0.1


def test_noise_free_sampled_loop_tends_to_the_continuous_one(loop):
    arm, ref, ctrl = loop
    q0, dq0, _ = ref(0.0)
    cont = simulate(arm, ctrl, 1.0, q0, dq0, reference=ref, n_out=101, rtol=1e-10, atol=1e-12)
    gaps = []
    for rate in (200.0, 2000.0):
        r = simulate(arm, ctrl, 1.0, q0, dq0, reference=ref, n_out=101, sensor=Sensor(rate))
        assert r.extra["method"] == "sampled"
        gaps.append(np.abs(r.q - cont.q).max())
    assert gaps[1] < 1e-3
    assert 5.0 < gaps[0] / gaps[1] < 20.0                    # first order in 1/rate: the hold


def test_the_plant_integration_converges_between_samples():
    arm = TwoLinkArm()
    ctrl = Recorder(tau=lambda t: np.array([12.0 * np.cos(3 * t), 2.0]))   # the arm swings
    runs = {step: simulate(arm, ctrl, 1.0, [0.0, 0.0], n_out=51, sensor=Sensor(50.0, max_step=step))
            for step in (2e-2, 1e-3, 5e-4)}
    fine_gap = np.abs(runs[1e-3].q - runs[5e-4].q).max()
    assert fine_gap < 1e-9                                   # RK4 at 1 ms: converged
    assert np.abs(runs[2e-2].q - runs[5e-4].q).max() > 100 * fine_gap
    assert np.abs(runs[5e-4].q).max() > 0.5


def test_a_sampled_loop_that_blows_up_says_when(loop):
    arm = TwoLinkArm()
    huge = Recorder(tau=lambda t: np.full(2, 1e200))
    with pytest.raises(SimulationError, match="non-finite"):
        simulate(arm, huge, 1.0, [0.0, 0.0], n_out=11, sensor=Sensor(100.0))
    late = Recorder(tau=lambda t: np.full(2, 1e200 if t > 0.045 else 0.0))    # from the sample at 0.05 s
    with pytest.raises(SimulationError, match="non-finite") as info:
        simulate(arm, late, 1.0, [0.3, 0.0], n_out=11, sensor=Sensor(100.0))
    falling = simulate(arm, Recorder(), 0.05, [0.3, 0.0], n_out=2, sensor=Sensor(100.0))
    assert info.value.t_reached == pytest.approx(0.05)                         # the last finite state
    assert np.allclose(info.value.q, falling.q[-1]) and np.allclose(info.value.dq, falling.dq[-1])


def test_a_sampled_loop_keeps_to_the_work_cap(loop):
    arm, ref, ctrl = loop
    q0, dq0, _ = ref(0.0)
    run = dict(reference=ref, n_out=11, sensor=Sensor(1000.0))    # 1 s: 1000 RK4 steps, 4000 evaluations
    assert simulate(arm, ctrl, 1.0, q0, dq0, max_nfev=4000, **run).nfev == 4000
    with pytest.raises(SimulationError, match="max_nfev") as info:
        simulate(arm, ctrl, 1.0, q0, dq0, max_nfev=3999, **run)
    assert info.value.reason == "max_nfev"
    with pytest.raises(SimulationError, match="max_nfev") as info:
        simulate(arm, ctrl, 1.0, q0, dq0, max_nfev=2000, **run)            # half way
    err = info.value
    assert "sampled loop" in str(err) and "try method" not in str(err)
    assert 0.49 < err.t_reached <= 0.5 and np.abs(err.q - ref(err.t_reached)[0]).max() < 0.1
    with pytest.raises(SimulationError, match="max_seconds") as info:
        simulate(arm, ctrl, 1.0, q0, dq0, max_seconds=1e-9, **run)
    assert info.value.reason == "max_seconds" and info.value.t_reached < 1.0


def test_a_piece_that_raises_in_a_sampled_loop_is_named():
    arm = TwoLinkArm()

    def domain_error(t, q, dq):
        if t > 0.05:
            math.sqrt(-1.0)                        # ValueError: math domain error
        return np.zeros(2)
    with pytest.raises(SimulationError, match="disturbance raised ValueError") as info:
        simulate(arm, Recorder(), 0.1, [0.0, 0.0], n_out=11, sensor=Sensor(100.0), disturbance=domain_error)
    assert info.value.reason == "non-finite" and 0.04 <= info.value.t_reached <= 0.05   # the step that failed


def test_a_sampled_loop_that_fails_inside_a_step_reports_the_last_finite_sample():
    arm = TwoLinkArm()

    def push(t, q, dq):       # raises, as math.cos(inf) does, once the state is not finite: inside a step
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            raise OverflowError("the state is not finite")
        return np.full(2, 1e200 if t > 0.0505 else 0.0)
    with pytest.raises(SimulationError, match="non-finite") as info:
        simulate(arm, Recorder(), 1.0, [0.3, 0.0], n_out=11, sensor=Sensor(100.0), disturbance=push)
    assert info.value.reason == "non-finite"
    assert info.value.t_reached == pytest.approx(0.05) and np.all(np.isfinite(info.value.q))
