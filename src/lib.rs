//! shoal: fast, checked dynamics of jointed robots rolling on a moving platform.
//!
//! The kernels in [`generated`] are derived at build time from the model files in `model/`
//! (see `build.rs` and the `shoal-codegen` crate); this crate integrates and controls them and
//! does not depend on symbolica.
//!
//! Layers, bottom up:
//! - [`model`]: the [`model::Model`] trait and descriptor every generated module implements;
//! - [`dynamics`]: the system of platform and robots, its right-hand side, the integrator and
//!   the driver that runs it;
//! - [`control`]: heading controllers, written against the model's generated control kernels;
//! - [`scenario`]: scenario files and their validation;
//! - [`output`]: CSV and JSON, figures, the animation, reports;
//! - [`sweep`]: parameter grids over scenario keys.

pub mod generated {
    //! Kernels generated from `model/*.toml`: one module per model.
    include!(concat!(env!("OUT_DIR"), "/models.rs"));
}
pub mod control;
pub mod dynamics;
pub mod handcoded;
pub mod model;
pub mod output;
pub mod scenario;
pub mod sweep;

// The paths of earlier releases.
pub use dynamics::{driver as sim, integrator, system};
pub use output::{animate, plot, report};

/// The README's Rust examples, compiled and run as doc-tests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
