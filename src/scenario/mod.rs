//! Scenario files (TOML, unknown keys rejected) and their conversion to a runnable setup.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;
use toml::Spanned;

use crate::control::{
    lqr::{steady_school, LqrError, TurnLqr},
    Advance, Controller, HeadingController, JointBand, Law, SchoolController, Target,
};
use crate::dynamics::driver::RunOptions;
use crate::dynamics::integrator::Tolerances;
use crate::dynamics::system::{Fourier, Gait, Platform, Robot, System, MAX_HARMONICS};

pub mod shorthand;
pub(crate) mod validate;
pub use shorthand::{Joint, Link};

pub use crate::model::DEFAULT_MODEL;

/// A scenario file.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    /// The model of every robot that does not name its own (default: [`DEFAULT_MODEL`]).
    pub model: Option<Spanned<String>>,
    /// Simulated time \[s\].
    pub duration: f64,
    /// Time between rows of `trajectory.csv` \[s\].
    pub output_interval: f64,
    #[serde(default = "default_rtol")]
    pub rtol: f64,
    #[serde(default = "default_atol")]
    pub atol: f64,
    /// The integration method (default: whichever is faster at `rtol`,
    /// [`crate::dynamics::integrator::Method::default_for`]).
    pub method: Option<crate::dynamics::integrator::Method>,
    pub platform: PlatformSpec,
    pub robots: Vec<RobotSpec>,
    pub controller: Option<ControllerSpec>,
    /// Free text shown in reports.
    #[serde(default)]
    pub description: String,
    /// Defaults for `shoal sweep` (ignored by `shoal run`).
    pub sweep: Option<SweepSpec>,
    /// Most accepted integration steps (default [`crate::dynamics::driver::DEFAULT_MAX_STEPS`]).
    pub max_steps: Option<u64>,
    /// Most wall-clock seconds for the run (default: no limit, so runs stay deterministic).
    pub wall_limit: Option<f64>,
    /// Thresholds on the run's diagnostics: above them `shoal run` warns, and with
    /// `--strict` fails.
    #[serde(default)]
    pub checks: ChecksSpec,
    /// A figure that `shoal paper` draws over several scenarios (ignored by `shoal run`).
    pub overlay: Option<OverlaySpec>,
    /// The file's text, for locating errors (not a key).
    #[serde(skip)]
    pub source: String,
}

/// A `[sweep]` section in a scenario file: the defaults of `shoal sweep` (ignored by `run`).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Parameters as `path=lo:hi:n`.
    pub params: Vec<String>,
    /// A metric name (see `crate::sweep::Metric`).
    pub metric: String,
}

/// `[overlay]`: `shoal paper` draws robot 0's path of every scenario in its set that names the
/// same `file` into one figure, `<out>/<file>`, in the set's order, under `title`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OverlaySpec {
    /// The figure's file name in the set's output directory, ending in `.svg`.
    pub file: Spanned<String>,
    /// The figure's title.
    pub title: String,
}

/// `[checks]`: diagnostic thresholds. The defaults sit a little above what the shipped paper
/// scenarios reach at their tolerances (measured with `shoal paper`: momentum error 4.8e-10
/// kg m/s, relative energy drift 3.6e-10, constraint residual 8.9e-15 m/s), so that they stay
/// quiet on those and speak when a tolerance is loosened (school of two at rtol 1e-2: 55 kg m/s).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ChecksSpec {
    #[serde(default = "default_momentum_check")]
    pub max_momentum_error: f64,
    #[serde(default = "default_energy_check")]
    pub max_energy_drift: f64,
    #[serde(default = "default_residual_check")]
    pub max_constraint_residual: f64,
}

impl Default for ChecksSpec {
    fn default() -> Self {
        ChecksSpec {
            max_momentum_error: default_momentum_check(),
            max_energy_drift: default_energy_check(),
            max_constraint_residual: default_residual_check(),
        }
    }
}

fn default_momentum_check() -> f64 {
    1e-8
}
fn default_energy_check() -> f64 {
    1e-8
}
fn default_residual_check() -> f64 {
    1e-10
}

impl ChecksSpec {
    /// The diagnostics of `res` that exceed a threshold, one message each.
    pub fn exceeded(&self, res: &crate::dynamics::driver::RunResult) -> Vec<String> {
        let d = &res.diagnostics;
        let mut out = Vec::new();
        if let Some(m) = d
            .max_momentum_error
            .filter(|m| m.is_nan() || *m > self.max_momentum_error)
        {
            out.push(format!("momentum error {m:.3e} kg m/s exceeds checks.max_momentum_error = {:e} (tighten rtol)", self.max_momentum_error));
        }
        if let Some(e) = d
            .max_energy_drift_rel
            .filter(|e| e.is_nan() || *e > self.max_energy_drift)
        {
            out.push(format!("relative energy drift {e:.3e} exceeds checks.max_energy_drift = {:e} (tighten rtol)", self.max_energy_drift));
        }
        if d.max_constraint_residual.is_nan()
            || d.max_constraint_residual > self.max_constraint_residual
        {
            out.push(format!(
                "constraint residual {:.3e} m/s exceeds checks.max_constraint_residual = {:e}",
                d.max_constraint_residual, self.max_constraint_residual
            ));
        }
        out
    }
}

fn default_rtol() -> f64 {
    1e-10
}
fn default_atol() -> f64 {
    1e-12
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum PlatformSpec {
    // struct variants, so that `deny_unknown_fields` applies to them too (a key written after
    // `[platform]` that belongs at the top is an error, not silently dropped)
    Fixed {},
    Free {
        mass: f64,
        /// The platform's velocity at t = 0 [m/s] (default at rest). The robots start with
        /// it too (their velocities are relative to the platform), so the whole school moves
        /// at `v`: its total linear momentum is `(M + sum of the robots' masses) v` plus the
        /// robots' momentum relative to the platform, and the relative motion is that of the
        /// school started at rest (Galilean invariance).
        #[serde(default, deserialize_with = "validate::pair")]
        velocity: Option<[f64; 2]>,
    },
    Driven {
        /// Largest |platform acceleration| [m/s^2].
        #[serde(default)]
        max_acceleration: Option<f64>,
        /// Largest |platform velocity| [m/s].
        #[serde(default)]
        max_speed: Option<f64>,
        /// `[width, depth]` of the rectangle the platform's centre stays in, centred on the
        /// lab's origin \[m\], or one number for a square (needs `max_acceleration`: the
        /// platform brakes before its edges).
        #[serde(default, deserialize_with = "validate::square_or_pair")]
        workspace: Option<[f64; 2]>,
        /// `[width, depth]` of the platform itself, centred on its origin \[m\]: a robot whose
        /// drawn points leave it stops the run.
        #[serde(default, deserialize_with = "validate::pair")]
        size: Option<[f64; 2]>,
        /// The platform's velocity at t = 0 [m/s] (default at rest): a run that starts in
        /// motion, e.g. on a steady circle.
        #[serde(default, deserialize_with = "validate::pair")]
        velocity: Option<[f64; 2]>,
    },
}

#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LinkSpec {
    pub mass: f64,
    pub length: f64,
    pub inertia: f64,
}

/// One `[[robots]]` entry: in the model's own names (`params`, `initial`, `prescribed`), or
/// with the shorthand of a model that declares one (`[runtime.shorthand]`, as `two_link` does) (`position`, `heading`, `head`, `tail`, `joint`).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// This robot's model (default: the scenario's `model`).
    pub model: Option<Spanned<String>>,
    /// The model's `[parameters]`; missing ones take their typical values.
    #[serde(default)]
    pub params: BTreeMap<Spanned<String>, f64>,
    /// Initial coordinates and runtime-chart velocities (default 0).
    #[serde(default)]
    pub initial: BTreeMap<Spanned<String>, f64>,
    /// Coordinates that follow `amplitude cos(frequency t + phase)`.
    #[serde(default)]
    pub prescribed: BTreeMap<Spanned<String>, GaitSpec>,
    /// Coordinates whose acceleration a school controller sets (mixed schools).
    #[serde(default)]
    pub actuated: BTreeMap<Spanned<String>, ActuatedSpec>,
    /// shorthand: tail wheel `(x, y)` on the platform \[m\].
    #[serde(default, deserialize_with = "validate::pair")]
    pub position: Option<[f64; 2]>,
    /// shorthand: `theta` \[rad\].
    pub heading: Option<f64>,
    #[serde(default, deserialize_with = "validate::table")]
    pub head: Option<LinkSpec>,
    #[serde(default, deserialize_with = "validate::table")]
    pub tail: Option<LinkSpec>,
    pub joint: Option<JointSpec>,
}

/// A prescribed gait: `offset + amplitude cos(frequency t + phase)`, or a Fourier series
/// `offset + sum_k (cos[k-1] cos(k s) + sin[k-1] sin(k s))`, `s = frequency t + phase`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GaitSpec {
    /// A cosine gait's amplitude (absent for a Fourier series).
    pub amplitude: Option<f64>,
    /// A Fourier series' coefficients of `cos(k s)` and `sin(k s)`, harmonics 1..n.
    #[serde(default)]
    pub cos: Vec<f64>,
    #[serde(default)]
    pub sin: Vec<f64>,
    pub frequency: f64,
    #[serde(default)]
    pub phase: f64,
    /// The value the gait swings about (default 0).
    #[serde(default)]
    pub offset: f64,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum JointSpec {
    Prescribed {
        amplitude: f64,
        frequency: f64,
        #[serde(default)]
        phase: f64,
        /// The angle the gait swings about \[rad\] (default 0).
        #[serde(default)]
        offset: f64,
    },
    Spring {
        stiffness: f64,
        #[serde(default)]
        damping: f64,
        alpha0: f64,
        #[serde(default)]
        alphadot0: f64,
    },
    /// Mixed schools: the joint's acceleration is the school controller's input; it stays in
    /// `band` (on one side of 0) with `|alphadot| <= rate_max`.
    Actuated {
        alpha0: f64,
        #[serde(default)]
        alphadot0: f64,
        #[serde(deserialize_with = "validate::pair_required")]
        band: [f64; 2],
        rate_max: f64,
    },
}

/// One actuated coordinate of a `[[robots]]` entry (model-generic form of
/// `joint = { kind = "actuated" }`).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ActuatedSpec {
    #[serde(default)]
    pub initial: f64,
    #[serde(default)]
    pub rate: f64,
    #[serde(deserialize_with = "validate::pair_required")]
    pub band: [f64; 2],
    pub rate_max: f64,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    pub kind: String,
    #[serde(default = "default_law")]
    pub law: String,
    pub d1: f64,
    pub d2: f64,
    /// Regularization of `|c|^2` (heading controller; required there, unused by the school
    /// controller).
    pub epsilon: Option<f64>,
    pub target: TargetSpec,
    /// Heading errors are measured after this time \[s\].
    #[serde(default = "default_transient")]
    pub transient: f64,
    /// Task-priority law: design speed [m/s] (default 1.5, or the steady turn's speed under
    /// `start = "steady_turn"`), bound of |alpha_ref| \[rad\], joint-task gains.
    pub v_ref: Option<f64>,
    #[serde(default = "default_alpha_max")]
    pub alpha_max: f64,
    #[serde(default = "default_k_alpha")]
    pub k_alpha: f64,
    #[serde(default = "default_d_alpha")]
    pub d_alpha: f64,
    /// Task-priority law: a joint gait added to the reference [rad, rad/s].
    #[serde(default)]
    pub gait_amplitude: f64,
    #[serde(default = "default_gait_frequency")]
    pub gait_frequency: f64,
    /// Pursuit law: smallest joint angle \[rad\] (its sign picks the turning side) and the
    /// speed-task gain [1/s]; `v_ref`, `alpha_max`, `k_alpha`, `d_alpha` as above.
    /// Heading-by-speed law: the joint angle to hold \[rad\]; default the spring's `alpha0`.
    pub alpha_hold: Option<f64>,
    #[serde(default = "default_alpha_min")]
    pub alpha_min: f64,
    #[serde(default = "default_k_v")]
    pub k_v: f64,
    /// Pursuit law, rate and sinusoid targets: heading feedback [1/s] (the joint turns the
    /// robot at `thetadot_des + heading_gain (theta_des - theta)`).
    #[serde(default = "default_heading_gain")]
    pub heading_gain: f64,
    /// Regulation of the platform towards the workspace's centre (the lab origin) through the free direction of the
    /// command, `a_reg = -k (X - X0) - d V` [1/s^2, 1/s]; default 0.25 and 1.0 when the
    /// platform has limits, else off.
    pub platform_stiffness: Option<f64>,
    pub platform_damping: Option<f64>,
    /// A digital controller's period \[s\]: the command is computed every `period` seconds and
    /// held in between (zero-order hold). Default: none, the command follows the state.
    pub period: Option<f64>,
    /// School controller (`kind = "school"`): index of the passive robot it steers (default:
    /// the only robot with neither a prescribed nor an actuated joint).
    pub passive: Option<usize>,
    /// School controller: barrier gain `p` of the joint bands [1/s] and `k_r` of the rate
    /// bound [1/s] (see `control::school`).
    #[serde(default = "default_barrier")]
    pub barrier: f64,
    #[serde(default = "default_rate_gain")]
    pub rate_gain: f64,
    /// School controller: centring of each active joint in its band [1/s^2, 1/s].
    #[serde(default = "default_centre_stiffness")]
    pub centre_stiffness: f64,
    #[serde(default = "default_centre_damping")]
    pub centre_damping: f64,
    /// School controller: damping of the inner least squares.
    #[serde(default = "default_mu")]
    pub mu: f64,
    /// School controller: below this authority (rad/s^2 of heading per rad/s^2 of joint) the
    /// target is not reachable and the run stops with a report.
    #[serde(default = "default_authority_min")]
    pub authority_min: f64,
    /// School controller: the heading task saturated by the joint limits this long \[s\] on end
    /// means the target is not reachable; the run stops with a report.
    #[serde(default = "default_max_saturated")]
    pub max_saturated: f64,
    /// School controller: hold the passive joint at the task-priority law's `alpha_ref` as a
    /// second task (default false: the directions that leave the heading alone centre the
    /// active joints; with two active joints there is no room for both).
    #[serde(default)]
    pub hold_passive_joint: bool,
    /// School controller with `law = "lqr"`, or heading controller with a ramp target: points
    /// on the platform the (passive) robot's circle is steered through, in order \[m\] (see
    /// `control::school`), with the modulation gain [rad/s], its phase \[rad\] (default -pi/2 for
    /// the school's lqr loop, 0 for a heading law) and the distance that counts as reached \[m\].
    pub circle_waypoints: Option<Vec<[f64; 2]>>,
    #[serde(default = "default_circle_gain")]
    pub circle_gain: f64,
    pub circle_phase: Option<f64>,
    #[serde(default = "default_circle_tolerance")]
    pub circle_tolerance: f64,
    /// When the circle's steering starts \[s\] (it fades in over a turn from then; default: at
    /// once). A start from rest plans its spin-up without it.
    pub circle_start: Option<f64>,
    /// School controller, `law = "lqr"`: weight of the passive heading's error against the
    /// other reduced states (weight 1 each), and of the joint accelerations (see
    /// `control::lqr`).
    #[serde(default = "default_lqr_heading_weight")]
    pub lqr_heading_weight: f64,
    #[serde(default = "default_lqr_input_weight")]
    pub lqr_input_weight: f64,
    /// Where the run starts: `"steady_turn"` puts the robot and a driven platform on the
    /// steady turn that a ramp target's `rate` asks for, at the joint's `alpha0` (the forward
    /// speed and the platform's velocity follow, see `control::steady_turn`); with
    /// `kind = "school"` it puts every robot on its own circle at that rate and turns the two
    /// active robots so that the momenta cancel (`control::lqr::steady_school`); `"plan"`
    /// (driven platform with limits, `law = "drift_steering"`) starts from the scenario's
    /// state at rest and plans the spin-up and the platform's start (`control::plan`); default the
    /// scenario's own initial state.
    pub start: Option<String>,
    /// Drift-steering law (`control::Law::DriftSteering`): joint offset per guiding-centre
    /// velocity error [rad per m/s], weight of the guiding centre's position [1/s], bounds of
    /// the offset \[rad\] and the steering direction's phase \[rad\].
    #[serde(default = "default_drift_gain")]
    pub drift_gain: f64,
    #[serde(default = "default_drift_position_gain")]
    pub drift_position_gain: f64,
    #[serde(
        default = "default_drift_band",
        deserialize_with = "validate::pair_required"
    )]
    pub drift_band: [f64; 2],
    #[serde(default = "default_drift_phase")]
    pub drift_phase: f64,
    /// `start = "plan"`: length of the planned spin-up \[s\] and its interior knots.
    #[serde(default = "default_plan_window")]
    pub plan_window: f64,
    #[serde(default = "default_plan_knots")]
    pub plan_knots: usize,
}

fn default_drift_gain() -> f64 {
    0.1
}
fn default_drift_position_gain() -> f64 {
    0.1
}
fn default_drift_band() -> [f64; 2] {
    [-0.5, 0.2]
}
fn default_drift_phase() -> f64 {
    std::f64::consts::FRAC_PI_2
}
fn default_plan_window() -> f64 {
    crate::control::plan::PlanSpec::default().window
}
fn default_plan_knots() -> usize {
    crate::control::plan::PlanSpec::default().knots
}

fn default_lqr_heading_weight() -> f64 {
    100.0
}
fn default_lqr_input_weight() -> f64 {
    1.0
}
fn default_max_saturated() -> f64 {
    1.0
}

fn default_barrier() -> f64 {
    4.0
}
fn default_rate_gain() -> f64 {
    8.0
}
fn default_centre_stiffness() -> f64 {
    1.0
}
fn default_centre_damping() -> f64 {
    2.0
}
fn default_mu() -> f64 {
    1e-6
}
fn default_authority_min() -> f64 {
    1e-3
}

fn default_alpha_min() -> f64 {
    0.15
}
fn default_k_v() -> f64 {
    1.0
}
fn default_heading_gain() -> f64 {
    0.5
}

fn default_gait_frequency() -> f64 {
    1.0
}

fn default_law() -> String {
    "paper".into()
}
fn default_circle_gain() -> f64 {
    0.03
}

/// The school's lqr loop lags the modulation by about a quarter turn (measured); a heading
/// law tracks it with its derivatives fed forward, so it needs no phase.
fn default_circle_phase(school: bool) -> f64 {
    if school {
        -std::f64::consts::FRAC_PI_2
    } else {
        0.0
    }
}

fn default_circle_tolerance() -> f64 {
    0.1
}

fn default_transient() -> f64 {
    15.0
}
/// The design speed when `controller.v_ref` is not given [m/s].
const DEFAULT_V_REF: f64 = 1.5;
fn default_alpha_max() -> f64 {
    1.2
}
fn default_k_alpha() -> f64 {
    4.0
}
fn default_d_alpha() -> f64 {
    4.0
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum TargetSpec {
    Ramp {
        rate: f64,
        #[serde(default)]
        offset: f64,
        /// Time over which the rate rises from 0 \[s\] (0: at once).
        #[serde(default)]
        rise: f64,
    },
    Sinusoid {
        amplitude: f64,
        frequency: f64,
        #[serde(default)]
        offset: f64,
    },
    Waypoints {
        #[serde(deserialize_with = "validate::pairs")]
        points: Vec<[f64; 2]>,
        #[serde(default = "default_advance")]
        advance: String,
        #[serde(default = "default_tolerance")]
        tolerance: f64,
        #[serde(default = "default_radius")]
        radius: f64,
        #[serde(default)]
        undulation_amplitude: f64,
        #[serde(default = "default_undulation_frequency")]
        undulation_frequency: f64,
    },
}

fn default_advance() -> String {
    "heading".into()
}
fn default_tolerance() -> f64 {
    0.05
}
fn default_radius() -> f64 {
    1.0
}
fn default_undulation_frequency() -> f64 {
    1.0
}

/// Errors reading a scenario.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}:{line}:{column}: {message}")]
    Parse {
        path: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
    #[error("{path}:{line}:{column}: in `{key}`: {message}")]
    InvalidAt {
        path: String,
        line: usize,
        column: usize,
        key: String,
        message: String,
    },
}

/// A scenario turned into things that run.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Setup {
    pub system: System,
    pub controller: Option<Controller>,
    pub options: RunOptions,
    /// What the setup assumed (parameters left at their typical values); `summary.json`
    /// lists them under `notes`.
    pub notes: Vec<String>,
    /// Doubtful values that are legal (negative stiffness, ...); printed on stderr and listed
    /// under `warnings` in `summary.json`.
    pub warnings: Vec<String>,
    pub checks: ChecksSpec,
    /// `controller.start = "plan"` and the spin-up not planned yet: [`Scenario::plan_start`]
    /// (or [`Scenario::setup_planned`]) plans it. Setting up never simulates; planning does.
    pub needs_plan: bool,
}

/// Line and column of a byte offset.
fn line_col(src: &str, off: usize) -> (usize, usize) {
    let off = off.min(src.len());
    let before = &src[..off];
    (
        before.matches('\n').count() + 1,
        off - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1,
    )
}

impl Scenario {
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let p = path.display().to_string();
        let src = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: p.clone(),
            source,
        })?;
        Self::parse(&p, &src)
    }

    pub fn parse(path: &str, src: &str) -> Result<Scenario, ScenarioError> {
        let mut sc: Scenario = toml::from_str(src).map_err(|e| {
            let off = e.span().map(|s| s.start).unwrap_or(0).min(src.len());
            let before = &src[..off];
            let (line, column) = (
                before.matches('\n').count() + 1,
                off - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1,
            );
            let message = e.message().to_string();
            // name the key the error is in where the text shows it (`robots[0].position`)
            match validate::key_at(src, off) {
                Some(key) if e.span().is_some() => ScenarioError::InvalidAt {
                    path: path.to_string(),
                    line,
                    column,
                    key,
                    message,
                },
                _ => ScenarioError::Parse {
                    path: path.to_string(),
                    line,
                    column,
                    message,
                },
            }
        })?;
        sc.source = src.to_string();
        if let Ok(doc) = toml::from_str::<toml::Value>(src) {
            if let Some((key, v)) = validate::first_non_finite(&doc) {
                let (line, column) = validate::key_position(src, &key);
                return Err(ScenarioError::InvalidAt {
                    path: path.to_string(),
                    line,
                    column,
                    key,
                    message: format!("must be a finite number, got {v}"),
                });
            }
        }
        Ok(sc)
    }

    /// An error located at a span of this scenario's text.
    fn at(
        &self,
        path: &str,
        span: std::ops::Range<usize>,
        key: &str,
        message: String,
    ) -> ScenarioError {
        let (line, column) = line_col(&self.source, span.start);
        ScenarioError::InvalidAt {
            path: path.to_string(),
            line,
            column,
            key: key.to_string(),
            message,
        }
    }

    /// The `[[robots]]` entry `i` as a runtime robot.
    /// Robot `i`; each actuated coordinate's band goes to `bands` as `(robot, coordinate, band)`.
    fn robot(
        &self,
        path: &str,
        i: usize,
        notes: &mut Vec<String>,
        bands: &mut Vec<(usize, usize, JointBand)>,
    ) -> Result<Robot, ScenarioError> {
        let r = &self.robots[i];
        let bad = |m: String| ScenarioError::Invalid {
            path: path.to_string(),
            message: m,
        };
        let model = self.robot_model(path, i)?;
        let d = model.descriptor();
        let mut robot = Robot::new(model).map_err(|e| bad(format!("robots[{i}]: {e}")))?;
        let mut given: Vec<String> = Vec::new();
        let key = |k: &str| format!("robots[{i}].{k}");
        // the shorthand first; the model's own names override it
        shorthand::apply(r, &mut robot, &mut given)
            .map_err(|m| bad(format!("robots[{i}]: {m}")))?;
        robot
            .check_params()
            .map_err(|e| bad(format!("robots[{i}] (its shorthand): {e}")))?;
        self.robot_params(path, i, &mut robot, &mut given)?;
        self.robot_prescribed(path, i, &mut robot)?;
        if let Some(JointSpec::Actuated { band, rate_max, .. }) = &r.joint {
            let sh = d.shorthand.expect("the shorthand was applied");
            let joint = d.coordinates[sh.joint].name;
            let b = self.joint_band(path, &robot, &key("joint"), None, joint, *band, *rate_max)?;
            bands.push((i, b.0, b.1));
        }
        for (n, a) in &r.actuated {
            let k = key(&format!("actuated.{}", n.get_ref()));
            if !(a.initial.is_finite() && a.rate.is_finite()) {
                return Err(self.at(path, n.span(), &k, "initial and rate must be finite".into()));
            }
            robot
                .actuate(n.get_ref(), a.initial, a.rate)
                .map_err(|e| self.at(path, n.span(), &k, e.to_string()))?;
            let b = self.joint_band(
                path,
                &robot,
                &k,
                Some(n.span()),
                n.get_ref(),
                a.band,
                a.rate_max,
            )?;
            bands.push((i, b.0, b.1));
        }
        self.robot_initial(path, i, &mut robot)?;
        for p in d.params {
            if !given.iter().any(|g| g == p.name) {
                notes.push(format!(
                    "robots[{i}]: parameter `{}` ({}) not given; typical value {} used",
                    p.name, p.doc, p.typical
                ));
            }
        }
        Ok(robot)
    }

    /// Robot `i`'s model: its own `model`, else the scenario's, else [`DEFAULT_MODEL`].
    fn robot_model(
        &self,
        path: &str,
        i: usize,
    ) -> Result<&'static dyn crate::model::Model, ScenarioError> {
        let r = &self.robots[i];
        let bad = |m: String| ScenarioError::Invalid {
            path: path.to_string(),
            message: m,
        };
        let (mname, mspan) = match (&r.model, &self.model) {
            (Some(m), _) | (None, Some(m)) => (m.get_ref().clone(), Some(m.span())),
            (None, None) => match DEFAULT_MODEL {
                Some(m) => (m.to_string(), None),
                None => {
                    return Err(bad(
                        "no model: name one with `model = \"...\"` (no model file says `[runtime] scenario_default = true`)".into(),
                    ))
                }
            },
        };
        let model = crate::model::find(&mname).ok_or_else(|| {
            let have: Vec<&str> = crate::model::all()
                .iter()
                .map(|m| m.descriptor().name)
                .collect();
            let msg = format!(
                "unknown model `{mname}` (models with a [runtime] section: {})",
                have.join(", ")
            );
            match mspan {
                Some(sp) => self.at(path, sp, "model", msg),
                None => bad(msg),
            }
        })?;
        Ok(model)
    }

    /// `robots[i].params`: each finite and in its model's range.
    fn robot_params(
        &self,
        path: &str,
        i: usize,
        robot: &mut Robot,
        given: &mut Vec<String>,
    ) -> Result<(), ScenarioError> {
        let key = |k: &str| format!("robots[{i}].{k}");
        for (n, v) in &self.robots[i].params {
            let k = key(&format!("params.{}", n.get_ref()));
            if !v.is_finite() {
                return Err(self.at(
                    path,
                    n.span(),
                    &k,
                    format!("must be a finite number, got {v}"),
                ));
            }
            robot
                .set_param(n.get_ref(), *v)
                .map_err(|e| self.at(path, n.span(), &k, e.to_string()))?;
            given.push(n.get_ref().clone());
        }
        Ok(())
    }

    /// `robots[i].prescribed`: each gait finite, on a coordinate of the model.
    fn robot_prescribed(
        &self,
        path: &str,
        i: usize,
        robot: &mut Robot,
    ) -> Result<(), ScenarioError> {
        let key = |k: &str| format!("robots[{i}].{k}");
        for (n, g) in &self.robots[i].prescribed {
            let k = key(&format!("prescribed.{}", n.get_ref()));
            let gait = gait_of(g).map_err(|why| self.at(path, n.span(), &k, why))?;
            robot
                .prescribe(n.get_ref(), gait)
                .map_err(|e| self.at(path, n.span(), &k, e.to_string()))?;
        }
        Ok(())
    }

    /// `robots[i].initial`: each finite, and none on a prescribed coordinate or velocity.
    fn robot_initial(&self, path: &str, i: usize, robot: &mut Robot) -> Result<(), ScenarioError> {
        let d = robot.descriptor();
        let key = |k: &str| format!("robots[{i}].{k}");
        for (n, v) in &self.robots[i].initial {
            let k = key(&format!("initial.{}", n.get_ref()));
            if !v.is_finite() {
                return Err(self.at(
                    path,
                    n.span(),
                    &k,
                    format!("must be a finite number, got {v}"),
                ));
            }
            if robot.prescribed.iter().any(|p| {
                d.coordinates[p.coordinate].name == n.get_ref()
                    || p.velocity
                        .is_some_and(|k| d.velocities[k].name == n.get_ref())
            }) {
                return Err(self.at(
                    path,
                    n.span(),
                    &k,
                    format!(
                        "`{}` is prescribed; its initial value comes from the gait",
                        n.get_ref()
                    ),
                ));
            }
            robot
                .set_initial(n.get_ref(), *v)
                .map_err(|e| self.at(path, n.span(), &k, e.to_string()))?;
        }
        Ok(())
    }

    /// An actuated joint's limits (`band`, `rate_max`), checked against its start: the joint's
    /// coordinate index and band. Errors are located at `span` if the key has one, else named.
    #[allow(clippy::too_many_arguments)]
    fn joint_band(
        &self,
        path: &str,
        robot: &Robot,
        k: &str,
        span: Option<std::ops::Range<usize>>,
        name: &str,
        band: [f64; 2],
        rate_max: f64,
    ) -> Result<(usize, JointBand), ScenarioError> {
        let d = robot.descriptor();
        let bad = |m: String| ScenarioError::Invalid {
            path: path.to_string(),
            message: m,
        };
        let err = |m: String| match &span {
            Some(sp) => self.at(path, sp.clone(), k, m),
            None => bad(format!("{k}: {m}")),
        };
        let c = d.coordinate(name).expect("actuate checked the name");
        let (a0, v0) = (robot.initial[c], {
            let (_, kv) = *robot.actuated.iter().find(|a| a.0 == c).expect("actuated");
            robot.initial[d.coordinates.len() + kv]
        });
        let [lo, hi] = band;
        if !(lo.is_finite()
            && hi.is_finite()
            && lo < hi
            && lo.abs() < std::f64::consts::PI
            && hi.abs() < std::f64::consts::PI)
        {
            return Err(err(format!(
                "band must be [lo, hi] with lo < hi inside (-pi, pi) rad, got [{lo}, {hi}]"
            )));
        }
        if !(rate_max > 0.0 && rate_max.is_finite()) {
            return Err(err(format!(
                "rate_max must be a positive rate [rad/s], got {rate_max}"
            )));
        }
        if !(lo <= a0 && a0 <= hi && v0.abs() <= rate_max) {
            return Err(err(format!("the joint must start inside its limits: `{name}` = {a0} in [{lo}, {hi}] and |rate| = {} <= rate_max = {rate_max}", v0.abs())));
        }
        Ok((c, JointBand { band, rate_max }))
    }

    /// Validate and build the system, controller and run options.
    /// An error located at `key` of this scenario's file.
    fn invalid_at(&self, path: &str, key: &str, message: String) -> ScenarioError {
        let (line, column) = validate::key_position(&self.source, key);
        ScenarioError::InvalidAt {
            path: path.to_string(),
            line,
            column,
            key: key.to_string(),
            message,
        }
    }

    /// `controller.start = "steady_turn"`: put the steered robot and the driven platform on
    /// the steady turn of the ramp target's rate ([`crate::control::steady_turn`]). Returns
    /// the note that says what it set.
    /// `start = "steady_turn"` for a mixed school: every robot on its own circle at the ramp
    /// target's rate, the active robots turned so that the momenta cancel (`control::lqr`).
    fn steady_school_start(
        &self,
        path: &str,
        system: &mut System,
        sc: &SchoolController,
    ) -> Result<String, ScenarioError> {
        let at_key = |key: &str, message: String| self.invalid_at(path, key, message);
        let omega = match sc.outer.target {
            Target::Ramp {
                rate, rise: 0.0, ..
            } => rate,
            _ => {
                return Err(at_key(
                    "controller.start",
                    "\"steady_turn\" needs a ramp target without a rise (the turn's rate is the target's rate from t = 0)".into(),
                ))
            }
        };
        let turn = steady_school(system, sc.outer.robot, omega)
            .map_err(|e| at_key("controller.start", e.to_string()))?;
        for i in 0..system.robots.len() {
            let d = system.descriptor(i);
            let (c, h) = (
                d.control.expect("steady_school checked [runtime.control]"),
                d.heading.expect("steady_school checked the heading"),
            );
            let nq = d.coordinates.len();
            let r = &mut system.robots[i];
            if r.initial[nq + c.joint_velocity] != 0.0 || r.initial[nq + c.speed] != 0.0 {
                return Err(at_key(
                    "controller.start",
                    format!("\"steady_turn\" sets robot {i}'s joint rate to 0 and its forward speed; remove the initial values you gave them"),
                ));
            }
            r.initial[nq + c.speed] = turn.speed[i];
            r.initial[h] = turn.heading[i];
        }
        let fmt = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:.6}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        Ok(format!(
            "start = \"steady_turn\": every robot on its own circle at {omega} rad/s, the momenta cancelling (the platform stays at rest): forward speeds [{}] m/s, headings [{}] rad",
            fmt(&turn.speed),
            fmt(&turn.heading)
        ))
    }

    fn steady_start(
        &self,
        path: &str,
        start: &str,
        system: &mut System,
        controller: Option<&mut Controller>,
    ) -> Result<String, ScenarioError> {
        let at_key = |key: &str, message: String| self.invalid_at(path, key, message);
        if start != "steady_turn" {
            return Err(at_key(
                "controller.start",
                format!("`{start}` is unknown (use \"steady_turn\" or \"plan\", or leave it out to start from the scenario's state)"),
            ));
        }
        if let Some(Controller::School(sc)) = controller {
            return self.steady_school_start(path, system, sc);
        }
        let Some(Controller::Heading(hc)) = controller else {
            return Err(at_key(
                "controller.start",
                "\"steady_turn\" needs kind = \"heading\" on a driven platform, or kind = \"school\"".into(),
            ));
        };
        if system.platform != Platform::Driven {
            return Err(at_key(
                "controller.start",
                "\"steady_turn\" needs platform.kind = \"driven\"".into(),
            ));
        }
        if let PlatformSpec::Driven {
            velocity: Some(_), ..
        } = self.platform
        {
            return Err(at_key(
                "controller.start",
                "\"steady_turn\" sets the platform's velocity; remove platform.velocity".into(),
            ));
        }
        let v_ref_given = self.controller.as_ref().is_some_and(|c| c.v_ref.is_some());
        let omega = match hc.target {
            crate::control::Target::Ramp { rate, rise: 0.0, .. } => rate,
            _ => {
                return Err(at_key(
                    "controller.start",
                    "\"steady_turn\" needs a ramp target without a rise (the turn's rate is the target's rate from t = 0)".into(),
                ))
            }
        };
        let i = hc.robot;
        let y0 = system.initial_state();
        let s = system.robot_state(0.0, &y0, i);
        let turn = crate::control::steady_turn(system, i, &s, omega)
            .map_err(|e| at_key("controller.start", e.to_string()))?;
        let a = turn.accel[0].hypot(turn.accel[1]);
        self.check_turn_limits(path, &turn, omega)?;
        let c = system
            .descriptor(i)
            .control
            .expect("heading laws checked [runtime.control]");
        let nq = system.descriptor(i).coordinates.len();
        let r = &mut system.robots[i];
        if r.initial[nq + c.joint_velocity] != 0.0 || r.initial[nq + c.speed] != 0.0 {
            return Err(at_key(
                "controller.start",
                format!("\"steady_turn\" sets robot {i}'s joint rate to 0 and its forward speed; remove the initial values you gave them"),
            ));
        }
        r.initial[nq + c.speed] = turn.speed;
        system.set_platform_velocity(turn.platform_velocity);
        // the platform circles X + a / omega^2: start it where that centre is the workspace's
        let start = [
            -turn.accel[0] / (omega * omega),
            -turn.accel[1] / (omega * omega),
        ];
        system.set_platform_position(start);
        // the design speed is the turn's own, unless the scenario gives one
        let mut design = String::new();
        if !v_ref_given {
            if let crate::control::Law::TaskPriority { v_ref, .. }
            | crate::control::Law::Pursuit { v_ref, .. } = &mut hc.law
            {
                *v_ref = turn.speed;
                design = "; controller.v_ref defaults to that speed".to_string();
            }
        }
        Ok(format!(
            "controller.start = \"steady_turn\": robot {i} rolls at {:.6} m/s with its joint at its start; the platform starts at [{:.6}, {:.6}] m moving at [{:.6}, {:.6}] m/s, and circles the workspace's centre at radius {:.4} m, speed {:.4} m/s, acceleration {:.4} m/s^2{design}",
            turn.speed, start[0], start[1], turn.platform_velocity[0], turn.platform_velocity[1], turn.radius, a / omega.abs(), a
        ))
    }

    /// The steady turn must lie within the driven platform's limits it starts in: its speed,
    /// acceleration and radius.
    fn check_turn_limits(
        &self,
        path: &str,
        turn: &crate::control::SteadyTurn,
        omega: f64,
    ) -> Result<(), ScenarioError> {
        let at_key = |key: &str, message: String| self.invalid_at(path, key, message);
        let a = turn.accel[0].hypot(turn.accel[1]);
        if let PlatformSpec::Driven {
            max_speed,
            max_acceleration,
            workspace,
            ..
        } = self.platform
        {
            // the steady turn must lie within the limits it starts in
            let speed = a / omega.abs();
            let over = [
                ("platform.max_speed", max_speed, speed, "speed", "m/s"),
                (
                    "platform.max_acceleration",
                    max_acceleration,
                    a,
                    "acceleration",
                    "m/s^2",
                ),
                (
                    "platform.workspace",
                    workspace.map(|[w, h]| 0.5 * w.min(h)),
                    turn.radius,
                    "radius",
                    "m (half the workspace's smaller side)",
                ),
            ];
            for (key, limit, need, what, unit) in over {
                if let Some(l) = limit.filter(|l| need > *l) {
                    return Err(at_key(
                        "controller.start",
                        format!("the steady turn at alpha0 needs a platform {what} of {need:.4}, above {key} = {l} {unit}: bend the joint more (alpha0) or turn faster"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The driven platform's limits from `[platform]`, checked.
    fn platform_limits(&self, path: &str) -> Result<crate::control::Limits, ScenarioError> {
        let at_key = |key: &str, message: String| self.invalid_at(path, key, message);
        let PlatformSpec::Driven {
            max_acceleration,
            max_speed,
            workspace,
            size,
            velocity,
        } = self.platform
        else {
            return Ok(crate::control::Limits::default());
        };
        if let Some([vx, vy]) = velocity {
            if !(vx.is_finite() && vy.is_finite()) {
                return Err(at_key(
                    "platform.velocity",
                    format!("must be finite [m/s], got [{vx}, {vy}]"),
                ));
            }
            if let Some(vmax) = max_speed {
                if vx.hypot(vy) > vmax {
                    return Err(at_key(
                        "platform.velocity",
                        format!(
                            "[{vx}, {vy}] has speed {} m/s, above platform.max_speed = {vmax}",
                            vx.hypot(vy)
                        ),
                    ));
                }
            }
        }
        for (key, v) in [
            ("platform.max_acceleration", max_acceleration),
            ("platform.max_speed", max_speed),
        ] {
            if let Some(v) = v {
                if v.is_nan() || v <= 0.0 {
                    return Err(at_key(key, format!("must be positive, got {v}")));
                }
            }
        }
        for (key, v) in [("platform.workspace", workspace), ("platform.size", size)] {
            if let Some([w, h]) = v {
                if !(w > 0.0 && h > 0.0) {
                    return Err(at_key(
                        key,
                        format!("must be [width, depth], both positive [m], got [{w}, {h}]"),
                    ));
                }
            }
        }
        if workspace.is_some() && max_acceleration.is_none() {
            return Err(at_key(
                "platform.workspace",
                "needs platform.max_acceleration: the platform keeps to its workspace by braking before the edge".into(),
            ));
        }
        Ok(crate::control::Limits {
            max_acceleration,
            max_speed,
            half_workspace: workspace.map(|[w, h]| [0.5 * w, 0.5 * h]),
            centre: [0.0, 0.0],
            size,
            period: None,
        })
    }

    /// Bind the scenario to its models: the system, the controller and the run's options,
    /// each value validated (every error names the file, the key and its line). Setting up
    /// simulates nothing; a planned start (`controller.start = "plan"`) is left pending
    /// ([`Setup::needs_plan`]) for [`Scenario::plan_start`].
    pub fn setup(&self, path: &str) -> Result<Setup, ScenarioError> {
        let bad = |m: String| ScenarioError::Invalid {
            path: path.to_string(),
            message: m,
        };
        self.check_run(path)?;
        let platform = self.platform(path)?;
        let limits = self.platform_limits(path)?;
        let mut robots = Vec::new();
        let mut notes = Vec::new();
        let mut bands = Vec::new();
        for i in 0..self.robots.len() {
            robots.push(self.robot(path, i, &mut notes, &mut bands)?);
        }
        let mut transient = 0.0;
        let mut control_period = None;
        let mut controller = match &self.controller {
            None => None,
            Some(c) => {
                let (built, period) =
                    self.controller(path, c, platform, &robots, &bands, limits)?;
                transient = c.transient;
                control_period = period;
                Some(built)
            }
        };
        if !bands.is_empty() && !matches!(controller, Some(Controller::School(_))) {
            return Err(bad("actuated joints need a [controller] with kind = \"school\" to set their accelerations".into()));
        }
        if platform == Platform::Driven && controller.is_none() {
            return Err(bad("platform.kind = \"driven\" needs a [controller]".into()));
        }
        let mut system = System::try_new(platform, robots).map_err(|e| bad(e.to_string()))?;
        if let PlatformSpec::Driven {
            velocity: Some(v), ..
        }
        | PlatformSpec::Free {
            velocity: Some(v), ..
        } = self.platform
        {
            system = system.with_platform_velocity(v);
        }
        if let Some(Controller::Heading(hc)) = controller.as_mut() {
            self.drift_model(path, &system, hc)?;
        }
        let start = self.controller.as_ref().and_then(|c| c.start.as_deref());
        if let Some(start) = start.filter(|s| *s != "plan") {
            let note = self.steady_start(path, start, &mut system, controller.as_mut())?;
            notes.push(note);
        }
        self.school_and_circles(path, &system, &mut controller, &mut notes)?;
        if let Some(Controller::School(sc)) = controller.as_mut() {
            for (j, &(ri, _)) in system.inputs().iter().enumerate() {
                let coord = system.input_coordinate(j);
                let band = bands
                    .iter()
                    .rev()
                    .find(|b| b.0 == ri && b.1 == coord)
                    .map(|b| b.2)
                    .expect("every actuated coordinate was given a band");
                sc.bands.push(band);
            }
        }
        let options = self.run_options(transient, control_period);
        let needs_plan = start == Some("plan");
        if needs_plan {
            self.check_plan(path, controller.as_ref())?;
        }
        let warnings = self.warnings(&system);
        Ok(Setup {
            notes,
            warnings,
            checks: self.checks,
            system,
            controller,
            options,
            needs_plan,
        })
    }

    /// The run's own keys: the name, the times, the tolerances, the budgets and the checks.
    fn check_run(&self, path: &str) -> Result<(), ScenarioError> {
        let bad = |m: String| ScenarioError::Invalid {
            path: path.to_string(),
            message: m,
        };
        let at_key = |key: &str, message: String| self.invalid_at(path, key, message);
        if let Some(why) = crate::fs::unsafe_name_reason(&self.name) {
            return Err(at_key(
                "name",
                format!(
                    "{:?} cannot name an output folder: {why} (use letters, digits, `-` and `_`)",
                    self.name
                ),
            ));
        }
        if !(self.duration > 0.0 && self.duration.is_finite()) {
            return Err(at_key(
                "duration",
                format!(
                    "must be a positive number of seconds, got {}",
                    self.duration
                ),
            ));
        }
        if !(self.output_interval > 0.0 && self.output_interval.is_finite()) {
            return Err(at_key(
                "output_interval",
                format!(
                    "must be a positive number of seconds, got {}",
                    self.output_interval
                ),
            ));
        }
        let rows = self.duration / self.output_interval;
        if rows.is_nan() || rows > crate::dynamics::driver::MAX_ROWS as f64 {
            return Err(at_key(
                "output_interval",
                format!(
                    "{} gives {rows:.3e} rows over duration = {}; at most {} rows are written (raise output_interval)",
                    self.output_interval,
                    self.duration,
                    crate::dynamics::driver::MAX_ROWS
                ),
            ));
        }
        if !(self.rtol > 0.0 && self.rtol < validate::MAX_RTOL) {
            return Err(at_key(
                "rtol",
                format!(
                    "must lie in (0, {}), got {} (above that the error control controls nothing)",
                    validate::MAX_RTOL,
                    self.rtol
                ),
            ));
        }
        if !(self.atol > 0.0 && self.atol <= 1.0) {
            return Err(at_key(
                "atol",
                format!("must lie in (0, 1], got {}", self.atol),
            ));
        }
        if self.max_steps == Some(0) {
            return Err(at_key("max_steps", "must be at least 1, got 0".into()));
        }
        if let Some(o) = &self.overlay {
            let f = o.file.get_ref();
            let why = crate::fs::unsafe_name_reason(f)
                .or((!f.ends_with(".svg")).then_some("it does not end in .svg"));
            if let Some(why) = why {
                return Err(at_key(
                    "overlay.file",
                    format!("{f:?} cannot name the overlay's figure: {why}"),
                ));
            }
        }
        if let Some(w) = self.wall_limit {
            if w.is_nan() || w <= 0.0 {
                return Err(at_key(
                    "wall_limit",
                    format!("must be a positive number of seconds, got {w}"),
                ));
            }
        }
        for (key, v) in [
            ("checks.max_momentum_error", self.checks.max_momentum_error),
            ("checks.max_energy_drift", self.checks.max_energy_drift),
            (
                "checks.max_constraint_residual",
                self.checks.max_constraint_residual,
            ),
        ] {
            if v.is_nan() || v <= 0.0 {
                return Err(at_key(key, format!("must be positive, got {v}")));
            }
        }
        if self.robots.is_empty() {
            return Err(bad("at least one [[robots]] entry is needed".into()));
        }
        Ok(())
    }

    /// `[platform]` as the system's platform.
    fn platform(&self, path: &str) -> Result<Platform, ScenarioError> {
        let at_key = |key: &str, message: String| self.invalid_at(path, key, message);
        Ok(match self.platform {
            PlatformSpec::Fixed {} => Platform::Fixed,
            PlatformSpec::Free { mass, .. } if mass > 0.0 => Platform::Free { mass },
            PlatformSpec::Free { mass, .. } => {
                return Err(at_key(
                    "platform.mass",
                    format!("must be a positive mass [kg], got {mass}"),
                ))
            }
            PlatformSpec::Driven { .. } => Platform::Driven,
        })
    }

    /// Which robot the controller steers, and whether it is a school controller (a free
    /// platform whose active robots' joints steer a passive one) or a heading controller.
    fn steered_robot(
        &self,
        path: &str,
        c: &ControllerSpec,
        platform: Platform,
        robots: &[Robot],
        bands: &[(usize, usize, JointBand)],
    ) -> Result<(bool, usize), ScenarioError> {
        let bad = |m: String| ScenarioError::Invalid {
            path: path.to_string(),
            message: m,
        };
        let at_key = |key: &str, message: String| self.invalid_at(path, key, message);
        let school = match c.kind.as_str() {
            "heading" => false,
            "school" => true,
            other => {
                return Err(at_key(
                    "controller.kind",
                    format!("`{other}` is unknown (use \"heading\" for a driven platform, \"school\" for a mixed school on a free platform)"),
                ))
            }
        };
        let steered = if school {
            if !matches!(platform, Platform::Free { .. }) {
                return Err(bad("controller.kind = \"school\" needs platform.kind = \"free\" (the active robots' joints move the platform)".into()));
            }
            let free: Vec<usize> = (0..robots.len())
                .filter(|&i| robots[i].prescribed.is_empty() && robots[i].actuated.is_empty())
                .collect();
            let p = match c.passive {
                Some(p) if p < robots.len() => p,
                Some(p) => {
                    return Err(at_key(
                        "controller.passive",
                        format!("robot {p} does not exist ({} robots)", robots.len()),
                    ))
                }
                None if free.len() == 1 => free[0],
                None => {
                    return Err(bad(format!(
                        "controller.passive is needed: {} robots have no prescribed or actuated joint (give the index of the one to steer)",
                        free.len()
                    )))
                }
            };
            if !free.contains(&p) {
                return Err(at_key(
                    "controller.passive",
                    format!("robot {p} has a prescribed or actuated joint; the steered robot must be passive"),
                ));
            }
            if bands.is_empty() {
                return Err(bad("controller.kind = \"school\" needs at least one active robot (joint = { kind = \"actuated\", ... } or an `actuated` table)".into()));
            }
            p
        } else {
            if platform != Platform::Driven {
                return Err(bad(
                    "a heading [controller] needs platform.kind = \"driven\"".into(),
                ));
            }
            if robots.len() != 1
                || !robots[0].prescribed.is_empty()
                || !robots[0].actuated.is_empty()
            {
                return Err(bad(
                    "the heading controller drives exactly one robot whose joints are all free (a spring joint, nothing prescribed)"
                        .into(),
                ));
            }
            0
        };
        Ok((school, steered))
    }

    /// The heading law `controller.law` names, with its gains, validated.
    fn law(
        &self,
        path: &str,
        c: &ControllerSpec,
        school: bool,
        steered: &Robot,
    ) -> Result<Law, ScenarioError> {
        let bad = |m: String| ScenarioError::Invalid {
            path: path.to_string(),
            message: m,
        };
        let at_key = |key: &str, message: String| self.invalid_at(path, key, message);
        let d = steered.descriptor();
        let Some(ci) = d.control else {
            return Err(bad(format!(
                "model `{}` has no [runtime.control] section (heading, turn, joint and speed): it cannot be steered by the heading controller",
                d.name
            )));
        };
        if !(c.alpha_max > 0.0 && c.alpha_max < std::f64::consts::PI) {
            return Err(at_key(
                "controller.alpha_max",
                format!("must lie in (0, pi) rad, got {}", c.alpha_max),
            ));
        }
        if c.alpha_min.is_nan() || c.alpha_min.abs() >= std::f64::consts::PI {
            return Err(at_key(
                "controller.alpha_min",
                format!("must lie in (-pi, pi) rad, got {}", c.alpha_min),
            ));
        }
        // "lqr" is the school controller's own law (its outer heading law is not used)
        Ok(match c.law.as_str() {
            "paper" => Law::Paper,
            "lqr" if school => Law::Paper,
            "task_priority" => Law::TaskPriority {
                v_ref: c.v_ref.unwrap_or(DEFAULT_V_REF),
                alpha_max: c.alpha_max,
                k_alpha: c.k_alpha,
                d_alpha: c.d_alpha,
                gait_amplitude: c.gait_amplitude,
                gait_frequency: c.gait_frequency,
            },
            "pursuit" => Law::Pursuit {
                v_ref: c.v_ref.unwrap_or(DEFAULT_V_REF),
                alpha_min: c.alpha_min,
                alpha_max: c.alpha_max,
                k_alpha: c.k_alpha,
                d_alpha: c.d_alpha,
                k_v: c.k_v,
                heading_gain: c.heading_gain,
            },
            "heading_by_speed" => {
                let a0 = steered.initial[ci.joint];
                let hold = c.alpha_hold.unwrap_or(a0);
                if !(hold.abs() >= 1e-2 && hold.abs() < 3.0) {
                    return Err(bad(format!(
                        "controller.alpha_hold = {hold}: the heading-by-speed law holds the joint away from 0 (|alpha_hold| between 0.01 and 3 rad); set alpha_hold or start the joint bent"
                    )));
                }
                Law::HeadingBySpeed {
                    alpha_hold: hold,
                    k_alpha: c.k_alpha,
                    d_alpha: c.d_alpha,
                }
            }
            "drift_steering" => {
                let hold = c
                    .alpha_hold
                    .unwrap_or(steered.initial[ci.joint]);
                if !(hold.abs() >= 1e-2 && hold.abs() < 3.0) {
                    return Err(at_key(
                        "controller.alpha_hold",
                        format!("= {hold}: the drift-steering law holds the joint away from 0 (|alpha_hold| between 0.01 and 3 rad); set alpha_hold or start the joint bent"),
                    ));
                }
                for (key, v) in [
                    ("controller.drift_gain", c.drift_gain),
                    ("controller.drift_position_gain", c.drift_position_gain),
                ] {
                    if !(v >= 0.0 && v.is_finite()) {
                        return Err(at_key(key, format!("must be >= 0, got {v}")));
                    }
                }
                let [lo, hi] = c.drift_band;
                if !(lo <= 0.0 && hi >= 0.0 && (hold + lo) * (hold + hi) > 0.0) {
                    return Err(at_key(
                        "controller.drift_band",
                        format!("= [{lo}, {hi}]: it must contain 0 and keep alpha_hold + offset on the side of 0 of alpha_hold = {hold}"),
                    ));
                }
                if !c.drift_phase.is_finite() {
                    return Err(at_key(
                        "controller.drift_phase",
                        format!("must be finite, got {}", c.drift_phase),
                    ));
                }
                Law::DriftSteering {
                    alpha_hold: hold,
                    k_alpha: c.k_alpha,
                    d_alpha: c.d_alpha,
                    drift_gain: c.drift_gain,
                    drift_position_gain: c.drift_position_gain,
                    drift_band: c.drift_band,
                    drift_phase: c.drift_phase,
                    // from the generated kernels once the system is built, below
                    turn_accel: [0.0; 2],
                    turn_slope: [0.0; 2],
                }
            }
            other => {
                return Err(bad(format!(
                "controller.law `{other}` is unknown (use \"paper\", \"task_priority\", \"heading_by_speed\", \"pursuit\" or \"drift_steering\")"
            )))
            }
        })
    }

    /// The heading target, `controller.target`.
    fn target(&self, path: &str, c: &ControllerSpec) -> Result<Target, ScenarioError> {
        let bad = |m: String| ScenarioError::Invalid {
            path: path.to_string(),
            message: m,
        };
        let at_key = |key: &str, message: String| self.invalid_at(path, key, message);
        Ok(match &c.target {
            TargetSpec::Ramp { rate, offset, rise } => {
                if rise.is_nan() || *rise < 0.0 {
                    return Err(at_key(
                        "controller.target.rise",
                        format!("must be >= 0 s, got {rise}"),
                    ));
                }
                Target::Ramp {
                    rate: *rate,
                    offset: *offset,
                    rise: *rise,
                }
            }
            TargetSpec::Sinusoid {
                amplitude,
                frequency,
                offset,
            } => Target::Sinusoid {
                amplitude: *amplitude,
                frequency: *frequency,
                offset: *offset,
            },
            TargetSpec::Waypoints {
                points,
                advance,
                tolerance,
                radius,
                undulation_amplitude,
                undulation_frequency,
            } => {
                if points.is_empty() {
                    return Err(bad("waypoints target needs at least one point".into()));
                }
                let advance = match advance.as_str() {
                    "heading" => Advance::Heading,
                    "reach" => Advance::Reach,
                    other => {
                        return Err(bad(format!(
                            "target.advance `{other}` is unknown (use \"heading\" or \"reach\")"
                        )))
                    }
                };
                Target::Waypoints {
                    points: points.clone(),
                    advance,
                    tolerance: *tolerance,
                    radius: *radius,
                    undulation_amplitude: *undulation_amplitude,
                    undulation_frequency: *undulation_frequency,
                }
            }
        })
    }

    /// `controller.period`: a digital controller's period, validated.
    fn control_period(&self, path: &str, c: &ControllerSpec) -> Result<Option<f64>, ScenarioError> {
        let at_key = |key: &str, message: String| self.invalid_at(path, key, message);
        if let Some(p) = c.period {
            if !(p > 0.0 && p.is_finite()) {
                return Err(at_key(
                    "controller.period",
                    format!("must be a positive number of seconds, got {p}"),
                ));
            }
            if self.duration / p > crate::dynamics::driver::MAX_ROWS as f64 {
                return Err(at_key(
                    "controller.period",
                    format!(
                        "{p} s gives {:.3e} control periods over duration = {} s; at most {} (raise period)",
                        self.duration / p,
                        self.duration,
                        crate::dynamics::driver::MAX_ROWS
                    ),
                ));
            }
            return Ok(Some(p));
        }
        Ok(None)
    }

    /// The controller of `[controller]`: the steered robot, its law and target, the platform's
    /// regulation and limits, and for a school the joints' barriers.
    #[allow(clippy::too_many_arguments)]
    fn controller(
        &self,
        path: &str,
        c: &ControllerSpec,
        platform: Platform,
        robots: &[Robot],
        bands: &[(usize, usize, JointBand)],
        limits: crate::control::Limits,
    ) -> Result<(Controller, Option<f64>), ScenarioError> {
        let bad = |m: String| ScenarioError::Invalid {
            path: path.to_string(),
            message: m,
        };
        let at_key = |key: &str, message: String| self.invalid_at(path, key, message);
        let (school, steered) = self.steered_robot(path, c, platform, robots, bands)?;
        let law = self.law(path, c, school, &robots[steered])?;
        let target = self.target(path, c)?;
        let control_period = self.control_period(path, c)?;
        // with limits, the platform is regulated unless the file says otherwise (the
        // drift-steering law regulates the platform through the joint instead)
        let default_reg = if limits.any() && c.law != "drift_steering" {
            [0.25, 1.0]
        } else {
            [0.0, 0.0]
        };
        let k = c.platform_stiffness.unwrap_or(default_reg[0]);
        let d = c.platform_damping.unwrap_or(default_reg[1]);
        for (key, v) in [
            ("controller.platform_stiffness", k),
            ("controller.platform_damping", d),
        ] {
            if v.is_nan() || v < 0.0 {
                return Err(at_key(key, format!("must be >= 0, got {v}")));
            }
        }
        let regulation = (k > 0.0 || d > 0.0).then_some([k, d]);
        let epsilon = match (c.epsilon, school) {
            (Some(e), _) => e,
            (None, true) => 0.0,
            (None, false) => {
                return Err(bad(
                    "controller.epsilon is required for kind = \"heading\" (the regularization of |c|^2, e.g. 1e-3)"
                        .into(),
                ))
            }
        };
        let mut outer = HeadingController::new(law, c.d1, c.d2, epsilon, target);
        outer.robot = steered;
        let built = if school {
            for (key, v) in [
                ("controller.barrier", c.barrier),
                ("controller.rate_gain", c.rate_gain),
                ("controller.mu", c.mu),
                ("controller.authority_min", c.authority_min),
                ("controller.max_saturated", c.max_saturated),
            ] {
                if !(v > 0.0 && v.is_finite()) {
                    return Err(at_key(key, format!("must be positive, got {v}")));
                }
            }
            if c.rate_gain < 0.5 * c.barrier {
                return Err(at_key(
                    "controller.rate_gain",
                    format!(
                        "must be at least controller.barrier / 2 = {} (so that the joints' box is never empty inside its safe set), got {}",
                        0.5 * c.barrier,
                        c.rate_gain
                    ),
                ));
            }
            for (key, v) in [
                ("controller.centre_stiffness", c.centre_stiffness),
                ("controller.centre_damping", c.centre_damping),
            ] {
                if !(v >= 0.0 && v.is_finite()) {
                    return Err(at_key(key, format!("must be >= 0, got {v}")));
                }
            }
            Controller::School(SchoolController {
                outer,
                bands: Vec::new(), // in the system's input order, below
                barrier: c.barrier,
                rate_gain: c.rate_gain,
                period: control_period,
                centre_stiffness: c.centre_stiffness,
                centre_damping: c.centre_damping,
                mu: c.mu,
                v_ref: c.v_ref.unwrap_or(DEFAULT_V_REF),
                alpha_max: c.alpha_max,
                k_alpha: c.k_alpha,
                d_alpha: c.d_alpha,
                authority_min: c.authority_min,
                max_saturated: c.max_saturated,
                hold_passive_joint: c.hold_passive_joint,
                lqr: None,    // designed around the initial state, below
                circle: None, // with the lqr law, below
            })
        } else {
            let limits = crate::control::Limits {
                period: control_period,
                ..limits
            };
            Controller::Heading(outer.with_limits(limits, regulation))
        };
        Ok((built, control_period))
    }

    /// What a controller needs once the system is built: a school's LQR about its steady
    /// turn, and the circle waypoints of either kind.
    fn school_and_circles(
        &self,
        path: &str,
        system: &System,
        controller: &mut Option<Controller>,
        notes: &mut Vec<String>,
    ) -> Result<(), ScenarioError> {
        let bad = |m: String| ScenarioError::Invalid {
            path: path.to_string(),
            message: m,
        };
        let at_key = |key: &str, message: String| self.invalid_at(path, key, message);
        if let (Some(Controller::School(sc)), Some(c)) = (controller.as_mut(), &self.controller) {
            if c.law == "lqr" {
                for (key, v) in [
                    ("controller.lqr_heading_weight", c.lqr_heading_weight),
                    ("controller.lqr_input_weight", c.lqr_input_weight),
                ] {
                    if !(v > 0.0 && v.is_finite()) {
                        return Err(at_key(key, format!("must be positive, got {v}")));
                    }
                }
                let (omega, offset) = match sc.outer.target {
                    Target::Ramp {
                        rate,
                        offset,
                        rise: 0.0,
                    } => (rate, offset),
                    _ => return Err(at_key("controller.target", LqrError::Target.to_string())),
                };
                let lqr = TurnLqr::design(
                    system,
                    &system.initial_state(),
                    sc.outer.robot,
                    omega,
                    offset,
                    c.lqr_heading_weight,
                    c.lqr_input_weight,
                )
                .map_err(|e| bad(format!("controller.law = \"lqr\": {e}")))?;
                notes.push(format!(
                    "lqr: steady turn at {omega} rad/s held by state feedback ({} reduced states, {} of them out of the joints' reach to first order); the designed loop's slowest mode decays at {:.3e} 1/s",
                    lqr.reduced_states(),
                    lqr.uncontrollable,
                    -lqr.slowest
                ));
                sc.lqr = Some(Box::new(lqr));
                if c.circle_waypoints.is_some() {
                    let cw = self.circle_waypoints(path, c)?;
                    sc.outer.waypoint = 0;
                    sc.outer.reached = vec![None; cw.points.len()];
                    sc.circle = Some(Box::new(cw));
                }
            } else if c.circle_waypoints.is_some() {
                return Err(at_key(
                    "controller.circle_waypoints",
                    "steers the circle of a steady turn: it needs law = \"lqr\"".into(),
                ));
            }
        } else if let (Some(Controller::Heading(hc)), Some(c)) = (
            controller.as_mut(),
            self.controller
                .as_ref()
                .filter(|c| c.circle_waypoints.is_some()),
        ) {
            // a driven platform: the ramp target is modulated to steer the robot's circle
            match hc.target {
                Target::Ramp { rate, .. } if rate != 0.0 && rate.is_finite() => {}
                _ => {
                    return Err(at_key(
                        "controller.circle_waypoints",
                        "steers the circle of a steady turn: it needs target = { kind = \"ramp\", rate = ... } with a non-zero rate".into(),
                    ))
                }
            }
            let cw = self.circle_waypoints(path, c)?;
            hc.waypoint = 0;
            hc.reached = vec![None; cw.points.len()];
            hc.circle = Some(cw);
        } else if let Some(c) = self
            .controller
            .as_ref()
            .filter(|c| c.circle_waypoints.is_some())
        {
            return Err(at_key(
                "controller.circle_waypoints",
                format!("steers the circle of a steady turn: it needs kind = \"school\" with law = \"lqr\", or kind = \"heading\" with a ramp target (kind = {:?})", c.kind),
            ));
        }
        Ok(())
    }

    /// The run's options: times, tolerances, method, budget and the controller's period.
    fn run_options(&self, transient: f64, control_period: Option<f64>) -> RunOptions {
        RunOptions {
            duration: self.duration,
            output_interval: self.output_interval,
            tol: Tolerances {
                rtol: self.rtol,
                atol: self.atol,
                ..Tolerances::default()
            },
            method: self
                .method
                .unwrap_or_else(|| crate::dynamics::integrator::Method::default_for(self.rtol)),
            transient,
            budget: crate::dynamics::driver::Budget {
                max_steps: self
                    .max_steps
                    .map(|m| usize::try_from(m).unwrap_or(usize::MAX))
                    .unwrap_or(crate::dynamics::driver::DEFAULT_MAX_STEPS),
                wall_limit: self.wall_limit,
            },
            control_period,
        }
    }

    /// `controller.circle_waypoints` with `circle_gain`, `circle_phase`, `circle_tolerance`,
    /// validated.
    fn circle_waypoints(
        &self,
        path: &str,
        c: &ControllerSpec,
    ) -> Result<crate::control::CircleWaypoints, ScenarioError> {
        let at_key = |key: &str, message: String| self.invalid_at(path, key, message);
        let points = c.circle_waypoints.clone().unwrap_or_default();
        if points.is_empty() || points.iter().flatten().any(|v| !v.is_finite()) {
            return Err(at_key(
                "controller.circle_waypoints",
                format!("must be a non-empty list of finite [x, y] points [m], got {points:?}"),
            ));
        }
        for (key, v) in [
            ("controller.circle_gain", c.circle_gain),
            ("controller.circle_tolerance", c.circle_tolerance),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(at_key(key, format!("must be positive, got {v}")));
            }
        }
        let phase = c
            .circle_phase
            .unwrap_or_else(|| default_circle_phase(c.kind == "school"));
        if !phase.is_finite() {
            return Err(at_key(
                "controller.circle_phase",
                format!("must be finite, got {phase}"),
            ));
        }
        if let Some(t0) = c.circle_start {
            if !(t0 >= 0.0 && t0 < self.duration) {
                return Err(at_key(
                    "controller.circle_start",
                    format!(
                        "must be a time in [0, duration = {}) [s], got {t0}",
                        self.duration
                    ),
                ));
            }
        }
        Ok(crate::control::CircleWaypoints {
            points,
            gain: c.circle_gain,
            phase,
            tolerance: c.circle_tolerance,
            start: c.circle_start,
        })
    }

    /// `law = "drift_steering"`: the steady turn's body-frame acceleration at `alpha_hold` and
    /// its slope, from the generated kernels.
    fn drift_model(
        &self,
        path: &str,
        system: &System,
        hc: &mut HeadingController,
    ) -> Result<(), ScenarioError> {
        let at_key = |key: &str, message: String| self.invalid_at(path, key, message);
        let Law::DriftSteering {
            alpha_hold,
            turn_accel,
            turn_slope,
            ..
        } = &mut hc.law
        else {
            return Ok(());
        };
        let omega = match hc.target {
            Target::Ramp { rate, .. } if rate != 0.0 => rate,
            _ => return Err(at_key(
                "controller.target",
                "law = \"drift_steering\" steers a steady turn: it needs a ramp target with a rate"
                    .into(),
            )),
        };
        let s = system.robot_state(0.0, &system.initial_state(), hc.robot);
        let (a, m) =
            crate::control::turn_acceleration_slope(system, hc.robot, &s, *alpha_hold, omega)
                .map_err(|e| {
                    at_key(
                        "controller.alpha_hold",
                        format!("no steady turn to steer at alpha_hold = {alpha_hold}: {e}"),
                    )
                })?;
        *turn_accel = a;
        *turn_slope = m;
        Ok(())
    }

    /// As [`Scenario::setup`], then [`Scenario::plan_start`] where the scenario asks for a
    /// planned start: the setup that runs as the file means. `progress` is called once per
    /// iteration of the planner, with the squared excess over its margins.
    pub fn setup_planned(
        &self,
        path: &str,
        progress: impl FnMut(usize, f64),
    ) -> Result<Setup, ScenarioError> {
        let mut setup = self.setup(path)?;
        self.plan_start(path, &mut setup, progress)?;
        Ok(setup)
    }

    /// What `start = "plan"` needs, checked at setup (before anything is simulated).
    fn check_plan(&self, path: &str, controller: Option<&Controller>) -> Result<(), ScenarioError> {
        let at_key = |key: &str, message: String| self.invalid_at(path, key, message);
        let Some(Controller::Heading(_)) = controller else {
            return Err(at_key(
                "controller.start",
                "\"plan\" needs kind = \"heading\" on a driven platform with law = \"drift_steering\"".into(),
            ));
        };
        // the plan starts from rest: a given platform velocity would be planned around silently
        if let PlatformSpec::Driven {
            velocity: Some(v), ..
        } = self.platform
        {
            return Err(at_key(
                "platform.velocity",
                format!(
                    "controller.start = \"plan\" plans a start from rest; remove platform.velocity (given [{}, {}])",
                    v[0], v[1]
                ),
            ));
        }
        let c = self
            .controller
            .as_ref()
            .expect("a start needs a controller");
        if c.plan_knots == 0 || c.plan_knots > 64 {
            return Err(at_key(
                "controller.plan_knots",
                format!("must be between 1 and 64, got {}", c.plan_knots),
            ));
        }
        Ok(())
    }

    /// `start = "plan"`: plan the spin-up from rest and the platform's start
    /// (`crate::control::plan`), which simulates candidate runs; a setup without a pending
    /// plan ([`Setup::needs_plan`]) is left as it is. `progress` is called once per iteration of
    /// the planner with the squared excess over its margins. The plan's summary goes to the
    /// setup's notes.
    pub fn plan_start(
        &self,
        path: &str,
        setup: &mut Setup,
        progress: impl FnMut(usize, f64),
    ) -> Result<(), ScenarioError> {
        if !setup.needs_plan {
            return Ok(());
        }
        let at_key = |key: &str, message: String| self.invalid_at(path, key, message);
        let Some(Controller::Heading(hc)) = setup.controller.as_mut() else {
            unreachable!("check_plan at setup refused a plan without a heading controller")
        };
        let c = self
            .controller
            .as_ref()
            .expect("a start needs a controller");
        let spec = crate::control::plan::PlanSpec {
            knots: c.plan_knots,
            window: c.plan_window,
            ..Default::default()
        };
        let plan = crate::control::plan::plan_spin_up(
            &mut setup.system,
            hc,
            &setup.options,
            spec,
            progress,
        )
        .map_err(|e| {
            let key = match e {
                crate::control::plan::PlanError::Window { .. } => "controller.plan_window",
                _ => "controller.start",
            };
            at_key(key, e.to_string())
        })?;
        let kept = if plan.excess == 0.0 {
            "every margin kept along the planned run".to_string()
        } else {
            format!(
                "the margins not all kept (squared excess {:.3e}): the limits will act",
                plan.excess
            )
        };
        setup.needs_plan = false;
        setup.notes.push(format!(
            "controller.start = \"plan\": spin-up planned over {} s ({} knots) in {} iterations ({} runs); the platform starts at [{:.6}, {:.6}] m; {kept} (speed {}, acceleration {}, workspace {} of the limits)",
            spec.window,
            spec.knots,
            plan.iterations,
            plan.runs,
            plan.start[0],
            plan.start[1],
            crate::control::plan::SPEED_MARGIN,
            crate::control::plan::ACCEL_MARGIN,
            crate::control::plan::WORKSPACE_MARGIN,
        ));
        Ok(())
    }

    /// Doubtful but legal values, one message each (with the key's line).
    fn warnings(&self, system: &System) -> Vec<String> {
        let mut w = Vec::new();
        let mut warn = |key: &str, msg: String| match validate::find_key(&self.source, key) {
            Some((line, _)) => w.push(format!("line {line}: `{key}`: {msg}")),
            None => w.push(format!("`{key}`: {msg}")),
        };
        for (i, r) in system.robots.iter().enumerate() {
            let d = r.descriptor();
            for (j, (p, info)) in r.params.iter().zip(d.params).enumerate() {
                if *p < 0.0 && (info.typical > 0.0 || d.dissipation.contains(&j)) {
                    warn(
                        &format!("robots.{i}.{}", info.name),
                        format!(
                            "{} = {p} is negative ({}; typical {})",
                            info.name, info.doc, info.typical
                        ),
                    );
                }
            }
        }
        for (i, r) in system.robots.iter().enumerate() {
            let d = r.descriptor();
            let far = d
                .position
                .iter()
                .map(|&k| r.initial[k].abs())
                .fold(0.0, f64::max);
            if far > 1e6 {
                warn(
                    &format!("robots.{i}.position"),
                    format!(
                        "the robot starts {far:e} m from the origin, where doubles are {:e} m apart: positions lose their precision",
                        far * f64::EPSILON
                    ),
                );
            }
        }
        for (i, a) in system.robots.iter().enumerate() {
            for (j, b) in system.robots.iter().enumerate().skip(i + 1) {
                let (da, db) = (a.descriptor(), b.descriptor());
                let pa = [a.initial[da.position[0]], a.initial[da.position[1]]];
                let pb = [b.initial[db.position[0]], b.initial[db.position[1]]];
                if (pa[0] - pb[0]).hypot(pa[1] - pb[1]) < 1e-9 {
                    warn(
                        &format!("robots.{j}.position"),
                        format!(
                            "robots {i} and {j} start at the same position ({}, {})",
                            pa[0], pa[1]
                        ),
                    );
                }
            }
        }
        if let Some(c) = &self.controller {
            if c.d1 < 0.0 {
                warn(
                    "controller.d1",
                    format!("d1 = {} is negative (a gain)", c.d1),
                );
            }
            if c.d2 < 0.0 {
                warn(
                    "controller.d2",
                    format!("d2 = {} is negative (a gain)", c.d2),
                );
            }
            if c.alpha_min > c.alpha_max {
                warn(
                    "controller.alpha_min",
                    format!(
                        "alpha_min = {} exceeds alpha_max = {}",
                        c.alpha_min, c.alpha_max
                    ),
                );
            }
            if c.transient > self.duration {
                warn(
                    "controller.transient",
                    format!(
                        "transient = {} s is longer than duration = {} s: no heading error is measured",
                        c.transient, self.duration
                    ),
                );
            }
            if let TargetSpec::Waypoints {
                radius, tolerance, ..
            } = &c.target
            {
                if *radius < 0.0 {
                    warn(
                        "controller.target.radius",
                        format!("radius = {radius} is negative"),
                    );
                }
                if *tolerance < 0.0 {
                    warn(
                        "controller.target.tolerance",
                        format!("tolerance = {tolerance} is negative"),
                    );
                }
            }
        }
        w
    }
}

/// The gait a `prescribed` entry describes, or why it is not one.
fn gait_of(g: &GaitSpec) -> Result<Gait, String> {
    let all = [g.frequency, g.phase, g.offset]
        .into_iter()
        .chain(g.amplitude)
        .chain(g.cos.iter().copied())
        .chain(g.sin.iter().copied());
    if !all.into_iter().all(f64::is_finite) {
        return Err("amplitude, cos, sin, frequency, phase and offset must be finite".into());
    }
    let series = !g.cos.is_empty() || !g.sin.is_empty();
    match (g.amplitude, series) {
        (Some(a), false) => Ok(Gait {
            amplitude: a,
            frequency: g.frequency,
            phase: g.phase,
            offset: g.offset,
            fourier: None,
        }),
        (None, true) => {
            let f = Fourier::new(&g.cos, &g.sin).ok_or_else(|| {
                format!(
                    "a Fourier gait has at most {MAX_HARMONICS} harmonics; this one has {}",
                    g.cos.len().max(g.sin.len())
                )
            })?;
            Ok(Gait::series(g.frequency, g.phase, g.offset, f))
        }
        (Some(_), true) => Err(
            "give `amplitude` (a cosine gait) or `cos`/`sin` (a Fourier series), not both".into(),
        ),
        (None, false) => Err(
            "missing `amplitude` (a cosine gait) or `cos`/`sin` (a Fourier series, harmonics 1..n)"
                .into(),
        ),
    }
}

#[cfg(test)]
mod tests {
    //! Claims: a scenario without `model` uses the model file that says `scenario_default`;
    //! `[overlay]` files must be plain `.svg` names, refused at their key otherwise; a
    //! parameter outside its model's range is refused at its key and line. (That setting up a
    //! planned start does not simulate is tests/limits.rs's `a_planned_start_is_an_explicit_step`.)
    use super::*;

    const HEAD: &str = "name = \"x\"\nduration = 1.0\noutput_interval = 0.1\n";

    fn setup_err(src: &str) -> String {
        let sc = Scenario::parse("t.toml", src).expect("parses");
        sc.setup("t.toml").map(|_| ()).unwrap_err().to_string()
    }

    #[test]
    fn the_default_model_comes_from_the_model_files() {
        let src = format!("{HEAD}[platform]\nkind = \"fixed\"\n[[robots]]\n");
        let sc = Scenario::parse("t.toml", &src).unwrap();
        let setup = sc.setup("t.toml").unwrap();
        assert_eq!(Some(setup.system.descriptor(0).name), DEFAULT_MODEL);
    }

    #[test]
    fn overlay_files_are_plain_svg_names() {
        for (file, why) in [
            ("a/b.svg", "path separator"),
            ("figure.png", "does not end in .svg"),
        ] {
            let src = format!(
                "{HEAD}[overlay]\nfile = \"{file}\"\ntitle = \"t\"\n[platform]\nkind = \"fixed\"\n[[robots]]\n"
            );
            let msg = setup_err(&src);
            assert!(
                msg.contains("in `overlay.file`") && msg.contains(why),
                "{msg}"
            );
        }
    }

    #[test]
    fn a_parameter_out_of_range_is_located() {
        // a parameter the default model's file declares positive, whichever it is
        let d = crate::model::find(DEFAULT_MODEL.expect("a default model"))
            .expect("registered")
            .descriptor();
        let p = d
            .params
            .iter()
            .find(|p| p.positive)
            .expect("a positive parameter")
            .name;
        let src =
            format!("{HEAD}[platform]\nkind = \"fixed\"\n[[robots]]\nparams = {{ {p} = 0.0 }}\n");
        let msg = setup_err(&src);
        assert!(
            msg.starts_with(&format!("t.toml:7:12: in `robots[0].params.{p}`"))
                && msg.contains("positive = true"),
            "{msg}"
        );
    }
}
