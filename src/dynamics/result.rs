//! What a run gives back: its samples on the output grid, its diagnostics, its statistics, and
//! why it stopped early if it did. The driver ([`super::driver`]) fills these in; the outputs
//! (CSV, JSON, figures) and sweeps read them.

use crate::control::Command;
use crate::dynamics::integrator::{Method, Stats};
#[cfg(doc)]
use crate::dynamics::system::System;

/// Why a run stopped before its end time.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Stopped {
    /// Which limit: `max_steps` or `wall_limit`.
    pub limit: &'static str,
    pub message: String,
    /// Simulated time reached \[s\].
    pub t: f64,
    /// The state there.
    pub state: Vec<(String, f64)>,
}

/// One output sample.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Sample {
    pub t: f64,
    /// The state vector (prescribed joints hold their exact values).
    pub y: Vec<f64>,
    /// The controller's command, if one runs.
    pub command: Option<Command>,
}

/// Diagnostics over the run; `None` where one does not apply.
#[derive(Debug, Clone, PartialEq, Default)]
#[non_exhaustive]
pub struct Diagnostics {
    /// Largest deviation of total linear momentum from its initial value [kg m/s] (free platform).
    pub max_momentum_error: Option<f64>,
    /// Largest |E - E0| / |E0| (passive joints, platform not driven).
    pub max_energy_drift_rel: Option<f64>,
    /// Largest lateral wheel velocity [m/s].
    pub max_constraint_residual: f64,
    /// RMS heading error after the transient \[rad\] (controlled runs).
    pub heading_rms_error: Option<f64>,
    /// Largest heading error after the transient \[rad\].
    pub heading_max_error: Option<f64>,
    /// Time each waypoint was reached, in order.
    pub waypoints_reached: Option<Vec<Option<f64>>>,
    /// Largest platform speed [m/s].
    pub max_platform_speed: f64,
    /// Largest distance of the platform from its start \[m\], from the samples.
    pub max_platform_excursion: f64,
    /// Largest platform acceleration between consecutive samples [m/s^2]: the change of the
    /// sampled velocity over the output interval (a mean over each interval, so a lower bound
    /// of the peak), from the trajectory rather than the controller's command.
    pub max_platform_acceleration: f64,
    /// Largest |X| and |Y| \[m\]: the platform's offsets from the lab origin, which is the
    /// workspace's centre and, unless a scenario starts it elsewhere, its start; from the
    /// samples (a workspace is a rectangle).
    pub max_platform_offset: [f64; 2],
    /// Time the platform's limits kept the controller's primary task from being met \[s\]
    /// (samples where it was, times the output interval; controlled runs).
    pub saturated_seconds: Option<f64>,
    /// Largest acceleration the law asked for before the limits [m/s^2] (controlled runs).
    pub peak_demand: Option<f64>,
}

/// A finished run.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct RunResult {
    /// Names of the state entries (`platform_x`, ..., `r{i}_<coordinate>`, `r{i}_<velocity>`).
    pub names: Vec<String>,
    /// State-vector indices of each robot's reference point (its model's `position`).
    pub positions: Vec<[usize; 2]>,
    /// Names of the joint inputs of a mixed school (`r{i}_<coordinate>ddot`), in
    /// [`System::inputs`] order; empty otherwise.
    pub inputs: Vec<String>,
    pub samples: Vec<Sample>,
    pub stats: Stats,
    /// The integration method that ran.
    pub method: Method,
    pub diagnostics: Diagnostics,
    pub wall_seconds: f64,
    /// `Some` when a budget stopped the run early (the samples end there).
    pub stopped: Option<Stopped>,
    /// What the run changed or assumed (initial chart velocities made consistent with a
    /// prescribed coordinate outside the chart); `summary.json` lists them under `notes`.
    pub notes: Vec<String>,
}
