//! Planning a spin-up from rest within a driven platform's limits.
//!
//! A robot at rest cannot hold a steady turn at once: the turn needs a forward speed and a
//! platform that already circles, and the impulse that gives them leaves the platform drifting
//! (measured: peak platform speeds of 6.7 to 18.7 m/s with the joint held and nothing planned,
//! against circles of 1.7 to 4.2 m/s). [`plan_spin_up`] chooses
//! what the law leaves free, the input along the null direction of `c` during the first
//! `window` seconds ([`SpinUp`], which leaves the heading task exact) and the platform's
//! start inside its workspace, so that the whole run keeps a margin inside every limit. It
//! simulates the run itself (the driver with the law, the limits measured but not acting) and
//! minimizes the squared excess over the margins by Levenberg-Marquardt, the Jacobian by
//! forward differences (columns in parallel). The plan is deterministic: the same scenario
//! gives the same plan.

use crate::control::{Controller, HeadingController, Limits, SpinUp};
use crate::dynamics::driver::{run, RunOptions};
use crate::dynamics::system::System;
use rayon::prelude::*;

/// The margins the plan keeps inside the limits: speed and acceleration to this fraction of
/// their limits, the platform's centre to this fraction of the workspace's half-sizes.
pub const SPEED_MARGIN: f64 = 0.9;
pub const ACCEL_MARGIN: f64 = 0.9;
pub const WORKSPACE_MARGIN: f64 = 0.8;

/// Step budget of one planning run (the planned circle from rest, `circle_from_rest.toml`,
/// takes 521 accepted DOP853 steps at rtol 1e-10; a candidate stiffened by the limits would
/// take up to the scenario's own budget).
pub const PLAN_MAX_STEPS: usize = 20_000;

/// What to plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanSpec {
    /// Interior knots of the null-direction input.
    pub knots: usize,
    /// Length of the spin-up \[s\].
    pub window: f64,
    /// Most Levenberg-Marquardt iterations.
    pub max_iterations: usize,
}

impl Default for PlanSpec {
    fn default() -> Self {
        PlanSpec {
            knots: 16,
            window: 4.0,
            max_iterations: 100,
        }
    }
}

/// The plan found.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub spin_up: SpinUp,
    /// The platform's start, relative to the workspace's centre \[m\].
    pub start: [f64; 2],
    /// Squared excess over the margins left (0: every margin kept along the planned run).
    pub excess: f64,
    pub iterations: usize,
    /// Simulated runs it took.
    pub runs: usize,
}

/// Why no plan could be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error("a planned start needs a heading controller with law = \"drift_steering\"")]
    Law,
    #[error("a planned start needs platform limits (max_speed, workspace or max_acceleration): there is nothing to plan for")]
    NoLimits,
    #[error(
        "the spin-up window must be positive and shorter than the run ({window} s of {duration} s)"
    )]
    Window { window: f64, duration: f64 },
}

/// Squared excess residuals of one run over the margins, one set per output sample (a run
/// that stops early counts each missing sample as 10 over every margin).
fn residuals(sys: &System, ctrl: &HeadingController, lim: &Limits, opts: &RunOptions) -> Vec<f64> {
    let n = (opts.duration / opts.output_interval).round() as usize + 1;
    let mut r = Vec::with_capacity(4 * n);
    let relu = |x: f64| x.max(0.0);
    if let Ok(res) = run(sys, Some(Controller::Heading(ctrl.clone())), opts, |_| {}) {
        for s in res.samples.iter().take(n) {
            let v = s.y[2].hypot(s.y[3]);
            let a = s.command.map_or(0.0, |c| c.accel[0].hypot(c.accel[1]));
            r.push(lim.max_speed.map_or(0.0, |m| relu(v - SPEED_MARGIN * m)));
            r.push(
                lim.max_acceleration
                    .map_or(0.0, |m| 0.1 * relu(a - ACCEL_MARGIN * m)),
            );
            for k in 0..2 {
                r.push(lim.half_workspace.map_or(0.0, |h| {
                    relu((s.y[k] - lim.centre[k]).abs() - WORKSPACE_MARGIN * h[k])
                }));
            }
        }
    }
    r.resize(4 * n, 10.0);
    r
}

fn apply(x: &[f64], nk: usize, window: f64, sys: &mut System, ctrl: &mut HeadingController) {
    ctrl.spin_up = Some(SpinUp {
        window,
        knots: x[..nk].to_vec(),
    });
    let c = ctrl.limits.centre;
    sys.set_platform_position([c[0] + x[nk], c[1] + x[nk + 1]]);
}

/// Solve `m d = b` (small, dense, by Gaussian elimination with partial pivoting).
fn solve(mut m: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for c in 0..n {
        let piv = (c..n)
            .max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))
            .expect("n > 0");
        m.swap(c, piv);
        b.swap(c, piv);
        let (top, rest) = m.split_at_mut(c + 1);
        let pivot = &top[c];
        for (i, row) in rest.iter_mut().enumerate() {
            let f = row[c] / pivot[c];
            for (x, p) in row[c..].iter_mut().zip(&pivot[c..]) {
                *x -= f * p;
            }
            b[c + 1 + i] -= f * b[c];
        }
    }
    let mut d = vec![0.0; n];
    for c in (0..n).rev() {
        let sum: f64 = (c + 1..n).map(|k| m[c][k] * d[k]).sum();
        d[c] = (b[c] - sum) / m[c][c];
    }
    d
}

/// Plan the spin-up of `ctrl` (law [`crate::control::Law::DriftSteering`]) on `sys` for a run
/// with `opts`, and set it: `ctrl.spin_up` and the platform's start in `sys`. `progress` gets
/// each iteration's number and squared excess. The planning runs use `opts` with the relative
/// tolerance no tighter than 1e-9; the plan is then checked by the real run.
pub fn plan_spin_up(
    sys: &mut System,
    ctrl: &mut HeadingController,
    opts: &RunOptions,
    spec: PlanSpec,
    mut progress: impl FnMut(usize, f64),
) -> Result<Plan, PlanError> {
    if !matches!(ctrl.law, crate::control::Law::DriftSteering { .. }) {
        return Err(PlanError::Law);
    }
    let lim = &ctrl.limits;
    if lim.max_speed.is_none() && lim.half_workspace.is_none() && lim.max_acceleration.is_none() {
        return Err(PlanError::NoLimits);
    }
    if !(spec.window > 0.0 && spec.window < opts.duration) {
        return Err(PlanError::Window {
            window: spec.window,
            duration: opts.duration,
        });
    }
    let limits = ctrl.limits;
    let mut popts = *opts;
    popts.tol.rtol = opts.tol.rtol.max(1e-9);
    popts.tol.atol = opts.tol.atol.max(1e-11);
    // a candidate that drives the limits into stiff saturation is a bad candidate, not one to
    // integrate to its end: its missing samples count against it
    popts.budget.max_steps = opts.budget.max_steps.min(PLAN_MAX_STEPS);
    let nk = spec.knots;
    let n = nk + 2;
    let eval = |x: &[f64]| {
        let (mut s, mut c) = (sys.clone(), ctrl.clone());
        apply(x, nk, spec.window, &mut s, &mut c);
        // the candidates run without the limits acting (a candidate that breaks them is
        // measured by how far, which the limits' own saturation would hide); the planned run
        // keeps a margin inside them, so they need not act there either
        c.limits = Limits {
            centre: limits.centre,
            size: limits.size,
            ..Limits::default()
        };
        residuals(&s, &c, &limits, &popts)
    };
    let cost = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let mut x = vec![0.0; n];
    let mut r = eval(&x);
    let mut runs = 1;
    let mut mu = 1e-2;
    let mut iterations = 0;
    // forward-difference step: the knots are in m/s^2, the start in m
    let h = 1e-5;
    while iterations < spec.max_iterations {
        let f0 = cost(&r);
        progress(iterations, f0);
        if f0 == 0.0 {
            break;
        }
        iterations += 1;
        let cols: Vec<Vec<f64>> = (0..n)
            .into_par_iter()
            .map(|j| {
                let mut xp = x.clone();
                xp[j] += h;
                let rp = eval(&xp);
                rp.iter().zip(&r).map(|(a, b)| (a - b) / h).collect()
            })
            .collect();
        runs += n;
        let jtj: Vec<Vec<f64>> = (0..n)
            .map(|a| {
                (0..n)
                    .map(|b| cols[a].iter().zip(&cols[b]).map(|(p, q)| p * q).sum())
                    .collect()
            })
            .collect();
        let jtr: Vec<f64> = (0..n)
            .map(|a| cols[a].iter().zip(&r).map(|(p, q)| p * q).sum())
            .collect();
        let mut improved = false;
        for _ in 0..12 {
            let mut m = jtj.clone();
            for (a, row) in m.iter_mut().enumerate() {
                row[a] += mu * (1.0 + jtj[a][a]);
            }
            let d = solve(m, jtr.iter().map(|v| -v).collect());
            let xn: Vec<f64> = x.iter().zip(&d).map(|(a, b)| a + b).collect();
            let rn = eval(&xn);
            runs += 1;
            if xn.iter().all(|v| v.is_finite()) && cost(&rn) < f0 {
                x = xn;
                r = rn;
                mu = (mu / 3.0).max(1e-9);
                improved = true;
                break;
            }
            mu *= 4.0;
        }
        if !improved {
            break;
        }
    }
    apply(&x, nk, spec.window, sys, ctrl);
    Ok(Plan {
        spin_up: ctrl.spin_up.clone().expect("just set"),
        start: [x[nk], x[nk + 1]],
        excess: cost(&r),
        iterations,
        runs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_dense_solve_inverts_a_pivoted_system() {
        let m = vec![
            vec![0.0, 2.0, 1.0],
            vec![1.0, 1.0, 0.0],
            vec![3.0, 0.0, 1.0],
        ];
        let x = [1.0, -2.0, 0.5];
        let b: Vec<f64> = m
            .iter()
            .map(|row| row.iter().zip(&x).map(|(a, b)| a * b).sum())
            .collect();
        let d = solve(m, b);
        for (a, b) in d.iter().zip(&x) {
            assert!((a - b).abs() < 1e-14, "{d:?}");
        }
    }

    #[test]
    fn the_spin_up_input_is_piecewise_linear_and_zero_outside_its_window() {
        let s = SpinUp {
            window: 3.0,
            knots: vec![1.0, -2.0],
        };
        // knots at t = 1 and 2
        assert_eq!(s.at(0.0), 0.0);
        assert_eq!(s.at(1.0), 1.0);
        assert_eq!(s.at(2.0), -2.0);
        assert!((s.at(0.5) - 0.5).abs() < 1e-15);
        assert!((s.at(1.5) + 0.5).abs() < 1e-15);
        assert!((s.at(2.5) + 1.0).abs() < 1e-15);
        assert_eq!(s.at(3.0), 0.0);
        assert_eq!(s.at(-1.0), 0.0);
    }
}
