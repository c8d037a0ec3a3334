//! What the driver keeps besides the integrator's state: the diagnostics accumulated over the
//! output samples ([`DiagnosticsAcc`]), and a digital controller's zero-order hold ([`Hold`]).
//! Both are written against the [`System`] and the [`Controller`] the driver runs.

use crate::control::{Command, Controller};
use crate::dynamics::integrator::Integrator;
use crate::dynamics::result::{Diagnostics, Sample};
use crate::dynamics::system::{Platform, System};

/// Diagnostics over the samples of a run, updated at each sample in output order.
pub(crate) struct DiagnosticsAcc {
    free: bool,
    passive: bool,
    p0: [f64; 2],
    e0: f64,
    /// The platform's position at t = 0.
    start: [f64; 2],
    diag: Diagnostics,
    /// Heading errors after the transient (controlled runs).
    herr: Vec<f64>,
    /// How long the controller's primary task has been saturated without a break \[s\].
    pub(crate) saturated_for: f64,
}

impl DiagnosticsAcc {
    pub(crate) fn new(sys: &System, y0: &[f64]) -> DiagnosticsAcc {
        let passive =
            sys.robots.iter().all(|r| r.conservative()) && sys.platform != Platform::Driven;
        let free = matches!(sys.platform, Platform::Free { .. });
        DiagnosticsAcc {
            free,
            passive,
            p0: sys.momentum(0.0, y0),
            e0: sys.energy(0.0, y0).unwrap_or(0.0),
            start: [y0[0], y0[1]],
            diag: Diagnostics {
                max_momentum_error: free.then_some(0.0),
                max_energy_drift_rel: passive.then_some(0.0),
                ..Diagnostics::default()
            },
            herr: Vec::new(),
            saturated_for: 0.0,
        }
    }

    /// The sample `(t_out, y)` with its command; `prev` is the sample before it, `first` says
    /// whether this is the run's first sample. `output_interval` is the samples' spacing \[s\],
    /// and heading errors count from `transient` \[s\] on.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn sample(
        &mut self,
        sys: &System,
        output_interval: f64,
        transient: f64,
        t_out: f64,
        y: &[f64],
        prev: Option<&Sample>,
        command: Option<&Command>,
        controller: Option<&Controller>,
        first: bool,
    ) {
        let (p0, e0, diag) = (self.p0, self.e0, &mut self.diag);
        if self.free {
            let p = sys.momentum(t_out, y);
            let e = ((p[0] - p0[0]).powi(2) + (p[1] - p0[1]).powi(2)).sqrt();
            diag.max_momentum_error = Some(diag.max_momentum_error.unwrap_or(0.0).max(e));
        }
        if self.passive {
            let e = (sys.energy(t_out, y).unwrap_or(e0) - e0).abs() / e0.abs().max(1e-300);
            diag.max_energy_drift_rel = Some(diag.max_energy_drift_rel.unwrap_or(0.0).max(e));
        }
        diag.max_constraint_residual = diag
            .max_constraint_residual
            .max(sys.constraint_residual(t_out, y));
        diag.max_platform_speed = diag
            .max_platform_speed
            .max((y[2] * y[2] + y[3] * y[3]).sqrt());
        diag.max_platform_excursion = diag
            .max_platform_excursion
            .max((y[0] - self.start[0]).hypot(y[1] - self.start[1]));
        if let Some(prev) = prev {
            let dt = t_out - prev.t;
            if dt > 0.0 {
                let a = (y[2] - prev.y[2]).hypot(y[3] - prev.y[3]) / dt;
                diag.max_platform_acceleration = diag.max_platform_acceleration.max(a);
            }
        }
        for (m, x) in diag.max_platform_offset.iter_mut().zip(&y[..2]) {
            *m = m.max(x.abs());
        }
        if let Some(c) = command {
            diag.peak_demand = Some(
                diag.peak_demand
                    .unwrap_or(0.0)
                    .max(c.demand[0].hypot(c.demand[1])),
            );
            if c.saturated && !first {
                *diag.saturated_seconds.get_or_insert(0.0) += output_interval;
            } else {
                diag.saturated_seconds.get_or_insert(0.0);
            }
        }
        if let (Some(c), Some(ctrl)) = (command, controller) {
            let ir = ctrl.heading().robot;
            if t_out >= transient {
                if let Some(h) = sys.descriptor(ir).heading {
                    self.herr.push(y[sys.offset(ir) + h] - c.theta_des);
                }
            }
        }
        if let Some(c) = command {
            self.saturated_for = if c.saturated && !first {
                self.saturated_for + output_interval
            } else {
                0.0
            };
        }
    }

    /// The run's diagnostics: the heading errors' RMS and largest, and the waypoints reached.
    pub(crate) fn finish(mut self, controller: Option<&Controller>) -> Diagnostics {
        if controller.is_some() && !self.herr.is_empty() {
            let herr = &self.herr;
            let rms = (herr.iter().map(|e| e * e).sum::<f64>() / herr.len() as f64).sqrt();
            self.diag.heading_rms_error = Some(rms);
            self.diag.heading_max_error = Some(herr.iter().fold(0.0, |m: f64, e| m.max(e.abs())));
        }
        if let Some(c) = controller {
            if !c.heading().reached.is_empty() {
                self.diag.waypoints_reached = Some(c.heading().reached.clone());
            }
        }
        self.diag
    }
}

/// A digital controller's zero-order hold: the command computed at `k * period` and held until
/// the next period. Without a period (or a controller) it holds nothing.
pub(crate) struct Hold {
    period: Option<f64>,
    /// The command in force, from `held.0` on.
    held: Option<(f64, Command)>,
    /// The one before it (for samples inside the step that reached `held.0`).
    before: Option<Command>,
    /// The period in force.
    k: usize,
}

impl Hold {
    pub(crate) fn start(
        period: Option<f64>,
        controller: Option<&Controller>,
        sys: &System,
        y0: &[f64],
    ) -> Hold {
        let held = match (period, controller) {
            (Some(_), Some(c)) => Some((0.0, c.command(0.0, sys, y0))),
            _ => None,
        };
        Hold {
            period,
            held,
            before: None,
            k: 0,
        }
    }

    /// The command held now, if any.
    pub(crate) fn command(&self) -> Option<Command> {
        self.held.as_ref().map(|h| h.1)
    }

    /// Under a hold, a sample's command carries the held command in force at `t_out` (its
    /// target stays `t_out`'s).
    pub(crate) fn apply(&self, t_out: f64, cmd: &mut Command) {
        let h = match (&self.held, &self.before) {
            (Some((t0, _)), Some(before)) if t_out < *t0 - 1e-12 => Some(before),
            (Some((_, h)), _) => Some(h),
            _ => None,
        };
        if let Some(h) = h {
            cmd.accel = h.accel;
            cmd.joint = h.joint;
            cmd.demand = h.demand;
            cmd.saturated = h.saturated;
            cmd.authority = h.authority;
        }
    }

    /// Where the next step must end: the next period's start (or the run's end).
    pub(crate) fn step_end(&self, duration: f64) -> f64 {
        match self.period {
            Some(p) => ((self.k + 1) as f64 * p).min(duration),
            None => duration,
        }
    }

    /// After a step that reached `t_end`, the next period: a new command, held from here on
    /// (at the end time too, so that a sample there carries the command of its own instant).
    /// Returns whether the integrator's derivative must be recomputed.
    pub(crate) fn after_step(
        &mut self,
        t_end: f64,
        controller: Option<&Controller>,
        sys: &System,
        integ: &Integrator,
    ) -> bool {
        let (Some(_), Some(c)) = (self.period, controller) else {
            return false;
        };
        if integ.t() < t_end - 1e-12 * t_end.max(1.0) {
            return false;
        }
        self.k += 1;
        let t0 = integ.t();
        let mut y = integ.y().to_vec();
        sys.apply_prescribed(integ.t(), &mut y);
        self.before = self.held.take().map(|h| h.1);
        self.held = Some((t0, c.command(integ.t(), sys, &y)));
        true
    }
}
