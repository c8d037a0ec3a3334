//! No wrong number quietly. Claim: every bad input below gives a clear error (exit 1, the key
//! or the cause named on stderr) or a warning (exit 0, on stderr and in `summary.json`), runs
//! stopped by a budget say so (exit 3, `"complete": false`, rows kept), `--strict` turns a
//! diagnostic over its threshold into exit 4, and nothing panics or hangs. Each case is one row
//! of a table: the base scenario, the lines replaced, the command-line flags, the exit code and
//! a text that stderr must contain. Output folders are cleared of a previous run's files.

use std::path::{Path, PathBuf};
use std::process::Command;

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_shoal")
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shoal-rel-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `base` with each line starting with `prefix` replaced by `line`; a replacement of "" deletes
/// it. A line not found is added: a top-level key before the first table, a table at the end.
fn edit(base: &str, edits: &[(&str, &str)]) -> String {
    let mut lines: Vec<String> = base.lines().map(str::to_string).collect();
    for (prefix, line) in edits {
        match lines.iter().position(|l| l.starts_with(prefix)) {
            Some(i) if line.is_empty() => {
                lines.remove(i);
            }
            Some(i) => lines[i] = line.to_string(),
            None if line.starts_with('[') => lines.push(line.to_string()),
            None => {
                let at = lines
                    .iter()
                    .position(|l| l.starts_with('['))
                    .unwrap_or(lines.len());
                lines.insert(at, line.to_string());
            }
        }
    }
    lines.join("\n") + "\n"
}

struct Case {
    what: &'static str,
    base: &'static str,
    edits: &'static [(&'static str, &'static str)],
    flags: &'static [&'static str],
    exit: i32,
    says: &'static str,
}

const fn case(
    what: &'static str,
    base: &'static str,
    edits: &'static [(&'static str, &'static str)],
    exit: i32,
    says: &'static str,
) -> Case {
    Case {
        what,
        base,
        edits,
        flags: &[],
        exit,
        says,
    }
}

const SOL: &str = "solitary";
const SCHOOL: &str = "school_of_two";
const REACH: &str = "waypoints_reach";
const CIRCLE: &str = "circle";

/// Short runs: one cycle is enough to exercise every check.
const SHORT: (&str, &str) = ("duration = ", "duration = 6.283185307179586");

const CASES: &[Case] = &[
    case("rtol = 1", SOL, &[("rtol", "rtol = 1")], 1, "in `rtol`: must lie in (0, 0.1), got 1"),
    case("rtol = 1e6", SOL, &[("rtol", "rtol = 1e6")], 1, "in `rtol`"),
    case("rtol = 0", SOL, &[("rtol", "rtol = 0")], 1, "in `rtol`"),
    case("rtol < 0", SOL, &[("rtol", "rtol = -1e-6")], 1, "in `rtol`"),
    case("atol = nan", SOL, &[("atol", "atol = nan")], 1, "in `atol`: must be a finite number, got NaN"),
    case("atol = inf", SOL, &[("atol", "atol = inf")], 1, "in `atol`: must be a finite number"),
    case("atol = 2", SOL, &[("atol", "atol = 2.0")], 1, "in `atol`: must lie in (0, 1]"),
    case("duration = inf", SOL, &[("duration", "duration = inf")], 1, "in `duration`: must be a finite number"),
    case("duration < 0", SOL, &[("duration", "duration = -1.0")], 1, "in `duration`: must be a positive"),
    case("duration = 0", SOL, &[("duration", "duration = 0.0")], 1, "in `duration`"),
    case("output_interval = 1e-18", SOL, &[("output_interval", "output_interval = 1e-18")], 1, "rows are written"),
    case("output_interval = 0", SOL, &[("output_interval", "output_interval = 0.0")], 1, "in `output_interval`"),
    case("output_interval < 0", SOL, &[("output_interval", "output_interval = -0.1")], 1, "in `output_interval`"),
    case("extra array items, with a string", SOL, &[("position", "position = [1, 2, 99, \"junk\"]")], 1, "expected f64"),
    case("extra array items, numbers", SOL, &[("position", "position = [1.0, 2.0, 99.0]")], 1, "expected exactly 2 numbers"),
    case("too few array items", SOL, &[("position", "position = [1.0]")], 1, "expected exactly 2 numbers"),
    case("a link as an array", SOL, &[("head =", "head = [2, 2, 2]")], 1, "expected a table with named keys"),
    case("name escapes --out", SOL, &[("name", "name = \"../../x\"")], 1, "cannot name an output folder"),
    case("absolute name", SOL, &[("name", "name = \"/tmp/x\"")], 1, "path separator"),
    case("empty name", SOL, &[("name", "name = \"\"")], 1, "it is empty"),
    case("hidden name", SOL, &[("name", "name = \".x\"")], 1, "starts with `.`"),
    case("unknown top-level key", SOL, &[("zzz", "zzz = 1")], 1, "unknown field `zzz`"),
    case("platform mass 0", SCHOOL, &[("mass = 1.0", "mass = 0.0")], 1, "in `platform.mass`: must be a positive mass"),
    case("platform mass nan", SCHOOL, &[("mass = 1.0", "mass = nan")], 1, "must be a finite number, got NaN"),
    case("max_steps = 0", SOL, &[("max_steps", "max_steps = 0")], 1, "in `max_steps`: must be at least 1"),
    case("max_steps reached", SOL, &[("max_steps", "max_steps = 10")], 3, "the step budget max_steps = 10 was used up"),
    case("huge duration is budgeted", SOL, &[("duration", "duration = 1e12"), ("output_interval", "output_interval = 1e6"), ("max_steps", "max_steps = 2000")], 3, "max_steps = 2000"),
    case("wall_limit < 0", SOL, &[("wall_limit", "wall_limit = -1.0")], 1, "in `wall_limit`"),
    case("checks threshold 0", SOL, &[("[checks]", "[checks]\nmax_momentum_error = 0.0")], 1, "in `checks.max_momentum_error`"),
    case("unknown checks key", SOL, &[("[checks]", "[checks]\nmomentum = 1.0")], 1, "unknown field `momentum`"),
    case("heading nan", SOL, &[("heading", "heading = nan")], 1, "in `robots[0].heading`: must be a finite number"),
    case("amplitude inf", SOL, &[("joint", "joint = { kind = \"prescribed\", amplitude = inf, frequency = 1.0, phase = 0.0 }")], 1, "amplitude`: must be a finite number"),
    case("inertia nan", SOL, &[("head =", "head = { mass = 2.0, length = 2.0, inertia = nan }")], 1, "inertia`: must be a finite number"),
    case("no robots", SOL, &[("[[robots]]", ""), ("position", ""), ("heading", ""), ("head =", ""), ("tail =", ""), ("joint", "")], 1, "robots"),
    case("waypoint with 3 numbers", REACH, &[("target", "target = { kind = \"waypoints\", points = [[1.0, 2.0, 3.0]], advance = \"reach\", radius = 2.0 }")], 1, "expected exactly 2 numbers"),
    case("alpha_max beyond pi (found by fuzz/run)", REACH, &[("alpha_max", "alpha_max = 12")], 1, "in `controller.alpha_max`: must lie in (0, pi) rad, got 12"),
    case("a robot at 1e308 m runs and warns", SOL, &[SHORT, ("position", "position = [1e308, 0.0]")], 0, "lose their precision"),
    case("negative stiffness warns", SOL, &[SHORT, ("joint", "joint = { kind = \"spring\", stiffness = -1.0, damping = 0.0, alpha0 = 0.5 }")], 0, "warning: "),
    case("negative damping warns", SOL, &[SHORT, ("joint", "joint = { kind = \"spring\", stiffness = 1.0, damping = -0.2, alpha0 = 0.5 }")], 0, "is negative"),
    case("two robots at one position warn", SCHOOL, &[SHORT, ("position = [0.0, -2.0]", "position = [0.0, 2.0]")], 0, "start at the same position"),
    case("alpha_min > alpha_max warns", REACH, &[("duration", "duration = 2.0"), ("alpha_min", "alpha_min = 1.5")], 0, "exceeds alpha_max"),
    case("transient > duration warns", CIRCLE, &[("duration", "duration = 2.0")], 0, "no heading error is measured"),
    case("negative d1 warns", CIRCLE, &[("duration", "duration = 2.0"), ("d1", "d1 = -4.0")], 0, "d1 = -4 is negative"),
    case("gait offset nan", SOL, &[("joint", "joint = { kind = \"prescribed\", amplitude = 0.5, frequency = 1.0, phase = 0.0, offset = nan }")], 1, "must be a finite number"),
    case("heading controller without epsilon", CIRCLE, &[("epsilon", "")], 1, "controller.epsilon is required for kind = \"heading\""),
    case("actuated joint without a school controller", SCHOOL, &[("joint", "joint = { kind = \"actuated\", alpha0 = 0.5, band = [0.2, 1.0], rate_max = 2.0 }")], 1, "actuated joints need a [controller] with kind = \"school\""),
    case("actuated joint starting outside its band", SCHOOL, &[("joint", "joint = { kind = \"actuated\", alpha0 = 1.5, band = [0.2, 1.0], rate_max = 2.0 }")], 1, "the joint must start inside its limits"),
    case("loose rtol breaks momentum: a warning", SCHOOL, &[SHORT, ("rtol", "rtol = 1e-2")], 0, "exceeds checks.max_momentum_error"),
    Case {
        what: "loose rtol with --strict fails",
        base: SCHOOL,
        edits: &[SHORT, ("rtol", "rtol = 1e-2")],
        flags: &["--strict"],
        exit: 4,
        says: "--strict: momentum error",
    },
];

#[test]
fn every_bad_input_gives_a_clear_error_or_warning() {
    let dir = tmp("table");
    assert!(CASES.len() >= 40, "{} cases", CASES.len());
    let mut failures = Vec::new();
    for (i, c) in CASES.iter().enumerate() {
        let base = std::fs::read_to_string(format!("scenarios/paper/{}.toml", c.base)).unwrap();
        let file = dir.join(format!("case{i}.toml"));
        std::fs::write(&file, edit(&base, c.edits)).unwrap();
        let out = dir.join(format!("out{i}"));
        let o = Command::new(exe())
            .arg("run")
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .args(c.flags)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        let code = o.status.code().unwrap_or(-1);
        if code != c.exit || !err.contains(c.says) || err.contains("panicked") {
            failures.push(format!(
                "{}: exit {code} (want {}), stderr:\n{err}",
                c.what, c.exit
            ));
            continue;
        }
        let summary = out.join("summary.json");
        match c.exit {
            1 => assert!(
                !summary.exists(),
                "{}: a failed validation writes nothing",
                c.what
            ),
            0 if err.contains("warning: ") => {
                let s: serde_json::Value =
                    serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
                assert!(
                    s["warnings"].as_array().is_some_and(|w| !w.is_empty()),
                    "{}: warnings in summary.json",
                    c.what
                );
                assert_eq!(s["complete"], true);
            }
            3 => {
                let s: serde_json::Value =
                    serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
                assert_eq!(s["complete"], false, "{}", c.what);
                assert!(s["stopped"]["t"].as_f64().unwrap() > 0.0);
                let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
                assert!(csv.lines().count() >= 2, "{}: rows are kept", c.what);
            }
            _ => {}
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

fn sweep(args: &[&str]) -> (i32, String) {
    let o = Command::new(exe())
        .arg("sweep")
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn sweeps_are_checked_before_they_run() {
    let dir = tmp("sweep");
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    let f = "scenarios/sweeps/help_or_hinder.toml";
    let cases: &[(&[&str], &str)] = &[
        (
            &["--param", "robots.1.heading=0:1:18446744073709551615"],
            "more than 1000000 points",
        ),
        (
            &[
                "--param",
                "robots.1.heading=0:1:4294967296",
                "--param",
                "robots.1.joint.phase=0:1:4294967296",
            ],
            "more than 1000000 points",
        ),
        (
            &[
                "--param",
                "robots.1.heading=0:1:2",
                "--param",
                "robots.1.heading=0:1:3",
            ],
            "given twice",
        ),
        (&["--jobs", "0"], "--jobs 0: use 1 to 256"),
        (&["--jobs", "10000"], "--jobs 10000"),
        (&["--metric", "heading_rms_error"], "needs a [controller]"),
        (
            &["--metric", "r7_displacement"],
            "the scenario has 2 robot(s)",
        ),
        (&["--param", "robots.9.heading=0:1:2"], "robots"),
        (
            &["--param", "robots.1.heading=0:nan:2"],
            "not a finite number",
        ),
    ];
    for (args, says) in cases {
        let mut a = vec![f, "--out", o];
        a.extend_from_slice(args);
        let (code, err) = sweep(&a);
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(!out.join("sweep.csv").exists(), "{args:?}: nothing ran");
    }
    // --out naming a file: said before the grid runs
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let (code, err) = sweep(&[f, "--out", file.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("is not a folder"), "{err}");
    // three parameters: no heatmap, and it says why
    let (code, err) = sweep(&[
        f,
        "--out",
        o,
        "--param",
        "robots.1.heading=0:1:2",
        "--param",
        "robots.1.joint.phase=0:1:2",
        "--param",
        "duration=1:2:2",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("no heatmap"), "{err}");
    assert!(out.join("sweep.csv").exists() && !out.join("sweep.svg").exists());
}

#[test]
fn paper_validates_every_file_before_running_any() {
    let dir = tmp("paper");
    let sc = dir.join("scenarios");
    std::fs::create_dir_all(&sc).unwrap();
    let base = std::fs::read_to_string("scenarios/paper/solitary.toml").unwrap();
    let short = edit(&base, &[SHORT]);
    std::fs::write(sc.join("a.toml"), &short).unwrap();
    std::fs::write(sc.join("b.toml"), &short).unwrap(); // the same name twice
    std::fs::write(
        sc.join("c.toml"),
        edit(&short, &[("name", "name = \"c\""), ("rtol", "rtol = 5.0")]),
    )
    .unwrap();
    let out = dir.join("out");
    let o = Command::new(exe())
        .args(["paper", "--scenarios"])
        .arg(&sc)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("2 of 3 scenario files are invalid; nothing was run"),
        "{err}"
    );
    assert!(err.contains("is also the name of"), "{err}");
    assert!(err.contains("in `rtol`"), "{err}");
    assert!(!out.exists(), "nothing was written");
}

#[test]
fn a_rerun_leaves_no_stale_files() {
    let dir = tmp("stale");
    let out = dir.join("out");
    let run = |name: &str, extra: &[&str]| {
        let base = std::fs::read_to_string(format!("scenarios/paper/{name}.toml")).unwrap();
        let f = dir.join(format!("{name}.toml"));
        std::fs::write(&f, edit(&base, &[("duration", "duration = 3.0")])).unwrap();
        Command::new(exe())
            .arg("run")
            .arg(&f)
            .arg("--out")
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    assert!(run(CIRCLE, &[]).status.success());
    assert!(out.join("heading.svg").exists(), "circle draws its heading");
    assert!(run(SOL, &[]).status.success());
    assert!(!out.join("heading.svg").exists(), "no stale heading figure");
    assert!(out.join("paths.svg").exists());
    // --no-figures writes the numbers only
    assert!(run(SOL, &["--no-figures"]).status.success());
    assert!(!out.join("paths.svg").exists() && !out.join("animation.html").exists());
    assert!(out.join("trajectory.csv").exists() && out.join("summary.json").exists());
    // a failed rerun leaves nothing of the old results
    let o = run(SOL, &[]);
    assert!(o.status.success());
    let bad = dir.join("bad.toml");
    let base = std::fs::read_to_string("scenarios/paper/solitary.toml").unwrap();
    std::fs::write(&bad, edit(&base, &[("max_steps", "max_steps = 5")])).unwrap();
    let o = Command::new(exe())
        .arg("run")
        .arg(&bad)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3));
    assert!(!out.join("paths.svg").exists() || is_fresh(&out.join("paths.svg"), &out));
}

/// A figure present after an incomplete run belongs to that run (listed in its manifest).
fn is_fresh(f: &Path, dir: &Path) -> bool {
    std::fs::read_to_string(dir.join(".shoal-manifest"))
        .unwrap_or_default()
        .lines()
        .any(|l| Some(std::ffi::OsStr::new(l)) == f.file_name())
}

#[test]
fn help_documents_the_exit_codes() {
    let o = Command::new(exe()).arg("--help").output().unwrap();
    let s = String::from_utf8_lossy(&o.stdout);
    for code in [
        "0 done",
        "1 bad input",
        "2 bad command line",
        "3 a run stopped",
        "4 with --strict",
    ] {
        assert!(s.contains(code), "{s}");
    }
}

#[test]
fn platform_limits_are_measured_from_the_trajectory() {
    // the platform excursion and acceleration in summary.json are what the written trajectory
    // shows: recomputed here from trajectory.csv, and travel <= peak speed x duration
    let dir = tmp("platform");
    let base = std::fs::read_to_string("scenarios/paper/school_of_two.toml").unwrap();
    let f = dir.join("s.toml");
    std::fs::write(&f, edit(&base, &[SHORT])).unwrap();
    let out = dir.join("out");
    let o = Command::new(exe())
        .arg("run")
        .arg(&f)
        .arg("--out")
        .arg(&out)
        .arg("--no-figures")
        .output()
        .unwrap();
    assert!(o.status.success());
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let d = &s["diagnostics"];
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let (mut travel, mut acc, mut speed) = (0.0f64, 0.0f64, 0.0f64);
    for w in rows.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        travel = travel.max((b[1] - rows[0][1]).hypot(b[2] - rows[0][2]));
        acc = acc.max((b[3] - a[3]).hypot(b[4] - a[4]) / (b[0] - a[0]));
        speed = speed.max(b[3].hypot(b[4]));
    }
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * (1.0 + y.abs());
    assert!(close(d["max_platform_excursion"].as_f64().unwrap(), travel));
    assert!(close(d["max_platform_acceleration"].as_f64().unwrap(), acc));
    assert!(travel > 0.1 && travel <= speed * 2.0 * std::f64::consts::PI);
}
