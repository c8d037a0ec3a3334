//! The system (platform and robots), its right-hand side, the integrator and the driver.

/// A pass over the state, compiled twice: as written, and for AVX where the processor has it
/// (the same operations per entry in the same order, no fused multiply-add: the same bits).
macro_rules! wide_pass {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($a:ident: $t:ty),* $(,)?) $(-> $r:ty)? $body:block) => {
        $(#[$m])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name($($a: $t),*) $(-> $r)? {
            #[inline(always)]
            #[allow(clippy::too_many_arguments)]
            fn pass($($a: $t),*) $(-> $r)? $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx")]
            #[allow(clippy::too_many_arguments)]
            fn pass_wide($($a: $t),*) $(-> $r)? {
                pass($($a),*)
            }
            #[cfg(target_arch = "x86_64")]
            if crate::model::lanes::wide() {
                // SAFETY: `wide()` is true only where the processor has AVX
                return unsafe { pass_wide($($a),*) };
            }
            pass($($a),*)
        }
    };
}

/// `$f::<W>(args.., s)` over entries `0..$n`: blocks of `W = 16` from `s = 0`, then at most one
/// each of 8, 4, 2 and 1 for the rest, so that a block's running values fit in registers.
macro_rules! in_blocks {
    ($n:expr, $f:ident($($a:expr),* $(,)?)) => {{
        let n: usize = $n;
        let mut s = 0;
        while s + 16 <= n {
            $f::<16>($($a,)* s);
            s += 16;
        }
        if n - s >= 8 {
            $f::<8>($($a,)* s);
            s += 8;
        }
        if n - s >= 4 {
            $f::<4>($($a,)* s);
            s += 4;
        }
        if n - s >= 2 {
            $f::<2>($($a,)* s);
            s += 2;
        }
        if n > s {
            $f::<1>($($a,)* s);
        }
    }};
}

pub(crate) mod adams;
pub mod common;
pub(crate) mod dop853;
pub mod driver;
pub mod integrator;
mod result;
mod sampling;
pub mod system;
