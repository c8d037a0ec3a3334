#!/usr/bin/env python3
"""Second system of bench/work_precision.py: one passive spring-jointed robot on a driven
platform under the paper's heading law (scenarios/paper/circle.toml, Section IV), with SymPy.

The reduced equations are derived with SymPy from the same Lagrangian and constraints as
model/two_link.toml (regular chart: tail-wheel forward speed v and joint rate alphadot as the
velocities; spring torque -k alpha). Given the platform acceleration a = (Xddot, Yddot) they are
linear in (vdot, alphaddot); the heading rate thetadot(alpha, alphadot, v) of the head wheel's
constraint then makes thetaddot = Phi + c . a. The controller is the paper's min-norm law:
thetaddot_cmd = thetaddot_des - d1 (thetadot - thetadot_des) - d2 (theta - theta_des),
a = (thetaddot_cmd - Phi) c / (|c|^2 + eps), theta_des = t, evaluated at every right-hand side
(as shoal's driver does).

State: [X, Y, Xdot, Ydot, x, y, theta, alpha, alphadot, v]. Import it: `rhs`, `s0`, `DURATION`,
`casadi_system()`.
"""
import time

import numpy as np
import sympy as sp

# scenarios/paper/circle.toml
P = dict(m_h=2.0, m_t=1.0, lambda_h=2.0, lambda_t=1.0, J_h=2.0, J_t=0.25)
K_SPRING, C_DAMP = 1.0, 0.0
ALPHA0, ALPHADOT0 = 0.5, 0.0
D1, D2, EPS = 4.0, 4.0, 1e-3
RATE = 1.0
DURATION = 40.0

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

thd_u = (2 * v * sp.sin(al) - lh * ald) / (lh + lt * sp.cos(al))
qdot_u = {xd: v * sp.cos(th), yd: v * sp.sin(th), thd: thd_u}
S = [
    [sp.diff(qdot_u[xd], v), sp.diff(qdot_u[yd], v), sp.diff(thd_u, v), 0],
    [0, 0, sp.diff(thd_u, ald), 1],
]
qddot_u = {}
for a_, b_ in [(xd, xdd), (yd, ydd), (thd, thdd)]:
    e = qdot_u[a_]
    qddot_u[b_] = sum(sp.diff(e, s) * r for s, r in zip(q, qd)) + sp.diff(e, v) * vd + sp.diff(e, ald) * aldd


def reduce(e):
    return e.subs(qddot_u).subs(qdot_u)


E = [D(sp.diff(L, b_)) - sp.diff(L, a_) for a_, b_ in zip(q, qd)]
E[3] = E[3] + K_SPRING * al + C_DAMP * ald  # the spring-damper at the joint
rows = []
for Sk in S:
    e = reduce(sum(s * ek for s, ek in zip(Sk, E)))
    coeffs = [sp.diff(e, u) for u in (vd, aldd, Xdd, Ydd)]
    rest = e.subs({vd: 0, aldd: 0, Xdd: 0, Ydd: 0})
    rows.append([c.subs(P) for c in coeffs] + [rest.subs(P)])
args = (th, al, ald, v, Xd, Yd)
turn = [thd_u.subs(P), sp.diff(thd_u, al).subs(P), sp.diff(thd_u, ald).subs(P), sp.diff(thd_u, v).subs(P)]
f_rows = sp.lambdify(args, rows, "math")
f_turn = sp.lambdify(args, turn, "math")
DERIVE_SECONDS = time.perf_counter() - t0

nfev = [0]


def law(t, theta, thetadot, rows_, turn_, ad_):
    """The paper's heading law from the reduced rows: returns (a, vdot0, G_v, aldd0, G_a)."""
    (r1, r2) = rows_
    det = r1[0] * r2[1] - r1[1] * r2[0]
    # [vd, aldd] = Minv (-rest - G a): with a = 0, and the two sensitivities
    inv = ((r2[1] / det, -r1[1] / det), (-r2[0] / det, r1[0] / det))

    def solve(b1, b2):
        return inv[0][0] * b1 + inv[0][1] * b2, inv[1][0] * b1 + inv[1][1] * b2

    vd0, ad0 = solve(-r1[4], -r2[4])
    gvx, gax = solve(-r1[2], -r2[2])
    gvy, gay = solve(-r1[3], -r2[3])
    _, d_al, d_ald, d_v = turn_
    phi = d_al * ad_ + d_ald * ad0 + d_v * vd0
    cx = d_ald * gax + d_v * gvx
    cy = d_ald * gay + d_v * gvy
    cmd = 0.0 - D1 * (thetadot - RATE) - D2 * (theta - RATE * t)
    k = (cmd - phi) / (cx * cx + cy * cy + EPS)
    ax, ay = k * cx, k * cy
    return (ax, ay), vd0 + gvx * ax + gvy * ay, ad0 + gax * ax + gay * ay


def rhs(t, s):
    nfev[0] += 1
    _, _, Xd_, Yd_, _, _, th_, al_, ald_, v_ = s
    r = f_rows(th_, al_, ald_, v_, Xd_, Yd_)
    tr = f_turn(th_, al_, ald_, v_, Xd_, Yd_)
    (ax, ay), vdot, aldd_ = law(t, th_, tr[0], r, tr, ald_)
    return np.array([Xd_, Yd_, ax, ay, v_ * np.cos(th_), v_ * np.sin(th_), tr[0], ald_, aldd_, vdot])


s0 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, ALPHA0, ALPHADOT0, 0.0]


def casadi_system():
    """The same equations and law as CasADi SX expressions, for its `integrator`."""
    import casadi as ca

    fmap = [{"sin": ca.sin, "cos": ca.cos, "sqrt": ca.sqrt}, "math"]
    g_rows = sp.lambdify(args, rows, modules=fmap)
    g_turn = sp.lambdify(args, turn, modules=fmap)
    s = ca.SX.sym("s", 10)
    t = ca.SX.sym("t")
    Xd_, Yd_, th_, al_, ald_, v_ = s[2], s[3], s[6], s[7], s[8], s[9]
    r = g_rows(th_, al_, ald_, v_, Xd_, Yd_)
    tr = g_turn(th_, al_, ald_, v_, Xd_, Yd_)
    (ax, ay), vdot, aldd_ = law(t, th_, tr[0], r, tr, ald_)
    ode = ca.vertcat(Xd_, Yd_, ax, ay, v_ * ca.cos(th_), v_ * ca.sin(th_), tr[0], ald_, aldd_, vdot)
    return ca, {"x": s, "t": t, "ode": ode}


def heyoka_system():
    """The same equations and law as heyoka expressions (`heyoka.make_vars`, `heyoka.time`),
    for `heyoka.taylor_adaptive`: returns (heyoka, [(variable, rate), ...])."""
    import heyoka as hy

    fmap = [{"sin": hy.sin, "cos": hy.cos, "sqrt": hy.sqrt}, "math"]
    g_rows = sp.lambdify(args, rows, modules=fmap)
    g_turn = sp.lambdify(args, turn, modules=fmap)
    s = hy.make_vars("X", "Y", "Xd", "Yd", "x", "y", "th", "al", "ald", "v")
    Xd_, Yd_, th_, al_, ald_, v_ = s[2], s[3], s[6], s[7], s[8], s[9]
    r = g_rows(th_, al_, ald_, v_, Xd_, Yd_)
    tr = g_turn(th_, al_, ald_, v_, Xd_, Yd_)
    (ax, ay), vdot, aldd_ = law(hy.time, th_, tr[0], r, tr, ald_)
    ode = [Xd_, Yd_, ax, ay, v_ * hy.cos(th_), v_ * hy.sin(th_), tr[0], ald_, aldd_, vdot]
    return hy, list(zip(s, ode))
