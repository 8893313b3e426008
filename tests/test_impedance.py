"""Problem 1's two-spring impedance law (armlib.laws.impedance): the law, its fused code, its inputs."""

import numpy as np
import pytest
import sympy as sp

from armlib import PlanarArm, simulate
from armlib.sim.fused import compile_closed_loop
from armlib.laws.impedance import TwoSpringImpedance, self_motion_direction, two_spring_law
from armlib.models.symbolic import matrix_symbols, vector_symbols
from armlib.laws.lyapunov import derivative_mismatch, max_increase

L = np.array([1.0, 0.8, 0.6, 0.4])
M = np.array([2.0, 1.5, 1.0, 0.5])
ARM = PlanarArm(L, M, L / 2, M * L**2 / 12, gravity=0.0)
ARM_V = PlanarArm(L, M, L / 2, M * L**2 / 12, gravity=9.81)
Q_STAR = np.array([0.9, 0.7, 0.5, 0.3])
X_E, X_2 = ARM.position(Q_STAR, 4), ARM.position(Q_STAR, 1)
# full (non-diagonal) SPD gains, so that a transposed gain or a swapped entry shows
GAINS = dict(K_pe=[[50.0, 5.0], [5.0, 30.0]], K_de=[[9.0, 1.0], [1.0, 7.0]],
             K_p2=[[40.0, -3.0], [-3.0, 20.0]], K_d2=[[8.0, 2.0], [2.0, 6.0]])
K_Q = np.diag([0.5, 0.4, 0.3, 0.2]) + 0.05
POSTURE = dict(K_n=np.diag([1.0, 2.0, 3.0, 4.0]), q_0=Q_STAR, D_n=[[0.3, 0.1, 0, 0], [0.1, 0.3, 0, 0],
                                                                    [0, 0, 0.3, 0], [0, 0, 0, 0.3]])


def controllers():
    yield "springs", ARM, TwoSpringImpedance(ARM, X_E, X_2, **GAINS)
    yield "joint damping", ARM, TwoSpringImpedance(ARM, X_E, X_2, **GAINS, K_q=K_Q)
    yield "posture", ARM, TwoSpringImpedance(ARM, X_E, X_2, **GAINS, **POSTURE)
    yield "null damping", ARM, TwoSpringImpedance(ARM, X_E, X_2, **GAINS, D_n=0.2)
    yield "gravity", ARM_V, TwoSpringImpedance(ARM_V, X_E, X_2, **GAINS, K_q=0.3, gravity=True)


CASES = list(controllers())
IDS = [c[0] for c in CASES]


def written_out(ctrl, q, dq):
    """The law typed from its definition (eq:p1-law, eq:p1-fix, eq:p1-posture), independently of _law."""
    arm = ctrl.model
    J_e, J_2 = arm.jacobian(q, 4), arm.jacobian(q, 1)
    F_e = ctrl.K_pe @ (arm.position(q, 4) - ctrl.x_ed) + ctrl.K_de @ J_e @ dq
    F_2 = ctrl.K_p2 @ (arm.position(q, 1) - ctrl.x_2d) + ctrl.K_d2 @ J_2 @ dq
    tau = -J_e.T @ F_e - J_2.T @ F_2
    if ctrl.K_q is not None:
        tau -= ctrl.K_q @ dq
    if ctrl.K_n is not None or ctrl.D_n is not None:
        tau_0 = np.zeros(4)
        if ctrl.K_n is not None:
            tau_0 -= ctrl.K_n @ (q - ctrl.q_0)
        if ctrl.D_n is not None:
            tau_0 -= ctrl.D_n @ dq
        # Khatib's dynamically consistent projector with the full-rank task Jacobian [J_e; e_1^T]
        H = arm.H(q)
        J_t = np.vstack([J_e, np.eye(4)[0]])
        Lam = np.linalg.inv(J_t @ np.linalg.solve(H, J_t.T))
        N_T = np.eye(4) - J_t.T @ Lam @ J_t @ np.linalg.inv(H)
        tau += N_T @ tau_0
    if ctrl.gravity:
        tau += arm.g(q)
    return tau


@pytest.mark.parametrize("name, plant, ctrl", CASES, ids=IDS)
def test_the_law_is_the_written_out_formula(name, plant, ctrl, rng):
    for _ in range(10):
        q, dq = Q_STAR + 0.5 * rng.normal(size=4), rng.normal(size=4)
        tau, z = ctrl(0.0, q, dq, ctrl.z0, None)
        np.testing.assert_allclose(tau, written_out(ctrl, q, dq), rtol=1e-10, atol=1e-10)
        assert z.shape == (0,)


class _GenericPoints:
    """x_e, x_2, J_e, J_2 as given sympy matrices: what two_spring_law reads of an arm."""

    def __init__(self, *points):
        self._points = points

    def points(self, q):
        return self._points


def test_the_law_runs_on_generic_symbols():
    """two_spring_law on free symbols (any J_e, J_2, gains, K_q) is eq:p1-law + eq:p1-fix."""
    xe, x2, xed, x2d = (vector_symbols(n, 2) for n in ("xe", "x2", "xed", "x2d"))
    Je, J2, v = matrix_symbols("Je", 2, 4), matrix_symbols("J2", 2, 4), vector_symbols("v", 4)
    G = dict(x_ed=xed, x_2d=x2d, K_q=matrix_symbols("Kq", 4),
             **{k: matrix_symbols(k, 2) for k in ("K_pe", "K_de", "K_p2", "K_d2")})
    tau = two_spring_law(None, v, _GenericPoints(xe, x2, Je, J2), G)
    F_e = G["K_pe"] * (xe - xed) + G["K_de"] * Je * v
    F_2 = G["K_p2"] * (x2 - x2d) + G["K_d2"] * J2 * v
    assert isinstance(tau, sp.MatrixBase)
    assert (tau - (-Je.T * F_e - J2.T * F_2 - G["K_q"] * v)).expand() == sp.zeros(4, 1)


@pytest.mark.parametrize("name, plant, ctrl", CASES, ids=IDS)
def test_fused_torque_equals_the_generic_loop(name, plant, ctrl, rng):
    q0 = Q_STAR + np.array([-0.3, 0.2, -0.2, 0.3])
    fused = simulate(plant, ctrl, 2.0, q0, n_out=201, rtol=1e-10, atol=1e-12)
    generic = simulate(plant, ctrl, 2.0, q0, n_out=201, rtol=1e-10, atol=1e-12, fused=False)
    assert (fused.loop, generic.loop) == ("fused", "generic")
    np.testing.assert_allclose(fused.q, generic.q, atol=1e-8)
    np.testing.assert_allclose(fused.tau, generic.tau, rtol=1e-7, atol=1e-7)
    loop, _ = compile_closed_loop(plant, ctrl, None)
    for _ in range(5):
        x = np.concatenate((Q_STAR + rng.normal(size=4), rng.normal(size=4)))
        tau, _ = ctrl(0.0, x[:4], x[4:], ctrl.z0, None)
        expected = np.concatenate((x[4:], plant.forward(x[:4], x[4:], tau)))
        np.testing.assert_allclose(loop.rhs(0.0, x), expected, rtol=1e-11, atol=1e-11)
        np.testing.assert_allclose(loop.tau(np.zeros(1), x[None, :])[0], tau, rtol=1e-11, atol=1e-11)


def test_a_subclass_that_overrides_call_is_not_fused():
    class Leaky(TwoSpringImpedance):
        def __call__(self, t, q, dq, z, ref):
            tau, z = super().__call__(t, q, dq, z, ref)
            return tau - 0.1 * dq, z

    ctrl = Leaky(ARM, X_E, X_2, **GAINS)
    assert compile_closed_loop(ARM, ctrl, None)[0] is None
    r = simulate(ARM, ctrl, 0.5, Q_STAR + 0.1, n_out=3)
    assert r.loop == "generic" and "__call__" in r.extra["why_generic"]
    plain = simulate(ARM, TwoSpringImpedance(ARM, X_E, X_2, **GAINS), 0.5, Q_STAR + 0.1, n_out=3)
    assert np.abs(plain.dq - r.dq).max() > 1e-4


def test_the_posture_term_lives_in_the_null_space(rng):
    """N^T tau_0 moves neither x_e nor x_2 (J H^-1 N^T tau_0 = 0) and keeps n^T tau_0."""
    with_n = TwoSpringImpedance(ARM, X_E, X_2, **GAINS, **POSTURE)
    without = TwoSpringImpedance(ARM, X_E, X_2, **GAINS)
    for _ in range(10):
        q, dq = Q_STAR + 0.5 * rng.normal(size=4), rng.normal(size=4)
        tau_N = with_n(0, q, dq, with_n.z0, None)[0] - without(0, q, dq, without.z0, None)[0]
        acc = np.linalg.solve(ARM.H(q), tau_N)
        scale = np.abs(acc).max()
        assert scale > 1e-3                                   # the term acts ...
        assert np.abs(ARM.jacobian(q, 4) @ acc).max() < 1e-10 * scale   # ... but not on x_e
        assert np.abs(ARM.jacobian(q, 1) @ acc).max() < 1e-10 * scale   # nor on x_2
        n = with_n.self_motion(q)
        tau_0 = -POSTURE["K_n"] @ (q - Q_STAR) - np.asarray(POSTURE["D_n"]) @ dq
        assert abs(n @ tau_N - n @ tau_0) < 1e-10 * np.abs(tau_0).max()


def test_self_motion_direction_spans_the_null_space(rng):
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, 4)
        w = self_motion_direction(ARM.jacobian(q, 4))
        J = np.vstack([ARM.jacobian(q, 4), ARM.jacobian(q, 1)])
        assert np.linalg.norm(w) > 1e-3
        assert np.abs(J @ w).max() < 1e-12 * np.linalg.norm(w)
        assert np.linalg.matrix_rank(J, tol=1e-9) == 3
    ctrl = TwoSpringImpedance(ARM, X_E, X_2, **GAINS)
    with pytest.raises(ValueError, match="in line"):
        ctrl.self_motion([0.3, 0.2, 0.0, 0.0])           # links 2 to 4 straight


@pytest.mark.parametrize("name, plant, ctrl", CASES, ids=IDS)
def test_linearisation_is_the_derivative_of_the_law(name, plant, ctrl, rng):
    q = Q_STAR + 0.3 * rng.normal(size=4)                 # not an equilibrium: J^T' F counts
    K, D = ctrl.linearisation(q)
    h = 1e-6
    tau = lambda q_, dq_: ctrl(0, q_, dq_, ctrl.z0, None)[0]
    fd_K = -np.column_stack([(tau(q + h * e, 0 * q) - tau(q - h * e, 0 * q)) / (2 * h) for e in np.eye(4)])
    fd_D = -np.column_stack([(tau(q, h * e) - tau(q, -h * e)) / (2 * h) for e in np.eye(4)])
    np.testing.assert_allclose(K, fd_K, rtol=1e-6, atol=1e-6 * np.abs(K).max())
    np.testing.assert_allclose(D, fd_D, rtol=1e-6, atol=1e-6 * np.abs(D).max())


def test_linearisation_at_the_target_is_eq_p1_linear():
    ctrl = TwoSpringImpedance(ARM, X_E, X_2, **GAINS)
    K, D = ctrl.linearisation(Q_STAR)
    J_e, J_2 = ARM.jacobian(Q_STAR, 4), ARM.jacobian(Q_STAR, 1)
    np.testing.assert_allclose(K, J_e.T @ ctrl.K_pe @ J_e + J_2.T @ ctrl.K_p2 @ J_2, atol=1e-12)
    np.testing.assert_allclose(D, J_e.T @ ctrl.K_de @ J_e + J_2.T @ ctrl.K_d2 @ J_2, atol=1e-12)


def test_linearisation_with_gravity_compensated_contains_minus_dg_dq():
    """gravity=True: K + dg/dq is the closed loop's stiffness, the horizontal arm's K."""
    q = Q_STAR + np.array([0.2, -0.1, 0.3, 0.1])          # not an equilibrium either
    K_0, D_0 = TwoSpringImpedance(ARM, X_E, X_2, **GAINS).linearisation(q)
    K_v, D_v = TwoSpringImpedance(ARM_V, X_E, X_2, **GAINS, gravity=True).linearisation(q)
    h = 1e-6
    dg = np.column_stack([(ARM_V.g(q + h * e) - ARM_V.g(q - h * e)) / (2 * h) for e in np.eye(4)])
    assert np.abs(dg).max() > 10.0                        # gravity matters here
    np.testing.assert_allclose(K_v + dg, K_0, atol=1e-7 * np.abs(K_0).max())
    np.testing.assert_allclose(D_v, D_0, atol=1e-12)


def test_storage_function_decreases_at_the_stated_rate():
    ctrl = TwoSpringImpedance(ARM, X_E, X_2, **GAINS, K_q=K_Q)
    r = simulate(ARM, ctrl, 2.0, Q_STAR + np.array([-0.3, 0.2, -0.2, 0.3]), n_out=2001)
    V, dV = ctrl.V(r.q, r.dq), ctrl.V_dot(r.q, r.dq)
    assert V[0] - V[-1] > 0.5 and max_increase(V) <= 1e-9 * V[0]
    err, scale = derivative_mismatch(r.t, V, dV)
    assert err <= 1e-2 * scale  # O(dt^2) differencing error of the fast distal-link transient
    posture = TwoSpringImpedance(ARM, X_E, X_2, **GAINS, D_n=0.2)
    with pytest.raises(ValueError, match="posture"):
        posture.V(r.q, r.dq)


def test_task_errors_and_forces():
    ctrl = TwoSpringImpedance(ARM, X_E + [0.1, 0.0], X_2, **GAINS)
    ee, e2 = ctrl.task_errors(np.tile(Q_STAR, (3, 1)))
    np.testing.assert_allclose(ee, np.tile([-0.1, 0.0], (3, 1)), atol=1e-12)
    np.testing.assert_allclose(e2, 0.0, atol=1e-12)
    F_e, F_2 = ctrl.forces(Q_STAR, np.zeros(4))
    np.testing.assert_allclose(F_e, ctrl.K_pe @ [-0.1, 0.0])
    np.testing.assert_allclose(F_2, 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="Q"):
        ctrl.task_errors(np.zeros((3, 2)))


@pytest.mark.parametrize("gain", ["K_pe", "K_de", "K_p2", "K_d2"])
@pytest.mark.parametrize("value", [[[10, 1], [0, 10]], [[1, 2], [2, 1]], 0.0, -1.0, [1.0, np.nan],
                                   np.eye(3)])
def test_spring_gains_must_be_2x2_spd(gain, value):
    with pytest.raises(ValueError, match=gain):
        TwoSpringImpedance(ARM, X_E, X_2, **{**GAINS, gain: value})


@pytest.mark.parametrize("kw, match", [
    (dict(K_q=0.0), "K_q"), (dict(K_q=np.eye(2)), "K_q"), (dict(K_q=[[1, 2], [3, 4]]), "K_q"),
    (dict(K_n=-1.0, q_0=Q_STAR), "K_n"), (dict(D_n=[[1, 0, 0, 0]] * 4), "D_n"),
    (dict(K_n=1.0, q_0=[0, 0, 0]), "q_0"), (dict(K_n=1.0), "q_0"), (dict(q_0=Q_STAR), "K_n"),
    (dict(K_n=1.0, q_0=[0, 0, 0, np.inf]), "q_0"), (dict(gravity="yes"), "gravity"),
    (dict(K_q=True), "K_q"), (dict(K_n=None, q_0=None, D_n="much"), "D_n"),
])
def test_optional_terms_reject_bad_input(kw, match):
    with pytest.raises(ValueError, match=match):
        TwoSpringImpedance(ARM, X_E, X_2, **GAINS, **kw)


@pytest.mark.parametrize("x_ed, x_2d, match", [
    ([1.0, 2.0, 3.0], X_2, "x_ed"), ([1.0], X_2, "x_ed"), (X_E, [[0.5, 0.5]], "x_2d"),
    (X_E, [np.nan, 0.0], "x_2d"), ("far", X_2, "x_ed"),
])
def test_targets_must_be_points_of_the_plane(x_ed, x_2d, match):
    with pytest.raises(ValueError, match=match):
        TwoSpringImpedance(ARM, x_ed, x_2d, **GAINS)


def test_model_checks():
    with pytest.raises(ValueError, match="model"):
        TwoSpringImpedance("arm", X_E, X_2, **GAINS)
    one = PlanarArm([1.0], [1.0], [0.5], [0.1])
    with pytest.raises(ValueError, match="2 links"):
        TwoSpringImpedance(one, X_E, X_2, **GAINS)
    three = PlanarArm([1.0, 1.0, 1.0], [1.0] * 3, [0.5] * 3, [0.1] * 3)
    TwoSpringImpedance(three, X_E, X_2, **GAINS)       # the springs work for any n >= 2
    with pytest.raises(ValueError, match="four-link"):
        TwoSpringImpedance(three, X_E, X_2, **GAINS, D_n=1.0)
    ctrl = TwoSpringImpedance(ARM, X_E, X_2, **GAINS)
    with pytest.raises(ValueError, match="q_eq"):
        ctrl.linearisation([0.0, 0.0])
    with pytest.raises(ValueError, match="dq"):
        ctrl.forces(Q_STAR, [0.0])


@pytest.mark.parametrize("Q, match", [
    (np.full((3, 4), 1j), "real number"), (np.ones((3, 4), dtype=bool), "real number"),
    ([[0.1, 0.2, 0.3]], r"shape \(N, 4\)"), ([[np.nan, 0.0, 0.0, 0.0]], "finite"),
])
def test_trajectory_helpers_take_only_real_joint_trajectories(Q, match):
    ctrl = TwoSpringImpedance(ARM, X_E, X_2, **GAINS)
    for measure in (ctrl.task_errors, lambda Q_: ctrl.V(Q_, Q_), lambda Q_: ctrl.V_dot(Q_, Q_)):
        with pytest.raises(ValueError, match=match):
            measure(Q)


def test_linearisation_where_the_posture_projector_is_singular_is_refused():
    ctrl = TwoSpringImpedance(ARM, X_E, X_2, **GAINS, **POSTURE)
    straight = np.array([0.9, 0.0, 0.0, 0.0])         # links 2 to 4 and the tip in one line
    assert np.linalg.norm(self_motion_direction(ARM.jacobian(straight, 4))) < 1e-12
    with pytest.raises(ValueError, match="links 2 to 4 are in line"):
        ctrl.linearisation(straight)
    K, D = ctrl.linearisation(Q_STAR)                 # and where it is not singular, finite
    assert np.isfinite(K).all() and np.isfinite(D).all()
