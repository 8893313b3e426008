"""How a simulation fails: the right-hand side as the solver sees it, and the error that says why.

:class:`Watch` wraps the closed loop's right-hand side for :func:`armlib.sim.simulate`:
it counts evaluations against the work cap and turns an arithmetic error into a
:class:`Stop`; a strict watch (for the replay of a run that went non-finite) also
checks every derivative and keeps the last finite time and state. :func:`report`
turns a Stop into the :class:`SimulationError` the caller sees: the time reached,
the size of the state there, whether it blew up (:data:`BLOW_UP`), and which piece
of the loop went bad (:func:`culprit`).
"""

from __future__ import annotations

import math
import time

import numpy as np

__all__ = ["SimulationError", "BLOW_UP"]

#: a state this far from the reference (rad, rad/s) when the solver stops has blown up
BLOW_UP = (1e2, 1e4)
#: a reference this large (rad, rad/s) where a run stops is named in the error: it may not be finite
LARGE_REFERENCE = (1e1, 1e3)


class SimulationError(RuntimeError):
    """The solver did not reach t_final: says the time reached and why.

    ``t_reached`` is the last time at which the state was finite and the
    right-hand side returned finite values; ``q`` and ``dq`` the state there.
    ``reason`` is one of ``"blow-up"`` (the state left any sensible range,
    :data:`BLOW_UP`), ``"non-finite"`` (a piece of the loop returned NaN or inf,
    or raised an arithmetic error), ``"max_nfev"`` or ``"max_seconds"`` (the
    work cap) and ``"solver"`` (the solver gave up, e.g. a stiff loop).
    """

    def __init__(self, t_reached: float, t_final: float, message: str, reason: str = "solver",
                 q=None, dq=None):
        self.t_reached = t_reached
        self.t_final = t_final
        self.solver_message = message
        self.reason = reason
        self.q, self.dq = q, dq
        super().__init__(
            f"simulation stopped at t = {t_reached:.6g} s of {t_final:.6g} s: {message}"
        )


class Stop(Exception):
    """Ends an integration: why (``reason``, ``detail``), the last time ``t`` at which the
    state ``x`` was finite (None: unknown), and the evaluation that went bad (``t_bad``,
    ``x_bad``). ``replay``: only a replay that checks every evaluation can say more."""

    def __init__(self, reason, detail, t=None, x=None, t_bad=None, x_bad=None, replay=False):
        super().__init__(detail)
        self.reason, self.detail, self.t, self.x = reason, detail, t, x
        self.t_bad, self.x_bad, self.replay = t_bad, x_bad, replay


class Watch:
    """The right-hand side as the solver sees it, with the work cap.

    ``rhs`` counts evaluations (``max_nfev``; the clock, ``max_seconds``, every
    thousand) and turns an arithmetic error into a :class:`Stop`: that is all the
    normal path pays. A NaN or inf it hands on unchecked, and LSODA steps on
    through it (to far beyond t_final), so a run that ends non-finite is replayed
    with ``strict=True``: that watch checks every derivative, keeps the last time
    and state at which both were finite, and stops at the first that is not.
    """

    CHECK_EVERY = 1000

    def __init__(self, f, max_nfev, max_seconds, strict=False):
        self.strict = strict
        self.t_good, self.x_good = 0.0, None
        deadline = time.perf_counter() + max_seconds
        nfev, check_at = 0, min(max_nfev, self.CHECK_EVERY)

        def rhs(t, x):
            nonlocal nfev, check_at
            nfev += 1
            if nfev >= check_at:
                if nfev > max_nfev:
                    raise self.stop("max_nfev", f"work cap: {max_nfev} evaluations of the right-hand "
                                    "side (max_nfev) used up", t, x)
                if time.perf_counter() > deadline:
                    raise self.stop("max_seconds", f"work cap: {max_seconds:g} s of wall time "
                                    f"(max_seconds) used up after {nfev} evaluations", t, x)
                check_at = min(max_nfev + 1, nfev + self.CHECK_EVERY)
            try:
                d = f(t, x)
            except ArithmeticError as exc:
                raise self.stop("non-finite", f"{type(exc).__name__}: {exc}", t, x) from exc
            except ValueError as exc:
                if str(exc) != "math domain error":  # a piece's own check: the caller sees it as it is
                    exc.add_note(f"(raised in simulate's right-hand side at t = {t:.6g} s)")
                    raise
                raise self.stop("non-finite", f"ValueError: {exc}", t, x) from exc
            if strict:
                if not math.isfinite(sum(d)):
                    raise self.stop("non-finite", "", t, x)
                if t > self.t_good or self.x_good is None:
                    self.t_good, self.x_good = t, x.copy()  # odeint lends its own buffer: copy
            return d

        self.rhs = rhs

    def stop(self, reason, detail, t_bad=None, x_bad=None, t=None, x=None) -> Stop:
        """A Stop for the evaluation (t_bad, x_bad) that ended the run (or for the solver's
        own report at (t, x)), with the best record this watch has of the state reached."""
        x_bad = None if x_bad is None else np.array(x_bad, dtype=float)  # odeint's buffer: copy
        if t is None:
            if self.strict:
                t, x = self.t_good, self.x_good
            elif x_bad is not None and np.all(np.isfinite(x_bad)):
                t, x = t_bad, x_bad  # the state is finite where the run stopped
        replay = not self.strict and (x is None or not np.all(np.isfinite(x)))
        return Stop(reason, detail, t, x, t_bad, x_bad, replay)


def report(stop, t_final, method, pieces, x0) -> SimulationError:
    """The SimulationError for a stopped run: the time reached, the size of the state there,
    whether it blew up, and why the run stopped (which piece went non-finite).

    ``pieces = (n, plant, controller, reference or (t -> None), disturbance)``; ``x0`` the
    initial state (the state reached when not even the first evaluation was finite).
    """
    n, _, _, ref_at, _ = pieces
    t_ok, x_ok = (0.0, x0) if stop.x is None else (min(stop.t, t_final), stop.x)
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
    big = not (size_q <= BLOW_UP[0] and size_dq <= BLOW_UP[1])
    size = f"|q| = {np.linalg.norm(q):.3g} rad, |q'| = {np.linalg.norm(dq):.3g} rad/s at t = {t_ok:.6g} s"
    if tracked and not (ref_q <= LARGE_REFERENCE[0] and ref_dq <= LARGE_REFERENCE[1]):
        # a reference singular between two output times (1/(t - 0.5), tan t) passes simulate's check
        size += (f", where the reference is at |q_d| = {ref_q:.3g} rad, |q'_d| = {ref_dq:.3g} rad/s "
                 f"(is it finite on [0, {t_final:g}] s?)")
    detail = stop.detail
    if stop.reason == "non-finite" and stop.t_bad is not None:
        what = culprit(stop.t_bad, stop.x_bad, pieces)
        raised = f" ({stop.detail})" if stop.detail and stop.detail not in what else ""
        detail = f"at t = {stop.t_bad:.6g} s {what}{raised}"
    elif stop.reason in ("max_nfev", "max_seconds") and method == "sampled":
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


def culprit(t, x, pieces) -> str:
    """Which piece of the loop is not finite (or raises) at (t, x), as a phrase: re-run them one by one."""
    n, plant, controller, ref_at, disturbance = pieces
    if not np.all(np.isfinite(x)):
        return "the state itself is not finite"
    q, dq, z = x[:n], x[n:2 * n], x[2 * n:]

    def bad(v):
        return not all(np.all(np.isfinite(u)) for u in (v if isinstance(v, tuple) else (v,)))

    with np.errstate(all="ignore"):
        try:
            what = "reference"
            ref = ref_at(t)
            if ref is not None and bad(ref):
                return f"the reference is not finite: (q_d, q'_d, q''_d) = {ref}"
            what = "controller"
            tau, dz = controller(t, q, dq, z, ref)
            if bad(tau):
                return f"the controller returned tau = {tau}"
            if bad(dz):
                return f"the controller returned the state derivative dz = {dz}"
            if disturbance is not None:
                what = "disturbance"
                w = disturbance(t, q, dq)
                if bad(w):
                    return f"the disturbance returned {w}"
                tau = tau + w
            what = "plant"
            ddq = plant.forward(q, dq, tau)
            if bad(ddq):
                return f"the plant's q'' = {ddq} is not finite (tau = {tau})"
        except Exception as exc:
            return f"the {what} raised {type(exc).__name__}: {exc}"
    return "the loop is not finite though each piece is (overflow in the fused code?)"
