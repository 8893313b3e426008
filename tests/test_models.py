"""The models against finite differences, their structure, an independent Lagrangian derivation;
and the models as values: immutable, replaceable, picklable, subclassable."""

import dataclasses
import pickle

import numpy as np
import pytest
import sympy as sp

from armlib import (AdaptivePD, AdaptiveTracking, DampedModel, Pendulum, PlanarArm, Trajectory, TwoLinkArm,
                    simulate)
from armlib.models.arm import _specialised
from armlib.models.symbolic import matrix_symbols, planar_dynamics, planar_kinematics, vector_symbols


def four_link():
    return PlanarArm(l=[1.0, 0.8, 0.6, 0.4], m=[2.0, 1.5, 1.0, 0.5], lc=[0.5, 0.4, 0.3, 0.2],
                     I=[0.2, 0.1, 0.05, 0.02])


ARMS = {"two": TwoLinkArm(m1=1.3, m2=0.7, l1=1.1, l2=0.9, lc1=0.6, lc2=0.4, I1=0.12, I2=0.08),
        "four": four_link()}


@pytest.mark.parametrize("name", ARMS)
def test_jacobian_matches_central_differences(name, rng):
    arm = ARMS[name]
    h = 1e-6
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, arm.n)
        for k in range(1, arm.n + 1):
            J = arm.jacobian(q, k)
            fd = np.column_stack([
                (arm.position(q + h * e, k) - arm.position(q - h * e, k)) / (2 * h) for e in np.eye(arm.n)
            ])
            np.testing.assert_allclose(J, fd, atol=1e-7)


def test_joint2_jacobian_depends_on_q1_only():
    arm = four_link()
    J2 = arm.jacobian([0.3, -0.4, 1.0, 0.2], 1)
    assert np.linalg.matrix_rank(J2) == 1
    np.testing.assert_array_equal(J2[:, 1:], 0.0)


@pytest.mark.parametrize("name", ARMS)
def test_H_symmetric_positive_definite(name, rng):
    arm = ARMS[name]
    for _ in range(10):
        H = arm.H(rng.uniform(-np.pi, np.pi, arm.n))
        np.testing.assert_allclose(H, H.T, atol=1e-14)
        assert np.linalg.eigvalsh(H).min() > 0


@pytest.mark.parametrize("name", ARMS)
def test_Hdot_minus_2C_is_skew(name, rng):
    arm = ARMS[name]
    h = 1e-6
    for _ in range(5):
        q, dq = rng.uniform(-np.pi, np.pi, arm.n), rng.normal(size=arm.n)
        Hdot = (arm.H(q + h * dq) - arm.H(q - h * dq)) / (2 * h)  # along the motion q + t dq
        N = Hdot - 2 * arm.C(q, dq)
        np.testing.assert_allclose(N, -N.T, atol=1e-7)
        assert np.abs(N).max() > 1e-3  # the check is not vacuous


@pytest.mark.parametrize("name", ARMS)
def test_energy_conserved_without_torque(name):
    arm = ARMS[name]

    def zero(t, q, dq, z, ref):
        return np.zeros(arm.n), z

    q0 = np.linspace(0.3, -0.5, arm.n)
    dq0 = np.linspace(0.5, 1.0, arm.n)
    r = simulate(arm, zero, 5.0, q0, dq0, rtol=1e-10, atol=1e-12, n_out=201)
    E = np.array([arm.energy(q, dq) for q, dq in zip(r.q, r.dq)])
    assert np.ptp(r.q[:, 0]) > 0.5  # it really swung
    assert np.max(np.abs(E - E[0])) <= 1e-7 * abs(E[0])


def test_viscous_damping_dissipates_at_rate_dq_D_dq():
    D = np.array([[0.4, 0.1], [0.1, 0.3]])
    arm = TwoLinkArm(D=D)

    def zero(t, q, dq, z, ref):
        return np.zeros(2), z

    r = simulate(arm, zero, 2.0, [0.2, 0.3], [1.0, -0.5], rtol=1e-11, atol=1e-12, n_out=2001)
    E = np.array([arm.energy(q, dq) for q, dq in zip(r.q, r.dq)])
    dE = np.gradient(E, r.t)
    expected = -np.einsum("ti,ij,tj->t", r.dq, D, r.dq)
    # central differences on dt = 1 ms: O(dt^2) error, far below the rate itself
    assert np.max(np.abs(dE[1:-1] - expected[1:-1])) <= 1e-3 * np.max(np.abs(expected))


def test_regressor_reproduces_dynamics(rng):
    arm = ARMS["two"]
    for _ in range(20):
        q, dq, dqr, ddqr = (rng.normal(size=2) * 2 for _ in range(4))
        lhs = arm.Y(q, dq, dqr, ddqr) @ arm.a
        rhs = arm.H(q) @ ddqr + arm.C(q, dq) @ dqr + arm.g(q)
        np.testing.assert_allclose(lhs, rhs, rtol=1e-12, atol=1e-12)


def test_pendulum_regressor_reproduces_dynamics(rng):
    p = Pendulum(J=0.7, b=0.3, mgl=2.5)
    for _ in range(20):
        q, dq, dqr, ddqr = rng.normal(size=4) * 2
        lhs = (p.Y(q, dq, dqr, ddqr) @ p.a)[0]
        rhs = p.J * ddqr + p.b * dq * abs(dq) + p.mgl * np.sin(q)
        assert abs(lhs - rhs) <= 1e-12 * max(1.0, abs(rhs))


def test_two_link_parameters_are_the_problem_set_grouping():
    arm = TwoLinkArm(m1=1.3, m2=0.7, l1=1.1, l2=0.9, lc1=0.6, lc2=0.4, I1=0.12, I2=0.08, gravity=9.8)
    expected = [1.3 * 0.36 + 0.7 * 1.21 + 0.12, 0.7 * 0.16 + 0.08, 0.7 * 1.1 * 0.4,
                (1.3 * 0.6 + 0.7 * 1.1) * 9.8, 0.7 * 0.4 * 9.8]
    np.testing.assert_allclose(arm.a, expected, rtol=1e-14)


def test_two_link_dynamics_match_independent_lagrangian():
    """Euler-Lagrange from T and P written out by geometry, not from armlib."""
    t = sp.Symbol("t")
    m1, m2, l1, lc1, lc2, I1, I2, g0 = sp.symbols("m1 m2 l1 lc1 lc2 I1 I2 g", positive=True)
    th1, th2 = sp.Function("th1")(t), sp.Function("th2")(t)
    x1, y1 = lc1 * sp.cos(th1), lc1 * sp.sin(th1)
    x2 = l1 * sp.cos(th1) + lc2 * sp.cos(th1 + th2)
    y2 = l1 * sp.sin(th1) + lc2 * sp.sin(th1 + th2)
    v2 = lambda x, y: sp.diff(x, t) ** 2 + sp.diff(y, t) ** 2  # noqa: E731
    T = (m1 * v2(x1, y1) + I1 * sp.diff(th1, t) ** 2 + m2 * v2(x2, y2)
         + I2 * sp.diff(th1 + th2, t) ** 2) / 2
    P = m1 * g0 * y1 + m2 * g0 * y2
    L = T - P
    eqs = [sp.diff(sp.diff(L, sp.diff(th, t)), t) - sp.diff(L, th) for th in (th1, th2)]

    d = planar_dynamics(2)
    k = d.kin
    q1, q2 = k.q
    dq1, dq2 = k.dq
    dd1, dd2 = sp.symbols("dd1 dd2")
    sub = {sp.diff(th1, t, 2): dd1, sp.diff(th2, t, 2): dd2, sp.diff(th1, t): dq1,
           sp.diff(th2, t): dq2}
    eqs = [e.subs(sub).subs({th1: q1, th2: q2}) for e in eqs]
    ours = d.H * sp.Matrix([dd1, dd2]) + d.C * k.dq + d.g
    names = {k.m[0]: m1, k.m[1]: m2, k.l[0]: l1, k.lc[0]: lc1, k.lc[1]: lc2, k.I[0]: I1,
             k.I[1]: I2, k.gravity: g0}
    for i in range(2):
        assert sp.simplify(sp.expand(eqs[i] - ours[i].subs(names))) == 0
    # and H alone: the coefficients of the accelerations
    for i in range(2):
        for j, dd in enumerate((dd1, dd2)):
            assert sp.simplify(sp.diff(eqs[i], dd) - d.H[i, j].subs(names)) == 0


def test_four_link_equations_match_lagrangian_numerically(rng):
    """Euler-Lagrange by symbolic differentiation of T - P for four links."""
    d = planar_dynamics(4)
    k = d.kin
    arm = four_link()
    L = d.kinetic - d.potential
    dd = sp.Matrix(sp.symbols("dd1:5"))
    # d/dt dL/dq' = sum_j (d^2L/dq' dq_j q'_j + d^2L/dq' dq'_j q''_j)
    dLdv = sp.Matrix([L]).jacobian(k.dq).T
    el = dLdv.jacobian(k.q) * k.dq + dLdv.jacobian(k.dq) * dd - sp.Matrix([L]).jacobian(k.q).T
    par = list(k.l) + list(k.lc) + list(k.m) + list(k.I) + [k.gravity]
    f = sp.lambdify(list(k.q) + list(k.dq) + list(dd) + par, el, "numpy")
    for _ in range(3):
        q, dq, ddq = rng.normal(size=4), rng.normal(size=4), rng.normal(size=4)
        expected = np.asarray(f(*q, *dq, *ddq, *arm._par), dtype=float).ravel()
        ours = arm.H(q) @ ddq + arm.C(q, dq) @ dq + arm.g(q)
        np.testing.assert_allclose(ours, expected, rtol=1e-10, atol=1e-10)


def test_pendulum_forward_solves_the_model(rng):
    p = Pendulum(J=0.7, b=0.3, mgl=2.5)
    for _ in range(20):
        q, dq, tau = rng.normal(size=3) * 2
        ddq = p.forward(np.array([q]), np.array([dq]), np.array([tau]))[0]
        assert abs(p.J * ddq + p.b * dq * abs(dq) + p.mgl * np.sin(q) - tau) <= 1e-12 * max(1.0, abs(tau))


def test_arm_forward_solves_the_model_as_numpy_does(rng):
    """The simulator's fast path (LAPACK's gesv) gives np.linalg.solve's numbers, and solves the model."""
    arm = four_link()
    for _ in range(3):
        q, dq, tau = rng.normal(size=4), rng.normal(size=4), rng.normal(size=4)
        ddq = arm.forward(q, dq, tau)
        assert ddq.shape == (4,)
        H_fn, b_fn = _specialised(4, arm._par)        # its specialised H and C q' + g
        H, b = np.array(H_fn(*q)).reshape(4, 4), np.array(b_fn(*q, *dq))
        np.testing.assert_array_equal(ddq, np.linalg.solve(H, tau - b))
        np.testing.assert_allclose(arm.H(q) @ ddq + arm.C(q, dq) @ dq + arm.g(q), tau, atol=1e-12)


def test_matrix_symbols_never_reuse_a_name():
    for rows, cols, sym in ((3, 4, False), (4, 4, True), (12, 12, False), (11, 11, True)):
        M = matrix_symbols("A", rows, cols, symmetric=sym)
        assert M.shape == (rows, cols)
        assert len(M.free_symbols) == (rows * (rows + 1) // 2 if sym else rows * cols)
        assert M == M.T or not sym


def test_vector_symbols_of_a_name_ending_in_a_digit():
    assert [str(e) for e in vector_symbols("x2", 2)] == ["x21", "x22"]


def test_the_cached_derivations_cannot_be_changed():
    kin, dyn = planar_kinematics(2), planar_dynamics(2)
    for matrix in (kin.q, kin.position[2], kin.jacobian[1], dyn.H, dyn.C, dyn.g):
        with pytest.raises(TypeError):
            matrix[0, 0] = 0
    with pytest.raises(AttributeError):
        dyn.H = sp.zeros(2, 2)


VALUES = {   # a value, and one field with another admissible setting
    "planar": (lambda: PlanarArm([1.0, 0.8, 0.6], [2, 1.5, 1], [0.5, 0.4, 0.3], [0.2, 0.1, 0.05]),
               "gravity", 0.0),
    "two-link": (lambda: TwoLinkArm(m1=1.3, D=[[0.3, 0.05], [0.05, 0.2]]), "gravity", 0.0),
    "two-link-D": (lambda: TwoLinkArm(), "D", [[0.4, 0.1], [0.1, 0.3]]),
    "pendulum": (lambda: Pendulum(J=1.0, b=0.2, mgl=3.0), "mgl", 1.0),
    "damped": (lambda: DampedModel(TwoLinkArm(D=np.diag([1.0, 2.0])), "diagonal"), "kind", "symmetric"),
    "trajectory": (lambda: Trajectory.sinusoids([[1.0, 0.5]], [[1.0, 2.3]]), "name", "renamed"),
}


@pytest.mark.parametrize("case", VALUES)
def test_a_value_cannot_change_and_says_how_to_make_a_new_one(case):
    make, name, other = VALUES[case]
    x = make()
    derived = [a for a in ("a", "n", "q_d", "l", "D") if hasattr(x, a) and a != name]
    for attr in (name, *derived, "anything_new"):
        rule = rf"{type(x).__name__} is immutable, so {attr} cannot change: .*dataclasses\.replace"
        with pytest.raises(dataclasses.FrozenInstanceError, match=rule):
            setattr(x, attr, other)
    with pytest.raises(AttributeError):
        delattr(x, name)
    stored = [v for v in vars(x).values() if isinstance(v, np.ndarray)]
    assert stored or case in ("damped", "trajectory")
    for arr in stored:                                      # the arrays it keeps are read-only
        with pytest.raises(ValueError, match="read-only"):
            arr.flat[0] = 1.0
    y = dataclasses.replace(x, **{name: other})            # a new one, checked again, derived afresh
    assert type(y) is type(x) and not np.array_equal(getattr(x, name), getattr(y, name))


@pytest.mark.parametrize("case, bad", [("planar", -1.0), ("two-link", np.nan), ("pendulum", -2.0),
                                       ("damped", "full"), ("trajectory", 3)])
def test_replace_checks_again(case, bad):
    make, name, _ = VALUES[case]
    with pytest.raises(ValueError, match=name):
        dataclasses.replace(make(), **{name: bad})


def test_a_replaced_arm_has_its_own_dynamics():
    arm = TwoLinkArm()
    flat = dataclasses.replace(arm, gravity=0.0)
    q = np.array([0.3, -0.4])
    assert np.abs(arm.g(q)).max() > 1 and np.array_equal(flat.g(q), np.zeros(2))
    damped = dataclasses.replace(arm, D=[[0.4, 0.0], [0.0, 0.3]])
    dq = np.array([1.0, -1.0])
    assert not np.array_equal(damped.forward(q, dq, np.zeros(2)), arm.forward(q, dq, np.zeros(2)))
    assert np.array_equal(damped.a, arm.a) and DampedModel(damped).a[5:].tolist() == [0.4, 0.0, 0.3]


@pytest.mark.parametrize("case", VALUES)
def test_a_value_pickles_to_the_same_numbers(case, rng):
    x = VALUES[case][0]()
    y = pickle.loads(pickle.dumps(x))
    assert type(y) is type(x) and repr(y) == repr(x)
    if isinstance(x, Trajectory):
        times = np.linspace(0.0, 3.0, 7)
        assert all(np.array_equal(u, v) for u, v in zip(x.evaluate(times), y.evaluate(times)))
        assert x.q_d == y.q_d
        return
    n = x.n
    for _ in range(3):
        q, dq, u, w = (rng.normal(size=n) for _ in range(4))
        if hasattr(x, "forward"):
            assert np.array_equal(x.forward(q, dq, u), y.forward(q, dq, u))
        if hasattr(x, "regressor"):
            assert np.array_equal(x.Y(q, dq, u, w), y.Y(q, dq, u, w)) and np.array_equal(x.a, y.a)


def test_unpickled_pieces_simulate_to_the_same_bits():
    arm, ref = TwoLinkArm(D=[[0.3, 0.05], [0.05, 0.2]]), Trajectory.problem2()
    model = DampedModel(arm)
    arm2, ref2, model2 = pickle.loads(pickle.dumps((arm, ref, model)))
    for fused in (True, False):
        runs = [simulate(a, AdaptivePD(m, 5.0, 50.0, 10.0, 0.1), 1.0, [0, 0], reference=r, n_out=11,
                         fused=fused) for a, m, r in ((arm, model, ref), (arm2, model2, ref2))]
        assert np.array_equal(runs[0].q, runs[1].q) and np.array_equal(runs[0].a_hat, runs[1].a_hat)
    pend = Pendulum(J=1.0, b=0.2, mgl=3.0)
    sines = Trajectory.sinusoids([[1.0, 0.5]], [[1.0, 2.3]])
    runs = [simulate(p, AdaptiveTracking(p, 1.0, 2.0, 0.1), 1.0, [0.0], reference=r, n_out=11)
            for p, r in ((pend, sines), pickle.loads(pickle.dumps((pend, sines))))]
    assert np.array_equal(runs[0].q, runs[1].q)


class JointLimited(TwoLinkArm):
    """An engineer's own plant: a stiff spring beyond q2 = 2.6 rad, added in forward."""

    def forward(self, q, dq, tau):
        return super().forward(q, dq, tau - np.array([0.0, 500.0 * max(q[1] - 2.6, 0.0)]))


@dataclasses.dataclass(frozen=True)
class LimitedBy(TwoLinkArm):
    """The same spring with its stiffness as a field of its own."""

    k: float = 500.0

    def forward(self, q, dq, tau):
        return super().forward(q, dq, tau - np.array([0.0, self.k * max(q[1] - 2.6, 0.0)]))


@pytest.mark.parametrize("cls", [JointLimited, LimitedBy])
def test_a_subclass_of_a_value_still_works(cls):
    arm = cls()
    assert isinstance(arm, TwoLinkArm) and np.array_equal(arm.a, TwoLinkArm().a)
    q, dq = np.array([0.0, 2.8]), np.zeros(2)
    assert arm.forward(q, dq, np.zeros(2))[1] < TwoLinkArm().forward(q, dq, np.zeros(2))[1] - 50
    heavier = dataclasses.replace(arm, m2=2.0)
    assert type(heavier) is cls and heavier.m2 == 2.0 and heavier.a[2] == 2 * arm.a[2]
    again = pickle.loads(pickle.dumps(heavier))
    assert type(again) is cls
    assert np.array_equal(again.forward(q, dq, np.zeros(2)), heavier.forward(q, dq, np.zeros(2)))
    push = lambda t, q, dq, z, ref: (np.array([0.0, 30.0]) - 5 * dq, z)  # noqa: E731
    free, limited = (simulate(a, push, 3.0, [0.0, 2.0], fused=False, n_out=301) for a in (TwoLinkArm(), arm))
    assert limited.q[:, 1].max() < free.q[:, 1].max() - 0.1
