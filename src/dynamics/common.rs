//! What the three integrators share: tolerances, errors and statistics, the right-hand-side
//! trait, and the step helpers (the trial step's length, a Runge-Kutta stage as one blocked
//! pass, the check for non-finite values). [`super::integrator`] (Dopri5 and the method
//! choice), `super::dop853` and `super::adams` import from here and never from each other.

/// Integration tolerances and limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance (typical 1e-10).
    pub rtol: f64,
    /// Absolute tolerance (typical 1e-12).
    pub atol: f64,
    /// Largest step \[s\].
    pub h_max: f64,
    /// Smallest step \[s\] before the run stops with [`IntegrationError::StepSizeUnderflow`].
    pub h_min: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            rtol: 1e-10,
            atol: 1e-12,
            h_max: f64::INFINITY,
            h_min: 1e-14,
        }
    }
}

/// Why a step could not be taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IntegrationError {
    /// The right-hand side or the state held NaN or infinity.
    #[error("non-finite value at t = {t}: component {index} = {value}")]
    NonFinite {
        t: f64,
        index: usize,
        value: f64,
        state: Vec<f64>,
    },
    /// The step size fell below `h_min`.
    #[error("step size underflow at t = {t} (h = {h:e})")]
    StepSizeUnderflow { t: f64, h: f64, state: Vec<f64> },
    /// The right-hand side itself reported an error.
    #[error("right-hand side failed at t = {t}: {message}")]
    Rhs {
        t: f64,
        message: String,
        state: Vec<f64>,
    },
}

/// Step statistics.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[non_exhaustive]
pub struct Stats {
    pub steps: usize,
    pub rejected_steps: usize,
    pub rhs_evaluations: usize,
}

/// Why a right-hand side could not be evaluated (its own words).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct RhsError {
    pub message: String,
}

/// The right-hand side `dy = f(t, y)`; an `Err` stops the run.
pub trait Rhs {
    fn eval(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError>;
}

impl<F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), RhsError>> Rhs for F {
    fn eval(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), RhsError> {
        self(t, y, dy)
    }
}

/// The length of the next trial step from the wanted `h` (capped by `h_max`, stretched or cut
/// to land on `t_end`) and whether it is the last; an underflow below `h_min` stops the run.
/// Shared by the three methods.
pub(crate) fn trial_step(
    h: f64,
    t: f64,
    t_end: f64,
    tol: &Tolerances,
    y: &[f64],
) -> Result<(f64, bool), IntegrationError> {
    let mut h = h.min(tol.h_max);
    let last = t + h >= t_end || (t_end - t - h) < 1e-12 * t_end.abs().max(1.0);
    if last {
        h = t_end - t;
    }
    if h < tol.h_min && !last {
        return Err(IntegrationError::StepSizeUnderflow {
            t,
            h,
            state: y.to_vec(),
        });
    }
    Ok((h, last))
}

/// `out = base + sum_j (h a_j) k_j` for the terms `(j, a_j)` of `row`, entry by entry and term
/// by term in `row`'s order (`base` absent: from 0.0): an explicit Runge-Kutta stage, or a
/// combination of stages. The same operations per entry, in the same order, as one pass over
/// the state per term, so the same bits; but the running sums of a block of 16 entries stay in
/// registers over all the terms, and the whole is compiled for AVX where the processor has it.
#[inline]
pub(crate) fn stage_sum(
    out: &mut [f64],
    base: Option<&[f64]>,
    k: &[Vec<f64>],
    row: &[(usize, f64)],
    h: f64,
) {
    /// Entries `s .. s + W`.
    #[inline(always)]
    fn block<const W: usize>(
        out: &mut [f64],
        base: Option<&[f64]>,
        k: &[Vec<f64>],
        row: &[(usize, f64)],
        h: f64,
        s: usize,
    ) {
        let mut acc = [0.0; W];
        if let Some(b) = base {
            acc.copy_from_slice(&b[s..s + W]);
        }
        for &(j, a) in row {
            let ha = h * a;
            let kj: &[f64; W] = k[j][s..s + W].try_into().expect("W entries");
            for (o, kv) in acc.iter_mut().zip(kj) {
                *o += ha * kv;
            }
        }
        out[s..s + W].copy_from_slice(&acc);
    }
    wide_pass! {
        fn blocks(out: &mut [f64], base: Option<&[f64]>, k: &[Vec<f64>], row: &[(usize, f64)], h: f64) {
            in_blocks!(out.len(), block(&mut *out, base, k, row, h));
        }
    }
    blocks(out, base, k, row, h)
}

/// `Err(NonFinite)` naming the first entry of `v` (a right-hand side at `t`, from `state`)
/// that is infinite or NaN. Inlined into each stage: the search for the entry, and the error,
/// only when one is there.
#[inline(always)]
#[allow(clippy::eq_op)] // `x - x` on purpose: 0 or NaN
pub(crate) fn check_finite(t: f64, v: &[f64], state: &[f64]) -> Result<(), IntegrationError> {
    // `x - x` is +0 for every finite x (subnormals and -0 included) and NaN for an infinity or
    // a NaN, and a sum of +0s is +0 while a NaN stays: four running sums of `x - x` (vector
    // lanes)
    let mut acc = [0.0f64; 4];
    let mut blocks = v.chunks_exact(4);
    for b in &mut blocks {
        for (a, x) in acc.iter_mut().zip(b) {
            *a += x - x;
        }
    }
    for (a, x) in acc.iter_mut().zip(blocks.remainder()) {
        *a += x - x;
    }
    if (acc[0] + acc[1]) + (acc[2] + acc[3]) == 0.0 {
        return Ok(());
    }
    first_non_finite(t, v, state)
}

/// [`check_finite`]'s search, once an entry is known not to be finite.
#[cold]
#[inline(never)]
fn first_non_finite(t: f64, v: &[f64], state: &[f64]) -> Result<(), IntegrationError> {
    if let Some((index, &value)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(IntegrationError::NonFinite {
            t,
            index,
            value,
            state: state.to_vec(),
        });
    }
    Ok(())
}

/// Hairer's starting step size (Hairer, Norsett and Wanner, *Solving Ordinary Differential
/// Equations I*, II.4), shared by the three methods: from `y` and `f0 = f(t, y)` a first guess
/// `h0`, then, from `f1 = f(t + h0, y + h0 f0)` (one evaluation, which the method makes into
/// its own buffers), the step `min(100 h0, (0.01 / max(d1, d2))^(1/(p+1)))` for a method of
/// order `p`, within `h_max` and the distance to `t_end`.
pub(crate) struct StartingStep {
    /// `atol + rtol |y|`, per component.
    sc: Vec<f64>,
    /// RMS of `f0 / sc`.
    d1: f64,
    h0: f64,
}

/// Root-mean-square of `v / sc`.
fn rms_scaled(v: impl Iterator<Item = f64>, sc: &[f64]) -> f64 {
    let n = sc.len().max(1) as f64;
    (v.zip(sc).map(|(x, s)| (x / s).powi(2)).sum::<f64>() / n).sqrt()
}

impl StartingStep {
    /// The weights and the first guess `h0` at `(t, y)` with `f0 = f(t, y)`.
    pub(crate) fn new(t: f64, t_end: f64, y: &[f64], f0: &[f64], tol: &Tolerances) -> Self {
        let sc: Vec<f64> = y.iter().map(|y| tol.atol + tol.rtol * y.abs()).collect();
        let d0 = rms_scaled(y.iter().copied(), &sc);
        let d1 = rms_scaled(f0.iter().copied(), &sc);
        let h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        let h0 = h0.min((t_end - t).abs()).min(tol.h_max);
        StartingStep { sc, d1, h0 }
    }

    /// The first guess.
    pub(crate) fn h0(&self) -> f64 {
        self.h0
    }

    /// The explicit Euler point `y + h0 f0`, where the method evaluates `f1`.
    pub(crate) fn euler_point(&self, y: &[f64], f0: &[f64], out: &mut [f64]) {
        for ((o, y), d) in out.iter_mut().zip(y).zip(f0) {
            *o = y + self.h0 * d;
        }
    }

    /// The step, from `f1 = f(t + h0, y + h0 f0)`; `root` is the method's `x^(1/(p+1))`.
    pub(crate) fn finish(
        &self,
        t: f64,
        t_end: f64,
        tol: &Tolerances,
        f0: &[f64],
        f1: &[f64],
        root: impl Fn(f64) -> f64,
    ) -> f64 {
        let h0 = self.h0;
        let d2 = rms_scaled(f1.iter().zip(f0).map(|(a, b)| a - b), &self.sc) / h0;
        let d1 = self.d1;
        let h1 = if d1.max(d2) <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            root(0.01 / d1.max(d2))
        };
        (100.0 * h0).min(h1).min(tol.h_max).min((t_end - t).abs())
    }
}
