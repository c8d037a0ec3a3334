//! Variable-step, variable-order Adams method (orders 1 to 12): an Adams-Bashforth predictor of
//! order `k`, one evaluation, the Adams-Moulton corrector of order `k + 1` and one more
//! evaluation (PECE, with local extrapolation), in the modified divided-difference form of
//! Shampine & Gordon (*Computer Solution of Ordinary Differential Equations*, 1975; Hairer,
//! Norsett & Wanner, *Solving ODEs I*, III.5 and III.7).
//!
//! - Two right-hand sides per accepted step, one per rejected step, whatever the order.
//! - The coefficients are computed for the actual step sequence (no interpolation onto a
//!   constant grid), so a change of step size costs no accuracy.
//! - The order and step-size strategy is Shampine & Gordon's (`DE`/`STEP`): a start phase that
//!   raises the order and doubles the step until the first rejection or the first lowering of
//!   the order; then the order moves by at most one per step, chosen from the error estimates
//!   at orders `k - 2` to `k + 1` normalized to a constant step, and the step is doubled, kept,
//!   or cut by a factor in [0.5, 0.9].
//! - Dense output inside the last step integrates the corrector's interpolation polynomial,
//!   of the method's order `k + 1`, and needs no further evaluation.
//! - After [`Adams::reset_derivative`] (the right-hand side changed discontinuously), the
//!   history is dropped and the method starts again at order 1.
//!
//! A multistep method pays for its history once per step, not once per stage, so it wins where
//! a right-hand side is expensive against the state's length and the solution is smooth over
//! many steps; it loses on problems that restart often (a held control command, waypoint
//! switches). Checked in `tests/integrator.rs` against closed-form solutions (order, dense
//! output, stops).

use crate::dynamics::common::{
    check_finite, trial_step, IntegrationError, Rhs, StartingStep, Stats, Tolerances,
};

/// The highest order (Shampine & Gordon's).
pub const MAX_ORDER: usize = 12;
/// Differences kept: `phi[0..=MAX_ORDER + 1]`.
const NPHI: usize = MAX_ORDER + 2;
/// 1 / q, q = 1..=NPHI + 1.
const INV: [f64; NPHI + 1] = {
    let mut v = [0.0; NPHI + 1];
    let mut q = 0;
    while q < NPHI + 1 {
        v[q] = 1.0 / (q + 1) as f64;
        q += 1;
    }
    v
};

/// Integrator state: the current point, the divided differences of the right-hand side along
/// the past steps, the last step's data for dense output, and statistics.
pub struct Adams {
    pub tol: Tolerances,
    pub t: f64,
    pub y: Vec<f64>,
    pub stats: Stats,
    /// The next step to try (0 before the first).
    h: f64,
    /// The order of the next step.
    k: usize,
    /// How many differences `phi[0..hist]` are valid at the current point (0: a fresh start).
    hist: usize,
    /// `phi[j]` = phi_j(n), the modified divided differences at the current point `t_n`.
    phi: Vec<Vec<f64>>,
    /// `psi[j]` = t_n - t_(n-1-j).
    psi: [f64; NPHI],
    /// The right-hand side at the current point, and whether it is valid.
    f: Vec<f64>,
    f_valid: bool,
    /// Whether `phi` still holds the last step's start and waits for `f` (at the step's end).
    pending: bool,
    /// Start phase: order up and step doubled every step.
    phase1: bool,
    /// Steps taken with the present step size (at most the last order + 1).
    ns: usize,
    h_old: f64,
    k_old: usize,
    /// Consecutive rejections.
    fails: usize,
    /// |gamma*_j|: the constant-step Adams-Moulton error constants.
    gstar: [f64; NPHI],
    // the last accepted step, for dense output and for the update at the next step
    y_prev: Vec<f64>,
    t_prev: f64,
    h_prev: f64,
    k_prev: usize,
    m_prev: usize,
    /// phi_k(n + 1) from the predicted evaluation: the corrector's difference.
    corr: Vec<f64>,
    // work vectors
    yp: Vec<f64>,
    fp: Vec<f64>,
    sum: Vec<f64>,
    sc: Vec<f64>,
    /// The coefficients of the step being tried (reused while they fit) and of the last
    /// accepted step.
    coef: Box<Coefficients>,
    prev: Box<Coefficients>,
    /// The `c_(j,q)` rows the coefficients' `g`s come from (see [`CTable`]).
    table: Box<CTable>,
}

/// Root-mean-square of `v * w` (`w` the inverse weights).
#[inline(always)]
fn rms_w(v: impl Iterator<Item = f64>, w: &[f64]) -> f64 {
    let n = w.len().max(1) as f64;
    (v.zip(w)
        .map(|(x, w)| {
            let e = x * w;
            e * e
        })
        .sum::<f64>()
        / n)
        .sqrt()
}

/// Entries `s .. s + W` of [`predict`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn predict_block<const W: usize>(
    yp: &mut [f64],
    sum: &mut [f64],
    y: &[f64],
    phi: &[Vec<f64>],
    hgb: &[f64],
    beta: &[f64],
    s: usize,
) {
    let mut p: [f64; W] = y[s..s + W].try_into().expect("W entries");
    let mut q = [0.0; W];
    for ((v, &a), &b) in phi.iter().zip(hgb).zip(beta) {
        let v: &[f64; W] = v[s..s + W].try_into().expect("W entries");
        for ((p, q), v) in p.iter_mut().zip(q.iter_mut()).zip(v) {
            *p += a * v;
            *q += b * v;
        }
    }
    yp[s..s + W].copy_from_slice(&p);
    sum[s..s + W].copy_from_slice(&q);
}

wide_pass! {
    /// The predictor `yp = y + sum_j hgb_j phi_j` and `sum = sum_j beta_j phi_j`, over the
    /// differences `j < hgb.len()`, added entry by entry in that order; a block of entries
    /// stays in registers over all the differences.
    fn predict(yp: &mut [f64], sum: &mut [f64], y: &[f64], phi: &[Vec<f64>], hgb: &[f64], beta: &[f64]) {
        let k = hgb.len();
        in_blocks!(yp.len(), predict_block(&mut *yp, &mut *sum, y, &phi[..k], hgb, &beta[..k]));
    }
}

wide_pass! {
    /// The corrector's difference `corr = fp - sum` and the inverse error weights
    /// `w = 1 / (atol + rtol max(|y|, |yp|))`.
    fn difference_and_weights(corr: &mut [f64], w: &mut [f64], fp: &[f64], sum: &[f64], y: &[f64], yp: &[f64], atol: f64, rtol: f64) {
        for ((c, p), s) in corr.iter_mut().zip(fp).zip(sum) {
            *c = p - s;
        }
        for ((w, a), b) in w.iter_mut().zip(y).zip(yp) {
            *w = 1.0 / (atol + rtol * a.abs().max(b.abs()));
        }
    }
}

wide_pass! {
    /// The root-mean-square norms, with inverse weights `w`, of `c`, `c + b1 p1` and
    /// `c + b1 p1 + b2 p2`.
    fn norms3(c: &[f64], p1: &[f64], p2: &[f64], b1: f64, b2: f64, w: &[f64]) -> (f64, f64, f64) {
        let (mut s0, mut s1, mut s2) = (0.0, 0.0, 0.0);
        for (((c, v1), v2), w) in c.iter().zip(p1).zip(p2).zip(w) {
            let e1 = c + b1 * v1;
            let e2 = e1 + b2 * v2;
            let (a0, a1, a2) = (c * w, e1 * w, e2 * w);
            s0 += a0 * a0;
            s1 += a1 * a1;
            s2 += a2 * a2;
        }
        let n = w.len().max(1) as f64;
        ((s0 / n).sqrt(), (s1 / n).sqrt(), (s2 / n).sqrt())
    }
}

wide_pass! {
    /// `y = yp + hg corr`.
    fn correct(y: &mut [f64], yp: &[f64], corr: &[f64], hg: f64) {
        for ((y, p), c) in y.iter_mut().zip(yp).zip(corr) {
            *y = p + hg * c;
        }
    }
}

/// Entries `s .. s + W` of [`advance`].
#[inline(always)]
fn advance_block<const W: usize>(
    phi: &mut [Vec<f64>],
    cur: &mut [f64],
    f: &[f64],
    beta: &[f64],
    s: usize,
) {
    let m = beta.len();
    let mut c: [f64; W] = f[s..s + W].try_into().expect("W entries");
    for (p, &b) in phi[..m].iter_mut().zip(beta) {
        let p: &mut [f64; W] = (&mut p[s..s + W]).try_into().expect("W entries");
        for (p, c) in p.iter_mut().zip(c.iter_mut()) {
            let old = b * *p;
            *p = *c;
            *c -= old;
        }
    }
    phi[m][s..s + W].copy_from_slice(&c);
    cur[s..s + W].copy_from_slice(&c);
}

wide_pass! {
    /// The differences at a step's end from those at its start (`phi_j` times `beta_j`) and the
    /// right-hand side there: `phi_0 = f`, `phi_j = phi_(j-1) - beta_(j-1) phi_(j-1)(old)`, for
    /// `j <= beta.len()`, entry by entry in that order (a block of entries in registers over
    /// all the differences); `cur` is work space.
    fn advance(phi: &mut [Vec<f64>], cur: &mut [f64], f: &[f64], beta: &[f64]) {
        in_blocks!(f.len(), advance_block(&mut *phi, &mut *cur, f, beta));
    }
}

/// The step's coefficients for a step `h` at order `k` after the steps in `psi`, with `m`
/// differences: `psi_j(n)`, `beta_j(n)`, `alpha_j(n)`, `g_j(n)` and `sigma_j(n)`.
#[derive(Clone, Copy)]
struct Coefficients {
    h: f64,
    k: usize,
    m: usize,
    psi_in: [f64; NPHI],
    psi: [f64; NPHI],
    beta: [f64; NPHI],
    /// `alpha[j - 1]` = alpha_j = h / psi_j(n), j = 1..=k + 1.
    alpha: [f64; NPHI],
    g: [f64; NPHI],
    /// `sigma[j]` = sigma_j (1-based).
    sigma: [f64; NPHI + 1],
}

/// The table of `c_(j,q)` behind the `g` coefficients, kept across steps: row `j` (from
/// `alpha_1 .. alpha_j`) holds `c_(j,q)` for `q = 1 ..= len[j]`. A step whose first `alpha`s
/// are those of the rows (the step size kept for a few steps: `alpha_1 = 1` always, `alpha_2`
/// while the step stays, ...) reuses those rows, and extends them where its order is higher,
/// instead of running the recurrence from `c_(0,q) = 1/q` again. Each entry is the same
/// operation on the same operands either way, so the same bits (tested).
#[derive(Clone)]
struct CTable {
    rows: [[f64; NPHI + 1]; NPHI + 1],
    len: [usize; NPHI + 1],
    /// `alpha[j - 1]`, the `alpha_j` row `j` was computed with.
    alpha: [f64; NPHI],
    /// Rows `1 ..= valid` are consistent with `alpha` (those of the last computation).
    valid: usize,
}

impl CTable {
    fn new() -> Self {
        let mut rows = [[0.0; NPHI + 1]; NPHI + 1];
        rows[0] = INV;
        let mut len = [0; NPHI + 1];
        len[0] = NPHI + 1;
        CTable {
            rows,
            len,
            alpha: [0.0; NPHI],
            valid: 0,
        }
    }

    /// `g[j] = c_(j,1)`, `j = 1 ..= k`, for `alpha` (`alpha[j - 1]` = `alpha_j`): rows
    /// `1 ..= k` brought to `k + 1 - j` entries each. Returns how many rows were kept.
    fn g_into(&mut self, alpha: &[f64; NPHI], k: usize, g: &mut [f64; NPHI]) -> usize {
        // rows that can stay: their alphas are this step's, bit for bit
        let mut keep = 0;
        while keep < self.valid.min(k) && self.alpha[keep].to_bits() == alpha[keep].to_bits() {
            keep += 1;
        }
        for j in 1..=k {
            let need = k + 1 - j;
            let from = if j <= keep { self.len[j].min(need) } else { 0 };
            let a = alpha[j - 1];
            let (done, rest) = self.rows.split_at_mut(j);
            let (above, row) = (&done[j - 1], &mut rest[0]);
            // c_(j,q) = c_(j-1,q) - alpha_j c_(j-1,q+1)
            for q in from..need {
                row[q] = above[q] - a * above[q + 1];
            }
            if j > keep {
                self.alpha[j - 1] = a;
                self.len[j] = need;
            } else {
                self.len[j] = self.len[j].max(need);
            }
            g[j] = row[0];
        }
        self.valid = k;
        keep
    }
}

impl Coefficients {
    /// Fits no step (its `h` is NaN).
    const NONE: Coefficients = Coefficients {
        h: f64::NAN,
        k: 0,
        m: 0,
        psi_in: [0.0; NPHI],
        psi: [0.0; NPHI],
        beta: [0.0; NPHI],
        alpha: [0.0; NPHI],
        g: [0.0; NPHI],
        sigma: [0.0; NPHI + 1],
    };

    #[cfg(test)]
    fn new(h: f64, k: usize, m: usize, psi_old: &[f64; NPHI]) -> Self {
        let mut c = Coefficients::NONE;
        c.compute(h, k, m, psi_old, &mut CTable::new());
        c
    }

    /// Fill in the coefficients (the entries the step reads; the others keep stale values),
    /// the `g`s through `table` (which keeps the rows a later step can reuse).
    fn compute(&mut self, h: f64, k: usize, m: usize, psi_old: &[f64; NPHI], table: &mut CTable) {
        // (the caller's bounds, said again so that the loops below need no bounds checks)
        let k = k.clamp(1, MAX_ORDER);
        let m = m.min(k + 1);
        let c = self;
        c.h = h;
        c.k = k;
        c.m = m;
        c.psi_in[..k].copy_from_slice(&psi_old[..k]);
        c.psi[0] = h;
        for j in 1..=k {
            c.psi[j] = h + psi_old[j - 1];
        }
        c.beta[0] = 1.0;
        for j in 1..m {
            c.beta[j] = c.beta[j - 1] * c.psi[j - 1] / psi_old[j - 1];
        }
        for j in 0..=k {
            c.alpha[j] = h / c.psi[j];
        }
        // g_j = c_(j,1): c_(0,q) = 1/q, c_(j,q) = c_(j-1,q) - alpha_j c_(j-1,q+1)
        c.g[0] = 1.0;
        let _kept = table.g_into(&c.alpha, k, &mut c.g);
        // sigma_1 = 1, sigma_(i+1) = i alpha_i sigma_i
        c.sigma[1] = 1.0;
        for i in 1..=k {
            c.sigma[i + 1] = i as f64 * c.alpha[i - 1] * c.sigma[i];
        }
    }

    /// Whether these are the coefficients for `(h, k, m)` after `psi_old` (the same inputs, so
    /// the same bits).
    fn fits(&self, h: f64, k: usize, m: usize, psi_old: &[f64; NPHI]) -> bool {
        self.h == h && self.k == k && self.m == m && self.psi_in[..k] == psi_old[..k]
    }
}

impl Adams {
    pub fn new(t0: f64, y0: Vec<f64>, tol: Tolerances) -> Self {
        let n = y0.len();
        let z = || vec![0.0; n];
        // gamma*_0 = 1, sum_{i=0..=j} gamma*_i / (j + 1 - i) = 0 for j >= 1
        let mut g = [0.0f64; NPHI];
        g[0] = 1.0;
        for j in 1..NPHI {
            let s: f64 = (0..j).map(|i| g[i] / (j + 1 - i) as f64).sum();
            g[j] = -s;
        }
        Adams {
            tol,
            t: t0,
            y: y0,
            stats: Stats::default(),
            h: 0.0,
            k: 1,
            hist: 0,
            phi: (0..NPHI).map(|_| z()).collect(),
            psi: [0.0; NPHI],
            f: z(),
            f_valid: false,
            pending: false,
            phase1: true,
            ns: 0,
            h_old: 0.0,
            k_old: 0,
            fails: 0,
            gstar: g.map(f64::abs),
            y_prev: z(),
            t_prev: t0,
            h_prev: 0.0,
            k_prev: 0,
            m_prev: 0,
            corr: z(),
            yp: z(),
            fp: z(),
            sum: z(),
            sc: z(),
            coef: Box::new(Coefficients::NONE),
            prev: Box::new(Coefficients::NONE),
            table: Box::new(CTable::new()),
        }
    }

    /// The step size the next step will try \[s\].
    pub fn step_size(&self) -> f64 {
        self.h
    }

    /// The order the next step will use.
    pub fn order(&self) -> usize {
        self.k
    }

    /// Forget the history; call after the right-hand side changed discontinuously. The next
    /// step starts again at order 1 (the last step's dense output stays available).
    pub fn reset_derivative(&mut self) {
        self.f_valid = false;
        self.hist = 0;
        self.pending = false;
        self.k = 1;
        self.phase1 = true;
        self.ns = 0;
        self.fails = 0;
        self.h = 0.0;
    }

    fn eval<R: Rhs>(
        stats: &mut Stats,
        f: &mut R,
        t: f64,
        y: &[f64],
        out: &mut [f64],
    ) -> Result<(), IntegrationError> {
        stats.rhs_evaluations += 1;
        f.eval(t, y, out).map_err(|e| IntegrationError::Rhs {
            t,
            message: e.message,
            state: y.to_vec(),
        })?;
        check_finite(t, out, y)
    }

    /// A first step for order 1 (Hairer's heuristic, with the exponent of a first-order
    /// method): one more evaluation.
    fn initial_step<R: Rhs>(&mut self, f: &mut R, t_end: f64) -> Result<f64, IntegrationError> {
        let s = StartingStep::new(self.t, t_end, &self.y, &self.f, &self.tol);
        s.euler_point(&self.y, &self.f, &mut self.yp);
        Self::eval(&mut self.stats, f, self.t + s.h0(), &self.yp, &mut self.fp)?;
        Ok(s.finish(self.t, t_end, &self.tol, &self.f, &self.fp, f64::sqrt))
    }

    /// Take one accepted step towards `t_end` (never past it). Returns the new time.
    pub fn step<R: Rhs>(&mut self, f: &mut R, t_end: f64) -> Result<f64, IntegrationError> {
        check_finite(self.t, &self.y, &self.y)?;
        self.begin(f)?;
        if self.h == 0.0 {
            self.h = self.initial_step(f, t_end)?;
        }
        loop {
            let (h, last) = trial_step(self.h, self.t, t_end, &self.tol, &self.y)?;
            let t = self.t;
            let k = self.k;
            debug_assert!(k >= 1 && k <= self.hist && k <= MAX_ORDER);
            // differences with a known beta: those the predictor, the corrector and the
            // estimate at order k + 1 use
            let m = self.hist.min(k + 1);
            // the step's coefficients (kept while the step and the order stay: a constant step
            // reuses them)
            let reuse = self.prev.fits(h, k, m, &self.psi);
            if !reuse {
                self.coef.compute(h, k, m, &self.psi, &mut self.table);
            }
            let ns = if h != self.h_old {
                1
            } else if self.ns <= self.k_old {
                self.ns + 1
            } else {
                self.ns
            };
            let est = self.trial(f, t, h, k, reuse)?;
            if !est.err.is_finite() {
                return Err(IntegrationError::NonFinite {
                    t,
                    index: 0,
                    value: est.err,
                    state: self.yp.clone(),
                });
            }
            if est.err > 1.0 {
                self.reject(t, h, est)?;
                continue;
            }
            let t_new = if last { t_end } else { t + h };
            self.accept(
                f,
                Trial {
                    t,
                    t_new,
                    h,
                    k,
                    m,
                    ns,
                    reuse,
                },
                est,
            )?;
            return Ok(self.t);
        }
    }

    /// The start of a step: `f` at the current point, and the differences brought up to it
    /// (a fresh start has one point and order 1; otherwise the last step's differences are
    /// advanced with the `f` at its end).
    fn begin<R: Rhs>(&mut self, f: &mut R) -> Result<(), IntegrationError> {
        if !self.f_valid {
            Self::eval(&mut self.stats, f, self.t, &self.y, &mut self.f)?;
            self.f_valid = true;
        }
        if self.hist == 0 {
            // a fresh start: one point, order 1
            self.phi[0].copy_from_slice(&self.f);
            self.hist = 1;
            self.k = 1;
            self.phase1 = true;
            self.ns = 0;
            self.h_old = 0.0;
            self.k_old = 0;
            // (and a first step, below: `reset_derivative` set `h` to 0)
        } else if self.pending {
            // the differences at the last step's end, from its start's and f there
            let m = self.m_prev;
            advance(&mut self.phi, &mut self.sum, &self.f, &self.prev.beta[..m]);
            self.hist = (m + 1).min(NPHI);
            self.psi = self.prev.psi;
        }
        self.pending = false;
        Ok(())
    }

    /// Predict a step of `h` at order `k`, evaluate there, and estimate the local error at
    /// orders `k`, `k - 1` and `k - 2` (the order the step would drop to, `knew`).
    fn trial<R: Rhs>(
        &mut self,
        f: &mut R,
        t: f64,
        h: f64,
        k: usize,
        reuse: bool,
    ) -> Result<Estimates, IntegrationError> {
        let c: &Coefficients = if reuse { &self.prev } else { &self.coef };
        let (g, beta, sigma) = (&c.g, &c.beta, &c.sigma);
        // predict: yp = y + h sum_(j<k) g_j beta_j phi_j; sum = sum_(j<k) beta_j phi_j
        let mut hgb = [0.0; NPHI];
        for j in 0..k {
            hgb[j] = h * g[j] * beta[j];
        }
        predict(
            &mut self.yp,
            &mut self.sum,
            &self.y,
            &self.phi[..k],
            &hgb[..k],
            &beta[..k],
        );
        Self::eval(&mut self.stats, f, t + h, &self.yp, &mut self.fp)?;
        difference_and_weights(
            &mut self.corr,
            &mut self.sc,
            &self.fp,
            &self.sum,
            &self.y,
            &self.yp,
            self.tol.atol,
            self.tol.rtol,
        );
        // (inverse weights)
        let sc = &self.sc;
        // the differences at orders k, k - 1 and k - 2 in one pass (those below order 1
        // are not used)
        let (p1, p2) = (
            &self.phi[k.saturating_sub(1)],
            &self.phi[k.saturating_sub(2)],
        );
        let (b1, b2) = (beta[k.saturating_sub(1)], beta[k.saturating_sub(2)]);
        let (ek, ekm1, ekm2) = norms3(&self.corr, p1, p2, b1, b2, sc);
        let err = h * (g[k] - g[k - 1]).abs() * ek;
        let erk = h * sigma[k + 1] * self.gstar[k] * ek;
        let erkm1 = if k >= 2 {
            h * sigma[k] * self.gstar[k - 1] * ekm1
        } else {
            0.0
        };
        let erkm2 = if k >= 3 {
            h * sigma[k - 1] * self.gstar[k - 2] * ekm2
        } else {
            0.0
        };
        let mut knew = k;
        if k >= 3 {
            if erkm1.max(erkm2) <= erk {
                knew = k - 1;
            }
        } else if k == 2 && erkm1 <= 0.5 * erk {
            knew = 1;
        }
        Ok(Estimates {
            err,
            erk,
            erkm1,
            knew,
        })
    }

    /// A rejected trial: halve the step; order 1 from the third failure in a row, and from
    /// the fourth the step the estimate asks for.
    fn reject(&mut self, t: f64, h: f64, est: Estimates) -> Result<(), IntegrationError> {
        let Estimates { erk, mut knew, .. } = est;
        self.stats.rejected_steps += 1;
        self.phase1 = false;
        self.fails += 1;
        let mut r = 0.5;
        if self.fails >= 3 {
            knew = 1;
        }
        if self.fails > 3 && 0.5 < 0.25 * erk {
            r = (0.5 / erk).sqrt();
        }
        self.k = knew;
        self.h = r * h;
        if self.h < self.tol.h_min {
            return Err(IntegrationError::StepSizeUnderflow {
                t,
                h: self.h,
                state: self.y.clone(),
            });
        }
        Ok(())
    }

    /// An accepted trial: correct (order k + 1), evaluate there, and choose the next step's
    /// order and size.
    fn accept<R: Rhs>(
        &mut self,
        f: &mut R,
        tr: Trial,
        est: Estimates,
    ) -> Result<(), IntegrationError> {
        let Trial {
            t,
            t_new,
            h,
            k,
            m,
            ns,
            reuse,
        } = tr;
        let Estimates {
            erk, erkm1, knew, ..
        } = est;
        let c: &Coefficients = if reuse { &self.prev } else { &self.coef };
        let (g, beta) = (&c.g, &c.beta);
        let hg = h * g[k];
        std::mem::swap(&mut self.y_prev, &mut self.y);
        correct(&mut self.y, &self.yp, &self.corr, hg);
        Self::eval(&mut self.stats, f, t_new, &self.y, &mut self.f)?;
        self.stats.steps += 1;
        self.fails = 0;
        self.t_prev = t;
        self.h_prev = h;
        self.k_prev = k;
        self.m_prev = m;
        self.pending = true;
        self.t = t_new;
        self.ns = ns;
        self.h_old = h;
        self.k_old = k;

        // the order of the next step
        let mut erk = erk;
        if knew == k - 1 || k == MAX_ORDER {
            self.phase1 = false;
        }
        if self.phase1 {
            self.k = k + 1;
        } else if knew == k - 1 {
            self.k = k - 1;
            erk = erkm1;
        } else if k < m && k < ns {
            // the estimate at order k + 1 (steps constant long enough for it to hold):
            // phi_(k+1)(n+1) = phi_k(n+1) - beta_k phi_k(n), phi_k(n+1) with the corrected f
            let b = beta[k];
            let pk = &self.phi[k];
            let erkp1 = h
                * self.gstar[k + 1]
                * rms_w(
                    self.corr
                        .iter()
                        .zip(self.f.iter().zip(&self.fp))
                        .zip(pk)
                        .map(|((c, (f, p)), v)| c + (f - p) - b * v),
                    &self.sc,
                );
            if k == 1 {
                if erkp1 < 0.5 * erk {
                    self.k = 2;
                    erk = erkp1;
                }
            } else if erkm1 <= erk.min(erkp1) {
                self.k = k - 1;
                erk = erkm1;
            } else if erkp1 < erk && k < MAX_ORDER {
                self.k = k + 1;
                erk = erkp1;
            }
        }
        // the next step: doubled, kept, or cut to what the estimate at the new order asks
        let kn = self.k;
        self.h = if self.phase1 || 0.5 >= erk * 2f64.powi(kn as i32 + 1) {
            2.0 * h
        } else if 0.5 >= erk {
            h
        } else {
            let r = (0.5 / erk).powf(1.0 / (kn as f64 + 1.0));
            h * r.clamp(0.5, 0.9)
        };
        if !reuse {
            // the step's coefficients become the last step's (for its dense output and
            // the next step's update)
            std::mem::swap(&mut self.prev, &mut self.coef);
        }
        Ok(())
    }

    /// Dense output inside the last accepted step, `t` in `[t_prev, t]`: the corrector's
    /// interpolation polynomial, integrated from the step's start.
    #[allow(clippy::needless_range_loop)]
    pub fn dense(&self, t: f64, out: &mut [f64]) {
        if self.h_prev == 0.0 {
            out.copy_from_slice(&self.y);
            return;
        }
        let h = self.h_prev;
        let s = (t - self.t_prev) / h;
        let k = self.k_prev;
        // G_j(s) = int_0^s P_j, P_j(x) = prod_(i=1..=j) (1 - alpha_i (1 - x)), as coefficients
        let mut p = [0.0f64; NPHI + 1];
        p[0] = 1.0;
        let mut gs = [0.0f64; NPHI];
        for j in 0..=k {
            if j > 0 {
                let a = self.prev.alpha[j - 1];
                // p *= (1 - a) + a x
                for d in (0..=j).rev() {
                    let lower = if d > 0 { p[d - 1] } else { 0.0 };
                    p[d] = (1.0 - a) * p[d] + a * lower;
                }
            }
            let mut acc = 0.0;
            let mut pow = s;
            for (d, pd) in p.iter().enumerate().take(j + 1) {
                acc += pd * pow / (d + 1) as f64;
                pow *= s;
            }
            gs[j] = h * acc;
        }
        let mut w = [0.0f64; NPHI];
        for j in 0..k {
            w[j] = gs[j] * self.prev.beta[j];
        }
        for (i, o) in out.iter_mut().enumerate() {
            let mut acc = self.y_prev[i] + gs[k] * self.corr[i];
            for (j, wj) in w.iter().enumerate().take(k) {
                acc += wj * self.phi[j][i];
            }
            *o = acc;
        }
    }

    /// Start of the last accepted step.
    pub fn t_prev(&self) -> f64 {
        self.t_prev
    }

    /// The order `k` of the last accepted step's predictor (its corrector has order `k + 1`).
    pub fn last_order(&self) -> usize {
        self.k_prev
    }
}

/// A trial step's error estimates (Shampine and Gordon): at order `k` (`err`, the step's
/// test, and `erk`) and `k - 1` (`erkm1`), and the order the estimates would drop to.
#[derive(Debug, Clone, Copy)]
struct Estimates {
    err: f64,
    erk: f64,
    erkm1: f64,
    knew: usize,
}

/// What an accepted trial step needs from [`Adams::step`]: its start, end and size, its order
/// `k` and differences `m`, the steps `ns` taken at this size, and whether it reused the last
/// step's coefficients.
#[derive(Debug, Clone, Copy)]
struct Trial {
    t: f64,
    t_new: f64,
    h: f64,
    k: usize,
    m: usize,
    ns: usize,
    reuse: bool,
}

#[cfg(test)]
mod tests {
    //! Claims: the divided-difference coefficients are exact for the step sequence actually
    //! taken. An Adams-Bashforth predictor over `k` points integrates a polynomial
    //! right-hand side of degree `< k` exactly, and the Adams-Moulton corrector over `k + 1`
    //! points one of degree `<= k`, for any step lengths; so does the dense output, which is
    //! the corrector's polynomial. "Exactly" is to rounding: the values are O(1), the
    //! differences are sums of at most 13 terms of O(1), so 1e-12 absolute is a bound with
    //! room to spare, and a wrong coefficient shows at 1e-4 or worse.
    use super::*;

    /// The blocked passes `predict` and `advance` give bit for bit what one pass over the state
    /// per difference gives, for every length from 0 to 40 (each split into blocks of 16, 8,
    /// 4, 2 and 1) and orders 1 to 12, with AVX where the processor has it and without.
    #[test]
    fn blocked_passes_are_one_pass_per_difference_bit_for_bit() {
        let _switch = crate::model::lanes::SWITCH
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        let mut rng = crate::model::lanes::XorShift(0x2545_f491_4f6c_dd1d);
        let mut next = || rng.spread(2);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for wide in [true, false] {
            crate::model::lanes::set_wide(wide);
            for n in 0..=40 {
                for k in 1..=12 {
                    let phi: Vec<Vec<f64>> =
                        (0..=k).map(|_| (0..n).map(|_| next()).collect()).collect();
                    let y: Vec<f64> = (0..n).map(|_| next()).collect();
                    let f: Vec<f64> = (0..n).map(|_| next()).collect();
                    let hgb: Vec<f64> = (0..k).map(|_| next()).collect();
                    let beta: Vec<f64> = (0..k).map(|_| next()).collect();
                    // predict, one difference at a time
                    let (mut yp0, mut sum0) = (y.clone(), vec![0.0; n]);
                    for j in 0..k {
                        for i in 0..n {
                            yp0[i] += hgb[j] * phi[j][i];
                            sum0[i] += beta[j] * phi[j][i];
                        }
                    }
                    let (mut yp, mut sum) = (vec![f64::NAN; n], vec![f64::NAN; n]);
                    predict(&mut yp, &mut sum, &y, &phi[..k], &hgb, &beta);
                    assert_eq!(bits(&yp), bits(&yp0), "predict yp, n {n}, k {k}");
                    assert_eq!(bits(&sum), bits(&sum0), "predict sum, n {n}, k {k}");
                    // advance over m = k differences
                    let mut phi0 = phi.clone();
                    let mut cur0 = f.clone();
                    for j in 0..k {
                        for (p, c) in phi0[j].iter_mut().zip(cur0.iter_mut()) {
                            let old = beta[j] * *p;
                            *p = *c;
                            *c -= old;
                        }
                    }
                    phi0[k].copy_from_slice(&cur0);
                    let mut phi1 = phi.clone();
                    let mut cur = vec![f64::NAN; n];
                    advance(&mut phi1, &mut cur, &f, &beta);
                    for j in 0..=k {
                        assert_eq!(
                            bits(&phi1[j]),
                            bits(&phi0[j]),
                            "advance phi_{j}, n {n}, k {k}"
                        );
                    }
                }
            }
        }
        crate::model::lanes::set_wide(true);
    }

    const C: [f64; 6] = [0.3, -1.2, 0.7, 0.25, -0.11, 0.05];

    /// f(t) = sum_(i <= d) C_i t^i
    fn f(t: f64, d: usize) -> f64 {
        C[..=d].iter().rev().fold(0.0, |acc, c| acc * t + c)
    }

    /// Its antiderivative from 0.
    fn big_f(t: f64, d: usize) -> f64 {
        (0..=d)
            .map(|i| C[i] * t.powi(i as i32 + 1) / (i + 1) as f64)
            .sum()
    }

    #[test]
    fn coefficients_integrate_polynomials_exactly_for_any_steps() {
        // step lengths that change by up to 4x from one step to the next
        let hs = [
            0.1, 0.13, 0.07, 0.2, 0.05, 0.11, 0.3, 0.09, 0.15, 0.12, 0.04, 0.16, 0.1, 0.25, 0.08,
            0.14,
        ];
        for d in 0..C.len() {
            let mut phi = vec![vec![f(0.0, d)]; NPHI];
            let mut psi = [0.0; NPHI];
            let mut hist = 1;
            let mut t = 0.0;
            let mut cur = vec![0.0];
            let mut checked = 0;
            for &h in &hs {
                let exact = big_f(t + h, d) - big_f(t, d);
                for k in 1..=hist.min(MAX_ORDER) {
                    let m = hist.min(k + 1);
                    let c = Coefficients::new(h, k, m, &psi);
                    let pred: f64 = (0..k).map(|j| h * c.g[j] * c.beta[j] * phi[j][0]).sum();
                    let sum: f64 = (0..k).map(|j| c.beta[j] * phi[j][0]).sum();
                    let corr = pred + h * c.g[k] * (f(t + h, d) - sum);
                    if k > d {
                        assert!((pred - exact).abs() < 1e-12, "d {d} k {k}: {pred} {exact}");
                        checked += 1;
                    }
                    if k >= d {
                        assert!((corr - exact).abs() < 1e-12, "d {d} k {k}: {corr} {exact}");
                        checked += 1;
                    }
                }
                // the history moves on at the highest order it allows
                let k = hist.min(MAX_ORDER);
                let m = hist.min(k + 1);
                let c = Coefficients::new(h, k, m, &psi);
                advance(&mut phi, &mut cur, &[f(t + h, d)], &c.beta[..m]);
                hist = (m + 1).min(NPHI);
                psi = c.psi;
                t += h;
            }
            assert!(checked > 50, "degree {d}: only {checked} checks");
        }
    }

    /// Claim: coefficients computed through a table kept across steps (rows reused while the
    /// step sizes stay, extended when the order rises) are bit for bit those computed from a
    /// fresh table, over a step sequence that keeps, halves and doubles the step and moves the
    /// order up and down; and rows were indeed reused (the check is not vacuous).
    #[test]
    fn a_kept_table_gives_the_fresh_coefficients_bit_for_bit() {
        let hs = [
            0.1, 0.1, 0.1, 0.1, 0.1, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.1, 0.05, 0.05, 0.05,
            0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.07, 0.07, 0.07, 0.07,
        ];
        let ks = [
            1, 2, 3, 4, 5, 6, 7, 8, 8, 9, 10, 11, 7, 5, 6, 7, 9, 12, 12, 11, 12, 10, 12, 12, 3, 4,
            6, 9, 12,
        ];
        let mut table = CTable::new();
        let mut psi = [0.0; NPHI];
        let (mut kept, mut extended) = (0, 0);
        for (&h, &k) in hs.iter().zip(&ks) {
            let m = (k + 1).min(NPHI);
            let fresh = Coefficients::new(h, k, m, &psi);
            let before = table.clone();
            let mut c = Coefficients::NONE;
            c.compute(h, k, m, &psi, &mut table);
            let mut g = [0.0; NPHI];
            let keep = before.clone().g_into(&c.alpha, k, &mut g);
            kept += keep;
            extended += (1..=keep).filter(|&j| before.len[j] < k + 1 - j).count();
            for j in 0..=k {
                assert_eq!(c.g[j].to_bits(), fresh.g[j].to_bits(), "h {h} k {k}: g_{j}");
            }
            psi = c.psi;
        }
        assert!(
            kept > 40 && extended > 5,
            "rows kept {kept}, extended {extended}"
        );
    }

    #[test]
    fn constant_steps_give_the_classical_coefficients() {
        // Adams-Bashforth in backward differences: 1, 1/2, 5/12, 3/8, 251/720, 95/288;
        // |gamma*|: 1, 1/2, 1/12, 1/24, 19/720, 3/160
        let h = 0.1;
        let psi: [f64; NPHI] = std::array::from_fn(|j| (j + 1) as f64 * h);
        let c = Coefficients::new(h, 5, 6, &psi);
        let ab = [1.0, 0.5, 5.0 / 12.0, 3.0 / 8.0, 251.0 / 720.0, 95.0 / 288.0];
        for (j, want) in ab.iter().enumerate() {
            assert!((c.g[j] - want).abs() < 1e-15, "g_{j} = {}", c.g[j]);
            assert!((c.beta[j.min(5)] - 1.0).abs() < 1e-15);
        }
        let a = Adams::new(0.0, vec![0.0], Tolerances::default());
        let gs = [1.0, 0.5, 1.0 / 12.0, 1.0 / 24.0, 19.0 / 720.0, 3.0 / 160.0];
        for (j, want) in gs.iter().enumerate() {
            assert!((a.gstar[j] - want).abs() < 1e-16, "gamma*_{j}");
        }
    }

    #[test]
    fn dense_output_is_exact_for_polynomials_of_the_order() {
        // y' = f(t) of degree 3: every step whose corrector has order >= 4 (predictor order
        // k >= 3) is exact, and so is its dense output from the step's start
        let d = 3;
        let tol = Tolerances {
            rtol: 1e-6,
            atol: 1e-8,
            ..Tolerances::default()
        };
        let mut it = Adams::new(0.0, vec![0.0], tol);
        let mut rhs =
            |t: f64, _y: &[f64], dy: &mut [f64]| -> Result<(), crate::dynamics::common::RhsError> {
                dy[0] = f(t, d);
                Ok(())
            };
        let (mut a, mut b) = ([0.0], [0.0]);
        let mut checked = 0;
        while it.t < 3.0 {
            it.step(&mut rhs, 3.0).unwrap();
            if it.last_order() < d {
                continue;
            }
            let t0 = it.t_prev();
            it.dense(t0, &mut a);
            for s in [0.25, 0.5, 0.9, 1.0] {
                let tm = t0 + s * (it.t - t0);
                it.dense(tm, &mut b);
                let want = big_f(tm, d) - big_f(t0, d);
                assert!((b[0] - a[0] - want).abs() < 1e-12, "at {tm}");
                checked += 1;
            }
        }
        assert!(checked >= 8, "only {checked} checks");
    }

    #[test]
    fn a_reset_starts_again_at_order_one() {
        let mut it = Adams::new(0.0, vec![1.0], Tolerances::default());
        let mut rhs =
            |_t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), crate::dynamics::common::RhsError> {
                dy[0] = -y[0];
                Ok(())
            };
        for _ in 0..40 {
            it.step(&mut rhs, 10.0).unwrap();
        }
        assert!(it.order() > 3, "order {} after 40 steps", it.order());
        let (t, y) = (it.t, it.y[0]);
        let mut before = [0.0];
        it.dense(0.5 * (it.t_prev() + t), &mut before);
        it.reset_derivative();
        let mut after = [0.0];
        it.dense(0.5 * (it.t_prev() + t), &mut after);
        assert_eq!(
            before, after,
            "the last step's dense output survives a reset"
        );
        it.step(&mut rhs, 10.0).unwrap();
        assert_eq!(it.last_order(), 1);
        assert!((it.y[0] - y * (-(it.t - t)).exp()).abs() < 1e-9);
    }
}
