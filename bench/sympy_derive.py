#!/usr/bin/env python3
"""Baseline for bench/compare: SymPy deriving what model/two_link.toml derives with symbolica.

The same steps as shoal-codegen, from the same Lagrangian, constraints and Appellian:
  1. the nonholonomic momentum equation in the paper's chart (alphadot, w = thetadot) on a
     fixed platform: fields by inverting [A; C], p = <dL/dqdot, F_w>, pdot, then w eliminated
     in favour of p;
  2. the Gibbs-Appell accelerations (alphaddot, vdot) of the spring-jointed robot in the regular
     chart (alphadot, v) on a moving platform (inputs Xdot, Ydot, Xddot, Yddot).
Then, as shoal does, a trigonometric normal form of pdot (SymPy's trigsimp + cancel) so that
the heading disappears. Each phase is timed; prints one JSON object.
"""
import json
import multiprocessing as mp
import sys
import time

import sympy as sp

SIMPLIFY_LIMIT = float(sys.argv[1]) if len(sys.argv) > 1 else 300.0


def log(msg):
    print(msg, file=sys.stderr, flush=True)

t_start = time.perf_counter()
x, y, th, al = sp.symbols("x y theta alpha")
xd, yd, thd, ald = sp.symbols("xd yd thd ald")
xdd, ydd, thdd, aldd = sp.symbols("xdd ydd thdd aldd")
Xd, Yd, Xdd, Ydd = sp.symbols("Xdot Ydot Xddot Yddot")
mh, mt, lh, lt, Jh, Jt, k, c = sp.symbols("m_h m_t lambda_h lambda_t J_h J_t k c")
q, qd, qdd = [x, y, th, al], [xd, yd, thd, ald], [xdd, ydd, thdd, aldd]


def D(e):
    out = sum(sp.diff(e, a) * b for a, b in zip(q, qd)) + sum(sp.diff(e, a) * b for a, b in zip(qd, qdd))
    return out + sp.diff(e, Xd) * Xdd + sp.diff(e, Yd) * Ydd


hx = x + lt / 2 * sp.cos(th) + lh / 2 * sp.cos(th + al)
hy = y + lt / 2 * sp.sin(th) + lh / 2 * sp.sin(th + al)
vtx, vty = xd + Xd, yd + Yd
vhx, vhy = D(hx) + Xd, D(hy) + Yd
T = mt / 2 * (vtx**2 + vty**2) + Jt / 2 * thd**2 + mh / 2 * (vhx**2 + vhy**2) + Jh / 2 * (thd + ald) ** 2
L = T - k / 2 * al**2
A = sp.Matrix([
    [-sp.sin(th), sp.cos(th), 0, 0],
    [-sp.sin(th + al), sp.cos(th + al), (lh + lt * sp.cos(al)) / 2, lh / 2],
])


def fields(C):
    B = A.col_join(C)
    return B.inv()[:, 2:]  # columns for the two chart velocities


# ---------------------------------------------------------------- 1. pdot, paper chart
t1 = time.perf_counter()
fixed = {Xd: 0, Yd: 0, Xdd: 0, Ydd: 0}
Lf = L.subs(fixed)
S = fields(sp.Matrix([[0, 0, 0, 1], [0, 0, 1, 0]]))  # (alphadot, w)
w = sp.symbols("w")
u = [ald, w]
qdot_u = {qd[i]: S[i, 0] * ald + S[i, 1] * w for i in range(4)}
F = [S[i, 1] for i in range(4)]
dF = [sum(sp.diff(F[i], q[j]) * qd[j] for j in range(4)) for i in range(4)]
p_expr = sum(sp.diff(Lf, qd[i]) * F[i] for i in range(4))
pdot_expr = sum((sp.diff(Lf, q[i]) + (-c * ald if i == 3 else 0)) * F[i] + sp.diff(Lf, qd[i]) * dF[i] for i in range(4))
p_u = p_expr.subs(qdot_u)
pdot_u = pdot_expr.subs(qdot_u)
p = sp.symbols("p")
w_of_p = sp.solve(sp.Eq(p_u, p), w)[0]
pdot_final = pdot_u.subs(w, w_of_p)
t_pdot = time.perf_counter() - t1
log(f"pdot derived in {t_pdot:.2f} s")

# ---------------------------------------------------------------- 2. Gibbs-Appell, regular chart
t2 = time.perf_counter()
S = fields(sp.Matrix([[0, 0, 0, 1], [sp.cos(th), sp.sin(th), 0, 0]]))  # (alphadot, v)
v, vd, aldd_u = sp.symbols("v vdot alphaddot")
uu, ud = [ald, v], [aldd_u, vd]
qdot_u = [S[i, 0] * ald + S[i, 1] * v for i in range(4)]
qddot_u = []
for i in range(4):
    e = qdot_u[i]
    de = sum(sp.diff(e, q[j]) * qdot_u[j] for j in range(4)) + sp.diff(e, ald) * aldd_u + sp.diff(e, v) * vd
    qddot_u.append(de)
sub = {**{qd[i]: qdot_u[i] for i in range(4)}, **{qdd[i]: qddot_u[i] for i in range(4)}}
acc_t = [D(vtx), D(vty)]
acc_h = [D(vhx), D(vhy)]
Sapp = (mt / 2 * (acc_t[0] ** 2 + acc_t[1] ** 2) + Jt / 2 * thdd**2
        + mh / 2 * (acc_h[0] ** 2 + acc_h[1] ** 2) + Jh / 2 * (thdd + aldd) ** 2)
Sapp = Sapp.xreplace(sub)
Q = [0, 0, 0, -k * al - c * ald]
eqs = [sp.diff(Sapp, ud[kk]) - sum(S[i, kk] * Q[i] for i in range(4)) for kk in range(2)]
# linear in the accelerations: K udot = f, solved by Cramer's rule (as shoal does)
K = sp.Matrix(2, 2, lambda a, b: sp.diff(eqs[a], ud[b]))
f = sp.Matrix([-eqs[a].subs({ud[0]: 0, ud[1]: 0}) for a in range(2)])
detK = K.det()
sol = {ud[0]: (f[0] * K[1, 1] - K[0, 1] * f[1]) / detK, ud[1]: (K[0, 0] * f[1] - K[1, 0] * f[0]) / detK}
t_appell = time.perf_counter() - t2
t_raw = time.perf_counter() - t_start
log(f"Gibbs-Appell accelerations derived in {t_appell:.2f} s")

# ---------------------------------------------------------------- 3. normal form of pdot


def simplify_worker(expr, queue):
    t = time.perf_counter()
    out = sp.cancel(sp.trigsimp(sp.cancel(sp.expand_trig(expr))))
    queue.put((sp.srepr(out), time.perf_counter() - t))


queue = mp.Queue()
proc = mp.Process(target=simplify_worker, args=(pdot_final, queue))
t3 = time.perf_counter()
proc.start()
proc.join(SIMPLIFY_LIMIT)
if proc.is_alive():
    proc.terminate()
    pdot_simple, t_simplify = None, None
    log(f"simplification of pdot did not finish within {SIMPLIFY_LIMIT:.0f} s")
else:
    rep, t_simplify = queue.get()
    pdot_simple = eval(rep, vars(sp))  # srepr round trip
    log(f"pdot simplified in {t_simplify:.2f} s")
heading_free = None if pdot_simple is None else th not in pdot_simple.free_symbols

# numerical spot check against the corrected closed form (shared/PHYSICS.md)
vals = {mh: 2.0, mt: 1.0, lh: 2.0, lt: 1.0, Jh: 2.0, Jt: 0.25, k: 1.0, c: 0.0, th: 0.4, al: 0.7, ald: 0.3, p: 1.1}
a_ = 0.7
import math
ca, c2a = math.cos(a_), math.cos(2 * a_)
earth = 4 * 2 + 4 * 0.25 + (2 + 2) * 4 + (4 + 1) * 1 + 4 * 3 * 2 * ca + (2 * 4 + 1 - 4 * 2.25) * c2a
mars = -4 * 3 * (2 * 5 * ca + 2 * (3 + c2a))
venus = -8 * 3 * (0.25 * 4 - 2 * 1) * ca + 2 * (4 * 2 * 5 - 4 * 0.25 * 4 + 2 * (2 - 1) * 3
                                            + (4 * 2 * 1 - 4 * 0.25 * 2 + 2 * (1 - 4)) * c2a)
want = (mars * 1.1 + venus * 0.3) * 0.3 / (4 * earth * math.sin(a_))
got = float(pdot_final.subs(vals))
got_simple = None if pdot_simple is None else float(pdot_simple.subs(vals))
acc_check = {kk: float(vv.subs({**vals, v: 0.8, Xd: 0.1, Yd: -0.2, Xdd: 0.3, Ydd: 0.05})) for kk, vv in sol.items()}

print(json.dumps({
    "pdot_seconds": t_pdot,
    "appell_seconds": t_appell,
    "raw_seconds": t_raw,
    "simplify_pdot_seconds": t_simplify,
    "simplify_limit_seconds": SIMPLIFY_LIMIT,
    "total_seconds": None if t_simplify is None else t_raw + t_simplify,
    "pdot_heading_free_after_simplify": heading_free,
    "pdot_check_rel_error": abs(got - want) / abs(want),
    "pdot_simplified_check_rel_error": None if got_simple is None else abs(got_simple - want) / abs(want),
    "appell_at_test_point": {str(kk): vv for kk, vv in acc_check.items()},
    "pdot_ops_raw": int(sp.count_ops(pdot_final)),
    "pdot_ops_simplified": None if pdot_simple is None else int(sp.count_ops(pdot_simple)),
}))
