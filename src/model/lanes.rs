//! [`Lanes`]: `LANES` values of `f64` operated on together, one robot per lane, for the batched
//! form of the generated coupling kernels (`<kernel>_lanes`).
//!
//! Every operation is the scalar one per lane, in the same order, with no fused or reassociated
//! arithmetic, so a batched kernel gives bit for bit what the scalar kernel gives for each
//! robot (`tests/invariants.rs` checks it). The gain is that the compiler can keep the lanes in
//! vector registers: the ~300 arithmetic operations of a coupling kernel run once per `LANES`
//! robots. Transcendental functions call the scalar `libm` per lane.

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
    #[inline(always)]
    pub fn sin_cos(self) -> (Lanes, Lanes) {
        let a = self.to_array();
        let mut s = [0.0; LANES];
        let mut c = [0.0; LANES];
        for l in 0..LANES {
            (s[l], c[l]) = a[l].sin_cos();
        }
        (Lanes::new(s), Lanes::new(c))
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
