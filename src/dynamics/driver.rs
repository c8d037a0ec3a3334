//! The driver: integrates a [`System`] (with an optional [`Controller`]), samples it on a
//! fixed output grid by dense output, and collects diagnostics.
//!
//! [`run_with`] is the stepping loop; its parts are `Regularity` (the chart check after each
//! step), the output grid, the diagnostics accumulator and the zero-order hold
//! (`super::sampling`), and the budget check.
//!
//! One arrow runs up a layer: the driver calls [`crate::control`]'s [`Controller`] (its command
//! before each right-hand side, its supervisor after each step) and reads its [`Command`] into
//! the samples. The controllers are written against [`System`], so the loop that runs both
//! sits here, where the system is; a controller trait owned by this layer would remove the
//! arrow, and is not built yet.

#[cfg(doc)]
use crate::control::Command;
use crate::control::Controller;
use crate::dynamics::integrator::{IntegrationError, Integrator, Method, Tolerances};
pub use crate::dynamics::result::{Diagnostics, RunResult, Sample, Stopped};
use crate::dynamics::sampling::{DiagnosticsAcc, Hold};
use crate::dynamics::system::{Platform, RhsScratch, StepEval, System};

/// Run settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// Simulated time \[s\].
    pub duration: f64,
    /// Time between output samples \[s\].
    pub output_interval: f64,
    pub tol: Tolerances,
    /// The integration method.
    pub method: Method,
    /// Heading errors are measured from this time on \[s\] (after the transient).
    pub transient: f64,
    /// Limits on the work of one run.
    pub budget: Budget,
    /// A digital controller's period \[s\]: the command is computed at `k * period` and held
    /// until the next (zero-order hold), as a real platform's controller does. `None`: the
    /// command follows the state continuously.
    pub control_period: Option<f64>,
}

/// Limits on the work of one run. A run that reaches one stops early: the rows up to that time
/// are kept and [`RunResult::stopped`] says why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    /// Most accepted integration steps.
    pub max_steps: usize,
    /// Most wall-clock seconds (none by default: a run is deterministic unless this is set).
    pub wall_limit: Option<f64>,
}

/// The default step budget: about 100 times the most steps a shipped scenario takes (the
/// `waypoints-reach` paper scenario: 9,348 accepted steps, measured with `shoal paper`).
pub const DEFAULT_MAX_STEPS: usize = 1_000_000;

impl Default for Budget {
    fn default() -> Self {
        Budget {
            max_steps: DEFAULT_MAX_STEPS,
            wall_limit: None,
        }
    }
}

/// A run that had to stop.
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    #[error("integration stopped at t = {t}: {cause}\nstate: {}", fmt_state(state))]
    Integration {
        t: f64,
        cause: String,
        state: Vec<(String, f64)>,
    },
    #[error("invalid setup: {0}")]
    Setup(String),
    #[error("interrupted at t = {t}")]
    Interrupted { t: f64 },
    #[error("the chart of robot {robot} (model `{model}`) is singular at t = {t}: det = {det:e} (it was {det0:e} at t = 0); the model's runtime chart cannot represent this configuration\nstate: {}", fmt_state(state))]
    Singular {
        t: f64,
        robot: usize,
        model: &'static str,
        det: f64,
        det0: f64,
        state: Vec<(String, f64)>,
    },
    #[error("robot {robot} (model `{model}`) is on a singular shape at t = {t} ({}): with {prescribed} prescribed, the constraints do not fix its other chart velocities there (regularity {regularity:.3e}, below {SINGULAR_RATIO:e} is singular; see System::mode_regularity)", fmt_state(shape))]
    SingularShape {
        t: f64,
        robot: usize,
        model: &'static str,
        /// [`System::mode_regularity`] at `t`.
        regularity: f64,
        /// The prescribed coordinates.
        prescribed: String,
        /// The robot's coordinates other than its position and heading, by name.
        shape: Vec<(String, f64)>,
    },
}

impl SimError {
    /// When the run stopped, if it started.
    pub fn t(&self) -> Option<f64> {
        match self {
            SimError::Integration { t, .. }
            | SimError::Singular { t, .. }
            | SimError::SingularShape { t, .. }
            | SimError::Interrupted { t } => Some(*t),
            SimError::Setup(_) => None,
        }
    }
}

/// Most rows a run writes (`duration / output_interval`).
pub const MAX_ROWS: usize = 10_000_000;

/// A chart whose determinant falls below this fraction of its value at t = 0 is singular.
pub const SINGULAR_RATIO: f64 = 1e-8;

/// The stop of a run whose robot left a platform of `size` at the integrator's state.
fn left_platform(
    sys: &System,
    integ: &Integrator,
    size: [f64; 2],
    names: &[String],
) -> Option<Stopped> {
    let message = off_platform(sys, integ.t(), integ.y(), size)?;
    Some(stopped_at(
        "platform_size",
        message,
        integ.t(),
        names,
        integ.y(),
    ))
}

/// Why a robot is not on a platform of `size` (`[width, depth]`, centred on the origin of the
/// robots' coordinates): the first drawn point outside it.
fn off_platform(sys: &System, t: f64, y: &[f64], size: [f64; 2]) -> Option<String> {
    let mut pts = [0.0; 64];
    for i in 0..sys.robots.len() {
        let r = &sys.robots[i];
        let d = r.descriptor();
        let n = d.points.len().min(32);
        let s = sys.robot_state(t, y, i);
        if !r
            .model
            .draw(&r.params, s.q(), &mut pts[..2 * d.points.len().min(32)])
        {
            // no drawing: the reference point
            let [px, py] = d.position;
            pts[0] = s.q()[px];
            pts[1] = s.q()[py];
            if pts[0].abs() > 0.5 * size[0] || pts[1].abs() > 0.5 * size[1] {
                return Some(format!(
                    "robot {i} left the platform ({} m x {} m): its position is ({:.4}, {:.4}) m",
                    size[0], size[1], pts[0], pts[1]
                ));
            }
            continue;
        }
        for k in 0..n {
            let (x, yy) = (pts[2 * k], pts[2 * k + 1]);
            if x.abs() > 0.5 * size[0] || yy.abs() > 0.5 * size[1] {
                return Some(format!(
                    "robot {i} left the platform ({} m x {} m): its point `{}` is at ({x:.4}, {yy:.4}) m at t = {t:.6} s",
                    size[0], size[1], d.points[k]
                ));
            }
        }
    }
    None
}

fn fmt_state(s: &[(String, f64)]) -> String {
    s.iter()
        .map(|(n, v)| format!("{n}={v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Names of the state entries, as in `trajectory.csv`.
pub fn state_names(sys: &System) -> Vec<String> {
    sys.state_names()
}

/// Run a simulation. `progress` is called with the simulated time after each accepted step.
pub fn run(
    sys: &System,
    controller: Option<Controller>,
    opts: &RunOptions,
    mut progress: impl FnMut(f64),
) -> Result<RunResult, SimError> {
    run_with(sys, controller, opts, |t| {
        progress(t);
        std::ops::ControlFlow::Continue(())
    })
}

/// As [`run`], but `progress` may stop the run (a Ctrl-C seen by a caller):
/// `ControlFlow::Break` ends it with [`SimError::Interrupted`].
pub fn run_with(
    sys: &System,
    mut controller: Option<Controller>,
    opts: &RunOptions,
    mut progress: impl FnMut(f64) -> std::ops::ControlFlow<()>,
) -> Result<RunResult, SimError> {
    check_run(sys, controller.as_ref(), opts)?;
    let n_inputs = sys.inputs().len();
    let start = std::time::Instant::now();
    let names = sys.state_names();
    let (y0, notes) = start_state(sys);
    let regularity = Regularity::checked_start(sys, &names, &y0)?;
    let mut integ = Integrator::new(opts.method, 0.0, y0.clone(), opts.tol);
    let mut outputs = Outputs {
        grid: OutputGrid::new(opts)?,
        next: 0,
        buf: vec![0.0; sys.dim()],
        samples: Vec::new(),
    };
    let mut acc = DiagnosticsAcc::new(sys, &y0);
    let mut stopped: Option<Stopped>;
    let platform_size = controller
        .as_ref()
        .and_then(|c| c.limits())
        .and_then(|l| l.size);
    if let Some(size) = platform_size {
        if let Some(m) = off_platform(sys, 0.0, &y0, size) {
            return Err(SimError::Setup(format!("at t = 0: {m}")));
        }
    }
    let to_err = |e: IntegrationError| integration_error(sys, &names, &y0, e);
    let mut hold = Hold::start(opts.control_period, controller.as_ref(), sys, &y0);
    // the controller's evaluation of its robot, reused by the right-hand side at the same t and
    // y (written by each evaluation before it is read, so one for the whole run)
    let mut ev = StepEval::default();
    // the free platform's working storage, the run's own
    let mut scratch = RhsScratch::default();
    loop {
        stopped = outputs.emit(
            sys,
            &integ,
            controller.as_ref(),
            &hold,
            &mut acc,
            opts,
            &names,
        )?;
        if stopped.is_some() {
            break;
        }
        if integ.t() >= opts.duration || !outputs.pending() {
            break;
        }
        // under a hold, steps end at the next period's start
        let t_end = hold.step_end(opts.duration);
        let ctrl = controller.as_ref();
        let hold_cmd = hold.command();
        let mut rhs =
            |t: f64, y: &[f64], dy: &mut [f64]| -> Result<(), crate::dynamics::common::RhsError> {
                let s = Some(&mut scratch);
                match ctrl {
                    Some(_) if hold_cmd.is_some() => {
                        let c = hold_cmd.expect("checked");
                        sys.rhs_with_scratch(t, y, dy, c.accel, &c.joint[..n_inputs], None, s)
                    }
                    Some(c) => {
                        let c = c.command_with(t, sys, y, &mut ev);
                        let (j, e) = (&c.joint[..n_inputs], Some(&ev));
                        sys.rhs_with_scratch(t, y, dy, c.accel, j, e, s)
                    }
                    None => sys.rhs_with_scratch(t, y, dy, [0.0; 2], &[], None, s),
                };
                Ok(())
            };
        if let Some((limit, message)) = budget_hit(opts, &integ, start) {
            stopped = Some(stopped_at(limit, message, integ.t(), &names, integ.y()));
            break;
        }
        integ.step(&mut rhs, t_end).map_err(to_err)?;
        if outputs.due_by(integ.t()) {
            // a sample falls in this step: its dense output, with this step's right-hand side
            integ.prepare_dense(&mut rhs).map_err(to_err)?;
        }
        regularity.check(sys, &names, integ.t(), integ.y())?;
        if let Some(s) = platform_size.and_then(|size| left_platform(sys, &integ, size, &names)) {
            stopped = Some(s);
            break;
        }
        if progress(integ.t()).is_break() {
            return Err(SimError::Interrupted { t: integ.t() });
        }
        if let Some(c) = controller.as_mut() {
            if c.after_step(integ.t(), sys, integ.y()) {
                integ.reset_derivative();
            }
        }
        if hold.after_step(t_end, controller.as_ref(), sys, &integ) {
            integ.reset_derivative();
        }
    }
    let diagnostics = acc.finish(controller.as_ref());
    let (positions, inputs) = layout(sys);
    Ok(RunResult {
        names,
        positions,
        inputs,
        samples: outputs.samples,
        stats: integ.stats(),
        method: integ.method(),
        diagnostics,
        wall_seconds: start.elapsed().as_secs_f64(),
        stopped,
        notes,
    })
}

/// The state at t = 0: the prescribed coordinates on their gaits, the chart velocities made
/// consistent with them, and what that changed (the run's notes).
fn start_state(sys: &System) -> (Vec<f64>, Vec<String>) {
    let mut y0 = sys.initial_state();
    sys.apply_prescribed(0.0, &mut y0);
    let notes = sys.make_consistent(0.0, &mut y0);
    (y0, notes)
}

/// What a run needs of its system, controller and options, checked before it starts.
fn check_run(
    sys: &System,
    controller: Option<&Controller>,
    opts: &RunOptions,
) -> Result<(), SimError> {
    if sys.robots.is_empty() {
        return Err(SimError::Setup("no robots".into()));
    }
    if let Some(i) = sys.stale_params() {
        return Err(SimError::Setup(format!(
            "robot {i}'s parameters changed after the system was built: call System::prepare (or set them with System::set_param) so that its kernels are prepared for them"
        )));
    }
    if !(opts.duration > 0.0 && opts.output_interval > 0.0) {
        return Err(SimError::Setup(
            "duration and output_interval must be positive".into(),
        ));
    }
    let heading = matches!(controller, Some(Controller::Heading(_)));
    let school = matches!(controller, Some(Controller::School(_)));
    if (sys.platform == Platform::Driven) != heading {
        return Err(SimError::Setup(
            "a driven platform needs a heading controller, and a heading controller needs a driven platform".into(),
        ));
    }
    if school && (!matches!(sys.platform, Platform::Free { .. }) || sys.inputs().is_empty()) {
        return Err(SimError::Setup(
            "a school controller needs a free platform and at least one actuated joint".into(),
        ));
    }
    if !sys.inputs().is_empty() && !school {
        return Err(SimError::Setup(
            "actuated joints need a school controller to set their accelerations".into(),
        ));
    }
    Ok(())
}

/// Each robot's chart determinant at t = 0; a run stops where one falls below
/// [`SINGULAR_RATIO`] of it.
struct Regularity {
    det0: Vec<f64>,
}

impl Regularity {
    fn at_start(sys: &System, y0: &[f64]) -> Regularity {
        let det0 = (0..sys.robots.len())
            .map(|i| {
                let s = sys.robot_state(0.0, y0, i);
                sys.robots[i].model.regularity(sys.prepared(i), s.q())
            })
            .collect();
        Regularity { det0 }
    }

    /// [`Regularity::at_start`], with the start itself checked: its charts and its shapes.
    fn checked_start(sys: &System, names: &[String], y0: &[f64]) -> Result<Regularity, SimError> {
        let regularity = Regularity::at_start(sys, y0);
        regularity.check(sys, names, 0.0, y0)?;
        check_shapes(sys, 0.0, y0)?;
        Ok(regularity)
    }

    /// `Err(Singular)` naming the first robot whose chart is singular at `(t, y)`.
    fn check(&self, sys: &System, names: &[String], t: f64, y: &[f64]) -> Result<(), SimError> {
        let mut q = [0.0; crate::model::MAX_Q];
        for (i, r) in sys.robots.iter().enumerate() {
            let n = sys.robot_q_into(t, y, i, &mut q);
            let det = r.model.regularity(sys.prepared(i), &q[..n]);
            let scale = self.det0[i].abs();
            let regular = det.abs() > SINGULAR_RATIO * scale;
            if !regular || scale == 0.0 {
                return Err(SimError::Singular {
                    t,
                    robot: i,
                    model: r.descriptor().name,
                    det,
                    det0: self.det0[i],
                    state: named(names, y),
                });
            }
        }
        Ok(())
    }
}

/// `Err(SingularShape)` naming the first robot whose prescription is singular at `(t, y)`
/// ([`System::mode_regularity`] below [`SINGULAR_RATIO`]).
fn check_shapes(sys: &System, t: f64, y: &[f64]) -> Result<(), SimError> {
    for i in 0..sys.robots.len() {
        let Some(reg) = sys.mode_regularity(t, y, i) else {
            continue;
        };
        if reg.is_nan() || reg < SINGULAR_RATIO {
            let d = sys.descriptor(i);
            let s = sys.robot_state(t, y, i);
            let placement: Vec<usize> = d.position.iter().copied().chain(d.heading).collect();
            let shape = (0..d.coordinates.len())
                .filter(|j| !placement.contains(j))
                .map(|j| (d.coordinates[j].name.to_string(), s.q()[j]))
                .collect();
            let prescribed = sys.robots[i]
                .prescribed
                .iter()
                .map(|p| d.coordinates[p.coordinate].name)
                .collect::<Vec<_>>()
                .join(", ");
            return Err(SimError::SingularShape {
                t,
                robot: i,
                model: d.name,
                regularity: reg,
                prescribed,
                shape,
            });
        }
    }
    Ok(())
}

/// The output grid: `k * output_interval`, plus the final time if it is off the grid.
struct OutputGrid {
    n_grid: usize,
    /// The last sample's index.
    n_out: usize,
    interval: f64,
    duration: f64,
}

impl OutputGrid {
    fn new(opts: &RunOptions) -> Result<OutputGrid, SimError> {
        let n_grid = (opts.duration / opts.output_interval + 1e-9).floor() as usize;
        let off_grid = opts.duration - n_grid as f64 * opts.output_interval > 1e-9 * opts.duration;
        let n_out = if off_grid { n_grid + 1 } else { n_grid };
        let rows = opts.duration / opts.output_interval;
        if rows.is_nan() || rows > MAX_ROWS as f64 {
            return Err(SimError::Setup(format!(
                "duration / output_interval = {:e} rows; at most {MAX_ROWS} are written (raise output_interval)",
                opts.duration / opts.output_interval
            )));
        }
        Ok(OutputGrid {
            n_grid,
            n_out,
            interval: opts.output_interval,
            duration: opts.duration,
        })
    }

    /// The time of sample `k`.
    fn time(&self, k: usize) -> f64 {
        if k > self.n_grid {
            self.duration
        } else {
            k as f64 * self.interval
        }
    }
}

/// The samples taken so far on the output grid, and the buffer dense output is read into.
struct Outputs {
    grid: OutputGrid,
    /// The next sample's index.
    next: usize,
    buf: Vec<f64>,
    samples: Vec<Sample>,
}

impl Outputs {
    /// Samples are still to come.
    fn pending(&self) -> bool {
        self.next <= self.grid.n_out
    }

    /// The next sample falls at or before `t`.
    fn due_by(&self, t: f64) -> bool {
        self.pending() && self.grid.time(self.next) <= t + 1e-12
    }

    /// Take every sample that the last accepted step covers: the state by dense output (the
    /// prescribed coordinates exact), the controller's command (under a hold, the one in
    /// force), the diagnostics. `Some` where a school controller reports that its target is
    /// out of reach: the run stops at that sample.
    #[allow(clippy::too_many_arguments)]
    fn emit(
        &mut self,
        sys: &System,
        integ: &Integrator,
        controller: Option<&Controller>,
        hold: &Hold,
        acc: &mut DiagnosticsAcc,
        opts: &RunOptions,
        names: &[String],
    ) -> Result<Option<Stopped>, SimError> {
        while self.pending() {
            let t_out = self.grid.time(self.next);
            if t_out > integ.t() + 1e-12 {
                break;
            }
            if self.next == 0 {
                self.buf.copy_from_slice(integ.y());
            } else {
                integ.dense(t_out, &mut self.buf);
            }
            let mut y = self.buf.clone();
            sys.apply_prescribed(t_out, &mut y);
            let command = controller.map(|c| {
                let mut cmd = c.command(t_out, sys, &y);
                hold.apply(t_out, &mut cmd);
                cmd
            });
            acc.sample(
                sys,
                opts.output_interval,
                opts.transient,
                t_out,
                &y,
                self.samples.last(),
                command.as_ref(),
                controller,
                self.next == 0,
            );
            let unreachable = match (controller, &command) {
                (Some(Controller::School(sc)), Some(c)) => {
                    sc.unreachable(t_out, c, acc.saturated_for)
                }
                _ => None,
            };
            check_sample(names, t_out, &y)?;
            self.samples.push(Sample {
                t: t_out,
                y,
                command,
            });
            self.next += 1;
            if let Some((limit, message)) = unreachable {
                let last = self.samples.last().expect("just pushed");
                return Ok(Some(stopped_at(limit, message, t_out, names, &last.y)));
            }
        }
        Ok(None)
    }
}

/// A non-finite entry of a sample stops the run, naming it.
fn check_sample(names: &[String], t: f64, y: &[f64]) -> Result<(), SimError> {
    for (i, v) in y.iter().enumerate() {
        if !v.is_finite() {
            return Err(SimError::Integration {
                t,
                cause: format!("non-finite state entry `{}`", names[i]),
                state: named(names, y),
            });
        }
    }
    Ok(())
}

/// The step or wall-clock budget, where the run has used it up.
fn budget_hit(
    opts: &RunOptions,
    integ: &Integrator,
    start: std::time::Instant,
) -> Option<(&'static str, String)> {
    if integ.stats().steps >= opts.budget.max_steps {
        return Some(("max_steps", format!(
            "the step budget max_steps = {} was used up at t = {:.6} s of {} s (last step size {:.3e} s){}",
            opts.budget.max_steps,
            integ.t(),
            opts.duration,
            integ.step_size(),
            if integ.step_size() < 1e-9 * integ.t().abs().max(1.0) {
                "; the step size has stalled: the dynamics are stiff or near-singular here (a very light platform, a very fast gait)"
            } else {
                "; raise max_steps in the scenario file to go on"
            }
        )));
    }
    match opts.budget.wall_limit {
        Some(w) if start.elapsed().as_secs_f64() > w => Some((
            "wall_limit",
            format!(
                "the wall-clock limit wall_limit = {w} s was reached at t = {:.6} s of {} s",
                integ.t(),
                opts.duration
            ),
        )),
        _ => None,
    }
}

/// The state as `(name, value)` pairs, for messages.
fn named(names: &[String], y: &[f64]) -> Vec<(String, f64)> {
    names.iter().cloned().zip(y.iter().copied()).collect()
}

fn stopped_at(
    limit: &'static str,
    message: String,
    t: f64,
    names: &[String],
    y: &[f64],
) -> Stopped {
    Stopped {
        limit,
        message,
        t,
        state: named(names, y),
    }
}

/// An integration failure as a [`SimError`]: at a singular shape, [`SimError::SingularShape`];
/// elsewhere the failure, with each bordered prescription's regularity there and at t = 0
/// where it has fallen below 1% of its start (a shape approaching a singular one makes the
/// steps stall before it reaches it).
fn integration_error(sys: &System, names: &[String], y0: &[f64], e: IntegrationError) -> SimError {
    let (t, state) = match &e {
        IntegrationError::NonFinite { t, state, .. } => (*t, state.clone()),
        IntegrationError::StepSizeUnderflow { t, state, .. } => (*t, state.clone()),
        IntegrationError::Rhs { t, state, .. } => (*t, state.clone()),
    };
    if let Err(singular) = check_shapes(sys, t, &state) {
        return singular;
    }
    let mut cause = e.to_string();
    for i in 0..sys.robots.len() {
        if let (Some(now), Some(start)) = (
            sys.mode_regularity(t, &state, i),
            sys.mode_regularity(0.0, y0, i),
        ) {
            if now < 1e-2 * start {
                cause.push_str(&format!(
                    "; robot {i}'s shape regularity has fallen to {now:.3e} here from {start:.3e} at t = 0: a singular shape is near (see System::mode_regularity)"
                ));
            }
        }
    }
    SimError::Integration {
        t,
        cause,
        state: names.iter().cloned().zip(state).collect(),
    }
}

/// Each robot's reference-point indices in the state, and the names of a mixed school's joint
/// inputs.
fn layout(sys: &System) -> (Vec<[usize; 2]>, Vec<String>) {
    let positions = (0..sys.robots.len())
        .map(|i| {
            let d = sys.descriptor(i);
            [sys.offset(i) + d.position[0], sys.offset(i) + d.position[1]]
        })
        .collect();
    let inputs = sys
        .inputs()
        .iter()
        .enumerate()
        .map(|(j, &(ri, _))| {
            let q = sys.input_coordinate(j);
            format!("r{ri}_{}ddot", sys.descriptor(ri).coordinates[q].name)
        })
        .collect();
    (positions, inputs)
}

#[cfg(test)]
mod tests {
    //! The driver's parts on their own: the output grid, the budget, the hold without a
    //! period, and a short run on a free platform (its momentum conserved, its samples on the
    //! grid).
    use super::*;
    use crate::dynamics::system::{Gait, Robot};

    fn opts(duration: f64, output_interval: f64) -> RunOptions {
        RunOptions {
            duration,
            output_interval,
            tol: Tolerances::default(),
            method: Method::Dopri5,
            transient: 0.0,
            budget: Budget::default(),
            control_period: None,
        }
    }

    fn school_of_one() -> System {
        let mut r = Robot::new(crate::model::find("two_link").unwrap()).unwrap();
        let gait = Gait {
            amplitude: 0.5,
            frequency: 1.0,
            phase: 0.0,
            offset: 0.0,
            fourier: None,
        };
        r.prescribe("alpha", gait).unwrap();
        System::new(Platform::Free { mass: 1.0 }, vec![r])
    }

    #[test]
    fn the_output_grid_holds_the_duration_as_its_last_time() {
        // 1.0 / 0.3: three intervals, then the end off the grid
        let g = OutputGrid::new(&opts(1.0, 0.3)).unwrap();
        assert_eq!(g.n_out, 4);
        let times: Vec<f64> = (0..=g.n_out).map(|k| g.time(k)).collect();
        assert_eq!(times, [0.0, 0.3, 0.6, 0.8999999999999999, 1.0]);
        // on the grid: no extra sample
        let g = OutputGrid::new(&opts(1.0, 0.25)).unwrap();
        assert_eq!(g.n_out, 4);
        assert_eq!(g.time(4), 1.0);
        // more rows than may be written
        assert!(matches!(
            OutputGrid::new(&opts(1.0, 1e-8)),
            Err(SimError::Setup(m)) if m.contains("at most")
        ));
    }

    #[test]
    fn without_a_period_the_hold_holds_nothing() {
        let sys = school_of_one();
        let y0 = sys.initial_state();
        let hold = Hold::start(None, None, &sys, &y0);
        assert!(hold.command().is_none());
        assert_eq!(hold.step_end(7.5), 7.5);
    }

    #[test]
    fn a_spent_step_budget_stops_the_run_with_its_rows() {
        let sys = school_of_one();
        let mut o = opts(10.0, 0.5);
        o.budget.max_steps = 3;
        let res = run(&sys, None, &o, |_| {}).unwrap();
        let stopped = res.stopped.expect("the budget stops the run");
        assert_eq!(stopped.limit, "max_steps");
        assert_eq!(res.stats.steps, 3);
        assert!(res.samples.last().unwrap().t <= stopped.t);
        assert_eq!(stopped.state.len(), sys.dim());
    }

    #[test]
    fn a_free_platform_run_samples_the_grid_and_keeps_its_momentum() {
        let sys = school_of_one();
        let res = run(&sys, None, &opts(2.0, 0.5), |_| {}).unwrap();
        let t: Vec<f64> = res.samples.iter().map(|s| s.t).collect();
        assert_eq!(t, [0.0, 0.5, 1.0, 1.5, 2.0]);
        // a free platform conserves the total linear momentum; the bound is the integrator's
        // tolerance times the momentum's scale (masses of order 1, speeds below 10)
        let m = res.diagnostics.max_momentum_error.unwrap();
        assert!(m < 1e-7, "momentum error {m}");
        assert!(res.stopped.is_none());
    }
}
