"""``python -m tools.bench``: armlib's closed loop against the straightforward one.

Case "p2-10s": the Problem 2 loop (reference plant, theta_d1 = 2(1 - e^-t),
theta_d2 = 3(1 - e^-2t), a^(0) = 0, q(0) = q'(0) = 0, Lambda = 5 I, K_D = 10 I,
P = 0.1 I, 10 s, 2000 output points). The reference is written as a first
draft would write it: numpy arrays built on every call, ``np.linalg.inv(H)``,
RK45 at rtol 1e-6, with the sign of q~ correct. Both run in this process,
alternately, several times; medians are reported. ``max_abs_diff_rad`` is
armlib's q(t) against a tight solution (DOP853, rtol 1e-11) of the same loop.

Cases "slider-pN" and "slider-pN-full": each chapter's gain-slider panel
(the cell tagged "slider-panel", whose last expression is the ``GainPanel``
named ``panel``). The chapter is executed with nbclient up to that cell, in a
kernel with no browser attached (and without ``ARMLIB_FRAMES``: the live
panel only); then, in that kernel, the panel's first slider is moved 10 times
the way ArrowRight moves it (one step each), and the time from setting the
value to the new PNG in the panel's image is taken (``GainPanel.time_moves``).
"slider-pN" makes these moves as a reader does: most are blitted, and
``full_draws`` counts those that had to draw the figure's axes again (an axis
changed its limits). "slider-pN-full" makes the same moves with the panel's
kept pictures forgotten before each (``full_draw=True``), so that every move
draws the whole figure, as a move that rescales an axis does. The texts
drawn before at the same place, and the legends, are pasted from the
canvas's stores; so are the tick labels, which here do not move: in a real
rescale, the new tick labels of the rescaled axes are drawn afresh. Its
``fresh_texts_ms`` bounds that: the median of the same moves with every text
laid out and rendered afresh (``fresh_texts=True``), as if every tick label
of every axis had moved. Each case's moves are timed as if first: each
``time_moves`` puts the store of texts back as it found it, so that a title
drawn in one case is new to the next. ``median_ms`` is the median;
``redraw_ms`` (simulation and artist updates) and ``png_ms`` (figure to PNG,
at the panel's pixel density) split it, ``cpu_ms`` is the kernel's CPU time
per move (what the wall time would be on an otherwise idle machine).
Target: ``median_ms`` <= 100 in both cases.

Case "p4-projection-30s": Problem 4's projected transient through ``simulate``,
whose switching is located as events (:mod:`armlib.sim.events`), against the same
fused right-hand side integrated straight through the switching (see
:func:`p4_case`).

Prints one JSON line per case.
"""

from __future__ import annotations

import json
import os
import pathlib
import re
import statistics
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

T_FINAL, N_OUT, REPEATS = 10.0, 2000, 7


# ----------------------------------------------------------------------------
# the straightforward implementation (independent of armlib on purpose)
def _straightforward(m1=1.0, m2=1.0, l1=1.0, lc1=0.5, lc2=0.5, I1=0.1, I2=0.1, grav=9.81):
    Lam = np.diag([5.0, 5.0])
    K = np.diag([10.0, 10.0])
    Gam = np.diag([0.1] * 5)

    def desired(t):
        return (np.array([2 * (1 - np.exp(-t)), 3 * (1 - np.exp(-2 * t))]),
                np.array([2 * np.exp(-t), 6 * np.exp(-2 * t)]),
                np.array([-2 * np.exp(-t), -12 * np.exp(-2 * t)]))

    def inertia(q):
        c2 = np.cos(q[1])
        h11 = m1 * lc1**2 + I1 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I2
        h12 = m2 * l1 * lc2 * c2 + m2 * lc2**2 + I2
        return np.array([[h11, h12], [h12, m2 * lc2**2 + I2]])

    def coriolis(q, dq):
        h = m2 * l1 * lc2 * np.sin(q[1])
        return np.array([[-h * dq[1], -h * (dq[0] + dq[1])], [h * dq[0], 0.0]])

    def gravity(q):
        c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
        return np.array([(m1 * lc1 + m2 * l1) * grav * c1 + m2 * lc2 * grav * c12, m2 * lc2 * grav * c12])

    def regressor(q, dq, v, a):
        c2, s2 = np.cos(q[1]), np.sin(q[1])
        Y = np.zeros((2, 5))
        Y[0, 0] = a[0]
        Y[0, 1] = a[0] + a[1]
        Y[0, 2] = c2 * (2 * a[0] + a[1]) - s2 * (dq[1] * v[0] + (dq[0] + dq[1]) * v[1])
        Y[0, 3] = np.cos(q[0])
        Y[0, 4] = np.cos(q[0] + q[1])
        Y[1, 1] = a[0] + a[1]
        Y[1, 2] = c2 * a[0] + s2 * dq[0] * v[0]
        Y[1, 4] = np.cos(q[0] + q[1])
        return Y

    def f(t, x):
        q, dq, ah = x[0:2], x[2:4], x[4:9]
        qd, dqd, ddqd = desired(t)
        e = q - qd
        de = dq - dqd
        v = dqd - Lam @ e
        acc = ddqd - Lam @ de
        s = dq - v
        Y = regressor(q, dq, v, acc)
        tau = Y @ ah - K @ s
        ddq = np.linalg.inv(inertia(q)) @ (tau - coriolis(q, dq) @ dq - gravity(q))
        return np.concatenate([dq, ddq, -Gam @ Y.T @ s])

    def run():
        t_eval = np.linspace(0.0, T_FINAL, N_OUT)
        sol = solve_ivp(f, (0.0, T_FINAL), np.zeros(9), method="RK45", t_eval=t_eval, rtol=1e-6)
        assert sol.status == 0, sol.message
        return sol.y[:2].T

    return run


def _armlib_case():
    from armlib import AdaptiveTracking, Trajectory, TwoLinkArm, simulate

    arm, ref = TwoLinkArm(), Trajectory.problem2()
    ctrl = AdaptiveTracking(arm, Lambda=5.0, K_D=10.0, P=0.1)

    def run(**kw):
        return simulate(arm, ctrl, T_FINAL, [0.0, 0.0], reference=ref, n_out=N_OUT, **kw)

    return run


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return (time.perf_counter() - t0) * 1e3, out


def p2_case() -> dict:
    ref_run = _straightforward()
    arm_run = _armlib_case()
    compile_ms, _ = _timed(arm_run)  # first call generates the fused code
    tight = arm_run(method="DOP853", rtol=1e-11, atol=1e-12, fused=False).q
    arm_ms, ref_ms = [], []
    for _ in range(REPEATS):
        dt, res = _timed(arm_run)
        arm_ms.append(dt)
        dt, q_ref = _timed(ref_run)
        ref_ms.append(dt)
    a, r = statistics.median(arm_ms), statistics.median(ref_ms)
    return {"case": "p2-10s", "armlib_ms": round(a, 2), "reference_ms": round(r, 2),
            "speedup": round(r / a, 2), "max_abs_diff_rad": float(np.abs(res.q - tight).max()),
            "reference_max_abs_diff_rad": float(np.abs(q_ref - tight).max()),
            "first_call_ms": round(compile_ms, 1), "fused": bool(res.extra["fused"])}


# ----------------------------------------------------------------------------
# Problem 4: the projection's switching located as events, against integrating through it
def p4_case(rtol: float = 1e-8) -> dict:
    """Case "p4-projection-30s": the chapter's transient (J = 1, b = 0.2, mgl = 3,
    q_d = sin t + 0.5 sin 2.3t, a^(0) = (0, 0, 8), bounds (0, 0, 1), 30 s, 3001
    points, DOP853 at rtol 1e-8). ``events_ms`` is ``simulate`` (armlib.sim.events);
    ``inline_ms`` integrates the same fused, projected right-hand side straight
    through the switching with ``solve_ivp``, as simulate did before. Both report
    nfev and how far the returned estimate leaves the set."""
    from armlib import AdaptiveTracking, Pendulum, Trajectory, simulate
    from armlib.sim import fused as fast
    from armlib.laws.projection import _excursion

    pend, ref = Pendulum(J=1.0, b=0.2, mgl=3.0), Trajectory.sinusoids([[1.0, 0.5]], [[1.0, 2.3]])
    lower = np.array([0.0, 0.0, 1.0])
    ctrl = AdaptiveTracking(pend, Lambda=1.0, K_D=2.0, P=np.diag([5.0, 5.0, 20.0]),
                            a_hat0=[0.0, 0.0, 8.0], bounds=(lower, None))
    t_eval = np.linspace(0.0, 30.0, 3001)
    x0 = np.concatenate(([0.0, 0.0], ctrl.z0))
    opts = {"method": "DOP853", "rtol": rtol, "atol": rtol / 100}

    def events_run():
        res = simulate(pend, ctrl, 30.0, [0.0], reference=ref, t_eval=t_eval, **opts)
        return res.a_hat, res.nfev

    def inline_run():
        loop = fast.compile_closed_loop(pend, ctrl, ref)
        sol = solve_ivp(loop.rhs, (0.0, 30.0), x0, t_eval=t_eval, **opts)
        return sol.y[2:].T, sol.nfev

    events_run()  # the fused code is generated once
    ev_ms, in_ms = [], []
    for _ in range(REPEATS):
        dt, (a_ev, n_ev) = _timed(events_run)
        ev_ms.append(dt)
        dt, (a_in, n_in) = _timed(inline_run)
        in_ms.append(dt)
    e, i = statistics.median(ev_ms), statistics.median(in_ms)
    worst = (lambda a: max(_excursion(row, lower, None) for row in a))
    return {"case": "p4-projection-30s", "events_ms": round(e, 2), "inline_ms": round(i, 2),
            "events_over_inline": round(e / i, 2), "events_nfev": int(n_ev), "inline_nfev": int(n_in),
            "events_excursion": worst(a_ev), "inline_excursion": worst(a_in)}


# ----------------------------------------------------------------------------
# slider latency, per chapter
NOTEBOOKS = pathlib.Path(__file__).resolve().parents[1] / "notebooks"
SLIDER_MOVES, SLIDER_TARGET_MS = 10, 100.0

# runs in the chapter's kernel once the panel cell has run; prints one JSON object
_SLIDER_PROBE = """
def _armlib_slider_probe(panel, moves):
    import json
    name = next(iter(panel.sliders))
    keep = ("median_ms", "redraw_ms", "png_ms", "cpu_ms", "max_ms", "full_draws", "moves")
    arrows = panel.arrow_moves(name, moves)
    fresh = panel.time_moves(arrows, full_draw=True, fresh_texts=True)
    for suffix, full in (("", False), ("-full", True)):
        res = panel.time_moves(arrows, full_draw=full)
        more = {"fresh_texts_ms": fresh["median_ms"]} if full else {}
        print(json.dumps({"suffix": suffix, "slider": name, "density": panel.density,
                          **{key: res[key] for key in keep}, **more,
                          "errors": len(res["errors"]) + (len(fresh["errors"]) if full else 0)}))
_armlib_slider_probe(panel, %d)
"""


def slider_case(path: pathlib.Path, moves: int = SLIDER_MOVES) -> list[dict]:
    """The chapter's two cases, "slider-pN" (as a reader moves) and "slider-pN-full" (whole-figure draws)."""
    import nbformat
    from nbclient import NotebookClient

    from armlib.notebook.frames import ENV

    case = {"case": "slider-" + path.name.split("_", 1)[0]}
    nb = nbformat.read(path, as_version=4)
    idx = [i for i, c in enumerate(nb.cells) if "slider-panel" in c.get("metadata", {}).get("tags", [])]
    if not idx:
        return [{**case, "median_ms": None, "error": "no cell tagged slider-panel"}]
    os.environ.pop(ENV, None)   # the live panel only: no precomputed frames in the bench's kernel
    client = NotebookClient(nb, kernel_name="python3", timeout=600,
                            resources={"metadata": {"path": str(path.parent)}})
    root = str(path.resolve().parents[1])  # the kernel imports this armlib, as `make` arranges
    if root not in os.environ.get("PYTHONPATH", "").split(os.pathsep):
        os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)
    t0 = time.perf_counter()
    with client.setup_kernel():
        for i, cell in enumerate(nb.cells[: idx[-1] + 1]):
            if cell.cell_type == "code":
                client.execute_cell(cell, i)
        probe = nbformat.v4.new_code_cell(_SLIDER_PROBE % moves)
        nb.cells.append(probe)
        client.execute_cell(probe, len(nb.cells) - 1)
    run_s = time.perf_counter() - t0
    text = "".join(o.get("text", "") for o in probe.outputs if o.get("name") == "stdout")
    out = []
    for line in text.strip().splitlines()[-2:]:
        res = json.loads(line)
        res = {k: round(v, 1) if isinstance(v, float) else v for k, v in res.items()}
        out.append({"case": case["case"] + res.pop("suffix"), **res,
                    "meets_target": res["median_ms"] <= SLIDER_TARGET_MS, "notebook_run_s": round(run_s, 1)})
    return out


def slider_cases() -> list[dict]:
    out = []
    for path in sorted(NOTEBOOKS.glob("p[0-9]*_*.ipynb")):
        try:
            rows = slider_case(path)
        except Exception as exc:  # a chapter that does not run is reported, not fatal to the bench
            last = re.sub(r"\x1b\[[0-9;]*m", "", str(exc)).strip().splitlines()[-1:] or [""]
            rows = [{"case": "slider-" + path.name.split("_", 1)[0], "median_ms": None,
                     "error": f"{type(exc).__name__}: {last[0][:200]}"}]
        for row in rows:
            print(json.dumps(row), flush=True)
        out += rows
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if "--sliders-only" not in argv:
        print(json.dumps(p2_case()), flush=True)
        print(json.dumps(p4_case()), flush=True)
    if "--no-sliders" not in argv:
        slider_cases()
    return 0


if __name__ == "__main__":
    sys.exit(main())
