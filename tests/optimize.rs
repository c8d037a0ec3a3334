//! Claims about `shoal::optimize`:
//!
//! 1. On a one-key problem it finds at least the best point of a fine sweep over the same
//!    bounds: the second cosine coefficient of the three-link snake's joint 1, maximizing the
//!    gait's efficiency (a kinematic cycle). The sweep's best value is a lower bound; the
//!    optimizer must reach it, less the objective's own error (its cycle's step-doubling
//!    estimate, below 1e-12 here) — we allow 1e-12.
//! 2. The value it reports is what an evaluation at its point gives, bit for bit (the same
//!    deterministic computation), and for a run metric, what `shoal run` gives there.
//! 3. Bounds are respected.

use shoal::optimize::{optimize, Method, Problem};

const FILE: &str = "scenarios/gaits/three_link_fourier.toml";
const KEY: &str = "robots.0.prescribed.a1.cos.1";

#[test]
fn one_key_optimum_is_at_least_the_best_of_a_fine_sweep() {
    let (lo, hi) = (-0.2, 0.2);
    let p = Problem::load(
        std::path::Path::new(FILE),
        &[format!("{KEY}={lo}:{hi}")],
        "efficiency",
        true,
    )
    .unwrap();
    let n = 201;
    let best_sweep = (0..n)
        .map(|k| {
            p.value(&[lo + (hi - lo) * k as f64 / (n - 1) as f64])
                .unwrap()
        })
        .fold(f64::NEG_INFINITY, f64::max);
    for method in [Method::NelderMead, Method::Lbfgs] {
        let opt = optimize(&p, method, 2, 200, || {}).unwrap();
        let b = &opt.runs[opt.best];
        assert!(
            b.value >= best_sweep - 1e-12,
            "{method:?}: {} at {:?}, the sweep's best {best_sweep}",
            b.value,
            b.point
        );
        assert!(
            b.point[0] >= lo && b.point[0] <= hi,
            "{:?} outside the bounds",
            b.point
        );
        assert_eq!(
            b.value,
            p.value(&b.point).unwrap(),
            "the reported value is not the point's"
        );
        let json = opt.json();
        for k in ["point", "value", "iterations", "evaluations", "converged"] {
            assert!(!json[k].is_null(), "optimum.json has no `{k}`");
        }
        assert_eq!(json["point"][KEY], b.point[0]);
    }
}

#[test]
fn a_run_metric_reports_what_the_run_gives_at_its_point() {
    // robot 1's joint phase in the help-or-hinder pair, robot 0's displacement, a few iterations
    let file = "scenarios/sweeps/help_or_hinder.toml";
    let p = Problem::load(
        std::path::Path::new(file),
        &["robots.1.joint.phase=0:6.283".to_string()],
        "r0_displacement",
        true,
    )
    .unwrap();
    let opt = optimize(&p, Method::NelderMead, 1, 4, || {}).unwrap();
    let b = &opt.runs[opt.best];
    let sc = p.scenario_at(&b.point).unwrap();
    let setup = sc.setup(file).unwrap();
    let res = shoal::run(
        &setup.system,
        setup.controller.clone(),
        &setup.options,
        |_| {},
    )
    .unwrap();
    let v = shoal::Metric::Displacement(0).measure(&res, 2).unwrap();
    assert_eq!(b.value, v);
    // and L-BFGS refuses an objective that needs a run
    let e = optimize(&p, Method::Lbfgs, 1, 4, || {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("nelder-mead"), "{e}");
}
