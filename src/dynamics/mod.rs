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

pub mod adams;
pub mod dop853;
pub mod driver;
pub mod integrator;
pub mod plan;
pub mod system;
