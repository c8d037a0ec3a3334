//! Sweeps (`shoal sweep`).
//!
//! Claims:
//! - a grid point of a sweep gives the same metric as running the equivalent scenario file on
//!   its own (the sweep sets exactly the named key, nothing else): the help-or-hinder sweep at
//!   robot 1 phase pi, heading pi/2 reproduces `hh-heading-antiphase`'s robot-0 displacement;
//! - the grid is the product of the parameters, the first varying slowest, endpoints included;
//! - a point whose run cannot start is reported with its reason in `status`, never as a NaN;
//! - bad parameters, paths and metrics stop the sweep before it runs, naming the cause;
//! - the CLI writes `sweep.csv` (columns: the parameter paths, the metric, `status`) and the
//!   heatmap as SVG and PNG;
//! - sharded (`--shard I/N`, then `shoal sweep merge DIR`), a sweep writes the same
//!   `sweep.csv`, SVG and PNG, byte for byte, as one unsharded run, for any N (the shards are
//!   independent runs of the same points, and numbers are written shortest-round-trip);
//!   re-running a shard is idempotent; a missing, unfinished, cut-off or foreign part is named
//!   by the merge, which exits 1; shards honour SLURM_CPUS_PER_TASK and reject a bad one;
//! - `last_waypoint_time` is the time the run reports for its last waypoint (the same as the
//!   standalone scenario's), a point that misses one says how many it reached, and a scenario
//!   without waypoints stops the sweep before it runs.

use shoal::dynamics::driver::run;
use shoal::scenario::Scenario;
use shoal::sweep::{set_path, Metric, Param, Sweep, SweepError};
use std::f64::consts::PI;
use std::path::Path;

const FILE: &str = "scenarios/sweeps/help_or_hinder.toml";

#[test]
fn grid_point_matches_the_standalone_scenario() {
    // The standalone run, at the sweep file's own tolerances.
    let sc = Scenario::load(Path::new("scenarios/paper/hh_heading_antiphase.toml")).unwrap();
    let mut sc2 = sc.clone();
    let base = Scenario::load(Path::new(FILE)).unwrap();
    sc2.rtol = base.rtol;
    sc2.atol = base.atol;
    let setup = sc2.setup("hh").unwrap();
    let res = run(&setup.system, None, &setup.options, |_| {}).unwrap();
    let direct = Metric::Displacement(0).measure(&res, 2).unwrap();

    let sw = Sweep::load(
        Path::new(FILE),
        &[
            format!("robots.1.joint.phase={PI}:{PI}:1"),
            format!("robots.1.heading=0:{}:3", PI),
        ],
        Some("r0_displacement"),
    )
    .unwrap();
    assert_eq!(sw.len(), 3);
    let out = sw.run(|| {});
    assert_eq!(out.points.len(), 3);
    let mid = &out.points[1];
    assert_eq!(mid.values, vec![PI, PI / 2.0]);
    let m = *mid.metric.as_ref().unwrap();
    assert!(
        (m - direct).abs() <= 1e-12 * direct.abs(),
        "sweep {m} vs direct {direct}"
    );
    // The displacement is a real, sizeable motion (the paper pair moves tens of metres).
    assert!(direct > 10.0, "{direct}");
}

#[test]
fn grid_order_and_endpoints() {
    let sw = Sweep::load(
        Path::new(FILE),
        &[
            "robots.1.heading=0:1:2".into(),
            "robots.1.joint.phase=-1:1:3".into(),
        ],
        None,
    )
    .unwrap();
    let vals: Vec<Vec<f64>> = (0..sw.len()).map(|k| sw.values(k)).collect();
    assert_eq!(
        vals,
        vec![
            vec![0.0, -1.0],
            vec![0.0, 0.0],
            vec![0.0, 1.0],
            vec![1.0, -1.0],
            vec![1.0, 0.0],
            vec![1.0, 1.0],
        ]
    );
    // The file's [sweep] section supplies the metric.
    assert_eq!(sw.metric, Metric::Displacement(0));
}

#[test]
fn failed_points_are_reported_not_nan() {
    // A negative platform mass is rejected by the scenario's own validation, point by point.
    let sw = Sweep::load(
        Path::new(FILE),
        &["platform.mass=1:-1:2".into()],
        Some("platform_displacement"),
    )
    .unwrap();
    let out = sw.run(|| {});
    assert!(out.points[0].metric.as_ref().unwrap().is_finite());
    let why = out.points[1].metric.as_ref().unwrap_err();
    assert!(why.contains("mass"), "{why}");
    assert_eq!(out.failures(), 1);
    let csv = out.csv();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "platform.mass,platform_displacement,status");
    assert!(lines[1].ends_with(",ok"), "{}", lines[1]);
    assert!(lines[2].starts_with("-1e0,,\""), "{}", lines[2]);
    assert!(!csv.to_lowercase().contains("nan"));
}

#[test]
fn bad_inputs_stop_early_with_the_cause() {
    let err = |params: &[&str], metric: Option<&str>| -> String {
        let p: Vec<String> = params.iter().map(|s| s.to_string()).collect();
        Sweep::load(Path::new(FILE), &p, metric)
            .expect_err("must fail")
            .to_string()
    };
    let e = err(&["robots.5.heading=0:1:2"], None);
    assert!(
        e.contains("index 5 is out of range") && e.contains("2 entries"),
        "{e}"
    );
    let e = err(&["robots.1.joint.nonsense=0:1:2"], None);
    assert!(e.contains("nonsense"), "{e}");
    let e = err(&["robots.1.heading=0:1"], None);
    assert!(e.contains("path=lo:hi:n"), "{e}");
    let e = err(&["robots.1.heading=0:x:3"], None);
    assert!(e.contains("`x` is not a finite number"), "{e}");
    let e = err(&["robots.1.heading=0:1:0"], None);
    assert!(e.contains("at least 1"), "{e}");
    let e = err(&["robots.1.heading=0:1:2"], Some("speed"));
    assert!(e.contains("unknown metric `speed`"), "{e}");
    let e = err(&["name.x=0:1:2"], None);
    assert!(e.contains("is a value"), "{e}");
    assert!(matches!(
        Param::parse("a=1:2"),
        Err(SweepError::Param { .. })
    ));
    // A metric that does not apply stops the sweep before it runs, with its reason (it used
    // to fail every point and exit 0).
    let e = Sweep::load(
        Path::new(FILE),
        &["robots.1.heading=0:0:1".into()],
        Some("r7_displacement"),
    )
    .unwrap_err();
    assert!(matches!(e, SweepError::MetricDoesNotApply { .. }), "{e}");
    assert!(e.to_string().contains("2 robot"), "{e}");
}

#[test]
fn set_path_sets_exactly_one_key() {
    let mut doc: toml::Value = toml::from_str("a = 1.0\n[b]\nc = [1.0, {d = 2.0}]\n").unwrap();
    set_path(&mut doc, "b.c.1.d", 5.0).unwrap();
    set_path(&mut doc, "b.c.0", 7.0).unwrap();
    let want: toml::Value = toml::from_str("a = 1.0\n[b]\nc = [7.0, {d = 5.0}]\n").unwrap();
    assert_eq!(doc, want);
}

#[test]
fn set_path_keeps_integer_keys_integral() {
    // an integer key (or a new key) given a whole number stays an integer, so `max_steps`
    // can be swept; a float key stays a float
    let mut doc: toml::Value = toml::from_str(
        "n = 3
x = 1.0
",
    )
    .unwrap();
    set_path(&mut doc, "n", 7.0).unwrap();
    set_path(&mut doc, "x", 2.0).unwrap();
    set_path(&mut doc, "max_steps", 1e9).unwrap();
    set_path(&mut doc, "y", 0.5).unwrap();
    let want: toml::Value =
        toml::from_str("n = 7\nx = 2.0\nmax_steps = 1000000000\ny = 0.5\n").unwrap();
    assert_eq!(doc, want);
}

#[test]
fn cli_writes_csv_and_heatmap() {
    let dir = std::env::temp_dir().join(format!("shoal-sweep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_shoal"))
        .args([
            "sweep",
            FILE,
            "--param",
            "robots.1.joint.phase=0:3.1416:3",
            "--param",
            "robots.1.heading=0:1.5708:2",
            "--metric",
            "r0_displacement",
            "--jobs",
            "2",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "robots.1.joint.phase,robots.1.heading,r0_displacement,status"
    );
    assert_eq!(lines.len(), 1 + 6);
    for l in &lines[1..] {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f[3], "ok", "{l}");
        let v: f64 = f[2].parse().unwrap();
        assert!(v.is_finite() && v > 0.0, "{l}");
    }
    let svg = std::fs::read_to_string(dir.join("sweep.svg")).unwrap();
    assert!(svg.contains("robots.1.joint.phase") && svg.contains("r0_displacement"));
    assert!(std::fs::metadata(dir.join("sweep.png")).unwrap().len() > 1000);
    let _ = std::fs::remove_dir_all(&dir);
}

fn shoal(args: &[&str], dir: &Path, env: &[(&str, &str)]) -> (i32, String, String) {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_shoal"));
    c.args(args).arg(dir);
    for (k, v) in env {
        c.env(k, v);
    }
    let out = c.output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const GRID: [&str; 4] = [
    "--param",
    "robots.1.joint.phase=0:6.283:5",
    "--param",
    "robots.1.heading=0:3.1416:3",
];

fn shard_args(shard: &str) -> Vec<&str> {
    let mut a = vec!["sweep", FILE];
    a.extend(GRID);
    a.extend(["--shard", shard, "--out"]);
    a
}

#[test]
fn shards_merge_to_the_single_sweep_byte_for_byte() {
    let base = std::env::temp_dir().join(format!("shoal-shard-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let single = base.join("single");
    let mut a = vec!["sweep", FILE];
    a.extend(GRID);
    a.push("--out");
    let (code, _, err) = shoal(&a, &single, &[]);
    assert_eq!(code, 0, "{err}");
    for n in [1usize, 2, 4, 7, 20] {
        // 20 shards of 15 points: five shards are empty, and still merge
        let dir = base.join(format!("n{n}"));
        for i in 0..n {
            let spec = format!("{i}/{n}");
            let (code, _, err) = shoal(&shard_args(&spec), &dir, &[("SLURM_CPUS_PER_TASK", "1")]);
            assert_eq!(code, 0, "{spec}: {err}");
        }
        let (code, _, err) = shoal(&["sweep", "merge"], &dir, &[]);
        assert_eq!(code, 0, "n = {n}: {err}");
        for f in ["sweep.csv", "sweep.svg", "sweep.png"] {
            assert_eq!(
                std::fs::read(single.join(f)).unwrap(),
                std::fs::read(dir.join(f)).unwrap(),
                "{f} differs with {n} shards"
            );
        }
    }
    // idempotent: re-running a shard rewrites the same bytes, and the merge is unchanged
    let dir = base.join("n4");
    let before = std::fs::read(dir.join("part-2.csv")).unwrap();
    let (code, _, err) = shoal(&shard_args("2/4"), &dir, &[]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(before, std::fs::read(dir.join("part-2.csv")).unwrap());
    let (code, _, err) = shoal(&["sweep", "merge"], &dir, &[]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        std::fs::read(single.join("sweep.csv")).unwrap(),
        std::fs::read(dir.join("sweep.csv")).unwrap()
    );

    // a shard that died before its JSON: named, exit 1
    std::fs::remove_file(dir.join("part-1.json")).unwrap();
    let (code, _, err) = shoal(&["sweep", "merge"], &dir, &[]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("shard 1 (part-1.json absent: it did not finish)"),
        "{err}"
    );
    assert!(err.contains("--shard I/4"), "{err}");
    // two missing, one never started
    std::fs::remove_file(dir.join("part-3.csv")).unwrap();
    std::fs::remove_file(dir.join("part-3.json")).unwrap();
    let (code, _, err) = shoal(&["sweep", "merge"], &dir, &[]);
    assert_eq!(code, 1);
    assert!(
        err.contains("2 of 4 shard(s)") && err.contains("shard 3 (part-3.csv absent)"),
        "{err}"
    );
    let (code, _, err) = shoal(&shard_args("1/4"), &dir, &[]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = shoal(&shard_args("3/4"), &dir, &[]);
    assert_eq!(code, 0, "{err}");

    // a part cut off
    let p0 = dir.join("part-0.csv");
    let full = std::fs::read_to_string(&p0).unwrap();
    std::fs::write(&p0, &full[..full.len() - 10]).unwrap();
    let (code, _, err) = shoal(&["sweep", "merge"], &dir, &[]);
    assert_eq!(code, 1);
    assert!(
        err.contains("part-0.csv:") && err.contains("cut off"),
        "{err}"
    );
    // a row's values changed by hand
    std::fs::write(&p0, full.replacen("0e0,0e0", "0e0,1e0", 1)).unwrap();
    let (code, _, err) = shoal(&["sweep", "merge"], &dir, &[]);
    assert_eq!(code, 1);
    assert!(err.contains("part-0.csv:2:"), "{err}");
    std::fs::write(&p0, &full).unwrap();
    // a part of another sweep in the same folder
    let other = base.join("other");
    let mut a = vec!["sweep", FILE, "--param", "robots.1.heading=0:1:15"];
    a.extend(["--shard", "0/4", "--out"]);
    let (code, _, err) = shoal(&a, &other, &[]);
    assert_eq!(code, 0, "{err}");
    std::fs::copy(other.join("part-0.json"), dir.join("part-0.json")).unwrap();
    let (code, _, err) = shoal(&["sweep", "merge"], &dir, &[]);
    assert_eq!(code, 1);
    assert!(err.contains("belongs to another sweep"), "{err}");
    // an empty folder
    let empty = base.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let (code, _, err) = shoal(&["sweep", "merge"], &empty, &[]);
    assert_eq!(code, 1);
    assert!(err.contains("no part-*.json"), "{err}");
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn bad_shards_and_thread_counts_are_refused() {
    let dir = std::env::temp_dir().join(format!("shoal-shard-bad-{}", std::process::id()));
    for (spec, want) in [
        ("4/4", "I counts from 0"),
        ("1/0", "N must be 1 to"),
        ("x/4", "`x` is not a whole number"),
        ("3", "expected I/N"),
    ] {
        let (code, _, err) = shoal(&shard_args(spec), &dir, &[]);
        assert_eq!(code, 1, "{spec}");
        assert!(err.contains(want), "{spec}: {err}");
    }
    let (code, _, err) = shoal(&shard_args("0/2"), &dir, &[("SLURM_CPUS_PER_TASK", "lots")]);
    assert_eq!(code, 1);
    assert!(err.contains("SLURM_CPUS_PER_TASK = `lots`"), "{err}");
    assert!(
        !dir.exists(),
        "nothing is written before the inputs are checked"
    );
}

#[test]
fn last_waypoint_time_is_the_reported_time_or_says_how_many() {
    let f = Path::new("scenarios/sweeps/circle_waypoints_limits.toml");
    let at = |duration: &str| {
        let sw = Sweep::load(
            f,
            &[
                "controller.circle_gain=0.1:0.1:1".into(),
                "platform.workspace=20:20:1".into(),
                format!("duration={duration}:{duration}:1"),
            ],
            Some("last_waypoint_time"),
        )
        .unwrap();
        sw.run_points(&[0], || {}).remove(0).metric
    };
    // the standalone scenario (the same file but for its [sweep] section and 900 s)
    let sc = Scenario::load(Path::new("scenarios/limits/circle_waypoints_limited.toml")).unwrap();
    let setup = sc.setup("limited").unwrap();
    let res = run(
        &setup.system,
        setup.controller.clone(),
        &setup.options,
        |_| {},
    )
    .unwrap();
    let last = res.diagnostics.waypoints_reached.as_ref().unwrap()[2].unwrap();
    assert_eq!(at("600"), Ok(last));
    // in 300 s only the first two points are reached
    assert_eq!(at("300"), Err("2 of 3 waypoints reached".to_string()));
    let e = Sweep::load(
        Path::new(FILE),
        &["robots.1.heading=0:0:1".into()],
        Some("last_waypoint_time"),
    )
    .unwrap_err();
    assert!(matches!(e, SweepError::MetricDoesNotApply { .. }), "{e}");
    assert!(e.to_string().contains("needs waypoints"), "{e}");
}

/// A model key's unit comes from the model's descriptor (the model file's `unit`), not from
/// the key's name: `k2` of `three_link` is "N m/rad", `l1` is "m", `a1`'s amplitude "rad".
#[test]
fn a_model_keys_unit_comes_from_its_model_file() {
    let sw = shoal::sweep::Sweep::load(
        std::path::Path::new("scenarios/models/three_link_gait.toml"),
        &[
            "robots.0.params.k2=0.5:1.5:2".to_string(),
            "robots.0.prescribed.a1.amplitude=0.3:0.5:2".to_string(),
        ],
        Some("r0_displacement"),
    )
    .unwrap();
    assert_eq!(sw.params[0].unit(), "N m/rad");
    assert_eq!(sw.params[0].label(), "robots.0.params.k2 [N m/rad]");
    assert_eq!(sw.params[1].unit(), "rad");
    // the scenario's own keys keep their units
    let p = shoal::sweep::Param::parse("duration=1:2:2").unwrap();
    assert_eq!(p.unit(), "s");
}
