//! The three integrators against closed-form solutions.
//!
//! Claims, each derived from the method's order rather than guessed:
//! - with the step pinned (`h_max` below what the error control would choose, so no step is
//!   rejected and every step has the same length), the global error of a method of order `p`
//!   falls by `2^p` when the step is halved: Dopri5 `p = 5`, DOP853 `p = 8`. We assert the
//!   observed order within `[p - 0.5, p + 1]` (the upper slack: the leading error term of a
//!   pinned-step run can partly cancel);
//! - the dense output between steps has order 4 (Dopri5) and 7 (DOP853): its error at
//!   mid-step falls by at least `2^(q + 1)` per halving for local order `q + 1`, and we assert
//!   an observed order of at least `q + 0.5`;
//! - a non-finite right-hand side stops the run with its time, and a solution that blows up
//!   stops at its blow-up time: no accepted step passes it by more than 1e-6 (the numerical
//!   solution, 1e-10 off, blows up a little later), and the reported time (that of the
//!   stage that overflowed or of the step that could not shrink further) lies within 1e-6 of
//!   it, for both methods.
//! - the Adams method (variable order, so no single observed order) meets the same
//!   tolerance-proportionality, end-point, non-finite and blow-up claims; its coefficients,
//!   for steps of varying length, integrate polynomials of the order's degree exactly (the unit
//!   tests in `src/dynamics/adams.rs`).
use shoal::dynamics::integrator::{IntegrationError, Integrator, Method, Tolerances};

/// y' = cos(t) y, y(0) = 1: y = exp(sin t).
fn f(t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), shoal::dynamics::common::RhsError> {
    dy[0] = t.cos() * y[0];
    Ok(())
}

fn exact(t: f64) -> f64 {
    t.sin().exp()
}

/// Integrate to `t_end` with the step pinned to `h`; returns the final error and the largest
/// dense-output error at the midpoints of the steps.
fn pinned(method: Method, h: f64, t_end: f64) -> (f64, f64) {
    let tol = Tolerances {
        rtol: 1e-1,
        atol: 1e-1,
        h_max: h,
        h_min: 1e-14,
    };
    let mut it = Integrator::new(method, 0.0, vec![1.0], tol);
    let mut rhs = f;
    let mut dense_err: f64 = 0.0;
    let mut out = [0.0];
    let mut steps = 0;
    while it.t() < t_end - 1e-12 {
        let t0 = it.t();
        it.step(&mut rhs, t_end).unwrap();
        steps += 1;
        assert!(
            ((it.t() - t0) - h).abs() < 1e-9 || it.t() == t_end,
            "step not pinned: {}",
            it.t() - t0
        );
        it.prepare_dense(&mut rhs).unwrap();
        let tm = 0.5 * (t0 + it.t());
        it.dense(tm, &mut out);
        dense_err = dense_err.max((out[0] - exact(tm)).abs());
    }
    assert_eq!(it.stats().rejected_steps, 0, "a pinned run rejects no step");
    assert_eq!(it.stats().steps, steps);
    ((it.y()[0] - exact(t_end)).abs(), dense_err)
}

fn observed_orders(method: Method, h: f64) -> (f64, f64) {
    let (e1, d1) = pinned(method, h, 4.0);
    let (e2, d2) = pinned(method, h / 2.0, 4.0);
    ((e1 / e2).log2(), (d1 / d2).log2())
}

#[test]
fn dopri5_has_order_five_and_dense_order_four() {
    let (p, q) = observed_orders(Method::Dopri5, 0.1);
    assert!((4.5..=6.0).contains(&p), "observed order {p}");
    assert!(q >= 4.5, "observed dense order {q}");
}

#[test]
fn dop853_has_order_eight_and_dense_order_seven() {
    // h = 0.4: at smaller steps the error of order 8 meets rounding (1e-16) before halving
    let (p, q) = observed_orders(Method::Dop853, 0.4);
    assert!((7.5..=9.0).contains(&p), "observed order {p}");
    assert!(q >= 7.5, "observed dense order {q}");
}

#[test]
fn dense_output_meets_the_steps_end_points() {
    for method in [Method::Dopri5, Method::Dop853, Method::Adams] {
        let mut it = Integrator::new(method, 0.0, vec![1.0], Tolerances::default());
        let mut rhs = f;
        let mut out = [0.0];
        for _ in 0..5 {
            let t0 = it.t();
            let y0 = it.y()[0];
            it.step(&mut rhs, 10.0).unwrap();
            it.prepare_dense(&mut rhs).unwrap();
            it.dense(t0, &mut out);
            assert!((out[0] - y0).abs() <= 1e-15 * y0.abs(), "{method:?} start");
            it.dense(it.t(), &mut out);
            assert!(
                (out[0] - it.y()[0]).abs() <= 4e-15 * y0.abs(),
                "{method:?} end"
            );
        }
    }
}

#[test]
fn adaptive_runs_reach_the_tolerance() {
    // Tolerance proportionality: the local error per unit step is held at rtol |y|, and this
    // problem's variational equation y' = cos(t) y amplifies it at most by e^2 over any
    // interval, so the global error over [0, 20] is at most about 20 e^2 rtol |y|max.
    for method in [Method::Dopri5, Method::Dop853, Method::Adams] {
        for rtol in [1e-6, 1e-9, 1e-12] {
            let tol = Tolerances {
                rtol,
                atol: rtol * 1e-2,
                ..Tolerances::default()
            };
            let mut it = Integrator::new(method, 0.0, vec![1.0], tol);
            let mut rhs = f;
            while it.t() < 20.0 {
                it.step(&mut rhs, 20.0).unwrap();
            }
            let err = (it.y()[0] - exact(20.0)).abs();
            let bound = 20.0 * 1f64.exp().powi(2) * rtol * 1f64.exp();
            assert!(
                err <= bound,
                "{method:?} rtol {rtol:e}: error {err:e} > {bound:e}"
            );
        }
    }
}

#[test]
fn dop853_needs_fewer_evaluations_at_tight_tolerance() {
    let tol = Tolerances {
        rtol: 1e-12,
        atol: 1e-14,
        ..Tolerances::default()
    };
    let count = |method| {
        let mut it = Integrator::new(method, 0.0, vec![1.0], tol);
        let mut rhs = f;
        while it.t() < 20.0 {
            it.step(&mut rhs, 20.0).unwrap();
        }
        it.stats().rhs_evaluations
    };
    let (a, b) = (count(Method::Dopri5), count(Method::Dop853));
    assert!(b < a, "dop853 {b} rhs against dopri5 {a}");
}

#[test]
fn non_finite_right_hand_side_stops_with_its_time() {
    for method in [Method::Dopri5, Method::Dop853, Method::Adams] {
        let mut it = Integrator::new(method, 0.0, vec![1.0], Tolerances::default());
        let mut rhs =
            |t: f64, _y: &[f64], dy: &mut [f64]| -> Result<(), shoal::dynamics::common::RhsError> {
                dy[0] = if t > 0.5 { f64::NAN } else { 1.0 };
                Ok(())
            };
        let err = loop {
            match it.step(&mut rhs, 1.0) {
                Ok(_) => assert!(it.t() <= 0.5 + 1e-12, "{method:?} stepped past the NaN"),
                Err(e) => break e,
            }
        };
        match err {
            IntegrationError::NonFinite { t, .. } => assert!(t > 0.5 && t <= 1.0),
            e => panic!("{method:?}: {e}"),
        }
    }
}

#[test]
fn blow_up_stops_at_the_blow_up_time() {
    // y' = y^2, y(0) = 1: y = 1 / (1 - t) blows up at t = 1.
    for method in [Method::Dopri5, Method::Dop853, Method::Adams] {
        let mut it = Integrator::new(method, 0.0, vec![1.0], Tolerances::default());
        let mut rhs =
            |_t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), shoal::dynamics::common::RhsError> {
                dy[0] = y[0] * y[0];
                Ok(())
            };
        let err = loop {
            if let Err(e) = it.step(&mut rhs, 2.0) {
                break e;
            }
        };
        let t = match err {
            IntegrationError::NonFinite { t, .. }
            | IntegrationError::StepSizeUnderflow { t, .. } => t,
            e => panic!("{method:?}: {e}"),
        };
        assert!((t - 1.0).abs() < 1e-6, "{method:?} stopped at {t}");
        assert!(
            it.t() < 1.0 + 1e-6,
            "{method:?} accepted a step to {}",
            it.t()
        );
    }
}
