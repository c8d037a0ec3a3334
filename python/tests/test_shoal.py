"""shoal from Python.

Claims:
- a paper scenario run through Python gives the CLI's summary.json (final state, diagnostics,
  step counts) to 1e-12, and its trajectory.csv rows exactly (both print shortest round-trip
  decimals of the same doubles);
- Result.array, .t and .columns are numpy arrays, not copies of Python lists (array's memory
  belongs to the Rust side: OWNDATA is false and it has a base);
- the kernels called over arrays equal the same kernel called one point at a time, bit for bit,
  and agree with the trajectory they generate: on the driven-platform circle, the reconstructed
  velocities and the accelerations of `two_link.regular_spring` equal central differences of
  the run's samples within the finite-difference error (derived in the test);
- errors are Python exceptions carrying the CLI's message and its file, line and key;
- scenarios pickle through their TOML; with_values sets the same key as `shoal sweep`;
- a sweep from Python gives the CLI's sweep.csv values exactly;
- the GIL is released during a run (another Python thread keeps running), and Ctrl-C
  interrupts a run.
"""

from __future__ import annotations

import csv
import json
import math
import os
import pickle
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import shoal

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper"
SWEEP = ROOT / "scenarios" / "sweeps" / "help_or_hinder.toml"


def shoal_bin() -> str:
    b = os.environ.get("SHOAL_BIN")
    if b:
        return b
    cands = [ROOT / "target" / d / "shoal" for d in ("debug", "release")]
    cands = [c for c in cands if c.exists()]
    if not cands:
        pytest.fail("no shoal binary: build it (cargo build) or set SHOAL_BIN")
    return str(max(cands, key=lambda c: c.stat().st_mtime))


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([shoal_bin(), *args], capture_output=True, text=True)


def close(a, b, tol=1e-12) -> bool:
    if a is None or b is None:
        return a is b
    if isinstance(a, list):
        return len(a) == len(b) and all(close(x, y, tol) for x, y in zip(a, b))
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


@pytest.mark.parametrize("name", ["circle", "school_of_two", "spring_release", "waypoints"])
def test_paper_scenario_equals_the_cli(name, tmp_path):
    path = PAPER / f"{name}.toml"
    out = tmp_path / name
    p = cli("run", str(path), "--out", str(out), "--no-figures")
    assert p.returncode == 0, p.stderr
    want = json.loads((out / "summary.json").read_text())
    got = shoal.run(shoal.Scenario.from_toml(path))
    assert got.name == want["name"]
    assert got.complete == want["complete"]
    assert set(got.final) == set(want["final"])
    for k, v in want["final"].items():
        assert close(got.final[k], v), (k, got.final[k], v)
    for k, v in want["diagnostics"].items():
        assert close(got.diagnostics[k], v), (k, got.diagnostics[k], v)
    d = got.to_dict()
    assert set(d) == set(want)
    for k in ("steps", "rejected_steps", "rhs_evaluations"):
        assert d["stats"][k] == want["stats"][k]
    # the trajectory, row for row
    with open(out / "trajectory.csv") as f:
        rows = list(csv.reader(f))
    assert list(got.columns) == rows[0]
    arr = np.array([[float(x) for x in r] for r in rows[1:]])
    assert arr.shape == got.array.shape
    assert np.array_equal(arr, got.array)
    assert np.array_equal(got.t, arr[:, 0])


def test_result_arrays_are_numpy_and_not_copies():
    r = shoal.run(PAPER / "school_of_two.toml")
    assert isinstance(r.t, np.ndarray) and r.t.dtype == np.float64
    assert isinstance(r.columns, np.ndarray) and r.columns.dtype.kind == "U"
    assert isinstance(r.array, np.ndarray) and r.array.shape == (len(r.t), len(r.columns))
    assert not r.array.flags["OWNDATA"] and r.array.base is not None
    x = r.column("platform_x")
    assert np.shares_memory(x, r.array)
    with pytest.raises(KeyError, match="no column 'nope'"):
        r.column("nope")
    pd = pytest.importorskip("pandas")
    df = r.to_pandas()
    assert list(df.columns) == list(r.columns) and df.shape == r.array.shape
    assert isinstance(df, pd.DataFrame)
    pl = pytest.importorskip("polars")
    pf = r.to_polars()
    assert isinstance(pf, pl.DataFrame) and pf.columns == list(r.columns)
    assert np.array_equal(pf.to_numpy(), r.array)


def test_models_come_from_the_generated_descriptors():
    ms = {m["name"]: m for m in shoal.models()}
    assert {"two_link", "three_link", "chaplygin_sleigh", "two_link_offset"} <= set(ms)
    tl = ms["two_link"]
    assert [q["name"] for q in tl["coordinates"]] == ["x", "y", "theta", "alpha"]
    names = [k["name"] for k in tl["kernels"]]
    assert "regular_spring" in names and "paper_pdot" in names
    k = next(k for k in tl["kernels"] if k["name"] == "regular_spring")
    assert k["outputs"][:2] == ["alphaddot", "vdot"] and k["ops"] > 0
    assert {p["name"] for p in tl["parameters"]} >= set(tl["shorthand"]["head"])


def _robot_params(model: dict, head=(2.0, 2.0, 2.0), tail=(1.0, 1.0, 0.25), spring=(1.0, 0.0)):
    sh = model["shorthand"]
    p = {n: v for n, v in zip(sh["head"], head)}
    p.update({n: v for n, v in zip(sh["tail"], tail)})
    p.update({n: v for n, v in zip(sh["spring"], spring)})
    return p


def test_kernels_vectorized_equal_one_at_a_time():
    k = shoal.kernels.two_link.regular_spring
    rng = np.random.default_rng(7)
    n = 257
    x = {name: rng.uniform(-1, 1, n) for name in k.inputs}
    x["alpha"] = rng.uniform(0.2, 1.2, n)  # the regular chart: away from alpha = 0 is not needed, but keep it typical
    many = k(**x)
    for j in range(0, n, 16):
        one = k(**{name: float(v[j]) for name, v in x.items()})
        for o in k.outputs:
            assert one[o].shape == ()
            assert one[o] == many[o][j], (o, j)
    # broadcasting: scalars and arrays mix, the result has the broadcast shape
    grid = k(**{**{name: 0.1 for name in k.inputs}, "theta": np.zeros((3, 4))})
    assert grid["vdot"].shape == (3, 4)
    assert np.all(grid["vdot"] == grid["vdot"][0, 0])


def test_kernels_agree_with_the_trajectory_they_generate():
    # Claim: along a run, regular_spring's outputs are the time derivatives of the sampled state.
    # A central difference at spacing h differs from the derivative by h^2/6 f3(xi), f3 the
    # third derivative at some xi within h of the point. f3 is estimated from the same samples
    # (a 5-point difference, itself exact to O(h^2)), so |fd - kernel| <= h^2/6 max|f3| over
    # the neighbourhood, with a factor 1.5 for the estimate's own error, plus the integrator's:
    # its error e(t) ~ rtol |f| is smooth, so it adds ~|e'| ~ rtol max|f'| ~ 3e-9 to a difference
    # quotient (rtol 1e-10, |f'| < 30 here); 1e-8 covers it. The circle's first second has |f3| up to ~2e4 (the controller's
    # transient), so the bound there is ~1e-4 at h = 2.5e-4, and below 1e-6 after t = 1.5 s.
    h = 2.5e-4
    sc = shoal.Scenario.from_toml(PAPER / "circle.toml").with_values(
        {"duration": 3.0, "output_interval": h}
    )
    r = shoal.run(sc)
    c = {n: r.column(n) for n in r.columns}
    ms = {m["name"]: m for m in shoal.models()}
    k = shoal.kernels.two_link.regular_spring
    out = k(
        _robot_params(ms["two_link"], spring=(1.0, 0.0)),
        x=c["r0_x"], y=c["r0_y"], theta=c["r0_theta"], alpha=c["r0_alpha"],
        alphadot=c["r0_alphadot"], v=c["r0_v"],
        Xdot=c["platform_vx"], Ydot=c["platform_vy"], Xddot=c["u_x"], Yddot=c["u_y"],
    )
    assert abs(float(r.t[1] - r.t[0]) - h) < 1e-15
    for state, rate in [("r0_x", "xdot"), ("r0_y", "ydot"), ("r0_theta", "thetadot"),
                        ("r0_alpha", "alphadot"), ("r0_alphadot", "alphaddot"), ("r0_v", "vdot")]:
        f = c[state]
        n = len(f)
        fd = (f[5:-3] - f[3:-5]) / (2 * h)  # at samples 4 .. n-5
        kern = out[rate][4:-4]
        d3 = np.abs(f[4:] - 2 * f[3:-1] + 2 * f[1:-3] - f[:-4]) / (2 * h**3)  # at 2 .. n-3
        # the largest |f3| within two samples of each point
        win = np.max(np.stack([d3[i:i + n - 8] for i in range(5)]), axis=0)
        bound = 1.5 * h * h / 6 * win + 1e-8
        err = np.abs(fd - kern)
        worst = int(np.argmax(err / bound))
        assert np.all(err <= bound), (state, rate, err[worst], bound[worst], r.t[worst + 4])
        late = r.t[4:-4] > 1.5
        assert err[late].max() < 1e-6, (state, err[late].max())


def test_errors_carry_the_cli_message_file_line_and_key(tmp_path):
    bad = tmp_path / "bad.toml"
    text = (PAPER / "circle.toml").read_text().replace("rtol = 1e-10", "rtol = 5.0")
    bad.write_text(text)
    p = cli("run", str(bad), "--out", str(tmp_path / "o"))
    assert p.returncode == 1
    with pytest.raises(shoal.ScenarioError) as e:
        shoal.Scenario.from_toml(bad)
    assert f"error: {e.value}" in p.stderr
    assert e.value.file == str(bad)
    assert e.value.key == "rtol" and e.value.line == 6, (e.value.key, e.value.line)
    assert "must lie in (0, 0.1), got 5" in e.value.message
    with pytest.raises(shoal.ScenarioError, match="no such file"):
        shoal.Scenario.from_toml(tmp_path / "missing.toml")
    with pytest.raises(shoal.ScenarioError, match="no key `nope`"):
        shoal.Scenario.from_toml(PAPER / "circle.toml").with_values({"robots.0.nope.x": 1.0})
    # an error in the rewritten text names the values that were set, and the key
    with pytest.raises(shoal.ScenarioError) as e:
        shoal.Scenario.from_toml(PAPER / "circle.toml").with_values({"rtol": 5.0})
    assert "(with rtol = 5)" in e.value.file and e.value.key == "rtol", (e.value.file, e.value.key)
    with pytest.raises(shoal.SweepError, match="unknown metric"):
        shoal.sweep(SWEEP, metric="speed")
    with pytest.raises(AttributeError, match="has no kernel `nope`"):
        shoal.kernels.two_link.nope
    with pytest.raises(shoal.KernelError, match="missing: y"):
        k = shoal.kernels.two_link.regular_spring
        k(**{n: 0.0 for n in k.inputs if n != "y"})
    with pytest.raises(AttributeError, match="no model `nope`"):
        shoal.kernels.nope
    assert issubclass(shoal.ScenarioError, ValueError)


def test_scenarios_pickle_through_their_toml():
    sc = shoal.Scenario.from_toml(PAPER / "school_of_two.toml").with_values(
        {"robots.1.joint.phase": 1.2}
    )
    back = pickle.loads(pickle.dumps(sc))
    assert back == sc and back.to_toml() == sc.to_toml() and back.path == sc.path
    assert "phase = 1.2" in back.to_toml()
    assert shoal.run(back).final == shoal.run(sc).final


def test_sweep_equals_the_cli(tmp_path):
    grid = {"robots.1.joint.phase": (0.0, 6.283, 4), "robots.1.heading": "0:3.1416:3"}
    got = shoal.sweep(SWEEP, params=grid, threads=2)
    out = tmp_path / "sw"
    p = cli("sweep", str(SWEEP), "--param", "robots.1.joint.phase=0.0:6.283:4",
            "--param", "robots.1.heading=0:3.1416:3", "--out", str(out), "--no-figures")
    assert p.returncode == 0, p.stderr
    with open(out / "sweep.csv") as f:
        rows = list(csv.DictReader(f))
    assert got["shape"] == (4, 3) and len(rows) == 12
    for j, row in enumerate(rows):
        assert float(row["robots.1.joint.phase"]) == got["robots.1.joint.phase"][j]
        assert float(row["robots.1.heading"]) == got["robots.1.heading"][j]
        assert float(row["r0_displacement"]) == got["r0_displacement"][j]
        assert row["status"] == got["status"][j] == "ok"


def _long_scenario(duration: float = 3000.0) -> shoal.Scenario:
    # the school of two for many times its paper duration at a tight tolerance: seconds of work
    # (about 0.7 ms of wall time per simulated second on the 2-core CI machine)
    return shoal.Scenario.from_toml(PAPER / "school_of_two.toml").with_values(
        {"duration": duration, "rtol": 1e-12, "atol": 1e-14, "output_interval": 1.0,
         "max_steps": 10**9}
    )


def test_the_gil_is_released_during_a_run():
    sc = _long_scenario()
    span = {}

    def work():
        span["start"] = time.perf_counter()
        span["result"] = shoal.run(sc)
        span["end"] = time.perf_counter()

    th = threading.Thread(target=work)
    ticks = []
    th.start()
    while th.is_alive():
        ticks.append(time.perf_counter())
        time.sleep(0.001)
    th.join()
    inside = [t for t in ticks if span["start"] < t < span["end"]]
    duration = span["end"] - span["start"]
    assert duration > 0.3, f"the run took {duration} s: too short to tell"
    # held GIL: no tick inside the run, or one gap as long as the run
    gaps = np.diff([span["start"], *inside, span["end"]])
    assert len(inside) > 10 and gaps.max() < 0.25 * duration, (len(inside), gaps.max(), duration)
    assert span["result"].complete


def test_ctrl_c_interrupts_a_run():
    # Calibrate on this machine: a run of D simulated seconds, then one of 100 D. The long run
    # would take ~100x the short one; interrupted after 0.2 s it must return within a tenth of
    # that. The long run is never run to its end, so the test stays short on a fast machine and
    # is not fooled by a slow one.
    #
    # A process started with SIGINT ignored (a background job of a non-interactive shell, as
    # some CI runners start their steps) inherits that, and Python then installs no handler of
    # its own: the SIGINT below would be dropped and the long run would go to its end. So the
    # test installs Python's default handler for its duration, as an interactive session has.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        short = _long_scenario(1000.0)
        t = time.perf_counter()
        assert shoal.run(short).complete
        t_short = time.perf_counter() - t
        sc = _long_scenario(100_000.0)
        timer = threading.Timer(0.2, lambda: os.kill(os.getpid(), signal.SIGINT))
        t0 = time.perf_counter()
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            shoal.run(sc)
        elapsed = time.perf_counter() - t0
        timer.cancel()
    finally:
        signal.signal(signal.SIGINT, previous)
    assert elapsed < 10.0 * t_short, (elapsed, t_short)


def test_the_quickstart_runs(tmp_path):
    import sys

    p = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "python" / "quickstart.py"), str(tmp_path)],
        capture_output=True,
        text=True,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert p.returncode == 0, p.stderr
    assert "512 runs" in p.stdout, p.stdout
    png = tmp_path / "help_or_hinder.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_shards_from_python_merge_to_the_cli_sweep(tmp_path):
    import shoal.cluster

    grid = {"robots.1.joint.phase": "0:6.283:5", "robots.1.heading": "0:3.1416:3"}
    single = tmp_path / "single"
    p = cli("sweep", str(SWEEP), "--param", "robots.1.joint.phase=0:6.283:5",
            "--param", "robots.1.heading=0:3.1416:3", "--out", str(single))
    assert p.returncode == 0, p.stderr
    out = tmp_path / "sharded"
    assert shoal.cluster.sweep_local(SWEEP, out, shards=3, params=grid) == 15
    for f in ("sweep.csv", "sweep.svg", "sweep.png"):
        assert (single / f).read_bytes() == (out / f).read_bytes(), f
    # a missing shard is named
    (out / "part-1.json").unlink()
    with pytest.raises(shoal.SweepError, match=r"shard 1 \(part-1.json absent: it did not finish\)"):
        shoal.cluster.merge(out)
