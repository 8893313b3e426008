"""The projection's switching located as solver events (Problem 4, eq:p4-projection).

Between switches each estimate component is *free* (a^'_i = u_i) or *held* on its bound (a^'_i = 0).
A free one reaching its bound is stopped, a held one released when u_i points back in: checked at step
ends, output times and stages, located by ``brentq`` on the dense output (a sign change that starts
and ends between two checks can go unseen).
"""

import functools
from dataclasses import dataclass

import numpy as np
import scipy.integrate
from scipy.optimize import OptimizeResult, brentq

from ..laws.projection import check_bounds, stopped

__all__ = ["Switch", "solve_projected"]

_EPS = np.finfo(float).eps
_RELEASE_XTOL = 1e-12
_PROBES = 8  # interior probes of the interval in which a switch is sought
_LEVELS = 4  # how often the probes zoom in towards a switch that looks immediate
_RETRIES = 4  # how often a step that stops a component just released is tried again, shorter
_DONE = "The solver successfully reached the end of the integration interval."


@dataclass(frozen=True)
class Switch:
    """At ``t`` component ``i`` was stopped at (kind "hold") or released from ("release") its ``bound``."""

    t: float
    i: int
    kind: str
    bound: str


def solve_projected(fun, t_span, y0, z_start: int, bounds, *, t_eval, method: str = "DOP853",
                    rtol: float = 1e-3, atol: float = 1e-6, max_step: float = np.inf,
                    max_switches: int = 100_000) -> OptimizeResult:
    """Integrate ``y' = fun(t, y)`` (the nominal derivative) with ``y[z_start:z_start + p]`` projected
    onto ``bounds = (lower, upper or None)`` of length p, y0's estimate inside. Returns, as solve_ivp,
    t, y, status (0 on success, -1 when the solver failed or more than ``max_switches`` switches were
    needed), message, nfev, and the list of :class:`Switch` ``switches``.
    """
    cls = getattr(scipy.integrate, method, None) if isinstance(method, str) else None
    if not (isinstance(cls, type) and issubclass(cls, scipy.integrate.OdeSolver)):
        raise ValueError(f"method must name a solve_ivp method (e.g. 'DOP853') to locate the "
                         f"projection's switching, got {method!r}")
    y = np.array(y0, dtype=float)
    t0, t_end = float(t_span[0]), float(t_span[1])
    p = np.atleast_1d(np.asarray(bounds[0], dtype=float)).shape[0]
    lower, upper = check_bounds(bounds[0], bounds[1], p)
    upper = np.full(p, np.inf) if upper is None else upper
    zi = z_start + np.arange(p)
    if zi[-1] >= y.shape[0]:
        raise ValueError(f"the estimate y[{z_start}:{z_start + p}] does not fit in a state of "
                         f"length {y.shape[0]}")
    t_eval = np.asarray(t_eval, dtype=float)
    calls = [0]

    def nominal(t, x):
        calls[0] += 1
        return np.array(fun(t, x), dtype=float)

    held_lo, held_hi = stopped(y[zi], nominal(t0, y)[zi], lower, upper)
    y[zi] = np.where(held_lo, lower, np.where(held_hi, upper, y[zi]))
    out = np.empty((y.shape[0], t_eval.shape[0]))
    k = int(np.searchsorted(t_eval, t0, side="right"))
    out[:, :k] = y[:, None]
    switches: list[Switch] = []
    stuck = retries = 0  # switches in a row at one instant; retries of the step after a release
    h_last = None  # the last accepted step size

    def done(status, message):
        return OptimizeResult(t=t_eval, y=out, status=status, message=message, nfev=calls[0],
                              switches=switches)

    while True:
        held = held_lo | held_hi
        zero = zi[held]
        # the stages of a step are watched for a held component's update turning inward
        # (a held estimate does not limit the steps); their times become checks too
        inward = np.where(held_lo, 1.0, np.where(held_hi, -1.0, 0.0))[held]
        last, hints = {}, []

        def rhs(t, x, zero=zero, last=last, hints=hints, inward=inward):
            d = nominal(t, x)
            last.update(t=t, y=x, u=d[zi])
            if zero.size and (inward * d[zero] > 0).any():
                hints.append(t)
            d[zero] = 0.0
            return d

        # after a switch, go on with the last step size: a fresh guess can be far too long
        # for a stiff loop (an explicit stage then overflows)
        first = None if h_last is None else min(h_last, t_end - t0)
        solver = cls(rhs, t0, y, t_end, rtol=rtol, atol=atol, max_step=max_step,
                     first_step=first if first and first > 0 else None)
        event = None
        while event is None:
            hints.clear()
            message = solver.step()
            if solver.status == "failed":
                return done(-1, f"{method} failed at t = {solver.t:.6g}: {message}")
            t_old, t_new = solver.t_old, solver.t
            h_last = solver.step_size
            if last.get("t") == t_new and last.get("y") is solver.y:
                u_new = last["u"]  # the step's last call (FSAL for Runge-Kutta)
            else:
                u_new = nominal(t_new, solver.y)[zi]
            m = int(np.searchsorted(t_eval, t_new, side="right"))
            outs = t_eval[k:m]
            checks = outs if m > k and outs[-1] == t_new else np.append(outs, t_new)
            inner = [t for t in hints if t_old < t < t_new]
            if inner:
                checks = np.union1d(checks, inner)
            dense = functools.cache(solver.dense_output)  # the step's interpolant, made when needed
            Y = dense()(checks) if m > k or inner else solver.y[:, None]
            # the nominal update at the checks too, if any component is held
            U = [nominal(tc, Y[:, j])[zi] for j, tc in enumerate(checks[:-1])] if zero.size else []
            U = np.column_stack([*U, u_new])
            event = _first_event(dense, nominal, zi, lower, upper, held_lo, held_hi,
                                 t_old, checks, Y[zi], U)
            if event is None:
                out[:, k:m] = Y[:, np.searchsorted(checks, outs)]
                k = m
                if solver.status == "finished":
                    return done(0, _DONE)
        t_s, i, kind, side = event
        # a component stopped at the instant it was released is the dense output's error (a loose
        # rtol lets RK45's or Radau's dip below the bound): the step is tried again, 16 times shorter
        last_sw = switches[-1] if switches else None
        if (kind == "hold" and t_s == t0 and retries < _RETRIES and last_sw is not None
                and (last_sw.t, last_sw.i, last_sw.kind) == (t0, i, "release")):
            retries += 1
            h_last = (t_new - t_old) / 16
            continue
        retries = 0
        m = int(np.searchsorted(t_eval, t_s, side="right"))
        if m > k:
            out[:, k:m] = dense()(t_eval[k:m])
            k = m
        y = np.array(dense()(t_s), dtype=float)
        # the switch's root is located to rounding; the bounds hold exactly
        y[zi] = np.clip(y[zi], lower, upper)
        if kind == "hold":
            held_lo[i], held_hi[i] = side == "lower", side == "upper"
            y[zi[i]] = lower[i] if side == "lower" else upper[i]
        else:
            held_lo[i] = held_hi[i] = False
        switches.append(Switch(float(t_s), int(i), kind, side))
        stuck = stuck + 1 if t_s == t0 else 0
        if stuck > 2 * p:  # each component can be released and stopped again at one instant
            return done(-1, f"the projection switched {stuck} times at t = {t_s:.6g} without advancing")
        if len(switches) > max_switches:
            return done(-1, f"the projection switched more than {max_switches} times "
                            f"(chattering on a bound?), the last at t = {t_s:.6g}")
        t0 = t_s
        if t0 >= t_end:
            out[:, k:] = y[:, None]
            return done(0, _DONE)


def _first_event(dense, nominal, zi, lower, upper, held_lo, held_hi, t_old, checks, A, U):
    """The earliest switch in the step (t_old, checks[-1]] as (t, i, kind, bound), or None: before the
    first check that shows it. ``dense()`` is the step's interpolant; ``A``, ``U`` the estimate and the
    nominal update at ``checks`` (``U`` only at the end when none is held)."""
    found = []
    held = held_lo | held_hi

    def window(mask):  # the first check that shows a switch, and the interval before it
        j = int(np.flatnonzero(mask.any(axis=0))[0])
        return j, (checks[j - 1] if j else t_old), checks[j]

    gap = np.minimum(A - lower[:, None], upper[:, None] - A)
    out = ~held[:, None] & (gap < 0)
    if out.any():  # a free component crossed its bound
        j, left, right = window(out)
        for i in np.flatnonzero(out[:, j]):
            below = A[i, j] < lower[i]
            bound, sign = (lower[i], 1.0) if below else (upper[i], -1.0)

            def g(t, i=i, bound=bound, sign=sign):
                return sign * (dense()(t)[zi[i]] - bound)  # >= 0 while in the set

            found.append((_first_root(g, left, right), int(i), "hold", "lower" if below else "upper"))
    sign = np.where(held_lo, 1.0, -1.0)  # the sign of u_i that points into the set
    inward = held[:, None] & (sign[:, None] * U > 0)
    if inward.any():  # a held component's update turned inward
        j, left, right = window(inward)
        for i in np.flatnonzero(inward[:, j]):

            def g(t, i=i):
                return -sign[i] * nominal(t, dense()(t))[zi[i]]  # >= 0 while u_i points out

            # less precision: an error dt in the release time changes a^ by about u_i' dt^2 / 2
            t_s = _first_root(g, left, right, xtol=_RELEASE_XTOL)
            found.append((t_s, int(i), "release", "lower" if held_lo[i] else "upper"))
    return min(found) if found else None


def _first_root(g, left, right, xtol=4 * _EPS):
    """The first time in [left, right] at which g turns negative (g >= 0 at ``left`` up to rounding,
    < 0 at the check ``right``): the first of _PROBES probes that is negative, zooming in _LEVELS times
    towards a zero ``left``; ``right`` when no probe is (g(right) differs from the check by rounding)."""
    g_left = max(g(left), 0.0)
    hi = right
    for _ in range(_LEVELS):
        t_prev, g_prev = left, g_left
        for t in np.linspace(left, hi, _PROBES + 2)[1:]:
            g_t = g(t)
            if g_t < 0:
                break
            t_prev, g_prev = t, g_t
        else:  # (only the first level can get here: hi is a negative probe after it)
            return float(right)
        if g_prev > 0:
            # maxiter: u_i can vanish like x|x| (the damping term), which Brent approaches slowly
            return float(brentq(g, t_prev, t, xtol=xtol, rtol=4 * _EPS, maxiter=500))
        if t_prev > left:  # an exact zero at a probe, negative just after it
            return float(t_prev)
        hi = t  # zero at left, negative at the first probe: look closer to left
    return float(left)
