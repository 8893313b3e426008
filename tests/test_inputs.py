"""Bad input gets a ValueError naming the argument, never a wrong number."""

import numpy as np
import pytest
import sympy as sp

from armlib import (AdaptivePD, AdaptiveTracking, Pendulum, PlanarArm, SimulationError, TwoLinkArm,
                    Trajectory, simulate)
from armlib.symbolic import matrix_symbols, vector_symbols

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
            [[1, 2], [3]], {"a": 1}, object(), [sp.Float(1), "2"], [sp.Integer(1), True], [sp.Integer(1), None],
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
    (dict(rtol=1e-20), "rtol.*>= 2.22e-14"), (dict(rtol="1e-8"), "rtol"), (dict(atol=[1e-8] * 3), "atol.*length 9"),
    (dict(max_step=0.0), "max_step.*positive"), (dict(max_step=-1.0), "max_step"), (dict(max_step=np.nan), "max_step"),
    (dict(t_eval=[]), "t_eval.*at least one"), (dict(t_eval=[0.5, 0.2]), "t_eval.*increase"),
    (dict(n_out=10**9), "n_out.*2..1000000"), (dict(n_out=1), "n_out"), (dict(n_out=10.0), "n_out.*integer"),
    (dict(n_out=True), "n_out"), (dict(t_eval=np.linspace(0, 1, 10**6 + 1)), "t_eval.*at most"),
    (dict(method="RK99"), "method.*odeint, RK23"), (dict(method=45), "method"),
])
def test_simulate_checks_its_solver_arguments(kw, match):
    """Case 1, 2, 5, 11, 12 of issue 18: each a ValueError naming the argument, before any work."""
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


def test_trajectory_rejects_foreign_symbols():
    with pytest.raises(ValueError, match="depend on t only"):
        Trajectory([sp.Symbol("x")])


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


@pytest.mark.parametrize("call, match", [
    (lambda: matrix_symbols("K", 0), "rows"), (lambda: matrix_symbols("K", 2, 2.0), "cols"),
    (lambda: matrix_symbols("K", 2, 3, symmetric=True), "square"), (lambda: matrix_symbols("", 2), "name"),
    (lambda: vector_symbols("q", True), "n must"), (lambda: vector_symbols(3, 2), "name"),
])
def test_symbol_helpers_reject_bad_arguments(call, match):
    with pytest.raises(ValueError, match=match):
        call()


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
    from armlib.book import glue_num

    with pytest.raises(ValueError, match=match):
        glue_num(key, value)
