//! Claim: a kernel split at its parameters (`prepare_<kernel>` once, then `<kernel>_prepared`
//! per call) gives bit for bit the plain kernel's outputs: the same statements on the same
//! operands, only computed in two parts. Checked at random points for the kernels on the hot
//! path of the paper's runs and for a geometric one.

use shoal::generated::three_link as th;
use shoal::generated::two_link as tl;

mod common;

/// [`common::Lcg`] in `[-1, 1)`.
struct Lcg(common::Lcg);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0.in_range(-1.0, 1.0)
    }
}

#[test]
fn prepared_kernels_equal_the_plain_ones_bit_for_bit() {
    let mut r = Lcg(common::Lcg(5));
    for _ in 0..200 {
        let mut p = tl::Params::TYPICAL;
        p.m_h += r.next().abs();
        p.lambda_t += 0.5 * r.next().abs();
        p.c = r.next().abs();
        let i = tl::PaperPdotOnlyIn {
            x: r.next(),
            y: r.next(),
            theta: r.next(),
            alpha: r.next(),
            alphadot: r.next(),
            p: r.next(),
        };
        let a = tl::paper_pdot_only(&p, &i);
        let b = tl::paper_pdot_only_prepared(&p, &tl::prepare_paper_pdot_only(&p), &i);
        assert_eq!(a.pdot.to_bits(), b.pdot.to_bits());
        let i = tl::PaperPdotIn {
            x: r.next(),
            y: r.next(),
            theta: r.next(),
            alpha: r.next(),
            alphadot: r.next(),
            p: r.next(),
        };
        let (a, b) = (
            tl::paper_pdot(&p, &i),
            tl::paper_pdot_prepared(&p, &tl::prepare_paper_pdot(&p), &i),
        );
        for (x, y) in [
            (a.pdot, b.pdot),
            (a.xdot, b.xdot),
            (a.ydot, b.ydot),
            (a.thetadot, b.thetadot),
        ] {
            assert_eq!(x.to_bits(), y.to_bits());
        }
        let i = tl::RegularSpringIn {
            x: r.next(),
            y: r.next(),
            theta: r.next(),
            alpha: r.next(),
            alphadot: r.next(),
            v: r.next(),
            Xdot: r.next(),
            Ydot: r.next(),
            Xddot: r.next(),
            Yddot: r.next(),
        };
        let (a, b) = (
            tl::regular_spring(&p, &i),
            tl::regular_spring_prepared(&p, &tl::prepare_regular_spring(&p), &i),
        );
        for (x, y) in [
            (a.vdot, b.vdot),
            (a.alphaddot, b.alphaddot),
            (a.xdot, b.xdot),
            (a.thetadot, b.thetadot),
        ] {
            assert_eq!(x.to_bits(), y.to_bits());
        }
        let q = th::Params::TYPICAL;
        let i = th::ConnectionIn {
            a1: r.next(),
            a2: r.next(),
        };
        let (a, b) = (
            th::connection(&q, &i),
            th::connection_prepared(&q, &th::prepare_connection(&q), &i),
        );
        for (x, y) in [
            (a.A_x_a1, b.A_x_a1),
            (a.A_x_a2, b.A_x_a2),
            (a.A_theta_a1, b.A_theta_a1),
            (a.A_theta_a2, b.A_theta_a2),
        ] {
            assert_eq!(x.to_bits(), y.to_bits());
        }
    }
}

/// Claim: the runtime glue gives the same bits with a robot's prepared parameter slice
/// (`Model::prepare`) as with its parameters: every method the right-hand side and the heading
/// laws call (`rates`, `coupling_into`, `coupling_batch`, `regularity`, `heading_affine`, `turn`,
/// `heading_step`), for every generated model and mode, at random states and parameters. The
/// prepared slice only selects `<kernel>_prepared` (checked above to be the kernel bit for bit),
/// so no tolerance is needed: the outputs' `Debug` text (shortest round-trip decimals, so one
/// string per bit pattern) must be equal.
#[test]
fn the_runtime_glue_gives_the_same_bits_with_prepared_parameters() {
    use shoal::model::{Coupling, HeadingStep, LaneCoupling, LaneState, LANES, MAX_Q, MAX_U};
    let mut r = Lcg(common::Lcg(11));
    let (mut checked, mut interleaved) = (0, 0);
    for &m in shoal::model::all() {
        let d = m.descriptor();
        let (nq, nu) = (d.coordinates.len(), d.velocities.len());
        for _ in 0..50 {
            let params: Vec<Vec<f64>> = (0..LANES)
                .map(|_| {
                    d.typical()
                        .iter()
                        .map(|v| v * (1.0 + 0.2 * r.next()))
                        .collect()
                })
                .collect();
            let prepared: Vec<Vec<f64>> = params.iter().map(|p| m.prepare(p)).collect();
            assert!(prepared[0].starts_with(&params[0]), "{}", d.name);
            let (p, pp) = (&params[0][..], &prepared[0][..]);
            let q: Vec<f64> = (0..nq).map(|_| r.next()).collect();
            let u: Vec<f64> = (0..nu).map(|_| r.next()).collect();
            let ud: Vec<f64> = (0..nu).map(|_| r.next()).collect();
            let qdd: Vec<f64> = (0..nq).map(|_| r.next()).collect();
            let (vel, acc) = ([r.next(), r.next()], [r.next(), r.next()]);
            for mode in 0..d.modes.len() {
                let rates = |p: &[f64]| {
                    let (mut qd, mut udd) = ([0.0; MAX_Q], [0.0; MAX_U]);
                    m.rates(
                        mode,
                        p,
                        &q,
                        &u,
                        &ud,
                        &qdd,
                        vel,
                        acc,
                        &mut qd[..nq],
                        &mut udd[..nu],
                    );
                    format!("{qd:?} {udd:?}")
                };
                assert_eq!(rates(p), rates(pp), "{} mode {mode}: rates", d.name);
                let coupling = |p: &[f64]| {
                    let mut c = Coupling::default();
                    let ok = m.coupling_into(mode, p, &q, &u, &ud, &qdd, vel, &mut c);
                    format!("{ok} {c:?}")
                };
                assert_eq!(
                    coupling(p),
                    coupling(pp),
                    "{} mode {mode}: coupling",
                    d.name
                );
                let mut s = LaneState::default();
                for l in 0..LANES {
                    let ql: Vec<f64> = q.iter().map(|x| x + 0.1 * l as f64).collect();
                    s.set_lane(l, &ql, &u, &ud, &qdd);
                }
                let batch = |ps: [&[f64]; LANES]| {
                    let mut c = LaneCoupling::default();
                    let ok = m.coupling_batch(mode, ps, &s, vel, &mut c);
                    format!("{ok} {c:?}")
                };
                assert_eq!(
                    batch(std::array::from_fn(|l| &params[l][..])),
                    batch(std::array::from_fn(|l| &prepared[l][..])),
                    "{} mode {mode}: coupling_batch",
                    d.name
                );
                // the same lanes' slices interleaved: the same bits, or false and `c` untouched
                for slices in [&params, &prepared] {
                    let per_lane: [&[f64]; LANES] = std::array::from_fn(|l| &slices[l][..]);
                    let v = shoal::model::interleave(per_lane);
                    let mut c = LaneCoupling::default();
                    if m.coupling_batch_interleaved(mode, &v, &s, vel, &mut c) {
                        assert_eq!(
                            format!("true {c:?}"),
                            batch(per_lane),
                            "{} mode {mode}: coupling_batch_interleaved",
                            d.name
                        );
                        interleaved += 1;
                    } else {
                        assert_eq!(
                            format!("{c:?}"),
                            format!("{:?}", LaneCoupling::default()),
                            "{} mode {mode}: a false coupling_batch_interleaved wrote",
                            d.name
                        );
                    }
                }
            }
            assert_eq!(
                m.regularity(p, &q).to_bits(),
                m.regularity(pp, &q).to_bits(),
                "{}: regularity",
                d.name
            );
            assert_eq!(
                format!("{:?}", m.heading_affine(p, &q, &u)),
                format!("{:?}", m.heading_affine(pp, &q, &u)),
                "{}: heading_affine",
                d.name
            );
            assert_eq!(
                format!("{:?}", m.turn(p, &q, &u)),
                format!("{:?}", m.turn(pp, &q, &u)),
                "{}: turn",
                d.name
            );
            let step = |p: &[f64]| {
                let mut s = HeadingStep::default();
                let ok = m.heading_step(p, &q, &u, vel, &mut s);
                format!("{ok} {s:?}")
            };
            assert_eq!(step(p), step(pp), "{}: heading_step", d.name);
            checked += 1;
        }
    }
    assert!(
        checked >= 4 * 50,
        "every generated runtime model was checked ({checked})"
    );
    // with AVX, the two-link robot's batched coupling kernels (both modes, parameters and
    // prepared slices) took the interleaved path
    if shoal::model::lanes::wide() {
        assert!(
            interleaved >= 50 * 2 * 2,
            "{interleaved} interleaved batches"
        );
    }
}

/// Claim: a parameter set on a built system (`System::set_param`, or `System::prepare` after
/// changing `robots[i].params`) reaches the batched kernels, whose lanes read interleaved
/// prepared slices: the right-hand side is bit for bit that of a system built with the new
/// value, for a robot in the middle of a batch of four.
#[test]
fn a_parameter_set_after_building_reaches_the_batched_kernels() {
    use shoal::dynamics::system::{Platform, Robot};
    use shoal::System;
    let m = shoal::model::find("two_link").expect("the two-link robot is generated");
    let robots = |m_h: f64| -> Vec<Robot> {
        (0..5)
            .map(|i| {
                let mut r = Robot::new(m).unwrap();
                let d = m.descriptor();
                let f = i as f64;
                for (k, q) in d.coordinates.iter().enumerate() {
                    r.set_initial(q.name, 0.2 + 0.1 * f + 0.05 * k as f64)
                        .unwrap();
                }
                for v in d.velocities {
                    r.set_initial(v.name, 0.3 - 0.02 * f).unwrap();
                }
                if i == 2 {
                    r.set_param("m_h", m_h).unwrap();
                }
                r
            })
            .collect()
    };
    let mut changed = System::new(Platform::Free { mass: 1.5 }, robots(2.0));
    let mut edited = changed.clone();
    let fresh = System::new(Platform::Free { mass: 1.5 }, robots(2.7));
    changed.set_param(2, "m_h", 2.7).unwrap();
    edited.robots[2].set_param("m_h", 2.7).unwrap();
    edited.prepare();
    let mut y = fresh.initial_state();
    fresh.apply_prescribed(0.3, &mut y);
    y[2] = 0.2;
    y[3] = -0.1;
    let rhs = |s: &System| {
        let mut dy = vec![0.0; y.len()];
        s.rhs(0.3, &y, &mut dy, [0.0; 2]);
        format!("{dy:?}")
    };
    let before = System::new(Platform::Free { mass: 1.5 }, robots(2.0));
    assert_ne!(rhs(&before), rhs(&fresh), "m_h changes the right-hand side");
    assert_eq!(rhs(&changed), rhs(&fresh), "set_param");
    assert_eq!(rhs(&edited), rhs(&fresh), "prepare");
}

/// Claim: a run refuses parameters changed after the system was built (its kernels were
/// prepared for the old ones), and `System::prepare` / `System::set_param` prepare again.
#[test]
fn a_run_refuses_parameters_changed_after_preparation() {
    use shoal::dynamics::system::{Platform, Robot};
    use shoal::{Method, RunOptions, System, Tolerances};
    let m = shoal::model::find("chaplygin_sleigh").expect("the sleigh is generated");
    let name = m.descriptor().params[0].name;
    let mut sys = System::new(Platform::Fixed, vec![Robot::new(m).unwrap()]);
    assert_eq!(sys.stale_params(), None);
    sys.robots[0].params[0] *= 1.5;
    assert_eq!(sys.stale_params(), Some(0));
    let opts = RunOptions {
        duration: 0.1,
        output_interval: 0.05,
        method: Method::Dop853,
        tol: Tolerances::default(),
        transient: 0.0,
        budget: Default::default(),
        control_period: None,
    };
    let err = shoal::run(&sys, None, &opts, |_| {})
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("robot 0's parameters changed") && err.contains("System::prepare"),
        "{err}"
    );
    sys.prepare();
    assert_eq!(sys.stale_params(), None);
    assert!(shoal::run(&sys, None, &opts, |_| {}).is_ok());
    let v = sys.robots[0].params[0] * 1.1;
    sys.set_param(0, name, v).unwrap();
    assert_eq!(sys.stale_params(), None);
    assert_eq!(sys.prepared(0)[0], v);
}
