//! The paper's closed forms (Section II, corrected per docs/physics.md), hand-coded as
//! straight-line Rust. They exist as the baseline of the benchmarks (`bench/compare`, step 1)
//! and of the op counts there; the simulator itself uses the generated kernels.
//!
//! Operation counts, counted from the source below: [`pdot`] 2 function calls, 25 add/sub,
//! 45 mul, 1 div (73 in all); [`pdot_reconstruction`] 3 function calls (`cos`, `sin`,
//! `sin_cos`), 34 add/sub, 71 mul, 2 div (110 in all).

use crate::generated::two_link::Params;

/// Corrected `pdot = (Mars p + Venus alphadot) alphadot / (4 Earth sin alpha)`.
#[inline]
pub fn pdot(p: &Params, alpha: f64, alphadot: f64, mom: f64) -> f64 {
    let (mh, mt, lh, lt, jh, jt) = (p.m_h, p.m_t, p.lambda_h, p.lambda_t, p.J_h, p.J_t);
    let ca = alpha.cos();
    let sa = alpha.sin();
    let c2a = 2.0 * ca * ca - 1.0;
    let mhmt_sum = mh + mt;
    let lh2 = lh * lh;
    let lt2 = lt * lt;
    let lhlt = lh * lt;
    let j4 = 4.0 * (jh + jt);
    let a1 = mh + 2.0 * mt;
    let a2 = 2.0 * mh + mt;
    let earth =
        j4 + a1 * lh2 + a2 * lt2 + 4.0 * mhmt_sum * lhlt * ca + (mh * lh2 + mt * lt2 - j4) * c2a;
    let mars = -4.0 * mhmt_sum * (2.0 * (lh2 + lt2) * ca + lhlt * (3.0 + c2a));
    let mhmt = mh * mt;
    let venus = -8.0 * mhmt_sum * (jt * lh2 - jh * lt2) * ca
        + lhlt
            * (4.0 * jh * a2 - 4.0 * jt * a1
                + mhmt * (lh - lt) * (lh + lt)
                + (4.0 * jh * mt - 4.0 * jt * mh + mhmt * (lt2 - lh2)) * c2a);
    (mars * mom + venus * alphadot) * alphadot / (4.0 * earth * sa)
}

/// The corrected closed forms of Section II together: `[pdot, xdot, ydot, thetadot, alphadot]`,
/// the same outputs as the generated `paper_pdot` (reconstruction as printed with `cos alpha`
/// restored, shared subexpressions computed once).
#[inline]
pub fn pdot_reconstruction(
    p: &Params,
    theta: f64,
    alpha: f64,
    alphadot: f64,
    mom: f64,
) -> [f64; 5] {
    let (mh, mt, lh, lt, jh, jt) = (p.m_h, p.m_t, p.lambda_h, p.lambda_t, p.J_h, p.J_t);
    let ca = alpha.cos();
    let sa = alpha.sin();
    let c2a = 2.0 * ca * ca - 1.0;
    let mhmt_sum = mh + mt;
    let lh2 = lh * lh;
    let lt2 = lt * lt;
    let lhlt = lh * lt;
    let j4 = 4.0 * (jh + jt);
    let a1 = mh + 2.0 * mt;
    let a2 = 2.0 * mh + mt;
    let earth =
        j4 + a1 * lh2 + a2 * lt2 + 4.0 * mhmt_sum * lhlt * ca + (mh * lh2 + mt * lt2 - j4) * c2a;
    let mars = -4.0 * mhmt_sum * (2.0 * (lh2 + lt2) * ca + lhlt * (3.0 + c2a));
    let mhmt = mh * mt;
    let venus = -8.0 * mhmt_sum * (jt * lh2 - jh * lt2) * ca
        + lhlt
            * (4.0 * jh * a2 - 4.0 * jt * a1
                + mhmt * (lh - lt) * (lh + lt)
                + (4.0 * jh * mt - 4.0 * jt * mh + mhmt * (lt2 - lh2)) * c2a);
    let inv_earth = 1.0 / earth;
    let pdot = (mars * mom + venus * alphadot) * alphadot * inv_earth / (4.0 * sa);
    let mh_lh2_j4 = mh * lh2 - 4.0 * jh;
    let common =
        4.0 * (lh + lt * ca) * mom + (lh * (4.0 * jt + mh * lt2) + mh_lh2_j4 * lt * ca) * alphadot;
    let forward = sa * inv_earth * common;
    let (st, ct) = theta.sin_cos();
    let thetadot = (8.0 * mom * sa * sa
        - (4.0 * jh + a1 * lh2 + 2.0 * mhmt_sum * lhlt * ca + mh_lh2_j4 * c2a) * alphadot)
        * inv_earth;
    [pdot, ct * forward, st * forward, thetadot, alphadot]
}
