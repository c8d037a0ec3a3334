//! The three-link robot of `model/three_link.toml`, written only in `model/`, run through the
//! generic runtime and compared with an independent full-coordinate Lagrange-multiplier
//! simulation (`tests/oracle/chain.rs`: link kinematics and nalgebra, no generated kernel).
//!
//! Claim: over 8 periods of the gait (8 x 2 pi s) the coordinates agree to 1e-7. The bound:
//! the runtime integrates at rtol 1e-12 and the oracle with RK4 at h = 2 pi / 8000, whose global error
//! scales as h^4; halving h changes the oracle's final coordinates by less than 1e-9 here (see
//! `oracle_step_is_converged`), so two correct solutions differ by far less than 1e-7, while a
//! wrong term in the dynamics (a missing coupling, a wrong inertia) moves them by 1e-3 or more
//! within a period. Momentum (free platform) and energy (passive joints) are checked too.

#[path = "oracle/chain.rs"]
mod chain;

use chain::{CJoint, CLink, CRobot, Chain};
use shoal::dynamics::driver::{run, RunOptions};
use shoal::dynamics::integrator::Tolerances;
use shoal::dynamics::system::{Gait, Platform, Robot, System};
use std::f64::consts::PI;

const T_END: f64 = 8.0 * 2.0 * PI;
/// 8000 RK4 steps per period, 16 samples per period.
const H: f64 = 2.0 * PI / 8000.0;
const SAMPLE: f64 = PI / 8.0;

fn model() -> &'static dyn shoal::model::Model {
    shoal::model::find("three_link").expect("model/three_link.toml has a [runtime]")
}

fn links(r: &Robot) -> Vec<CLink> {
    (0..3)
        .map(|i| CLink {
            m: r.param(&format!("m{i}")).unwrap(),
            l: r.param(&format!("l{i}")).unwrap(),
            j: r.param(&format!("J{i}")).unwrap(),
        })
        .collect()
}

fn joints(r: &Robot) -> Vec<CJoint> {
    (1..3)
        .map(|j| {
            let d = r.descriptor();
            match r
                .prescribed
                .iter()
                .find(|p| d.coordinates[p.coordinate].name == format!("a{j}"))
            {
                Some(p) => CJoint::Prescribed(p.gait.amplitude, p.gait.frequency, p.gait.phase),
                None => CJoint::Spring {
                    k: r.param(&format!("k{j}")).unwrap(),
                    c: r.param(&format!("c{j}")).unwrap(),
                },
            }
        })
        .collect()
}

fn opts(duration: f64) -> RunOptions {
    RunOptions {
        duration,
        output_interval: SAMPLE,
        method: shoal::dynamics::integrator::Method::default_for(1e-12),
        tol: Tolerances {
            rtol: 1e-12,
            atol: 1e-14,
            ..Tolerances::default()
        },
        transient: 0.0,
        budget: Default::default(),
        control_period: None,
    }
}

/// Run both over 8 periods and return the worst coordinate deviation.
fn compare(platform: Platform, robots: Vec<Robot>) -> (f64, shoal::dynamics::driver::RunResult) {
    compare_for(platform, robots, T_END)
}

/// Run both for `t_end` and return the worst coordinate deviation.
fn compare_for(
    platform: Platform,
    robots: Vec<Robot>,
    t_end: f64,
) -> (f64, shoal::dynamics::driver::RunResult) {
    let chain = Chain {
        robots: robots
            .iter()
            .map(|r| CRobot {
                links: links(r),
                joints: joints(r),
            })
            .collect(),
        platform_mass: match platform {
            Platform::Free { mass } => Some(mass),
            _ => None,
        },
    };
    let sys = System::new(platform, robots);
    let res = run(&sys, None, &opts(t_end), |_| {}).expect("kernels run");
    // the oracle starts from the same configuration, at rest (all the robots start at rest)
    let mut y0 = sys.initial_state();
    sys.apply_prescribed(0.0, &mut y0);
    let mut q0 = vec![0.0; chain.n()];
    let mut qd0 = vec![0.0; chain.n()];
    for i in 0..sys.robots.len() {
        let o = sys.offset(i);
        let co = 2 + 5 * i;
        q0[co..co + 5].copy_from_slice(&y0[o..o + 5]);
        // every gait below starts at rest (phase 0 or pi: rate 0), so the whole body does
        qd0[co + 3] = y0[o + 5 + 1];
    }
    let every = (SAMPLE / H).round() as usize;
    let ora = chain.simulate(q0, qd0, t_end, H, every);
    assert_eq!(res.samples.len(), ora.len());
    let mut worst: f64 = 0.0;
    for (s, (t, q, _)) in res.samples.iter().zip(&ora) {
        assert!((s.t - t).abs() < 1e-9);
        if chain.platform_mass.is_some() {
            worst = worst.max((s.y[0] - q[0]).abs()).max((s.y[1] - q[1]).abs());
        }
        for i in 0..sys.robots.len() {
            let o = sys.offset(i);
            let co = 2 + 5 * i;
            for j in 0..5 {
                let e = (s.y[o + j] - q[co + j]).abs();
                assert!(
                    e <= 1e-7,
                    "t = {t}: robot {i} coordinate {j}: kernels {} vs oracle {} (err {e:e})",
                    s.y[o + j],
                    q[co + j]
                );
                worst = worst.max(e);
            }
        }
    }
    assert!(res.diagnostics.max_constraint_residual <= 1e-9);
    (worst, res)
}

fn robot(x: f64, y: f64, a1: f64, a2: f64) -> Robot {
    let mut r = Robot::new(model()).unwrap();
    r.set_initial("x", x).unwrap();
    r.set_initial("y", y).unwrap();
    r.set_initial("a1", a1).unwrap();
    r.set_initial("a2", a2).unwrap();
    r
}

#[test]
fn passive_release_matches_oracle_and_conserves_energy() {
    let (w, res) = compare(Platform::Fixed, vec![robot(0.0, 0.0, 0.6, -0.4)]);
    eprintln!("three-link spring release: worst deviation {w:e}");
    let drift = res.diagnostics.max_energy_drift_rel.expect("passive run");
    assert!(drift <= 1e-8, "energy drift {drift:e}");
    // the joints swing through 0 (a1 starts at 0.6)
    assert!(res.samples.iter().any(|s| s.y[4 + 3] < -0.1));
}

#[test]
fn gait_on_one_joint_matches_oracle() {
    let mut r = robot(0.0, 0.0, 0.0, 0.3);
    r.prescribe(
        "a1",
        Gait {
            amplitude: 0.5,
            frequency: 1.0,
            phase: 0.0,
            offset: 0.0,
            fourier: None,
        },
    )
    .unwrap();
    let (w, res) = compare(Platform::Fixed, vec![r]);
    eprintln!("three-link gait: worst deviation {w:e}");
    let (a, b) = (&res.samples[0].y, &res.samples.last().unwrap().y);
    assert!(
        (b[4] - a[4]).hypot(b[5] - a[5]) > 0.1,
        "the gait propels it"
    );
}

#[test]
fn gait_on_the_other_joint_matches_oracle() {
    // a2 is not a velocity of the runtime chart (v, a1dot): the mode solves with a border row
    let mut r = robot(0.0, 0.0, 0.3, 0.0);
    r.prescribe(
        "a2",
        Gait {
            amplitude: 0.5,
            frequency: 1.0,
            phase: 0.0,
            offset: 0.0,
            fourier: None,
        },
    )
    .unwrap();
    let (w, res) = compare(Platform::Fixed, vec![r]);
    eprintln!("three-link gait on a2: worst deviation {w:e}");
    let (a, b) = (&res.samples[0].y, &res.samples.last().unwrap().y);
    assert!(
        (b[4] - a[4]).hypot(b[5] - a[5]) > 0.1,
        "the gait propels it"
    );
    // the prescribed joint follows its gait at every sample
    for s in &res.samples {
        let want = 0.5 * s.t.cos();
        assert!((s.y[4 + 4] - want).abs() <= 1e-12, "a2 at t = {}", s.t);
    }
}

#[test]
fn both_joints_prescribed_match_oracle_before_the_singular_shape() {
    // The kinematic snake: both joints prescribed leave no dynamic freedom but the forward
    // speed, fixed by the wheels. It is singular where the three axles meet (for equal links,
    // a1 = a2); with a1 = 0.5 cos t and a2 = -0.5 cos t that is t = pi/2, so compare before.
    let mut r = robot(0.0, 0.0, 0.0, 0.0);
    for (j, phase) in [("a1", 0.0), ("a2", PI)] {
        r.prescribe(
            j,
            Gait {
                amplitude: 0.5,
                frequency: 1.0,
                phase,
                offset: 0.0,
                fourier: None,
            },
        )
        .unwrap();
    }
    let (w, res) = compare_for(Platform::Fixed, vec![r], 3.0 * SAMPLE);
    eprintln!("three-link, both joints prescribed, to t = 3 pi / 8: worst deviation {w:e}");
    let (a, b) = (&res.samples[0].y, &res.samples.last().unwrap().y);
    assert!((b[4] - a[4]).hypot(b[5] - a[5]) > 1e-3, "it moves");
}

#[test]
fn school_of_two_on_free_platform_matches_oracle_and_conserves_momentum() {
    let mut r1 = robot(0.0, 1.5, 0.0, 0.3);
    r1.prescribe(
        "a1",
        Gait {
            amplitude: 0.5,
            frequency: 1.0,
            phase: 0.0,
            offset: 0.0,
            fourier: None,
        },
    )
    .unwrap();
    let r2 = robot(0.0, -1.5, 0.5, -0.5);
    let (w, res) = compare(Platform::Free { mass: 1.0 }, vec![r1, r2]);
    eprintln!("three-link school of two: worst deviation {w:e}");
    let m = res.diagnostics.max_momentum_error.expect("free platform");
    assert!(m <= 1e-9, "momentum error {m:e}");
    let last = res.samples.last().unwrap();
    assert!(last.y[0].hypot(last.y[1]) > 1e-3, "the platform moves");
}

#[test]
fn oracle_step_is_converged() {
    // the oracle's own error: RK4 at h and h/2 agree far inside the 1e-7 bound
    let chain = Chain {
        robots: vec![CRobot {
            links: links(&robot(0.0, 0.0, 0.0, 0.0)),
            joints: vec![
                CJoint::Spring { k: 1.0, c: 0.0 },
                CJoint::Spring { k: 1.0, c: 0.0 },
            ],
        }],
        platform_mass: Some(1.0),
    };
    let q0 = vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.6, -0.4];
    let q0c = q0.clone();
    let t = 2.0 * PI;
    let a = chain.simulate(q0.clone(), vec![0.0; 7], t, H, 8000);
    let b = chain.simulate(q0, vec![0.0; 7], t, H / 2.0, 16000);
    assert_eq!((a.len(), b.len()), (2, 2), "the final state is sampled");
    assert!((a[1].0 - t).abs() < 1e-9 && (b[1].0 - t).abs() < 1e-9);
    let (qa, qb) = (&a[1].1, &b[1].1);
    assert!(
        qa.iter().zip(&q0c).any(|(x, y)| (x - y).abs() > 1e-2),
        "the robot moved"
    );
    let d = qa
        .iter()
        .zip(qb)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    eprintln!("oracle h vs h/2 over one period: {d:e}");
    assert!(d <= 1e-9, "{d:e}");
}

#[test]
fn chart_velocities_start_consistent_with_a_prescribed_joint_outside_the_chart() {
    // a2 starts moving (phase pi/2: rate -0.5 rad/s) while the user gives v = 0.2, a1dot = 0:
    // the runtime corrects the chart velocities (least squares) so that the reconstructed a2dot
    // equals the gait's rate, to roundoff.
    let mut r = robot(0.0, 0.0, 0.3, 0.0);
    r.set_initial("v", 0.2).unwrap();
    r.prescribe(
        "a2",
        Gait {
            amplitude: 0.5,
            frequency: 1.0,
            phase: PI / 2.0,
            offset: 0.0,
            fourier: None,
        },
    )
    .unwrap();
    let sys = System::new(Platform::Fixed, vec![r]);
    let mut y = sys.initial_state();
    sys.apply_prescribed(0.0, &mut y);
    let notes = sys.make_consistent(0.0, &mut y);
    assert!(
        notes
            .iter()
            .any(|n| n.contains("so that the chart velocities agree with the gait of `a2`")),
        "the correction is reported: {notes:?}"
    );
    let s = sys.robot_state(0.0, &y, 0);
    let (qd, _) = sys.robot_rates_given(&s, 0, [0.0; 2], [0.0; 2]);
    assert!((qd[4] + 0.5).abs() <= 1e-12, "a2dot = {}", qd[4]);
    assert!(
        s.u()[0] != 0.2 || s.u()[1] != 0.0,
        "something was corrected"
    );
    let res = run(&sys, None, &opts(2.0), |_| {}).expect("runs");
    assert!(res.diagnostics.max_constraint_residual <= 1e-9);
    assert_eq!(res.notes, notes, "the run carries the same notes");
}

/// Both joints prescribed: the snake `a1 = 0.5 cos t`, `a2 = 0.5 cos(t + phase)`. With equal
/// links the constraints do not fix the forward speed where `a1 = a2` (the wheel axles'
/// geometry is symmetric there), so a run that starts or arrives there must say so.
fn snake(phase: f64) -> System {
    let mut r = robot(0.0, 0.0, 0.0, 0.0);
    for (c, ph) in [("a1", 0.0), ("a2", phase)] {
        let g = Gait {
            amplitude: 0.5,
            frequency: 1.0,
            phase: ph,
            offset: 0.0,
            fourier: None,
        };
        r.prescribe(c, g).unwrap();
    }
    System::try_new(Platform::Fixed, vec![r]).unwrap()
}

/// Claim: in phase (`a1 = a2` at t = 0) the run refuses to start and names the shape; with a
/// phase of 1 rad it stops where `a1 = a2` first holds, `t* = pi - 1/2`, naming it. The bound
/// on the stopping time: the run stops once `System::mode_regularity` (smooth, zero at `t*`)
/// falls below `SINGULAR_RATIO`, so to first order `|t - t*| <= SINGULAR_RATIO / |r'(t*)|`,
/// with `r'` measured here by a central difference; we allow twice that for the linearization.
#[test]
fn a_singular_shape_is_named_at_the_start_and_where_it_is_reached() {
    use shoal::dynamics::driver::{SimError, SINGULAR_RATIO};
    let sys = snake(0.0);
    match run(&sys, None, &opts(1.0), |_| {}) {
        Err(SimError::SingularShape {
            t,
            regularity,
            shape,
            prescribed,
            ..
        }) => {
            assert_eq!(t, 0.0);
            assert!(regularity < SINGULAR_RATIO, "{regularity}");
            assert_eq!(prescribed, "a1, a2");
            let a: Vec<f64> = shape.iter().map(|(_, v)| *v).collect();
            assert_eq!(shape[0].0, "a1");
            assert_eq!(a, vec![0.5, 0.5]);
        }
        other => panic!("expected a singular shape at t = 0, got {other:?}"),
    }
    let sys = snake(1.0);
    let t_star = PI - 0.5;
    let y0 = sys.initial_state();
    let h = 1e-4;
    let slope = (sys.mode_regularity(t_star + h, &y0, 0).unwrap()
        - sys.mode_regularity(t_star - h, &y0, 0).unwrap())
    .abs()
        / (2.0 * h);
    assert!(slope > 0.0);
    match run(&sys, None, &opts(10.0), |_| {}) {
        Err(e @ SimError::SingularShape { t, .. }) => {
            let bound = 2.0 * SINGULAR_RATIO / slope;
            assert!(
                (t - t_star).abs() <= bound,
                "stopped at t = {t}, t* = {t_star}, bound {bound:e}: {e}"
            );
            assert!(e.to_string().contains("singular shape"), "{e}");
        }
        other => panic!("expected a singular shape near t = {t_star}, got {other:?}"),
    }
}
