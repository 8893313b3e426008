"""One closed-loop simulator for every chapter: plant + controller + reference.

``simulate`` integrates x = (q, q', z), where z is the controller's own state
(an estimate a^, or nothing), and returns a :class:`SimResult` with named
fields on an output grid.

Solvers: ``method="odeint"`` (the default for smooth loops) is SciPy's LSODA run entirely in
compiled code (``scipy.integrate.odeint``): per right-hand-side call it costs
about a tenth of ``solve_ivp``'s Python stepping, which matters because every
slider move re-runs a simulation. Any ``scipy.integrate.solve_ivp`` method name
("RK45", "DOP853", "LSODA", "Radau", ...) is accepted too. A controller with
parameter projection (``controller.bounds``) has a discontinuous right-hand
side, on which LSODA's multistep error control gives up ("excess work"); for
those the default is the one-step DOP853. When plant,
controller and trajectory all have a symbolic form, the right-hand side is the
fused code of :mod:`armlib.fast`, checked against the generic loop first.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import odeint, solve_ivp

from . import actuation, fast
from .checks import integer, positive_or_inf, positive_scalar, time_grid, tolerance, vector

__all__ = ["simulate", "SimResult", "SimulationError", "METHODS"]

#: the solvers: LSODA in compiled code, or a scipy.integrate.solve_ivp method
METHODS = ("odeint", "RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA")
#: the most output points (n_out or len(t_eval)): more than any figure shows, less than a GiB of output
MAX_POINTS = 1_000_000
#: the smallest rtol the solvers honour (solve_ivp raises a smaller one to it, with a warning)
RTOL_MIN = 100 * np.finfo(float).eps


class SimulationError(RuntimeError):
    """The solver did not reach t_final: says the time reached and why."""

    def __init__(self, t_reached: float, t_final: float, message: str):
        self.t_reached = t_reached
        self.t_final = t_final
        self.solver_message = message
        super().__init__(
            f"simulation stopped at t = {t_reached:.6g} s of {t_final:.6g} s: {message}"
        )


@dataclass
class SimResult:
    """Trajectories on the output grid; arrays have time along axis 0."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    z: np.ndarray
    tau: np.ndarray
    q_d: np.ndarray | None
    dq_d: np.ndarray | None
    ddq_d: np.ndarray | None
    controller: object = field(repr=False)
    plant: object = field(repr=False)
    nfev: int = 0
    extra: dict = field(default_factory=dict, repr=False)

    @property
    def a_hat(self) -> np.ndarray:
        """Parameter estimates a^(t): the controller state (or its fixed a^)."""
        if self.z.shape[1]:
            return self.z
        fixed = getattr(self.controller, "a_hat0", None)
        return np.tile(fixed, (len(self.t), 1)) if fixed is not None else self.z

    @property
    def q_tilde(self) -> np.ndarray:
        return self.q - self.q_d

    @property
    def dq_tilde(self) -> np.ndarray:
        return self.dq - self.dq_d

    @property
    def s(self) -> np.ndarray:
        return self.controller.sliding(self.q_tilde, self.dq_tilde)


def simulate(plant, controller, t_final, q0, dq0=None, *, reference=None, n_out: int = 1001,
             t_eval=None, method: str | None = None, rtol: float = 1e-8, atol: float = 1e-10,
             max_step: float = np.inf, disturbance=None, tau_max=None, sensor=None,
             fused: bool = True) -> SimResult:
    """Integrate ``H q'' + C q' + D q' + g = tau (+ disturbance)`` in closed loop.

    ``controller(t, q, dq, z, ref) -> (tau, dz)`` with its initial state in
    ``controller.z0``; ``reference(t) -> (q_d, q'_d, q''_d)`` or None (then
    ``ref`` is None); ``disturbance(t, q, dq) -> torque`` is added to tau at the
    plant only. Output on ``t_eval`` or ``n_out`` evenly spaced points.

    Solver arguments, each checked (a ValueError names a bad one): ``method``
    one of :data:`METHODS` (None: odeint, or DOP853 for a controller with
    projection); ``rtol`` in [2.2e-14, 0.1] and ``atol`` in (0, 0.1], a scalar
    or one entry per state (a looser tolerance errs by the size of the state);
    ``max_step`` positive, or inf for no limit; ``n_out`` in 2..1e6, or
    ``t_eval``, 1 to 1e6 increasing times in [0, t_final].

    The plant side (:mod:`armlib.actuation`): ``tau_max`` (a number or one per
    joint) saturates the actuators, and the result's ``tau`` is then the
    applied torque; ``sensor`` (an :class:`armlib.actuation.Sensor`) makes the
    loop a sampled one with noisy measurements, its plant integrated by RK4
    between samples (so ``method``, ``rtol``, ``atol`` and ``max_step`` do not
    apply, and ``method`` must be None).

    ``fused=False`` forces the generic loop (plant and controller called
    separately), which is what the fused code is checked against.

    Raises :class:`SimulationError` if the solver stops before ``t_final``.
    """
    n = plant.n
    t_final = positive_scalar("t_final", t_final)
    q0 = vector("q0", q0, n)
    dq0 = np.zeros(n) if dq0 is None else vector("dq0", dq0, n)
    z0 = vector("controller.z0", getattr(controller, "z0", np.zeros(0)))
    if reference is not None and getattr(reference, "n", n) != n:
        raise ValueError(f"reference has {reference.n} joints, the plant {n}")
    if sensor is not None and method is not None:
        raise ValueError(f"method={method!r} does not apply to a sampled loop (sensor=...)")
    t_eval, method, rtol, atol, max_step = _solver_arguments(
        t_final, n_out, t_eval, method, rtol, atol, max_step, controller, 2 * n + z0.shape[0])
    limit = None if tau_max is None else actuation.TorqueLimit(tau_max, n)
    forward = plant.forward
    ref_at = reference if reference is not None else (lambda _t: None)
    reached = [0.0]  # the latest time the solver asked about, for the error message

    def generic(t, x):
        q, dq, z = x[:n], x[n:2 * n], x[2 * n:]
        tau, dz = controller(t, q, dq, z, ref_at(t))
        if limit is not None:
            tau = limit(tau)
        if disturbance is not None:
            tau = tau + disturbance(t, q, dq)
        return np.concatenate((dq, forward(q, dq, tau), dz))

    x0 = np.concatenate((q0, dq0, z0))
    if sensor is not None:
        t_grid, X, tau, nfev, t_reached = actuation.run_sampled(
            plant, controller, ref_at, x0, t_eval, t_final, sensor, limit, disturbance)
        if t_reached < t_final:
            raise SimulationError(t_reached, t_final, "the state became non-finite")
        return _result(t_grid, X, tau, reference, controller, plant, nfev,
                       {"fused": False, "method": "sampled", "sensor": sensor})
    plain = fused and disturbance is None and limit is None
    loop = fast.compile_closed_loop(plant, controller, reference) if plain else None
    if loop is not None:
        _check_fused(loop, generic, x0, t_final)
    f = loop.rhs if loop is not None else generic

    def rhs(t, x):
        if t > reached[0]:
            reached[0] = t
        return f(t, x)

    with np.errstate(over="raise", invalid="raise"):
        try:
            if method == "odeint":
                t_grid, X, nfev = _odeint(rhs, x0, t_eval, t_final, rtol, atol, max_step, reached)
            else:
                sol = solve_ivp(rhs, (0.0, t_final), x0, method=method, t_eval=t_eval,
                                rtol=rtol, atol=atol, max_step=max_step)
                if sol.status != 0 or sol.t.shape[0] != t_eval.shape[0]:
                    raise SimulationError(reached[0], t_final, sol.message)
                t_grid, X, nfev = sol.t, sol.y.T, int(sol.nfev)
        except (FloatingPointError, OverflowError) as exc:
            raise SimulationError(reached[0], t_final, f"the state overflowed ({exc})") from exc
    if not np.all(np.isfinite(X)):
        raise SimulationError(reached[0], t_final, "the state became non-finite")
    if loop is not None:
        tau = loop.tau(t_grid, X)
    else:
        tau = np.empty((t_grid.shape[0], n))
        for i, ti in enumerate(t_grid):
            tau[i] = controller(ti, X[i, :n], X[i, n:2 * n], X[i, 2 * n:], ref_at(ti))[0]
        tau = tau if limit is None else limit(tau)
    return _result(t_grid, X, tau, reference, controller, plant, nfev,
                   {"fused": loop is not None, "method": method})


def _result(t_grid, X, tau, reference, controller, plant, nfev, extra) -> SimResult:
    """The SimResult of a state history X = (q, q', z) on t_grid."""
    n = plant.n
    if reference is not None:
        q_d, dq_d, ddq_d = reference.evaluate(t_grid)
    else:
        q_d = dq_d = ddq_d = None
    return SimResult(t_grid, X[:, :n], X[:, n:2 * n], X[:, 2 * n:], tau, q_d, dq_d, ddq_d,
                     controller, plant, nfev, extra)


def _solver_arguments(t_final, n_out, t_eval, method, rtol, atol, max_step, controller, size):
    """The output grid, the method and the tolerances, checked (ValueError naming the argument)."""
    if t_eval is None:
        t_eval = np.linspace(0.0, t_final, integer("n_out", n_out, 2, MAX_POINTS))
    else:
        t_eval = time_grid("t_eval", t_eval, t_final, MAX_POINTS)
    if method is None:
        method = "DOP853" if getattr(controller, "bounds", None) is not None else "odeint"
    elif not isinstance(method, str) or method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)} (or None), got {method!r}")
    rtol = tolerance("rtol", rtol, lowest=RTOL_MIN)
    atol = tolerance("atol", atol, size=size)
    max_step = positive_or_inf("max_step", max_step)
    return t_eval, method, rtol, atol, max_step


def _odeint(rhs, x0, t_eval, t_final, rtol, atol, max_step, reached):
    """LSODA in compiled code; (t, X, nfev) on t_eval, or SimulationError."""
    grid = t_eval if t_eval[0] == 0.0 else np.concatenate(([0.0], t_eval))
    X, info = odeint(rhs, x0, grid, rtol=rtol, atol=atol, tfirst=True, full_output=True,
                     hmax=0.0 if not np.isfinite(max_step) else float(max_step), mxstep=50000)
    if info["message"] != "Integration successful.":
        raise SimulationError(reached[0], t_final, f"LSODA: {info['message']}")
    if grid is not t_eval:
        X = X[1:]
    return t_eval, X, int(info["nfe"][-1])


def _check_fused(loop, generic, x0, t_final):
    """The fused right-hand side must equal the generic loop (at two states)."""
    rng = np.random.default_rng(0)
    for t, x in ((0.0, x0), (0.37 * t_final, x0 + 0.1 * rng.standard_normal(x0.shape))):
        a = np.asarray(loop.rhs(t, x), float)
        b = generic(t, x)
        if not np.allclose(a, b, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(b).max())):
            raise RuntimeError(f"armlib.fast: fused right-hand side disagrees with the generic loop "
                               f"at t = {t}: {a} vs {b}")
