//! Property tests over random schools (proptest): 1 to 5 two-link robots with random links,
//! positions, headings and joints (a prescribed gait or a passive spring) on a free platform of
//! random mass, run for two gait periods at rtol 1e-11.
//!
//! Claims, for every case:
//! - total linear momentum is conserved (it starts at 0) to 1e-8 kg m/s;
//! - the wheels' lateral velocities stay 0 to 1e-10 m/s (the reconstruction satisfies the
//!   constraints identically; only roundoff remains);
//! - with every joint passive and undamped, energy is conserved to 1e-8 relative;
//! - the generated kernels agree with the in-suite multiplier oracle (`tests/oracle/mod.rs`, no
//!   generated code) to 1e-6 in every coordinate.
//!
//! The bounds: the integrator's per-step error is rtol = 1e-11 relative, accumulated over a few
//! thousand steps of O(1) states, so momentum and energy errors stay near 1e-9 and below the
//! 1e-8 bounds; the oracle is RK4 at h = 2 pi / 4000, whose own error each case measures by
//! halving h (asserted below 1e-7), so two correct solutions differ by at most about 1e-7, and
//! 1e-6 leaves a factor 10 while a wrong term moves them by 1e-3 or more within a period.
//!
//! Six cases from a fixed seed by default; `SHOAL_PROPTEST_CASES=200` runs more and
//! `SHOAL_PROPTEST_SEED=N` picks other ones.

mod oracle;
use oracle::{OJoint, OParams, Oracle};
use proptest::prelude::*;
use shoal::dynamics::driver::{run, RunOptions};
use shoal::dynamics::integrator::Tolerances;
use shoal::dynamics::system::{Platform, System};
use shoal::scenario::shorthand::{Joint, Link};

mod common;
use common::two_link;
use std::f64::consts::PI;

#[derive(Debug, Clone)]
struct RobotCase {
    head: (f64, f64, f64),
    tail: (f64, f64, f64),
    heading: f64,
    joint: JointCase,
}

#[derive(Debug, Clone)]
enum JointCase {
    /// amplitude, frequency, phase 0 or pi (the gait starts at rest, as the oracle does)
    Gait(f64, f64, bool),
    /// stiffness, initial angle
    Spring(f64, f64),
}

fn robot_case() -> impl Strategy<Value = RobotCase> {
    let link = |l: std::ops::Range<f64>| (0.5..3.0f64, l, 0.05..1.0f64);
    (
        link(1.0..2.5),
        link(0.3..0.9),
        -PI..PI,
        prop_oneof![
            (0.1..1.0f64, 0.5..2.0f64, any::<bool>())
                .prop_map(|(a, w, p)| JointCase::Gait(a, w, p)),
            (0.5..3.0f64, -1.0..1.0f64).prop_map(|(k, a)| JointCase::Spring(k, a)),
        ],
    )
        .prop_map(|(head, tail, heading, joint)| RobotCase {
            head,
            tail,
            heading,
            joint,
        })
}

fn seed() -> u64 {
    std::env::var("SHOAL_PROPTEST_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20261215)
}

fn cases() -> u32 {
    std::env::var("SHOAL_PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(6)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: cases(),
        failure_persistence: None,
        // a fixed seed by default, so that CI runs the same cases every time; a seed of your
        // own with SHOAL_PROPTEST_SEED
        rng_seed: proptest::test_runner::RngSeed::Fixed(seed()),
        ..ProptestConfig::default()
    })]

    #[test]
    fn schools_conserve_momentum_and_match_the_oracle(
        robots in prop::collection::vec(robot_case(), 1..=5),
        mass in 0.5..5.0f64,
    ) {
        let mut rs = Vec::new();
        let mut oracle_robots = Vec::new();
        let mut q0 = vec![0.0, 0.0];
        let mut period: f64 = 2.0 * PI;
        for (i, c) in robots.iter().enumerate() {
            let pos = [0.0, 4.0 * i as f64];
            let link = |(m, l, j): (f64, f64, f64)| Link { mass: m, length: l, inertia: j };
            let (joint, oj, a0, k) = match c.joint {
                JointCase::Gait(a, w, flip) => {
                    let phase = if flip { PI } else { 0.0 };
                    period = period.max(2.0 * PI / w);
                    (
                        Joint::Prescribed { amplitude: a, frequency: w, phase },
                        OJoint::Prescribed(a, w, phase),
                        a * phase.cos(),
                        0.0,
                    )
                }
                JointCase::Spring(k, a) => (
                    Joint::Spring { stiffness: k, damping: 0.0, alpha0: a, alphadot0: 0.0 },
                    OJoint::Spring,
                    a,
                    k,
                ),
            };
            rs.push(two_link(pos, c.heading, link(c.head), link(c.tail), joint).unwrap());
            oracle_robots.push((
                OParams {
                    m_h: c.head.0, l_h: c.head.1, j_h: c.head.2,
                    m_t: c.tail.0, l_t: c.tail.1, j_t: c.tail.2,
                    k, c: 0.0,
                },
                oj,
            ));
            q0.extend_from_slice(&[pos[0], pos[1], c.heading, a0]);
        }
        let passive = robots.iter().all(|c| matches!(c.joint, JointCase::Spring(..)));
        let sys = System::new(Platform::Free { mass }, rs);
        let t_end = 2.0 * period;
        let samples = 16;
        let opts = RunOptions {
            duration: t_end,
            output_interval: t_end / samples as f64,
            tol: Tolerances { rtol: 1e-11, atol: 1e-13, ..Tolerances::default() },
            method: shoal::dynamics::integrator::Method::default_for(1e-11),
            transient: 0.0,
            budget: Default::default(),
            control_period: None,
        };
        let res = match run(&sys, None, &opts, |_| {}) {
            Ok(r) => r,
            // a random shape may reach the chart's singular set: not this property's business
            Err(shoal::dynamics::driver::SimError::Singular { .. }) => return Ok(()),
            Err(e) => panic!("run failed: {e}"),
        };
        let d = &res.diagnostics;
        prop_assert!(d.max_momentum_error.unwrap() <= 1e-8, "momentum {:e}", d.max_momentum_error.unwrap());
        prop_assert!(d.max_constraint_residual <= 1e-10, "residual {:e}", d.max_constraint_residual);
        if passive {
            let e = d.max_energy_drift_rel.expect("passive, undamped, uncontrolled");
            prop_assert!(e <= 1e-8, "energy drift {e:e}");
        }
        let oracle = Oracle { robots: oracle_robots, platform_mass: Some(mass) };
        let steps = 4000 * (t_end / (2.0 * PI)).round() as usize;
        let h = t_end / steps as f64;
        let a = oracle.simulate(q0.clone(), vec![0.0; oracle.n()], t_end, h, steps / samples);
        let b = oracle.simulate(q0, vec![0.0; oracle.n()], t_end, h / 2.0, 2 * steps / samples);
        let own = a.last().unwrap().1.iter().zip(&b.last().unwrap().1).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        prop_assert!(own <= 1e-7, "oracle step not converged: {own:e}");
        prop_assert_eq!(res.samples.len(), b.len());
        for (s, (t, q, _)) in res.samples.iter().zip(&b) {
            prop_assert!((s.t - t).abs() < 1e-9);
            let mut e = (s.y[0] - q[0]).abs().max((s.y[1] - q[1]).abs());
            for i in 0..sys.robots.len() {
                let o = sys.offset(i);
                for j in 0..4 {
                    e = e.max((s.y[o + j] - q[2 + 4 * i + j]).abs());
                }
            }
            prop_assert!(e <= 1e-6, "t = {t}: kernels vs oracle {e:e}");
        }
    }
}
