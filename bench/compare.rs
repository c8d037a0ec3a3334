//! Side-by-side timings for `bench/compare`: one line per figure with both numbers and their
//! ratio. Absolute times are noisy on shared machines; the ratios are the claim.
use std::hint::black_box;
use std::time::Instant;

use shoal::dynamics::system::{Platform, Robot, System};
use shoal::generated::two_link as tl;
use shoal::scenario::shorthand::{typical, Joint};

/// The paper's robot: `two_link` at its typical parameters, at the origin.
fn paper(joint: Joint) -> shoal::dynamics::system::Robot {
    typical(&shoal::generated::two_link::MODEL, joint).expect("two_link has the shorthand")
}

fn ns_per<F: FnMut(u64) -> f64>(n: u64, mut f: F) -> f64 {
    let mut acc = 0.0;
    let t0 = Instant::now();
    for i in 0..n {
        acc += f(i);
    }
    black_box(acc);
    t0.elapsed().as_secs_f64() * 1e9 / n as f64
}

fn peak_rss_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

fn main() {
    let p = tl::Params::TYPICAL;
    // calls per kernel timing (COMPARE_EVALS, default 2 x 10^7; `bench/compare quick` sets fewer)
    let n: u64 = std::env::var("COMPARE_EVALS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20_000_000);
    // 1a. pdot alone: the `keep = ["pdot"]` kernel against the hand-coded closed form.
    let gen = ns_per(n, |i| {
        let a = 0.3 + (i % 100) as f64 * 1e-3;
        tl::paper_pdot_only(
            black_box(&p),
            &tl::PaperPdotOnlyIn {
                x: 0.0,
                y: 0.0,
                theta: 0.2,
                alpha: a,
                alphadot: 0.5,
                p: 1.1,
            },
        )
        .pdot
    });
    let hand = ns_per(n, |i| {
        let a = 0.3 + (i % 100) as f64 * 1e-3;
        shoal::handcoded::pdot(black_box(&p), a, 0.5, 1.1)
    });
    println!(
        "kernel pdot: generated paper_pdot_only {gen:.2} ns/eval ({} ops), hand-coded pdot {hand:.2} ns/eval (73 ops), ratio generated/hand {:.2}",
        tl::PAPER_PDOT_ONLY_OPS.total(),
        gen / hand
    );
    // 1a'. the same kernel prepared: its parameter-only statements computed once, outside the
    // loop (a robot's parameters do not change during a run).
    let prep = tl::prepare_paper_pdot_only(&p);
    let genp = ns_per(n, |i| {
        let a = 0.3 + (i % 100) as f64 * 1e-3;
        tl::paper_pdot_only_prepared(
            black_box(&p),
            black_box(&prep),
            &tl::PaperPdotOnlyIn {
                x: 0.0,
                y: 0.0,
                theta: 0.2,
                alpha: a,
                alphadot: 0.5,
                p: 1.1,
            },
        )
        .pdot
    });
    println!(
        "kernel pdot, prepared: generated paper_pdot_only_prepared {genp:.2} ns/eval ({} ops per call once prepared), hand-coded pdot {hand:.2} ns/eval (73 ops), ratio generated/hand {:.2}",
        tl::PAPER_PDOT_ONLY_OPS.total() - tl::PAPER_PDOT_ONLY_PRELUDE_OPS.total(),
        genp / hand
    );
    // 1b. pdot and the reconstruction (every output used, so none is optimized away).
    let gen5 = ns_per(n, |i| {
        let a = 0.3 + (i % 100) as f64 * 1e-3;
        let o = tl::paper_pdot(
            black_box(&p),
            &tl::PaperPdotIn {
                x: 0.0,
                y: 0.0,
                theta: 0.2,
                alpha: a,
                alphadot: 0.5,
                p: 1.1,
            },
        );
        o.pdot + o.xdot + o.ydot + o.thetadot + o.alphadot
    });
    let hand5 = ns_per(n, |i| {
        let a = 0.3 + (i % 100) as f64 * 1e-3;
        let o = shoal::handcoded::pdot_reconstruction(black_box(&p), 0.2, a, 0.5, 1.1);
        o[0] + o[1] + o[2] + o[3] + o[4]
    });
    println!(
        "kernel pdot + reconstruction: generated paper_pdot {gen5:.2} ns/eval ({} ops), hand-coded {hand5:.2} ns/eval (110 ops), ratio generated/hand {:.2}",
        tl::PAPER_PDOT_OPS.total(),
        gen5 / hand5
    );
    let prep5 = tl::prepare_paper_pdot(&p);
    let gen5p = ns_per(n, |i| {
        let a = 0.3 + (i % 100) as f64 * 1e-3;
        let o = tl::paper_pdot_prepared(
            black_box(&p),
            black_box(&prep5),
            &tl::PaperPdotIn {
                x: 0.0,
                y: 0.0,
                theta: 0.2,
                alpha: a,
                alphadot: 0.5,
                p: 1.1,
            },
        );
        o.pdot + o.xdot + o.ydot + o.thetadot + o.alphadot
    });
    println!(
        "kernel pdot + reconstruction, prepared: generated paper_pdot_prepared {gen5p:.2} ns/eval ({} ops per call once prepared), hand-coded {hand5:.2} ns/eval (110 ops), ratio generated/hand {:.2}",
        tl::PAPER_PDOT_OPS.total() - tl::PAPER_PDOT_PRELUDE_OPS.total(),
        gen5p / hand5
    );
    let reg = ns_per(n, |i| {
        let a = 0.3 + (i % 100) as f64 * 1e-3;
        let o = tl::regular_spring(
            black_box(&p),
            &tl::RegularSpringIn {
                x: 0.0,
                y: 0.0,
                theta: 0.2,
                alpha: a,
                alphadot: 0.5,
                v: 1.1,
                Xdot: 0.0,
                Ydot: 0.0,
                Xddot: 0.1,
                Yddot: 0.0,
            },
        );
        o.vdot + o.alphaddot + o.xdot + o.ydot + o.thetadot
    });
    println!("kernel regular_spring: generated {reg:.2} ns/eval ({} ops); no hand-coded regular-chart form exists in the paper", tl::REGULAR_SPRING_OPS.total());
    // The point bench/sympy_derive.py evaluates its Gibbs-Appell accelerations at.
    let mut pk = tl::Params::TYPICAL;
    pk.k = 1.0;
    pk.c = 0.0;
    let o = tl::appell_spring(
        &pk,
        &tl::AppellSpringIn {
            x: 0.0,
            y: 0.0,
            theta: 0.4,
            alpha: 0.7,
            alphadot: 0.3,
            v: 0.8,
            Xddot: 0.3,
            Yddot: 0.05,
        },
    );
    println!(
        "appell_spring at the SymPy test point: alphaddot {:.17e} vdot {:.17e}",
        o.alphaddot, o.vdot
    );
    let mut base = None;
    for &nr in &[1usize, 10, 100, 1000, 10000] {
        let robots: Vec<Robot> = (0..nr)
            .map(|i| {
                let mut r = paper(Joint::Prescribed {
                    amplitude: 0.785,
                    frequency: 1.0,
                    phase: i as f64 * 0.1,
                });
                r.set_initial("y", 3.0 * i as f64).unwrap();
                r
            })
            .collect();
        let sys = System::new(Platform::Free { mass: 1.0 }, robots);
        let y = sys.initial_state();
        let mut dy = vec![0.0; sys.dim()];
        let reps = (n / 10 / nr as u64).max(20);
        let t = ns_per(reps, |i| {
            sys.rhs(i as f64 * 1e-3, &y, &mut dy, [0.0; 2]);
            dy[4]
        });
        let per = t / nr as f64;
        let b = *base.get_or_insert(per);
        println!(
            "scaling N={nr}: {per:.1} ns per robot per rhs evaluation, ratio to N=1 {:.2}",
            per / b
        );
    }
    if let Some(kb) = peak_rss_kb() {
        println!(
            "peak RSS of this process (up to N=10000): {} MiB",
            kb / 1024
        );
    }
}
