"""What lies between the control law and the plant: torque limits and a sampled, noisy sensor.

Both are options of :func:`armlib.sim.simulate`, on the plant side of the loop:

* ``simulate(..., tau_max=L)`` saturates the actuators, ``|tau_i| <= L_i``:
  the plant receives ``clip(tau, -L, L)`` of the commanded torque
  (:class:`TorqueLimit`), and the result's ``tau`` is the applied torque.
* ``simulate(..., sensor=Sensor(rate, sigma_q, sigma_dq, seed))`` runs the
  controller as a digital one (:func:`run_sampled`). At each sample time
  ``t_k = k / rate`` it reads ``q(t_k) + n_q,k`` and ``q'(t_k) + n_dq,k``, with
  independent zero-mean Gaussian noise of standard deviations ``sigma_q`` and
  ``sigma_dq`` drawn from ``numpy.random.default_rng(seed)`` (the same seed
  gives the same noise), and evaluates the law there. Its torque and its state
  derivative are held until ``t_{k+1}`` (zero-order hold), so the controller
  state (an estimate a^) is the integral of the held derivative. The plant is
  integrated between samples by the classical fourth-order Runge-Kutta method
  with steps of at most ``Sensor.max_step``. With ``sigma_q = sigma_dq = 0``
  this is the noise-free sampled loop, which tends to the continuous one as
  the rate grows. The plant's evaluations (four per RK4 step) count against
  ``simulate``'s work cap (``max_nfev``, ``max_seconds``).

Bad input (a negative or NaN limit or standard deviation, a non-positive
rate) raises ValueError naming the argument.
"""

from __future__ import annotations

import math

import numpy as np

from .._checks import integer, positive_scalar, positive_vector, real_array
from .failures import Stop, Watch

__all__ = ["TorqueLimit", "Sensor", "run_sampled", "MAX_SAMPLES"]

#: the most samples of one sampled run (its noise is drawn in advance): 1e7, hours at 1 kHz
MAX_SAMPLES = 10_000_000


def _per_joint(name: str, value, n: int, *, allow_zero: bool) -> np.ndarray:
    """A scalar (the same for every joint) or one value per joint, checked."""
    arr = real_array(name, value)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    return positive_vector(name, arr, n, allow_zero=allow_zero)


def _sigma(name: str, value):
    """A standard deviation: a non-negative scalar, or a vector of them (one per joint)."""
    arr = _per_joint(name, value, np.size(value), allow_zero=True)
    return float(arr[0]) if np.ndim(value) == 0 else arr


class TorqueLimit:
    """Actuator saturation ``|tau_i| <= tau_max_i``: the plant gets ``clip(tau, -tau_max, tau_max)``.

    >>> TorqueLimit(30.0, 2)(np.array([45.0, -10.0]))
    array([ 30., -10.])
    """

    def __init__(self, tau_max, n: int):
        self.tau_max = _per_joint("tau_max", tau_max, n, allow_zero=False)

    def __call__(self, tau):
        """The applied torque, for one torque vector or an array of them (time along axis 0)."""
        return np.clip(tau, -self.tau_max, self.tau_max)

    def __repr__(self):
        return f"TorqueLimit(tau_max={self.tau_max.tolist()})"


class Sensor:
    """A sampled measurement of q and q' with Gaussian noise, for ``simulate(..., sensor=...)``.

    ``rate`` samples per second; ``sigma_q`` [rad] and ``sigma_dq`` [rad/s]
    are standard deviations (a scalar for every joint, or one per joint, zero
    for a noise-free channel); ``seed`` (a non-negative integer) fixes the
    noise; ``max_step`` bounds the plant's integration step between samples.
    """

    def __init__(self, rate, sigma_q=0.0, sigma_dq=0.0, seed: int = 0, max_step: float = 1e-3):
        self.rate = positive_scalar("rate", rate)
        # checked now; their length against the arm's joints in noise()
        self.sigma_q = _sigma("sigma_q", sigma_q)
        self.sigma_dq = _sigma("sigma_dq", sigma_dq)
        self.seed = integer("seed", seed, 0)
        self.max_step = positive_scalar("max_step", max_step)

    def noise(self, count: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The noise of ``count`` samples of an n-joint arm: (n_q, n_dq), each (count, n)."""
        sq = _per_joint("sigma_q", self.sigma_q, n, allow_zero=True)
        sdq = _per_joint("sigma_dq", self.sigma_dq, n, allow_zero=True)
        w = np.random.default_rng(self.seed).standard_normal((count, 2 * n))
        return sq * w[:, :n], sdq * w[:, n:]

    def __repr__(self):
        return (f"Sensor(rate={self.rate:g}, sigma_q={self.sigma_q}, sigma_dq={self.sigma_dq}, "
                f"seed={self.seed})")


def run_sampled(plant, controller, ref_at, x0, t_eval, t_final, sensor, limit=None, disturbance=None,
                max_nfev: int = 250_000, max_seconds: float = math.inf):
    """The digital loop of :class:`Sensor` from ``x0 = (q, q', z)``: (t_eval, X, tau, nfev).

    ``ref_at(t)`` gives the reference at a sample time; ``limit`` (a
    :class:`TorqueLimit` or None) saturates each held torque; ``disturbance(t,
    q, q')`` is added at the plant inside the integration. ``X`` holds the true
    state on ``t_eval`` (increasing, within [0, t_final]); ``tau`` is the torque
    applied there (at a sample time, the one computed at it); ``nfev`` counts
    the plant's right-hand-side evaluations (four per RK4 step).

    The plant's right-hand side runs under the work cap of
    :class:`armlib.sim.failures.Watch` (``max_nfev`` evaluations, ``max_seconds`` of
    wall time), as a continuous run of :func:`armlib.sim.simulate` does. The run
    ends with a :class:`armlib.sim.failures.Stop` at the work cap, or when the state
    stops being finite (then with the last sample time and state at which it was
    finite); ``simulate`` turns it into its SimulationError.
    """
    n = plant.n
    h = 1.0 / sensor.rate
    count = max(1, int(np.ceil(t_final * sensor.rate - 1e-9)))   # hold intervals
    if count > MAX_SAMPLES:
        raise ValueError(f"rate = {sensor.rate:g} /s over t_final = {t_final:g} s is {count} samples, "
                         f"more than {MAX_SAMPLES:.0e}")
    n_q, n_dq = sensor.noise(count + 1, n)                       # the last: a reading at t_final
    forward = plant.forward
    nfev = 0
    held = [None]                                                # the torque held over this interval

    def plant_rhs(t, x):  # x = (q, q', z): the whole state, so that a failure report can show it
        q_, dq_ = x[:n], x[n:2 * n]
        tau = held[0] if disturbance is None else held[0] + disturbance(t, q_, dq_)
        return forward(q_, dq_, tau)

    watch = Watch(plant_rhs, max_nfev, max_seconds).rhs

    def accel(t, q, dq):
        nonlocal nfev
        nfev += 1
        return watch(t, np.concatenate((q, dq, z_k)))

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

    def read(k, t, q, dq, z):
        tau, dz = controller(t, q + n_q[k], dq + n_dq[k], z, ref_at(t))
        return (tau if limit is None else limit(tau)), np.asarray(dz, float)

    def state():
        return np.concatenate((q, dq, z))

    q, dq, z = x0[:n].copy(), x0[n:2 * n].copy(), x0[2 * n:].copy()
    X = np.empty((t_eval.shape[0], x0.shape[0]))
    tau_out = np.empty((t_eval.shape[0], n))
    tol = 1e-9 * h
    j = 0                                                        # the next output
    t_ok, x_ok = 0.0, state()                                    # the last sample with a finite state
    with np.errstate(over="ignore", invalid="ignore"):          # checked once per sample
        try:
            for k in range(count + 1):
                t = k * h if k < count else t_final
                x_now = state()
                # a NaN or an infinity anywhere makes the sum non-finite
                if not math.isfinite(float(x_now.sum())):
                    raise Stop("non-finite", f"the state became non-finite after t = {t_ok:.6g} s",
                               t_ok, x_ok)
                t_ok, x_ok = t, x_now
                if k == count:
                    break
                t_end = min((k + 1) * h, t_final)
                held[0], dz = read(k, t, q, dq, z)
                z_k, t_k = z, t
                while True:
                    # integrate to the next output inside the interval, or to its end
                    inside = j < t_eval.shape[0] and t_eval[j] < t_end - tol
                    t_to = t_eval[j] if inside else t_end
                    if t_to - t > tol:
                        steps = int(np.ceil((t_to - t) / sensor.max_step - 1e-9))
                        dt = (t_to - t) / steps
                        for _ in range(steps):
                            q, dq = rk4(t, q, dq, dt)
                            t += dt
                    t = t_to
                    z = z_k + (t - t_k) * dz
                    if not inside:
                        break
                    X[j] = np.concatenate((q, dq, z))
                    tau_out[j] = held[0]
                    j += 1
        except Stop as stop:
            if stop.x is None or not np.all(np.isfinite(stop.x)):   # the state went bad inside a step
                stop.t, stop.x, stop.replay = t_ok, x_ok, False
            raise
        tau_final, _ = read(count, t_final, q, dq, z)
    X[j:] = np.concatenate((q, dq, z))                           # the outputs at t_final
    tau_out[j:] = tau_final
    return t_eval, X, tau_out, nfev
