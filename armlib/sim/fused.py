"""Fused closed-loop right-hand sides, generated from the pieces' symbolic forms (:mod:`.protocol`).

The law runs once on sympy symbols with the plant's symbolic forward dynamics and the reference, and
``lambdify`` makes one function with shared subexpressions. The values (gains, plant parameters) are
arguments; those exactly zero are substituted (code cached per pattern of zeros). Without a symbolic
plant only the controller is fused, and the plant's ``forward`` gives q''.
"""

from dataclasses import dataclass

import numpy as np
import sympy as sp

from ..models.symbolic import vector_symbols
from ..models.trajectory import t as t_sym
from .protocol import PLANT, REFERENCE, overridden

__all__ = ["compile_closed_loop", "FusedLoop"]

_CACHE: dict = {}


@dataclass(frozen=True)
class FusedLoop:
    """A compiled closed loop: ``rhs(t, x)`` and ``tau(t_grid, X)`` with its values bound; ``plant``,
    if not None, turns the generated torque into q'' (its ``forward``)."""

    f_rhs: object
    f_tau: object
    values: tuple
    n: int
    plant: object = None

    def rhs(self, t, x):
        d = self.f_rhs(t, *x.tolist(), *self.values)
        if self.plant is None:
            return d
        n = self.n
        q, dq = x[:n], x[n:2 * n]
        return np.concatenate((dq, self.plant.forward(q, dq, np.array(d[:n])), d[n:]))

    def tau(self, times, X):
        cols = self.f_tau(times, *X.T, *self.values)
        return np.column_stack([np.broadcast_to(np.asarray(c, float), times.shape) for c in cols])


def not_fusable(plant, controller, reference, whole: bool) -> str | None:
    """Why the loop cannot be fused (a phrase), or None when it can; ``whole``: with the plant."""
    if not (hasattr(controller, "symbolic_law") and hasattr(controller, "symbolic_parts")):
        return "the controller has no symbolic form (symbolic_law)"
    if reference is not None and not hasattr(reference, "q_d"):
        return "the reference has no symbolic form (q_d)"
    parts = list(controller.symbolic_parts())
    if whole:
        parts.append((PLANT[0], plant, *PLANT[1:]))
    if reference is not None:
        parts.append((REFERENCE[0], reference, *REFERENCE[1:]))
    for label, piece, declared, methods in parts:
        name = overridden(piece, declared, methods)
        if name is not None:
            return f"{label}'s {type(piece).__name__} overrides {name} below its symbolic form ({declared})"
    return None


def _build(plant, controller, reference, whole):
    if whole:
        fwd, (qs, dqs, taus), plant_par, _ = plant.symbolic_forward()
        q, dq = sp.Matrix(qs), sp.Matrix(dqs)
    else:
        q, dq, plant_par = vector_symbols("q", controller.n), vector_symbols("dq", controller.n), ()
    ref = None if reference is None else (reference.q_d, reference.dq_d, reference.ddq_d)
    tau, dz, z, inputs = controller.symbolic_law(q, dq, ref)
    rhs = [*dq, *fwd.xreplace(dict(zip(taus, tau))), *dz] if whole else [*tau, *dz]
    return [t_sym, *q, *dq, *z], [*inputs, *plant_par], rhs, list(tau)


def _generate(built, zero_mask):
    """lambdify with the values flagged in ``zero_mask`` replaced by 0."""
    args, value_syms, rhs, tau = built
    zero = {sym: 0 for sym, z in zip(value_syms, zero_mask) if z}
    kept = [sym for sym, z in zip(value_syms, zero_mask) if not z]
    rhs = [sp.sympify(e).xreplace(zero) for e in rhs]
    tau = [sp.sympify(e).xreplace(zero) for e in tau]
    return (sp.lambdify(args + kept, rhs, modules="math", cse=True),
            sp.lambdify(args + kept, tau, modules="numpy", cse=True))


def compile_closed_loop(plant, controller, reference):
    """(a :class:`FusedLoop` for these pieces, None) or (None, why they cannot be fused)."""
    fwd = plant.symbolic_forward() if hasattr(plant, "symbolic_forward") else None
    whole = fwd is not None
    why = not_fusable(plant, controller, reference, whole)
    if why is not None:
        return None, why
    plant_key = getattr(plant, "symbolic_key", type(plant)) if whole else None
    key = (plant_key, plant.n, controller.symbolic_key, None if reference is None else tuple(reference.q_d))
    if key not in _CACHE:
        try:
            _CACHE[key] = _build(plant, controller, reference, whole)
        except (TypeError, AttributeError, ValueError, sp.SympifyError):
            _CACHE[key] = None  # the law does not run on symbols: generic loop
    built = _CACHE[key]
    if built is None:
        return None, "the controller's law does not run on sympy symbols"
    values = [float(v) for v in (*controller.symbolic_values(), *(fwd[3] if whole else ()))]
    mask = tuple(v == 0.0 for v in values)
    if (key, mask) not in _CACHE:
        _CACHE[key, mask] = _generate(built, mask)
    f_rhs, f_tau = _CACHE[key, mask]
    kept = tuple(v for v in values if v != 0.0)
    return FusedLoop(f_rhs, f_tau, kept, plant.n, None if whole else plant), None


def reference_code(reference):
    """(q_d, q'_d, q''_d) at one time from the reference's symbolic form: for the self-check."""
    key = ("reference", tuple(reference.q_d))
    if key not in _CACHE:
        _CACHE[key] = sp.lambdify(t_sym, [*reference.q_d, *reference.dq_d, *reference.ddq_d], modules="math")
    n = reference.n
    return lambda t: np.split(np.array(_CACHE[key](t), dtype=float), [n, 2 * n])
