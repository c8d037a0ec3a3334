#!/usr/bin/env python3
"""Baseline for bench/compare: the school of two (Section III) with SymPy + SciPy.

The reduced equations are derived with SymPy from the same Lagrangian and constraints as
model/two_link.toml (regular chart: tail-wheel forward speed v, prescribed joint angle), then
lambdify'd and integrated with scipy.integrate.solve_ivp (DOP853). The platform of mass M is
free: per robot, the reduced equation for v and the rate of its linear momentum are linear in
(vdot, Xddot, Yddot); with M Xddot + sum dP_x/dt = 0 (and Y) that is one linear system per
right-hand-side evaluation, solved with numpy.

Prints one JSON object: derivation and integration wall times, rhs evaluations, final state.
Usage: sympy_sim.py [rtol] [atol]
"""
import json
import sys
import time

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

RTOL = float(sys.argv[1]) if len(sys.argv) > 1 and __name__ == "__main__" else 1e-10
ATOL = float(sys.argv[2]) if len(sys.argv) > 2 and __name__ == "__main__" else 1e-12

# scenarios/paper/school_of_two.toml
P = dict(m_h=2.0, m_t=1.0, lambda_h=2.0, lambda_t=1.0, J_h=2.0, J_t=0.25)
M = 1.0
AMP, FREQ = np.pi / 4, 1.0
ROBOTS = [dict(pos=(0.0, 2.0), heading=0.0, phase=0.0), dict(pos=(0.0, -2.0), heading=0.0, phase=0.0)]
DURATION = 16 * np.pi  # 8 cycles

t0 = time.perf_counter()
x, y, th, al = sp.symbols("x y theta alpha")
xd, yd, thd, ald = sp.symbols("xd yd thd ald")
xdd, ydd, thdd, aldd = sp.symbols("xdd ydd thdd aldd")
Xd, Yd, Xdd, Ydd = sp.symbols("Xd Yd Xdd Ydd")
v, vd = sp.symbols("v vd")
mh, mt, lh, lt, Jh, Jt = sp.symbols("m_h m_t lambda_h lambda_t J_h J_t")
q, qd, qdd = [x, y, th, al], [xd, yd, thd, ald], [xdd, ydd, thdd, aldd]


def D(e):
    """Total time derivative through q, qdot and the platform velocity."""
    out = sum(sp.diff(e, a) * b for a, b in zip(q, qd)) + sum(sp.diff(e, a) * b for a, b in zip(qd, qdd))
    return out + sp.diff(e, Xd) * Xdd + sp.diff(e, Yd) * Ydd


hx = x + lt / 2 * sp.cos(th) + lh / 2 * sp.cos(th + al)
hy = y + lt / 2 * sp.sin(th) + lh / 2 * sp.sin(th + al)
vtx, vty = xd + Xd, yd + Yd
vhx, vhy = D(hx) + Xd, D(hy) + Yd
L = mt / 2 * (vtx**2 + vty**2) + Jt / 2 * thd**2 + mh / 2 * (vhx**2 + vhy**2) + Jh / 2 * (thd + ald) ** 2

# Regular chart: xdot = v cos theta, ydot = v sin theta, thetadot from the head wheel's constraint.
qdot_u = {
    xd: v * sp.cos(th),
    yd: v * sp.sin(th),
    thd: (2 * v * sp.sin(al) - lh * ald) / (lh + lt * sp.cos(al)),
}
S_v = [sp.diff(qdot_u[xd], v), sp.diff(qdot_u[yd], v), sp.diff(qdot_u[thd], v), 0]
qddot_u = {}
for a, b in [(xd, xdd), (yd, ydd), (thd, thdd)]:
    e = qdot_u[a]
    qddot_u[b] = sum(sp.diff(e, s) * r for s, r in zip(q, qd)) + sp.diff(e, v) * vd + sp.diff(e, ald) * aldd


def reduce(e):
    e = e.subs(qddot_u)
    return e.subs(qdot_u)


E = [D(sp.diff(L, b)) - sp.diff(L, a) for a, b in zip(q, qd)]
R = reduce(sum(s * e for s, e in zip(S_v, E)))  # reduced equation for v
Px, Py = sp.diff(L, Xd), sp.diff(L, Yd)
dPx, dPy = reduce(D(Px)), reduce(D(Py))
rows = []
for e in (R, dPx, dPy):
    coeffs = [sp.diff(e, u) for u in (vd, Xdd, Ydd)]
    rest = e.subs({vd: 0, Xdd: 0, Ydd: 0})
    rows.append([c.subs(P) for c in coeffs] + [rest.subs(P)])
args = (th, al, ald, aldd, v, Xd, Yd)
f_rows = sp.lambdify(args, rows, "numpy")
f_thd = sp.lambdify(args, qdot_u[thd].subs(P), "numpy")
t_derive = time.perf_counter() - t0

n = len(ROBOTS)
nfev = [0]


def rhs(t, s):
    nfev[0] += 1
    Xd_, Yd_ = s[2], s[3]
    A = np.zeros((n + 2, n + 2))
    b = np.zeros(n + 2)
    A[n, n] = M
    A[n + 1, n + 1] = M
    kin = []
    for i, r in enumerate(ROBOTS):
        _, _, th_, v_ = s[4 + 4 * i: 8 + 4 * i]
        ph = FREQ * t + r["phase"]
        a_, ad_, add_ = AMP * np.cos(ph), -AMP * FREQ * np.sin(ph), -AMP * FREQ**2 * np.cos(ph)
        (rv, rx, ry) = f_rows(th_, a_, ad_, add_, v_, Xd_, Yd_)
        A[i, i], A[i, n], A[i, n + 1], b[i] = rv[0], rv[1], rv[2], -rv[3]
        A[n, i] += rx[0]
        A[n, n] += rx[1]
        A[n, n + 1] += rx[2]
        b[n] -= rx[3]
        A[n + 1, i] += ry[0]
        A[n + 1, n] += ry[1]
        A[n + 1, n + 1] += ry[2]
        b[n + 1] -= ry[3]
        kin.append((th_, v_, f_thd(th_, a_, ad_, add_, v_, Xd_, Yd_)))
    sol = np.linalg.solve(A, b)
    out = np.empty_like(s)
    out[0], out[1], out[2], out[3] = Xd_, Yd_, sol[n], sol[n + 1]
    for i, (th_, v_, thd_) in enumerate(kin):
        out[4 + 4 * i: 8 + 4 * i] = (v_ * np.cos(th_), v_ * np.sin(th_), thd_, sol[i])
    return out


s0 = [0.0, 0.0, 0.0, 0.0]
for r in ROBOTS:
    s0 += [r["pos"][0], r["pos"][1], r["heading"], 0.0]


def main():
    t1 = time.perf_counter()
    res = solve_ivp(rhs, (0.0, DURATION), np.array(s0), method="DOP853", rtol=RTOL, atol=ATOL)
    t_int = time.perf_counter() - t1
    if not res.success:
        sys.exit(f"solve_ivp failed: {res.message}")
    yf = res.y[:, -1]
    final = {"t": float(res.t[-1]), "platform_x": yf[0], "platform_y": yf[1], "platform_vx": yf[2], "platform_vy": yf[3]}
    for i in range(n):
        for k, name in enumerate(["x", "y", "theta", "v"]):
            final[f"r{i}_{name}"] = float(yf[4 + 4 * i + k])
    print(json.dumps({
        "derive_seconds": t_derive,
        "integrate_seconds": t_int,
        "rhs_evaluations": int(res.nfev),
        "steps": int(len(res.t) - 1),
        "rtol": RTOL,
        "atol": ATOL,
        "final": {k: float(v_) for k, v_ in final.items()},
    }))


if __name__ == "__main__":
    main()
