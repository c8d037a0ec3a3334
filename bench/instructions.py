#!/usr/bin/env python3
"""Instructions per right-hand side, split into the kernel, the glue and the integrator
(callgrind; instruction counts are stable where wall time on a shared machine is not).

Usage: instructions.py SHOAL_BINARY [OUT_FILE]

SHOAL_BINARY should be a release build with line tables, so that instructions inlined from a
kernel into its caller are still attributed to the kernel's source lines:

    CARGO_PROFILE_RELEASE_DEBUG=line-tables-only cargo build --release --target-dir target/callgrind

Each run is `shoal run` of a paper scenario at rtol 1e-10 (atol 1e-12) with `output_interval` =
its duration (as in bench/work_precision.py: no samples, diagnostics or CSV rows along the way),
for DOP853 and Adams, under `valgrind --tool=callgrind`. Every instruction is attributed by the
source file (and line) callgrind records for it, inlined code included:

  * kernel: the generated kernels (a generated model file above its `pub struct Runtime`), with
    the lane types' arithmetic (src/model/lanes.rs, trig.rs, core::arch) inlined into them;
  * glue: the generated `impl Model` (below `pub struct Runtime`), src/model/ and
    src/dynamics/system.rs (state unpacking, coupling sums, the platform's 2x2 solve, gaits);
  * integrator: the other files of src/dynamics/ (steppers, error norms, step control, driver);
  * control: src/control/ (the circle's heading law, evaluated in its right-hand side);
  * other: the rest (process start, scenario parsing, output, allocation, std).
Code inlined from std, core or alloc counts for the function it was inlined into; a call into
libc or libm (memcpy, malloc, sin, cos) counts, with all it costs, where it was called from.

Per rhs = the part's instructions / the run's `rhs_evaluations`. Prints a Markdown table.
The kernel/glue line of a generated file is read from the file the debug info names (the build's
OUT_DIR) when the script runs: measure a binary right after building it, before another build
into the same target directory rewrites that file.
INSTR_QUICK=1: the school with DOP853 at rtol 1e-4 only (what `bench/compare quick` runs, on the
dev build: its numbers mean little).
"""
import json
import os
import re
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(__file__))
from shoal_scenario import at_tolerance  # noqa: E402

SYSTEMS = [("school of two", "scenarios/paper/school_of_two.toml"), ("circle", "scenarios/paper/circle.toml")]
METHODS = ["dop853", "adams"]
RTOL = 1e-10
if os.environ.get("INSTR_QUICK") == "1":  # bench/compare quick: one small run, that the harness runs
    SYSTEMS, METHODS, RTOL = SYSTEMS[:1], METHODS[:1], 1e-4


def runtime_line(path, cache={}):
    """The line of `pub struct Runtime` in a generated model file (kernels above it)."""
    if path not in cache:
        n = None
        try:
            for i, line in enumerate(open(path), 1):
                if line.startswith("pub struct Runtime"):
                    n = i
                    break
        except OSError:
            pass
        cache[path] = n
    return cache[path]


def part(path, line, fn):
    """The part an instruction belongs to, by its source file and line, or (for code inlined
    from std, core::arch and the lane types) by the function it was inlined into."""
    if "/out/" in path and path.endswith(".rs"):
        r = runtime_line(path)
        return "glue" if r is not None and line >= r else "kernel"
    generated = "::generated::" in fn
    if path.endswith(("src/model/lanes.rs", "src/model/trig.rs")) or "core_arch" in path:
        # the lane types' arithmetic and sin_cos: the batched kernels' own work when inlined
        # into a generated function, the gaits' otherwise
        return "kernel" if generated else "glue"
    if "/work/" in path and "/src/" in path and "/rustc/" not in path and ".cargo" not in path:
        if "src/model/" in path or path.endswith("src/dynamics/system.rs"):
            return "glue"
        if "src/dynamics/" in path:
            return "integrator"
        if "src/control/" in path:
            return "control"
        return "other"
    # std, core, alloc: the function it was inlined into says whose work it is (the free
    # platform's right-hand side runs inside its per-thread scratch's `LocalKey::with`)
    if generated or "shoal::model::" in fn or "shoal::dynamics::system::" in fn or "LocalKey<T>::with" in fn:
        return "glue"
    if "shoal::dynamics::" in fn:
        return "integrator"
    if "shoal::control::" in fn:
        return "control"
    return "other"


LEAF = ("libc.so", "libm.so")


def parse(out_file):
    """Instructions by part, from a callgrind output file (--dump-instr=no: positions are lines;
    name compression `(id) name`; relative positions `+n`, `-n`, `*`). Self cost where it was
    spent, except in libc and libm (memcpy, malloc, sin, cos, ...): their calls' inclusive cost
    counts where they were called from."""
    names = {"ob": {}, "fl": {}, "fn": {}}
    totals = {"kernel": 0, "glue": 0, "integrator": 0, "control": 0, "other": 0}
    ob, fl, fi, fn, line = "", "", None, "", 0
    call, callee_ob, callee_fn = False, None, ""

    def name(kind, rest):
        m = re.match(r"\((\d+)\)(?: (.*))?", rest)
        if not m:
            return rest
        table = names[kind]
        if m.group(2) is not None:
            table[m.group(1)] = m.group(2)
        return table.get(m.group(1), "")

    def leaf(o):
        return any(x in o for x in LEAF)

    for raw in open(out_file):
        s = raw.rstrip("\n")
        if not s:
            continue
        c = s[0]
        if c.isdigit() or c in "+-*":
            pos, *cost = s.split()
            if pos == "*":
                pass
            elif pos[0] in "+-":
                line += int(pos)
            else:
                line = int(pos)
            here = part(fi if fi is not None else fl, line, fn)
            if call:  # a call's inclusive cost: counted here only for a call into libc or libm
                call = False
                # (not the process's entry into libc, whose inclusive cost is the whole run)
                into = leaf(callee_ob if callee_ob is not None else ob) and "libc_start" not in callee_fn
                if cost and into and not leaf(ob):
                    totals[here] += int(cost[0])
                callee_ob = None
                continue
            if cost and not leaf(ob):
                totals[here] += int(cost[0])
            continue
        key, _, rest = s.partition("=")
        if key == "ob":
            ob = name("ob", rest)
        elif key == "fl":
            fl, fi = name("fl", rest), None
        elif key in ("fi", "fe"):
            fi = name("fl", rest)
            if fi == fl:
                fi = None
        elif key == "fn":
            fn, fi = name("fn", rest), None
        elif key == "cob":
            callee_ob = name("ob", rest)
        elif key == "cfn":
            callee_fn = name("fn", rest)
        elif key in ("cfi", "cfl"):
            name("fl", rest)
        elif key == "calls":
            call = True
    return totals


def main():
    shoal = sys.argv[1]
    out = open(sys.argv[2], "w") if len(sys.argv) > 2 else sys.stdout
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for label, scenario in SYSTEMS:
            for method in METHODS:
                f = os.path.join(d, "s.toml")
                open(f, "w").write(at_tolerance(open(scenario).read(), RTOL, method))
                cg = os.path.join(d, "cg.out")
                subprocess.run(["valgrind", "--tool=callgrind", "--dump-instr=no", f"--callgrind-out-file={cg}",
                                shoal, "run", f, "--out", os.path.join(d, "o"), "--no-figures"],
                               check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                stats = json.load(open(os.path.join(d, "o", "summary.json")))["stats"]
                t = parse(cg)
                rows.append((label, method, stats["rhs_evaluations"], stats["steps"], t))
                print(f"{label} {method} done", file=sys.stderr, flush=True)
    print(f"Instructions per right-hand side (callgrind; `shoal run` at rtol {RTOL:g}, atol {RTOL / 100:g}, "
          "output_interval = duration; bench/instructions.py)\n", file=out)
    print("| system | method | rhs | steps | kernel / rhs | glue / rhs | integrator / rhs | "
          "control / rhs | sum / rhs | other (whole run) |", file=out)
    print("|---|---|---|---|---|---|---|---|---|---|", file=out)
    for label, method, n, steps, t in rows:
        k, g, i, c = (t[p] / n for p in ("kernel", "glue", "integrator", "control"))
        print(f"| {label} | {method} | {n} | {steps} | {k:.0f} | {g:.0f} | {i:.0f} | {c:.0f} | "
              f"{k + g + i + c:.0f} | "
              f"{t['other']:,} |", file=out)


if __name__ == "__main__":
    main()
