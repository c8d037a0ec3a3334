//! Batches of `LANES` values of `f64` operated on together, one robot per lane, for the batched
//! form of the generated coupling kernels (`<kernel>_lanes`), which is generic over
//! [`LaneOps`]. On x86_64 the generated glue runs it on [`Wide`] (one 256-bit AVX register) where
//! the processor has AVX ([`wide`], detected at run time) and otherwise sends each robot through
//! the scalar kernel, so that only one batched form is compiled; elsewhere it runs on [`Lanes`]
//! (a plain array there). [`Lanes`] on x86_64 (two SSE2 registers, the baseline) remains for
//! [`crate::dynamics::system::Gait::at_lanes`] without AVX.
//!
//! Every operation is the scalar one per lane, in the same order, with no fused or reassociated
//! arithmetic, so a batched kernel gives bit for bit what the scalar kernel gives for each
//! robot, with either type (`tests/invariants.rs` checks both). The gain is that the lanes stay
//! in vector registers: the ~300 arithmetic operations of a coupling kernel run once per `LANES`
//! robots, as two packed instructions each with SSE2 and one with AVX. `sin_cos`, the one every
//! angle of a kernel goes through, is vectorized too (the shared
//! `crate::model::trig::sin_cos` on all lanes at once); the other transcendental functions
//! call the scalar `libm` per lane.

use std::ops::{Add, Div, Mul, Neg, Sub};
use std::sync::atomic::{AtomicU8, Ordering};

/// Robots per batch.
pub const LANES: usize = 4;

/// What a batched kernel computes with: `LANES` `f64`, the four arithmetic operations (also
/// with an `f64` on the right; the generated kernels state the left-hand forms, `f64 op L`, in
/// their `where` clauses) and the functions the kernels call, each lane by lane as the scalar
/// operation.
pub trait LaneOps:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + Neg<Output = Self>
    + crate::model::SinCos
    + IntoLanes<Self>
{
    /// Lanes from values, lane `l` = `v[l]`.
    fn new(v: [f64; LANES]) -> Self;
    /// The values, lane by lane.
    fn to_array(self) -> [f64; LANES];
    /// Lane `l`'s value.
    #[inline(always)]
    fn get(self, l: usize) -> f64 {
        self.to_array()[l]
    }
    /// The same value in every lane.
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Self::new([v; LANES])
    }
    /// Each lane through `f`.
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let a = self.to_array();
        Self::new([f(a[0]), f(a[1]), f(a[2]), f(a[3])])
    }
    #[inline(always)]
    fn sin(self) -> Self {
        self.map(f64::sin)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        self.map(f64::cos)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        self.map(f64::exp)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        self.map(f64::ln)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn powi(self, e: i32) -> Self {
        self.map(|x| x.powi(e))
    }
    #[inline(always)]
    fn powf(self, e: Self) -> Self {
        let (a, b) = (self.to_array(), e.to_array());
        Self::new([
            a[0].powf(b[0]),
            a[1].powf(b[1]),
            a[2].powf(b[2]),
            a[3].powf(b[3]),
        ])
    }
}

/// A kernel output as lanes: a constant output (the same `f64` for every robot) is splat.
pub trait IntoLanes<L> {
    fn into_lanes(self) -> L;
}
impl<L: LaneOps> IntoLanes<L> for f64 {
    #[inline(always)]
    fn into_lanes(self) -> L {
        L::splat(self)
    }
}

/// One entry of a [`crate::model::LaneState`] (its robots' values, lane by lane) as lanes.
impl<L: LaneOps> IntoLanes<L> for [f64; LANES] {
    #[inline(always)]
    fn into_lanes(self) -> L {
        L::new(self)
    }
}

/// 0: not yet decided, 1: [`Lanes`], 2: [`Wide`].
static WIDE: AtomicU8 = AtomicU8::new(0);

/// Whether the batched kernels run on [`Wide`]: on x86_64 where the processor has AVX (detected
/// once), unless [`set_wide`] said otherwise. Without it, on x86_64 the batched glue evaluates
/// each robot's scalar kernel.
#[inline]
pub fn wide() -> bool {
    match WIDE.load(Ordering::Relaxed) {
        1 => false,
        2 => true,
        _ => {
            #[cfg(target_arch = "x86_64")]
            let w = std::arch::is_x86_feature_detected!("avx");
            #[cfg(not(target_arch = "x86_64"))]
            let w = false;
            WIDE.store(if w { 2 } else { 1 }, Ordering::Relaxed);
            w
        }
    }
}

/// Whether a batch of robots is worth sending through the batched kernels here: on x86_64 where
/// [`wide`] (without AVX the generated glue would evaluate each lane's scalar kernel), elsewhere
/// always.
#[inline]
pub fn batched() -> bool {
    #[cfg(target_arch = "x86_64")]
    return wide();
    #[cfg(not(target_arch = "x86_64"))]
    true
}

/// Held by the unit tests that switch [`set_wide`], so that each runs its two code paths in
/// turn while no other such test switches it back.
#[cfg(test)]
pub(crate) static SWITCH: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The unit tests' pseudo-random numbers: xorshift64 (shifts 13, 7, 17) from a fixed seed, so
/// each test sees the same inputs on every run.
#[cfg(test)]
pub(crate) struct XorShift(pub(crate) u64);

#[cfg(test)]
impl XorShift {
    fn step(&mut self) -> u64 {
        let mut s = self.0;
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        self.0 = s;
        s
    }
    /// Uniform in [0, 1): the state's top 53 bits.
    pub(crate) fn unit(&mut self) -> f64 {
        (self.step() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// In [-0.5, 0.5) times 10^e, with e in -decades..=decades taken from the same state.
    pub(crate) fn spread(&mut self, decades: u64) -> f64 {
        let s = self.step();
        ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
            * 10f64.powi((s % (2 * decades + 1)) as i32 - decades as i32)
    }
}

/// Choose for this process: `true` for [`Wide`] where the processor has AVX (ignored elsewhere),
/// `false` for no AVX (on x86_64 the scalar kernels, elsewhere [`Lanes`]). Returns what is now in
/// use. For the tests that compare the two; the results are bit for bit equal.
pub fn set_wide(on: bool) -> bool {
    #[cfg(target_arch = "x86_64")]
    let on = on && std::arch::is_x86_feature_detected!("avx");
    #[cfg(not(target_arch = "x86_64"))]
    let on = false;
    WIDE.store(if on { 2 } else { 1 }, Ordering::Relaxed);
    on
}

/// A lane type over an `imp` module (`V`, `from_array`, `to_array`, the four operations, the
/// masks `eq`, `ge`, the bitwise `or`, `and`, `xor`, and `select`).
macro_rules! lane_type {
    ($(#[$m:meta])* $name:ident, $imp:ident) => {
        $(#[$m])*
        #[derive(Clone, Copy)]
        pub struct $name($imp::V);

        impl LaneOps for $name {
            #[inline(always)]
            fn new(v: [f64; LANES]) -> $name {
                $name($imp::from_array(v))
            }
            #[inline(always)]
            fn to_array(self) -> [f64; LANES] {
                $imp::to_array(self.0)
            }
        }

        impl $name {
            /// `(sin, cos)` of every lane: `crate::model::trig::sin_cos`'s operations on all
            /// lanes at once (bit for bit its result per lane); a batch with a lane beyond its
            /// reduction range, below `crate::model::trig::TINY` (a zero, say) or NaN goes
            /// lane by lane through it.
            #[inline(always)]
            pub fn sin_cos(self) -> ($name, $name) {
                use crate::model::trig::{REDUCE_MAX, TINY};
                if !$imp::all_within(self.0, TINY, REDUCE_MAX) {
                    let a = self.to_array();
                    let mut s = [0.0; LANES];
                    let mut c = [0.0; LANES];
                    for l in 0..LANES {
                        (s[l], c[l]) = crate::model::trig::sin_cos(a[l]);
                    }
                    return ($name::new(s), $name::new(c));
                }
                let (q, s, c): ($name, $name, $name) = crate::model::trig::sincos_core!(self);
                let (one, two, three) = ($name::splat(1.0), $name::splat(2.0), $name::splat(3.0));
                let swap = $imp::or($imp::eq(q.0, one.0), $imp::eq(q.0, three.0));
                let neg_s = $imp::ge(q.0, two.0);
                let neg_c = $imp::or($imp::eq(q.0, one.0), $imp::eq(q.0, two.0));
                let sign = $name::splat(-0.0).0;
                let (s1, c1) = ($imp::select(swap, c.0, s.0), $imp::select(swap, s.0, c.0));
                (
                    $name($imp::xor(s1, $imp::and(neg_s, sign))),
                    $name($imp::xor(c1, $imp::and(neg_c, sign))),
                )
            }
        }

        impl crate::model::SinCos for $name {
            #[inline(always)]
            fn sin_cos_pair(self) -> ($name, $name) {
                self.sin_cos()
            }
        }

        impl IntoLanes<$name> for $name {
            #[inline(always)]
            fn into_lanes(self) -> $name {
                self
            }
        }

        impl Default for $name {
            fn default() -> Self {
                $name::splat(0.0)
            }
        }

        impl PartialEq for $name {
            fn eq(&self, o: &$name) -> bool {
                self.to_array() == o.to_array()
            }
        }

        impl std::fmt::Debug for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                self.to_array().fmt(f)
            }
        }

        binop!($name, $imp, Add, add);
        binop!($name, $imp, Sub, sub);
        binop!($name, $imp, Mul, mul);
        binop!($name, $imp, Div, div);

        impl Neg for $name {
            type Output = $name;
            #[inline(always)]
            fn neg(self) -> $name {
                // 0 - x differs from -x at x = 0 (sign of zero): negate lane by lane as the
                // scalar does
                self.map(|a| -a)
            }
        }
    };
}

macro_rules! binop {
    ($name:ident, $imp:ident, $tr:ident, $f:ident) => {
        impl $tr for $name {
            type Output = $name;
            #[inline(always)]
            fn $f(self, o: $name) -> $name {
                $name($imp::$f(self.0, o.0))
            }
        }
        impl $tr<f64> for $name {
            type Output = $name;
            #[inline(always)]
            fn $f(self, o: f64) -> $name {
                $name($imp::$f(self.0, $name::splat(o).0))
            }
        }
        impl $tr<$name> for f64 {
            type Output = $name;
            #[inline(always)]
            fn $f(self, o: $name) -> $name {
                $name($imp::$f($name::splat(self).0, o.0))
            }
        }
    };
}

lane_type!(
    /// One `f64` per lane. On x86_64 two SSE2 registers (SSE2 is part of the x86_64 baseline),
    /// so that every arithmetic operation is two packed instructions; elsewhere a plain array.
    Lanes,
    imp
);

#[cfg(target_arch = "x86_64")]
lane_type!(
    /// One `f64` per lane in one 256-bit AVX register: every arithmetic operation is one packed
    /// instruction. Only for code that runs where [`wide`] is true, inside a function compiled
    /// with `#[target_feature(enable = "avx")]` (the generated dispatch does both): its
    /// operations are AVX instructions.
    Wide,
    imp_avx
);

#[cfg(not(target_arch = "x86_64"))]
/// Elsewhere than x86_64 the same as [`Lanes`] ([`wide`] is always false there).
pub type Wide = Lanes;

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
    /// Whether `lo <= |x| <= hi` in every lane (false for NaN).
    #[inline(always)]
    pub fn all_within(v: V, lo: f64, hi: f64) -> bool {
        // SAFETY: see the module docs
        unsafe {
            let sign = _mm_set1_pd(-0.0);
            let (lo, hi) = (_mm_set1_pd(lo), _mm_set1_pd(hi));
            let (a0, a1) = (_mm_andnot_pd(sign, v.0), _mm_andnot_pd(sign, v.1));
            let m0 = _mm_and_pd(_mm_cmpge_pd(a0, lo), _mm_cmple_pd(a0, hi));
            let m1 = _mm_and_pd(_mm_cmpge_pd(a1, lo), _mm_cmple_pd(a1, hi));
            _mm_movemask_pd(_mm_and_pd(m0, m1)) == 0b11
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
    /// Whether `lo <= |x| <= hi` in every lane (false for NaN).
    #[inline(always)]
    pub fn all_within(v: V, lo: f64, hi: f64) -> bool {
        v.iter().all(|x| (lo..=hi).contains(&x.abs()))
    }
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

#[cfg(target_arch = "x86_64")]
mod imp_avx {
    //! One `__m256d`. SAFETY of every intrinsic here: [`super::Wide`] is only used where
    //! [`super::wide`] found AVX on the processor (see its docs); the operations are the IEEE
    //! ones of the scalar code, lane by lane.
    use std::arch::x86_64::*;
    pub type V = __m256d;
    #[inline(always)]
    pub fn from_array(v: [f64; 4]) -> V {
        // SAFETY: see the module docs; the load reads `v`'s 4 f64
        unsafe { _mm256_loadu_pd(v.as_ptr()) }
    }
    #[inline(always)]
    pub fn to_array(v: V) -> [f64; 4] {
        let mut o = [0.0; 4];
        // SAFETY: see the module docs; the store writes 4 f64 into `o`
        unsafe { _mm256_storeu_pd(o.as_mut_ptr(), v) };
        o
    }
    macro_rules! op {
        ($name:ident, $e:expr) => {
            #[inline(always)]
            pub fn $name(a: V, b: V) -> V {
                // SAFETY: see the module docs
                unsafe { $e(a, b) }
            }
        };
    }
    op!(add, _mm256_add_pd);
    op!(sub, _mm256_sub_pd);
    op!(mul, _mm256_mul_pd);
    op!(div, _mm256_div_pd);
    // masks (all bits set where true; the predicates of SSE2's cmpeq and cmpge) and bitwise
    // operations
    op!(eq, _mm256_cmp_pd::<_CMP_EQ_OQ>);
    op!(ge, _mm256_cmp_pd::<_CMP_GE_OS>);
    op!(or, _mm256_or_pd);
    op!(and, _mm256_and_pd);
    op!(xor, _mm256_xor_pd);
    /// `a` where `m` is set, else `b`.
    #[inline(always)]
    pub fn select(m: V, a: V, b: V) -> V {
        // SAFETY: see the module docs
        unsafe { _mm256_or_pd(_mm256_and_pd(m, a), _mm256_andnot_pd(m, b)) }
    }
    /// Whether `lo <= |x| <= hi` in every lane (false for NaN: ordered comparisons).
    #[inline(always)]
    pub fn all_within(v: V, lo: f64, hi: f64) -> bool {
        // SAFETY: see the module docs
        unsafe {
            let a = _mm256_andnot_pd(_mm256_set1_pd(-0.0), v);
            let m = _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_GE_OQ>(a, _mm256_set1_pd(lo)),
                _mm256_cmp_pd::<_CMP_LE_OQ>(a, _mm256_set1_pd(hi)),
            );
            _mm256_movemask_pd(m) == 0b1111
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The batched `sin_cos` ([`Lanes`], and [`Wide`] where the processor has AVX) is the
    /// scalar one lane by lane, to the bit (also where one lane
    /// leaves the reduction range, is NaN or a signed zero, and at multiples of pi/2, where the
    /// quadrant changes).
    #[test]
    fn batched_sin_cos_is_the_scalar_one_bit_for_bit() {
        let mut rng = XorShift(0x2545_f491_4f6c_dd1d);
        let mut next = || rng.unit();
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
        fn check<L: LaneOps>(v: [f64; LANES]) {
            let (s, c) = crate::model::sin_cos(L::new(v));
            for l in 0..LANES {
                let (s0, c0) = crate::model::trig::sin_cos(v[l]);
                assert_eq!(s.get(l).to_bits(), s0.to_bits(), "sin, lane {l} of {v:?}");
                assert_eq!(c.get(l).to_bits(), c0.to_bits(), "cos, lane {l} of {v:?}");
            }
        }
        #[cfg(target_arch = "x86_64")]
        let has_avx = std::arch::is_x86_feature_detected!("avx");
        #[cfg(not(target_arch = "x86_64"))]
        let has_avx = false;
        for n in 0..100_000 {
            let mut v = [0.0; LANES];
            for x in v.iter_mut() {
                let scale = [1.0, 10.0, 1e3, 1e5][(next() * 4.0) as usize];
                *x = (2.0 * next() - 1.0) * scale;
            }
            if n % 10 == 0 {
                v[n / 10 % LANES] = special[n / 40 % special.len()];
            }
            check::<Lanes>(v);
            if has_avx {
                check::<Wide>(v);
            }
        }
    }
}
