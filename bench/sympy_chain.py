#!/usr/bin/env python3
"""Baseline for bench/compare's growth table: SymPy deriving the passive n-link chain's
accelerations (the `spring` kernel of `cargo run -p shoal-codegen --example chain -- N`) with
the same steps as shoal-codegen, for n = 2, 3, ... until one n exceeds the cap.

The chain, written here from its geometry (not from the shoal model file): links 0 .. n-1,
link i of mass m_i, length l_i, inertia J_i about its centre of mass at g_i from its rear end,
a no-slip wheel at w_i; joint j between links j-1 and j with a spring k_j and damper c_j;
(x, y) is link 0's wheel, theta its heading; the platform translates with (Xdot, Ydot),
accelerating with (Xddot, Yddot). Steps: constraint one-forms from each wheel's lateral
velocity; fields S by inverting [A; C] for the chart (v, a1dot); qdot = S u, qddot = S udot +
Sdot u; the reduced Lagrange-d'Alembert equations S^T E = 0; K udot = f by Cramer's rule.
Then the right-hand-side cost: lambdify (with CSE) the accelerations and time one call.

Usage: sympy_chain.py N_MAX CAP_SECONDS. Prints one JSON object per n on its own line.
"""
import json
import multiprocessing as mp
import sys
import time

import sympy as sp


def derive(n, queue):
    t0 = time.perf_counter()
    th = sp.Symbol("theta")
    x, y = sp.symbols("x y")
    a = [sp.Symbol(f"a{j}") for j in range(1, n)]
    q = [x, y, th] + a
    qd = [sp.Symbol(f"{s}dot") for s in q]
    qdd = [sp.Symbol(f"{s}ddot") for s in q]
    Xd, Yd, Xdd, Ydd = sp.symbols("Xdot Ydot Xddot Yddot")
    m = sp.symbols(f"m0:{n}")
    l = sp.symbols(f"l0:{n}")
    J = sp.symbols(f"J0:{n}")
    g = sp.symbols(f"g0:{n}")
    w = sp.symbols(f"w0:{n}")
    k = sp.symbols(f"k1:{n}")
    c = sp.symbols(f"c1:{n}")

    def D(e):
        out = sum(sp.diff(e, qi) * vi for qi, vi in zip(q, qd))
        out += sum(sp.diff(e, vi) * ai for vi, ai in zip(qd, qdd))
        return out + sp.diff(e, Xd) * Xdd + sp.diff(e, Yd) * Ydd

    phi = [th + sum(a[:i]) for i in range(n)]
    e = [sp.Matrix([sp.cos(p), sp.sin(p)]) for p in phi]
    # rear end of each link, relative to link 0's wheel
    rear = [-w[0] * e[0]]
    for i in range(1, n):
        rear.append(rear[i - 1] + l[i - 1] * e[i - 1])
    base = sp.Matrix([x, y])
    com = [base + rear[i] + g[i] * e[i] for i in range(n)]
    wheel = [base + rear[i] + w[i] * e[i] for i in range(n)]
    T = 0
    for i in range(n):
        vx = D(com[i][0]) + Xd
        vy = D(com[i][1]) + Yd
        T += m[i] / 2 * (vx**2 + vy**2) + J[i] / 2 * D(phi[i]) ** 2
    V = sum(k[j] / 2 * a[j] ** 2 for j in range(n - 1))
    L = T - V
    Q = [0, 0, 0] + [-c[j] * qd[3 + j] for j in range(n - 1)]
    # constraints: lateral velocity of each wheel (relative to the platform) is zero
    A = []
    for i in range(n):
        nrm = sp.Matrix([-sp.sin(phi[i]), sp.cos(phi[i])])
        lat = sp.expand(D(wheel[i][0]) * nrm[0] + D(wheel[i][1]) * nrm[1])
        A.append([sp.simplify(sp.diff(lat, v)) for v in qd])
    # the chart (v, a1dot): link 0's forward speed and the first joint's rate
    C = [[sp.cos(th), sp.sin(th)] + [0] * n, [0, 0, 0, 1] + [0] * (n - 2)]
    B = sp.Matrix(A + C)
    S = B.inv()[:, n:]  # the two chart columns
    ud = [sp.Symbol("vdot"), sp.Symbol("a1ddot_u")]
    N = len(q)
    u_sym = [sp.Symbol("u_v"), sp.Symbol("u_a1")]
    qdot_u = [S[i, 0] * u_sym[0] + S[i, 1] * u_sym[1] for i in range(N)]
    qddot_u = []
    for i in range(N):
        ex = qdot_u[i]
        dex = sum(sp.diff(ex, q[j]) * qdot_u[j] for j in range(N))
        qddot_u.append(dex + S[i, 0] * ud[0] + S[i, 1] * ud[1])
    sub = {**{qd[i]: qdot_u[i] for i in range(N)}, **{qdd[i]: qddot_u[i] for i in range(N)}}
    E = [D(sp.diff(L, qd[i])) - sp.diff(L, q[i]) - Q[i] for i in range(N)]
    E = [ei.xreplace(sub) for ei in E]
    R = [sum(S[i, kk] * E[i] for i in range(N)) for kk in range(2)]
    K = sp.Matrix(2, 2, lambda r, s: sp.diff(R[r], ud[s]))
    f = sp.Matrix([-R[r].subs({ud[0]: 0, ud[1]: 0}) for r in range(2)])
    det = K[0, 0] * K[1, 1] - K[0, 1] * K[1, 0]
    sol = [(f[0] * K[1, 1] - K[0, 1] * f[1]) / det, (K[0, 0] * f[1] - K[1, 0] * f[0]) / det]
    t_derive = time.perf_counter() - t0
    # right-hand-side cost
    args = list(q) + u_sym + [Xd, Yd, Xdd, Ydd] + list(m + l + J + g + w + k + c)
    t1 = time.perf_counter()
    fn = sp.lambdify(args, sol, modules="math", cse=True)
    t_lambdify = time.perf_counter() - t1
    vals = [0.0, 0.0, 0.3] + [0.2] * (n - 1) + [0.7, 0.2, 0.1, 0.0, -0.05, 0.0]
    vals += [1.0] * n + [1.0] * n + [1 / 12] * n + [0.5] * n + [0.5] * n + [1.0] * (n - 1) + [0.0] * (n - 1)
    calls = 2000
    best = float("inf")
    for _ in range(5):
        t2 = time.perf_counter()
        for _ in range(calls):
            fn(*vals)
        best = min(best, (time.perf_counter() - t2) / calls)
    ops = int(sp.count_ops(sp.cse(sol)[1]) + sum(sp.count_ops(e) for _, e in sp.cse(sol)[0]))
    queue.put({
        "links": n,
        "derive_seconds": t_derive,
        "lambdify_seconds": t_lambdify,
        "ops_after_cse": ops,
        "ns_per_rhs": best * 1e9,
        "vdot_at_test_point": fn(*vals)[0],
    })


def main():
    n_max = int(sys.argv[1]) if len(sys.argv) > 1 else 6
    cap = float(sys.argv[2]) if len(sys.argv) > 2 else 300.0
    for n in range(2, n_max + 1):
        queue = mp.Queue()
        proc = mp.Process(target=derive, args=(n, queue))
        t0 = time.perf_counter()
        proc.start()
        proc.join(cap)
        if proc.is_alive():
            proc.terminate()
            print(json.dumps({"links": n, "timeout_seconds": cap}), flush=True)
            break
        out = queue.get()
        out["wall_seconds"] = time.perf_counter() - t0
        print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
