//! Heading control of a passive robot through the platform's acceleration (paper Section IV).
//!
//! The generated `heading` kernel gives `thetaddot = Phi_theta + c . a` with `a` the platform
//! acceleration. Feedback linearization asks for
//! `thetaddot_cmd = thetaddot_des - d1 (thetadot - thetadot_des) - d2 (theta - theta_des)`.
//!
//! * [`Law::Paper`]: the paper's min-norm choice `a = (thetaddot_cmd - Phi) c / (|c|^2 + eps)`.
//! * [`Law::TaskPriority`]: the same primary task, plus a secondary task in the direction
//!   orthogonal to `c` (which leaves `thetaddot` untouched): hold the joint angle at a reference
//!   `alpha_ref` on the side of 0 that the commanded turn needs, so that the robot never
//!   straightens, where `|c|` vanishes and the primary task loses authority.
//! * [`Law::HeadingBySpeed`]: the joint held on one side of 0, the heading steered exactly
//!   through the forward speed (a turn reverses through the sign of `v`).
//! * [`Law::Pursuit`]: for reaching waypoints: joint angle and forward speed as the two tasks,
//!   the heading by pure pursuit.
//! * [`Law::DriftSteering`]: the heading exact, the joint held bent, and the platform's drift
//!   (the velocity and position of the centre it circles) steered by moving the joint's
//!   reference once per turn; with a planned spin-up ([`SpinUp`]) it starts the circle from rest
//!   within a real platform's limits.
//!
//! Every physical quantity comes from the robot model's generated kernels: the heading's
//! control-affine form (`heading_affine`), the reconstruction of the heading rate and its
//! partial derivatives (`turn`), and the coupling kernel that makes the chart accelerations
//! affine in the platform acceleration. The roles (heading, joint, forward speed) are named in
//! the model file's `[runtime]` section.

pub mod limits;
pub mod lqr;
pub(crate) mod plan;
mod school;

pub use limits::Limits;
pub use plan::PlanError;
pub use school::{joint_box, CircleWaypoints, JointBand, SchoolController};

use crate::dynamics::system::{RobotState, StepEval, System};
use crate::model::{ControlInfo, HeadingStep, Turn};

/// A robot's pose as the controller sees it: reference point and heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    /// Forward speed [m/s] (0 for a model without `[runtime.control]`).
    pub speed: f64,
}

/// The robot's chart accelerations affine in the platform acceleration, `udot0 + udot_da a`:
/// from its fused step, or else from its coupling kernel.
fn affine_rates<'a>(
    sys: &System,
    ev: &'a StepEval,
    vel: [f64; 2],
) -> std::borrow::Cow<'a, HeadingStep> {
    if ev.fused {
        return std::borrow::Cow::Borrowed(&ev.step);
    }
    let cp = sys.coupling(&ev.state, ev.robot, vel);
    std::borrow::Cow::Owned(HeadingStep {
        udot0: cp.udot0,
        udot_da: cp.udot_da,
        qdot: cp.qdot,
        ..HeadingStep::default()
    })
}

impl Pose {
    /// Robot `i`'s pose in state `s`, from its model's `[runtime]` roles.
    pub fn of(sys: &System, i: usize, s: &RobotState) -> Pose {
        pose(sys, i, s)
    }
}

fn pose(sys: &System, i: usize, s: &RobotState) -> Pose {
    let d = sys.descriptor(i);
    let q = s.q();
    Pose {
        x: q[d.position[0]],
        y: q[d.position[1]],
        theta: d.heading.map(|h| q[h]).unwrap_or(0.0),
        speed: d.control.map(|c| s.u()[c.speed]).unwrap_or(0.0),
    }
}

fn roles(sys: &System, i: usize) -> ControlInfo {
    sys.descriptor(i)
        .control
        .expect("scenario setup checked that the model has [runtime.control]")
}

/// The heading rate of robot 0 with the joint at `alpha`, joint rate 0 and forward speed `v`
/// (from the generated `turn` kernel): `thetadot = v kappa(alpha)` in steady rolling.
fn turn_at(sys: &System, i: usize, s: &RobotState, alpha: f64, v: f64) -> Turn {
    let c = roles(sys, i);
    let st = s
        .with_q(c.joint, alpha)
        .with_u(c.joint_velocity, 0.0)
        .with_u(c.speed, v);
    sys.robots[i]
        .model
        .turn(sys.prepared(i), st.q(), st.u())
        .expect("scenario setup checked that the model has a turn kernel")
}

/// [`turn_at`] for many joint angles of one robot (the bisections of the task-priority and
/// pursuit laws): the robot's coordinates and chart velocities are copied once, with the joint
/// at rest and speed `v`, and each call writes only the joint angle. The same kernel inputs,
/// so the same results bit for bit.
struct TurnProbe<'a> {
    model: &'static dyn crate::model::Model,
    params: &'a [f64],
    q: [f64; crate::model::MAX_Q],
    u: [f64; crate::model::MAX_U],
    nq: usize,
    nu: usize,
    joint: usize,
}

impl<'a> TurnProbe<'a> {
    fn new(sys: &'a System, i: usize, s: &RobotState, v: f64) -> Self {
        let c = roles(sys, i);
        let (nq, nu) = (s.q().len(), s.u().len());
        let mut q = [0.0; crate::model::MAX_Q];
        let mut u = [0.0; crate::model::MAX_U];
        q[..nq].copy_from_slice(s.q());
        u[..nu].copy_from_slice(s.u());
        u[c.joint_velocity] = 0.0;
        u[c.speed] = v;
        let r = &sys.robots[i];
        TurnProbe {
            model: r.model,
            params: sys.prepared(i),
            q,
            u,
            nq,
            nu,
            joint: c.joint,
        }
    }

    fn at(&self, alpha: f64) -> Turn {
        let mut q = self.q;
        q[self.joint] = alpha;
        self.model
            .turn(self.params, &q[..self.nq], &self.u[..self.nu])
            .expect("scenario setup checked that the model has a turn kernel")
    }
}

/// When the waypoint supervisor moves on to the next target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Advance {
    /// As in the paper: once the heading error is below `tolerance`.
    Heading,
    /// Once the robot is within `radius` of the target.
    Reach,
}

/// What the heading should follow.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// `theta_des = offset + rate t`.
    /// `offset + rate t`; with `rise > 0` the rate rises from 0 as `rate (1 - e^{-t/rise})`
    /// (the heading `offset + rate (t - rise (1 - e^{-t/rise}))`), so that a robot at rest is
    /// not asked for the whole rate at once.
    Ramp { rate: f64, offset: f64, rise: f64 },
    /// `theta_des = offset + amplitude sin(frequency t)`.
    Sinusoid {
        amplitude: f64,
        frequency: f64,
        offset: f64,
    },
    /// Bearing to the current target point, plus an optional undulation
    /// `undulation_amplitude sin(undulation_frequency t)`.
    Waypoints {
        points: Vec<[f64; 2]>,
        advance: Advance,
        tolerance: f64,
        radius: f64,
        undulation_amplitude: f64,
        undulation_frequency: f64,
    },
}

/// Below this desired turning rate [rad/s] the platform is regulated itself, above it its
/// guiding centre (see [`HeadingController::command`]).
pub const GUIDING_MIN_RATE: f64 = 0.1;

/// Below this desired turning rate [rad/s] [`Law::DriftSteering`] leaves the joint reference
/// alone: the guiding centre lies `|a| / w^2` from the platform, more than 11 times the radius
/// of the circle at 1 rad/s below 0.3 rad/s, and its estimate would only pin the reference at a
/// band edge (chosen in a probe, not tuned further).
pub const DRIFT_MIN_RATE: f64 = 0.3;

/// A planned input along the null direction of `c` during a spin-up from rest: piecewise linear
/// in time on `[0, window]`, 0 at both ends and at the `knots.len()` interior knots equally
/// spaced [m/s^2]. It leaves the heading task untouched; `crate::control::plan` finds it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SpinUp {
    /// Length of the spin-up \[s\].
    pub window: f64,
    /// Values at the interior knots `k window / (n + 1)`, `k = 1..=n` [m/s^2].
    pub knots: Vec<f64>,
}

impl SpinUp {
    /// The input at time `t` [m/s^2].
    pub fn at(&self, t: f64) -> f64 {
        if !(t > 0.0 && t < self.window) || self.knots.is_empty() {
            return 0.0;
        }
        let n = self.knots.len();
        let x = t / self.window * (n + 1) as f64;
        let k = (x.floor() as usize).min(n);
        let f = x - k as f64;
        let at = |j: usize| {
            if j == 0 || j > n {
                0.0
            } else {
                self.knots[j - 1]
            }
        };
        (1.0 - f) * at(k) + f * at(k + 1)
    }
}

/// The control law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Law {
    /// The paper's regularized min-norm law.
    Paper,
    /// Min-norm primary task plus a joint-angle task in the null direction of `c`.
    TaskPriority {
        /// Design forward speed [m/s]: `alpha_ref` is the joint angle that turns at the
        /// commanded rate when rolling at this speed.
        v_ref: f64,
        /// Largest |alpha_ref| \[rad\].
        alpha_max: f64,
        /// Joint task gains (stiffness, damping) [1/s^2, 1/s].
        k_alpha: f64,
        d_alpha: f64,
        /// A gait added to `alpha_ref`: `gait_amplitude cos(gait_frequency t)` [rad, rad/s];
        /// it propels the robot (as the prescribed gaits of Section II do) without disturbing
        /// the heading task.
        gait_amplitude: f64,
        gait_frequency: f64,
    },
    /// The heading through the forward speed: the joint is held at `alpha_hold` (on one side
    /// of 0, where the platform keeps its hold on it), and the heading is steered by `v`
    /// through the reconstruction `thetadot(alpha, alphadot, v)` (the model's generated `turn`
    /// kernel gives it with its partial derivatives). Differentiating once, `thetaddot` is affine in
    /// `vdot` and `alphaddot`, both affine in the platform acceleration (generated coupling
    /// kernel): the 2x2 system for (alphaddot, vdot) gives the platform acceleration that makes
    /// `thetaddot = thetaddot_cmd` and `alphaddot = alphaddot_cmd` exactly, as long as
    /// `d thetadot / d v != 0` (for the paper's robot, `sin(alpha) != 0`). A turn reverses
    /// through the sign of `v`, so `alpha` never crosses 0.
    HeadingBySpeed {
        /// Joint angle to hold \[rad\], away from 0.
        alpha_hold: f64,
        /// Joint task gains [1/s^2, 1/s].
        k_alpha: f64,
        d_alpha: f64,
    },
    /// Steering for `advance = "reach"`: the heading is not forced through `c` (which vanishes
    /// as the robot straightens); instead the two platform-acceleration components track two
    /// tasks that the platform can always reach while `alpha` stays away from 0: the joint
    /// angle `alpha -> alpha_des` and the forward speed `v -> v_ref`. The heading follows
    /// kinematically, `thetadot = v kappa(alpha)` in steady rolling, with
    /// `kappa(alpha) = thetadot / v` at `alphadot = 0` (generated `turn` kernel). `alpha_des` gives the
    /// pure-pursuit curvature `2 sin(e) / d` to the current target (`e` bearing error, `d`
    /// distance), limited to one side of 0, `[alpha_min, alpha_max]` (the sign of `alpha_min`
    /// picks the side), so that the joint never straightens; a target on the other side is
    /// reached by turning the long way round at `alpha_max`.
    Pursuit {
        /// Forward speed to hold [m/s].
        v_ref: f64,
        /// Joint angle range on one side of 0 \[rad\]; `alpha_min`'s sign picks the side.
        alpha_min: f64,
        alpha_max: f64,
        /// Joint task gains [1/s^2, 1/s].
        k_alpha: f64,
        d_alpha: f64,
        /// Speed task gain [1/s].
        k_v: f64,
        /// Heading feedback for rate and sinusoid targets [1/s]: the joint turns the robot at
        /// `thetadot_des + heading_gain (theta_des - theta)` (waypoints use the pursuit
        /// geometry instead).
        heading_gain: f64,
    },
    /// For a steady turn (ramp target) within a platform's limits. The heading is the primary
    /// task, exact as in the task-priority law; the null direction of `c` holds the joint at
    /// `alpha_hold + delta`. On a steady turn the platform acceleration `a` turns with the
    /// robot, so the platform circles a guiding centre `X_g = X + a / w^2` with velocity
    /// `V_g = V + i a / w`, both constant; moving the joint changes them,
    /// `dV_g/dt = (i / w) R(theta) m alphadot` to first order, with `m = d a_body / d alpha` the
    /// slope of the steady turn's body-frame acceleration (generated coupling and turn kernels,
    /// [`steady_turn`]). The direction `R(theta) m` turns with the robot, so a joint offset that
    /// follows the error's projection on it, `delta = -drift_gain (R(theta + drift_phase) m^) . E`
    /// with `E = V_g + drift_position_gain X_g` (clamped to `drift_band`), moves `E` towards 0
    /// on average over each turn: the platform's drift is steered by the joint once per turn.
    /// `drift_phase` makes up for what the first-order picture leaves out (the joint loop's lag
    /// and the forward speed's own adjustment).
    DriftSteering {
        /// Joint angle held \[rad\] (on one side of 0).
        alpha_hold: f64,
        /// Joint task gains [1/s^2, 1/s].
        k_alpha: f64,
        d_alpha: f64,
        /// Joint offset per guiding-centre velocity error [rad per m/s].
        drift_gain: f64,
        /// Weight of the guiding centre's position in the error [1/s].
        drift_position_gain: f64,
        /// Bounds of the joint offset `delta` \[rad\].
        drift_band: [f64; 2],
        /// Phase added to the steering direction \[rad\].
        drift_phase: f64,
        /// The steady turn's platform acceleration at `alpha_hold` in the robot's frame
        /// (heading 0) [m/s^2], and its slope in the joint angle [m/s^2 per rad].
        turn_accel: [f64; 2],
        turn_slope: [f64; 2],
    },
}

/// Heading controller with its supervisor state.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadingController {
    pub law: Law,
    /// Damping gain on the rate error [1/s].
    pub d1: f64,
    /// Stiffness gain on the heading error [1/s^2].
    pub d2: f64,
    /// Regularization of `|c|^2` [(rad/s^2 per m/s^2)^2].
    pub epsilon: f64,
    pub target: Target,
    /// Index of the current waypoint.
    pub waypoint: usize,
    /// Times at which each waypoint was reached (or advanced past).
    pub reached: Vec<Option<f64>>,
    /// The platform's limits; every command is made admissible ([`limits`]).
    pub limits: Limits,
    /// Regulation of the platform towards the workspace's centre, `a_reg = -k (X - centre) - d V`
    /// (`[k, d]`, [1/s^2, 1/s]): the heading laws add its component along the null
    /// direction of `c` (the heading is untouched); the two-task laws add it whole, and the
    /// limits keep their primary task exact while it displaces the secondary one.
    pub regulation: Option<[f64; 2]>,
    /// The robot whose heading is controlled (default 0).
    pub robot: usize,
    /// A planned spin-up from rest ([`Law::DriftSteering`]; `None` otherwise).
    pub spin_up: Option<SpinUp>,
    /// Points the robot's circle is steered through, in order, by modulating a ramp target
    /// (`controller.circle_waypoints`; see [`HeadingController::desired`]). Their progress is
    /// kept in `waypoint` and `reached`.
    pub circle: Option<CircleWaypoints>,
    /// When the last circle waypoint was reached \[s\], and the bearing \[rad\] and amplitude the
    /// modulation had then: its wave fades out from there (see [`HeadingController::desired`]).
    pub circle_switch: Option<(f64, (f64, f64))>,
}

/// The controller's command at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// Platform acceleration [m/s^2].
    pub accel: [f64; 2],
    pub theta_des: f64,
    pub thetadot_des: f64,
    /// What the law asked for before the platform's limits [m/s^2].
    pub demand: [f64; 2],
    /// The limits kept the primary task from being met.
    pub saturated: bool,
    /// Mixed schools: the joint accelerations, in [`crate::dynamics::system::System::inputs`] order
    /// [rad/s^2] (the rest are 0).
    pub joint: [f64; crate::dynamics::system::MAX_INPUTS],
    /// Mixed schools: the joints' authority over the heading, `|h|` (see `school`).
    pub authority: f64,
}

impl Command {
    /// A law's wish: the acceleration and the heading it aims at (limits not yet applied).
    fn aim(accel: [f64; 2], theta_des: f64, thetadot_des: f64) -> Command {
        Command {
            accel,
            theta_des,
            thetadot_des,
            ..Command::default()
        }
    }
}

fn wrap(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    a - two_pi * ((a + std::f64::consts::PI) / two_pi).floor()
}

impl HeadingController {
    pub fn new(law: Law, d1: f64, d2: f64, epsilon: f64, target: Target) -> Self {
        let n = match &target {
            Target::Waypoints { points, .. } => points.len(),
            _ => 0,
        };
        HeadingController {
            law,
            d1,
            d2,
            epsilon,
            target,
            waypoint: 0,
            reached: vec![None; n],
            limits: Limits::default(),
            regulation: None,
            robot: 0,
            spin_up: None,
            circle: None,
            circle_switch: None,
        }
    }

    /// The current circle waypoint, if any is left.
    fn circle_point(&self) -> Option<[f64; 2]> {
        self.circle.as_ref()?.points.get(self.waypoint).copied()
    }

    /// The same controller within a platform's `limits`, regulating the platform with gains
    /// `regulation = [k, d]` if given.
    pub fn with_limits(mut self, limits: Limits, regulation: Option<[f64; 2]>) -> Self {
        self.limits = limits;
        self.regulation = regulation;
        self
    }

    /// `(theta_des, thetadot_des, thetaddot_des)` at time `t` for the robot at pose `s`.
    pub fn desired(&self, t: f64, s: &Pose) -> (f64, f64, f64) {
        match &self.target {
            Target::Ramp { rate, offset, rise } => {
                let base = if *rise > 0.0 {
                    let e = (-t / rise).exp();
                    (
                        offset + rate * (t - rise * (1.0 - e)),
                        rate * (1.0 - e),
                        rate * e / rise,
                    )
                } else {
                    (offset + rate * t, *rate, 0.0)
                };
                match self.circle.as_ref() {
                    // circle waypoints (school module docs): phi = -(k s / w) amp sin(psi -
                    // delta - beta) on the nominal heading psi (the ramp), with s = sign(v / w)
                    // so that the circle's centre drifts at |v / w| k amp / 2 along delta +
                    // beta; its derivatives are fed forward (delta and amp taken as constant)
                    Some(cw)
                        if *rate != 0.0
                            && (self.circle_point().is_some() || self.circle_switch.is_some()) =>
                    {
                        let w = *rate;
                        let ks = cw.gain / w * (s.speed / w).signum();
                        // amp sin(psi - delta - beta) and its first two time derivatives (at
                        // constant delta and amp)
                        let wave = |(delta, amp): (f64, f64)| {
                            let (sn, cs) = (base.0 - delta - cw.phase).sin_cos();
                            [
                                amp * sn,
                                amp * cs * base.1,
                                amp * (-sn * base.1 * base.1 + cs * base.2),
                            ]
                        };
                        let mut m = match self.circle_point() {
                            Some(p) => wave(cw.steer(p, s, w)),
                            None => [0.0; 3],
                        };
                        // after a point is reached, the wave towards the one before fades out
                        // over a turn, with the weight (1 + x) e^-x, x = (t - t_s) / tau: the
                        // reference and its rate stay continuous
                        if let Some((ts, old)) = self.circle_switch {
                            let tau = std::f64::consts::TAU / w.abs();
                            let x = (t - ts) / tau;
                            let e = (-x).exp();
                            let ew = [(1.0 + x) * e, -x * e / tau, (x - 1.0) * e / (tau * tau)];
                            let b = wave(old);
                            let d = [b[0] - m[0], b[1] - m[1], b[2] - m[2]];
                            m = [
                                m[0] + ew[0] * d[0],
                                m[1] + ew[1] * d[0] + ew[0] * d[1],
                                m[2] + ew[2] * d[0] + 2.0 * ew[1] * d[1] + ew[0] * d[2],
                            ];
                        }
                        // the steering's fade-in (circle_start)
                        let f = cw.fade(t, w);
                        let m = [
                            f[0] * m[0],
                            f[0] * m[1] + f[1] * m[0],
                            f[0] * m[2] + 2.0 * f[1] * m[1] + f[2] * m[0],
                        ];
                        (base.0 - ks * m[0], base.1 - ks * m[1], base.2 - ks * m[2])
                    }
                    _ => base,
                }
            }
            Target::Sinusoid {
                amplitude,
                frequency,
                offset,
            } => {
                let w = frequency;
                (
                    offset + amplitude * (w * t).sin(),
                    amplitude * w * (w * t).cos(),
                    -amplitude * w * w * (w * t).sin(),
                )
            }
            Target::Waypoints {
                points,
                undulation_amplitude: a,
                undulation_frequency: w,
                ..
            } => {
                let p = points[self.waypoint.min(points.len() - 1)];
                let bearing = (p[1] - s.y).atan2(p[0] - s.x);
                let base = s.theta + wrap(bearing - s.theta);
                (
                    base + a * (w * t).sin(),
                    a * w * (w * t).cos(),
                    -a * w * w * (w * t).sin(),
                )
            }
        }
    }

    /// The platform acceleration for robot [`HeadingController::robot`] of `sys` at state `y`,
    /// within the limits.
    pub fn command(&self, t: f64, sys: &System, y: &[f64]) -> Command {
        self.command_with(t, sys, y, &mut StepEval::default())
    }

    /// [`HeadingController::command`], leaving in `ev` the robot's state and fused step it
    /// evaluated, which [`System::rhs_with_step`] reuses at the same `t` and `y`.
    pub fn command_with(&self, t: f64, sys: &System, y: &[f64], ev: &mut StepEval) -> Command {
        let (mut cmd, primary, null) = self.wish(t, sys, y, ev);
        let x = [y[0], y[1]];
        let v = sys.platform_velocity(y);
        if let Some([k, d]) = self.regulation {
            let c0 = self.limits.centre;
            // While the robot turns at a steady rate w, the command turns with it,
            // a = A e^{i w t}, and the platform circles a guiding centre:
            // V = V_c - i a / w, X = X_c - a / w^2. Regulating the centre leaves that
            // circling (which the turn needs) alone and removes only the drift.
            let w = cmd.thetadot_des;
            let a = cmd.accel;
            let (xc, vc) = if w.abs() > GUIDING_MIN_RATE {
                (
                    [x[0] + a[0] / (w * w), x[1] + a[1] / (w * w)],
                    [v[0] - a[1] / w, v[1] + a[0] / w],
                )
            } else {
                (x, v)
            };
            let reg = [
                -k * (xc[0] - c0[0]) - d * vc[0],
                -k * (xc[1] - c0[1]) - d * vc[1],
            ];
            match null {
                // along the null direction only: the heading is untouched
                Some(n) => {
                    let s = reg[0] * n[0] + reg[1] * n[1];
                    cmd.accel[0] += s * n[0];
                    cmd.accel[1] += s * n[1];
                }
                None => {
                    cmd.accel[0] += reg[0];
                    cmd.accel[1] += reg[1];
                }
            }
        }
        cmd.demand = cmd.accel;
        let lim = self.limits.apply(cmd.accel, primary, x, v);
        cmd.accel = lim.accel;
        cmd.saturated = lim.saturated;
        cmd
    }

    /// The law's wish, its primary task `g . a = w`, and the unit null direction of the
    /// heading laws (`None` for the two-task laws, which use both directions).
    #[allow(clippy::type_complexity)]
    fn wish(
        &self,
        t: f64,
        sys: &System,
        y: &[f64],
        ev: &mut StepEval,
    ) -> (Command, Option<([f64; 2], f64)>, Option<[f64; 2]>) {
        let i = self.robot;
        sys.step_eval_into(t, y, i, ev);
        let ev = &*ev;
        let s = &ev.state;
        let ps = pose(sys, i, s);
        let vel = sys.platform_velocity(y);
        let rob = &sys.robots[i];
        let c = roles(sys, i);
        let h = sys
            .descriptor(i)
            .heading
            .expect("setup checked runtime.heading");
        // one fused kernel call where the model has one, else the heading and turn kernels
        let [phi, c_x, c_y] = if ev.fused {
            ev.step.heading
        } else {
            rob.model
                .heading_affine(sys.prepared(i), s.q(), s.u())
                .expect("setup checked the heading kernel")
        };
        // thetadot from the generated turn kernel (the reconstruction alone, ~30 operations),
        // or from the full rates where a model has no turn kernel
        let turn = if ev.fused {
            Some(ev.step.turn)
        } else {
            rob.model.turn(sys.prepared(i), s.q(), s.u())
        };
        let thetadot = match turn {
            Some(tr) => tr.rate,
            None => sys.robot_rates_given(s, i, vel, [0.0; 2]).0[h],
        };
        let (alpha, alphadot, speed) = (s.q()[c.joint], s.u()[c.joint_velocity], s.u()[c.speed]);
        let (th_d, thd_d, thdd_d) = self.desired(t, &ps);
        if let Law::HeadingBySpeed {
            alpha_hold,
            k_alpha,
            d_alpha,
        } = self.law
        {
            let cp = affine_rates(sys, ev, vel);
            // thetadot(alpha, alphadot, v) and its partial derivatives (generated turn kernel)
            let tr = turn.expect("setup checked the turn kernel");
            let cmd = thdd_d - self.d1 * (thetadot - thd_d) - self.d2 * (ps.theta - th_d);
            let aldd_cmd = -d_alpha * alphadot - k_alpha * (alpha - alpha_hold);
            let vd_cmd = (cmd - tr.d_joint * alphadot - tr.d_joint_rate * aldd_cmd) / tr.d_speed;
            let (j, v) = (c.joint_velocity, c.speed);
            let accel = solve_tasks(
                [cp.udot_da[j], cp.udot_da[v]],
                [aldd_cmd - cp.udot0[j], vd_cmd - cp.udot0[v]],
                self.epsilon,
            );
            // the heading row: d_speed vdot + d_joint_rate alphaddot = cmd - d_joint alphadot
            let g = [
                tr.d_speed * cp.udot_da[v][0] + tr.d_joint_rate * cp.udot_da[j][0],
                tr.d_speed * cp.udot_da[v][1] + tr.d_joint_rate * cp.udot_da[j][1],
            ];
            let w = cmd
                - tr.d_joint * alphadot
                - tr.d_speed * cp.udot0[v]
                - tr.d_joint_rate * cp.udot0[j];
            return (Command::aim(accel, th_d, thd_d), Some((g, w)), None);
        }
        if let Law::Pursuit {
            v_ref,
            alpha_min,
            alpha_max,
            k_alpha,
            d_alpha,
            k_v,
            heading_gain,
        } = self.law
        {
            let rate = thd_d + heading_gain * wrap(th_d - ps.theta);
            let alpha_des = self.pursuit_alpha(sys, s, alpha_min, alpha_max, rate, v_ref);
            let cp = affine_rates(sys, ev, vel);
            let (j, v) = (c.joint_velocity, c.speed);
            // [alphaddot; vdot] = r0 + J a, solved for the two task accelerations.
            let joint = -d_alpha * alphadot - k_alpha * (alpha - alpha_des) - cp.udot0[j];
            let accel = solve_tasks(
                [cp.udot_da[j], cp.udot_da[v]],
                [joint, k_v * (v_ref - speed) - cp.udot0[v]],
                self.epsilon,
            );
            // the joint task steers: it is the primary one
            return (
                Command::aim(accel, th_d, thd_d),
                Some((cp.udot_da[j], joint)),
                None,
            );
        }
        let cmd = thdd_d - self.d1 * (thetadot - thd_d) - self.d2 * (ps.theta - th_d);
        let u = cmd - phi;
        let c2 = c_x * c_x + c_y * c_y;
        // The paper regularizes by adding epsilon, which biases the achieved thetaddot; the
        // task-priority law uses epsilon only as a floor, so the primary task is exact while
        // |c|^2 > epsilon (which its joint task keeps true).
        let den = match self.law {
            Law::Paper => c2 + self.epsilon,
            Law::TaskPriority { .. }
            | Law::Pursuit { .. }
            | Law::HeadingBySpeed { .. }
            | Law::DriftSteering { .. } => c2.max(self.epsilon),
        };
        let mut a = [u * c_x / den, u * c_y / den];
        if let Law::TaskPriority {
            v_ref,
            alpha_max,
            k_alpha,
            d_alpha,
            gait_amplitude,
            gait_frequency,
        } = self.law
        {
            let gait = gait_amplitude * (gait_frequency * t).cos();
            let gait_rate = -gait_amplitude * gait_frequency * (gait_frequency * t).sin();
            let gait_acc =
                -gait_amplitude * gait_frequency * gait_frequency * (gait_frequency * t).cos();
            let alpha_ref = alpha_reference(sys, i, s, v_ref, thd_d, alpha_max) + gait;
            let want = gait_acc - d_alpha * (alphadot - gait_rate) - k_alpha * (alpha - alpha_ref);
            self.joint_in_null(sys, ev, vel, [c_x, c_y], want, 0.0, &mut a);
        }
        if let Law::DriftSteering {
            alpha_hold,
            k_alpha,
            d_alpha,
            drift_gain,
            drift_position_gain,
            drift_band,
            drift_phase,
            turn_accel,
            turn_slope,
        } = self.law
        {
            let mut alpha_ref = alpha_hold;
            let w = thd_d;
            if drift_gain > 0.0 && w.abs() > DRIFT_MIN_RATE {
                let rot = |ang: f64, v: [f64; 2]| {
                    let (sn, cs) = ang.sin_cos();
                    [cs * v[0] - sn * v[1], sn * v[0] + cs * v[1]]
                };
                // the steady turn's acceleration at the present heading: its guiding centre
                let at = rot(ps.theta, turn_accel);
                let x = [y[0], y[1]];
                let c0 = self.limits.centre;
                let vg = [vel[0] - at[1] / w, vel[1] + at[0] / w];
                let xg = [
                    x[0] + at[0] / (w * w) - c0[0],
                    x[1] + at[1] / (w * w) - c0[1],
                ];
                let e = [
                    vg[0] + drift_position_gain * xg[0],
                    vg[1] + drift_position_gain * xg[1],
                ];
                let m = rot(ps.theta + drift_phase, turn_slope);
                let mn = m[0].hypot(m[1]).max(f64::MIN_POSITIVE);
                let delta = -drift_gain * (m[0] * e[0] + m[1] * e[1]) / mn;
                alpha_ref += delta.clamp(drift_band[0], drift_band[1]);
            }
            let want = -d_alpha * alphadot - k_alpha * (alpha - alpha_ref);
            let extra = self.spin_up.as_ref().map_or(0.0, |sp| sp.at(t));
            self.joint_in_null(sys, ev, vel, [c_x, c_y], want, extra, &mut a);
        }
        let cn = c2.sqrt();
        let null = (cn > 0.0).then(|| [-c_y / cn, c_x / cn]);
        // the law's own heading acceleration is the primary task (the paper's regularized law
        // does not meet thetaddot_cmd exactly; the limits keep what it does meet)
        let w = c_x * a[0] + c_y * a[1];
        (Command::aim(a, th_d, thd_d), Some(([c_x, c_y], w)), null)
    }

    /// The joint task along the null direction of `c = [c_x, c_y]`: adds to `a` the
    /// multiple of the unit null direction that best gives `alphaddot = want` (damped by
    /// `epsilon`; `alphaddot = g0 + g . a` from the generated coupling kernel, the same dynamics
    /// as `heading`), plus `extra` [m/s^2] along it. The heading's `thetaddot` is untouched.
    #[allow(clippy::too_many_arguments)]
    fn joint_in_null(
        &self,
        sys: &System,
        ev: &StepEval,
        vel: [f64; 2],
        c: [f64; 2],
        want: f64,
        extra: f64,
        a: &mut [f64; 2],
    ) {
        let jv = roles(sys, self.robot).joint_velocity;
        let cp = affine_rates(sys, ev, vel);
        let (g, g0) = (cp.udot_da[jv], cp.udot0[jv]);
        let cn = (c[0] * c[0] + c[1] * c[1]).sqrt().max(1e-12);
        let n = [-c[1] / cn, c[0] / cn];
        let gn = g[0] * n[0] + g[1] * n[1];
        let resid = want - (g0 + g[0] * a[0] + g[1] * a[1]);
        let sgain = gn * resid / (gn * gn + self.epsilon) + extra;
        a[0] += sgain * n[0];
        a[1] += sgain * n[1];
    }

    /// The joint angle the pursuit law steers with (see [`Law::Pursuit`]). For targets other
    /// than waypoints it turns at `rate` when rolling at the robot's speed, or at the design
    /// speed `v_ref` while the robot is slower (a robot at rest is not asked for the sharpest
    /// bend, which would turn it at the rate only at a speed it does not have).
    fn pursuit_alpha(
        &self,
        sys: &System,
        s: &RobotState,
        alpha_min: f64,
        alpha_max: f64,
        rate: f64,
        v_ref: f64,
    ) -> f64 {
        let side = if alpha_min < 0.0 { -1.0 } else { 1.0 };
        let (amin, amax) = (alpha_min.abs(), alpha_max.abs().max(alpha_min.abs()));
        // curvature of steady rolling, thetadot / v at joint rate 0 (generated turn kernel)
        let probe = TurnProbe::new(sys, self.robot, s, 1.0);
        let kappa = |a: f64| probe.at(a).rate;
        let (kmin, kmax) = (kappa(amin), kappa(amax));
        let ps = pose(sys, self.robot, s);
        let speed = s.u()[roles(sys, self.robot).speed];
        let want = match &self.target {
            Target::Waypoints { points, .. } => {
                let q = points[self.waypoint.min(points.len() - 1)];
                let (dx, dy) = (q[0] - ps.x, q[1] - ps.y);
                let d = dx.hypot(dy).max(1e-9);
                let e = side * wrap(dy.atan2(dx) - ps.theta);
                if e < 0.0 {
                    kmax
                } else {
                    (2.0 * e.sin() / d).max(kmin).min(kmax)
                }
            }
            // max/min, not clamp: a kappa that is not increasing (kmin > kmax) must not panic
            _ => (side * rate / speed.abs().max(v_ref.abs()).max(1e-3))
                .max(kmin)
                .min(kmax),
        };
        // kappa is increasing on [amin, amax]: invert it (safeguarded Newton on the turn
        // kernel's d_joint; the ends where want is clamped to kmin or kmax)
        let a = if want <= kmin {
            amin
        } else if want >= kmax {
            amax
        } else {
            invert_increasing(amin, amax, want, |a| {
                let t = probe.at(a);
                (t.rate, t.d_joint)
            })
        };
        side * a
    }

    /// Supervisor update after an accepted step. Returns true when the target changed.
    pub fn after_step(&mut self, t: f64, sys: &System, y: &[f64]) -> bool {
        if let Some(cw) = &self.circle {
            let Some(p) = self.circle_point() else {
                return false;
            };
            let s = pose(sys, self.robot, &sys.robot_state(t, y, self.robot));
            if (s.x - p[0]).hypot(s.y - p[1]) < cw.tolerance {
                if let Target::Ramp { rate, .. } = self.target {
                    self.circle_switch = Some((t, cw.steer(p, &s, rate)));
                }
                self.reached[self.waypoint] = Some(t);
                self.waypoint += 1;
                return true;
            }
            return false;
        }
        let Target::Waypoints {
            points,
            advance,
            tolerance,
            radius,
            ..
        } = &self.target
        else {
            return false;
        };
        if self.waypoint >= points.len() {
            return false;
        }
        let s = pose(sys, self.robot, &sys.robot_state(t, y, self.robot));
        let p = points[self.waypoint];
        let done = match advance {
            Advance::Heading => {
                let (th_d, _, _) = self.desired(t, &s);
                (s.theta - th_d).abs() < *tolerance
            }
            Advance::Reach => ((p[0] - s.x).powi(2) + (p[1] - s.y).powi(2)).sqrt() < *radius,
        };
        if done {
            self.reached[self.waypoint] = Some(t);
            if self.waypoint + 1 < points.len() {
                self.waypoint += 1;
                return true;
            }
            self.waypoint = points.len();
        }
        false
    }
}

/// A controller the driver runs: the platform's acceleration (driven platform), or the active
/// joints' accelerations (mixed school on a free platform).
#[derive(Debug, Clone, PartialEq)]
pub enum Controller {
    Heading(HeadingController),
    School(SchoolController),
}

impl From<HeadingController> for Controller {
    fn from(c: HeadingController) -> Self {
        Controller::Heading(c)
    }
}

impl From<SchoolController> for Controller {
    fn from(c: SchoolController) -> Self {
        Controller::School(c)
    }
}

impl Controller {
    /// The command at `t`, state `y`.
    pub fn command(&self, t: f64, sys: &System, y: &[f64]) -> Command {
        match self {
            Controller::Heading(c) => c.command(t, sys, y),
            Controller::School(c) => c.command(t, sys, y),
        }
    }
    /// [`Controller::command`], leaving in `ev` what [`System::rhs_with_step`] may reuse at
    /// the same `t` and `y` (a heading law's robot; nothing for a school).
    pub fn command_with(&self, t: f64, sys: &System, y: &[f64], ev: &mut StepEval) -> Command {
        match self {
            Controller::Heading(c) => c.command_with(t, sys, y, ev),
            Controller::School(c) => {
                ev.fused = false;
                c.command(t, sys, y)
            }
        }
    }
    /// The heading law and its supervisor (the passive robot's, for a school).
    pub fn heading(&self) -> &HeadingController {
        match self {
            Controller::Heading(c) => c,
            Controller::School(c) => &c.outer,
        }
    }
    /// Supervisor update after an accepted step; true when the target changed.
    pub fn after_step(&mut self, t: f64, sys: &System, y: &[f64]) -> bool {
        match self {
            Controller::Heading(c) => c.after_step(t, sys, y),
            Controller::School(c) => c.after_step(t, sys, y),
        }
    }
    /// The points the robot's circle is steered through (`controller.circle_waypoints`), if any.
    pub fn circle_waypoints(&self) -> Option<&CircleWaypoints> {
        match self {
            Controller::Heading(c) => c.circle.as_ref(),
            Controller::School(c) => c.circle.as_deref(),
        }
    }
    /// The platform's limits (driven platform only).
    pub fn limits(&self) -> Option<&Limits> {
        match self {
            Controller::Heading(c) => Some(&c.limits),
            Controller::School(_) => None,
        }
    }
}

/// `a` with `J a = r` for a 2x2 task Jacobian `J`, by damped least squares:
/// `a = J^T (J J^T + eps I)^-1 r` (exact as `eps -> 0` when `J` is regular).
fn solve_tasks(j: [[f64; 2]; 2], r: [f64; 2], eps: f64) -> [f64; 2] {
    let m = [
        [
            j[0][0] * j[0][0] + j[0][1] * j[0][1] + eps,
            j[0][0] * j[1][0] + j[0][1] * j[1][1],
        ],
        [
            j[1][0] * j[0][0] + j[1][1] * j[0][1],
            j[1][0] * j[1][0] + j[1][1] * j[1][1] + eps,
        ],
    ];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let z = [
        (r[0] * m[1][1] - m[0][1] * r[1]) / det,
        (m[0][0] * r[1] - m[1][0] * r[0]) / det,
    ];
    [
        j[0][0] * z[0] + j[1][0] * z[1],
        j[0][1] * z[0] + j[1][1] * z[1],
    ]
}

/// A steady turn of a passive robot on a driven platform: a relative equilibrium in which the
/// joint holds its angle (`alphadot = alphaddot = 0`), the forward speed is constant and the
/// heading turns at `omega`. The spring's torque is balanced by the platform's acceleration,
/// which turns with the robot, so the platform circles a fixed centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteadyTurn {
    /// Forward speed [m/s]: `omega / kappa(alpha)`.
    pub speed: f64,
    /// Platform acceleration at the robot's present heading [m/s^2]; it turns with the robot,
    /// at constant magnitude.
    pub accel: [f64; 2],
    /// The platform velocity that makes it circle a fixed centre, `-i a / omega` [m/s]; its
    /// magnitude is `|a| / omega`.
    pub platform_velocity: [f64; 2],
    /// Radius of the platform's circle, `|a| / omega^2` \[m\].
    pub radius: f64,
}

/// Why there is no steady turn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SteadyTurnError {
    #[error("a steady turn needs a turning rate; got omega = {0} rad/s")]
    NoRate(f64),
    #[error(
        "the joint at alpha = {alpha} rad does not turn the robot (kappa = {kappa} rad/m): bend it"
    )]
    Straight { alpha: f64, kappa: f64 },
    #[error("at alpha = {alpha} rad the platform cannot hold the joint and the speed at once (the 2x2 coupling is singular, det = {det:e})")]
    Singular { alpha: f64, det: f64 },
}

/// The steady turn of robot `robot` at its present joint angle and heading, turning at
/// `omega` [rad/s]. From the generated kernels only: `kappa(alpha)` from `turn`, and the
/// accelerations `alphaddot`, `vdot`, affine in the platform acceleration, from the coupling
/// kernel: `a` solves `alphaddot = 0`, `vdot = 0` at joint rate 0 and speed `omega / kappa`.
/// Then the heading's own equation holds by itself (`thetadot = v kappa` is constant).
pub fn steady_turn(
    sys: &System,
    robot: usize,
    s: &RobotState,
    omega: f64,
) -> Result<SteadyTurn, SteadyTurnError> {
    if !(omega.is_finite() && omega != 0.0) {
        return Err(SteadyTurnError::NoRate(omega));
    }
    let c = roles(sys, robot);
    let alpha = s.q()[c.joint];
    let kappa = turn_at(sys, robot, s, alpha, 1.0).rate;
    if kappa.is_nan() || kappa.abs() <= 1e-9 {
        return Err(SteadyTurnError::Straight { alpha, kappa });
    }
    let speed = omega / kappa;
    let st = s.with_u(c.joint_velocity, 0.0).with_u(c.speed, speed);
    let cp = sys.coupling(&st, robot, [0.0, 0.0]);
    let (j, v) = (cp.udot_da[c.joint_velocity], cp.udot_da[c.speed]);
    let det = j[0] * v[1] - j[1] * v[0];
    let scale = (j[0].hypot(j[1]) * v[0].hypot(v[1])).max(f64::MIN_POSITIVE);
    if det.is_nan() || det.abs() <= 1e-9 * scale {
        return Err(SteadyTurnError::Singular { alpha, det });
    }
    let (r0, r1) = (-cp.udot0[c.joint_velocity], -cp.udot0[c.speed]);
    let accel = [(r0 * v[1] - j[1] * r1) / det, (j[0] * r1 - v[0] * r0) / det];
    let platform_velocity = [accel[1] / omega, -accel[0] / omega];
    Ok(SteadyTurn {
        speed,
        accel,
        platform_velocity,
        radius: accel[0].hypot(accel[1]) / (omega * omega),
    })
}

/// The steady turn's platform acceleration in the robot's frame (heading 0) at joint angle
/// `alpha`, and its slope in `alpha` (central difference, step 1e-4 rad), for
/// [`Law::DriftSteering`]: from [`steady_turn`] at the robot's state `s` with its joint at
/// `alpha`. The acceleration does not depend on the rate `omega` (the spring's torque is
/// what it balances), only its circle does.
pub fn turn_acceleration_slope(
    sys: &System,
    robot: usize,
    s: &RobotState,
    alpha: f64,
    omega: f64,
) -> Result<([f64; 2], [f64; 2]), SteadyTurnError> {
    let c = roles(sys, robot);
    let theta = pose(sys, robot, s).theta;
    let (sn, cs) = (-theta).sin_cos();
    let body = |al: f64| -> Result<[f64; 2], SteadyTurnError> {
        let a = steady_turn(sys, robot, &s.with_q(c.joint, al), omega)?.accel;
        Ok([cs * a[0] - sn * a[1], sn * a[0] + cs * a[1]])
    };
    let h = 1e-4;
    let (p, m) = (body(alpha + h)?, body(alpha - h)?);
    Ok((
        body(alpha)?,
        [(p[0] - m[0]) / (2.0 * h), (p[1] - m[1]) / (2.0 * h)],
    ))
}

/// The joint angle that turns robot `robot` at `omega` [rad/s] in steady rolling at forward speed
/// `v` [m/s]: the root of `|v| kappa(alpha) = |omega|` on `[0, alpha_max]`, with
/// `kappa(alpha) = thetadot / v` at joint rate 0 from the generated `turn` kernel. Its sign is that of
/// `omega v`; where no angle up to `alpha_max` turns that fast, it is `alpha_max`. Assumes
/// `kappa` increases on `[0, alpha_max]`, as it does for a joint on one side of 0.
pub fn alpha_reference(
    sys: &System,
    robot: usize,
    s: &RobotState,
    v: f64,
    omega: f64,
    alpha_max: f64,
) -> f64 {
    let sign = if omega * v >= 0.0 { 1.0 } else { -1.0 };
    let (v, om) = (v.abs(), omega.abs());
    let probe = TurnProbe::new(sys, robot, s, 1.0);
    let f = |a: f64| {
        let t = probe.at(a);
        (v * t.rate, v * t.d_joint)
    };
    // the turn rate vanishes at alpha = 0 (a straight robot does not turn)
    let mag = if f(alpha_max).0 <= om {
        alpha_max
    } else if om <= 0.0 {
        0.0
    } else {
        invert_increasing(0.0, alpha_max, om, f)
    };
    sign * mag.min(alpha_max)
}

/// The `a` in `[lo, hi]` with `g(a) = want`, for `g` increasing there with
/// `g(lo) < want < g(hi)`; `g` returns its value and its derivative (the turn kernel's
/// `d_joint`). Safeguarded Newton: a step that would leave the bracket, or a derivative that
/// is not positive, is replaced by halving the bracket, so it never does worse than the
/// bisection it replaced (one halving per call), and it converges quadratically near the root,
/// in a handful of calls instead of 40 to 64. Stops when a step or the bracket is within a few
/// units in the last place, or after 64 calls.
fn invert_increasing(mut lo: f64, mut hi: f64, want: f64, g: impl Fn(f64) -> (f64, f64)) -> f64 {
    let mut x = 0.5 * (lo + hi);
    for _ in 0..64 {
        let (gx, dg) = g(x);
        if gx == want {
            return x;
        }
        if gx < want {
            lo = x;
        } else {
            hi = x;
        }
        let newton = x - (gx - want) / dg;
        let next = if dg > 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        let tol = 4.0 * f64::EPSILON * next.abs().max(f64::MIN_POSITIVE);
        if (next - x).abs() <= tol || hi - lo <= tol {
            return next;
        }
        x = next;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `invert_increasing` finds the root of an increasing function to within a few units in
    /// the last place: it stops once a Newton step is below 4 ulps of the iterate, and near a
    /// simple root the error after a step is of the order of the step squared, so the result is
    /// within 8 ulps of the exact root (here known in closed form). With the exact derivative it
    /// takes a handful of calls; with a useless derivative (zero) it falls back to halving the
    /// bracket, still converging, within its 64 calls.
    #[test]
    fn the_safeguarded_newton_inverse_is_exact_to_a_few_ulps_and_needs_few_calls() {
        let calls = std::cell::Cell::new(0usize);
        // g(a) = a^3 + a on [0, 2]; roots of a^3 + a = w for w = r^3 + r
        for r in [1e-3, 0.1, 0.5, 1.0, 1.3, 1.999] {
            let want = r * r * r + r;
            calls.set(0);
            let a = invert_increasing(0.0, 2.0, want, |a| {
                calls.set(calls.get() + 1);
                (a * a * a + a, 3.0 * a * a + 1.0)
            });
            assert!(
                (a - r).abs() <= 8.0 * f64::EPSILON * r,
                "root {r}: got {a}, error {:e}",
                a - r
            );
            assert!(calls.get() <= 10, "root {r}: {} calls", calls.get());
            calls.set(0);
            let b = invert_increasing(0.0, 2.0, want, |a| {
                calls.set(calls.get() + 1);
                (a * a * a + a, 0.0)
            });
            // bisection alone: the bracket halves each call; the stop is within 4 ulps of it
            assert!(
                (b - r).abs() <= 8.0 * f64::EPSILON * r.max(1.0),
                "root {r} by halving: {b}"
            );
            assert!(calls.get() <= 64);
        }
    }

    #[test]
    fn a_ramp_with_a_rise_starts_at_rest_and_integrates_to_its_heading() {
        let c = HeadingController::new(
            Law::Paper,
            4.0,
            4.0,
            1e-3,
            Target::Ramp {
                rate: 1.0,
                offset: 0.5,
                rise: 5.0,
            },
        );
        let p = Pose {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
            speed: 0.0,
        };
        let (th0, thd0, thdd0) = c.desired(0.0, &p);
        assert_eq!((th0, thd0), (0.5, 0.0));
        assert!((thdd0 - 0.2).abs() < 1e-15);
        // theta, its rate and acceleration agree with each other (central differences, h^2 error)
        let h = 1e-4;
        for t in [0.5, 3.0, 20.0] {
            let (a, _, _) = c.desired(t - h, &p);
            let (b, _, _) = c.desired(t + h, &p);
            let (_, r, acc) = c.desired(t, &p);
            assert!(((b - a) / (2.0 * h) - r).abs() < 1e-8, "t = {t}");
            let (_, ra, _) = c.desired(t - h, &p);
            let (_, rb, _) = c.desired(t + h, &p);
            assert!(((rb - ra) / (2.0 * h) - acc).abs() < 1e-8, "t = {t}");
        }
        // long after the rise: the plain ramp, shifted by rate * rise
        let (th, r, _) = c.desired(100.0, &p);
        assert!((th - (0.5 + 100.0 - 5.0)).abs() < 1e-6 && (r - 1.0).abs() < 1e-8);
    }
}
