//! shoal: fast, checked dynamics of jointed robots rolling on a moving platform.
//!
//! The kernels in [`generated`] are derived at build time from the model files in `model/`
//! (see `build.rs` and the `shoal-codegen` crate); this crate integrates and controls them and
//! does not depend on symbolica.
//!
//! # Quick start
//!
//! Load a scenario, run it, read a final value:
//!
//! ```
//! use std::path::Path;
//!
//! let path = "scenarios/paper/school_of_two.toml";
//! let scenario = shoal::Scenario::load(Path::new(path))?;
//! let setup = scenario.setup(path)?;
//! let result = shoal::run(&setup.system, setup.controller.clone(), &setup.options, |_t| {})?;
//!
//! let last = result.samples.last().expect("a run keeps its first sample at least");
//! let x = result.names.iter().position(|n| n == "platform_x").unwrap();
//! // two robots swimming on a free platform push it backwards
//! assert!(last.y[x] < 0.0);
//! # Ok::<(), shoal::Error>(())
//! ```
//!
//! Call a generated kernel directly: `examples/call_kernel.rs`; the user guide is the book in
//! `docs/` (`docs/SUMMARY.md`).
//!
//! # Layers, bottom up
//! - [`fs`]: atomic file writing and output folders that own their files (the bottom layer
//!   that output and sweep both write through);
//! - [`model`]: the [`Model`] trait and [`Descriptor`] every generated module implements;
//! - [`dynamics`]: the [`System`] of platform and robots, its right-hand side, the integrators
//!   and the driver ([`run`]);
//! - [`control`]: heading and school controllers, written against the model's generated kernels;
//! - [`scenario`]: scenario files ([`Scenario`]), their validation and the [`Setup`] they build;
//! - [`output`]: CSV and JSON, figures, the animation, reports;
//! - [`sweep`]: parameter grids over scenario keys ([`Sweep`]), shards and their merge.

// The generated docs quote the model files' own text, units in brackets among it
// (`mass [kg]`), which rustdoc would read as links.
#[allow(rustdoc::broken_intra_doc_links)]
pub mod generated {
    //! Kernels generated from `model/*.toml`: one module per model.
    include!(concat!(env!("OUT_DIR"), "/models.rs"));
}
pub mod control;
pub mod dynamics;
mod error;
pub mod fs;
pub mod gait;
pub mod geometry;
#[doc(hidden)] // the benchmarks' hand-written baseline, not part of the API
pub mod handcoded;
pub mod model;
pub mod optimize;
pub mod output;
pub mod scenario;
pub mod sweep;

// What a user needs, at the root.
pub use dynamics::driver::{run, run_with, RunOptions, RunResult, Sample, SimError};
pub use dynamics::integrator::{Method, Tolerances};
pub use dynamics::system::System;
pub use error::{Error, Result};
pub use model::{Descriptor, Model};
pub use scenario::{Scenario, ScenarioError, Setup};
pub use sweep::{Metric, Param, Sweep, SweepError, SweepResult};

/// The README's Rust examples, compiled and run as doc-tests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;

/// The book's Rust examples (`docs/models.md`), compiled and run as doc-tests.
#[doc = include_str!("../docs/models.md")]
#[cfg(doctest)]
pub struct ModelsDoctests;
