"""The protocol between :func:`armlib.sim.simulate` and a loop's pieces (:class:`GenericLoop`, which
calls them one by one; :func:`overridden`: when a symbolic form may stand for a piece)."""

import contextlib

import numpy as np

from .._checks import real_array
from .failures import arithmetic

__all__ = ["PLANT", "REFERENCE", "overridden", "GenericLoop"]

#: (label, symbolic attribute, the numeric methods it stands for) of a plant and of a reference
PLANT = ("the plant", "symbolic_forward", ("forward",))
REFERENCE = ("the reference", "q_d", ("__call__", "evaluate"))


def overridden(piece, declared: str, methods) -> str | None:
    """The first of ``methods`` that ``piece``'s class overrides below the class declaring its
    symbolic form ``declared`` (and below armlib's own class), or None."""
    mro = type(piece).__mro__
    # the declaring class: where the name is a class attribute, else whose __init__ sets it
    owner = (next((c for c in mro if declared in vars(c)), None)
             or next(c for c in mro if "__init__" in vars(c)))
    home = next((c for c in mro if c.__module__.split(".")[0] == "armlib"), owner)
    for name in methods:
        own = getattr(type(piece), name, None)
        if own is not getattr(owner, name, None) and own is not getattr(home, name, None):
            return name
    return None


def _value(what, v, shape, like, t, finite=False, owner=""):
    """What a piece returned, as a float array of ``shape``, or a ValueError that says who, when and
    what was expected; ``finite``: a non-finite value is one too (``owner`` returned it)."""
    if not (type(v) is np.ndarray and v.dtype == np.float64 and v.shape == shape):
        when = f" (at t = {t:.6g} s)"
        try:
            arr = real_array(what, v)
        except ValueError as exc:
            raise ValueError(f"{exc}{when}") from None
        if arr.shape != shape:
            got = f"a scalar {v!r}" if arr.ndim == 0 else f"shape {arr.shape}"
            raise ValueError(f"{what} must have shape {shape} ({like}), got {got}{when}")
        v = arr
    if finite and not np.isfinite(v).all():
        raise ValueError(f"{what} must be finite; the {owner} returned a non-finite {v} at t = {t:.6g} s")
    return v


class GenericLoop:
    """The pieces called one by one, each value checked (shape, real; finite by the Watch, or here
    with ``finite``). What simulate asks of each piece:

    * plant: ``n`` (joints) and ``forward(q, dq, tau) -> q''``;
    * controller: ``n``, ``z0`` (its state's initial value, empty for none), ``needs_reference``,
      ``bounds`` (None or (lower, upper or None), eq:p4-projection) and
      ``__call__(t, q, dq, z, ref) -> (tau, dz)``, dz the nominal update;
    * reference: ``n``, ``__call__(t) -> (q_d, q'_d, q''_d)`` and ``evaluate(times)``;
    * disturbance: ``disturbance(t, q, dq) -> torque``.

    The optional symbolic form :mod:`armlib.sim.fused` generates one right-hand side from:
    the plant's ``symbolic_forward() -> (q'' expr, (q, dq, tau) symbols, parameter symbols, values)``;
    the controller's ``symbolic_key`` (what the code depends on besides the values), ``symbolic_law(q,
    dq, ref) -> (tau, dz, z, inputs)``, ``symbolic_values()`` (the numbers ``inputs`` stand for) and
    ``symbolic_parts()`` ((label, piece, symbolic method, numeric methods it stands for) of it and its
    pieces); the reference's sympy ``q_d``, ``dq_d``, ``ddq_d`` in ``armlib.models.trajectory.t``.
    """

    def __init__(self, n, nz, plant, controller, ref_at, disturbance, limit):
        self.n, self.nz, self.plant, self.controller = n, nz, plant, controller
        self.ref_at, self.disturbance, self.limit = ref_at, disturbance, limit
        self.quiet = {name: type(piece).__module__.split(".")[0] == "armlib"
                      for name, piece in (("plant", plant), ("controller", controller))}
        self.rhs, self.what = self.evaluate, ""

    def reference(self, t, finite=False):
        ref = self.ref_at(t)
        if ref is None:
            return None
        if not (isinstance(ref, (tuple, list)) and len(ref) == 3):
            raise ValueError(f"reference(t) must return (q_d, q'_d, q''_d), got {ref!r} (at t = {t:.6g} s)")
        return tuple(_value(f"the reference's {name}", v, (self.n,), "one per joint", t, finite, "reference")
                     for name, v in zip(("q_d", "q'_d", "q''_d"), ref))

    def law(self, t, q, dq, z, ref, finite=False):
        """(tau, dz) the controller returns, checked, tau saturated by the limit."""
        out = self._run("controller", self.controller, t, q, dq, z, ref)
        if not (isinstance(out, (tuple, list)) and len(out) == 2):
            got = f"an array of shape {np.shape(out)}" if isinstance(out, np.ndarray) else repr(out)
            raise ValueError(f"the controller must return a pair (tau, dz), got {got} at t = {t:.6g} s "
                             "(a controller without a state returns (tau, z), z being empty)")
        tau = _value("the controller's tau", out[0], (self.n,), "one torque per joint of the plant", t,
                     finite, "controller")
        dz = _value("the controller's dz", out[1], (self.nz,), "like controller.z0", t, finite, "controller")
        return (tau if self.limit is None else self.limit(tau)), dz

    def push(self, t, q, dq, finite=False):
        if self.disturbance is None:
            return 0.0
        return _value("the disturbance", self.disturbance(t, q, dq), (self.n,), "one torque per joint of the "
                      "plant", t, finite, "disturbance")

    def _run(self, who, f, *args):
        """``f(*args)``, quietly for armlib's own pieces (their values are checked); a user's warn."""
        with np.errstate(all="ignore") if self.quiet[who] else contextlib.nullcontext():
            return f(*args)

    def accel(self, t, q, dq, tau, finite=False):
        ddq = self._run("plant", self.plant.forward, q, dq, tau)
        return _value("the plant's q''", ddq, (self.n,), "one per joint", t, finite, "plant")

    def evaluate(self, t, x, finite=False):
        """x' at (t, x); ``finite``: a non-finite value is a ValueError too (``what`` says whose)."""
        n = self.n
        q, dq, z = x[:n], x[n:2 * n], x[2 * n:]
        self.what = "reference"
        ref = self.reference(t, finite)
        self.what = "controller"
        tau, dz = self.law(t, q, dq, z, ref, finite)
        self.what = "disturbance"
        tau = tau + self.push(t, q, dq, finite)
        self.what = "plant"
        return np.concatenate((dq, self.accel(t, q, dq, tau, finite), dz))

    def torque(self, t, x):
        n = self.n
        return self.law(t, x[:n], x[n:2 * n], x[2 * n:], self.reference(t))[0]

    def probe(self, x0):
        """The loop at t = 0, every value checked finite: a bad one is a ValueError before any work."""
        try:
            self.evaluate(0.0, x0.copy(), True)
        except TypeError as exc:
            if self.what == "controller" and self.ref_at(0.0) is None:
                raise ValueError(f"the controller fails with reference=None ({exc}): does it track a "
                                 "reference? Pass reference=") from exc
            raise

    def culprit(self, t, x) -> str:
        """Which piece is not finite (or raises) at (t, x), as a phrase."""
        if not np.all(np.isfinite(x)):
            return f"at t = {t:.6g} s the state itself is not finite"
        try:
            with np.errstate(all="ignore"):  # (run again only to say which piece)
                self.evaluate(t, x, True)
        except Exception as exc:
            if type(exc) is ValueError and not arithmetic(exc):
                return f"at t = {t:.6g} s {exc}"
            return f"at t = {t:.6g} s the {self.what} raised {type(exc).__name__}: {exc}"
        return f"at t = {t:.6g} s the loop is not finite though each piece is (overflow in the fused code?)"
