//! shoal: fast, checked dynamics of jointed robots rolling on a moving platform.
//!
//! The kernels in [`generated`] are derived at build time from the model files in `model/`
//! (see `build.rs` and the `shoal-codegen` crate); this crate integrates and controls them and
//! does not depend on symbolica.

pub mod generated {
    //! Kernels generated from `model/*.toml`: one module per model.
    include!(concat!(env!("OUT_DIR"), "/models.rs"));
}
pub mod control;
pub mod handcoded;
pub mod integrator;
pub mod output;
pub mod plot;
pub mod report;
pub mod scenario;
pub mod sim;
pub mod sweep;
pub mod system;

/// The README's Rust examples, compiled and run as doc-tests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
pub mod animate;
