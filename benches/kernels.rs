//! Criterion benches: every generated kernel, one integrator step, each paper scenario end to
//! end, and the hand-coded closed form of `pdot` beside the generated one.
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use shoal::dynamics::integrator::{Dopri5, Tolerances};
use shoal::dynamics::system::{Platform, System};
use shoal::generated::two_link as tl;
use shoal::scenario::shorthand::{typical, Joint};

/// The paper's robot: `two_link` at its typical parameters, at the origin.
fn paper(joint: Joint) -> shoal::dynamics::system::Robot {
    typical(&shoal::generated::two_link::MODEL, joint).expect("two_link has the shorthand")
}
use shoal::scenario::Scenario;

fn kernels(c: &mut Criterion) {
    let p = tl::Params::TYPICAL;
    let (x, y, theta, alpha, alphadot, v) = (0.1, 0.2, 0.3, 0.7, 0.4, 0.9);
    let mut g = c.benchmark_group("kernel");
    g.bench_function("paper_pdot (generated)", |b| {
        b.iter(|| {
            tl::paper_pdot(
                black_box(&p),
                black_box(&tl::PaperPdotIn {
                    x,
                    y,
                    theta,
                    alpha,
                    alphadot,
                    p: 1.3,
                }),
            )
        })
    });
    g.bench_function("pdot (hand-coded closed form)", |b| {
        b.iter(|| {
            shoal::handcoded::pdot(
                black_box(&p),
                black_box(alpha),
                black_box(alphadot),
                black_box(1.3),
            )
        })
    });
    g.bench_function("paper_pdot_only (generated)", |b| {
        b.iter(|| {
            tl::paper_pdot_only(
                black_box(&p),
                black_box(&tl::PaperPdotOnlyIn {
                    x,
                    y,
                    theta,
                    alpha,
                    alphadot,
                    p: 1.3,
                }),
            )
        })
    });
    g.bench_function("pdot + reconstruction (hand-coded closed form)", |b| {
        b.iter(|| {
            shoal::handcoded::pdot_reconstruction(
                black_box(&p),
                black_box(theta),
                black_box(alpha),
                black_box(alphadot),
                black_box(1.3),
            )
        })
    });
    g.bench_function("paper_momentum", |b| {
        b.iter(|| {
            tl::paper_momentum(
                black_box(&p),
                black_box(&tl::PaperMomentumIn {
                    x,
                    y,
                    theta,
                    alpha,
                    xdot: 0.1,
                    ydot: 0.2,
                    thetadot: 0.3,
                    alphadot,
                }),
            )
        })
    });
    let s = tl::RegularSpringIn {
        x,
        y,
        theta,
        alpha,
        alphadot,
        v,
        Xdot: 0.1,
        Ydot: -0.2,
        Xddot: 0.3,
        Yddot: 0.1,
    };
    g.bench_function("regular_spring", |b| {
        b.iter(|| tl::regular_spring(black_box(&p), black_box(&s)))
    });
    g.bench_function("regular_prescribed", |b| {
        b.iter(|| {
            tl::regular_prescribed(
                black_box(&p),
                black_box(&tl::RegularPrescribedIn {
                    x,
                    y,
                    theta,
                    alpha,
                    alphadot,
                    v,
                    alphaddot: -0.5,
                    Xdot: 0.1,
                    Ydot: -0.2,
                    Xddot: 0.3,
                    Yddot: 0.1,
                }),
            )
        })
    });
    g.bench_function("appell_spring", |b| {
        b.iter(|| {
            tl::appell_spring(
                black_box(&p),
                black_box(&tl::AppellSpringIn {
                    x,
                    y,
                    theta,
                    alpha,
                    alphadot,
                    v,
                    Xddot: 0.3,
                    Yddot: 0.1,
                }),
            )
        })
    });
    g.bench_function("heading", |b| {
        b.iter(|| {
            tl::heading(
                black_box(&p),
                black_box(&tl::HeadingIn {
                    x,
                    y,
                    theta,
                    alpha,
                    alphadot,
                    v,
                }),
            )
        })
    });
    g.bench_function("coupling_spring", |b| {
        b.iter(|| {
            tl::coupling_spring(
                black_box(&p),
                black_box(&tl::CouplingSpringIn {
                    x,
                    y,
                    theta,
                    alpha,
                    alphadot,
                    v,
                    Xdot: 0.1,
                    Ydot: -0.2,
                }),
            )
        })
    });
    g.bench_function("coupling_prescribed", |b| {
        b.iter(|| {
            tl::coupling_prescribed(
                black_box(&p),
                black_box(&tl::CouplingPrescribedIn {
                    x,
                    y,
                    theta,
                    alpha,
                    alphadot,
                    v,
                    alphaddot: -0.5,
                    Xdot: 0.1,
                    Ydot: -0.2,
                }),
            )
        })
    });
    g.bench_function("energy", |b| {
        b.iter(|| {
            tl::energy(
                black_box(&p),
                black_box(&tl::EnergyIn {
                    x,
                    y,
                    theta,
                    alpha,
                    xdot: 0.1,
                    ydot: 0.2,
                    thetadot: 0.3,
                    alphadot,
                    Xdot: 0.1,
                    Ydot: 0.2,
                }),
            )
        })
    });
    g.bench_function("residuals", |b| {
        b.iter(|| {
            tl::residuals(
                black_box(&p),
                black_box(&tl::ResidualsIn {
                    x,
                    y,
                    theta,
                    alpha,
                    xdot: 0.1,
                    ydot: 0.2,
                    thetadot: 0.3,
                    alphadot,
                }),
            )
        })
    });
    g.finish();
}

fn step(c: &mut Criterion) {
    let robot = paper(Joint::Prescribed {
        amplitude: std::f64::consts::FRAC_PI_4,
        frequency: 1.0,
        phase: 0.0,
    });
    let sys = System::new(Platform::Free { mass: 1.0 }, vec![robot.clone(), robot]);
    c.bench_function("one Dopri5 step, school of two", |b| {
        b.iter(|| {
            let mut it = Dopri5::new(0.0, sys.initial_state(), Tolerances::default());
            let mut f = |t: f64,
                         y: &[f64],
                         dy: &mut [f64]|
             -> Result<(), shoal::dynamics::common::RhsError> {
                sys.rhs(t, y, dy, [0.0; 2]);
                Ok(())
            };
            it.step(&mut f, 1.0).unwrap()
        })
    });
}

fn scenarios(c: &mut Criterion) {
    let mut g = c.benchmark_group("scenario");
    g.sample_size(10);
    let mut files: Vec<_> = std::fs::read_dir("scenarios/paper")
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    files.sort();
    for f in files {
        let sc = Scenario::load(&f).unwrap();
        let setup = sc.setup(&f.display().to_string()).unwrap();
        g.bench_function(sc.name.clone(), |b| {
            b.iter(|| {
                shoal::dynamics::driver::run(
                    &setup.system,
                    setup.controller.clone(),
                    &setup.options,
                    |_| {},
                )
                .unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, kernels, step, scenarios);
criterion_main!(benches);
