//! Adaptive Dormand-Prince 8(5,3) integrator, DOP853, with its 7th-order dense output
//! (Hairer, Norsett & Wanner, *Solving ODEs I*, II.5 and II.6; the coefficients are those of
//! Hairer's published `dop853.f`).
//!
//! Twelve stages per step, one more (first same as last) once a step is accepted, and three
//! more only for a step that an output sample falls in ([`Dop853::prepare_dense`]): a run whose
//! steps are shorter than its output interval does not pay for dense output it never reads.
//! The error estimate is Hairer's: the 5th-order estimate, corrected by the 3rd-order one
//! (`err5^2 / sqrt(err5^2 + 0.01 err3^2)`), and the step-size control is his (the step grows at
//! most 6x and shrinks at most 3x, no growth right after a rejection) but for its safety factor,
//! [`SAFETY`] = 0.7 where his code has 0.9.
//! Checked in `tests/integrator.rs` against closed-form solutions (order, dense output,
//! errors).

// The coefficients are written as Hairer publishes them (30 digits); f64 rounds them.
#![allow(clippy::excessive_precision)]

use crate::dynamics::common::{
    check_finite, stage_sum, trial_step, IntegrationError, Rhs, StartingStep, Stats, Tolerances,
};

/// The step-size controller's safety factor: the next step is `SAFETY * err^(-1/8)` times this
/// one (bounded as above). Hairer's `dop853.f` has 0.9, with which a quarter to a third of the
/// steps on the paper's scenarios are rejected, each wasting 12 right-hand sides; 0.7 takes
/// fewer right-hand sides at equal error (`bench/equal_error.py`; the measurements are in
/// `bench/results/speed-history.md`).
pub const SAFETY: f64 = 0.7;

const C: [f64; 16] = [
    0.0,
    0.526001519587677318785587544488e-01,
    0.789002279381515978178381316732e-01,
    0.118350341907227396726757197510,
    0.281649658092772603273242802490,
    0.333333333333333333333333333333,
    0.25,
    0.307692307692307692307692307692,
    0.651282051282051282051282051282,
    0.6,
    0.857142857142857142857142857142,
    1.0,
    1.0,
    0.1,
    0.2,
    0.777777777777777777777777777778,
];

/// The Butcher matrix, row by row, as (column, coefficient) pairs; rows 1..=11 are the method's
/// stages, row 12 is the solution (`b`), rows 13..=15 the dense-output stages.
const A: [&[(usize, f64)]; 16] = [
    &[],
    &[(0, 5.26001519587677318785587544488e-2)],
    &[
        (0, 1.97250569845378994544595329183e-2),
        (1, 5.91751709536136983633785987549e-2),
    ],
    &[
        (0, 2.95875854768068491816892993775e-2),
        (2, 8.87627564304205475450678981324e-2),
    ],
    &[
        (0, 2.41365134159266685502369798665e-1),
        (2, -8.84549479328286085344864962717e-1),
        (3, 9.24834003261792003115737966543e-1),
    ],
    &[
        (0, 3.7037037037037037037037037037e-2),
        (3, 1.70828608729473871279604482173e-1),
        (4, 1.25467687566822425016691814123e-1),
    ],
    &[
        (0, 3.7109375e-2),
        (3, 1.70252211019544039314978060272e-1),
        (4, 6.02165389804559606850219397283e-2),
        (5, -1.7578125e-2),
    ],
    &[
        (0, 3.70920001185047927108779319836e-2),
        (3, 1.70383925712239993810214054705e-1),
        (4, 1.07262030446373284651809199168e-1),
        (5, -1.53194377486244017527936158236e-2),
        (6, 8.27378916381402288758473766002e-3),
    ],
    &[
        (0, 6.24110958716075717114429577812e-1),
        (3, -3.36089262944694129406857109825),
        (4, -8.68219346841726006818189891453e-1),
        (5, 2.75920996994467083049415600797e1),
        (6, 2.01540675504778934086186788979e1),
        (7, -4.34898841810699588477366255144e1),
    ],
    &[
        (0, 4.77662536438264365890433908527e-1),
        (3, -2.48811461997166764192642586468),
        (4, -5.90290826836842996371446475743e-1),
        (5, 2.12300514481811942347288949897e1),
        (6, 1.52792336328824235832596922938e1),
        (7, -3.32882109689848629194453265587e1),
        (8, -2.03312017085086261358222928593e-2),
    ],
    &[
        (0, -9.3714243008598732571704021658e-1),
        (3, 5.18637242884406370830023853209),
        (4, 1.09143734899672957818500254654),
        (5, -8.14978701074692612513997267357),
        (6, -1.85200656599969598641566180701e1),
        (7, 2.27394870993505042818970056734e1),
        (8, 2.49360555267965238987089396762),
        (9, -3.0467644718982195003823669022),
    ],
    &[
        (0, 2.27331014751653820792359768449),
        (3, -1.05344954667372501984066689879e1),
        (4, -2.00087205822486249909675718444),
        (5, -1.79589318631187989172765950534e1),
        (6, 2.79488845294199600508499808837e1),
        (7, -2.85899827713502369474065508674),
        (8, -8.87285693353062954433549289258),
        (9, 1.23605671757943030647266201528e1),
        (10, 6.43392746015763530355970484046e-1),
    ],
    &[
        (0, 5.42937341165687622380535766363e-2),
        (5, 4.45031289275240888144113950566),
        (6, 1.89151789931450038304281599044),
        (7, -5.8012039600105847814672114227),
        (8, 3.1116436695781989440891606237e-1),
        (9, -1.52160949662516078556178806805e-1),
        (10, 2.01365400804030348374776537501e-1),
        (11, 4.47106157277725905176885569043e-2),
    ],
    &[
        (0, 5.61675022830479523392909219681e-2),
        (6, 2.53500210216624811088794765333e-1),
        (7, -2.46239037470802489917441475441e-1),
        (8, -1.24191423263816360469010140626e-1),
        (9, 1.5329179827876569731206322685e-1),
        (10, 8.20105229563468988491666602057e-3),
        (11, 7.56789766054569976138603589584e-3),
        (12, -8.298e-3),
    ],
    &[
        (0, 3.18346481635021405060768473261e-2),
        (5, 2.83009096723667755288322961402e-2),
        (6, 5.35419883074385676223797384372e-2),
        (7, -5.49237485713909884646569340306e-2),
        (10, -1.08347328697249322858509316994e-4),
        (11, 3.82571090835658412954920192323e-4),
        (12, -3.40465008687404560802977114492e-4),
        (13, 1.41312443674632500278074618366e-1),
    ],
    &[
        (0, -4.28896301583791923408573538692e-1),
        (5, -4.69762141536116384314449447206),
        (6, 7.68342119606259904184240953878),
        (7, 4.06898981839711007970213554331),
        (8, 3.56727187455281109270669543021e-1),
        (12, -1.39902416515901462129418009734e-3),
        (13, 2.9475147891527723389556272149),
        (14, -9.15095847217987001081870187138),
    ],
];

/// `b - bhh`: the 3rd-order error estimate (nonzero at stages 0, 5..=11).
const BHH: [(usize, f64); 3] = [
    (0, 0.244094488188976377952755905512),
    (8, 0.733846688281611857341361741547),
    (11, 0.220588235294117647058823529412e-1),
];

/// The 5th-order error estimate.
const E5: [(usize, f64); 8] = [
    (0, 0.1312004499419488073250102996e-1),
    (5, -0.1225156446376204440720569753e1),
    (6, -0.4957589496572501915214079952),
    (7, 0.1664377182454986536961530415e1),
    (8, -0.3503288487499736816886487290),
    (9, 0.3341791187130174790297318841),
    (10, 0.8192320648511571246570742613e-1),
    (11, -0.2235530786388629525884427845e-1),
];

/// Dense output: the four highest coefficients of the 7th-order interpolant, over the 16
/// stages (index 12 is `f(t + h, y_new)`, 13..=15 the dense-output stages).
const D: [[(usize, f64); 12]; 4] = [
    [
        (0, -0.84289382761090128651353491142e1),
        (5, 0.56671495351937776962531783590),
        (6, -0.30689499459498916912797304727e1),
        (7, 0.23846676565120698287728149680e1),
        (8, 0.21170345824450282767155149946e1),
        (9, -0.87139158377797299206789907490),
        (10, 0.22404374302607882758541771650e1),
        (11, 0.63157877876946881815570249290),
        (12, -0.88990336451333310820698117400e-1),
        (13, 0.18148505520854727256656404962e2),
        (14, -0.91946323924783554000451984436e1),
        (15, -0.44360363875948939664310572000e1),
    ],
    [
        (0, 0.10427508642579134603413151009e2),
        (5, 0.24228349177525818288430175319e3),
        (6, 0.16520045171727028198505394887e3),
        (7, -0.37454675472269020279518312152e3),
        (8, -0.22113666853125306036270938578e2),
        (9, 0.77334326684722638389603898808e1),
        (10, -0.30674084731089398182061213626e2),
        (11, -0.93321305264302278729567221706e1),
        (12, 0.15697238121770843886131091075e2),
        (13, -0.31139403219565177677282850411e2),
        (14, -0.93529243588444783865713862664e1),
        (15, 0.35816841486394083752465898540e2),
    ],
    [
        (0, 0.19985053242002433820987653617e2),
        (5, -0.38703730874935176555105901742e3),
        (6, -0.18917813819516756882830838328e3),
        (7, 0.52780815920542364900561016686e3),
        (8, -0.11573902539959630126141871134e2),
        (9, 0.68812326946963000169666922661e1),
        (10, -0.10006050966910838403183860980e1),
        (11, 0.77771377980534432092869265740),
        (12, -0.27782057523535084065932004339e1),
        (13, -0.60196695231264120758267380846e2),
        (14, 0.84320405506677161018159903784e2),
        (15, 0.11992291136182789328035130030e2),
    ],
    [
        (0, -0.25693933462703749003312586129e2),
        (5, -0.15418974869023643374053993627e3),
        (6, -0.23152937917604549567536039109e3),
        (7, 0.35763911791061412378285349910e3),
        (8, 0.93405324183624310003907691704e2),
        (9, -0.37458323136451633156875139351e2),
        (10, 0.10409964950896230045147246184e3),
        (11, 0.29840293426660503123344363579e2),
        (12, -0.43533456590011143754432175058e2),
        (13, 0.96324553959188282948394950600e2),
        (14, -0.39177261675615439165231486172e2),
        (15, -0.14972683625798562581422125276e3),
    ],
];

/// DOP853 state: the current point, the last accepted step's stages for the dense output, and
/// statistics.
pub struct Dop853 {
    pub tol: Tolerances,
    pub t: f64,
    pub y: Vec<f64>,
    h: f64,
    /// `k[0]` = f(t, y) at the current point (valid when `fsal_valid`); 1..=11 the stages of
    /// the last step; 12 = f(t, y) after it; 13..=15 the dense-output stages.
    k: Vec<Vec<f64>>,
    fsal_valid: bool,
    /// The state at the start of the last accepted step.
    y_prev: Vec<f64>,
    ytmp: Vec<f64>,
    ynew: Vec<f64>,
    er3: Vec<f64>,
    er5: Vec<f64>,
    /// Interpolation coefficients of the last accepted step, valid when `dense_ready`.
    cont: [Vec<f64>; 8],
    dense_ready: bool,
    reject: bool,
    t_prev: f64,
    h_prev: f64,
    pub stats: Stats,
}

impl Dop853 {
    pub fn new(t0: f64, y0: Vec<f64>, tol: Tolerances) -> Self {
        let n = y0.len();
        let z = || vec![0.0; n];
        Dop853 {
            tol,
            t: t0,
            y_prev: y0.clone(),
            y: y0,
            h: 0.0,
            k: (0..16).map(|_| z()).collect(),
            fsal_valid: false,
            ytmp: z(),
            ynew: z(),
            er3: z(),
            er5: z(),
            cont: [z(), z(), z(), z(), z(), z(), z(), z()],
            dense_ready: false,
            reject: false,
            t_prev: t0,
            h_prev: 0.0,
            stats: Stats::default(),
        }
    }

    /// The step size the next step will try \[s\].
    pub fn step_size(&self) -> f64 {
        self.h
    }

    /// Start of the last accepted step.
    pub fn t_prev(&self) -> f64 {
        self.t_prev
    }

    /// Forget the stored derivative; call after the right-hand side changed discontinuously.
    pub fn reset_derivative(&mut self) {
        self.fsal_valid = false;
    }

    #[inline(always)]
    fn rhs<R: Rhs>(&mut self, f: &mut R, t: f64, which: usize) -> Result<(), IntegrationError> {
        self.stats.rhs_evaluations += 1;
        f.eval(t, &self.ytmp, &mut self.k[which])
            .map_err(|e| IntegrationError::Rhs {
                t,
                message: e.message,
                state: self.ytmp.clone(),
            })?;
        check_finite(t, &self.k[which], &self.ytmp)
    }

    /// `ytmp = base + h * sum_j a_j k_j` ([`stage_sum`]).
    fn stage(&mut self, base_is_prev: bool, h: f64, row: &[(usize, f64)]) {
        let base = if base_is_prev { &self.y_prev } else { &self.y };
        stage_sum(&mut self.ytmp, Some(base), &self.k, row, h);
    }

    fn initial_step<R: Rhs>(&mut self, f: &mut R, t_end: f64) -> Result<f64, IntegrationError> {
        // Hairer's starting step heuristic for an 8th-order method
        let s = StartingStep::new(self.t, t_end, &self.y, &self.k[0], &self.tol);
        s.euler_point(&self.y, &self.k[0], &mut self.ytmp);
        self.rhs(f, self.t + s.h0(), 1)?;
        Ok(
            s.finish(self.t, t_end, &self.tol, &self.k[0], &self.k[1], |x| {
                x.powf(1.0 / 8.0)
            }),
        )
    }

    /// Take one accepted step towards `t_end` (never past it). Returns the new time.
    pub fn step<R: Rhs>(&mut self, f: &mut R, t_end: f64) -> Result<f64, IntegrationError> {
        let n = self.y.len();
        check_finite(self.t, &self.y, &self.y)?;
        if !self.fsal_valid {
            self.ytmp.copy_from_slice(&self.y);
            self.rhs(f, self.t, 0)?;
            self.fsal_valid = true;
        }
        if self.h == 0.0 {
            self.h = self.initial_step(f, t_end)?;
        }
        loop {
            let (h, last) = trial_step(self.h, self.t, t_end, &self.tol, &self.y)?;
            let t = self.t;
            for s in 1..12 {
                self.stage(false, h, A[s]);
                self.rhs(f, t + C[s] * h, s)?;
            }
            // the 8th-order solution
            self.stage(false, h, A[12]);
            std::mem::swap(&mut self.ynew, &mut self.ytmp);
            // the 3rd- and 5th-order error estimates, over whole vectors
            let (mut er3, mut er5) = (std::mem::take(&mut self.er3), std::mem::take(&mut self.er5));
            // er3 = sum b_j k_j - sum bhh_j k_j, from 0.0 and in that order: subtracting a
            // product is adding its negation, exactly
            let mut row3 = [(0, 0.0); 16];
            for (r, &(j, a)) in row3.iter_mut().zip(A[12].iter().chain(&BHH)) {
                *r = (j, a);
            }
            for r in &mut row3[A[12].len()..A[12].len() + BHH.len()] {
                r.1 = -r.1;
            }
            stage_sum(
                &mut er3,
                None,
                &self.k,
                &row3[..A[12].len() + BHH.len()],
                1.0,
            );
            stage_sum(&mut er5, None, &self.k, &E5, 1.0);
            let (mut e5, mut e3) = (0.0, 0.0);
            for i in 0..n {
                let sc = self.tol.atol + self.tol.rtol * self.y[i].abs().max(self.ynew[i].abs());
                e3 += (er3[i] / sc).powi(2);
                e5 += (er5[i] / sc).powi(2);
            }
            (self.er3, self.er5) = (er3, er5);
            let mut deno = e5 + 0.01 * e3;
            if deno <= 0.0 {
                deno = 1.0;
            }
            let err = h.abs() * e5 / (n.max(1) as f64 * deno).sqrt();
            if !err.is_finite() {
                return Err(IntegrationError::NonFinite {
                    t,
                    index: 0,
                    value: err,
                    state: self.ynew.clone(),
                });
            }
            let fac11 = err.max(1e-300).powf(1.0 / 8.0);
            if err <= 1.0 {
                // accepted: f at the new point (first same as last)
                std::mem::swap(&mut self.ytmp, &mut self.ynew);
                let t_new = if last { t_end } else { t + h };
                self.rhs(f, t_new, 12)?;
                std::mem::swap(&mut self.y_prev, &mut self.y);
                std::mem::swap(&mut self.y, &mut self.ytmp);
                self.dense_ready = false;
                self.t_prev = t;
                self.h_prev = h;
                self.t = t_new;
                self.stats.steps += 1;
                // k[0] must hold f(t, y) for the next step, k[0..] of this one for the dense
                // output: keep this step's k1 in k[0]'s place until the next step starts, by
                // swapping k[0] and k[12] then (see `start_next`).
                self.start_next();
                let fac = (fac11 / SAFETY).clamp(1.0 / 6.0, 3.0);
                let mut h_new = h / fac;
                if self.reject {
                    h_new = h_new.min(h);
                }
                self.reject = false;
                self.h = h_new;
                return Ok(self.t);
            }
            self.reject = true;
            self.stats.rejected_steps += 1;
            self.h = h / (fac11 / SAFETY).min(3.0);
            if self.h < self.tol.h_min {
                return Err(IntegrationError::StepSizeUnderflow {
                    t,
                    h: self.h,
                    state: self.y.clone(),
                });
            }
        }
    }

    /// After an accepted step, the first interpolation coefficients (which need this step's
    /// k1 and its final derivative) are stored, and k[0] becomes f at the new point.
    fn start_next(&mut self) {
        wide_pass! {
            /// The first four interpolation coefficients, entry by entry.
            fn first_coefficients(cont: &mut [Vec<f64>], y: &[f64], y_prev: &[f64], k0: &[f64], k12: &[f64], h: f64) {
                let n = y.len();
                let (c0, rest) = cont.split_at_mut(1);
                let (c1, rest) = rest.split_at_mut(1);
                let (c2, c3) = rest.split_at_mut(1);
                let (c0, c1, c2, c3) = (&mut c0[0][..n], &mut c1[0][..n], &mut c2[0][..n], &mut c3[0][..n]);
                let (y_prev, k0, k12) = (&y_prev[..n], &k0[..n], &k12[..n]);
                for i in 0..n {
                    let dy = y[i] - y_prev[i];
                    let bspl = h * k0[i] - dy;
                    c0[i] = y_prev[i];
                    c1[i] = dy;
                    c2[i] = bspl;
                    c3[i] = dy - h * k12[i] - bspl;
                }
            }
        }
        let h = self.h_prev;
        first_coefficients(
            &mut self.cont,
            &self.y,
            &self.y_prev,
            &self.k[0],
            &self.k[12],
            h,
        );
        // The higher-order coefficients (cont[4..]) need this step's stages 0..=12 and the
        // three dense-output stages: `prepare_dense` computes them all, only for a step that
        // holds an output sample (the stages stay in place until the next step starts).
        // Keep this step's k1 in k[12]'s slot, swapped back by `prepare_dense`.
        let (a, b) = self.k.split_at_mut(12);
        std::mem::swap(&mut a[0], &mut b[0]);
        // now k[0] = f(t_new, y_new) and k[12] = the step's k1; swap back in prepare_dense
    }

    /// Whether the last accepted step's dense output has been prepared.
    pub fn dense_ready(&self) -> bool {
        self.dense_ready || self.h_prev == 0.0
    }

    /// Compute the three extra stages of the last accepted step's dense output. Call before
    /// [`Dop853::dense`] for that step, with the right-hand side that was in force during it.
    pub fn prepare_dense<R: Rhs>(&mut self, f: &mut R) -> Result<(), IntegrationError> {
        if self.dense_ready() {
            return Ok(());
        }
        let h = self.h_prev;
        let t = self.t_prev;
        // restore the step's order: k[0] = its k1, k[12] = f(t_new, y_new)
        {
            let (a, b) = self.k.split_at_mut(12);
            std::mem::swap(&mut a[0], &mut b[0]);
        }
        let result = self.dense_stages(f, t, h);
        if result.is_ok() {
            for (r, row) in D.iter().enumerate() {
                let c = &mut self.cont[4 + r];
                // each row lists its stages in ascending order: the step's own (0..=12), then
                // the dense-output ones, the order the sums were always taken in
                stage_sum(c, None, &self.k, row, 1.0);
                for o in c.iter_mut() {
                    *o *= h;
                }
            }
            self.dense_ready = true;
        }
        let (a, b) = self.k.split_at_mut(12);
        std::mem::swap(&mut a[0], &mut b[0]);
        result
    }

    fn dense_stages<R: Rhs>(&mut self, f: &mut R, t: f64, h: f64) -> Result<(), IntegrationError> {
        for s in 13..16 {
            self.stage(true, h, A[s]);
            self.rhs(f, t + C[s] * h, s)?;
        }
        Ok(())
    }

    /// Dense output inside the last accepted step, `t` in `[t_prev, t]`; needs
    /// [`Dop853::prepare_dense`] first (else the end points are exact and the rest is the
    /// cubic Hermite interpolant).
    pub fn dense(&self, t: f64, out: &mut [f64]) {
        if self.h_prev == 0.0 {
            out.copy_from_slice(&self.y);
            return;
        }
        let s = (t - self.t_prev) / self.h_prev;
        let s1 = 1.0 - s;
        let c = &self.cont;
        for (i, o) in out.iter_mut().enumerate() {
            let par = if self.dense_ready {
                c[4][i] + s * (c[5][i] + s1 * (c[6][i] + s * c[7][i]))
            } else {
                0.0
            };
            *o = c[0][i] + s * (c[1][i] + s1 * (c[2][i] + s * (c[3][i] + s1 * par)));
        }
    }
}
