"""``python tools/bench.py`` (``make bench``): armlib's closed loop, and the live gain sliders.

Cases "p2-10s" (armlib against a straightforward implementation of Problem 2's loop),
"p4-projection-30s" (Problem 4's projected transient through ``simulate``) and, per chapter,
"slider-pN-ends" and "slider-pN-middle" (the panel's moves; see :func:`slider_case`). Prints one
JSON line per case; ``--sliders-only`` and ``--no-sliders`` pick, ``--notebooks DIR`` takes the
chapters (and the armlib) of another tree, for a comparison.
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
    """Case "p2-10s": the Problem 2 loop (reference plant, theta_d1 = 2(1 - e^-t),
    theta_d2 = 3(1 - e^-2t), a^(0) = 0, q(0) = q'(0) = 0, Lambda = 5 I, K_D = 10 I,
    P = 0.1 I, 10 s, 2000 output points). The reference is written as a first
    draft would write it: numpy arrays built on every call, ``np.linalg.inv(H)``,
    RK45 at rtol 1e-6, with the sign of q~ correct. Both run in this process,
    alternately, several times; medians are reported. ``max_abs_diff_rad`` is
    armlib's q(t) against a tight solution (DOP853, rtol 1e-11) of the same loop."""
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
# Problem 4: the projection's switching located as events
def p4_case(rtol: float = 1e-8) -> dict:
    """Case "p4-projection-30s": the chapter's transient (J = 1, b = 0.2, mgl = 3,
    q_d = sin t + 0.5 sin 2.3t, a^(0) = (0, 0, 8), bounds (0, 0, 1), 30 s, 3001
    points, DOP853 at rtol 1e-8) through ``simulate``, with its nfev and how far
    the returned estimate leaves the set (0: not at all)."""
    from armlib import AdaptiveTracking, Pendulum, Trajectory, simulate

    pend, ref = Pendulum(J=1.0, b=0.2, mgl=3.0), Trajectory.sinusoids([[1.0, 0.5]], [[1.0, 2.3]])
    lower = np.array([0.0, 0.0, 1.0])
    ctrl = AdaptiveTracking(pend, Lambda=1.0, K_D=2.0, P=np.diag([5.0, 5.0, 20.0]),
                            a_hat0=[0.0, 0.0, 8.0], bounds=(lower, None))
    t_eval = np.linspace(0.0, 30.0, 3001)

    def events_run():
        return simulate(pend, ctrl, 30.0, [0.0], reference=ref, t_eval=t_eval, method="DOP853",
                        rtol=rtol, atol=rtol / 100)

    events_run()  # the fused code is generated once
    ms = []
    for _ in range(REPEATS):
        dt, res = _timed(events_run)
        ms.append(dt)
    return {"case": "p4-projection-30s", "events_ms": round(statistics.median(ms), 2),
            "events_nfev": int(res.nfev), "events_excursion": float(max(0.0, np.max(lower - res.a_hat)))}


# ----------------------------------------------------------------------------
# slider latency, per chapter
NOTEBOOKS = pathlib.Path(__file__).resolve().parents[1] / "notebooks"
SLIDER_TARGET_MS = 100.0

# runs in the chapter's kernel once the panel cell has run: every slider to its ends and in between
# (a quarter and three quarters of its range, snapped to its step, then back to its default), the
# others where they are; prints one JSON line per kind of position
_SLIDER_PROBE = """
def _armlib_slider_probe(panel):
    import json, math, statistics, time
    import ipywidgets
    rows = []
    for name, s in panel.sliders.items():
        log = isinstance(s, ipywidgets.FloatLogSlider)
        at = lambda f: s.min + round(f * (s.max - s.min) / s.step) * s.step
        moves = [("ends", s.min), ("middle", at(0.25)), ("ends", s.max), ("middle", at(0.75))]
        moves = [(kind, 10 ** x if log else x) for kind, x in moves] + [("middle", s.value)]
        for kind, v in moves:
            if v == s.value:
                continue
            t0, c0 = time.perf_counter(), time.process_time()
            s.value = v
            rows.append(dict(kind=kind, ms=(time.perf_counter() - t0) * 1e3,
                             cpu_ms=(time.process_time() - c0) * 1e3, redraw_ms=panel.last_redraw_ms,
                             png_ms=panel.last_png_ms, full=bool(panel.last_full_draw),
                             png_bytes=len(panel.image.value), error=bool(panel.status.value)))
    for kind in ("ends", "middle"):
        sel = [r for r in rows if r["kind"] == kind]
        med = lambda key: round(statistics.median(r[key] for r in sel), 1)
        print(json.dumps({"positions": kind, "moves": len(sel), "median_ms": med("ms"),
                          "cpu_ms": med("cpu_ms"), "redraw_ms": med("redraw_ms"), "png_ms": med("png_ms"),
                          "max_ms": round(max(r["ms"] for r in sel), 1),
                          "blitted": sum(not r["full"] for r in sel),
                          "full_draws": sum(r["full"] for r in sel),
                          "png_bytes": int(statistics.median(r["png_bytes"] for r in sel)),
                          "errors": sum(r["error"] for r in sel)}))
_armlib_slider_probe(panel)
"""


def slider_case(path: pathlib.Path) -> list[dict]:
    """Cases "slider-pN-ends" and "slider-pN-middle": each chapter's gain-slider panel
    (the cell tagged "slider-panel", whose last expression is the ``GainPanel``
    named ``panel``), live only (no ``ARMLIB_FRAMES``), in a kernel that ran the
    chapter up to that cell with nbclient. Every slider in turn goes to its
    minimum, a quarter of its range, its maximum, three quarters, and back to its
    default; each move is timed from setting the value to the new PNG in the
    panel's image. "ends" are the moves to a minimum or maximum, "middle" the
    others. ``median_ms`` is the median wall time, ``cpu_ms`` the kernel's CPU time
    (what the wall time would be on an idle machine), ``redraw_ms`` and ``png_ms``
    split it; ``blitted`` and ``full_draws`` count the moves that drew only what
    changes and those that drew the whole figure; ``png_bytes`` is the median
    picture sent per move. Target: ``median_ms`` <= 100 with every move blitted."""
    import nbformat
    from nbclient import NotebookClient

    case = "slider-" + path.name.split("_", 1)[0]
    nb = nbformat.read(path, as_version=4)
    idx = [i for i, c in enumerate(nb.cells) if "slider-panel" in c.get("metadata", {}).get("tags", [])]
    if not idx:
        return [{"case": case, "median_ms": None, "error": "no cell tagged slider-panel"}]
    os.environ.pop("ARMLIB_FRAMES", None)
    client = NotebookClient(nb, kernel_name="python3", timeout=600,
                            resources={"metadata": {"path": str(path.parent)}})
    root = str(path.resolve().parents[1])  # the kernel imports this armlib, as `make` arranges
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)
    t0 = time.perf_counter()
    with client.setup_kernel():
        for i, cell in enumerate(nb.cells[: idx[-1] + 1]):
            if cell.cell_type == "code":
                client.execute_cell(cell, i)
        probe = nbformat.v4.new_code_cell(_SLIDER_PROBE)
        nb.cells.append(probe)
        client.execute_cell(probe, len(nb.cells) - 1)
    run_s = time.perf_counter() - t0
    text = "".join(o.get("text", "") for o in probe.outputs if o.get("name") == "stdout")
    out = []
    for line in text.strip().splitlines()[-2:]:
        res = json.loads(line)
        out.append({"case": f"{case}-{res.pop('positions')}", **res,
                    "meets_target": res["median_ms"] <= SLIDER_TARGET_MS and res["full_draws"] == 0,
                    "notebook_run_s": round(run_s, 1)})
    return out


def slider_cases(notebooks: pathlib.Path = NOTEBOOKS) -> list[dict]:
    out = []
    for path in sorted(notebooks.glob("p[0-9]*_*.ipynb")):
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
        # --notebooks DIR: another tree's chapters (and its armlib), e.g. to compare with main
        where = argv[argv.index("--notebooks") + 1] if "--notebooks" in argv else NOTEBOOKS
        slider_cases(pathlib.Path(where))
    return 0


if __name__ == "__main__":
    sys.exit(main())
