//! Criterion benches of gait design: the connection and the curvature of `three_link` over a
//! 201 x 201 shape grid (`shoal geometry --grid`), one gait cycle (the reconstruction, Stokes'
//! estimate and the path length: what an optimizer's step costs), and a two-harmonic gait
//! optimization (two keys, two starts on rayon): Nelder-Mead, and L-BFGS with the gradient from
//! the generated kernels.
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use shoal::dynamics::system::{Fourier, Gait};
use shoal::gait::{kinematic_cycle, ShapePath};
use shoal::geometry::{Axis, Geometry, Grid};
use shoal::optimize::{optimize, Method, Problem};

fn geometry(c: &mut Criterion) {
    let g = Geometry::typical("three_link").unwrap();
    let axes = [
        Axis {
            lo: -2.5,
            hi: 2.5,
            n: 201,
        },
        Axis {
            lo: -2.5,
            hi: 2.5,
            n: 201,
        },
    ];
    let mut grp = c.benchmark_group("gait_design");
    grp.sample_size(20);
    grp.bench_function("three_link connection + curvature, 201 x 201 grid", |b| {
        b.iter(|| Grid::new(black_box(&g), black_box(&axes)).unwrap())
    });
    let path = ShapePath {
        names: vec!["a1", "a2"],
        gaits: vec![
            Gait::series(
                1.0,
                0.0,
                0.6,
                Fourier::new(&[0.3, 0.08], &[0.0, 0.0]).unwrap(),
            ),
            Gait::series(
                1.0,
                0.0,
                -0.6,
                Fourier::new(&[0.0, 0.0], &[0.3, -0.08]).unwrap(),
            ),
        ],
        period: 2.0 * std::f64::consts::PI,
    };
    grp.bench_function(
        "one three_link gait cycle (reconstruction, Stokes, length)",
        |b| b.iter(|| kinematic_cycle(black_box(&g), black_box(&path)).unwrap()),
    );
    let p = Problem::load(
        std::path::Path::new("scenarios/gaits/three_link_fourier.toml"),
        &[
            "robots.0.prescribed.a1.cos.1=-0.15:0.15".to_string(),
            "robots.0.prescribed.a2.sin.1=-0.15:0.15".to_string(),
        ],
        "efficiency",
        true,
    )
    .unwrap();
    grp.sample_size(10);
    grp.bench_function(
        "two-harmonic three_link gait optimization (Nelder-Mead, 2 starts)",
        |b| b.iter(|| optimize(black_box(&p), Method::NelderMead, 2, 200, || {}).unwrap()),
    );
    grp.bench_function(
        "two-harmonic three_link gait optimization (L-BFGS, kernel gradients, 2 starts)",
        |b| b.iter(|| optimize(black_box(&p), Method::Lbfgs, 2, 200, || {}).unwrap()),
    );
    grp.finish();
}

criterion_group!(benches, geometry);
criterion_main!(benches);
