"""The three-link snake's connection and curvature by SymPy, independently of shoal: the same
constraints and body frame as model/three_link.toml typed in here, the group velocity solved by
Cramer's rule, `xi = -A(r) rdot`, `F = -(dA_2/da1 - dA_1/da2) + [A_1, A_2]`, lambdified with
numpy (cse=True) and evaluated on a grid. Prints one JSON line: the derivation's and the
lambdify's seconds, the grid evaluation's best of 3, and, given shoal's geometry.csv of the same
grid, the largest difference from it over the regular points.

    python bench/sympy_geometry.py N [geometry.csv]
"""

import csv
import json
import sys
import time

import numpy as np
import sympy as sp


def derive():
    x, y, th, a1, a2 = sp.symbols("x y theta a1 a2")
    l0 = l1 = l2 = sp.Integer(1)
    r = [a1, a2]
    rd = sp.symbols("a1dot a2dot")
    omega = sp.Matrix(
        [
            [-sp.sin(th), sp.cos(th), 0, 0, 0],
            [-sp.sin(th + a1), sp.cos(th + a1), l0 / 2 * sp.cos(a1) + l1 / 2, l1 / 2, 0],
            [
                -sp.sin(th + a1 + a2),
                sp.cos(th + a1 + a2),
                l0 / 2 * sp.cos(a1 + a2) + l1 * sp.cos(a2) + l2 / 2,
                l1 * sp.cos(a2) + l2 / 2,
                l2 / 2,
            ],
        ]
    )
    wg, wr = omega[:, :3], omega[:, 3:]
    # Cramer (adjugate over determinant): LU would pivot on -sin(theta), zero at the identity
    gdot = wg.adjugate() * (-wr * sp.Matrix(rd)) / wg.det()
    q = [x, y, th, a1, a2]
    qdot = list(gdot) + list(rd)
    px = x + l0 / 2 * sp.cos(th) + l1 / 2 * sp.cos(th + a1)
    py = y + l0 / 2 * sp.sin(th) + l1 / 2 * sp.sin(th + a1)
    phi = th + a1
    rate = lambda e: sum(sp.diff(e, qi) * qd for qi, qd in zip(q, qdot))
    pxd, pyd, phid = rate(px), rate(py), rate(phi)
    xi = [sp.cos(phi) * pxd + sp.sin(phi) * pyd, -sp.sin(phi) * pxd + sp.cos(phi) * pyd, phid]
    xi = [e.subs({x: 0, y: 0, th: 0}) for e in xi]
    A = [[-sp.diff(e, v) for v in rd] for e in xi]
    A1 = [A[i][0] for i in range(3)]
    A2 = [A[i][1] for i in range(3)]
    br = [A2[2] * A1[1] - A1[2] * A2[1], A1[2] * A2[0] - A2[2] * A1[0], 0]
    F = [-(sp.diff(A2[i], a1) - sp.diff(A1[i], a2)) + br[i] for i in range(3)]
    return r, [A[i][j] for i in range(3) for j in range(2)] + F


def main():
    n = int(sys.argv[1])
    t0 = time.perf_counter()
    r, exprs = derive()
    t_derive = time.perf_counter() - t0
    t0 = time.perf_counter()
    f = sp.lambdify(r, exprs, modules="numpy", cse=True)
    t_lambdify = time.perf_counter() - t0
    a = np.linspace(-2.5, 2.5, n)
    A1, A2 = np.meshgrid(a, a, indexing="ij")
    best = float("inf")
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(3):
            t0 = time.perf_counter()
            vals = [np.broadcast_to(v, A1.shape) for v in f(A1, A2)]
            best = min(best, time.perf_counter() - t0)
    out = {"grid": n * n, "derive_seconds": t_derive, "lambdify_seconds": t_lambdify, "grid_seconds": best}
    if len(sys.argv) > 2:
        names = ["A_x_a1", "A_x_a2", "A_y_a1", "A_y_a2", "A_theta_a1", "A_theta_a2", "F_x", "F_y", "F_theta"]
        worst, rel = 0.0, 0.0
        with open(sys.argv[2]) as fh:
            for k, row in enumerate(csv.DictReader(fh)):
                if row["singular"] == "1" or float(row["regularity"]) < 1e-3:
                    continue
                i, j = divmod(k, n)
                for m, name in enumerate(names):
                    s = float(row[name])
                    d = abs(s - float(vals[m][i, j]))
                    worst = max(worst, d)
                    rel = max(rel, d / (1.0 + abs(s)))
        out["max_abs_difference"] = worst
        out["max_rel_difference"] = rel
    print(json.dumps(out))


if __name__ == "__main__":
    main()
