"""One closed-loop simulator for every chapter: x = (q, q', z), z the controller's state (a^, or none).

The pieces follow :mod:`armlib.sim.protocol`; when each has a symbolic form and none is overridden,
the right-hand side is the fused code of :mod:`armlib.sim.fused`, checked against the generic loop.
"""

import warnings
from dataclasses import dataclass, field
from functools import partial

import numpy as np
from scipy.integrate import ODEintWarning, odeint, solve_ivp

from . import events, sampled
from .failures import SimulationError, Stop, Watch, report
from .fused import compile_closed_loop, reference_code
from .protocol import GenericLoop
from .._checks import flag, integer, positive_or_inf, positive_scalar, time_grid, tolerance, vector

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
    """Trajectories on the output grid (time along axis 0), the pieces, ``loop`` ("fused", "generic",
    "sampled"); ``extra``: "fused", "why_generic", "method", and "switches" or "sensor"."""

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
    loop: str = "generic"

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


def simulate(plant, controller, t_final, q0, dq0=None, *, reference=None, n_out=None, t_eval=None,
             method: str | None = None, rtol: float = 1e-8, atol: float = 1e-10, max_step: float = np.inf,
             disturbance=None, tau_max=None, sensor=None, fused: bool = True, max_nfev: int = 250_000,
             max_seconds: float = 120.0) -> SimResult:
    """Integrate ``H q'' + C q' + D q' + g = tau (+ disturbance)`` in closed loop (eq:model).

    Parameters
    ----------
    plant, controller, reference
        The pieces (:mod:`armlib.sim.protocol`); without a reference the controller gets ``ref=None``.
    t_final : float
        The end of the run [s], positive.
    q0, dq0 : array_like
        The initial state (dq0 default zero); z starts at ``controller.z0``.
    n_out, t_eval
        Output on ``n_out`` (2 to 1e6, default 1001) even points or 1 to 1e6 increasing times in [0, t_final].
    method : str, optional
        One of :data:`METHODS`; default odeint, or DOP853 for a controller with ``bounds``.
    rtol, atol, max_step : float
        rtol in [2.2e-14, 0.1]; atol in (0, 0.1], a scalar or one per state; max_step > 0 or inf.
    disturbance : callable, optional
        ``disturbance(t, q, dq) -> torque``, added at the plant only.
    tau_max : float or array_like, optional
        Actuator saturation (:class:`armlib.sim.sampled.TorqueLimit`): ``tau`` is then the applied torque.
    sensor : Sensor, optional
        A sampled, noisy loop (:mod:`armlib.sim.sampled`); ``method`` must be None.
    fused : bool
        False forces the generic loop, which the fused code is checked against.
    max_nfev, max_seconds
        The work cap: right-hand sides (four per RK4 step if sampled, one per output torque), wall time.

    Returns
    -------
    SimResult

    Raises
    ------
    ValueError
        For a bad argument, or a piece that returns a value of the wrong shape or kind.
    SimulationError
        When the run stops before t_final, or the fused code disagrees with the generic loop.
    """
    n, z0 = _check_pieces(plant, controller, reference, disturbance)
    nz = z0.shape[0]
    t_final = positive_scalar("t_final", t_final)
    q0 = vector("q0", q0, n)
    dq0 = np.zeros(n) if dq0 is None else vector("dq0", dq0, n)
    if sensor is not None and method is not None:
        raise ValueError(f"method must be None for a sampled loop (sensor=...), got {method!r}")
    if sensor is not None and not isinstance(sensor, sampled.Sensor):
        raise ValueError(f"sensor must be an armlib.Sensor, got {sensor!r}")
    t_eval, method, rtol, atol, max_step = _solver_arguments(
        t_final, n_out, t_eval, method, rtol, atol, max_step, controller, 2 * n + nz)
    limit = None if tau_max is None else sampled.TorqueLimit(tau_max, n)
    max_nfev = integer("max_nfev", max_nfev, 1)
    max_seconds = positive_or_inf("max_seconds", max_seconds)
    fused = flag("fused", fused)
    bounds = getattr(controller, "bounds", None) if nz else None
    desired = _reference_on(reference, t_eval, n)  # (q_d, q'_d, q''_d) on the grid, checked finite
    ref_at = reference if reference is not None else (lambda _t: None)
    pieces = GenericLoop(n, nz, plant, controller, ref_at, disturbance, limit)
    x0 = np.concatenate((q0, dq0, z0))
    pieces.probe(x0)
    extra = {"fused": False, "why_generic": None, "method": method if sensor is None else "sampled"}
    if sensor is not None:
        watch = Watch(None, max_nfev, max_seconds)
        try:
            t_grid, X, tau, nfev = sampled.run_sampled(pieces, x0, t_eval, t_final, sensor, bounds, watch)
        except Stop as stop:
            raise report(stop, t_final, "sampled", ref_at, x0, n) from stop.__cause__
        return SimResult(t_grid, X[:, :n], X[:, n:2 * n], X[:, 2 * n:], tau, *desired, controller, plant,
                         nfev, {**extra, "sensor": sensor}, "sampled")
    loop, why = None, "fused=False"
    if fused and (disturbance is not None or limit is not None):
        why = "a disturbance or a torque limit is not part of the fused code"
    elif fused:
        loop, why = compile_closed_loop(plant, controller, reference)
    if loop is not None:
        _check_fused(loop, pieces, reference, x0, t_final)
    watch = Watch(pieces.rhs if loop is None else loop.rhs, max_nfev, max_seconds, pieces.culprit)
    solver = (method, x0, t_eval, t_final, rtol, atol, max_step, None if bounds is None else (2 * n, bounds))
    try:
        t_grid, X, nfev, switches = _integrate(watch, *solver)
        if loop is not None:
            tau = loop.tau(t_grid, X)
        else:
            tau = np.empty((t_grid.shape[0], n))
            for i, ti in enumerate(t_grid):
                if i % Watch.CHECK_EVERY == 0:
                    watch.check_cap()
                watch.nfev += 1
                tau[i] = pieces.torque(ti, X[i])
    except Stop as stop:
        raise report(stop, t_final, method, ref_at, x0, n) from stop.__cause__
    extra.update(fused=loop is not None, why_generic=why, switches=switches)
    return SimResult(t_grid, X[:, :n], X[:, n:2 * n], X[:, 2 * n:], tau, *desired, controller, plant, nfev,
                     extra, "generic" if loop is None else "fused")


def _check_pieces(plant, controller, reference, disturbance):
    """n and the controller's z0, once the pieces are checked to fit together (n, reference, bounds)."""
    n = getattr(plant, "n", None)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1 or not hasattr(plant, "forward"):
        raise ValueError(f"plant must provide n (its joints) and forward(q, dq, tau), got {plant!r}")
    if not callable(controller):
        raise ValueError(f"controller must be callable as controller(t, q, dq, z, ref), got {controller!r}")
    n_c = getattr(controller, "n", n)
    if n_c != n:
        raise ValueError(f"controller is built for {n_c} joints (controller.n), the plant has {n}")
    if reference is None and getattr(controller, "needs_reference", False):
        raise ValueError(f"{type(controller).__name__} tracks a reference: pass reference=, e.g. "
                         f"armlib.Trajectory.constant(q0) to hold q0")
    if reference is not None and not (callable(reference) and hasattr(reference, "evaluate")):
        raise ValueError("reference must be callable as reference(t) -> (q_d, q'_d, q''_d) and provide "
                         f"evaluate(times), like armlib.Trajectory; got {reference!r}")
    if reference is not None and getattr(reference, "n", n) != n:
        raise ValueError(f"reference has {reference.n} joints, the plant {n}")
    if disturbance is not None and not callable(disturbance):
        raise ValueError(f"disturbance must be callable as disturbance(t, q, dq), got {disturbance!r}")
    z0 = vector("controller.z0", getattr(controller, "z0", np.zeros(0)))
    nz = z0.shape[0]
    bounds = getattr(controller, "bounds", None)  # (it bounds the state: none, nothing to project)
    if bounds is not None and nz and not (isinstance(bounds, tuple) and len(bounds) == 2
                                          and np.shape(bounds[0]) == (nz,)):
        raise ValueError(f"controller.bounds must be None or (lower, upper or None) of z0's length {nz}, "
                         f"got {bounds!r}")
    return int(n), z0


def _reference_on(reference, times, n):
    """(q_d, q'_d, q''_d) on ``times``, each (len(times), n), or (None,) * 3; ValueError where not finite."""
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


def _solver_arguments(t_final, n_out, t_eval, method, rtol, atol, max_step, controller, size):
    """The output grid, the method and the tolerances, checked (ValueError naming the argument)."""
    if t_eval is None:
        t_eval = np.linspace(0.0, t_final, 1001 if n_out is None else integer("n_out", n_out, 2, MAX_POINTS))
    elif n_out is not None:
        raise ValueError(f"n_out must be None when t_eval is given (the output times), got n_out={n_out!r}")
    else:
        t_eval = np.array(time_grid("t_eval", t_eval, t_final, MAX_POINTS))
    if method is None:
        method = "DOP853" if getattr(controller, "bounds", None) is not None else "odeint"
    elif not isinstance(method, str) or method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)} (or None), got {method!r}")
    rtol = tolerance("rtol", rtol, lowest=RTOL_MIN)
    atol = tolerance("atol", atol, size=size)
    max_step = positive_or_inf("max_step", max_step)
    return t_eval, method, rtol, atol, max_step


def _integrate(watch, method, x0, t_eval, t_final, rtol, atol, max_step, projected):
    """(t, X, nfev, switches) on t_eval, or a :class:`Stop`; ``projected = (z_start, bounds)`` projects
    x[z_start:] (:func:`armlib.sim.events.solve_projected`)."""
    switches = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ODEintWarning)  # its message becomes the SimulationError
        warnings.filterwarnings("ignore", category=RuntimeWarning, module=r"scipy\.")  # the solvers' own
        if method == "odeint" and projected is None:
            t_grid, X, nfev = _odeint(watch, x0, t_eval, rtol, atol, max_step)
        else:
            ivp = solve_ivp if projected is None else partial(
                events.solve_projected, z_start=projected[0], bounds=projected[1])
            sol = ivp(watch.rhs, (0.0, t_final), x0, method=method, t_eval=t_eval, rtol=rtol, atol=atol,
                      max_step=max_step)
            if sol.status != 0 or sol.t.shape[0] != t_eval.shape[0]:
                raise watch.stop("solver", f"{method}: {sol.message}")
            t_grid, X, nfev = sol.t, sol.y.T, int(sol.nfev)
            switches = getattr(sol, "switches", None)
    if not np.isfinite(X[-1]).all():  # the solver's own step overflowed
        raise watch.stop("non-finite", "the solver returned a non-finite state")
    return t_grid, X, nfev, switches


def _odeint(watch, x0, t_eval, rtol, atol, max_step):
    """LSODA in compiled code; (t, X, nfev) on t_eval, or Stop with LSODA's reason."""
    if t_eval[-1] == 0.0:  # only the initial state is asked for
        return t_eval, x0[None, :].copy(), 0
    grid = t_eval if t_eval[0] == 0.0 else np.concatenate(([0.0], t_eval))
    X, info = odeint(watch.rhs, x0, grid, rtol=rtol, atol=atol, tfirst=True, full_output=True,
                     hmax=0.0 if not np.isfinite(max_step) else max_step, mxstep=MXSTEP)
    message = info["message"]
    if message != "Integration successful.":
        if message.startswith("Excess work done"):
            # LSODA leaves the state it reached (at tcur[j], towards grid[j + 1]) in the row it failed on
            j = int(np.argmin(info["tcur"] >= grid[1:]))
            message = f"LSODA: more than {MXSTEP} steps between two output times (a stiff loop?)"
            raise watch.stop("solver", message, float(info["tcur"][j]), X[j + 1])
        raise watch.stop("solver", f"LSODA: {message}")
    return t_eval, (X if grid is t_eval else X[1:]), int(info["nfe"][-1])


def _check_fused(loop, pieces, reference, x0, t_final):
    """A SimulationError naming the disagreeing piece unless fused and generic loops agree at three states."""
    rng, n = np.random.default_rng(0), pieces.n
    for t in (0.0, 0.37 * t_final, 0.81 * t_final):
        x = x0 if t == 0.0 else x0 + 0.1 * rng.standard_normal(x0.shape)
        with np.errstate(all="ignore"):
            a, b = np.asarray(loop.rhs(t, x), float), pieces.rhs(t, x)
        if not np.isfinite(b).all() or np.allclose(a, b, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(b).max())):
            continue  # (a loop not finite there is the run's to report)
        which = "the plant (symbolic_forward and forward)"
        if reference is not None and not np.allclose(np.concatenate(reference_code(reference)(t)),
                                                     np.concatenate(reference(t)), rtol=1e-9, atol=1e-12):
            which = "the reference (q_d and its call)"
        elif not (np.allclose(loop.tau(np.array([t]), x[None, :])[0], pieces.torque(t, x), rtol=1e-9,
                              atol=1e-9) and np.allclose(a[2 * n:], b[2 * n:], rtol=1e-9, atol=1e-9)):
            which = "the controller (symbolic_law and its call)"
        raise SimulationError(0.0, t_final, f"the fused code disagrees with the generic loop at "
                              f"t = {t:.6g} s in {which}: {a} against {b}; pass fused=False to run the "
                              "generic loop", "self-check", x[:n], x[n:2 * n])
