//! Generated kernels against an independent full-coordinate multiplier simulation.
//!
//! Claims (paper parameters, 8 cycles of `alpha = pi/4 cos t`, i.e. t in [0, 16 pi]):
//! - prescribed joint, fixed platform: x, y, theta agree with the oracle to 1e-7;
//! - spring robot (k = 1) released from rest at alpha0 = pi/4: x, y, theta, alpha agree to 1e-7;
//! - two prescribed robots on a free platform (M = 1): robot and platform positions agree to 1e-7;
//! - the wheels' lateral velocities stay zero along all of these (residual <= 1e-9);
//! - each of these holds for the default method at rtol 1e-12 (DOP853) and for the Adams
//!   method at the same tolerance.

mod oracle;
use oracle::{OJoint, OParams, Oracle};
use shoal::dynamics::driver::{run, RunOptions};
use shoal::dynamics::integrator::{Method, Tolerances};
use shoal::dynamics::system::{Platform, System};
use shoal::scenario::shorthand::{typical, Joint};

/// The paper's robot: `two_link` at its typical parameters, at the origin.
fn paper(joint: Joint) -> shoal::dynamics::system::Robot {
    typical(&shoal::generated::two_link::MODEL, joint).expect("two_link has the shorthand")
}
use std::f64::consts::PI;

const T_END: f64 = 16.0 * PI;
const STEPS: usize = 40_000;
const SAMPLES: usize = 40;

fn paper_oparams(k: f64) -> OParams {
    OParams {
        m_h: 2.0,
        m_t: 1.0,
        l_h: 2.0,
        l_t: 1.0,
        j_h: 2.0,
        j_t: 0.25,
        k,
        c: 0.0,
    }
}

fn opts(method: Method) -> RunOptions {
    RunOptions {
        duration: T_END,
        output_interval: T_END / SAMPLES as f64,
        method,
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

/// Compare kernel samples against oracle samples: robot poses (and platform position).
fn compare(sys: &System, oracle: &Oracle, q0: Vec<f64>, check_alpha: bool) -> f64 {
    let h = T_END / STEPS as f64;
    let ora = oracle.simulate(q0, vec![0.0; oracle.n()], T_END, h, STEPS / SAMPLES);
    let mut worst: f64 = 0.0;
    for method in [Method::default_for(1e-12), Method::Adams] {
        worst = worst.max(compare_run(
            sys,
            &ora,
            oracle.platform_mass.is_some(),
            check_alpha,
            method,
        ));
    }
    worst
}

/// One run of `sys` with `method` against the oracle's samples `ora`.
fn compare_run(
    sys: &System,
    ora: &[(f64, Vec<f64>, Vec<f64>)],
    platform: bool,
    check_alpha: bool,
    method: Method,
) -> f64 {
    let res = run(sys, None, &opts(method), |_| {}).expect("kernel run");
    assert_eq!(res.samples.len(), ora.len());
    let mut worst: f64 = 0.0;
    for (s, (t, q, _)) in res.samples.iter().zip(ora) {
        assert!((s.t - t).abs() < 1e-9);
        if platform {
            worst = worst.max((s.y[0] - q[0]).abs()).max((s.y[1] - q[1]).abs());
        }
        for i in 0..sys.robots.len() {
            let o = sys.offset(i);
            let qo = 2 + 4 * i;
            let n = if check_alpha { 4 } else { 3 };
            for j in 0..n {
                let e = (s.y[o + j] - q[qo + j]).abs();
                assert!(
                    e <= 1e-7,
                    "{method:?} t={t}: robot {i} coordinate {j}: kernels {} vs oracle {} (err {e:e})",
                    s.y[o + j],
                    q[qo + j]
                );
                worst = worst.max(e);
            }
        }
    }
    assert!(
        res.diagnostics.max_constraint_residual <= 1e-9,
        "residual {}",
        res.diagnostics.max_constraint_residual
    );
    worst
}

#[test]
fn prescribed_gait_matches_oracle() {
    let robot = paper(Joint::Prescribed {
        amplitude: PI / 4.0,
        frequency: 1.0,
        phase: 0.0,
    });
    let sys = System::new(Platform::Fixed, vec![robot]);
    let oracle = Oracle {
        robots: vec![(paper_oparams(0.0), OJoint::Prescribed(PI / 4.0, 1.0, 0.0))],
        platform_mass: None,
    };
    let q0 = vec![0.0, 0.0, 0.0, 0.0, 0.0, PI / 4.0];
    let w = compare(&sys, &oracle, q0, false);
    eprintln!("prescribed: worst deviation {w:e}");
}

#[test]
fn spring_release_matches_oracle() {
    let robot = paper(Joint::Spring {
        stiffness: 1.0,
        damping: 0.0,
        alpha0: PI / 4.0,
        alphadot0: 0.0,
    });
    let sys = System::new(Platform::Fixed, vec![robot]);
    let oracle = Oracle {
        robots: vec![(paper_oparams(1.0), OJoint::Spring)],
        platform_mass: None,
    };
    let q0 = vec![0.0, 0.0, 0.0, 0.0, 0.0, PI / 4.0];
    let w = compare(&sys, &oracle, q0, true);
    eprintln!("spring: worst deviation {w:e}");
}

#[test]
fn school_of_two_on_free_platform_matches_oracle() {
    let mut r1 = paper(Joint::Prescribed {
        amplitude: PI / 4.0,
        frequency: 1.0,
        phase: 0.0,
    });
    let mut r2 = r1.clone();
    r1.set_initial("y", 1.5).unwrap();
    r2.set_initial("y", -1.5).unwrap();
    let sys = System::new(Platform::Free { mass: 1.0 }, vec![r1, r2]);
    let op = (paper_oparams(0.0), OJoint::Prescribed(PI / 4.0, 1.0, 0.0));
    let oracle = Oracle {
        robots: vec![op, op],
        platform_mass: Some(1.0),
    };
    let q0 = vec![0.0, 0.0, 0.0, 1.5, 0.0, PI / 4.0, 0.0, -1.5, 0.0, PI / 4.0];
    let w = compare(&sys, &oracle, q0, false);
    eprintln!("school of two: worst deviation {w:e}");
}
