"""One closed-loop simulator for every chapter: plant + controller + reference.

``simulate`` integrates x = (q, q', z), where z is the controller's own state
(an estimate a^, or nothing), and returns a :class:`SimResult` with named
fields on an output grid.

Solvers: ``method="odeint"`` (the default for smooth loops) is SciPy's LSODA run entirely in
compiled code (``scipy.integrate.odeint``): per right-hand-side call it costs
about a tenth of ``solve_ivp``'s Python stepping, which matters because every
slider move re-runs a simulation. Any ``scipy.integrate.solve_ivp`` method name
("RK45", "DOP853", "LSODA", "Radau", ...) is accepted too. A controller with
parameter projection (``controller.bounds``) switches its update; the
switching is located as events (:mod:`armlib.sim.events`), between which the
solver, by default the one-step DOP853, sees a smooth right-hand side. When plant,
controller and trajectory all have a symbolic form, the right-hand side is the
fused code of :mod:`armlib.sim.fused`, checked against the generic loop first.

Before any work the arguments are checked (a ValueError names a bad one) and the
controller, disturbance and reference are called once at t = 0, so that a wrong
shape is reported here and not deep inside a solver. A run that stops raises the
:class:`SimulationError` of :mod:`armlib.sim.failures`, which also holds the watch
over the right-hand side (work cap, non-finite values).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from functools import partial

import numpy as np
from scipy.integrate import ODEintWarning, odeint, solve_ivp

from . import events, sampled
from .fused import compile_closed_loop
from .failures import SimulationError, Stop, Watch, report
from .._checks import flag, integer, positive_or_inf, positive_scalar, returned, time_grid, tolerance, vector

__all__ = ["simulate", "SimResult", "SimulationError", "METHODS"]

#: the solvers: LSODA in compiled code, or a scipy.integrate.solve_ivp method
METHODS = ("odeint", "RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA")
#: the most output points (n_out or len(t_eval)): more than any figure shows, less than a GiB of output
MAX_POINTS = 1_000_000
#: the smallest rtol the solvers honour (solve_ivp raises a smaller one to it, with a warning)
RTOL_MIN = 100 * np.finfo(float).eps
#: LSODA's most steps between two output times
MXSTEP = 50000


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
             fused: bool = True, max_nfev: int = 250_000,
             max_seconds: float = 120.0) -> SimResult:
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

    The plant side (:mod:`armlib.sim.sampled`): ``tau_max`` (a number or one per
    joint) saturates the actuators, and the result's ``tau`` is then the
    applied torque; ``sensor`` (an :class:`armlib.sim.sampled.Sensor`) makes the
    loop a sampled one with noisy measurements, its plant integrated by RK4
    between samples (so ``method``, ``rtol``, ``atol`` and ``max_step`` do not
    apply, and ``method`` must be None).

    ``fused=False`` forces the generic loop (plant and controller called
    separately), which is what the fused code is checked against.

    Work cap: the run stops after ``max_nfev`` evaluations of the right-hand
    side or ``max_seconds`` of wall time (a stiff loop under an explicit method
    can otherwise run for hours); the notebooks' longest run needs about 5e4.
    A sampled loop counts its plant's evaluations, four per RK4 step (4e4 for
    10 s at 1 kHz with steps of 1 ms).

    Raises :class:`SimulationError` if the solver stops before ``t_final``: at
    the work cap, when the state blows up or a piece of the loop returns a
    non-finite value (the first one ends the run), or when the solver gives up.
    Solver warnings are turned into that error, never printed.
    """
    n = _check_pieces(plant, controller, reference, disturbance)
    t_final = positive_scalar("t_final", t_final)
    q0 = vector("q0", q0, n)
    dq0 = np.zeros(n) if dq0 is None else vector("dq0", dq0, n)
    z0 = vector("controller.z0", getattr(controller, "z0", np.zeros(0)))
    if sensor is not None and method is not None:
        raise ValueError(f"method={method!r} does not apply to a sampled loop (sensor=...)")
    t_eval, method, rtol, atol, max_step = _solver_arguments(
        t_final, n_out, t_eval, method, rtol, atol, max_step, controller, 2 * n + z0.shape[0])
    limit = None if tau_max is None else sampled.TorqueLimit(tau_max, n)
    max_nfev = integer("max_nfev", max_nfev, 1)
    max_seconds = positive_or_inf("max_seconds", max_seconds)
    fused = flag("fused", fused)
    nz = z0.shape[0]
    desired = _reference_on(reference, t_eval, n)  # (q_d, q'_d, q''_d) on the grid, checked finite
    forward = plant.forward
    ref_at = reference if reference is not None else (lambda _t: None)
    # a projected law runs on its nominal update; armlib.sim.events locates the switching
    bounds = events.switching_bounds(controller)
    law = controller if bounds is None else controller.nominal

    def generic(t, x):
        q, dq, z = x[:n], x[n:2 * n], x[2 * n:]
        tau, dz = law(t, q, dq, z, ref_at(t))
        if limit is not None:
            tau = limit(tau)
        if disturbance is not None:
            tau = tau + disturbance(t, q, dq)
        return np.concatenate((dq, forward(q, dq, tau), dz))

    x0 = np.concatenate((q0, dq0, z0))
    _probe(controller, disturbance, reference, n, q0, dq0, z0)
    if sensor is not None:
        try:
            t_grid, X, tau, nfev = sampled.run_sampled(
                plant, controller, ref_at, x0, t_eval, t_final, sensor, limit, disturbance,
                max_nfev, max_seconds)
        except Stop as stop:
            pieces = (n, plant, controller, ref_at, disturbance)
            raise report(stop, t_final, "sampled", pieces, x0) from stop.__cause__
        return SimResult(t_grid, X[:, :n], X[:, n:2 * n], X[:, 2 * n:], tau, *desired, controller,
                         plant, nfev, {"fused": False, "method": "sampled", "sensor": sensor})
    plain = fused and disturbance is None and limit is None
    loop = compile_closed_loop(plant, controller, reference) if plain else None
    f = generic if loop is None else loop.rhs if bounds is None else loop.nominal
    if loop is not None:
        _check_fused(f, generic, x0, t_final)
    projected = None if bounds is None else (2 * n, bounds)
    solver = (method, x0, t_eval, t_final, rtol, atol, max_step, projected)
    try:
        t_grid, X, nfev, switches = _integrate(Watch(f, max_nfev, max_seconds), *solver)
    except Stop as stop:
        if stop.replay:  # where the state went bad: replay, checking every evaluation
            stop = _replay(stop, f, max_nfev, max_seconds, solver)
        pieces = (n, plant, controller, ref_at, disturbance)
        raise report(stop, t_final, method, pieces, x0) from stop.__cause__
    q, dq, z = X[:, :n], X[:, n:2 * n], X[:, 2 * n:]
    q_d, dq_d, ddq_d = desired  # t_grid is t_eval
    if loop is not None:
        tau = loop.tau(t_grid, X)
    else:
        tau = np.empty((t_grid.shape[0], n))
        for i, ti in enumerate(t_grid):
            ref = None if q_d is None else (q_d[i], dq_d[i], ddq_d[i])
            tau[i] = controller(ti, q[i], dq[i], z[i], ref)[0]
        tau = tau if limit is None else limit(tau)
    return SimResult(t_grid, q, dq, z if nz else np.zeros((t_grid.shape[0], 0)), tau, q_d, dq_d,
                     ddq_d, controller, plant, nfev, {"fused": loop is not None, "method": method,
                                                      "switches": switches})


def _check_pieces(plant, controller, reference, disturbance) -> int:
    """The loop's pieces fit together: the plant's n, the controller's n, a reference
    where the controller needs one (and of the plant's n). Returns n."""
    n = getattr(plant, "n", None)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1 or not hasattr(plant, "forward"):
        raise ValueError(f"plant must provide n (its joints) and forward(q, dq, tau), got {plant!r}")
    if not callable(controller):
        raise ValueError(f"controller must be callable as controller(t, q, dq, z, ref), got {controller!r}")
    n_c = getattr(controller, "n", n)
    if n_c != n:
        raise ValueError(f"controller is built for {n_c} joints (controller.n), the plant has {n}")
    if reference is None:
        if getattr(controller, "needs_reference", False):
            raise ValueError(f"{type(controller).__name__} tracks a reference: pass reference=, e.g. "
                             f"armlib.Trajectory.constant(q0) to hold q0")
    else:
        if not (callable(reference) and hasattr(reference, "evaluate")):
            raise ValueError("reference must be callable as reference(t) -> (q_d, q'_d, q''_d) and provide "
                             f"evaluate(times), like armlib.Trajectory; got {reference!r}")
        if getattr(reference, "n", n) != n:
            raise ValueError(f"reference has {reference.n} joints, the plant {n}")
    if disturbance is not None and not callable(disturbance):
        raise ValueError(f"disturbance must be callable as disturbance(t, q, dq), got {disturbance!r}")
    return int(n)


def _reference_on(reference, times, n):
    """(q_d, q'_d, q''_d) on ``times`` (each len(times) x n), or (None,) * 3; a reference
    that is not finite there is a ValueError saying where."""
    if reference is None:
        return None, None, None
    try:
        with np.errstate(all="ignore"):
            values = tuple(np.asarray(v, dtype=float) for v in reference.evaluate(times))
    except ArithmeticError as exc:  # (a Trajectory raises a ValueError that says where itself)
        raise ValueError(f"reference cannot be evaluated on [0, {times[-1]:g}] s: {exc}") from exc
    for name, v in zip(("q_d", "q'_d", "q''_d"), values):
        if v.shape != (times.shape[0], n):
            raise ValueError(f"reference.evaluate must return {name} of shape {(times.shape[0], n)}, "
                             f"got {v.shape}")
        if not np.isfinite(v).all():
            i = int(np.argmax(~np.isfinite(v).all(axis=1)))
            raise ValueError(f"reference is not finite on [0, {times[-1]:g}] s: "
                             f"{name}({times[i]:g}) = {v[i]}")
    return values


def _probe(controller, disturbance, reference, n, q0, dq0, z0):
    """Call the controller (and the disturbance) once at t = 0 and check what they return:
    (tau, dz) with tau of the plant's size and dz of z0's size, a torque of the plant's size.
    A mismatch is a ValueError here, not an error deep inside the solver (or a silent cut)."""
    ref = None
    if reference is not None:
        try:
            ref = reference(0.0)
        except ArithmeticError as exc:
            raise ValueError(f"reference is not finite at t = 0: {exc}") from exc
        if not (isinstance(ref, (tuple, list)) and len(ref) == 3):
            raise ValueError(f"reference(t) must return (q_d, q'_d, q''_d), got {ref!r}")
        ref = tuple(returned(f"reference(0)'s {name}", v, (n,), "one per joint")
                    for name, v in zip(("q_d", "q'_d", "q''_d"), ref))
    try:
        with np.errstate(all="ignore"):
            out = controller(0.0, q0.copy(), dq0.copy(), z0.copy(), ref)
    except TypeError as exc:
        if ref is None:
            raise ValueError(f"the controller fails with reference=None ({exc}): does it track a "
                             "reference? Pass reference=") from exc
        raise
    if not (isinstance(out, (tuple, list)) and len(out) == 2):
        got = f"an array of shape {np.shape(out)}" if isinstance(out, np.ndarray) else repr(out)
        raise ValueError(f"the controller must return a pair (tau, dz), got {got} (a controller "
                         "without a state returns (tau, z), z being empty)")
    returned("the controller's tau", out[0], (n,), "one torque per joint of the plant")
    returned("the controller's dz", out[1], z0.shape, "like controller.z0")
    if disturbance is not None:
        with np.errstate(all="ignore"):
            w = disturbance(0.0, q0.copy(), dq0.copy())
        returned("the disturbance", w, (n,), "one torque per joint of the plant")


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


def _integrate(watch, method, x0, t_eval, t_final, rtol, atol, max_step, projected):
    """(t, X, nfev, switches) on t_eval from the solver, or :class:`Stop` saying why it
    stopped. ``projected = (z_start, bounds)``: the estimate x[z_start:] is projected onto
    the bounds, its switching located by :func:`armlib.sim.events.solve_projected`
    (``switches`` lists them); None: no projection (``switches`` is None)."""
    switches = None
    with np.errstate(all="raise", under="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", ODEintWarning)  # its message becomes the SimulationError
        if method == "odeint" and projected is None:
            t_grid, X, nfev = _odeint(watch, x0, t_eval, rtol, atol, max_step)
        else:
            ivp = solve_ivp if projected is None else partial(
                events.solve_projected, z_start=projected[0], bounds=projected[1])
            try:
                sol = ivp(watch.rhs, (0.0, t_final), x0, method=method, t_eval=t_eval,
                          rtol=rtol, atol=atol, max_step=max_step)
            except ArithmeticError as exc:  # in the solver's own arithmetic (its error estimate)
                raise watch.stop("non-finite", f"{method}: {type(exc).__name__}: {exc}") from exc
            except ValueError as exc:  # BDF and Radau factor a Jacobian that a NaN has reached
                if str(exc) != "array must not contain infs or NaNs":
                    raise
                raise watch.stop("non-finite", f"{method}: {exc}") from exc
            if sol.status != 0 or sol.t.shape[0] != t_eval.shape[0]:
                raise watch.stop("solver", f"{method}: {sol.message}")
            t_grid, X, nfev = sol.t, sol.y.T, int(sol.nfev)
            switches = getattr(sol, "switches", None)
    if not math.isfinite(X[-1].sum()):  # LSODA steps on through NaN (and a NaN state stays NaN)
        raise watch.stop("non-finite", "the solver returned a non-finite state")
    return t_grid, X, nfev, switches


def _odeint(watch, x0, t_eval, rtol, atol, max_step):
    """LSODA in compiled code; (t, X, nfev) on t_eval, or Stop with LSODA's reason."""
    grid = t_eval if t_eval[0] == 0.0 else np.concatenate(([0.0], t_eval))
    X, info = odeint(watch.rhs, x0, grid, rtol=rtol, atol=atol, tfirst=True, full_output=True,
                     hmax=0.0 if not np.isfinite(max_step) else max_step, mxstep=MXSTEP)
    message = info["message"]
    if message != "Integration successful.":
        if message.startswith("Excess work done"):
            # LSODA leaves the state it reached in the row it failed on: no replay needed
            # (tcur[j] is the time reached towards grid[j + 1]; rows after the failure are garbage)
            j = int(np.argmin(info["tcur"] >= grid[1:]))
            message = f"LSODA: more than {MXSTEP} steps between two output times (a stiff loop?)"
            raise watch.stop("solver", message, t=float(info["tcur"][j]), x=X[j + 1].copy())
        raise watch.stop("solver", f"LSODA: {message}")
    if grid is not t_eval:
        X = X[1:]
    return t_eval, X, int(info["nfe"][-1])


def _replay(stop, f, max_nfev, max_seconds, solver) -> Stop:
    """Run the same (deterministic) integration again with a strict watch: its Stop."""
    try:
        _integrate(Watch(f, max_nfev, max_seconds, strict=True), *solver)
    except Stop as again:
        return again
    return stop  # pragma: no cover - the replay does what the run did


def _check_fused(fused_rhs, generic, x0, t_final):
    """The fused right-hand side must equal the generic loop (at two states)."""
    rng = np.random.default_rng(0)
    for t, x in ((0.0, x0), (0.37 * t_final, x0 + 0.1 * rng.standard_normal(x0.shape))):
        a = np.asarray(fused_rhs(t, x), float)
        b = generic(t, x)
        if not np.allclose(a, b, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(b).max())):
            raise RuntimeError(f"armlib.sim.fused: fused right-hand side disagrees with the generic loop "
                               f"at t = {t}: {a} vs {b}")
