"""The fused right-hand side (armlib.sim.fused) reproduces the generic loop."""

import numpy as np
import pytest

from armlib import AdaptivePD, AdaptiveTracking, Pendulum, TwoLinkArm, Trajectory, simulate
from armlib.sim.fused import compile_closed_loop


def cases():
    arm = TwoLinkArm(m1=1.2, m2=0.8, D=[[0.3, 0.05], [0.05, 0.2]])
    ref = Trajectory.problem2()
    P = np.diag([1.0, 0.5, 0.5, 20.0, 10.0])
    yield "tracking", arm, AdaptiveTracking(arm, [[5.0, 0.5], [0.5, 4.0]], [[10.0, 1.0], [1.0, 8.0]], P), ref
    yield "pd", arm, AdaptivePD(arm, 3.0, K_p=[30.0, 20.0], K_d=[10.0, 6.0], P=P), ref
    yield "fixed", arm, AdaptiveTracking(arm, 5.0, 10.0, 0.1, a_hat0=arm.a * 0.9, adapt=False), ref
    pend = Pendulum(J=1.0, b=0.5, mgl=3.0)
    sines = Trajectory.sinusoids([[1.0, 0.5]], [[1.0, 2.3]])
    yield "pendulum", pend, AdaptiveTracking(pend, 2.0, 5.0, [1.0, 1.0, 5.0]), sines
    yield "projected", pend, AdaptiveTracking(pend, 2.0, 5.0, [1.0, 1.0, 5.0], a_hat0=[0.0, 0.0, 8.0],
                                              bounds=([0.0, 0.0, 1.0], None)), sines


@pytest.mark.parametrize("name, plant, ctrl, ref", list(cases()), ids=lambda v: v if isinstance(v, str) else "")
def test_fused_equals_generic(name, plant, ctrl, ref):
    q0 = np.full(plant.n, 0.2)
    kw = dict(reference=ref, n_out=301, rtol=1e-10, atol=1e-12, method="DOP853" if name == "projected" else None)
    fused = simulate(plant, ctrl, 4.0, q0, **kw)
    generic = simulate(plant, ctrl, 4.0, q0, fused=False, **kw)
    assert fused.extra["fused"] and not generic.extra["fused"]
    np.testing.assert_allclose(fused.q, generic.q, atol=1e-8)
    np.testing.assert_allclose(fused.a_hat, generic.a_hat, atol=1e-7)
    np.testing.assert_allclose(fused.tau, generic.tau, rtol=1e-7, atol=1e-7)
    # the fused loop evaluates the same right-hand side, to rounding
    loop = compile_closed_loop(plant, ctrl, ref)
    x = np.concatenate((q0, np.ones(plant.n), ctrl.z0 + 0.1))
    t = 0.7
    q, dq, z = x[:plant.n], x[plant.n:2 * plant.n], x[2 * plant.n:]
    tau, dz = ctrl(t, q, dq, z, ref(t))
    expected = np.concatenate((dq, plant.forward(q, dq, tau), dz))
    np.testing.assert_allclose(loop.rhs(t, x), expected, rtol=1e-12, atol=1e-12)


def test_a_subclass_that_overrides_call_is_not_fused():
    arm, ref = TwoLinkArm(), Trajectory.problem2()

    class Leaky(AdaptiveTracking):
        def __call__(self, t, q, dq, z, ref):
            tau, dz = super().__call__(t, q, dq, z, ref)
            return tau, dz - 0.1 * z

    r = simulate(arm, Leaky(arm, 5.0, 10.0, 0.1), 1.0, [0, 0], reference=ref, n_out=11)
    assert not r.extra["fused"]


def test_disturbance_uses_the_generic_loop():
    arm, ref = TwoLinkArm(), Trajectory.problem2()
    ctrl = AdaptiveTracking(arm, 5.0, 10.0, 0.1)
    r = simulate(arm, ctrl, 1.0, [0, 0], reference=ref, n_out=11, disturbance=lambda t, q, dq: np.ones(2))
    r0 = simulate(arm, ctrl, 1.0, [0, 0], reference=ref, n_out=11)
    assert not r.extra["fused"]
    assert np.abs(r.q - r0.q).max() > 1e-3  # the disturbance acted


def test_fused_projection_stops_the_update_on_the_bound():
    pend = Pendulum(J=1.0, b=0.5, mgl=3.0)
    ref = Trajectory.sinusoids([[1.0, 0.5]], [[1.0, 2.3]])
    kw = dict(a_hat0=[0.0, 0.0, 8.0])
    free = AdaptiveTracking(pend, 2.0, 5.0, [1.0, 1.0, 5.0], **kw)
    proj = AdaptiveTracking(pend, 2.0, 5.0, [1.0, 1.0, 5.0], bounds=([0.0, 0.0, 1.0], None), **kw)
    # a state with b^ on its bound and mgl^ below it, both nominal updates pointing out of the set
    for x in (np.array([0.3, -2.0, 1.0, 0.0, 0.5]), np.array([0.3, 2.0, 1.0, 0.0, 0.5])):
        nominal = np.asarray(compile_closed_loop(pend, free, ref).rhs(0.1, x))
        projected = np.asarray(compile_closed_loop(pend, proj, ref).rhs(0.1, x))
        out = [i for i, lo in ((3, 0.0), (4, 1.0)) if x[i] <= lo and nominal[i] < 0]
        assert out, "the case must exercise the projection"
        for i in range(5):
            assert projected[i] == (0.0 if i in out else nominal[i])
    r = simulate(pend, proj, 10.0, [0.0], reference=ref, n_out=501)
    assert r.extra["fused"]
    assert r.a_hat[:, 1].min() >= -1e-6 and r.a_hat[:, 2].min() >= 1.0 - 1e-6
    free_run = simulate(pend, free, 10.0, [0.0], reference=ref, n_out=501)
    assert free_run.a_hat[:, 1].min() < -0.01  # without projection b^ does leave the set
