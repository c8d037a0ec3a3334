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
//!   heatmap as SVG and PNG.

use shoal::scenario::Scenario;
use shoal::sim::run;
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
