#!/usr/bin/env python3
"""Work-precision for bench/compare, time against achieved error over rtol = 1e-4 .. 1e-12
(atol = rtol / 100), on two systems:

  * `school`: the school of two (scenarios/paper/school_of_two.toml, 8 cycles, free platform;
    the reduced equations of bench/sympy_sim.py);
  * `circle`: one passive spring-jointed robot on a driven platform under the paper's heading
    law (scenarios/paper/circle.toml, 40 s; bench/sympy_driven.py, the law in every tool);

for

  * shoal (`shoal run --no-figures`, each of its integrators, DOP853, Dopri5 and Adams, chosen
    by the scenario's `method`; wall time from summary.json, best of WP_SHOAL_REPS = 15);
  * SymPy + SciPy `solve_ivp`, DOP853 and LSODA, on the reduced equations of
    bench/sympy_sim.py (derived once here; integration time only, best of WP_SCIPY_REPS = 3);
  * heyoka (PyPI `heyoka`, heyoka.py), the LLVM-compiled adaptive Taylor integrator, on the
    same reduced equations as heyoka expressions (from the same SymPy rows, lambdified onto
    heyoka's functions), at tol = rtol (heyoka's one tolerance); the compilation (its
    `taylor_adaptive` constructor) is excluded and printed apart; integration time only, best
    of WP_HEYOKA_REPS = 5 (the "rhs evaluations" column holds its Taylor steps);
  * CasADi (PyPI `casadi`), the same reduced equations built as SX expressions, integrated by
    CVODES with Adams (variable order, functional iteration): as its SX virtual machine, and
    with `jit` (gcc -O3). The JIT compile time is excluded; integration time only, best of
    WP_CASADI_REPS = 5.

Every time is the fastest of its repetitions: on a shared machine the others carry other
work's load, and each tool gets the same treatment (the environment variables set the counts).

The error is the final platform position against a reference: shoal at rtol 1e-13, which the
script checks against SciPy DOP853 at rtol 1e-13 (printed). Prints a Markdown table and draws
the diagram (log error against log time) to the SVG/PNG path given.

Usage: work_precision.py SHOAL_BINARY OUT_DIR [school|circle ...]  (default: both)
Writes OUT_DIR/work_precision.{json,svg} (school) and OUT_DIR/work_precision_circle.{json,svg}.
"""
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, os.path.dirname(__file__))
from shoal_scenario import at_tolerance  # noqa: E402

SHOAL = sys.argv[1]
REPS = {tool: int(os.environ.get(f"WP_{tool}_REPS", d))
        for tool, d in (("SHOAL", 15), ("SCIPY", 3), ("CASADI", 5), ("HEYOKA", 5))}
OUT = sys.argv[2]
WHICH = sys.argv[3:] or ["school", "circle"]
# WP_RTOLS="1e-4,1e-6": other tolerances (bench/compare quick runs two)
RTOLS = ([float(r) for r in os.environ["WP_RTOLS"].split(",")] if os.environ.get("WP_RTOLS")
         else [10.0 ** -k for k in range(4, 13)])
SYSTEMS = {
    "school": ("scenarios/paper/school_of_two.toml", "sympy_sim", "work_precision", "school of two, 8 cycles"),
    "circle": ("scenarios/paper/circle.toml", "sympy_driven", "work_precision_circle",
               "passive robot, driven platform, heading law, 40 s"),
}
BASE = None
S = None


def shoal_run(rtol, method="dop853"):
    """One shoal run; like the other tools it integrates from 0 to the end and returns the final
    state: `output_interval` is set to the duration, so no samples, diagnostics or figures are
    computed along the way (the scenario's rows every 0.05 s would add sampling and
    diagnostics that the other tools do not do)."""
    best, summary = None, None
    with tempfile.TemporaryDirectory() as d:
        f = os.path.join(d, "s.toml")
        open(f, "w").write(at_tolerance(BASE, rtol, method))
        for _ in range(REPS["SHOAL"]):
            subprocess.run([SHOAL, "run", f, "--out", os.path.join(d, "o"), "--no-figures"],
                           check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            summary = json.load(open(os.path.join(d, "o", "summary.json")))
            w = summary["stats"]["wall_seconds"]
            best = w if best is None else min(best, w)
    fin = summary["final"]
    return best, summary["stats"]["rhs_evaluations"], (fin["platform_x"], fin["platform_y"])


def scipy_run(rtol, method, reps=None):
    best, res, nfev = None, None, 0
    for _ in range(REPS["SCIPY"] if reps is None else reps):
        S.nfev[0] = 0
        t0 = time.perf_counter()
        res = solve_ivp(S.rhs, (0.0, S.DURATION), np.array(S.s0), method=method, rtol=rtol, atol=rtol / 100)
        dt = time.perf_counter() - t0
        if not res.success:
            return None
        best = dt if best is None else min(best, dt)
        nfev = int(res.nfev)
    return best, nfev, (float(res.y[0, -1]), float(res.y[1, -1]))


def school_robots(lib, s, t):
    """Each robot's reduced rows and heading rate in a symbolic library `lib` (casadi or heyoka:
    its sin and cos), from the SymPy rows of bench/sympy_sim.py lambdified onto it, at state `s`
    and time `t`: [(theta, v, rv, rx, ry, thetadot)]; row `rv` is the robot's reduced equation
    `rv[0] vd + rv[1] Xdd + rv[2] Ydd + rv[3] = 0`, `rx` and `ry` its momentum rates' rows."""
    import sympy as sp

    fmap = [{"sin": lib.sin, "cos": lib.cos, "sqrt": lib.sqrt}, "math"]
    f_rows = sp.lambdify(S.args, S.rows, modules=fmap)
    f_thd = sp.lambdify(S.args, S.qdot_u[S.thd].subs(S.P), modules=fmap)
    out = []
    for i, r in enumerate(S.ROBOTS):
        th_, v_ = s[6 + 4 * i], s[7 + 4 * i]
        ph = S.FREQ * t + r["phase"]
        a_, ad_, add_ = S.AMP * lib.cos(ph), -S.AMP * S.FREQ * lib.sin(ph), -S.AMP * S.FREQ**2 * lib.cos(ph)
        rv, rx, ry = f_rows(th_, a_, ad_, add_, v_, s[2], s[3])
        out.append((th_, v_, rv, rx, ry, f_thd(th_, a_, ad_, add_, v_, s[2], s[3])))
    return out


def casadi_school():
    import casadi as ca

    n = len(S.ROBOTS)
    s = ca.SX.sym("s", 4 + 4 * n)
    t = ca.SX.sym("t")
    A = ca.SX.zeros(n + 2, n + 2)
    b = ca.SX.zeros(n + 2)
    A[n, n] = S.M
    A[n + 1, n + 1] = S.M
    robots = school_robots(ca, s, t)
    for i, (_, _, rv, rx, ry, _) in enumerate(robots):
        A[i, i], A[i, n], A[i, n + 1], b[i] = rv[0], rv[1], rv[2], -rv[3]
        A[n, i] += rx[0]
        A[n, n] += rx[1]
        A[n, n + 1] += rx[2]
        b[n] -= rx[3]
        A[n + 1, i] += ry[0]
        A[n + 1, n] += ry[1]
        A[n + 1, n + 1] += ry[2]
        b[n + 1] -= ry[3]
    sol = ca.solve(A, b)
    out = [s[2], s[3], sol[n], sol[n + 1]]
    for i, (th_, v_, _, _, _, thd_) in enumerate(robots):
        out += [v_ * ca.cos(th_), v_ * ca.sin(th_), thd_, sol[i]]
    return ca, {"x": s, "t": t, "ode": ca.vertcat(*out)}


def heyoka_school():
    """The school's equations as heyoka expressions: each robot's reduced equation solved for
    its vdot, substituted into the platform's two momentum rows, and that 2x2 system solved by
    Cramer's rule (the linear solve of `S.rhs` and `casadi_school`, written out)."""
    import heyoka as hy

    n = len(S.ROBOTS)
    s = hy.make_vars(*[f"s{i}" for i in range(4 + 4 * n)])
    robots = school_robots(hy, s, hy.time)
    mxx, mxy, myx, myy, bx, by = S.M, 0.0, 0.0, S.M, 0.0, 0.0
    for _, _, rv, rx, ry, _ in robots:
        mxx, mxy, bx = mxx + rx[1] - rx[0] * rv[1] / rv[0], mxy + rx[2] - rx[0] * rv[2] / rv[0], bx - rx[3] + rx[0] * rv[3] / rv[0]
        myx, myy, by = myx + ry[1] - ry[0] * rv[1] / rv[0], myy + ry[2] - ry[0] * rv[2] / rv[0], by - ry[3] + ry[0] * rv[3] / rv[0]
    det = mxx * myy - mxy * myx
    xdd, ydd = (bx * myy - mxy * by) / det, (mxx * by - myx * bx) / det
    ode = [s[2], s[3], xdd, ydd]
    for th_, v_, rv, _, _, thd_ in robots:
        ode += [v_ * hy.cos(th_), v_ * hy.sin(th_), thd_, (-rv[3] - rv[1] * xdd - rv[2] * ydd) / rv[0]]
    return hy, list(zip(s, ode))


def heyoka_run(hy, sys_, rtol):
    """heyoka's adaptive Taylor integrator at tolerance `rtol` (heyoka has one tolerance, relative
    and absolute at once). Its LLVM compilation (the `taylor_adaptive` constructor) is timed
    apart and excluded; integration time only, best of WP_HEYOKA_REPS, each from the start."""
    t0 = time.perf_counter()
    ta = hy.taylor_adaptive(sys_, list(S.s0), tol=rtol)
    jit = time.perf_counter() - t0
    best, xf, steps = None, None, None
    for _ in range(REPS["HEYOKA"]):
        ta.time = 0.0
        ta.state[:] = S.s0
        t0 = time.perf_counter()
        res = ta.propagate_until(S.DURATION)
        dt = time.perf_counter() - t0
        if str(res[0]) != "taylor_outcome.time_limit":
            raise RuntimeError(f"propagate_until ended with {res[0]}")
        best = dt if best is None else min(best, dt)
        xf, steps = ta.state.copy(), res[3]
    return best, steps, (float(xf[0]), float(xf[1])), jit


def casadi_run(ca, dae, rtol, jit):
    opts = {
        "abstol": rtol / 100,
        "reltol": rtol,
        "linear_multistep_method": "adams",
        "nonlinear_solver_iteration": "functional",
        "max_num_steps": 10**7,
    }
    if jit:
        opts.update({"jit": True, "compiler": "shell", "jit_options": {"compiler": "gcc", "flags": ["-O3"]}})
    F = ca.integrator("F", "cvodes", dae, 0.0, S.DURATION, opts)
    best, xf = None, None
    for _ in range(REPS["CASADI"]):
        t0 = time.perf_counter()
        xf = F(x0=S.s0)["xf"]
        dt = time.perf_counter() - t0
        best = dt if best is None else min(best, dt)
    st = F.stats()
    nfev = st.get("nfevals", st.get("n_fevals", None))
    xf = np.array(xf).ravel()
    return best, nfev, (float(xf[0]), float(xf[1]))


def main():
    global BASE, S
    import importlib
    for which in WHICH:
        scenario, module, stem, label = SYSTEMS[which]
        BASE = open(scenario).read()
        S = importlib.import_module(module)  # derives the reduced equations once, at import
        print(f"== {which}: {label} ({scenario}); best of {REPS['SHOAL']} (shoal), {REPS['SCIPY']} (SciPy), "
              f"{REPS['CASADI']} (CasADi) runs each")
        one_system(stem, label, casadi_school if which == "school" else S.casadi_system,
                   heyoka_school if which == "school" else S.heyoka_system)


def one_system(stem, label, casadi_system, heyoka_system):
    ref_t, _, ref = shoal_run(1e-13, "dop853")
    chk = scipy_run(1e-13, "DOP853", reps=1)
    print(f"reference: shoal at rtol 1e-13, platform ({ref[0]:.12f}, {ref[1]:.12f}); SciPy DOP853 at 1e-13 differs by "
          f"{math.hypot(chk[2][0] - ref[0], chk[2][1] - ref[1]):.1e} m")
    try:
        ca, dae = casadi_system()
    except Exception as e:  # casadi missing or failing: say so, keep the rest
        print(f"CasADi unavailable: {e}")
        ca = None
    try:
        hy, hsys = heyoka_system()
    except Exception as e:  # heyoka missing or failing: say so, keep the rest
        print(f"heyoka unavailable: {e}")
        hy = None
    rows = {}
    jit_seconds = {}
    for rtol in RTOLS:
        rows.setdefault("shoal DOP853", []).append((rtol,) + shoal_run(rtol, "dop853"))
        rows.setdefault("shoal Dopri5", []).append((rtol,) + shoal_run(rtol, "dopri5"))
        rows.setdefault("shoal Adams", []).append((rtol,) + shoal_run(rtol, "adams"))
        for m in ("DOP853", "LSODA"):
            r = scipy_run(rtol, m)
            if r:
                rows.setdefault(f"SciPy {m}", []).append((rtol,) + r)
        if ca is not None:
            for jit in (False, True):
                try:
                    r = casadi_run(ca, dae, rtol, jit)
                    rows.setdefault("CasADi CVODES Adams" + (" JIT" if jit else " SX"), []).append((rtol,) + r)
                except Exception as e:
                    print(f"CasADi (jit={jit}) at rtol {rtol:.0e} failed: {e}")
        if hy is not None:
            try:
                *r, jit = heyoka_run(hy, hsys, rtol)
                rows.setdefault("heyoka Taylor", []).append((rtol,) + tuple(r))
                jit_seconds[rtol] = jit
            except Exception as e:
                print(f"heyoka at rtol {rtol:.0e} failed: {e}")
        print(f"rtol {rtol:.0e} done", file=sys.stderr, flush=True)
    print("| tool | rtol | time [ms] | rhs evaluations | error [m] |")
    print("|---|---|---|---|---|")
    pts = {}
    for tool, rs in rows.items():
        for rtol, dt, nfev, p in rs:
            err = math.hypot(p[0] - ref[0], p[1] - ref[1])
            pts.setdefault(tool, []).append((dt, max(err, 1e-16)))
            print(f"| {tool} | {rtol:.0e} | {dt * 1e3:.2f} | {nfev if nfev is not None else ''} | {err:.1e} |")
    if jit_seconds:
        print("\nheyoka's LLVM compilation (excluded from its times above), per tolerance: "
              + ", ".join(f"{r:.0e}: {s:.2f} s" for r, s in jit_seconds.items()))
    ratios(pts)
    os.makedirs(OUT, exist_ok=True)
    json.dump({t: v for t, v in pts.items()}, open(os.path.join(OUT, stem + ".json"), "w"), indent=1)
    draw(pts, os.path.join(OUT, stem + ".svg"), label)


def time_at(curve, err):
    """A tool's time at an achieved error, interpolated log-log between its two nearest points
    (None outside the errors it reached)."""
    c = sorted((math.log10(e), math.log10(t)) for t, e in curve)
    le = math.log10(err)
    for (e0, t0), (e1, t1) in zip(c, c[1:]):
        if e0 <= le <= e1:
            return 10 ** (t0 + (t1 - t0) * (le - e0) / (e1 - e0)) if e1 > e0 else 10 ** min(t0, t1)
    return None


def ratios(pts):
    """At each decade of achieved error, the other tools' time over shoal's (its faster method)."""
    others = [tool for tool in pts if not tool.startswith("shoal")]
    print()
    print("| error | shoal (faster method) | " + " | ".join(others) + " |")
    print("|---|---|" + "---|" * len(others))
    for k in range(3, 13):
        err = 10.0 ** -k
        ts = [time_at(v, err) for tool, v in pts.items() if tool.startswith("shoal")]
        ts = [t for t in ts if t is not None]
        if not ts:
            continue
        t = min(ts)
        cells = []
        for tool in others:
            o = time_at(pts[tool], err)
            cells.append("" if o is None else f"{o * 1e3:.3g} ms = {o / t:.3g}x")
        print(f"| 1e-{k} | {t * 1e3:.3g} ms | " + " | ".join(cells) + " |")


def draw(pts, path, label):
    """A small SVG by hand (no matplotlib needed): log10 error against log10 time."""
    W, H, L, B = 720, 480, 70, 50
    xs = [math.log10(t) for v in pts.values() for t, _ in v]
    ys = [math.log10(e) for v in pts.values() for _, e in v]
    x0, x1 = math.floor(min(xs)), math.ceil(max(xs))
    y0, y1 = math.floor(min(ys)), math.ceil(max(ys))
    sx = lambda x: L + (x - x0) / (x1 - x0) * (W - L - 20)
    sy = lambda y: H - B - (y - y0) / (y1 - y0) * (H - B - 20)
    colours = ["#1f77b4", "#d62728", "#17becf", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2"]
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
           f'<rect width="{W}" height="{H}" fill="white"/>']
    for x in range(x0, x1 + 1):
        out.append(f'<line x1="{sx(x)}" y1="{sy(y0)}" x2="{sx(x)}" y2="{sy(y1)}" stroke="#ddd"/>'
                   f'<text x="{sx(x)}" y="{H - B + 18}" text-anchor="middle">1e{x} s</text>')
    for y in range(y0, y1 + 1):
        out.append(f'<line x1="{sx(x0)}" y1="{sy(y)}" x2="{sx(x1)}" y2="{sy(y)}" stroke="#ddd"/>'
                   f'<text x="{L - 6}" y="{sy(y) + 4}" text-anchor="end">1e{y}</text>')
    out.append(f'<text x="{W / 2}" y="{H - 8}" text-anchor="middle">wall time ({label})</text>')
    out.append(f'<text x="14" y="{H / 2}" transform="rotate(-90 14 {H / 2})" text-anchor="middle">final platform position error [m]</text>')
    for k, (tool, v) in enumerate(pts.items()):
        c = colours[k % len(colours)]
        d = " ".join(f"{sx(math.log10(t)):.1f},{sy(math.log10(e)):.1f}" for t, e in v)
        out.append(f'<polyline points="{d}" fill="none" stroke="{c}" stroke-width="2"/>')
        for t, e in v:
            out.append(f'<circle cx="{sx(math.log10(t)):.1f}" cy="{sy(math.log10(e)):.1f}" r="3" fill="{c}"/>')
        out.append(f'<rect x="{W - 230}" y="{24 + 18 * k}" width="12" height="12" fill="{c}"/>'
                   f'<text x="{W - 212}" y="{34 + 18 * k}">{tool}</text>')
    out.append("</svg>")
    open(path, "w").write("\n".join(out))


if __name__ == "__main__":
    main()
