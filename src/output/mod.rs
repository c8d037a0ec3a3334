//! What a run leaves behind: `trajectory.csv` and `summary.json`, figures, the animation and
//! reports over several runs.
pub mod animate;
pub mod files;
pub mod plot;
pub mod report;

pub use files::{columns, rows, run_summary, summary, trajectory_csv, write};
