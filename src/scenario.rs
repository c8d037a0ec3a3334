//! Scenario files (TOML, unknown keys rejected) and their conversion to a runnable setup.

use serde::Deserialize;
use std::path::Path;

use crate::control::{Advance, HeadingController, Law, Target};
use crate::integrator::Tolerances;
use crate::sim::RunOptions;
use crate::system::{Joint, Link, Platform, Robot, System};

/// A scenario file.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    /// Simulated time [s].
    pub duration: f64,
    /// Time between rows of `trajectory.csv` [s].
    pub output_interval: f64,
    #[serde(default = "default_rtol")]
    pub rtol: f64,
    #[serde(default = "default_atol")]
    pub atol: f64,
    pub platform: PlatformSpec,
    pub robots: Vec<RobotSpec>,
    pub controller: Option<ControllerSpec>,
    /// Free text shown in reports.
    #[serde(default)]
    pub description: String,
    /// Defaults for `shoal sweep` (ignored by `shoal run`).
    pub sweep: Option<crate::sweep::SweepSpec>,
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
    Fixed,
    Free { mass: f64 },
    Driven,
}

#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LinkSpec {
    pub mass: f64,
    pub length: f64,
    pub inertia: f64,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    pub position: [f64; 2],
    #[serde(default)]
    pub heading: f64,
    pub head: LinkSpec,
    pub tail: LinkSpec,
    pub joint: JointSpec,
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum JointSpec {
    Prescribed {
        amplitude: f64,
        frequency: f64,
        #[serde(default)]
        phase: f64,
    },
    Spring {
        stiffness: f64,
        #[serde(default)]
        damping: f64,
        alpha0: f64,
        #[serde(default)]
        alphadot0: f64,
    },
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    pub kind: String,
    #[serde(default = "default_law")]
    pub law: String,
    pub d1: f64,
    pub d2: f64,
    pub epsilon: f64,
    pub target: TargetSpec,
    /// Heading errors are measured after this time [s].
    #[serde(default = "default_transient")]
    pub transient: f64,
    /// Task-priority law: design speed [m/s], bound of |alpha_ref| [rad], joint-task gains.
    #[serde(default = "default_v_ref")]
    pub v_ref: f64,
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
    /// Pursuit law: smallest joint angle [rad] (its sign picks the turning side) and the
    /// speed-task gain [1/s]; `v_ref`, `alpha_max`, `k_alpha`, `d_alpha` as above.
    /// Heading-by-speed law: the joint angle to hold [rad]; default the spring's `alpha0`.
    pub alpha_hold: Option<f64>,
    #[serde(default = "default_alpha_min")]
    pub alpha_min: f64,
    #[serde(default = "default_k_v")]
    pub k_v: f64,
}

fn default_alpha_min() -> f64 {
    0.15
}
fn default_k_v() -> f64 {
    1.0
}

fn default_gait_frequency() -> f64 {
    1.0
}

fn default_law() -> String {
    "paper".into()
}
fn default_transient() -> f64 {
    15.0
}
fn default_v_ref() -> f64 {
    1.5
}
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
    },
    Sinusoid {
        amplitude: f64,
        frequency: f64,
        #[serde(default)]
        offset: f64,
    },
    Waypoints {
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
}

/// A scenario turned into things that run.
#[derive(Debug, Clone)]
pub struct Setup {
    pub system: System,
    pub controller: Option<HeadingController>,
    pub options: RunOptions,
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
        toml::from_str(src).map_err(|e| {
            let off = e.span().map(|s| s.start).unwrap_or(0).min(src.len());
            let before = &src[..off];
            ScenarioError::Parse {
                path: path.to_string(),
                line: before.matches('\n').count() + 1,
                column: off - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1,
                message: e.message().to_string(),
            }
        })
    }

    /// Validate and build the system, controller and run options.
    pub fn setup(&self, path: &str) -> Result<Setup, ScenarioError> {
        let bad = |m: String| ScenarioError::Invalid {
            path: path.to_string(),
            message: m,
        };
        if !(self.duration > 0.0 && self.duration.is_finite()) {
            return Err(bad(format!(
                "duration must be positive, got {}",
                self.duration
            )));
        }
        if self.output_interval.is_nan() || self.output_interval <= 0.0 {
            return Err(bad(format!(
                "output_interval must be positive, got {}",
                self.output_interval
            )));
        }
        if !(self.rtol > 0.0 && self.atol > 0.0) {
            return Err(bad("rtol and atol must be positive".into()));
        }
        if self.robots.is_empty() {
            return Err(bad("at least one [[robots]] entry is needed".into()));
        }
        let platform = match self.platform {
            PlatformSpec::Fixed => Platform::Fixed,
            PlatformSpec::Free { mass } if mass > 0.0 => Platform::Free { mass },
            PlatformSpec::Free { mass } => {
                return Err(bad(format!("platform mass must be positive, got {mass}")))
            }
            PlatformSpec::Driven => Platform::Driven,
        };
        let mut robots = Vec::new();
        for (i, r) in self.robots.iter().enumerate() {
            for (n, l) in [("head", r.head), ("tail", r.tail)] {
                if !(l.mass > 0.0 && l.length > 0.0 && l.inertia > 0.0) {
                    return Err(bad(format!(
                        "robots[{i}].{n}: mass, length and inertia must be positive"
                    )));
                }
            }
            if r.head.length <= r.tail.length {
                return Err(bad(format!(
                    "robots[{i}]: the head must be the longer link (lambda_h > lambda_t), or the regular chart is singular at alpha = pi"
                )));
            }
            let joint = match r.joint {
                JointSpec::Prescribed {
                    amplitude,
                    frequency,
                    phase,
                } => Joint::Prescribed {
                    amplitude,
                    frequency,
                    phase,
                },
                JointSpec::Spring {
                    stiffness,
                    damping,
                    alpha0,
                    alphadot0,
                } => Joint::Spring {
                    stiffness,
                    damping,
                    alpha0,
                    alphadot0,
                },
            };
            let link = |l: LinkSpec| Link {
                mass: l.mass,
                length: l.length,
                inertia: l.inertia,
            };
            robots.push(Robot {
                position: r.position,
                heading: r.heading,
                head: link(r.head),
                tail: link(r.tail),
                joint,
            });
        }
        let mut transient = 0.0;
        let controller = match &self.controller {
            None => None,
            Some(c) => {
                if c.kind != "heading" {
                    return Err(bad(format!(
                        "controller.kind `{}` is unknown (use \"heading\")",
                        c.kind
                    )));
                }
                if platform != Platform::Driven {
                    return Err(bad("a [controller] needs platform.kind = \"driven\"".into()));
                }
                if self.robots.len() != 1
                    || !matches!(self.robots[0].joint, JointSpec::Spring { .. })
                {
                    return Err(bad(
                        "the heading controller drives exactly one robot with a spring joint"
                            .into(),
                    ));
                }
                let law = match c.law.as_str() {
                    "paper" => Law::Paper,
                    "task_priority" => Law::TaskPriority {
                        v_ref: c.v_ref,
                        alpha_max: c.alpha_max,
                        k_alpha: c.k_alpha,
                        d_alpha: c.d_alpha,
                        gait_amplitude: c.gait_amplitude,
                        gait_frequency: c.gait_frequency,
                    },
                    "pursuit" => Law::Pursuit {
                        v_ref: c.v_ref,
                        alpha_min: c.alpha_min,
                        alpha_max: c.alpha_max,
                        k_alpha: c.k_alpha,
                        d_alpha: c.d_alpha,
                        k_v: c.k_v,
                    },
                    "heading_by_speed" => {
                        let a0 = match self.robots[0].joint {
                            JointSpec::Spring { alpha0, .. } => alpha0,
                            JointSpec::Prescribed { .. } => 0.0,
                        };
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
                    other => {
                        return Err(bad(format!(
                        "controller.law `{other}` is unknown (use \"paper\", \"task_priority\", \"heading_by_speed\" or \"pursuit\")"
                    )))
                    }
                };
                let target = match &c.target {
                    TargetSpec::Ramp { rate, offset } => Target::Ramp {
                        rate: *rate,
                        offset: *offset,
                    },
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
                            other => return Err(bad(format!("target.advance `{other}` is unknown (use \"heading\" or \"reach\")"))),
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
                };
                transient = c.transient;
                Some(HeadingController::new(law, c.d1, c.d2, c.epsilon, target))
            }
        };
        if platform == Platform::Driven && controller.is_none() {
            return Err(bad("platform.kind = \"driven\" needs a [controller]".into()));
        }
        Ok(Setup {
            system: System::new(platform, robots),
            controller,
            options: RunOptions {
                duration: self.duration,
                output_interval: self.output_interval,
                tol: Tolerances {
                    rtol: self.rtol,
                    atol: self.atol,
                    ..Tolerances::default()
                },
                transient,
            },
        })
    }
}
