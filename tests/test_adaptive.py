"""The adaptive laws and the simulator, on the Problem 2 closed loop."""

import numpy as np
import pytest
import sympy as sp

from armlib import AdaptivePD, AdaptiveTracking, TwoLinkArm, Trajectory, simulate
from armlib.laws.lyapunov import derivative_mismatch, max_increase


def test_adaptive_pd_with_Kp_equal_Lambda_KD_is_the_slotine_li_law(rng):
    arm = TwoLinkArm()
    K = np.array([[10.0, 1.0], [1.0, 8.0]])
    L = 3.0 * np.eye(2)
    a = AdaptiveTracking(arm, L, K, 0.5)
    b = AdaptivePD(arm, L, K_p=3.0 * K, K_d=K, P=0.5)
    for _ in range(10):
        args = (0.0, rng.normal(size=2), rng.normal(size=2), rng.normal(size=5),
                tuple(rng.normal(size=2) for _ in range(3)))
        ta, za = a(*args)
        tb, zb = b(*args)
        np.testing.assert_allclose(ta, tb, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(za, zb, rtol=1e-12, atol=1e-12)


def test_wrong_sign_diverges_and_right_sign_converges():
    """The draft's mix (q~ = q_d - q with q'_r = q'_d - Lambda q~) is unstable."""
    arm, ref = TwoLinkArm(), Trajectory.problem2()
    good = AdaptiveTracking(arm, 5.0, 10.0, 0.1)
    r = simulate(arm, good, 10.0, [0, 0], reference=ref, n_out=201)
    assert np.abs(r.q_tilde[-1]).max() < 0.2

    class DraftSign(AdaptiveTracking):
        @staticmethod
        def _errors(q, dq, ref, Lambda):
            q_d, dq_d, ddq_d = ref
            e, de = q_d - q, dq_d - dq                  # the draft's q~
            dqr, ddqr = dq_d - Lambda @ e, ddq_d - Lambda @ de
            return -e, -de, dqr, ddqr, dq - dqr

    bad = DraftSign(arm, 5.0, 10.0, 0.1)
    r_bad = simulate(arm, bad, 1.0, [0, 0], reference=ref, n_out=101)
    assert np.abs(r_bad.q_tilde[-1]).max() > 1.0


def test_lyapunov_function_of_problem2_decreases_at_the_predicted_rate():
    arm, ref = TwoLinkArm(), Trajectory.problem2()
    P = np.diag([1.0, 1.0, 1.0, 20.0, 20.0])
    K_D = 10.0 * np.eye(2)
    ctrl = AdaptiveTracking(arm, 5.0, K_D, P)
    r = simulate(arm, ctrl, 3.0, [0, 0], reference=ref, n_out=3001, rtol=1e-11, atol=1e-12)
    s = r.s
    a_t = r.a_hat - arm.a
    Pinv = np.linalg.inv(P)
    V = np.array([0.5 * si @ arm.H(qi) @ si + 0.5 * ai @ Pinv @ ai for si, qi, ai in zip(s, r.q, a_t)])
    dV = -np.einsum("ti,ij,tj->t", s, K_D, s)
    assert V[0] - V[-1] > 1.0
    assert max_increase(V) <= 1e-9 * V[0]
    err, scale = derivative_mismatch(r.t, V, dV)
    assert err <= 1e-2 * scale  # O(dt^2) differencing error, largest in the first milliseconds


def test_result_fields_are_consistent():
    arm, ref = TwoLinkArm(), Trajectory.problem2()
    ctrl = AdaptiveTracking(arm, 5.0, 10.0, 0.1)
    r = simulate(arm, ctrl, 1.0, [0.1, -0.1], [0.0, 0.2], reference=ref, n_out=11)
    assert r.t.shape == (11,) and r.q.shape == (11, 2) and r.a_hat.shape == (11, 5)
    np.testing.assert_allclose(r.q[0], [0.1, -0.1])
    np.testing.assert_allclose(r.dq[0], [0.0, 0.2])
    np.testing.assert_allclose(r.q_d[:, 0], 2 * (1 - np.exp(-r.t)))
    # tau at t = 0 from the law itself: a^ = 0, so tau = -K_D s(0)
    s0 = (r.dq[0] - r.dq_d[0]) + 5.0 * (r.q[0] - r.q_d[0])
    np.testing.assert_allclose(r.tau[0], -10.0 * s0)


def test_fixed_estimate_when_not_adapting():
    arm, ref = TwoLinkArm(), Trajectory.problem2()
    ctrl = AdaptiveTracking(arm, 5.0, 10.0, 0.1, a_hat0=arm.a, adapt=False)
    q_d0, dq_d0, _ = ref(0.0)
    r = simulate(arm, ctrl, 3.0, q_d0, dq_d0, reference=ref, n_out=31)
    np.testing.assert_array_equal(r.a_hat[-1], arm.a)
    assert np.abs(r.q_tilde).max() < 1e-6  # exact model, s(0) = 0: perfect tracking


def test_law_on_numbers_is_the_controller_and_on_symbols_the_formula(rng):
    """AdaptivePD.law runs the simulator's lines: on numbers it equals a call of
    the controller, on sympy symbols it is tau = Y a^ - K_d q~' - K_p q~ with
    q'_r = q'_d - Lambda q~ and a^' = -P Y^T s (eq:adaptive-pd)."""
    arm = TwoLinkArm()
    ctrl = AdaptivePD(arm, 3.0, K_p=np.diag([30.0, 20.0]), K_d=10.0, P=0.5)
    q, dq, a_hat = rng.normal(size=2), rng.normal(size=2), rng.normal(size=5)
    ref = tuple(rng.normal(size=2) for _ in range(3))
    tau, da = ctrl.law(q, dq, a_hat, ref, arm.regressor, ctrl.gains)
    tau_c, da_c = ctrl(0.0, q, dq, a_hat, ref)
    np.testing.assert_array_equal(tau, tau_c)
    np.testing.assert_array_equal(da, da_c)

    lam = sp.Symbol("lambda")
    qs, dqs, qd, dqd, ddqd = (sp.Matrix(sp.symbols(f"{n}1:3")) for n in
                              ("q", "dq", "qd", "dqd", "ddqd"))
    Ys = sp.Matrix(2, 3, sp.symbols("y1:7"))
    ah = sp.Matrix(sp.symbols("ah1:4"))
    Kp, Kd = (sp.Matrix(2, 2, sp.symbols(f"{n}1:5")) for n in ("kp", "kd"))
    P = sp.Matrix(3, 3, sp.symbols("p1:10"))
    seen = []

    def regressor(q_, dq_, dqr, ddqr):
        seen.append((dqr, ddqr))
        return Ys

    G = {"Lambda": lam * sp.eye(2), "P": P, "K_p": Kp, "K_d": Kd}
    tau_s, da_s = ctrl.law(qs, dqs, ah, (qd, dqd, ddqd), regressor, G)
    qt, dqt = qs - qd, dqs - dqd
    assert (tau_s - (Ys * ah - Kd * dqt - Kp * qt)).expand() == sp.zeros(2, 1)
    assert (da_s + P * Ys.T * (dqt + lam * qt)).expand() == sp.zeros(3, 1)
    dqr, ddqr = seen[0]
    assert (dqr - (dqd - lam * qt)).expand() == sp.zeros(2, 1)
    assert (ddqr - (ddqd - lam * dqt)).expand() == sp.zeros(2, 1)
    with pytest.raises(ValueError, match="missing \\['K_d'\\]"):
        ctrl.law(q, dq, a_hat, ref, arm.regressor, {"Lambda": 1, "P": 1, "K_p": 1})
