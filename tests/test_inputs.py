"""Bad input gets a ValueError that names the argument, never a wrong number: one test per validator
or mechanism, each over many cases; and a run that fails says where and why."""

import fractions
import re
import warnings

import numpy as np
import pytest
import sympy as sp

from armlib import (AdaptivePD, AdaptiveTracking, DampedModel, Pendulum, PlanarArm, SimulationError,
                    Trajectory, TwoLinkArm, damping_regressor, excitation_gram, simulate)
from armlib._checks import spd_matrix, time_grid
from armlib.models.symbolic import matrix_symbols, planar_dynamics, planar_kinematics, vector_symbols

GOOD = dict(l=[1, 1], m=[1, 1], lc=[0.5, 0.5], I=[0.1, 0.1])
ARM = TwoLinkArm()
CTRL = AdaptiveTracking(ARM, 5.0, 10.0, 0.1)
REF = Trajectory.problem2()


@pytest.fixture
def no_warnings():
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        yield
    assert not seen, [f"{w.category.__name__}: {w.message}" for w in seen]


NOT_REAL = [None, True, np.True_, "1", "10", b"1", 1j, np.complex128(1.0), [1, "a"], [1j, 0], [True, False],
            [True, 0], [1.0, True], (np.True_, 2), [[1, 0], [True, 1]], [[1, 2], [3]], {"a": 1}, object(),
            [sp.Float(1), "2"], [sp.Integer(1), True], [sp.Integer(1), None], [sp.Integer(1), sp.I],
            sp.Symbol("x"), sp.I, np.array([True, False]), np.array([1 + 0j]), [np.array(True), 1.0],
            np.datetime64("2020-01-01")]
SITES = {   # argument name: a call that passes the value there
    "J": lambda v: Pendulum(J=v, b=0.1, mgl=1.0), "m1": lambda v: TwoLinkArm(m1=v),
    "m": lambda v: PlanarArm(**{**GOOD, "m": v}), "K_D": lambda v: AdaptiveTracking(ARM, 5.0, v, 0.1),
    "q": lambda v: ARM.H(v), "t": lambda v: REF(v), "amplitudes": lambda v: Trajectory.sinusoids(v, [[1.0]]),
}


@pytest.mark.parametrize("site", SITES)
@pytest.mark.parametrize("value", NOT_REAL, ids=repr)
def test_real_array_refuses_what_is_not_a_real_number(value, site):
    with pytest.raises(ValueError, match=rf"^{site} must be a (single )?real number.*got"):
        SITES[site](value)


@pytest.mark.parametrize("call, shown", [
    (lambda: AdaptiveTracking(ARM, 5.0, 1j, 0.1), "1j"),
    (lambda: AdaptiveTracking(ARM, 5.0, [1, "a"], 0.1), r"\[1, 'a'\]"),
    (lambda: Pendulum(J=None, b=0.1, mgl=1.0), "None"),
])
def test_a_refusal_shows_the_value(call, shown):
    with pytest.raises(ValueError, match=rf"got {shown}$"):
        call()


def test_real_numbers_of_other_types_are_accepted():
    p = Pendulum(J=sp.Rational(3, 2), b=np.float32(0.25), mgl=fractions.Fraction(1, 2))
    assert (p.J, p.b, p.mgl) == (1.5, 0.25, 0.5)
    c = AdaptiveTracking(TwoLinkArm(m1=np.int64(2)), [5, 6], np.array([10, 20]), sp.Float(0.1))
    assert np.array_equal(c.K_D, np.diag([10.0, 20.0]))
    assert REF(np.float32(0.5))[0] == pytest.approx(REF(0.5)[0], rel=1e-7)


@pytest.mark.parametrize("call, match", [   # lengths, masses, inertias: positive, finite, one per link
    (lambda: PlanarArm(**{**GOOD, "l": [1, 0]}), "every entry of l must be positive"),
    (lambda: PlanarArm(**{**GOOD, "l": [1, -1]}), "l"), (lambda: PlanarArm(**{**GOOD, "m": [1, 0]}), "m"),
    (lambda: PlanarArm(**{**GOOD, "I": [0.1, -0.1]}), "I"),
    (lambda: PlanarArm(**{**GOOD, "lc": [-0.5, 0.5]}), "lc"),
    (lambda: PlanarArm(**{**GOOD, "I": [0.1, np.nan]}), "I must be finite"),
    (lambda: PlanarArm(**{**GOOD, "l": [1, np.inf]}), "l must be finite"),
    (lambda: PlanarArm(**{**GOOD, "l": [[1, 1]]}), "l must be a 1-D array"),
    (lambda: PlanarArm(**{**GOOD, "m": [1, 1, 1]}), "m must have one entry per link, 2 like l, got 3"),
    (lambda: PlanarArm(**{**GOOD, "lc": [0.5]}), "lc must have one entry per link"),
    (lambda: PlanarArm(l=[1.0] * 7, m=[1] * 7, lc=[1] * 7, I=[1] * 7),
     "l must hold one length per link, 1 to 6"),
    (lambda: PlanarArm(l=[], m=[], lc=[], I=[]), r"^l must hold one length per link, 1 to 6 links .*got 0"),
    (lambda: PlanarArm(**GOOD, gravity=-9.81), "gravity must be non-negative"),
    (lambda: TwoLinkArm(m1=0), "m1 must be positive"), (lambda: TwoLinkArm(l2=-1), "l2"),
    (lambda: TwoLinkArm(lc1=-0.1), "lc1 must be non-negative"), (lambda: TwoLinkArm(I1=np.nan), "I1"),
    (lambda: TwoLinkArm(gravity=np.inf), "gravity"),
    (lambda: TwoLinkArm(D=[[1, 2], [0, 1]]), "D must be symmetric"),
    (lambda: TwoLinkArm(D=[[-1, 0], [0, 1]]), "D must be positive semidefinite"),
    (lambda: Pendulum(J=0, b=0.1, mgl=1), "J must be positive"), (lambda: Pendulum(J=1, b=-0.1, mgl=1), "b"),
    (lambda: Pendulum(J=1, b=0.1, mgl=np.nan), "mgl must be finite"),
])
def test_physical_parameters(call, match):
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize("name, value", [("m1", 1e200), ("l2", 1e60), ("I1", 1e300), ("lc2", 1e51),
                                         ("gravity", 1e80)])
def test_parameters_too_large_for_finite_dynamics_are_refused(name, value):
    """At the bound H and g are finite, and so is det H; far above it they would overflow."""
    rule = r"must be at most 1e\+50 \(so that H\(q\) and g\(q\) stay finite\)"
    with pytest.raises(ValueError, match=rf"^{name} {rule}"):
        TwoLinkArm(**{name: value})
    with pytest.raises(ValueError, match=r"^m must be at most 1e\+50"):
        PlanarArm(**{**GOOD, "m": [1.0, value]})
    big = TwoLinkArm(**dict.fromkeys(("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "gravity"), 1e50))
    H, g = big.H([0.3, -0.2]), big.g([0.3, -0.2])
    assert np.isfinite(H).all() and np.isfinite(g).all() and np.isfinite(np.linalg.det(H))


@pytest.mark.parametrize("call, match", [   # every n-vector argument: real, 1-D, n long, finite
    (lambda: ARM.H([0.1]), "q must have length 2"), (lambda: ARM.H([0.1, np.nan]), "q must be finite"),
    (lambda: ARM.C([0, 0], [0, 0, 0]), "dq must have length 2"),
    (lambda: ARM.energy([[0, 0]], [0, 0]), "q must be a 1-D"),
    (lambda: ARM.Y([0, 0], [0, 0], [0, 0], [0]), "ddqr"),
    (lambda: ARM.forward_dynamics([0, 0], [0, 0], [1, np.inf]), "tau"),
    (lambda: Pendulum(1.0, 0.1, 1.0).Y([0.0, 1.0], 0, 0, 0), "q must have length 1"),
    (lambda: DampedModel(ARM).Y([0, 0], [0, 0], [0], [0, 0]), "dqr"),
    (lambda: REF.evaluate([[0.0, 1.0]]), "times"),
    (lambda: Trajectory.constant(np.nan), "q"),
    (lambda: Trajectory.sinusoids([[1.0]], [[1.0]], [0, 1]), "offsets"),
])
def test_vectors(call, match):
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize("call, name", [   # counts and indices: integers in range, never bools or floats
    (lambda v: ARM.position([0, 0], v), "k"), (lambda v: ARM.jacobian([0, 0], v), "k"),
    (lambda v: planar_kinematics(v), "n"), (lambda v: planar_dynamics(v), "n"),
    (lambda v: damping_regressor(v), "n"),
    (lambda v: vector_symbols("q", v), "n"), (lambda v: matrix_symbols("K", v), "rows"),
    (lambda v: matrix_symbols("K", 2, v), "cols"), (lambda v: excitation_gram(ARM, REF, 0.0, 1.0, v), "n"),
    (lambda v: simulate(ARM, CTRL, 1.0, [0, 0], reference=REF, n_out=v), "n_out"),
])
@pytest.mark.parametrize("value", [True, 2.0, "2", 0, -3])
def test_integers(call, name, value):
    planar_kinematics(2), planar_dynamics(2)    # cached: True == 1 and 2.0 == 2 must not be served from it
    with pytest.raises(ValueError, match=rf"^{name} must be an integer"):
        call(value)


@pytest.mark.parametrize("call, name", [
    (lambda v: AdaptiveTracking(ARM, 5.0, 10.0, 0.1, adapt=v), "adapt"),
    (lambda v: simulate(ARM, CTRL, 1.0, [0, 0], reference=REF, fused=v), "fused"),
])
@pytest.mark.parametrize("value", ["no", 1, None, np.array([True])])
def test_flags(call, name, value):
    with pytest.raises(ValueError, match=f"{name} must be True or False"):
        call(value)


@pytest.mark.parametrize("call, match", [   # gains, damping: n x n, finite, symmetric, positive definite
    (lambda: AdaptiveTracking(ARM, 5.0, [[10, 1], [0, 10]], 0.1), "K_D must be symmetric"),
    (lambda: AdaptiveTracking(ARM, 5.0, [[1, 2], [2, 1]], 0.1), "K_D must be positive definite"),
    (lambda: AdaptiveTracking(ARM, -5.0, 10.0, 0.1), "Lambda"),
    (lambda: AdaptiveTracking(ARM, 0.0, 10.0, 0.1), "Lambda"),
    (lambda: AdaptiveTracking(ARM, 5.0, 10.0, np.ones(4)), "P as a diagonal must have length 5"),
    (lambda: AdaptiveTracking(ARM, 5.0, 10.0, [0.1, 0.1, 0.1, 0.1, np.nan]), "P must be finite"),
    (lambda: AdaptiveTracking(ARM, 5.0, 10.0, np.ones((3, 3))), "P must be 5 x 5"),
    (lambda: AdaptivePD(ARM, Lambda=1.0, K_p=[[1, 0], [0, -1]], K_d=1.0, P=1.0), "K_p"),
    (lambda: AdaptivePD(ARM, Lambda=1.0, K_p=1.0, K_d=1.0, P=1.0, a_hat0=[0, 0]), "a_hat0"),
    (lambda: DampedModel(ARM).parameters([[1.0, 0.2], [0.0, 1.0]]), "D must be symmetric"),
    (lambda: DampedModel(TwoLinkArm(D=[[2.0, 0.5], [0.5, 1.0]]), "diagonal").a, "D must be diagonal"),
])
def test_matrices(call, match):
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize("M, ok", [(1e-15, False), (1e-13, True), ([[1, 1], [1, 1]], False),
                                   (np.diag([1e20, 1e5]), False),
                                   (np.diag([1e20, 1e7]), True), ([[1.0, 0.0], [0.0, -1e-15]], False)])
def test_positive_definite_means_above_a_stated_tolerance(M, ok):
    """The message states the tolerance it enforces, which the eigenvalues it shows then break."""
    if ok:
        spd_matrix("P", M, 2)
        return
    with pytest.raises(ValueError, match=r"^P must be positive definite, every eigenvalue > ") as info:
        spd_matrix("P", M, 2)
    tol = float(re.search(r"eigenvalue > (\S+) ", str(info.value)).group(1))
    eig = np.linalg.eigvalsh(np.asarray(M, dtype=float) * (np.eye(2) if np.ndim(M) == 0 else 1))
    assert eig.min() <= tol       # the eigenvalue shown breaks the rule stated


@pytest.mark.parametrize("M, ok", [([[1, 1], [1, 1]], True), (np.zeros((2, 2)), True),
                                   ([[1, 0], [0, -1e-3]], False)])
def test_semidefinite_damping_allows_roundoff_below_zero(M, ok):
    if ok:
        assert TwoLinkArm(D=M).D.shape == (2, 2)
    else:
        with pytest.raises(ValueError, match=r"D must be positive semidefinite, every eigenvalue >= -1e-14"):
            TwoLinkArm(D=M)


@pytest.mark.parametrize("kw, match", [   # tolerances, caps, methods, grids: each named, before any work
    (dict(rtol=np.nan), "rtol.*finite"), (dict(atol=np.nan), "atol.*finite"), (dict(rtol=np.inf), "rtol"),
    (dict(rtol=10.0), "rtol.*<= 0.1"), (dict(rtol=0.5), "rtol"), (dict(atol=1e3), "atol.*<= 0.1"),
    (dict(rtol=-1.0), "rtol"), (dict(rtol=0.0, atol=0.0), "rtol"), (dict(atol=0.0), "atol.*> 0"),
    (dict(rtol=1e-20), "rtol.*>= 2.22e-14"), (dict(rtol="1e-8"), "rtol"),
    (dict(atol=[1e-8] * 3), "atol.*length 9"),
    (dict(max_step=0.0), "max_step.*positive"), (dict(max_step=-1.0), "max_step"),
    (dict(max_step=np.nan), "max_step"),
    (dict(max_nfev=0), "max_nfev"), (dict(max_nfev=1.5), "max_nfev"), (dict(max_seconds=0.0), "max_seconds"),
    (dict(max_seconds="1"), "max_seconds"), (dict(n_out=1), "n_out"),
    (dict(t_eval=[]), "t_eval"), (dict(t_eval=[0.5, 0.2]), "t_eval.*increase"),
    (dict(t_eval=[0.0, 2.0]), "t_eval"),
    (dict(t_eval=np.linspace(0, 1, 10**6 + 1)), "t_eval"), (dict(method="RK99"), "method.*odeint, RK23"),
    (dict(method=45), "method"), (dict(q0=[0, 0, 0]), "q0"), (dict(t_final=-1.0), "t_final"),
    (dict(reference=Trajectory.constant([0.0])), "reference"),
])
def test_simulate_arguments(kw, match, no_warnings):
    args = dict(t_final=1.0, q0=[0, 0], reference=REF)
    args.update(kw)
    t_final, q0 = args.pop("t_final"), args.pop("q0")
    with pytest.raises(ValueError, match=match):
        simulate(ARM, CTRL, t_final, q0, **args)


@pytest.mark.parametrize("times, t_final, message", [
    ([0.1, 0.4], 0.3, "but it runs from 0.1 to 0.4"), ([-1.0, 0.2], 0.3, "but it runs from -1.0 to 0.2"),
    ([0.1, 0.1], 0.3, r"but t_eval\[1\] = 0.1 follows 0.1"),
    ([0.0, 0.2, 0.1], 0.3, r"but t_eval\[2\] = 0.1 follows 0.2"),
    (np.arange(0, 0.35, 0.1), 0.3, None),
    ([0.0, 0.30000000001], 0.3, "but it runs from 0.0 to 0.30000000001"),
])
def test_time_grids_say_which_time_breaks_the_rule(times, t_final, message):
    """A last time a few ulp above t_final (np.arange's rounding) is read as t_final; a message never
    shows values that seem to obey the rule it states."""
    if message is None:
        grid = time_grid("t_eval", times, t_final, 10)
        assert grid[-1] == t_final and grid.shape == (4,)
        return
    rule = r"^t_eval must increase strictly within \[0, t_final = 0.3\], "
    with pytest.raises(ValueError, match=rule + message):
        time_grid("t_eval", times, t_final, 10)


def test_simulate_accepts_the_edges_of_its_solver_arguments():
    r = simulate(ARM, CTRL, 0.5, [0, 0], reference=REF, t_eval=[0.5], max_step=np.inf, atol=np.full(9, 1e-10))
    assert r.q.shape == (1, 2)
    coarse = simulate(ARM, CTRL, 0.5, [0, 0], reference=REF, n_out=11, rtol=0.1, atol=0.1)
    fine = simulate(ARM, CTRL, 0.5, [0, 0], reference=REF, n_out=11, max_step=1e-3)
    assert np.abs(coarse.q - fine.q).max() < 0.1
    assert fine.q[-1] == pytest.approx(r.q[-1], abs=1e-7)
    free = simulate(ARM, CTRL, 2.0, [0, 0], reference=REF, n_out=3)
    small = simulate(ARM, CTRL, 2.0, [0, 0], reference=REF, n_out=3, max_step=1e-3)
    assert small.nfev >= 2000 > free.nfev        # max_step bounds the step (odeint reads hmax = 0 as none)


def _custom(t, q, dq, z, ref):      # a student's law that needs ref but does not say so
    q_d, dq_d, _ = ref
    return -10 * (q - q_d) - dq, z


@pytest.mark.parametrize("plant, controller, kw, match", [   # the pieces fit together, or are named
    (ARM, CTRL, {}, "AdaptiveTracking tracks a reference: pass reference="),
    (ARM, AdaptivePD(ARM, 5.0, 50.0, 10.0, 0.1), {}, "AdaptivePD tracks a reference: pass reference="),
    (ARM, _custom, {}, "fails with reference=None .* Pass reference="),
    (PlanarArm([1, 1, 1], [1, 1, 1], [0.5] * 3, [0.1] * 3), CTRL,
     dict(reference=Trajectory.constant([0, 0, 0])),
     r"built for 2 joints \(controller.n\), the plant has 3"),
    (Pendulum(1.0, 0.1, 1.0), CTRL, dict(reference=Trajectory.constant([0.0])),
     "built for 2 joints .* plant has 1"),
    (object(), CTRL, {}, "plant must provide n"),
    (ARM, "AdaptiveTracking", {}, "controller must be callable"),
    (ARM, CTRL, dict(reference=lambda t: (np.zeros(2),) * 3), "reference must be callable .* evaluate"),
])
def test_the_pieces(plant, controller, kw, match):
    n = getattr(plant, "n", 2)
    with pytest.raises(ValueError, match=match):
        simulate(plant, controller, 1.0, np.zeros(n), **kw)


class _Cut:   # a controller whose adaptation law returns one derivative too few
    z0 = CTRL.z0

    def __call__(self, *args):
        tau, da = CTRL(*args)
        return tau, da[:4]


@pytest.mark.parametrize("controller, kw, match", [   # what the pieces return at t = 0: shape, real, finite
    (lambda t, q, dq, z, r: (1.0, z), {},
     r"tau must have shape \(2,\) \(one torque per joint of the plant\), got a scalar"),
    (lambda t, q, dq, z, r: np.ones(2), {}, r"must return a pair \(tau, dz\), got an array of shape \(2,\)"),
    (lambda t, q, dq, z, r: (np.ones(3), z), {}, r"tau must have shape \(2,\).*got shape \(3,\)"),
    (lambda t, q, dq, z, r: (np.ones((2, 1)), z), {}, r"tau must have shape \(2,\).*got shape \(2, 1\)"),
    (lambda t, q, dq, z, r: (np.ones(2), np.ones(3)), {},
     r"dz must have shape \(0,\) \(like controller.z0\)"),
    (lambda t, q, dq, z, r: (np.ones(2),), {}, "must return a pair"),
    (lambda t, q, dq, z, r: (np.ones(2), z, 0), {}, "must return a pair"),
    (lambda t, q, dq, z, r: ([np.nan, 0.0], z), {}, "tau must be finite"),
    (lambda t, q, dq, z, r: (["1", "2"], z), {}, "tau must be a real number"),
    (lambda t, q, dq, z, r: ([1j, 0.0], z), {}, "tau must be a real number"),
    (_Cut(), dict(reference=REF), r"dz must have shape \(5,\) \(like controller.z0\), got shape \(4"),
    (CTRL, dict(reference=REF, disturbance=lambda t, q, dq: np.ones(3)),
     r"disturbance must have shape \(2,\).*\(3,\)"),
    (CTRL, dict(reference=REF, disturbance=lambda t, q, dq: 0.5),
     r"disturbance must have shape \(2,\).*got a scalar"),
    (CTRL, dict(reference=REF, disturbance=lambda t, q, dq: None), "disturbance must be a real number"),
    (CTRL, dict(reference=REF, disturbance=np.ones(2)), "disturbance must be callable"),
])
def test_what_the_pieces_return(controller, kw, match):
    with pytest.raises(ValueError, match=match):
        simulate(ARM, controller, 1.0, [0, 0], **kw)


@pytest.mark.parametrize("exprs, match", [   # a trajectory: an expression in t, of real numbers and FUNCTIONS
    ("t**", r"exprs\[0\] = 't\*\*' is not an expression in t"), (None, "exprs.* is not an expression in t"),
    (True, "must be an expression in t, got True"), ([], "got none"),
    ([sp.Symbol("x")], r"exprs\[0\] = x may depend only on the time t, but it also has x"),
    (["t", "a*t + b"], r"exprs\[1\] = .* also has a, b: substitute numbers"),
    ([sp.Eq(sp.Symbol("t"), 1)], "Equality"),
    ([sp.I * sp.Symbol("t")], "uses ImaginaryUnit"), ([sp.Function("f")(sp.Symbol("t"))], "uses f;"),
    (sp.Abs(sp.Symbol("t") - 1), "uses Abs;"), (sp.Heaviside(sp.Symbol("t") - 1), "uses Heaviside;"),
    (sp.floor(sp.Symbol("t")), "uses floor;"), ("sign(t)", "uses sign;"), ("Max(t, 1)", "uses Max;"),
    (sp.Piecewise((1, sp.Symbol("t") > 1), (0, True)), "uses .*Piecewise"), ("oo * t", "uses Infinity"),
    (sp.Integral(sp.Symbol("t"), sp.Symbol("t")), "uses Integral"),
    ("Derivative(exp(t), t)", "uses Derivative"),
])
def test_trajectory_expressions(exprs, match):
    with pytest.raises(ValueError, match=match) as info:
        Trajectory(exprs)
    if "uses" in match:
        listed = "only the functions exp, log, sin, cos, tan, sinh, cosh, tanh, asin, acos, atan, asinh"
        assert listed in str(info.value)


@pytest.mark.parametrize("exprs", ["t**2", [sp.Symbol("t") ** 2], [sp.Symbol("t", positive=True) ** 2],
                                   ["t**2"], np.array(["t**2"]), sp.Matrix([sp.Symbol("t") ** 2])])
def test_trajectory_reads_strings_and_a_users_own_t(exprs):
    from armlib.models.trajectory import t
    ref = Trajectory(exprs)
    assert ref.n == 1 and ref.q_d[0] == t**2 and ref.q_d.free_symbols == {t}
    q_d, dq_d, ddq_d = ref(3.0)
    assert (q_d[0], dq_d[0], ddq_d[0]) == (9.0, 6.0, 2.0)
    arm = Pendulum(1.0, 0.1, 1.0)           # and it runs fused, like armlib's own
    r = simulate(arm, AdaptiveTracking(arm, 1.0, 2.0, 0.1), 1.0, [0.0], reference=ref, n_out=3)
    assert r.extra["fused"]


@pytest.mark.parametrize("amplitudes, frequencies, match", [
    ([], [], "non-empty arrays of one shape"), ([[], []], [[], []], "non-empty"),
    ([[1.0, 0.5]], [[1.0]], r"shapes \(1, 2\) and \(1, 1\)"), ([[[1.0]]], [[[1.0]]], "one shape"),
    ([[1.0, np.nan]], [[1.0, 2.0]], "must be finite"), ([[1.0]], [[np.inf]], "must be finite"),
])
def test_sinusoids(amplitudes, frequencies, match):
    with pytest.raises(ValueError, match=match):
        Trajectory.sinusoids(amplitudes, frequencies)


@pytest.mark.parametrize("expr, time", [("1/t", 0.0), ("sqrt(t)", -1.0), ("log(t)", 0.0), ("t**0.5", -1.0)])
def test_trajectory_values_that_are_not_finite_are_an_error(expr, time, no_warnings):
    ref = Trajectory(expr)
    for call in (lambda: ref(time), lambda: ref.evaluate([time, 1.0])):
        with pytest.raises(ValueError, match=f"trajectory is not finite at t = {time:g} s"):
            call()


@pytest.mark.parametrize("time, match", [(np.nan, "t must be finite"), (np.inf, "t must be finite"),
                                         ([0.0, 1.0], "t must be a single real number"),
                                         ("0", "t must be a real")])
def test_a_trajectory_is_called_at_one_finite_time(time, match):
    with pytest.raises(ValueError, match=match):
        REF(time)


class _Custom:                    # a reference of one's own: simulate checks its values itself
    n = 2

    def __call__(self, time):
        return np.array([1.0 / time if time else np.inf, 0.0]), np.zeros(2), np.zeros(2)

    def evaluate(self, times):
        rest = np.zeros((times.size, 2))
        with np.errstate(divide="ignore"):
            return np.column_stack([1.0 / times, 0.0 * times]), rest, rest


@pytest.mark.parametrize("reference, match", [
    (Trajectory(["1/t", "0"]), r"trajectory is not finite at t = 0 s"),
    (Trajectory(["sqrt(1 - t)", "0"]), r"trajectory is not finite at t = 1.1 s"),
    (Trajectory(["log(t - 0.5)", "0"]), r"trajectory is not finite at t = 0 s"),
    (_Custom(), r"reference is not finite on \[0, 2\] s: q_d\(0\)"),
])
def test_a_reference_that_is_not_finite_on_the_grid(reference, match):
    with pytest.raises(ValueError, match=match):
        simulate(ARM, CTRL, 2.0, [0, 0], reference=reference, n_out=21)


@pytest.mark.parametrize("exprs, t_final", [(["1/(t - 0.5)", "0"], 1.0), (["tan(t)", "0"], 2.0)])
def test_a_reference_singular_between_output_times_is_named(exprs, t_final, no_warnings):
    with pytest.raises(SimulationError) as info:
        simulate(ARM, CTRL, t_final, [0, 0], reference=Trajectory(exprs), n_out=10)
    err = info.value
    assert err.t_reached < t_final and "where the reference is at |q_d| = " in str(err)
    with pytest.raises(SimulationError) as info:   # a loop that fails on a tame reference: no such remark
        simulate(ARM, CTRL, 8.0, [0, 0], reference=REF, max_nfev=500)
    assert "reference is at" not in str(info.value)


class NanFrom:
    """A controller (or disturbance) that turns NaN from time t_bad on, as a student's bug would."""

    def __init__(self, inner, t_bad):
        self.inner, self.t_bad, self.z0 = inner, t_bad, getattr(inner, "z0", np.zeros(0))

    def __call__(self, t, *args):
        out = self.inner(t, *args)
        if t < self.t_bad:
            return out
        return (out[0] * np.nan, out[1]) if isinstance(out, tuple) else out * np.nan


def _divides(t, q, dq, z, ref):
    gain = 0.0 if t >= 0.3 else 1.0
    return np.array([1.0 / gain, 0.0]), z      # ZeroDivisionError from t = 0.3 on


class _DraftSign(AdaptiveTracking):   # the P2 draft's sign error: an unstable filter from s to q~
    @staticmethod
    def _errors(q, dq, ref, Lambda):
        q_d, dq_d, ddq_d = ref
        e, de = q_d - q, dq_d - dq
        dqr, ddqr = dq_d - Lambda @ e, ddq_d - Lambda @ de
        return -e, -de, dqr, ddqr, dq - dqr


PEND = Pendulum(1.0, 0.5, 3.0)
FAILURES = {   # name: (simulate's arguments, keywords, reason, t_reached in [earliest, latest), words)
    "escape": ((ARM, lambda t, q, dq, z, r: (50.0 * dq * np.abs(dq), z), 10.0, [0.0, 0.0], [1.0, 1.0]), {},
               None, (0.0, 10.0), ["{t}", "of 10 s"]),
    **{f"nan-{piece}-{method}": ((ARM, NanFrom(CTRL, 0.5) if piece == "controller" else CTRL, 10.0, [0, 0]),
                                 dict(reference=REF, method=method, **({} if piece == "controller" else dict(
                                     disturbance=NanFrom(lambda t, q, dq: np.zeros(2), 0.5)))),
                                 "non-finite", (0.4, 0.5),
                                 ["stopped at t = {t} s of 10 s", f"the {piece} returned", "nan"])
       for piece in ("controller", "disturbance") for method in ("odeint", "RK45", "BDF")},
    "zero-division": ((ARM, _divides, 1.0, [0, 0]), {}, "non-finite", (0.3, 0.35),
                      ["raised ZeroDivisionError"]),
    "blow-up": ((ARM, _DraftSign(ARM, 5.0, 10.0, 0.1), 2.0, [0, 0]), dict(reference=REF, n_out=21), "blow-up",
                (1.0, 2.0), ["the state blew up: |q| = ", "at t = {t} s"]),
    "stiff-stall": ((ARM, CTRL, 1.0, [0, 0]), dict(reference=REF, n_out=2, max_step=1e-6), "solver",
                    (0.01, 0.2), ["more than 50000 steps"]),
    "work-cap": ((ARM, CTRL, 8.0, [0, 0]), dict(reference=REF, max_nfev=500), "max_nfev", (0.0, 8.0),
                 ["max_nfev"]),
    "work-cap-stiff": ((ARM, AdaptiveTracking(ARM, 5.0, 1e9, 0.1), 8.0, [0, 0]),
                       dict(reference=REF, method="RK45", max_nfev=20_000), "max_nfev", (0.0, 1.0),
                       ["max_nfev", "RK45"]),
    "work-cap-projection": ((PEND, AdaptiveTracking(PEND, 1.0, 1e6, [5.0, 5.0, 20.0], a_hat0=[1.0] * 3,
                                                    bounds=([0.0, 0.0, 1.0], None)), 8.0, [0.0]),
                            dict(reference=Trajectory.sinusoids([[1.0, 0.5]], [[1.0, 2.3]]), method="DOP853",
                                 max_nfev=20_000), "max_nfev", (0.0, 1.0), ["max_nfev", "DOP853"]),
    "escape-capped": ((ARM, lambda t, q, dq, z, r: (200.0 * q, z), 10.0, [0.1, 0.0]), dict(max_nfev=20_000),
                      "blow-up", (0.0, 10.0), ["the state blew up", "max_nfev"]),
    "wall-time": ((ARM, AdaptiveTracking(ARM, 5.0, 1e9, 0.1), 8.0, [0, 0]),
                  dict(reference=REF, method="RK45", max_seconds=1e-9), "max_seconds", (0.0, 8.0),
                  ["max_seconds"]),
}


@pytest.mark.parametrize("case", FAILURES)
def test_a_run_that_fails_says_where_and_why(case, no_warnings):
    """A SimulationError with the reason, the last time the state was finite, and a sane state there."""
    args, kw, reason, (earliest, latest), words = FAILURES[case]
    with pytest.raises(SimulationError) as info:
        simulate(*args, **kw)
    err, text = info.value, str(info.value)
    assert reason is None or err.reason == reason
    assert earliest <= err.t_reached < latest
    assert all(w.replace("{t}", f"{err.t_reached:.6g}") in text for w in words), text
    if reason in ("non-finite", "solver"):
        assert np.all(np.isfinite(err.q)) and np.linalg.norm(err.q) < 10


def test_a_pieces_own_error_passes_through_with_the_time():
    def checks(t, q, dq, z, ref):
        if t > 0.25:
            raise ValueError("my controller refuses t > 0.25")
        return np.zeros(2), z

    with pytest.raises(ValueError, match="my controller refuses") as info:
        simulate(ARM, checks, 1.0, [0, 0])
    assert any("right-hand side at t = 0.25" in note for note in info.value.__notes__)


@pytest.mark.parametrize("call, match", [
    (lambda: matrix_symbols("K", 2, 3, symmetric=True), "square"), (lambda: matrix_symbols("", 2), "name"),
    (lambda: vector_symbols(3, 2), "name"), (lambda: DampedModel(ARM, "full"), "kind must be one of"),
    (lambda: DampedModel(object()), "base must provide"),
    (lambda: excitation_gram(ARM, REF, 2.0, 1.0), "t1 must be greater"),
    (lambda: excitation_gram("arm", REF, 0, 1), "model must provide regressor"),
    (lambda: excitation_gram(ARM, [0.0], 0, 1), "and trajectory evaluate"),
    (lambda: excitation_gram(ARM, REF, 0, np.nan), "t1 must be finite"),
    *[(lambda kind=kind: damping_regressor(2, kind), "kind must be one of")   # unhashable: before the cache
      for kind in (["symmetric"], np.array(["symmetric"]), None, "full")],
])
def test_other_arguments(call, match):
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize("key, value, match", [
    ("p_x", float("nan"), "finite"), ("p_x", np.inf, "finite"), ("p_x", "3 ms", "real number"),
    ("p_x", True, "real number"), ("", 1.0, "key"), (3, 1.0, "key"),
])
def test_glue_num_rejects_what_the_prose_must_not_print(key, value, match):
    from armlib.notebook.glue import glue_num

    with pytest.raises(ValueError, match=match):
        glue_num(key, value)
