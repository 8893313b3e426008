"""How a simulation fails: the right-hand side as the solver sees it, and the error that says why.

:class:`Watch` wraps the right-hand side (work cap, last finite time, errors into a :class:`Stop`);
:func:`report` turns a Stop into the :class:`SimulationError` the caller sees.
"""

import math
import time

import numpy as np

__all__ = ["SimulationError", "BLOW_UP"]

#: a state this far from the reference (rad, rad/s) when the solver stops has blown up
BLOW_UP = (1e2, 1e4)
#: a reference this large (rad, rad/s) where a run stops is named in the error: it may not be finite
LARGE_REFERENCE = (1e1, 1e3)


class SimulationError(RuntimeError):
    """The solver did not reach t_final, or the fused code failed its check: says where and why.

    Attributes: ``t_reached`` (the last time the right-hand side was finite), ``q``, ``dq`` (the state
    there), ``reason``: ``"blow-up"`` (:data:`BLOW_UP`), ``"non-finite"`` (NaN, inf or an arithmetic
    error), ``"max_nfev"``, ``"max_seconds"``, ``"solver"`` or ``"self-check"`` (fused and generic differ).
    """

    def __init__(self, t_reached: float, t_final: float, message: str, reason: str = "solver",
                 q=None, dq=None):
        self.t_reached, self.t_final, self.solver_message = t_reached, t_final, message
        self.reason, self.q, self.dq = reason, q, dq
        super().__init__(f"simulation stopped at t = {t_reached:.6g} s of {t_final:.6g} s: {message}")


def arithmetic(exc) -> bool:
    """Whether ``exc`` is an arithmetic failure of a piece (not its own check of its input)."""
    return isinstance(exc, ArithmeticError) or (type(exc) is ValueError and str(exc) == "math domain error")


class Stop(Exception):
    """Ends an integration: why (``reason``, ``detail``), the last time ``t`` with a finite
    derivative, and the state ``x`` where it stopped (None: unknown)."""

    def __init__(self, reason, detail, t=None, x=None):
        super().__init__(detail)
        self.reason, self.detail, self.t, self.x = reason, detail, t, x


class Watch:
    """The right-hand side ``f`` as the solver sees it, ``rhs(t, x)``: counts evaluations against
    ``max_nfev`` (the clock every thousand), raises a :class:`Stop` on an arithmetic error or a
    non-finite derivative (``bad(t, x)`` says which piece), keeps ``t_good``, the last finite time.
    """

    CHECK_EVERY = 1000

    def __init__(self, f, max_nfev, max_seconds, bad=None):
        self.t_good, self.deadline = 0.0, time.perf_counter() + max_seconds
        self.max_nfev, self.max_seconds = max_nfev, max_seconds
        self.nfev, check_at = 0, min(max_nfev, self.CHECK_EVERY)

        def rhs(t, x):
            nonlocal check_at
            self.nfev += 1
            if self.nfev >= check_at:
                self.check_cap(t, x)
                check_at = min(max_nfev + 1, self.nfev + self.CHECK_EVERY)
            try:
                d = f(t, x)
            except (ArithmeticError, ValueError) as exc:
                if not arithmetic(exc):  # a piece's own check: the caller sees it as it is
                    exc.add_note(f"(raised in simulate's right-hand side at t = {t:.6g} s)")
                    raise
                raise self.stop("non-finite", f"raised {type(exc).__name__}: {exc}", t, x, True) from exc
            if not (math.isfinite(sum(d)) if type(d) is list else np.isfinite(d).all()):
                what = None if bad is None else bad(t, np.array(x, dtype=float))
                raise self.stop("non-finite", what or f"the right-hand side is not finite: {list(d)}", t, x)
            if t > self.t_good:
                self.t_good = t
            return d

        self.rhs = rhs

    def check_cap(self, t=None, x=None):
        """Stop at the work cap: more than max_nfev evaluations, or past the deadline."""
        if self.nfev > self.max_nfev:
            raise self.stop("max_nfev", f"work cap: {self.max_nfev} evaluations of the right-hand side "
                            "(max_nfev) used up", t, x)
        if time.perf_counter() > self.deadline:
            raise self.stop("max_seconds", f"work cap: {self.max_seconds:g} s of wall time (max_seconds) "
                            f"used up after {self.nfev} evaluations", t, x)

    def stop(self, reason, detail, t=None, x=None, at_t=False) -> Stop:
        """A Stop at the state x (copied: odeint lends its own buffer) at time t (``at_t``: an
        evaluation that raised, or the work cap), else at the last time the derivative was finite."""
        x = None if x is None else np.array(x, dtype=float)
        at = t if (at_t or reason != "non-finite") and t is not None else self.t_good
        return Stop(reason, detail, at, x)


def report(stop, t_final, method, ref_at, x0, n) -> SimulationError:
    """The SimulationError for a stopped run (time, state size, blow-up, why); ``ref_at(t)`` the reference."""
    t_ok = 0.0 if stop.t is None else min(stop.t, t_final)
    x_ok = x0 if stop.x is None or not np.all(np.isfinite(stop.x)) else stop.x
    q, dq = x_ok[:n], x_ok[n:2 * n]
    try:
        with np.errstate(all="ignore"):
            q_d, dq_d, _ = ref_at(t_ok)
        tracked = True
    except Exception:  # no reference (or one that is the problem): measure from the start, at rest
        q_d, dq_d, tracked = x0[:n], np.zeros(n), False
    with np.errstate(all="ignore"):
        size_q, size_dq = np.linalg.norm(q - q_d), np.linalg.norm(dq - dq_d)
        ref_q, ref_dq = np.linalg.norm(q_d), np.linalg.norm(dq_d)
        size = f"|q| = {np.linalg.norm(q):.3g} rad, |q'| = {np.linalg.norm(dq):.3g} rad/s at t = {t_ok:.6g} s"
    big = not (size_q <= BLOW_UP[0] and size_dq <= BLOW_UP[1])
    if tracked and not (ref_q <= LARGE_REFERENCE[0] and ref_dq <= LARGE_REFERENCE[1]):
        # a reference singular between two output times (1/(t - 0.5), tan t) passes simulate's check
        size += (f", where the reference is at |q_d| = {ref_q:.3g} rad, |q'_d| = {ref_dq:.3g} rad/s "
                 f"(is it finite on [0, {t_final:g}] s?)")
    detail = stop.detail
    if stop.reason in ("max_nfev", "max_seconds") and method == "sampled":
        detail += (" (a sampled loop: four evaluations per RK4 step of at most Sensor.max_step); "
                   f"try a lower rate, a larger max_step, a shorter run, or a larger {stop.reason}")
    elif stop.reason in ("max_nfev", "max_seconds") and big:  # the solver chased the blow-up
        detail += f" (method {method!r})"
    elif stop.reason in ("max_nfev", "max_seconds"):
        other = " or ".join(f"method={m!r}" for m in ("odeint", "Radau") if m != method)
        detail += (f" (method {method!r}): the loop is stiff for this method or the run is long; "
                   f"try {other}, smaller gains, or a larger {stop.reason}")
    if big:
        return SimulationError(t_ok, t_final, f"the state blew up: {size}; {detail}", "blow-up", q, dq)
    return SimulationError(t_ok, t_final, f"{detail}; {size}", stop.reason, q, dq)
