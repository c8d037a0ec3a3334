//! Claims about gaits in shape space (`shoal::gait`):
//!
//! 1. Stokes: for circle gaits of radius `a` about a regular shape of the three-link snake, the
//!    net displacement falls like `a^2` and `|stokes - net|` like `a^3`. Both expansions are in
//!    powers of `a` (the connection is smooth there), so the order measured between `a` and
//!    `a/2` is `k + O(a)`: over the radii 0.08 .. 0.01 the measured orders must approach 2 and 3,
//!    each pair closer than the one before, the last within 0.1.
//! 2. `bvi` is the quadrature of `-A(r) rdot`: the reconstruction's RK4 integrates it alongside
//!    (Simpson's rule, error `O(h^4)`, estimated from half the steps as `|I_N - I_N/2| / 15`); an
//!    independent periodic trapezoid rule of 8192 points (exponentially accurate for a smooth
//!    periodic integrand) must agree within twice that estimate plus rounding.
//! 3. `net_displacement` from the reconstruction is the composition read off the full run
//!    (`shoal run`'s trajectory: `g(0)^-1 g(T)` of the body frame): they differ by the run's
//!    error, at most its accepted steps times its per-step tolerance `rtol |y| + atol`, with `|y|`
//!    bounded here by 2 (the state's size over one cycle) and a factor 2 for the body frame's
//!    dependence on the state (its Lipschitz constant, `1 + l0/2 + l1/2` = 2 for unit links).
//! 4. A Fourier gait whose first harmonics make the circle gives the circle's cycle (the same
//!    values, by a different formula: rounding apart).

use std::path::Path;

use shoal::dynamics::system::{Fourier, Gait};
use shoal::gait::{self, reconstruct, ShapePath, RECONSTRUCTION_STEPS};
use shoal::geometry::Geometry;

fn circle(a: f64) -> ShapePath {
    ShapePath {
        names: vec!["a1", "a2"],
        gaits: vec![
            Gait::cosine(a, 1.0, 0.0, 0.6),
            Gait::cosine(a, 1.0, -std::f64::consts::FRAC_PI_2, -0.6),
        ],
        period: 2.0 * std::f64::consts::PI,
    }
}

#[test]
fn stokes_error_falls_like_a_cubed_while_the_displacement_falls_like_a_squared() {
    let g = Geometry::typical("three_link").unwrap();
    let radii = [0.08, 0.04, 0.02, 0.01];
    let mut nets = Vec::new();
    let mut errs = Vec::new();
    for &a in &radii {
        let c = gait::kinematic_cycle(&g, &circle(a)).unwrap();
        let s = c.stokes.unwrap();
        let n = c.net_displacement;
        nets.push(n[0].hypot(n[1]).hypot(n[2]));
        errs.push((s[0] - n[0]).hypot(s[1] - n[1]).hypot(s[2] - n[2]));
    }
    let order = |v: &[f64]| -> Vec<f64> { v.windows(2).map(|w| (w[0] / w[1]).log2()).collect() };
    let (on, oe) = (order(&nets), order(&errs));
    eprintln!(
        "radii {radii:?}\n|net| {nets:?} orders {on:?}\n|stokes - net| {errs:?} orders {oe:?}"
    );
    for (o, k) in [(&on, 2.0), (&oe, 3.0)] {
        for w in o.windows(2) {
            assert!(
                (w[1] - k).abs() < (w[0] - k).abs(),
                "orders {o:?} do not approach {k}"
            );
        }
        assert!(
            (o[o.len() - 1] - k).abs() < 0.1,
            "orders {o:?}: the last is not within 0.1 of {k}"
        );
    }
}

#[test]
fn bvi_is_the_quadrature_of_the_reconstruction() {
    let g = Geometry::typical("three_link").unwrap();
    let path = circle(0.3);
    let (_, bvi) = reconstruct(&g, &path, RECONSTRUCTION_STEPS).unwrap();
    let (_, coarse) = reconstruct(&g, &path, RECONSTRUCTION_STEPS / 2).unwrap();
    let m = 8192;
    let h = path.period / m as f64;
    let mut trap = [0.0; 3];
    for k in 0..m {
        let (r, rd) = path.at(k as f64 * h);
        let xi = g.at(&r).unwrap().body_velocity(&rd, 0.0).unwrap();
        for i in 0..3 {
            trap[i] += xi[i] * h;
        }
    }
    for i in 0..3 {
        let bound = 2.0 * (bvi[i] - coarse[i]).abs() / 15.0 + 1e-13;
        assert!(
            (bvi[i] - trap[i]).abs() <= bound,
            "bvi[{i}] = {} (RK4), {} (trapezoid); bound {bound}",
            bvi[i],
            trap[i]
        );
    }
}

#[test]
fn net_displacement_is_what_the_run_gives() {
    let out = std::env::temp_dir().join(format!("shoal-gait-test-{}", std::process::id()));
    let report = gait::gait_job(
        Path::new("scenarios/gaits/three_link_circle.toml"),
        &out,
        true,
        |_| {},
    )
    .unwrap();
    assert!(report.kinematic);
    let (rtol, atol) = report.run_tolerances;
    let bound = report.run_steps as f64 * (rtol * 2.0 + atol) * 2.0;
    let (a, b) = (report.cycle.net_displacement, report.net_displacement_run);
    for i in 0..3 {
        assert!(
            (a[i] - b[i]).abs() <= bound,
            "net[{i}] = {} (reconstruction), {} (run); bound {bound} ({} steps)",
            a[i],
            b[i],
            report.run_steps
        );
    }
    // and the displacement is not nothing: the bound is far below it
    assert!(a[0].abs() > 1e3 * bound, "net {a:?}, bound {bound}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("gait.json")).unwrap()).unwrap();
    for k in [
        "period",
        "net_displacement",
        "bvi",
        "stokes",
        "path_length",
        "efficiency",
    ] {
        assert!(!json[k].is_null(), "gait.json has no `{k}`");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_fourier_series_of_first_harmonics_is_the_cosine_gait() {
    let g = Geometry::typical("three_link").unwrap();
    let series = ShapePath {
        names: vec!["a1", "a2"],
        gaits: vec![
            Gait::series(1.0, 0.0, 0.6, Fourier::new(&[0.3], &[]).unwrap()),
            Gait::series(1.0, 0.0, -0.6, Fourier::new(&[], &[0.3]).unwrap()),
        ],
        period: 2.0 * std::f64::consts::PI,
    };
    let (a, b) = (
        gait::kinematic_cycle(&g, &circle(0.3)).unwrap(),
        gait::kinematic_cycle(&g, &series).unwrap(),
    );
    for i in 0..3 {
        let (x, y) = (a.net_displacement[i], b.net_displacement[i]);
        assert!(
            (x - y).abs() <= 1e-12 * (1.0 + x.abs()),
            "net[{i}]: {x} and {y}"
        );
    }
    assert!((a.path_length - b.path_length).abs() <= 1e-12);
}

#[test]
fn a_fourier_gaits_rate_and_acceleration_are_its_derivatives() {
    // central differences of the value and of the rate, with the error estimate of
    // tests/geometry.rs: |D(h) - D(2h)| / 3 (h^2 terms in ratio 1:4), twice it, plus rounding
    let g = Gait::series(
        1.3,
        0.2,
        0.1,
        Fourier::new(&[0.3, -0.1, 0.05], &[0.2, 0.07]).unwrap(),
    );
    for k in 0..50 {
        let t = 0.13 * k as f64;
        let d = |h: f64, f: &dyn Fn(f64) -> f64| (f(t + h) - f(t - h)) / (2.0 * h);
        for (what, f, df) in [
            (
                "rate",
                &(|t: f64| g.at(t).0) as &dyn Fn(f64) -> f64,
                g.at(t).1,
            ),
            ("acceleration", &|t: f64| g.at(t).1, g.at(t).2),
        ] {
            let h = 1e-3;
            let (d1, d2) = (d(h, f), d(2.0 * h, f));
            let bound = 2.0 * (d1 - d2).abs() / 3.0 + 8.0 * f64::EPSILON * 4.0 / h;
            assert!(
                (d1 - df).abs() <= bound,
                "t = {t}: {what} {df}, difference {d1}, bound {bound}"
            );
        }
    }
}

#[test]
fn a_gait_with_both_amplitude_and_coefficients_is_refused_by_key() {
    let text = r#"
name = "bad"
model = "three_link"
duration = 1.0
output_interval = 0.1
[platform]
kind = "fixed"
[[robots]]
prescribed = { a1 = { amplitude = 0.3, cos = [0.2], frequency = 1.0 } }
"#;
    let sc = shoal::Scenario::parse("bad.toml", text).unwrap();
    let e = sc.setup("bad.toml").unwrap_err().to_string();
    assert!(
        e.contains("robots[0].prescribed.a1") && e.contains("not both"),
        "{e}"
    );
}

/// Claim: the gradient of a gait metric from the generated kernels (the reconstruction's
/// forward sensitivity, with the connection's shape derivatives) is the metric's derivative:
/// against central differences of the metric itself, with the error estimate of
/// tests/geometry.rs (`2 |D(h) - D(2h)| / 3` plus rounding `8 eps |f| / h`) and the two
/// integrations' own difference (the sensitivity is RK4 on the differentiated equations, not
/// the derivative of RK4: they agree to the scheme's order, `O(h^4)` with `h = T / 2048`,
/// estimated as the metric's step-doubling error over `h` times the parameter's scale, which
/// is below 1e-9 here; we allow 1e-9).
#[test]
fn gait_metric_gradients_from_the_kernels_are_the_derivatives() {
    use shoal::gait::{metric_gradient, GaitParam};
    let g = Geometry::typical("three_link").unwrap();
    let make = |c: &[f64; 4]| ShapePath {
        names: vec!["a1", "a2"],
        gaits: vec![
            Gait::series(
                1.0,
                c[2],
                0.6,
                Fourier::new(&[0.3, c[0]], &[0.0, 0.05]).unwrap(),
            ),
            Gait::series(
                1.0,
                0.0,
                -0.6 + c[3],
                Fourier::new(&[0.0, 0.02], &[0.3, c[1]]).unwrap(),
            ),
        ],
        period: 2.0 * std::f64::consts::PI,
    };
    let c0 = [0.08, -0.06, 0.1, 0.05];
    let params = [
        (0, GaitParam::Cos(1)),
        (1, GaitParam::Sin(1)),
        (0, GaitParam::Phase),
        (1, GaitParam::Offset),
    ];
    for metric in ["net_x", "net_y", "net_theta", "efficiency", "path_length"] {
        let (v, grad) = metric_gradient(&g, &make(&c0), &params, metric).unwrap();
        let cycle = gait::kinematic_cycle(&g, &make(&c0)).unwrap();
        assert_eq!(
            v,
            cycle.metric(metric).unwrap(),
            "{metric}: the value is the cycle's"
        );
        for q in 0..params.len() {
            let f = |e: f64| {
                let mut c = c0;
                c[q] += e;
                gait::kinematic_cycle(&g, &make(&c))
                    .unwrap()
                    .metric(metric)
                    .unwrap()
            };
            let h = 1e-4;
            let d = |h: f64| (f(h) - f(-h)) / (2.0 * h);
            let (d1, d2) = (d(h), d(2.0 * h));
            let bound =
                2.0 * (d1 - d2).abs() / 3.0 + 8.0 * f64::EPSILON * (1.0 + v.abs()) / h + 1e-9;
            assert!(
                (grad[q] - d1).abs() <= bound,
                "{metric}, parameter {q}: {} (kernels), {d1} (differences); bound {bound}",
                grad[q]
            );
        }
    }
}
