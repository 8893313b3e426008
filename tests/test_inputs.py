"""Bad input gets a ValueError naming the argument, never a wrong number."""

import warnings

import numpy as np
import pytest
import sympy as sp

from armlib import (AdaptivePD, AdaptiveTracking, Pendulum, PlanarArm, SimulationError, TwoLinkArm,
                    Trajectory, simulate)
from armlib.models.symbolic import matrix_symbols, vector_symbols

GOOD = dict(l=[1, 1], m=[1, 1], lc=[0.5, 0.5], I=[0.1, 0.1])


@pytest.mark.parametrize("field, value, match", [
    ("l", [1, 0], "l"), ("l", [1, -1], "l"), ("m", [1, 0], "m"), ("I", [0.1, -0.1], "I"),
    ("lc", [-0.5, 0.5], "lc"), ("m", [1, 1, 1], "m"), ("lc", [0.5], "lc"), ("I", [0.1, np.nan], "I"),
    ("l", [1, np.inf], "l"), ("l", [[1, 1]], "l"), ("m", "heavy", "m"),
])
def test_planar_arm_rejects_bad_parameters(field, value, match):
    with pytest.raises(ValueError, match=match):
        PlanarArm(**{**GOOD, field: value})


@pytest.mark.parametrize("kw, match", [
    (dict(m1=0), "m1"), (dict(l2=-1), "l2"), (dict(I1=np.nan), "I1"), (dict(gravity=np.inf), "gravity"),
    (dict(D=[[1, 2], [0, 1]]), "D.*symmetric"), (dict(D=[[-1, 0], [0, 1]]), "D"),
])
def test_two_link_rejects_bad_parameters(kw, match):
    with pytest.raises(ValueError, match=match):
        TwoLinkArm(**kw)


def test_pendulum_rejects_bad_parameters():
    with pytest.raises(ValueError, match="J"):
        Pendulum(J=0, b=0.1, mgl=1)
    with pytest.raises(ValueError, match="b"):
        Pendulum(J=1, b=-0.1, mgl=1)
    with pytest.raises(ValueError, match="mgl"):
        Pendulum(J=1, b=0.1, mgl=np.nan)


NOT_REAL = [None, True, np.True_, "1", "10", b"1", 1j, np.complex128(1.0), [1, "a"], [1j, 0], [True, False],
            [True, 0], [1.0, True], (np.True_, 2), [[1, 0], [True, 1]],   # numpy: int or float arrays
            [[1, 2], [3]], {"a": 1}, object(), [sp.Float(1), "2"], [sp.Integer(1), True],
            [sp.Integer(1), None],
            [sp.Integer(1), sp.I], sp.Symbol("x"), sp.I]


@pytest.mark.parametrize("value", NOT_REAL, ids=repr)
def test_scalars_refuse_what_is_not_a_real_number(value):
    """Case 13 of issue 18: None, bools, strings and complex numbers are refused, named, shown."""
    with pytest.raises(ValueError, match=r"^J must be a (single )?real number.*got"):
        Pendulum(J=value, b=0.1, mgl=1.0)
    with pytest.raises(ValueError, match=r"^m1 must be a (single )?real number"):
        TwoLinkArm(m1=value)


@pytest.mark.parametrize("value", NOT_REAL, ids=repr)
def test_gains_and_vectors_refuse_what_is_not_real(value):
    arm = TwoLinkArm()
    with pytest.raises(ValueError, match=r"^K_D must be a real number or an array of real numbers, got"):
        AdaptiveTracking(arm, 5.0, value, 0.1)
    with pytest.raises(ValueError, match=r"^q must be a real number"):
        arm.H(value)
    with pytest.raises(ValueError, match=r"^m must be a real number"):
        PlanarArm(**{**GOOD, "m": value})


def test_the_refusal_shows_the_value():
    with pytest.raises(ValueError, match=r"K_D .* got 1j$"):
        AdaptiveTracking(TwoLinkArm(), 5.0, 1j, 0.1)
    with pytest.raises(ValueError, match=r"K_D .* got \[1, 'a'\]$"):
        AdaptiveTracking(TwoLinkArm(), 5.0, [1, "a"], 0.1)
    with pytest.raises(ValueError, match=r"^J must be a real number or an array of real numbers, got None$"):
        Pendulum(J=None, b=0.1, mgl=1.0)   # not "got nan"


def test_real_numbers_of_other_types_are_accepted():
    import fractions

    p = Pendulum(J=sp.Rational(3, 2), b=np.float32(0.25), mgl=fractions.Fraction(1, 2))
    assert (p.J, p.b, p.mgl) == (1.5, 0.25, 0.5)
    c = AdaptiveTracking(TwoLinkArm(m1=np.int64(2)), [5, 6], np.array([10, 20]), sp.Float(0.1))
    assert np.array_equal(c.K_D, np.diag([10.0, 20.0]))


@pytest.mark.parametrize("kw, match", [
    (dict(m=[1, 1, 1]), "m must have one entry per link, 2 like l, got 3"),
    (dict(lc=[0.5]), "lc must have one entry per link"), (dict(m="heavy"), "m must be a real number"),
    (dict(l=[1.0] * 7), "l must hold one length per link, 1 to 6"),
])
def test_planar_arm_names_the_length_mismatch(kw, match):
    with pytest.raises(ValueError, match=match):
        PlanarArm(**{**GOOD, **kw})


def test_an_arm_without_links_is_refused_by_name():
    """Case 15: PlanarArm(l=[]) names l (it said "n must be a positive integer", from symbolic)."""
    with pytest.raises(ValueError, match=r"^l must hold one length per link, 1 to 6 links .*got 0"):
        PlanarArm(l=[], m=[], lc=[], I=[])


@pytest.mark.parametrize("value", ["no", 1, None, np.array([True])])
def test_adapt_must_be_a_bool(value):
    with pytest.raises(ValueError, match="adapt must be True or False"):
        AdaptiveTracking(TwoLinkArm(), 5.0, 10.0, 0.1, adapt=value)


@pytest.mark.parametrize("call, match", [
    (lambda a: a.H([0.1]), "q.*length 2"),
    (lambda a: a.H([0.1, np.nan]), "q.*finite"),
    (lambda a: a.C([0, 0], [0, 0, 0]), "dq"),
    (lambda a: a.position([0, 0], 3), "k"),
    (lambda a: a.position([0, 0], 0), "k"),
    (lambda a: a.jacobian([0, 0], 1.5), "k"),
    (lambda a: a.Y([0, 0], [0, 0], [0, 0], [0]), "ddqr"),
    (lambda a: a.forward_dynamics([0, 0], [0, 0], [1, np.inf]), "tau"),
    (lambda a: a.energy([[0, 0]], [0, 0]), "q"),
])
def test_methods_reject_bad_arrays(call, match):
    with pytest.raises(ValueError, match=match):
        call(TwoLinkArm())


@pytest.mark.parametrize("gain, value", [
    ("K_D", [[10, 1], [0, 10]]),   # not symmetric
    ("K_D", [[1, 2], [2, 1]]),     # indefinite
    ("Lambda", -5.0),
    ("Lambda", 0.0),
    ("P", np.ones(4)),             # wrong size for 5 parameters
    ("P", [0.1, 0.1, 0.1, 0.1, np.nan]),
])
def test_gains_must_be_symmetric_positive_definite(gain, value):
    kw = dict(Lambda=5.0, K_D=10.0, P=0.1)
    kw[gain] = value
    with pytest.raises(ValueError, match=gain):
        AdaptiveTracking(TwoLinkArm(), **kw)


def test_adaptive_pd_gain_checks():
    with pytest.raises(ValueError, match="K_p"):
        AdaptivePD(TwoLinkArm(), Lambda=1.0, K_p=[[1, 0], [0, -1]], K_d=1.0, P=1.0)
    with pytest.raises(ValueError, match="a_hat0"):
        AdaptivePD(TwoLinkArm(), Lambda=1.0, K_p=1.0, K_d=1.0, P=1.0, a_hat0=[0, 0])


def test_simulate_rejects_bad_arguments():
    arm = TwoLinkArm()
    ctrl = AdaptiveTracking(arm, 5.0, 10.0, 0.1)
    ref = Trajectory.problem2()
    with pytest.raises(ValueError, match="q0"):
        simulate(arm, ctrl, 1.0, [0, 0, 0], reference=ref)
    with pytest.raises(ValueError, match="t_final"):
        simulate(arm, ctrl, -1.0, [0, 0], reference=ref)
    with pytest.raises(ValueError, match="reference"):
        simulate(arm, ctrl, 1.0, [0, 0], reference=Trajectory.constant([0.0]))
    with pytest.raises(ValueError, match="t_eval"):
        simulate(arm, ctrl, 1.0, [0, 0], reference=ref, t_eval=[0.0, 2.0])


@pytest.mark.parametrize("kw, match", [
    (dict(rtol=np.nan), "rtol.*finite"), (dict(atol=np.nan), "atol.*finite"), (dict(rtol=np.inf), "rtol"),
    (dict(rtol=10.0), "rtol.*<= 0.1"), (dict(rtol=0.5), "rtol"), (dict(atol=1e3), "atol.*<= 0.1"),
    (dict(rtol=-1.0), "rtol"), (dict(rtol=0.0, atol=0.0), "rtol"), (dict(atol=0.0), "atol.*> 0"),
    (dict(rtol=1e-20), "rtol.*>= 2.22e-14"), (dict(rtol="1e-8"), "rtol"),
    (dict(atol=[1e-8] * 3), "atol.*length 9"), (dict(max_step=0.0), "max_step.*positive"),
    (dict(max_step=-1.0), "max_step"), (dict(max_step=np.nan), "max_step"),
    (dict(t_eval=[]), "t_eval.*at least one"), (dict(t_eval=[0.5, 0.2]), "t_eval.*increase"),
    (dict(n_out=10**9), "n_out.*2..1000000"), (dict(n_out=1), "n_out"), (dict(n_out=10.0), "n_out.*integer"),
    (dict(n_out=True), "n_out"), (dict(t_eval=np.linspace(0, 1, 10**6 + 1)), "t_eval.*at most"),
    (dict(method="RK99"), "method.*odeint, RK23"), (dict(method=45), "method"),
])
def test_simulate_checks_its_solver_arguments(kw, match, no_warnings):
    """Case 1, 2, 5, 11, 12 of issue 18: each a ValueError naming the argument, before any work
    (rtol=nan gave q ~ 1e80 and a RuntimeWarning, rtol=-1 'LSODA: Illegal input' and an ODEintWarning)."""
    arm = TwoLinkArm()
    ctrl = AdaptiveTracking(arm, 5.0, 10.0, 0.1)
    with pytest.raises(ValueError, match=match):
        simulate(arm, ctrl, 1.0, [0, 0], reference=Trajectory.problem2(), **kw)


def test_simulate_accepts_the_edges_of_its_solver_arguments():
    arm = TwoLinkArm()
    ctrl = AdaptiveTracking(arm, 5.0, 10.0, 0.1)
    ref = Trajectory.problem2()
    r = simulate(arm, ctrl, 0.5, [0, 0], reference=ref, t_eval=[0.5], max_step=np.inf, atol=np.full(9, 1e-10))
    assert r.q.shape == (1, 2)
    coarse = simulate(arm, ctrl, 0.5, [0, 0], reference=ref, n_out=11, rtol=0.1, atol=0.1)
    fine = simulate(arm, ctrl, 0.5, [0, 0], reference=ref, n_out=11, max_step=1e-3)
    assert np.abs(coarse.q - fine.q).max() < 0.1
    assert fine.q[-1] == pytest.approx(r.q[-1], abs=1e-7)


def test_max_step_is_honoured():
    """max_step bounds the step (odeint reads hmax=0 as no limit: the simulator never passes 0)."""
    arm = TwoLinkArm()
    ctrl = AdaptiveTracking(arm, 5.0, 10.0, 0.1)
    ref = Trajectory.problem2()
    free = simulate(arm, ctrl, 2.0, [0, 0], reference=ref, n_out=3)
    small = simulate(arm, ctrl, 2.0, [0, 0], reference=ref, n_out=3, max_step=1e-3)
    assert small.nfev >= 2000 > free.nfev


def test_an_adaptive_controller_without_a_reference_is_refused():
    """Case 8 of issue 18: reference=None gave "TypeError: cannot unpack non-iterable NoneType"."""
    arm = TwoLinkArm()
    for ctrl in (AdaptiveTracking(arm, 5.0, 10.0, 0.1), AdaptivePD(arm, 5.0, 50.0, 10.0, 0.1)):
        with pytest.raises(ValueError, match=f"{type(ctrl).__name__} tracks a reference: pass reference="):
            simulate(arm, ctrl, 1.0, [0, 0])

    def custom(t, q, dq, z, ref):      # a student's law that needs ref but does not say so
        q_d, dq_d, _ = ref
        return -10 * (q - q_d) - dq, z

    with pytest.raises(ValueError, match="fails with reference=None .* Pass reference="):
        simulate(arm, custom, 1.0, [0, 0])


def test_a_controller_for_another_arm_is_refused():
    """Case 9: a controller built for 2 joints on a 3-link plant gave a numpy matmul error."""
    arm3 = PlanarArm([1, 1, 1], [1, 1, 1], [0.5, 0.5, 0.5], [0.1, 0.1, 0.1])
    ctrl = AdaptiveTracking(TwoLinkArm(), 5.0, 10.0, 0.1)
    with pytest.raises(ValueError, match=r"built for 2 joints \(controller.n\), the plant has 3"):
        simulate(arm3, ctrl, 1.0, [0, 0, 0], reference=Trajectory.constant([0, 0, 0]))
    pend = Pendulum(1.0, 0.1, 1.0)
    with pytest.raises(ValueError, match="built for 2 joints .* plant has 1"):
        simulate(pend, ctrl, 1.0, [0.0], reference=Trajectory.constant([0.0]))


@pytest.mark.parametrize("law, match", [
    (lambda t, q, dq, z, r: (1.0, z),
     r"tau must have shape \(2,\) \(one torque per joint of the plant\), got a scalar"),
    (lambda t, q, dq, z, r: np.ones(2), r"must return a pair \(tau, dz\), got an array of shape \(2,\)"),
    (lambda t, q, dq, z, r: (np.ones(3), z), r"tau must have shape \(2,\).*got shape \(3,\)"),
    (lambda t, q, dq, z, r: (np.ones((2, 1)), z), r"tau must have shape \(2,\).*got shape \(2, 1\)"),
    (lambda t, q, dq, z, r: (np.ones(2), np.ones(3)), r"dz must have shape \(0,\) \(like controller.z0\)"),
    (lambda t, q, dq, z, r: (np.ones(2),), r"must return a pair"),
    (lambda t, q, dq, z, r: (np.ones(2), z, 0), r"must return a pair"),
    (lambda t, q, dq, z, r: ([np.nan, 0.0], z), r"tau must be finite"),
    (lambda t, q, dq, z, r: (["1", "2"], z), r"tau must be a real number"),
])
def test_what_a_controller_returns_is_checked_at_t0(law, match):
    """Case 10: a wrong shape, a scalar or tau without dz failed deep in the solver or was cut."""
    with pytest.raises(ValueError, match=match):
        simulate(TwoLinkArm(), law, 1.0, [0, 0])


def test_the_adaptive_state_derivative_is_checked_too():
    arm = TwoLinkArm()
    inner = AdaptiveTracking(arm, 5.0, 10.0, 0.1)

    class Cut:
        z0 = inner.z0

        def __call__(self, *args):
            tau, da = inner(*args)
            return tau, da[:4]

    with pytest.raises(ValueError, match=r"dz must have shape \(5,\) \(like controller.z0\), got shape \(4"):
        simulate(arm, Cut(), 1.0, [0, 0], reference=Trajectory.problem2())


@pytest.mark.parametrize("dist, match", [
    (lambda t, q, dq: np.ones(3), r"disturbance must have shape \(2,\).*got shape \(3,\)"),
    (lambda t, q, dq: 0.5, r"disturbance must have shape \(2,\).*got a scalar"),
    (lambda t, q, dq: None, r"disturbance must be a real number"),
    (np.ones(2), "disturbance must be callable"),
])
def test_what_a_disturbance_returns_is_checked_at_t0(dist, match):
    arm = TwoLinkArm()
    with pytest.raises(ValueError, match=match):
        simulate(arm, AdaptiveTracking(arm, 5.0, 10.0, 0.1), 1.0, [0, 0], reference=Trajectory.problem2(),
                 disturbance=dist)


def test_the_pieces_themselves_are_checked():
    arm = TwoLinkArm()
    ctrl = AdaptiveTracking(arm, 5.0, 10.0, 0.1)
    with pytest.raises(ValueError, match="plant must provide n"):
        simulate(object(), ctrl, 1.0, [0, 0])
    with pytest.raises(ValueError, match="controller must be callable"):
        simulate(arm, "AdaptiveTracking", 1.0, [0, 0])
    with pytest.raises(ValueError, match="reference must be callable .* evaluate"):
        simulate(arm, ctrl, 1.0, [0, 0], reference=lambda t: (np.zeros(2),) * 3)
    with pytest.raises(ValueError, match="fused must be True or False"):
        simulate(arm, ctrl, 1.0, [0, 0], reference=Trajectory.problem2(), fused="no")


def test_a_reference_that_is_not_finite_is_reported_as_such():
    """Case 14, second half: 1/t at t = 0 gave ZeroDivisionError from generated code."""
    arm = TwoLinkArm()
    ctrl = AdaptiveTracking(arm, 5.0, 10.0, 0.1)
    t = sp.Symbol("t", real=True)
    bad = (([1 / t, 0 * t], "0"), ([sp.sqrt(1 - t), 0 * t], "1.1"), ([sp.log(t - 0.5), 0 * t], "0"))
    for exprs, where in bad:
        with pytest.raises(ValueError, match=rf"trajectory is not finite at t = {where} s"):
            simulate(arm, ctrl, 2.0, [0, 0], reference=Trajectory(exprs), n_out=21)

    class Custom:                    # a reference of one's own: simulate checks its values itself
        n = 2

        def __call__(self, time):
            return np.array([1.0 / time if time else np.inf, 0.0]), np.zeros(2), np.zeros(2)

        def evaluate(self, times):
            rest = np.zeros((times.size, 2))
            return np.column_stack([1.0 / times, 0.0 * times]), rest, rest

    match = r"reference is not finite on \[0, 2\] s: q_d\(0\)"
    with np.errstate(divide="ignore"), pytest.raises(ValueError, match=match):
        simulate(arm, ctrl, 2.0, [0, 0], reference=Custom(), n_out=21)


@pytest.mark.parametrize("exprs, t_final", [(["1/(t - 0.5)", "0"], 1.0), (["tan(t)", "0"], 2.0)])
def test_a_reference_singular_between_output_times_is_named(exprs, t_final, no_warnings):
    """Case 14: a reference finite on the output grid but not between two of its points passes the
    check on the grid; the run stalls there, and the error gives the reference's size at that time."""
    arm = TwoLinkArm()
    with pytest.raises(SimulationError) as info:
        simulate(arm, AdaptiveTracking(arm, 5.0, 10.0, 0.1), t_final, [0, 0], reference=Trajectory(exprs),
                 n_out=10)
    err = info.value
    assert err.t_reached < t_final and "where the reference is at |q_d| = " in str(err)
    assert f"(is it finite on [0, {t_final:g}] s?)" in str(err)
    with pytest.raises(SimulationError) as info:   # a loop that fails on a tame reference: no such remark
        simulate(arm, AdaptiveTracking(arm, 5.0, 10.0, 0.1), 8.0, [0, 0], reference=Trajectory.problem2(),
                 max_nfev=500)
    assert "reference is at" not in str(info.value)


def test_trajectory_rejects_foreign_symbols():
    with pytest.raises(ValueError, match=r"exprs\[0\] = x may depend only on the time t, but it also has x"):
        Trajectory([sp.Symbol("x")])
    with pytest.raises(ValueError, match=r"exprs\[1\] = .* also has a, b: substitute numbers"):
        Trajectory(["t", "a*t + b"])


@pytest.mark.parametrize("exprs", ["t**2", [sp.Symbol("t") ** 2], [sp.Symbol("t", positive=True) ** 2],
                                   ["t**2"], np.array(["t**2"]), sp.Matrix([sp.Symbol("t") ** 2])])
def test_trajectory_reads_strings_and_a_users_own_t(exprs):
    """Case 14: "t**2" or sympy.Symbol('t') said "may depend on t only; t**2 has {t}"."""
    from armlib.models.trajectory import t
    ref = Trajectory(exprs)
    assert ref.n == 1 and ref.q_d[0] == t**2 and ref.q_d.free_symbols == {t}
    q_d, dq_d, ddq_d = ref(3.0)
    assert (q_d[0], dq_d[0], ddq_d[0]) == (9.0, 6.0, 2.0)
    arm = Pendulum(1.0, 0.1, 1.0)           # and it runs fused, like armlib's own
    r = simulate(arm, AdaptiveTracking(arm, 1.0, 2.0, 0.1), 1.0, [0.0], reference=ref, n_out=3)
    assert r.extra["fused"]


@pytest.mark.parametrize("exprs, match", [
    ("t**", r"exprs\[0\] = 't\*\*' is not an expression in t"),
    (None, "must be an expression in t, got None"),
    (True, "got True"), ([], "got none"), ([sp.I * sp.Symbol("t")], "is not real"),
    ([sp.Function("f")(sp.Symbol("t"))], "undefined function"), ([sp.Eq(sp.Symbol("t"), 1)], "Equality"),
])
def test_trajectory_says_what_is_wrong_with_an_expression(exprs, match):
    with pytest.raises(ValueError, match=match):
        Trajectory(exprs)


@pytest.mark.parametrize("expr, time", [("1/t", 0.0), ("sqrt(t)", -1.0), ("log(t)", 0.0), ("t**0.5", -1.0)])
def test_trajectory_values_that_are_not_finite_are_an_error(expr, time, no_warnings):
    ref = Trajectory(expr)
    with pytest.raises(ValueError, match=f"trajectory is not finite at t = {time:g} s"):
        ref(time)
    with pytest.raises(ValueError, match=f"trajectory is not finite at t = {time:g} s"):
        ref.evaluate([time, 1.0])


def test_solver_failure_is_an_error_with_time_and_message():
    """A closed loop that escapes in finite time: the error says where and why."""
    arm = TwoLinkArm()

    def runaway(t, q, dq, z, ref):
        return 50.0 * dq * np.abs(dq), z     # quadratic positive feedback: finite escape time

    with pytest.raises(SimulationError) as info:
        simulate(arm, runaway, 10.0, [0.0, 0.0], [1.0, 1.0])
    err = info.value
    assert 0.0 < err.t_reached < 10.0
    assert f"{err.t_reached:.6g}" in str(err) and "of 10 s" in str(err)
    assert err.solver_message


class NanFrom:
    """A controller (or disturbance) that turns NaN from time t_bad on, as a student's bug would."""

    def __init__(self, inner, t_bad):
        self.inner, self.t_bad, self.z0 = inner, t_bad, getattr(inner, "z0", np.zeros(0))

    def __call__(self, t, *args):
        out = self.inner(t, *args)
        if t < self.t_bad:
            return out
        return (out[0] * np.nan, out[1]) if isinstance(out, tuple) else out * np.nan


@pytest.fixture
def no_warnings():
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        yield
    assert not seen, [f"{w.category.__name__}: {w.message}" for w in seen]


@pytest.mark.parametrize("method", ["odeint", "RK45", "BDF"])   # BDF: the NaN reaches its Jacobian
@pytest.mark.parametrize("piece", ["controller", "disturbance"])
def test_nan_is_reported_where_the_state_went_bad(piece, method, no_warnings):
    """Case 3 of issue 18: the time is the last time the state was finite (it said 20.1 s of 10 s)."""
    arm, ref = TwoLinkArm(), Trajectory.problem2()
    ctrl = AdaptiveTracking(arm, 5.0, 10.0, 0.1)
    kw = dict(disturbance=NanFrom(lambda t, q, dq: np.zeros(2), 0.5)) if piece == "disturbance" else {}
    with pytest.raises(SimulationError) as info:
        simulate(arm, NanFrom(ctrl, 0.5) if piece == "controller" else ctrl, 10.0, [0, 0],
                 reference=ref, method=method, **kw)
    err = info.value
    assert err.reason == "non-finite" and 0.4 < err.t_reached < 0.5
    assert f"stopped at t = {err.t_reached:.6g} s of 10 s" in str(err)
    assert f"the {piece} returned" in str(err) and "nan" in str(err)
    assert np.all(np.isfinite(err.q)) and np.linalg.norm(err.q) < 10


def test_an_arithmetic_error_in_a_piece_is_a_simulation_error(no_warnings):
    arm = TwoLinkArm()

    def divides(t, q, dq, z, ref):
        gain = 0.0 if t >= 0.3 else 1.0
        return np.array([1.0 / gain, 0.0]), z      # ZeroDivisionError from t = 0.3 on

    with pytest.raises(SimulationError, match="ZeroDivisionError") as info:
        simulate(arm, divides, 1.0, [0, 0])
    err = info.value
    assert err.reason == "non-finite" and 0.3 <= err.t_reached < 0.35
    assert "raised ZeroDivisionError" in str(err)


def test_a_pieces_own_error_passes_through_with_the_time():
    arm = TwoLinkArm()

    def checks(t, q, dq, z, ref):
        if t > 0.25:
            raise ValueError("my controller refuses t > 0.25")
        return np.zeros(2), z

    with pytest.raises(ValueError, match="my controller refuses") as info:
        simulate(arm, checks, 1.0, [0, 0])
    assert any("right-hand side at t = 0.25" in note for note in info.value.__notes__)


def test_blow_up_is_reported_with_the_size_of_the_state(no_warnings):
    """Case 6: a diverging loop says it blew up, with |q| and the time (it said "Excess work done")."""
    arm, ref = TwoLinkArm(), Trajectory.problem2()

    class DraftSign(AdaptiveTracking):   # the P2 draft's sign error: an unstable filter from s to q~
        @staticmethod
        def _errors(q, dq, ref, Lambda):
            q_d, dq_d, ddq_d = ref
            e, de = q_d - q, dq_d - dq
            dqr, ddqr = dq_d - Lambda @ e, ddq_d - Lambda @ de
            return -e, -de, dqr, ddqr, dq - dqr

    with pytest.raises(SimulationError) as info:
        simulate(arm, DraftSign(arm, 5.0, 10.0, 0.1), 2.0, [0, 0], reference=ref, n_out=21)
    err = info.value
    assert err.reason == "blow-up" and 1.0 < err.t_reached < 2.0
    assert np.linalg.norm(err.q) > 100 and "the state blew up: |q| = " in str(err)
    assert f"at t = {err.t_reached:.6g} s" in str(err) and "LSODA" in str(err)


def test_a_stiff_stall_that_is_no_blow_up_says_which(no_warnings):
    """LSODA's excess work without a blow-up: the solver's reason, the time and the (sane) state."""
    arm, ref = TwoLinkArm(), Trajectory.problem2()
    with pytest.raises(SimulationError) as info:
        simulate(arm, AdaptiveTracking(arm, 5.0, 10.0, 0.1), 1.0, [0, 0], reference=ref, n_out=2,
                 max_step=1e-6)
    err = info.value
    assert err.reason == "solver" and "more than 50000 steps" in str(err)
    assert 0.01 < err.t_reached < 0.2 and np.linalg.norm(err.q) < 1


@pytest.mark.parametrize("method, gains, plant", [
    ("RK45", dict(Lambda=5.0, K_D=1e9, P=0.1), "arm"),              # case 7: no answer after 600 s
    ("DOP853", dict(Lambda=1.0, K_D=1e6, P=[5.0, 5.0, 20.0]), "pendulum"),   # with projection: 30 s
])
def test_a_stiff_run_stops_at_the_work_cap(method, gains, plant, no_warnings):
    """Case 7: an explicit method on a stiff loop stops at max_nfev and says so."""
    if plant == "arm":
        model, ref, kw = TwoLinkArm(), Trajectory.problem2(), {}
    else:
        model, ref = Pendulum(1.0, 0.5, 3.0), Trajectory.sinusoids([[1.0, 0.5]], [[1.0, 2.3]])
        kw = dict(a_hat0=[1.0, 1.0, 1.0], bounds=([0.0, 0.0, 1.0], None))
    ctrl = AdaptiveTracking(model, **gains, **kw)
    with pytest.raises(SimulationError) as info:
        simulate(model, ctrl, 8.0, np.zeros(model.n), reference=ref, method=method, max_nfev=20_000)
    err = info.value
    assert err.reason == "max_nfev" and err.t_reached < 1.0
    assert "work cap: 20000 evaluations" in str(err) and "max_nfev" in str(err) and method in str(err)


def test_the_work_cap_advice_fits_the_run(no_warnings):
    """A loop that blows up while the solver chases it says so, without calling it stiff; a capped
    run is never told to try the method it already uses."""
    arm, ref = TwoLinkArm(), Trajectory.problem2()
    with pytest.raises(SimulationError) as info:
        simulate(arm, lambda t, q, dq, z, r: (200.0 * q, z), 10.0, [0.1, 0.0], max_nfev=20_000)
    err = info.value
    assert err.reason == "blow-up" and "the state blew up" in str(err) and "max_nfev" in str(err)
    assert "stiff" not in str(err) and "try method" not in str(err)
    with pytest.raises(SimulationError) as info:
        simulate(arm, AdaptiveTracking(arm, 5.0, 10.0, 0.1), 8.0, [0, 0], reference=ref, max_nfev=500)
    err = info.value
    assert err.reason == "max_nfev" and "(method 'odeint')" in str(err)
    assert "try method='Radau'," in str(err) and "method='odeint' or" not in str(err)


def test_the_wall_time_cap(no_warnings):
    arm, ref = TwoLinkArm(), Trajectory.problem2()
    with pytest.raises(SimulationError) as info:
        simulate(arm, AdaptiveTracking(arm, 5.0, 1e9, 0.1), 8.0, [0, 0], reference=ref, method="RK45",
                 max_seconds=1e-9)
    assert info.value.reason == "max_seconds" and "s of wall time (max_seconds)" in str(info.value)


def test_the_work_cap_is_on_by_default_and_checked():
    import inspect
    defaults = {k: p.default for k, p in inspect.signature(simulate).parameters.items()}
    assert 2e5 <= defaults["max_nfev"] < 1e7 and 10 <= defaults["max_seconds"] < 1e3
    arm = TwoLinkArm()
    for kw, match in ((dict(max_nfev=0), "max_nfev"), (dict(max_nfev=1.5), "max_nfev"),
                      (dict(max_seconds=0.0), "max_seconds"), (dict(max_seconds="1"), "max_seconds")):
        with pytest.raises(ValueError, match=match):
            simulate(arm, lambda t, q, dq, z, r: (np.zeros(2), z), 1.0, [0, 0], **kw)


@pytest.mark.parametrize("call, match", [
    (lambda: matrix_symbols("K", 0), "rows"), (lambda: matrix_symbols("K", 2, 2.0), "cols"),
    (lambda: matrix_symbols("K", 2, 3, symmetric=True), "square"), (lambda: matrix_symbols("", 2), "name"),
    (lambda: vector_symbols("q", True), "n must"), (lambda: vector_symbols(3, 2), "name"),
])
def test_symbol_helpers_reject_bad_arguments(call, match):
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize("value", [True, 2.0, "2", None, 0])
def test_symbolic_sizes_refuse_bools_and_floats_even_when_cached(value):
    from armlib.models.damping import damping_regressor
    from armlib.models.symbolic import planar_dynamics, planar_kinematics
    for fn in (planar_kinematics, planar_dynamics, damping_regressor):
        fn(1), fn(2)                    # cached: True == 1 and 2.0 == 2 must not be served from the cache
        with pytest.raises(ValueError, match="n must be a positive integer"):
            fn(value)


def test_matrix_symbols_never_reuse_a_name():
    for rows, cols, sym in ((3, 4, False), (4, 4, True), (12, 12, False), (11, 11, True)):
        M = matrix_symbols("A", rows, cols, symmetric=sym)
        assert M.shape == (rows, cols)
        distinct = len(M.free_symbols)
        assert distinct == (rows * (rows + 1) // 2 if sym else rows * cols)
        assert M == M.T or not sym


def test_vector_symbols_of_a_name_ending_in_a_digit():
    v = vector_symbols("x2", 2)
    assert v.shape == (2, 1) and [str(e) for e in v] == ["x21", "x22"]


@pytest.mark.parametrize("key, value, match", [
    ("p_x", float("nan"), "finite"), ("p_x", np.inf, "finite"), ("p_x", "3 ms", "real number"),
    ("p_x", True, "real number"), ("", 1.0, "key"), (3, 1.0, "key"),
])
def test_glue_num_rejects_what_the_prose_must_not_print(key, value, match):
    from armlib.notebook.glue import glue_num

    with pytest.raises(ValueError, match=match):
        glue_num(key, value)
