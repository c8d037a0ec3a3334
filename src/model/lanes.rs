//! [`Lanes`]: `LANES` values of `f64` operated on together, one robot per lane, for the batched
//! form of the generated coupling kernels (`<kernel>_lanes`).
//!
//! Every operation is the scalar one per lane, in the same order, with no fused or reassociated
//! arithmetic, so a batched kernel gives bit for bit what the scalar kernel gives for each
//! robot (`tests/invariants.rs` checks it). The gain is that the compiler can keep the lanes in
//! vector registers: the ~300 arithmetic operations of a coupling kernel run once per `LANES`
//! robots. [`Lanes::sin_cos`], the one every angle of a kernel goes through, is vectorized too
//! (the shared [`crate::model::trig::sin_cos`] on all lanes at once); the other transcendental
//! functions call the scalar `libm` per lane.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// Robots per batch.
pub const LANES: usize = 4;

/// One `f64` per lane. On x86_64 two SSE2 registers (SSE2 is part of the x86_64 baseline), so
/// that every arithmetic operation is two packed instructions; elsewhere a plain array.
#[derive(Clone, Copy)]
pub struct Lanes(imp::V);

impl Lanes {
    /// Lanes from values, lane `l` = `v[l]`.
    #[inline(always)]
    pub fn new(v: [f64; LANES]) -> Lanes {
        Lanes(imp::from_array(v))
    }
    /// The values, lane by lane.
    #[inline(always)]
    pub fn to_array(self) -> [f64; LANES] {
        imp::to_array(self.0)
    }
    /// Lane `l`'s value.
    #[inline(always)]
    pub fn get(self, l: usize) -> f64 {
        self.to_array()[l]
    }
    /// The same value in every lane.
    #[inline(always)]
    pub fn splat(v: f64) -> Lanes {
        Lanes::new([v; LANES])
    }
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Lanes {
        let a = self.to_array();
        Lanes::new([f(a[0]), f(a[1]), f(a[2]), f(a[3])])
    }
    /// `(sin, cos)` of every lane: [`crate::model::trig::sin_cos`]'s operations on all lanes
    /// at once (bit for bit its result per lane); a batch with a lane beyond its reduction
    /// range, below [`crate::model::trig::TINY`] (a zero, say) or NaN goes lane by lane through
    /// it.
    #[inline(always)]
    pub fn sin_cos(self) -> (Lanes, Lanes) {
        let a = self.to_array();
        use crate::model::trig::{REDUCE_MAX, TINY};
        if !a.iter().all(|x| (TINY..=REDUCE_MAX).contains(&x.abs())) {
            let mut s = [0.0; LANES];
            let mut c = [0.0; LANES];
            for l in 0..LANES {
                (s[l], c[l]) = crate::model::trig::sin_cos(a[l]);
            }
            return (Lanes::new(s), Lanes::new(c));
        }
        let (q, s, c) = crate::model::trig::sincos_core!(self);
        let (one, two, three) = (Lanes::splat(1.0), Lanes::splat(2.0), Lanes::splat(3.0));
        let swap = imp::or(imp::eq(q.0, one.0), imp::eq(q.0, three.0));
        let neg_s = imp::ge(q.0, two.0);
        let neg_c = imp::or(imp::eq(q.0, one.0), imp::eq(q.0, two.0));
        let sign = Lanes::splat(-0.0).0;
        let (s1, c1) = (imp::select(swap, c.0, s.0), imp::select(swap, s.0, c.0));
        (
            Lanes(imp::xor(s1, imp::and(neg_s, sign))),
            Lanes(imp::xor(c1, imp::and(neg_c, sign))),
        )
    }
    #[inline(always)]
    pub fn sin(self) -> Lanes {
        self.map(f64::sin)
    }
    #[inline(always)]
    pub fn cos(self) -> Lanes {
        self.map(f64::cos)
    }
    #[inline(always)]
    pub fn exp(self) -> Lanes {
        self.map(f64::exp)
    }
    #[inline(always)]
    pub fn ln(self) -> Lanes {
        self.map(f64::ln)
    }
    #[inline(always)]
    pub fn sqrt(self) -> Lanes {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    pub fn abs(self) -> Lanes {
        self.map(f64::abs)
    }
    #[inline(always)]
    pub fn powi(self, e: i32) -> Lanes {
        self.map(|x| x.powi(e))
    }
    #[inline(always)]
    pub fn powf(self, e: Lanes) -> Lanes {
        let (a, b) = (self.to_array(), e.to_array());
        Lanes::new([
            a[0].powf(b[0]),
            a[1].powf(b[1]),
            a[2].powf(b[2]),
            a[3].powf(b[3]),
        ])
    }
}

impl Default for Lanes {
    fn default() -> Self {
        Lanes::splat(0.0)
    }
}

impl PartialEq for Lanes {
    fn eq(&self, o: &Lanes) -> bool {
        self.to_array() == o.to_array()
    }
}

impl std::fmt::Debug for Lanes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.to_array().fmt(f)
    }
}

#[cfg(target_arch = "x86_64")]
mod imp {
    //! Two `__m128d`. SAFETY of every intrinsic here: SSE2 is part of the x86_64 baseline, so
    //! these instructions exist on every x86_64 processor; the operations are the IEEE ones of
    //! the scalar code, lane by lane.
    use std::arch::x86_64::*;
    pub type V = (__m128d, __m128d);
    #[inline(always)]
    pub fn from_array(v: [f64; 4]) -> V {
        // SAFETY: see the module docs
        unsafe { (_mm_set_pd(v[1], v[0]), _mm_set_pd(v[3], v[2])) }
    }
    #[inline(always)]
    pub fn to_array(v: V) -> [f64; 4] {
        let mut o = [0.0; 4];
        // SAFETY: see the module docs; the stores write 2 f64 each into `o`'s 4
        unsafe {
            _mm_storeu_pd(o.as_mut_ptr(), v.0);
            _mm_storeu_pd(o.as_mut_ptr().add(2), v.1);
        }
        o
    }
    macro_rules! op {
        ($name:ident, $i:ident) => {
            #[inline(always)]
            pub fn $name(a: V, b: V) -> V {
                // SAFETY: see the module docs
                unsafe { ($i(a.0, b.0), $i(a.1, b.1)) }
            }
        };
    }
    op!(add, _mm_add_pd);
    op!(sub, _mm_sub_pd);
    op!(mul, _mm_mul_pd);
    op!(div, _mm_div_pd);
    // masks (all bits set where true) and bitwise operations
    op!(eq, _mm_cmpeq_pd);
    op!(ge, _mm_cmpge_pd);
    op!(or, _mm_or_pd);
    op!(and, _mm_and_pd);
    op!(xor, _mm_xor_pd);
    /// `a` where `m` is set, else `b`.
    #[inline(always)]
    pub fn select(m: V, a: V, b: V) -> V {
        // SAFETY: see the module docs
        unsafe {
            (
                _mm_or_pd(_mm_and_pd(m.0, a.0), _mm_andnot_pd(m.0, b.0)),
                _mm_or_pd(_mm_and_pd(m.1, a.1), _mm_andnot_pd(m.1, b.1)),
            )
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod imp {
    pub type V = [f64; 4];
    #[inline(always)]
    pub fn from_array(v: [f64; 4]) -> V {
        v
    }
    #[inline(always)]
    pub fn to_array(v: V) -> [f64; 4] {
        v
    }
    macro_rules! op {
        ($name:ident, $op:tt) => {
            #[inline(always)]
            pub fn $name(a: V, b: V) -> V {
                [a[0] $op b[0], a[1] $op b[1], a[2] $op b[2], a[3] $op b[3]]
            }
        };
    }
    op!(add, +);
    op!(sub, -);
    op!(mul, *);
    op!(div, /);
    macro_rules! bits {
        ($name:ident, $f:expr) => {
            #[inline(always)]
            pub fn $name(a: V, b: V) -> V {
                let f = $f;
                [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])]
            }
        };
    }
    fn mask(t: bool) -> f64 {
        f64::from_bits(if t { u64::MAX } else { 0 })
    }
    bits!(eq, |a: f64, b: f64| mask(a == b));
    bits!(ge, |a: f64, b: f64| mask(a >= b));
    bits!(or, |a: f64, b: f64| f64::from_bits(
        a.to_bits() | b.to_bits()
    ));
    bits!(and, |a: f64, b: f64| f64::from_bits(
        a.to_bits() & b.to_bits()
    ));
    bits!(xor, |a: f64, b: f64| f64::from_bits(
        a.to_bits() ^ b.to_bits()
    ));
    /// `a` where `m` is set, else `b`.
    #[inline(always)]
    pub fn select(m: V, a: V, b: V) -> V {
        let f = |m: f64, a: f64, b: f64| if m.to_bits() != 0 { a } else { b };
        [
            f(m[0], a[0], b[0]),
            f(m[1], a[1], b[1]),
            f(m[2], a[2], b[2]),
            f(m[3], a[3], b[3]),
        ]
    }
}

macro_rules! binop {
    ($tr:ident, $f:ident) => {
        impl $tr for Lanes {
            type Output = Lanes;
            #[inline(always)]
            fn $f(self, o: Lanes) -> Lanes {
                Lanes(imp::$f(self.0, o.0))
            }
        }
        impl $tr<f64> for Lanes {
            type Output = Lanes;
            #[inline(always)]
            fn $f(self, o: f64) -> Lanes {
                Lanes(imp::$f(self.0, Lanes::splat(o).0))
            }
        }
        impl $tr<Lanes> for f64 {
            type Output = Lanes;
            #[inline(always)]
            fn $f(self, o: Lanes) -> Lanes {
                Lanes(imp::$f(Lanes::splat(self).0, o.0))
            }
        }
    };
}
binop!(Add, add);
binop!(Sub, sub);
binop!(Mul, mul);
binop!(Div, div);

impl Neg for Lanes {
    type Output = Lanes;
    #[inline(always)]
    fn neg(self) -> Lanes {
        // 0 - x differs from -x at x = 0 (sign of zero): negate lane by lane as the scalar does
        self.map(|a| -a)
    }
}

/// A kernel output as lanes: a constant output (the same `f64` for every robot) is splat.
pub trait IntoLanes {
    fn into_lanes(self) -> Lanes;
}
impl IntoLanes for f64 {
    #[inline(always)]
    fn into_lanes(self) -> Lanes {
        Lanes::splat(self)
    }
}
impl IntoLanes for Lanes {
    #[inline(always)]
    fn into_lanes(self) -> Lanes {
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The batched `sin_cos` is the scalar one lane by lane, to the bit (also where one lane
    /// leaves the reduction range, is NaN or a signed zero, and at multiples of pi/2, where the
    /// quadrant changes).
    #[test]
    fn batched_sin_cos_is_the_scalar_one_bit_for_bit() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let special = [
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            1e-310,
            crate::model::trig::REDUCE_MAX,
            crate::model::trig::REDUCE_MAX * 2.0,
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::PI,
            -3.0 * std::f64::consts::FRAC_PI_2,
            std::f64::consts::FRAC_PI_4,
        ];
        for n in 0..100_000 {
            let mut v = [0.0; LANES];
            for x in v.iter_mut() {
                let scale = [1.0, 10.0, 1e3, 1e5][(next() * 4.0) as usize];
                *x = (2.0 * next() - 1.0) * scale;
            }
            if n % 10 == 0 {
                v[n / 10 % LANES] = special[n / 40 % special.len()];
            }
            let (s, c) = Lanes::new(v).sin_cos();
            for l in 0..LANES {
                let (s0, c0) = crate::model::trig::sin_cos(v[l]);
                assert_eq!(s.get(l).to_bits(), s0.to_bits(), "sin, lane {l} of {v:?}");
                assert_eq!(c.get(l).to_bits(), c0.to_bits(), "cos, lane {l} of {v:?}");
            }
        }
    }
}
