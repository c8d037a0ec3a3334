//! Regression against the paper's closed forms (Section II), as corrected in docs/physics.md.
//!
//! Claims:
//! - the generated `pdot` equals `(Mars p + Venus alphadot) alphadot / (4 Earth sin alpha)` to
//!   1e-10 relative at >= 1000 random states and parameter sets (`|sin alpha| >= 1e-3`);
//! - the printed form (`sin alpha` in the numerator) disagrees, by the factor `sin^2 alpha`;
//! - the generated momentum `p` equals the paper's `J_h alphadot + (rho . qdot)/4`;
//! - the reconstruction equations (with `cos alpha` restored) match;
//! - the derived field of the paper chart is the paper's `circlearrowleft`; both printed fields
//!   are annihilated by both constraints, with `Delta` as printed.

mod common;
use common::*;
use rand::Rng;
use shoal::generated::two_link as tl;

const N: usize = 1500;

/// Random admissible state in the paper chart: (theta, alpha, alphadot, p).
fn sample(r: &mut rand::rngs::SmallRng) -> Option<(f64, f64, f64, f64)> {
    let th: f64 = r.gen_range(-3.2..3.2);
    let a: f64 = r.gen_range(-3.0..3.0);
    if a.sin().abs() < 1e-3 {
        return None;
    }
    Some((th, a, r.gen_range(-2.0..2.0), r.gen_range(-5.0..5.0)))
}

fn kernel(p: &tl::Params, th: f64, a: f64, ad: f64, mom: f64) -> tl::PaperPdotOut {
    tl::paper_pdot(
        p,
        &tl::PaperPdotIn {
            x: 0.3,
            y: -0.7,
            theta: th,
            alpha: a,
            alphadot: ad,
            p: mom,
        },
    )
}

#[test]
fn pdot_matches_corrected_closed_form() {
    let mut r = rng(1);
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    while checked < N {
        let p = random_params(&mut r);
        let Some((th, a, ad, mom)) = sample(&mut r) else {
            continue;
        };
        let got = kernel(&p, th, a, ad, mom).pdot;
        let want = pdot_corrected(&p, a, ad, mom);
        // scale: the size of the terms that make up the closed form
        let scale = (mars(&p, a) * mom * ad)
            .abs()
            .max((venus(&p, a) * ad * ad).abs())
            / (4.0 * earth(&p, a) * a.sin()).abs();
        let e = rel(got, want, scale.max(want.abs()));
        worst = worst.max(e);
        assert!(e <= 1e-10, "pdot mismatch at alpha={a}, alphadot={ad}, p={mom}: got {got}, want {want} (rel {e:e})");
        checked += 1;
    }
    assert!(checked >= 1000);
    eprintln!("pdot: {checked} states, worst relative error {worst:e}");
}

#[test]
fn handcoded_baseline_is_the_corrected_closed_form() {
    let mut r = rng(5);
    for _ in 0..500 {
        let p = random_params(&mut r);
        let Some((_, a, ad, mom)) = sample(&mut r) else {
            continue;
        };
        let want = pdot_corrected(&p, a, ad, mom);
        let got = shoal::handcoded::pdot(&p, a, ad, mom);
        assert!(
            rel(
                got,
                want,
                ((mars(&p, a) * mom * ad).abs() + (venus(&p, a) * ad * ad).abs())
                    / (4.0 * earth(&p, a) * a.sin()).abs()
                    + want.abs()
            ) < 1e-9,
            "{got} vs {want}"
        );
    }
}

#[test]
fn handcoded_reconstruction_and_pdot_only_kernel_agree_with_paper_pdot() {
    // The benchmark baselines compute what the generated kernels compute: the hand-coded
    // pdot + reconstruction against the generated `paper_pdot`, the `keep = ["pdot"]` kernel
    // against its pdot output (and it does not read theta: the normal form dropped it).
    let mut r = rng(6);
    let mut checked = 0;
    while checked < 500 {
        let p = random_params(&mut r);
        let Some((th, a, ad, mom)) = sample(&mut r) else {
            continue;
        };
        let k = kernel(&p, th, a, ad, mom);
        let hand = shoal::handcoded::pdot_reconstruction(&p, th, a, ad, mom);
        let want = [k.pdot, k.xdot, k.ydot, k.thetadot, k.alphadot];
        let only_at = |theta: f64| {
            tl::paper_pdot_only(
                &p,
                &tl::PaperPdotOnlyIn {
                    x: 0.0,
                    y: 0.0,
                    theta,
                    alpha: a,
                    alphadot: ad,
                    p: mom,
                },
            )
        };
        let only = only_at(th);
        // Bit-identical at another heading: theta is not read at all.
        assert_eq!(only.pdot.to_bits(), only_at(th + 1.234).pdot.to_bits());
        let scale = |v: f64| {
            v.abs()
                + ((mars(&p, a) * mom * ad).abs() + (venus(&p, a) * ad * ad).abs())
                    / (4.0 * earth(&p, a) * a.sin()).abs()
                + (mom.abs() + ad.abs()) * 10.0
        };
        for (i, (h, w)) in hand.iter().zip(&want).enumerate() {
            assert!(
                rel(*h, *w, scale(*w)) < 1e-9,
                "output {i}: hand {h} vs generated {w}"
            );
        }
        assert!(rel(only.pdot, k.pdot, scale(k.pdot)) < 1e-12);
        checked += 1;
    }
}

#[test]
fn printed_pdot_disagrees_by_sin_squared() {
    let mut r = rng(2);
    let mut disagree = 0;
    let mut total = 0;
    while total < 200 {
        let p = random_params(&mut r);
        let Some((th, a, ad, mom)) = sample(&mut r) else {
            continue;
        };
        let got = kernel(&p, th, a, ad, mom).pdot;
        let printed = pdot_printed(&p, a, ad, mom);
        total += 1;
        if got.abs() < 1e-9 {
            continue;
        }
        // printed = got * sin^2(alpha): the two differ unless sin^2 alpha = 1
        assert!(rel(printed, got * a.sin().powi(2), got.abs()) < 1e-9);
        if rel(printed, got, got.abs()) > 1e-3 {
            disagree += 1;
        }
    }
    assert!(
        disagree > 150,
        "the printed form should disagree at most states ({disagree}/200)"
    );
}

#[test]
fn momentum_and_reconstruction_match_paper() {
    let mut r = rng(3);
    let mut checked = 0;
    while checked < N {
        let p = random_params(&mut r);
        let Some((th, a, ad, mom)) = sample(&mut r) else {
            continue;
        };
        let out = kernel(&p, th, a, ad, mom);
        let rec = reconstruction(&p, th, a, ad, mom);
        let scale = out
            .xdot
            .abs()
            .max(out.ydot.abs())
            .max(out.thetadot.abs())
            .max(1e-3);
        for (g, w, n) in [
            (out.xdot, rec[0], "xdot"),
            (out.ydot, rec[1], "ydot"),
            (out.thetadot, rec[2], "thetadot"),
        ] {
            assert!(
                rel(g, w, scale) < 1e-10,
                "{n}: got {g}, want {w} at alpha={a}"
            );
        }
        assert!((out.alphadot - ad).abs() < 1e-12 * ad.abs().max(1.0));
        // p from the full velocities, generated and printed, both equal the chart momentum
        let qd = [out.xdot, out.ydot, out.thetadot, ad];
        let gen_p = tl::paper_momentum(
            &p,
            &tl::PaperMomentumIn {
                x: 0.0,
                y: 0.0,
                theta: th,
                alpha: a,
                xdot: qd[0],
                ydot: qd[1],
                thetadot: qd[2],
                alphadot: qd[3],
            },
        )
        .p;
        let printed_p = momentum_printed(&p, th, a, qd);
        let sc = mom.abs().max(1.0);
        assert!(rel(gen_p, mom, sc) < 1e-10, "generated p {gen_p} vs {mom}");
        assert!(
            rel(printed_p, mom, sc) < 1e-9,
            "printed p {printed_p} vs {mom} at alpha={a}"
        );
        checked += 1;
    }
}

#[test]
fn fields_match_paper_and_satisfy_constraints() {
    let mut r = rng(4);
    for _ in 0..500 {
        let p = random_params(&mut r);
        let Some((th, a, _, _)) = sample(&mut r) else {
            continue;
        };
        let (circ, vee) = paper_fields(&p, th, a);
        for f in [circ, vee] {
            let res = tl::residuals(
                &p,
                &tl::ResidualsIn {
                    x: 0.0,
                    y: 0.0,
                    theta: th,
                    alpha: a,
                    xdot: f[0],
                    ydot: f[1],
                    thetadot: f[2],
                    alphadot: f[3],
                },
            );
            let sc = f.iter().map(|x| x.abs()).fold(1.0, f64::max);
            assert!(
                res.tail.abs() < 1e-12 * sc && res.head.abs() < 1e-12 * sc,
                "field {f:?} violates a constraint: {res:?}"
            );
        }
        // The field of `w` in the paper chart (alphadot = 0, thetadot = 1) is circlearrowleft:
        // with alphadot = 0 the reconstruction is w * circlearrowleft for some w > 0.
        let out = kernel(&p, th, a, 0.0, 1.0);
        let w = out.thetadot;
        assert!(w > 0.0);
        for (g, c) in [(out.xdot, circ[0]), (out.ydot, circ[1])] {
            assert!(rel(g, w * c, (w * c).abs().max(1e-9)) < 1e-10);
        }
        // Delta as printed equals 2 (4 sin^2 alpha + (lambda_h + lambda_t cos alpha)^2)
        let s = p.lambda_h + p.lambda_t * a.cos();
        assert!(rel(delta(&p, a), 2.0 * (4.0 * a.sin().powi(2) + s * s), 1.0) < 1e-12);
    }
}
