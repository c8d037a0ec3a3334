//! One error type for the library: [`Error`] wraps each layer's own error, so that a caller can
//! use `?` across layers (load a scenario, set it up, run it, sweep it, write its files) and
//! still match on what went wrong. Each variant's message is the wrapped error's.

/// Any error of the library.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A scenario file that cannot be read, parsed or set up (file, line, key and value).
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    /// A run that could not go on (a non-finite value, a singular chart, an interruption).
    #[error(transparent)]
    Sim(#[from] crate::dynamics::driver::SimError),
    /// A system built from parts that do not fit.
    #[error(transparent)]
    System(#[from] crate::dynamics::system::SystemError),
    /// An integration step that could not be taken.
    #[error(transparent)]
    Integration(#[from] crate::dynamics::common::IntegrationError),
    /// A planned start that could not be planned.
    #[error(transparent)]
    Plan(#[from] crate::control::plan::PlanError),
    /// A sweep's parameters, metric or grid.
    #[error(transparent)]
    Sweep(#[from] crate::sweep::SweepError),
    /// A sweep's shards and their merge.
    #[error(transparent)]
    Shard(#[from] crate::sweep::shard::ShardError),
    /// A kernel called by name with the wrong inputs.
    #[error(transparent)]
    Kernel(#[from] crate::model::KernelCallError),
    /// Reading or writing a file.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// `Result` with the library's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
