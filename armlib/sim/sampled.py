"""What lies between the control law and the plant: torque limits and a sampled, noisy sensor.

``simulate(..., tau_max=L)`` gives the plant ``clip(tau, -L, L)`` (:class:`TorqueLimit`);
``simulate(..., sensor=Sensor(...))`` runs the controller as a digital one (:func:`run_sampled`).
"""

import math

import numpy as np

from .._checks import derive, integer, positive_scalar, positive_vector, real_array, value
from ..laws.projection import held
from .failures import Stop, arithmetic

__all__ = ["TorqueLimit", "Sensor", "run_sampled", "MAX_SAMPLES"]

#: the most samples of one sampled run (its noise is drawn in advance): 1e7, hours at 1 kHz
MAX_SAMPLES = 10_000_000


def _per_joint(name: str, value_, n: int, *, allow_zero: bool) -> np.ndarray:
    """A scalar (the same for every joint) or one value per joint, checked."""
    arr = real_array(name, value_)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    return positive_vector(name, arr, n, allow_zero=allow_zero)


@value
class TorqueLimit:
    """Actuator saturation ``|tau_i| <= tau_max_i``: the plant gets ``clip(tau, -tau_max, tau_max)``.

    Parameters
    ----------
    tau_max : float or array_like
        The limit [N m], positive: a scalar for every joint or one per joint.
    n : int
        The joints.

    Examples
    --------
    >>> TorqueLimit(30.0, 2)(np.array([45.0, -10.0]))
    array([ 30., -10.])
    """

    tau_max: object
    n: int

    def __post_init__(self):
        n = integer("n", self.n, 1)
        derive(self, tau_max=_per_joint("tau_max", self.tau_max, n, allow_zero=False))

    def __call__(self, tau):
        """The applied torque, for one torque vector or an array of them (time along axis 0)."""
        return np.clip(tau, -self.tau_max, self.tau_max)


@value
class Sensor:
    """A sampled measurement of q and q' with Gaussian noise, for ``simulate(..., sensor=...)``.

    Parameters
    ----------
    rate : float
        Samples per second, positive (at most 1e7 samples per run).
    sigma_q, sigma_dq : float or array_like
        Standard deviations [rad], [rad/s], non-negative: a scalar or one per joint.
    seed : int
        Fixes the noise (``numpy.random.default_rng(seed)``), non-negative.
    max_step : float
        The longest RK4 step of the plant between samples [s], positive.
    """

    rate: float
    sigma_q: object = 0.0
    sigma_dq: object = 0.0
    seed: int = 0
    max_step: float = 1e-3

    def __post_init__(self):
        new = {"rate": positive_scalar("rate", self.rate), "seed": integer("seed", self.seed, 0),
               "max_step": positive_scalar("max_step", self.max_step)}
        for name in ("sigma_q", "sigma_dq"):  # their length against the arm's joints in noise()
            v = getattr(self, name)
            arr = _per_joint(name, v, np.size(v), allow_zero=True)
            new[name] = float(arr[0]) if np.ndim(v) == 0 else arr
        derive(self, **new)

    def noise(self, count: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The noise of ``count`` samples of an n-joint arm: (n_q, n_dq), each (count, n)."""
        sq = _per_joint("sigma_q", self.sigma_q, n, allow_zero=True)
        sdq = _per_joint("sigma_dq", self.sigma_dq, n, allow_zero=True)
        w = np.random.default_rng(self.seed).standard_normal((count, 2 * n))
        return sq * w[:, :n], sdq * w[:, n:]


def run_sampled(pieces, x0, t_eval, t_final, sensor, bounds, watch):
    """The digital loop from ``x0 = (q, q', z)``: (t_eval, X, tau, nfev), or a :class:`Stop`.

    At t_k = k / rate the law reads q, q' with Gaussian noise; its torque and update are held until
    t_{k+1} (the update projected exactly onto ``bounds``, :func:`armlib.laws.projection.held`), the
    plant integrated by RK4 (its evaluations counted by ``watch``). ``X`` is the true state on
    ``t_eval``, ``tau`` the torque the plant received there."""
    n = pieces.n
    h = 1.0 / sensor.rate
    samples = t_final * sensor.rate
    if samples > MAX_SAMPLES:
        raise ValueError(f"sensor.rate * t_final must be at most {MAX_SAMPLES:.0e} samples, got "
                         f"rate = {sensor.rate:g} /s over t_final = {t_final:g} s: {samples:.3g} samples")
    count = max(1, math.ceil(samples - 1e-9))                    # hold intervals
    tol = max(1e-9 * min(h, t_final), 8 * np.spacing(t_final))   # times closer than this are one
    n_q, n_dq = sensor.noise(count, n)

    def accel(t, q, dq):
        watch.nfev += 1
        if watch.nfev > watch.max_nfev or watch.nfev % watch.CHECK_EVERY == 0:
            watch.check_cap(t, np.concatenate((q, dq, z_k)))
        try:
            a = pieces.accel(t, q, dq, tau_k + pieces.push(t, q, dq))  # the torque held since t_k
        except (ArithmeticError, ValueError) as exc:
            if not arithmetic(exc):
                raise
            a = np.full(n, np.nan)  # named below
        if not np.isfinite(a).all():
            raise Stop("non-finite", pieces.culprit(t, np.concatenate((q, dq, z_k))), t_k,
                       np.concatenate((q_k, dq_k, z_k)))
        return a

    def rk4(t, q, dq, dt):
        a1 = accel(t, q, dq)
        v2 = dq + 0.5 * dt * a1
        a2 = accel(t + 0.5 * dt, q + 0.5 * dt * dq, v2)
        v3 = dq + 0.5 * dt * a2
        a3 = accel(t + 0.5 * dt, q + 0.5 * dt * v2, v3)
        v4 = dq + dt * a3
        a4 = accel(t + dt, q + dt * v3, v4)
        return (q + dt / 6.0 * (dq + 2.0 * v2 + 2.0 * v3 + v4),
                dq + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4))

    def estimate(dt):
        return z_k + dt * u if bounds is None else held(z_k, u, dt, *bounds)

    q, dq, z = x0[:n].copy(), x0[n:2 * n].copy(), x0[2 * n:].copy()
    X = np.empty((t_eval.shape[0], x0.shape[0]))
    tau_out = np.empty((t_eval.shape[0], n))
    j = 0                                                        # the next output
    for k in range(count):
        t = t_k = k * h
        t_end = t_final if k == count - 1 else min((k + 1) * h, t_final)
        q_k, dq_k, z_k = q, dq, z
        if not (np.isfinite(q).all() and np.isfinite(dq).all()):
            raise Stop("non-finite", f"the state became non-finite after t = {t_k:.6g} s", t_k, x0)
        try:
            tau_k, u = pieces.law(t, q + n_q[k], dq + n_dq[k], z, pieces.reference(t))
        except (ArithmeticError, ValueError) as exc:
            if not arithmetic(exc):
                raise
            tau_k = u = np.full(n, np.nan)  # named below
        if not (np.isfinite(tau_k).all() and np.isfinite(u).all()):
            raise Stop("non-finite", pieces.culprit(t, np.concatenate((q, dq, z))), t_k,
                       np.concatenate((q, dq, z)))
        # the outputs in [t_k, t_end): the held torque; the last interval's also takes t_final
        last = k == count - 1
        while j < t_eval.shape[0] and (t_eval[j] < t_end - tol or last):
            t_to = min(max(t_eval[j], t), t_end)
            q, dq, t = _advance(rk4, t, t_to, q, dq, sensor.max_step, tol)
            X[j] = np.concatenate((q, dq, estimate(t - t_k)))
            tau_out[j] = tau_k
            j += 1
        q, dq, t = _advance(rk4, t, t_end, q, dq, sensor.max_step, tol)
        z = estimate(t_end - t_k)
    if not np.isfinite(X[-1]).all():
        raise Stop("non-finite", f"the state became non-finite after t = {t_k:.6g} s", t_k,
                   np.concatenate((q_k, dq_k, z_k)))
    return t_eval, X, tau_out, watch.nfev


def _advance(rk4, t, t_to, q, dq, max_step, tol):
    """RK4 from t to t_to in equal steps of at most max_step (none if t_to is within tol)."""
    if t_to - t > tol:
        steps = math.ceil((t_to - t) / max_step - 1e-9)
        dt = (t_to - t) / steps
        for _ in range(steps):
            q, dq = rk4(t, q, dq, dt)
            t += dt
    return q, dq, t_to
