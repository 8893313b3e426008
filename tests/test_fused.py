"""The fused right-hand side (armlib.sim.fused) reproduces the generic loop, and is used only
when every piece's symbolic form stands for the numeric methods the generic loop calls."""

import numpy as np
import pytest
import sympy as sp

from armlib import AdaptivePD, AdaptiveTracking, Pendulum, SimulationError, TwoLinkArm, Trajectory, simulate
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
    kw = dict(reference=ref, n_out=301, rtol=1e-10, atol=1e-12)
    fused = simulate(plant, ctrl, 4.0, q0, **kw)
    generic = simulate(plant, ctrl, 4.0, q0, fused=False, **kw)
    assert (fused.loop, generic.loop) == ("fused", "generic")
    np.testing.assert_allclose(fused.q, generic.q, atol=1e-8)
    np.testing.assert_allclose(fused.a_hat, generic.a_hat, atol=1e-7)
    np.testing.assert_allclose(fused.tau, generic.tau, rtol=1e-7, atol=1e-7)
    # the fused loop evaluates the same right-hand side (the nominal update), to rounding
    loop, why = compile_closed_loop(plant, ctrl, ref)
    assert why is None
    x = np.concatenate((q0, np.ones(plant.n), ctrl.z0 + 0.1))
    t = 0.7
    q, dq, z = x[:plant.n], x[plant.n:2 * plant.n], x[2 * plant.n:]
    tau, dz = ctrl(t, q, dq, z, ref(t))
    expected = np.concatenate((dq, plant.forward(q, dq, tau), dz))
    np.testing.assert_allclose(loop.rhs(t, x), expected, rtol=1e-12, atol=1e-12)


class StiffArm(TwoLinkArm):
    """A joint-limit spring on joint 2 in forward only: its symbolic form no longer stands for it."""

    def forward(self, q, dq, tau):
        return super().forward(q, dq, tau - np.array([0.0, 50.0 * max(q[1] - 1.0, 0.0)]))


class ScaledModel(TwoLinkArm):
    def regressor(self, q, dq, dqr, ddqr):
        return 1.1 * super().regressor(q, dq, dqr, ddqr)


class Delayed(Trajectory):
    def __call__(self, time):
        return super().__call__(max(time - 0.2, 0.0))

    def evaluate(self, times):
        return super().evaluate(np.maximum(np.asarray(times) - 0.2, 0.0))


class Softer(AdaptiveTracking):
    def _feedback(self, qt, dqt, s, G):
        return -0.5 * (G["K_D"] @ s)


class Leaky(AdaptiveTracking):
    def __call__(self, t, q, dq, z, ref):
        tau, dz = super().__call__(t, q, dq, z, ref)
        return tau, dz - 0.1 * z


def overrides():
    arm, ref = TwoLinkArm(), Trajectory.problem2()
    yield "plant forward", StiffArm(), AdaptiveTracking(arm, 5.0, 10.0, 0.1), ref, "forward"
    yield "model regressor", arm, AdaptiveTracking(ScaledModel(), 5.0, 10.0, 0.1), ref, "regressor"
    yield "reference call", arm, AdaptiveTracking(arm, 5.0, 10.0, 0.1), Delayed(list(ref.q_d)), "__call__"
    yield "controller feedback", arm, Softer(arm, 5.0, 10.0, 0.1), ref, "_feedback"
    yield "controller call", arm, Leaky(arm, 5.0, 10.0, 0.1), ref, "__call__"


@pytest.mark.parametrize("name, plant, ctrl, ref, method", list(overrides()),
                         ids=lambda v: v if isinstance(v, str) and " " in v else "")
def test_an_overridden_numeric_method_runs_the_generic_loop(name, plant, ctrl, ref, method):
    """The subclass's own method is what runs: the result is the generic loop's, bit for bit,
    and it differs from the run of the base classes."""
    kw = dict(reference=ref, n_out=21)
    r = simulate(plant, ctrl, 2.0, [0.0, 0.0], **kw)
    assert r.loop == "generic" and method in r.extra["why_generic"]
    generic = simulate(plant, ctrl, 2.0, [0.0, 0.0], fused=False, **kw)
    np.testing.assert_array_equal(r.q, generic.q)
    base = simulate(TwoLinkArm(), AdaptiveTracking(TwoLinkArm(), 5.0, 10.0, 0.1), 2.0, [0.0, 0.0],
                    reference=Trajectory.problem2(), n_out=21)
    assert base.loop == "fused" and np.abs(base.q - r.q).max() > 1e-3


class ConstantTorque:
    """A model of the user's own: Y = I, numeric and symbolic forms declared together."""

    n = n_params = 2

    def __init__(self, scale=1.0):
        self.scale = scale

    def regressor(self, q, dq, dqr, ddqr):
        return self.scale * np.eye(2)

    def symbolic_regressor(self):
        args = [list(sp.symbols(f"{v}1:3", real=True)) for v in ("q", "dq", "dqr", "ddqr")]
        return sp.eye(2), tuple(args)


def test_a_users_own_consistent_model_is_fused():
    arm, ref = TwoLinkArm(), Trajectory.problem2()
    r = simulate(arm, AdaptiveTracking(ConstantTorque(), 5.0, 10.0, 50.0), 1.0, [0, 0], reference=ref, n_out=11)
    assert r.loop == "fused"


def test_a_symbolic_form_that_disagrees_is_a_simulation_error_naming_the_piece():
    arm, ref = TwoLinkArm(), Trajectory.problem2()
    ctrl = AdaptiveTracking(ConstantTorque(scale=2.0), 5.0, 10.0, 50.0)   # its regressor is 2 I, not I
    with pytest.raises(SimulationError, match=r"disagrees with the generic loop .* the controller") as info:
        simulate(arm, ctrl, 1.0, [0, 0], reference=ref, n_out=11)
    assert info.value.reason == "self-check" and "fused=False" in str(info.value)
    assert simulate(arm, ctrl, 1.0, [0, 0], reference=ref, n_out=11, fused=False).loop == "generic"


def test_disturbance_uses_the_generic_loop():
    arm, ref = TwoLinkArm(), Trajectory.problem2()
    ctrl = AdaptiveTracking(arm, 5.0, 10.0, 0.1)
    r = simulate(arm, ctrl, 1.0, [0, 0], reference=ref, n_out=11, disturbance=lambda t, q, dq: np.ones(2))
    r0 = simulate(arm, ctrl, 1.0, [0, 0], reference=ref, n_out=11)
    assert r.loop == "generic" and "disturbance" in r.extra["why_generic"]
    assert np.abs(r.q - r0.q).max() > 1e-3  # the disturbance acted
