//! [`sin_cos`]: the sine and cosine of one angle, shared by the generated kernels (scalar and
//! batched) and the runtime's gaits, so that a batch of robots takes its angles' sines and
//! cosines in vector registers instead of one `libm` call per lane.
//!
//! The method is the classic one (fdlibm's, as in Sun's `k_sin.c`/`k_cos.c`): reduce `x` by the
//! nearest multiple `k` of pi/2 with pi/2 split in three parts (Cody and Waite), evaluate the
//! minimax polynomials for sine and cosine on `[-pi/4, pi/4]`, and select and negate by `k mod 4`.
//! The polynomial coefficients and the parts of pi/2 are fdlibm's, whose notice reads:
//! "Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved. Developed at SunSoft, a
//! Sun Microsystems, Inc. business. Permission to use, copy, modify, and distribute this
//! software is freely granted, provided that this notice is preserved." Arguments beyond
//! [`REDUCE_MAX`] in magnitude, infinities and NaN go to `libm`.
//!
//! Error: fdlibm's kernels are within 1 ulp on `[-pi/4, pi/4]`. The reduction's first two
//! products are exact, and pi/2 minus its three parts is 8.5e-32, so the reduced angle is off by
//! `|k| 8.5e-32` (below 1.2e-26 here) plus the rounding of two subtractions. Away from the zeros
//! of sine and cosine that is about one more ulp at most; near them (results below ~1e-9) the
//! error is absolute, below 1e-25. The tests bound the difference to glibc's (itself within 1 ulp)
//! by 2 ulp; measured over [-1e5, 1e5]: at most 1.2 ulp.
//!
//! [`Lanes::sin_cos`](crate::model::Lanes::sin_cos) runs the same operations lane by lane, in
//! the same order, without fused multiply-adds, so that it gives bit for bit what [`sin_cos`]
//! gives for each lane.

// The constants are written as fdlibm publishes them (21 digits); f64 rounds them.
#![allow(clippy::excessive_precision)]

/// Largest `|x|` reduced here; beyond it `libm` (which reduces exactly) is called. Below it
/// `|k| < 2^17`, so that `k` times each of the first two parts of pi/2 (33 significant bits
/// each) is exact.
pub const REDUCE_MAX: f64 = 1.0e5;

/// Below it in magnitude, `sin x = x` and `cos x = 1`, correctly rounded (`x^3/6` and `x^2/2`
/// are below half an ulp): fdlibm's threshold, 2^-27. Returning `x` also keeps the sign of zero.
pub const TINY: f64 = 7.450_580_596_923_828e-9;

/// `1.5 * 2^52`: adding and subtracting it rounds an `f64` below `2^51` in magnitude to the
/// nearest integer (ties to even), with two IEEE additions.
pub(crate) const ROUND: f64 = 6755399441055744.0;
pub(crate) const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
/// pi/2 = PIO2_1 + PIO2_2 + PIO2_3 (+ 8.5e-32): the first two with 33 significant bits.
pub(crate) const PIO2_1: f64 = 1.570_796_326_734_125_614_17e+00;
pub(crate) const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
pub(crate) const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;

pub(crate) const S1: f64 = -1.666_666_666_666_663_243_48e-01;
pub(crate) const S2: f64 = 8.333_333_333_322_489_461_24e-03;
pub(crate) const S3: f64 = -1.984_126_982_985_794_931_34e-04;
pub(crate) const S4: f64 = 2.755_731_370_707_006_767_89e-06;
pub(crate) const S5: f64 = -2.505_076_025_340_686_341_95e-08;
pub(crate) const S6: f64 = 1.589_690_995_211_550_102_21e-10;

pub(crate) const C1: f64 = 4.166_666_666_666_660_190_37e-02;
pub(crate) const C2: f64 = -1.388_888_888_887_410_957_49e-03;
pub(crate) const C3: f64 = 2.480_158_728_947_672_941_78e-05;
pub(crate) const C4: f64 = -2.755_731_435_139_066_330_35e-07;
pub(crate) const C5: f64 = 2.087_572_321_298_174_827_90e-09;
pub(crate) const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// The reduction and both polynomials on `x` (an `f64` or [`Lanes`](crate::model::Lanes)):
/// `(k, sin y, cos y)` with `y = x - k pi/2`. One text for both types, so that the batched form
/// performs the scalar one's operations in its order.
macro_rules! sincos_core {
    ($x:expr) => {{
        use $crate::model::trig::*;
        let x = $x;
        let k = (x * FRAC_2_PI + ROUND) - ROUND;
        let y = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
        let z = y * y;
        let s = y + z * y * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
        let r = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
        let hz = 0.5 * z;
        let w = 1.0 - hz;
        let c = w + (((1.0 - w) - hz) + z * r);
        // k mod 4, exactly: floor(k / 4) is the nearest integer to k / 4 - 3/8 (never a tie)
        let q = k - 4.0 * ((k * 0.25 - 0.375 + ROUND) - ROUND);
        (q, s, c)
    }};
}
pub(crate) use sincos_core;

/// `(sin x, cos x)`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    // NaN is not within it either: libm then gives NaN, as for the infinities
    if x.is_nan() || x.abs() > REDUCE_MAX {
        return x.sin_cos();
    }
    if x.abs() < TINY {
        return (x, 1.0);
    }
    let (q, s, c) = sincos_core!(x);
    // quadrant q: (sin, cos) = (s, c), (c, -s), (-s, -c), (-c, s)
    let swap = q == 1.0 || q == 3.0;
    let (s, c) = if swap { (c, s) } else { (s, c) };
    let s = if q >= 2.0 { -s } else { s };
    let c = if q == 1.0 || q == 2.0 { -c } else { c };
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> f64 {
        if a == b {
            return 0.0;
        }
        let ulp = f64::EPSILON * a.abs().max(b.abs()).max(f64::MIN_POSITIVE);
        (a - b).abs() / ulp
    }

    /// Against libm over [-REDUCE_MAX, REDUCE_MAX] (a dense grid near 0, then wider): within
    /// 2 ulp of libm (each is within 1 ulp of the exact value: fdlibm's kernel bound, glibc's
    /// documented bound) wherever the result is above 1e-9; below that, within 1e-25 absolute
    /// (the reduction's tail, `|k|` times the 8.5e-32 that PIO2_1..3 leave of pi/2, plus
    /// rounding of terms below 1e-9).
    #[test]
    fn agrees_with_libm() {
        let mut worst: f64 = 0.0;
        let mut xs: Vec<f64> = (0..200_000).map(|i| (i as f64 - 1e5) * 1e-4).collect();
        xs.extend((0..200_000).map(|i| (i as f64 - 1e5) * 0.999_371_3));
        xs.extend((0..2000).map(|i| i as f64 * std::f64::consts::FRAC_PI_2));
        xs.extend([0.0, -0.0, 1e-300, -1e-300, 5e-324, REDUCE_MAX, -REDUCE_MAX]);
        for &x in &xs {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            for (a, b) in [(s, s0), (c, c0)] {
                if b.abs() > 1e-9 {
                    worst = worst.max(ulps(a, b));
                } else {
                    assert!((a - b).abs() < 1e-25, "x = {x:e}: {a:e} vs libm {b:e}");
                }
            }
        }
        assert!(worst <= 2.0, "worst {worst} ulp");
        // the sign of zero is kept, as libm keeps it
        assert!(sin_cos(-0.0).0.is_sign_negative() && sin_cos(0.0).0.is_sign_positive());
    }

    #[test]
    fn beyond_the_reduction_range_it_is_libm() {
        for x in [
            REDUCE_MAX * 1.0001,
            -3e7,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            assert!(
                s.to_bits() == s0.to_bits() || (s.is_nan() && s0.is_nan()),
                "x = {x:e}"
            );
            assert!(
                c.to_bits() == c0.to_bits() || (c.is_nan() && c0.is_nan()),
                "x = {x:e}"
            );
        }
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
    }
}
