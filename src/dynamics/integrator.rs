//! Adaptive Dormand-Prince 5(4) integrator with dense output (Hairer, Norsett & Wanner,
//! *Solving ODEs I*, II.4 and II.6).
//!
//! The 8th-order method is in `crate::dynamics::dop853`, the variable-order Adams method in
//! `crate::dynamics::adams`; [`Integrator`] holds one of the three, as the scenario's `method`
//! chooses ([`Method::default_for`] when it names none).
//!
//! Why not an ODE crate: the driver needs to act between accepted steps (the waypoint
//! supervisor switches targets there), to stop on the first non-finite value with the time and
//! the state, to count right-hand-side evaluations exactly, and (for DOP853) to pay for dense
//! output only in steps that hold an output sample; the crates we looked at (`ode_solvers`,
//! `diffsol`) either hide the step loop or bring a much larger dependency for explicit
//! methods of a few hundred lines. All three are checked in `tests/integrator.rs` against
//! closed-form solutions (observed order, dense-output order, stops).

use super::common::{check_finite, stage_sum, trial_step, StartingStep};
pub use super::common::{IntegrationError, Rhs, Stats, Tolerances};

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Dopri5's step-size safety factor: the next step is `SAFETY_DOPRI5 * err^(-1/5)` times this one
/// (after an accepted step between 0.2x and 5x, after a rejected one between 0.2x and 1x).
/// Hairer's `dopri5.f` has 0.9; 0.7, as for DOP853, takes fewer right-hand sides at equal error
/// on the shipped scenarios (`bench/equal_error.py`; the measurements are in
/// `bench/results/speed-history.md`).
pub const SAFETY_DOPRI5: f64 = 0.7;

/// Integrator state: the current point, the last step's dense output and statistics.
pub struct Dopri5 {
    pub tol: Tolerances,
    pub t: f64,
    pub y: Vec<f64>,
    h: f64,
    k: [Vec<f64>; 7],
    fsal_valid: bool,
    ytmp: Vec<f64>,
    ynew: Vec<f64>,
    err: Vec<f64>,
    t_prev: f64,
    h_prev: f64,
    pub stats: Stats,
}

impl Dopri5 {
    /// The step size the next step will try \[s\].
    pub fn step_size(&self) -> f64 {
        self.h
    }
}

impl Dopri5 {
    pub fn new(t0: f64, y0: Vec<f64>, tol: Tolerances) -> Self {
        let n = y0.len();
        let z = || vec![0.0; n];
        Dopri5 {
            tol,
            t: t0,
            y: y0,
            h: 0.0,
            k: [z(), z(), z(), z(), z(), z(), z()],
            fsal_valid: false,
            ytmp: z(),
            ynew: z(),
            err: z(),
            t_prev: t0,
            h_prev: 0.0,
            stats: Stats::default(),
        }
    }

    /// Forget the stored derivative; call after the right-hand side changed discontinuously.
    pub fn reset_derivative(&mut self) {
        self.fsal_valid = false;
    }

    fn rhs<R: Rhs>(
        &mut self,
        f: &mut R,
        t: f64,
        which: usize,
        from_scratch: bool,
    ) -> Result<(), IntegrationError> {
        self.stats.rhs_evaluations += 1;
        let y = if from_scratch { &self.ytmp } else { &self.y };
        f.eval(t, y, &mut self.k[which])
            .map_err(|e| IntegrationError::Rhs {
                t,
                message: e.message,
                state: y.clone(),
            })?;
        check_finite(
            t,
            &self.k[which],
            if from_scratch { &self.ytmp } else { &self.y },
        )
    }

    fn norm(&self, y0: &[f64], y1: &[f64], e: &[f64]) -> f64 {
        let n = y0.len().max(1) as f64;
        let s: f64 = y0
            .iter()
            .zip(y1)
            .zip(e)
            .map(|((a, b), e)| {
                let sc = self.tol.atol + self.tol.rtol * a.abs().max(b.abs());
                (e / sc).powi(2)
            })
            .sum();
        (s / n).sqrt()
    }

    fn initial_step<R: Rhs>(&mut self, f: &mut R, t_end: f64) -> Result<f64, IntegrationError> {
        // Hairer's starting step heuristic, with the exponent of a fifth-order method
        let s = StartingStep::new(self.t, t_end, &self.y, &self.k[0], &self.tol);
        s.euler_point(&self.y, &self.k[0], &mut self.ytmp);
        self.rhs(f, self.t + s.h0(), 1, true)?;
        Ok(
            s.finish(self.t, t_end, &self.tol, &self.k[0], &self.k[1], |x| {
                x.powf(1.0 / 5.0)
            }),
        )
    }

    /// Take one accepted step towards `t_end` (never past it). Returns the new time.
    pub fn step<R: Rhs>(&mut self, f: &mut R, t_end: f64) -> Result<f64, IntegrationError> {
        check_finite(self.t, &self.y, &self.y)?;
        if !self.fsal_valid {
            self.rhs(f, self.t, 0, false)?;
            self.fsal_valid = true;
        }
        if self.h == 0.0 {
            self.h = self.initial_step(f, t_end)?;
        }
        loop {
            let (h, last) = trial_step(self.h, self.t, t_end, &self.tol, &self.y)?;
            let t = self.t;
            let stage = |this: &mut Self, coeffs: &[(usize, f64)]| {
                stage_sum(&mut this.ytmp, Some(&this.y), &this.k, coeffs, h);
            };
            stage(self, &[(0, A21)]);
            self.rhs(f, t + C2 * h, 1, true)?;
            stage(self, &[(0, A31), (1, A32)]);
            self.rhs(f, t + C3 * h, 2, true)?;
            stage(self, &[(0, A41), (1, A42), (2, A43)]);
            self.rhs(f, t + C4 * h, 3, true)?;
            stage(self, &[(0, A51), (1, A52), (2, A53), (3, A54)]);
            self.rhs(f, t + C5 * h, 4, true)?;
            stage(self, &[(0, A61), (1, A62), (2, A63), (3, A64), (4, A65)]);
            self.rhs(f, t + h, 5, true)?;
            stage(self, &[(0, A71), (2, A73), (3, A74), (4, A75), (5, A76)]);
            // ytmp now holds the 5th-order solution; k7 = f(t + h, y_new) (first-same-as-last)
            self.rhs(f, t + h, 6, true)?;
            std::mem::swap(&mut self.ynew, &mut self.ytmp);
            wide_pass! {
                /// The error estimate `h sum_j e_j k_j`, entry by entry.
                fn error(err: &mut [f64], k: &[Vec<f64>], h: f64) {
                    let n = err.len();
                    let k: [&[f64]; 7] = std::array::from_fn(|j| &k[j][..n]);
                    for i in 0..n {
                        err[i] = h
                            * (E1 * k[0][i]
                                + E3 * k[2][i]
                                + E4 * k[3][i]
                                + E5 * k[4][i]
                                + E6 * k[5][i]
                                + E7 * k[6][i]);
                    }
                }
            }
            error(&mut self.err, &self.k, h);
            let err = self.norm(&self.y, &self.ynew, &self.err);
            if !err.is_finite() {
                return Err(IntegrationError::NonFinite {
                    t,
                    index: 0,
                    value: err,
                    state: self.ynew.clone(),
                });
            }
            if err <= 1.0 {
                // the dense output is formed from the step's stages when it is asked for
                // (`dense`): they stay in place until the next step, with k1 and k7 swapped
                // (k[0] = k7 = f at the new point, first same as last; k[6] = the step's k1)
                // and the step's start in `ynew`
                self.t_prev = t;
                self.h_prev = h;
                self.t = if last { t_end } else { t + h };
                std::mem::swap(&mut self.y, &mut self.ynew);
                let (a, b) = self.k.split_at_mut(6);
                std::mem::swap(&mut a[0], &mut b[0]);
                self.stats.steps += 1;
                let fac = (SAFETY_DOPRI5 * err.max(1e-10).powf(-0.2)).clamp(0.2, 5.0);
                self.h = h * fac;
                return Ok(self.t);
            }
            self.stats.rejected_steps += 1;
            let fac = (SAFETY_DOPRI5 * err.powf(-0.2)).clamp(0.2, 1.0);
            self.h = h * fac;
            if self.h < self.tol.h_min {
                return Err(IntegrationError::StepSizeUnderflow {
                    t,
                    h: self.h,
                    state: self.y.clone(),
                });
            }
        }
    }

    /// Dense output inside the last accepted step, `t` in `[t_prev, t]`.
    pub fn dense(&self, t: f64, out: &mut [f64]) {
        if self.h_prev == 0.0 {
            out.copy_from_slice(&self.y);
            return;
        }
        let h = self.h_prev;
        let s = (t - self.t_prev) / h;
        let s1 = 1.0 - s;
        // the step's stages, as `step` left them: k1 in k[6], k7 in k[0], its start in `ynew`
        let (k1, k7) = (&self.k[6], &self.k[0]);
        for (i, o) in out.iter_mut().enumerate() {
            let y0 = self.ynew[i];
            let dy = self.y[i] - y0;
            let bspl = h * k1[i] - dy;
            let c3 = dy - h * k7[i] - bspl;
            let c4 = h
                * (D1 * k1[i]
                    + D3 * self.k[2][i]
                    + D4 * self.k[3][i]
                    + D5 * self.k[4][i]
                    + D6 * self.k[5][i]
                    + D7 * k7[i]);
            *o = y0 + s * (dy + s1 * (bspl + s * (c3 + s1 * c4)));
        }
    }

    /// Start of the last accepted step.
    pub fn t_prev(&self) -> f64 {
        self.t_prev
    }
}

/// The integration method a scenario chooses (`method = "dopri5" | "dop853" | "adams"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Dormand-Prince 5(4), 7 stages (6 per step with first-same-as-last).
    Dopri5,
    /// Dormand-Prince 8(5,3), 12 stages per step, 3 more for a step with an output sample.
    Dop853,
    /// Variable-step, variable-order Adams-Bashforth-Moulton (orders 1 to 12, PECE): two
    /// right-hand sides per step (`crate::dynamics::adams`).
    Adams,
}

impl Method {
    /// Below this `rtol` DOP853 needs less time than Dopri5 on the paper's scenarios (the
    /// crossover of `bench/compare wp` on the school of two and the driven passive robot).
    pub const DOP853_BELOW_RTOL: f64 = 1e-6;

    /// The method a scenario gets when it names none: whichever is faster at its tolerance.
    pub fn default_for(rtol: f64) -> Method {
        if rtol < Self::DOP853_BELOW_RTOL {
            Method::Dop853
        } else {
            Method::Dopri5
        }
    }

    /// The name scenario files use.
    pub fn name(self) -> &'static str {
        match self {
            Method::Dopri5 => "dopri5",
            Method::Dop853 => "dop853",
            Method::Adams => "adams",
        }
    }
}

/// One integrator of either method, behind the accessors the driver uses.
pub enum Integrator {
    Dopri5(Dopri5),
    Dop853(crate::dynamics::dop853::Dop853),
    /// Boxed: its history and coefficients make it four times the others' size.
    Adams(Box<crate::dynamics::adams::Adams>),
}

impl Integrator {
    pub fn new(method: Method, t0: f64, y0: Vec<f64>, tol: Tolerances) -> Self {
        match method {
            Method::Dopri5 => Integrator::Dopri5(Dopri5::new(t0, y0, tol)),
            Method::Dop853 => Integrator::Dop853(crate::dynamics::dop853::Dop853::new(t0, y0, tol)),
            Method::Adams => {
                Integrator::Adams(Box::new(crate::dynamics::adams::Adams::new(t0, y0, tol)))
            }
        }
    }

    pub fn method(&self) -> Method {
        match self {
            Integrator::Dopri5(_) => Method::Dopri5,
            Integrator::Dop853(_) => Method::Dop853,
            Integrator::Adams(_) => Method::Adams,
        }
    }

    /// The current time.
    pub fn t(&self) -> f64 {
        match self {
            Integrator::Dopri5(i) => i.t,
            Integrator::Dop853(i) => i.t,
            Integrator::Adams(i) => i.t,
        }
    }

    /// The current state.
    pub fn y(&self) -> &[f64] {
        match self {
            Integrator::Dopri5(i) => &i.y,
            Integrator::Dop853(i) => &i.y,
            Integrator::Adams(i) => &i.y,
        }
    }

    pub fn stats(&self) -> Stats {
        match self {
            Integrator::Dopri5(i) => i.stats,
            Integrator::Dop853(i) => i.stats,
            Integrator::Adams(i) => i.stats,
        }
    }

    pub fn step_size(&self) -> f64 {
        match self {
            Integrator::Dopri5(i) => i.step_size(),
            Integrator::Dop853(i) => i.step_size(),
            Integrator::Adams(i) => i.step_size(),
        }
    }

    pub fn reset_derivative(&mut self) {
        match self {
            Integrator::Dopri5(i) => i.reset_derivative(),
            Integrator::Dop853(i) => i.reset_derivative(),
            Integrator::Adams(i) => i.reset_derivative(),
        }
    }

    /// Take one accepted step towards `t_end`; returns the new time.
    pub fn step<R: Rhs>(&mut self, f: &mut R, t_end: f64) -> Result<f64, IntegrationError> {
        match self {
            Integrator::Dopri5(i) => i.step(f, t_end),
            Integrator::Dop853(i) => i.step(f, t_end),
            Integrator::Adams(i) => i.step(f, t_end),
        }
    }

    /// Make the last accepted step's dense output available (DOP853 evaluates three more
    /// stages for it, with the right-hand side in force during the step; Dopri5 has it).
    pub fn prepare_dense<R: Rhs>(&mut self, f: &mut R) -> Result<(), IntegrationError> {
        match self {
            Integrator::Dopri5(_) => Ok(()),
            Integrator::Dop853(i) => i.prepare_dense(f),
            Integrator::Adams(_) => Ok(()),
        }
    }

    /// Dense output inside the last accepted step (after [`Integrator::prepare_dense`]).
    pub fn dense(&self, t: f64, out: &mut [f64]) {
        match self {
            Integrator::Dopri5(i) => i.dense(t, out),
            Integrator::Dop853(i) => i.dense(t, out),
            Integrator::Adams(i) => i.dense(t, out),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `stage_sum` gives bit for bit what one pass over the state per term gives (`out = base`,
    /// then `out += (h a_j) k_j` term by term), for every length from 0 to 40 (each way of
    /// splitting into blocks of 16, 8, 4, 2 and 1), with and without a base, and on both code
    /// paths (AVX where the processor has it, and without).
    #[test]
    fn stage_sum_is_one_pass_per_term_bit_for_bit() {
        let _switch = crate::model::lanes::SWITCH
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        let mut rng = crate::model::lanes::XorShift(0x9e37_79b9_7f4a_7c15);
        let mut next = || rng.spread(3);
        for wide in [true, false] {
            crate::model::lanes::set_wide(wide);
            for n in 0..=40 {
                let k: Vec<Vec<f64>> = (0..13).map(|_| (0..n).map(|_| next()).collect()).collect();
                let base: Vec<f64> = (0..n).map(|_| next()).collect();
                // rows that repeat a stage and skip others, as the methods' tables do
                let row: Vec<(usize, f64)> = [0, 3, 4, 4, 9, 12, 1]
                    .iter()
                    .map(|&j| (j, next()))
                    .collect();
                let h = next();
                for with_base in [true, false] {
                    let mut want = if with_base {
                        base.clone()
                    } else {
                        vec![0.0; n]
                    };
                    for &(j, a) in &row {
                        let ha = h * a;
                        for (o, kv) in want.iter_mut().zip(&k[j]) {
                            *o += ha * kv;
                        }
                    }
                    let mut got = vec![f64::NAN; n];
                    stage_sum(&mut got, with_base.then_some(&base[..]), &k, &row, h);
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(
                        bits(&got),
                        bits(&want),
                        "n = {n}, base {with_base}, wide {wide}"
                    );
                }
            }
        }
        crate::model::lanes::set_wide(true);
    }

    /// `check_finite` passes every finite value (the largest, the smallest subnormal, signed
    /// zeros) and reports the first infinity or NaN with its index, wherever it sits.
    #[test]
    fn check_finite_finds_the_first_non_finite_entry() {
        let finite = [
            0.0,
            -0.0,
            1.0,
            -2.5e300,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
        ];
        // with and without AVX
        for wide in [false, true] {
            if crate::model::lanes::set_wide(wide) != wide {
                continue;
            }
            check_finite_cases(&finite);
        }
        crate::model::lanes::set_wide(true);
    }

    fn check_finite_cases(finite: &[f64]) {
        assert!(check_finite(0.0, finite, finite).is_ok());
        for bad in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN, -f64::NAN] {
            // alone (in a block of four or in the tail after the blocks), and before a later NaN
            for trailing in [false, true] {
                for at in 0..=finite.len() {
                    let mut v = finite.to_vec();
                    v.insert(at, bad);
                    if trailing {
                        v.push(f64::NAN);
                    }
                    match check_finite(1.5, &v, &v) {
                        Err(IntegrationError::NonFinite {
                            t, index, value, ..
                        }) => {
                            assert_eq!((t, index), (1.5, at), "{bad} at {at}");
                            assert_eq!(value.to_bits(), bad.to_bits());
                        }
                        other => panic!("{bad} at {at}: {other:?}"),
                    }
                }
            }
        }
    }
}
