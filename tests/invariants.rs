//! Structural invariants of the generated two-link kernels.
//!
//! Claims:
//! - two routes, one answer: Lagrange-d'Alembert (`regular_spring`) and Gibbs-Appell
//!   (`appell_spring`) give the same accelerations at random states, to 1e-10 relative;
//! - `Venus = 0` for a front-to-back symmetric robot: its `pdot` vanishes at `p = 0`;
//! - SE(2) symmetry: the reduced equations do not depend on `x`, `y`, `theta` once the
//!   platform acceleration is written in the body frame;
//! - the heading kernel's `Phi_theta + c . a` equals `d/dt thetadot` along the dynamics;
//! - every model's `turn` kernel gives the heading rate its `rates` reconstruct (the heading
//!   laws take `thetadot` from it), to 1e-12 relative: two CSE'd forms of one expression of a
//!   few dozen operations, each within some ulps.
//! - the free platform's parallel right-hand side equals the serial one (to the order of sums).
//! - every model's fused heading step (`runtime.control.step`: one kernel for a heading law on a
//!   driven platform) gives what the separate kernels give: the heading's control-affine terms
//!   and the turn rate's partials (one derivation, two CSE'd forms, each within some ulps) to
//!   1e-12 relative, and the
//!   rates `udot0 + udot_da a` (Gibbs-Appell) against the accelerations kernel (Lagrange) to
//!   1e-10 relative, the two-route bound above.
//! - every model's batched coupling (`Model::coupling_batch`, structure of arrays, and
//!   `Model::coupling_lanes` over it), with and without AVX, gives bit for bit each lane's scalar
//!   `Model::coupling_into` in every mode that has a coupling kernel: the same statements on
//!   lanes, no reassociation, no fused multiply-add.
//! - `System::robot_q_into` (the driver's regularity check after each step) gives bit for bit
//!   the coordinates of `System::robot_state`, for every model, with and without a prescribed
//!   gait, at random states and times.

mod common;
use common::*;
use rand::Rng;
use shoal::dynamics::system::{Platform, System};
use shoal::generated::two_link as tl;

fn random_state(r: &mut rand::rngs::SmallRng) -> tl::RegularSpringIn {
    tl::RegularSpringIn {
        x: r.gen_range(-5.0..5.0),
        y: r.gen_range(-5.0..5.0),
        theta: r.gen_range(-3.2..3.2),
        alpha: r.gen_range(-2.0..2.0),
        alphadot: r.gen_range(-2.0..2.0),
        v: r.gen_range(-2.0..2.0),
        Xdot: r.gen_range(-3.0..3.0),
        Ydot: r.gen_range(-3.0..3.0),
        Xddot: r.gen_range(-3.0..3.0),
        Yddot: r.gen_range(-3.0..3.0),
    }
}

#[test]
fn lagrange_and_appell_agree() {
    let mut r = rng(11);
    for _ in 0..2000 {
        let mut p = random_params(&mut r);
        p.c = r.gen_range(0.0..1.0);
        let s = random_state(&mut r);
        let l = tl::regular_spring(&p, &s);
        let a = tl::appell_spring(
            &p,
            &tl::AppellSpringIn {
                x: s.x,
                y: s.y,
                theta: s.theta,
                alpha: s.alpha,
                alphadot: s.alphadot,
                v: s.v,
                Xddot: s.Xddot,
                Yddot: s.Yddot,
            },
        );
        for (g, w, n) in [
            (l.alphaddot, a.alphaddot, "alphaddot"),
            (l.vdot, a.vdot, "vdot"),
        ] {
            let sc = l.alphaddot.abs().max(l.vdot.abs()).max(1.0);
            assert!(
                rel(g, w, sc) < 1e-10,
                "{n}: lagrange {g} vs appell {w} at {s:?}"
            );
        }
    }
}

#[test]
fn symmetric_robot_has_no_venus_term() {
    let mut r = rng(12);
    for _ in 0..500 {
        let (m, l) = (r.gen_range(0.3..3.0), r.gen_range(0.3..3.0));
        let j = m * l * l * r.gen_range(0.05..0.5);
        let p = tl::Params {
            m_h: m,
            m_t: m,
            lambda_h: l,
            lambda_t: l,
            J_h: j,
            J_t: j,
            k: 0.0,
            c: 0.0,
        };
        let a: f64 = r.gen_range(-2.5..2.5);
        // The paper chart is singular at alpha = 0: its terms grow like 1/sin^3(alpha) and cancel,
        // so roundoff is measured against that size, and the neighbourhood of 0 is skipped.
        if a.sin().abs() < 1e-2 {
            continue;
        }
        assert!(venus(&p, a).abs() < 1e-12 * (m * l * l * j + m * m * l.powi(4)));
        let ad = r.gen_range(-2.0..2.0);
        let out = tl::paper_pdot(
            &p,
            &tl::PaperPdotIn {
                x: 0.0,
                y: 0.0,
                theta: 0.3,
                alpha: a,
                alphadot: ad,
                p: 0.0,
            },
        );
        let scale = (m * l * l + j) * ad * ad / a.sin().abs().powi(3);
        assert!(
            out.pdot.abs() < 1e-10 * scale.max(1.0),
            "pdot at p = 0 for a symmetric robot: {} (alpha {a}, m {m}, l {l}, j {j}, ad {ad})",
            out.pdot
        );
        // and the asymmetric paper robot does roll from rest
        let asym = tl::paper_pdot(
            &paper_params(),
            &tl::PaperPdotIn {
                x: 0.0,
                y: 0.0,
                theta: 0.3,
                alpha: a,
                alphadot: 1.0,
                p: 0.0,
            },
        );
        assert!(asym.pdot.abs() > 1e-6);
    }
}

#[test]
fn reduced_equations_are_se2_invariant() {
    let mut r = rng(13);
    for _ in 0..1000 {
        let p = random_params(&mut r);
        let s = random_state(&mut r);
        let base = tl::regular_spring(&p, &s);
        let d: f64 = r.gen_range(-3.0..3.0);
        let (sd, cd) = d.sin_cos();
        let rot = |x: f64, y: f64| (cd * x - sd * y, sd * x + cd * y);
        let (ax, ay) = rot(s.Xddot, s.Yddot);
        let (vx, vy) = rot(s.Xdot, s.Ydot);
        let moved = tl::RegularSpringIn {
            x: s.x + r.gen_range(-9.0..9.0),
            y: s.y + r.gen_range(-9.0..9.0),
            theta: s.theta + d,
            Xddot: ax,
            Yddot: ay,
            Xdot: vx,
            Ydot: vy,
            ..s
        };
        let o = tl::regular_spring(&p, &moved);
        let sc = base.alphaddot.abs().max(base.vdot.abs()).max(1.0);
        assert!(rel(o.alphaddot, base.alphaddot, sc) < 1e-10);
        assert!(rel(o.vdot, base.vdot, sc) < 1e-10);
        assert!(rel(o.thetadot, base.thetadot, sc) < 1e-10);
        // the platform velocity itself does not matter (Galilean invariance)
        let o2 = tl::regular_spring(
            &p,
            &tl::RegularSpringIn {
                Xdot: 0.0,
                Ydot: 0.0,
                ..s
            },
        );
        assert!(rel(o2.vdot, base.vdot, sc) < 1e-10);
    }
}

#[test]
fn heading_kernel_is_the_derivative_of_thetadot() {
    let mut r = rng(14);
    for _ in 0..300 {
        let p = random_params(&mut r);
        let s = random_state(&mut r);
        let h = tl::heading(
            &p,
            &tl::HeadingIn {
                x: s.x,
                y: s.y,
                theta: s.theta,
                alpha: s.alpha,
                alphadot: s.alphadot,
                v: s.v,
            },
        );
        let thdd = h.Phi_theta + h.c_x * s.Xddot + h.c_y * s.Yddot;
        // finite difference of thetadot along the flow (central, step 1e-5)
        let f = |s: &tl::RegularSpringIn| tl::regular_spring(&p, s);
        let o = f(&s);
        let eps = 1e-5;
        let step = |sg: f64| tl::RegularSpringIn {
            x: s.x + sg * eps * o.xdot,
            y: s.y + sg * eps * o.ydot,
            theta: s.theta + sg * eps * o.thetadot,
            alpha: s.alpha + sg * eps * o.alphadot,
            alphadot: s.alphadot + sg * eps * o.alphaddot,
            v: s.v + sg * eps * o.vdot,
            ..s
        };
        let fd = (f(&step(1.0)).thetadot - f(&step(-1.0)).thetadot) / (2.0 * eps);
        assert!(
            rel(thdd, fd, thdd.abs().max(1.0)) < 1e-6,
            "heading {thdd} vs finite difference {fd}"
        );
    }
}

#[test]
fn the_turn_kernel_gives_the_reconstructed_heading_rate() {
    let mut r = rng(15);
    let mut checked = 0;
    for model in shoal::model::all() {
        let d = model.descriptor();
        let Some(h) = d.heading else { continue };
        let (nq, nu) = (d.coordinates.len(), d.velocities.len());
        let p: Vec<f64> = d.params.iter().map(|p| p.typical).collect();
        if model.turn(&p, &vec![0.1; nq], &vec![0.1; nu]).is_none() {
            continue;
        }
        for _ in 0..500 {
            let q: Vec<f64> = (0..nq).map(|_| r.gen_range(-2.0..2.0)).collect();
            let u: Vec<f64> = (0..nu).map(|_| r.gen_range(-2.0..2.0)).collect();
            let (mut qd, mut ud) = (vec![0.0; nq], vec![0.0; nu]);
            let zq = vec![0.0; nq];
            model.rates(
                0,
                &p,
                &q,
                &u,
                &vec![0.0; nu],
                &zq,
                [0.3, -0.2],
                [0.0; 2],
                &mut qd,
                &mut ud,
            );
            let rate = model.turn(&p, &q, &u).expect("checked above").rate;
            assert!(
                rel(rate, qd[h], qd[h].abs().max(1.0)) < 1e-12,
                "{}: turn {rate} vs rates {}",
                d.name,
                qd[h]
            );
        }
        checked += 1;
    }
    assert!(
        checked >= 2,
        "two_link and two_link_offset have a turn kernel"
    );
}

#[test]
fn the_fused_heading_step_equals_the_separate_kernels() {
    let mut r = rng(16);
    let mut checked = 0;
    let mut worst = [0.0f64; 3];
    for model in shoal::model::all() {
        let d = model.descriptor();
        let (nq, nu) = (d.coordinates.len(), d.velocities.len());
        let p: Vec<f64> = d.params.iter().map(|p| p.typical).collect();
        let mut st = shoal::model::HeadingStep::default();
        if !model.heading_step(&p, &vec![0.1; nq], &vec![0.1; nu], [0.0; 2], &mut st) {
            continue;
        }
        for _ in 0..2000 {
            let q: Vec<f64> = (0..nq).map(|_| r.gen_range(-2.0..2.0)).collect();
            let u: Vec<f64> = (0..nu).map(|_| r.gen_range(-2.0..2.0)).collect();
            let vel = [r.gen_range(-3.0..3.0), r.gen_range(-3.0..3.0)];
            let a = [r.gen_range(-3.0..3.0), r.gen_range(-3.0..3.0)];
            assert!(model.heading_step(&p, &q, &u, vel, &mut st));
            let h = model
                .heading_affine(&p, &q, &u)
                .expect("a step has a heading kernel");
            let sc = h.iter().fold(1.0f64, |m, x| m.max(x.abs()));
            for (k, (g, w)) in st.heading.iter().zip(&h).enumerate() {
                let e = rel(*g, *w, sc);
                worst[0] = worst[0].max(e);
                assert!(
                    e < 1e-12,
                    "{}: heading[{k}] step {g} vs kernel {w} at q {q:?} u {u:?}",
                    d.name
                );
            }
            let t = model.turn(&p, &q, &u).expect("a step has a turn kernel");
            let (ts, tk) = (st.turn, t);
            for (g, w, n) in [
                (ts.rate, tk.rate, "rate"),
                (ts.d_joint, tk.d_joint, "d_joint"),
                (ts.d_joint_rate, tk.d_joint_rate, "d_joint_rate"),
                (ts.d_speed, tk.d_speed, "d_speed"),
            ] {
                let e = rel(g, w, w.abs().max(1.0));
                worst[1] = worst[1].max(e);
                assert!(e < 1e-12, "{}: turn {n} step {g} vs kernel {w}", d.name);
            }
            let (mut qd, mut ud) = (vec![0.0; nq], vec![0.0; nu]);
            let z = vec![0.0; nq.max(nu)];
            let free = d
                .modes
                .iter()
                .position(|m| m.coordinates.is_empty() && m.bordered.is_empty())
                .expect("a model with a step has an all-free mode");
            model.rates(
                free,
                &p,
                &q,
                &u,
                &z[..nu],
                &z[..nq],
                vel,
                a,
                &mut qd,
                &mut ud,
            );
            let sc = ud.iter().fold(1.0f64, |m, x| m.max(x.abs()));
            for (k, w) in ud.iter().enumerate() {
                let g = st.udot0[k] + st.udot_da[k][0] * a[0] + st.udot_da[k][1] * a[1];
                let e = rel(g, *w, sc);
                worst[2] = worst[2].max(e);
                assert!(e < 1e-10, "{}: udot[{k}] step {g} vs rates {w}", d.name);
            }
            for (i, (g, w)) in st.qdot.iter().zip(&qd).enumerate() {
                assert!(
                    rel(*g, *w, w.abs().max(1.0)) < 1e-12,
                    "{}: qdot[{i}] step {g} vs rates {w}",
                    d.name
                );
            }
        }
        checked += 1;
    }
    eprintln!(
        "largest relative differences: heading {:.1e}, turn {:.1e}, rates {:.1e}",
        worst[0], worst[1], worst[2]
    );
    assert!(
        checked >= 2,
        "two_link and two_link_offset have a fused heading step"
    );
}

/// The free platform's right-hand side on rayon's threads (chunks of robots, sums reduced in
/// another order) equals the serial one up to the order of the sums: the platform acceleration
/// is `G^-1 f` with `f`, `G` sums of N = 300 terms of O(10), so reordering moves them by a few
/// ulps of 300 * 10, and every derivative by less than 1e-11 relative; also on a second call,
/// which reuses each chunk's scratch.
#[test]
fn the_parallel_right_hand_side_equals_the_serial_one() {
    use shoal::dynamics::system::{Gait, Robot};
    let model = shoal::model::find("two_link").expect("two_link");
    let robots: Vec<Robot> = (0..300)
        .map(|i| {
            let f = i as f64;
            let mut r = Robot::new(model).unwrap();
            r.set_initial("x", (f * 0.37).sin() * 10.0).unwrap();
            r.set_initial("theta", f * 0.13).unwrap();
            r.set_initial("v", 0.1 * (f * 0.5).cos()).unwrap();
            if i % 3 == 0 {
                r.set_initial("alpha", 0.3).unwrap();
            } else {
                r.prescribe(
                    "alpha",
                    Gait {
                        amplitude: 0.5,
                        frequency: 1.0,
                        phase: f * 0.7,
                        offset: 0.0,
                        fourier: None,
                    },
                )
                .unwrap();
            }
            r
        })
        .collect();
    let serial = System::new(Platform::Free { mass: 2.0 }, robots).with_parallel_min(usize::MAX);
    let parallel = serial.clone().with_parallel_min(1);
    // twice, at two times and states: the second parallel call reuses the chunks' scratch
    for (t, vx) in [(0.3, 0.2), (1.1, -0.4)] {
        let mut y = serial.initial_state();
        serial.apply_prescribed(t, &mut y);
        y[2] = vx;
        y[3] = -0.1;
        let (mut a, mut b) = (vec![0.0; y.len()], vec![0.0; y.len()]);
        serial.rhs(t, &y, &mut a, [0.0; 2]);
        parallel.rhs(t, &y, &mut b, [0.0; 2]);
        let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (k, (x, z)) in a.iter().zip(&b).enumerate() {
            assert!(
                (x - z).abs() <= 1e-11 * scale,
                "t = {t}, entry {k}: serial {x}, parallel {z}"
            );
        }
        assert!(a[2] != 0.0, "the platform accelerates");
    }
}

/// The batched coupling kernels (`<kernel>_lanes`, four robots per call) give bit for bit the
/// scalar kernels' results: every lane does the scalar operations in the scalar order (no fused
/// or reassociated arithmetic), and the transcendental functions are the scalar ones per lane.
/// The school mixes the paths: runs of four like robots are batched, runs of two or three too
/// (the last robot repeated in the spare lanes), single robots are not. Checked
/// with AVX (`Wide`, where the processor has it) and without.
#[test]
fn the_batched_coupling_kernels_equal_the_scalar_ones_bit_for_bit() {
    use shoal::dynamics::system::{Gait, Robot};
    let two = shoal::model::find("two_link").expect("two_link");
    let three = shoal::model::find("three_link");
    let mut robots: Vec<Robot> = Vec::new();
    for i in 0..23 {
        let f = i as f64;
        let model = match (i == 10 || i == 19, three) {
            (true, Some(m)) => m,
            _ => two,
        };
        let mut r = Robot::new(model).unwrap();
        let d = r.descriptor();
        for (k, q) in d.coordinates.iter().enumerate() {
            r.set_initial(q.name, 0.2 + 0.1 * f + 0.05 * k as f64)
                .unwrap();
        }
        let nu = d.velocities.len();
        for k in 0..nu {
            r.set_initial(d.velocities[k].name, 0.3 - 0.02 * f).unwrap();
        }
        if model.descriptor().name == "two_link" {
            r.set_param("m_h", 2.0 + 0.1 * f).unwrap();
            if (i / 4) % 2 == 0 {
                r.prescribe(
                    "alpha",
                    Gait {
                        amplitude: 0.5,
                        frequency: 1.0,
                        phase: f,
                        offset: 0.0,
                        fourier: None,
                    },
                )
                .unwrap();
            }
        }
        robots.push(r);
    }
    // runs of four robots of one model in one mode exist (they take the batched path)
    let runs = robots
        .windows(4)
        .filter(|w| {
            w.iter()
                .all(|r| std::ptr::eq(r.descriptor(), w[0].descriptor()) && r.mode == w[0].mode)
        })
        .count();
    assert!(runs >= 3, "{runs} runs of four like robots");
    let batched = System::new(Platform::Free { mass: 1.5 }, robots).with_parallel_min(usize::MAX);
    let scalar = batched.clone().with_lanes(false);
    let mut y = batched.initial_state();
    batched.apply_prescribed(0.7, &mut y);
    y[2] = -0.3;
    y[3] = 0.25;
    let mut b = vec![0.0; y.len()];
    scalar.rhs(0.7, &y, &mut b, [0.0; 2]);
    // with and without AVX (without it, x86_64 sends a batch's robots through the scalar kernel
    // and other targets use the portable lanes; the choice is process-wide and every other
    // test's results are the same with either)
    for wide in [false, true] {
        let used = shoal::model::lanes::set_wide(wide);
        if wide && !used {
            continue;
        }
        let mut a = vec![0.0; y.len()];
        batched.rhs(0.7, &y, &mut a, [0.0; 2]);
        for (k, (x, z)) in a.iter().zip(&b).enumerate() {
            assert_eq!(
                x.to_bits(),
                z.to_bits(),
                "entry {k}: batched (wide = {used}) {x}, scalar {z}"
            );
        }
    }
    shoal::model::lanes::set_wide(true);
}

#[test]
fn batched_coupling_is_each_lanes_scalar_coupling_bit_for_bit() {
    use shoal::model::{Coupling, LaneCoupling, LaneState, LANES};
    let mut r = rng(29);
    let mut checked = 0;
    for model in shoal::model::all() {
        let d = model.descriptor();
        if !d.platform {
            continue;
        }
        let (nq, nu) = (d.coordinates.len(), d.velocities.len());
        for (mode, m) in d.modes.iter().enumerate() {
            if !m.coupling {
                continue;
            }
            for _ in 0..50 {
                let lane = |r: &mut rand::rngs::SmallRng, n: usize, w: f64| -> Vec<f64> {
                    (0..n).map(|_| r.gen_range(-w..w)).collect()
                };
                let ps: Vec<Vec<f64>> = (0..LANES)
                    .map(|_| {
                        d.params
                            .iter()
                            .map(|p| p.typical * r.gen_range(0.8..1.25))
                            .collect()
                    })
                    .collect();
                let qs: Vec<Vec<f64>> = (0..LANES).map(|_| lane(&mut r, nq, 2.0)).collect();
                let us: Vec<Vec<f64>> = (0..LANES).map(|_| lane(&mut r, nu, 2.0)).collect();
                let uds: Vec<Vec<f64>> = (0..LANES).map(|_| lane(&mut r, nu, 2.0)).collect();
                let qdds: Vec<Vec<f64>> = (0..LANES).map(|_| lane(&mut r, nq, 2.0)).collect();
                let vel = [r.gen_range(-2.0..2.0), r.gen_range(-2.0..2.0)];
                let scalar: Vec<Coupling> = (0..LANES)
                    .map(|l| {
                        model
                            .coupling(mode, &ps[l], &qs[l], &us[l], &uds[l], &qdds[l], vel)
                            .expect("the mode has a coupling kernel")
                    })
                    .collect();
                let mut s = LaneState::default();
                for l in 0..LANES {
                    s.set_lane(l, &qs[l], &us[l], &uds[l], &qdds[l]);
                }
                let p: [&[f64]; LANES] = std::array::from_fn(|l| ps[l].as_slice());
                for wide in [false, true] {
                    let used = shoal::model::lanes::set_wide(wide);
                    if wide && !used {
                        continue;
                    }
                    let mut c = LaneCoupling::default();
                    assert!(model.coupling_batch(mode, p, &s, vel, &mut c));
                    let mut cs = [Coupling::default(); LANES];
                    assert!(model.coupling_lanes(
                        mode,
                        p,
                        std::array::from_fn(|l| qs[l].as_slice()),
                        std::array::from_fn(|l| us[l].as_slice()),
                        std::array::from_fn(|l| uds[l].as_slice()),
                        std::array::from_fn(|l| qdds[l].as_slice()),
                        vel,
                        &mut cs,
                    ));
                    for l in 0..LANES {
                        for (via, got) in [("coupling_batch", c.lane(l)), ("coupling_lanes", cs[l])]
                        {
                            let e = &scalar[l];
                            let bits =
                                |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                            let flat = |c: &Coupling| {
                                let mut v = Vec::new();
                                v.extend(c.momentum);
                                v.extend(c.dp0);
                                v.extend(c.dp_da.iter().flatten());
                                v.extend(c.dp_dud[..nu].iter().flatten());
                                v.extend(&c.udot0[..nu]);
                                v.extend(c.udot_da[..nu].iter().flatten());
                                v.extend(&c.qdot[..nq]);
                                v
                            };
                            assert_eq!(
                                bits(&flat(&got)),
                                bits(&flat(e)),
                                "model `{}` mode {mode} lane {l} via {via} (wide = {used})",
                                d.name
                            );
                        }
                    }
                    checked += 1;
                }
            }
        }
    }
    shoal::model::lanes::set_wide(true);
    assert!(checked >= 100, "{checked} batches checked");
}

#[test]
fn robot_coordinates_alone_are_the_robot_states_coordinates() {
    use shoal::dynamics::system::{Gait, Robot};
    let mut r = rng(31);
    let mut checked = 0;
    for model in shoal::model::all() {
        let d = model.descriptor();
        if !d.platform {
            continue;
        }
        let robots: Vec<Robot> = (0..4)
            .map(|i| {
                let mut rb = Robot::new(*model).unwrap();
                if i % 2 == 1 {
                    // the last coordinate that takes a gait (a joint)
                    let gait = Gait {
                        amplitude: 0.4,
                        frequency: 1.3,
                        phase: 0.2 * i as f64,
                        offset: 0.1,
                        fourier: None,
                    };
                    let ok = d
                        .coordinates
                        .iter()
                        .rev()
                        .any(|c| rb.prescribe(c.name, gait).is_ok());
                    assert!(ok, "{}: no coordinate takes a gait", d.name);
                }
                rb
            })
            .collect();
        let sys = System::new(Platform::Free { mass: 1.0 }, robots);
        for _ in 0..20 {
            let t = r.gen_range(0.0..20.0);
            let y: Vec<f64> = (0..sys.initial_state().len())
                .map(|_| r.gen_range(-2.0..2.0))
                .collect();
            for i in 0..sys.robots.len() {
                let mut q = [0.0; shoal::model::MAX_Q];
                let n = sys.robot_q_into(t, &y, i, &mut q);
                let s = sys.robot_state(t, &y, i);
                let (a, b): (Vec<u64>, Vec<u64>) = (
                    q[..n].iter().map(|v| v.to_bits()).collect(),
                    s.q().iter().map(|v| v.to_bits()).collect(),
                );
                assert_eq!(a, b, "{} robot {i} at t = {t}", d.name);
                checked += 1;
            }
        }
    }
    assert!(checked >= 160, "{checked} robots checked");
}
