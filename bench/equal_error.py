#!/usr/bin/env python3
"""Right-hand sides at equal achieved error: shoal binary B against binary A.

For each system of bench/work_precision.py (`school`: the school of two, 8 cycles; `circle`: the
passive robot under the paper's heading law on a driven platform, 40 s) and one method, both
binaries run at rtol = 10^-(k + j/4) for k = KLO .. 12, j = 0 .. 3 (atol = rtol / 100,
`output_interval` = the duration, `--no-figures`). The error is the final platform position
against the reference that bench/work_precision.py uses (shoal DOP853 at rtol 1e-13).

Along each binary's curve (right-hand sides against error) the lower envelope is taken (a point
counts only if its error is below every cheaper point's), and at every half decade of error
both envelopes cover, log right-hand sides are interpolated linearly in log error. Printed:
B's count over A's at each such error, and their geometric mean, least and largest. Right-hand
sides, not time: the counts do not depend on the machine's load.

Usage: equal_error.py BINARY_A BINARY_B [METHOD] [school|circle ...]
(METHOD: dop853 (default), dopri5 or adams; KLO: environment variable, default 4)
"""
import json
import math
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from shoal_scenario import at_tolerance  # noqa: E402

SYSTEMS = {
    "school": ("scenarios/paper/school_of_two.toml", (-26.942042192367, -8.804130538503)),
    "circle": ("scenarios/paper/circle.toml", (292.608862209527, 370.133362414271)),
}


def run(binary, system, rtol, method, d):
    path, ref = SYSTEMS[system]
    f = os.path.join(d, "s.toml")
    with open(f, "w") as out:
        out.write(at_tolerance(open(path).read(), rtol, method))
    subprocess.run([binary, "run", f, "--out", os.path.join(d, "o"), "--no-figures"], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    s = json.load(open(os.path.join(d, "o", "summary.json")))
    fin = s["final"]
    return s["stats"]["rhs_evaluations"], math.hypot(fin["platform_x"] - ref[0], fin["platform_y"] - ref[1])


def envelope(curve):
    env, best = [], math.inf
    for rhs, err in sorted(curve):
        if err < best:
            env.append((rhs, err))
            best = err
    return env


def rhs_at(env, err):
    for (r0, e0), (r1, e1) in zip(env, env[1:]):
        if e1 <= err <= e0:
            w = (math.log(err) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(r0) + w * (math.log(r1) - math.log(r0)))
    return None


def main():
    a, b = sys.argv[1], sys.argv[2]
    rest = sys.argv[3:]
    method = rest.pop(0) if rest and rest[0] in ("dop853", "dopri5", "adams") else "dop853"
    systems = rest or ["school", "circle"]
    klo = int(os.environ.get("KLO", "4"))
    rtols = [10.0 ** -(k + j / 4) for k in range(klo, 13) for j in range(4)]
    with tempfile.TemporaryDirectory() as d:
        for system in systems:
            curves = [envelope([run(x, system, r, method, d) for r in rtols]) for x in (a, b)]
            ratios = []
            print(f"== {system}, {method}: right-hand sides of B over A at equal error")
            for h in range(-38, -3):
                err = 10.0 ** (h / 2)
                ra, rb = rhs_at(curves[0], err), rhs_at(curves[1], err)
                if ra and rb:
                    ratios.append(rb / ra)
                    print(f"  error {err:.1e}: A {ra:8.0f}, B {rb:8.0f}, B/A {rb / ra:.3f}")
            if not ratios:
                print("  the curves share no error range")
                continue
            g = math.exp(sum(map(math.log, ratios)) / len(ratios))
            print(f"  geometric mean {g:.3f}, least {min(ratios):.3f}, largest {max(ratios):.3f}, {len(ratios)} errors")


if __name__ == "__main__":
    main()
