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

use crate::generated::two_link as tl;
use crate::system::{RobotState, System};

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
    Ramp { rate: f64, offset: f64 },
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
        /// Largest |alpha_ref| [rad].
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
    /// through the reconstruction `thetadot = (2 v sin(alpha) - lambda_h alphadot) /
    /// (lambda_h + lambda_t cos(alpha))`. Differentiating once, `thetaddot` is affine in
    /// `vdot` and `alphaddot`, both affine in the platform acceleration (generated coupling
    /// kernel): the 2x2 system for (alphaddot, vdot) gives the platform acceleration that makes
    /// `thetaddot = thetaddot_cmd` and `alphaddot = alphaddot_cmd` exactly, as long as
    /// `sin(alpha) != 0`. A turn reverses through the sign of `v`, so `alpha` never crosses 0.
    HeadingBySpeed {
        /// Joint angle to hold [rad], away from 0.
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
    /// `kappa(alpha) = 2 sin(alpha) / (lambda_h + lambda_t cos(alpha))`. `alpha_des` gives the
    /// pure-pursuit curvature `2 sin(e) / d` to the current target (`e` bearing error, `d`
    /// distance), limited to one side of 0, `[alpha_min, alpha_max]` (the sign of `alpha_min`
    /// picks the side), so that the joint never straightens; a target on the other side is
    /// reached by turning the long way round at `alpha_max`.
    Pursuit {
        /// Forward speed to hold [m/s].
        v_ref: f64,
        /// Joint angle range on one side of 0 [rad]; `alpha_min`'s sign picks the side.
        alpha_min: f64,
        alpha_max: f64,
        /// Joint task gains [1/s^2, 1/s].
        k_alpha: f64,
        d_alpha: f64,
        /// Speed task gain [1/s].
        k_v: f64,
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
}

/// The controller's command at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// Platform acceleration [m/s^2].
    pub accel: [f64; 2],
    pub theta_des: f64,
    pub thetadot_des: f64,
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
        }
    }

    /// `(theta_des, thetadot_des, thetaddot_des)` at time `t` for the robot in state `s`.
    pub fn desired(&self, t: f64, s: &RobotState) -> (f64, f64, f64) {
        match &self.target {
            Target::Ramp { rate, offset } => (offset + rate * t, *rate, 0.0),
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

    /// The platform acceleration for robot 0 of `sys` at state `y`.
    pub fn command(&self, t: f64, sys: &System, y: &[f64]) -> Command {
        let s = sys.robot_state(t, y, 0);
        let vel = sys.platform_velocity(y);
        let p = sys.params(0);
        let h = tl::heading(
            p,
            &tl::HeadingIn {
                x: s.x,
                y: s.y,
                theta: s.theta,
                alpha: s.alpha,
                alphadot: s.alphadot,
                v: s.v,
            },
        );
        let thetadot = sys.robot_qdot(t, y, 0)[2];
        let (th_d, thd_d, thdd_d) = self.desired(t, &s);
        if let Law::HeadingBySpeed {
            alpha_hold,
            k_alpha,
            d_alpha,
        } = self.law
        {
            let cp = sys.coupling(t, &s, 0, vel);
            let (sa, ca) = s.alpha.sin_cos();
            let den = p.lambda_h + p.lambda_t * ca;
            // thetadot = (2 v sin a - lh ad) / den and its partial derivatives
            let num = 2.0 * s.v * sa - p.lambda_h * s.alphadot;
            let d_v = 2.0 * sa / den;
            let d_ad = -p.lambda_h / den;
            let d_a = (2.0 * s.v * ca * den + p.lambda_t * sa * num) / (den * den);
            let cmd = thdd_d - self.d1 * (thetadot - thd_d) - self.d2 * (s.theta - th_d);
            let aldd_cmd = -d_alpha * s.alphadot - k_alpha * (s.alpha - alpha_hold);
            let vd_cmd = (cmd - d_a * s.alphadot - d_ad * aldd_cmd) / d_v;
            let accel = solve_tasks(
                [[cp.alphaddot[1], cp.alphaddot[2]], [cp.vdot[1], cp.vdot[2]]],
                [aldd_cmd - cp.alphaddot[0], vd_cmd - cp.vdot[0]],
                self.epsilon,
            );
            return Command {
                accel,
                theta_des: th_d,
                thetadot_des: thd_d,
            };
        }
        if let Law::Pursuit {
            v_ref,
            alpha_min,
            alpha_max,
            k_alpha,
            d_alpha,
            k_v,
        } = self.law
        {
            let alpha_des = self.pursuit_alpha(p, &s, alpha_min, alpha_max, thd_d);
            let cp = sys.coupling(t, &s, 0, vel);
            // [alphaddot; vdot] = r0 + J a, solved for the two task accelerations.
            let accel = solve_tasks(
                [[cp.alphaddot[1], cp.alphaddot[2]], [cp.vdot[1], cp.vdot[2]]],
                [
                    -d_alpha * s.alphadot - k_alpha * (s.alpha - alpha_des) - cp.alphaddot[0],
                    k_v * (v_ref - s.v) - cp.vdot[0],
                ],
                self.epsilon,
            );
            return Command {
                accel,
                theta_des: th_d,
                thetadot_des: thd_d,
            };
        }
        let cmd = thdd_d - self.d1 * (thetadot - thd_d) - self.d2 * (s.theta - th_d);
        let u = cmd - h.Phi_theta;
        let c2 = h.c_x * h.c_x + h.c_y * h.c_y;
        // The paper regularizes by adding epsilon, which biases the achieved thetaddot; the
        // task-priority law uses epsilon only as a floor, so the primary task is exact while
        // |c|^2 > epsilon (which its joint task keeps true).
        let den = match self.law {
            Law::Paper => c2 + self.epsilon,
            Law::TaskPriority { .. } | Law::Pursuit { .. } | Law::HeadingBySpeed { .. } => {
                c2.max(self.epsilon)
            }
        };
        let mut a = [u * h.c_x / den, u * h.c_y / den];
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
            let alpha_ref = alpha_reference(p, v_ref, thd_d, alpha_max) + gait;
            // alphaddot = g0 + g . a (generated coupling kernel, same dynamics as `heading`)
            let cp = sys.coupling(t, &s, 0, vel);
            let g = [cp.alphaddot[1], cp.alphaddot[2]];
            let g0 = cp.alphaddot[0];
            let cn = c2.sqrt().max(1e-12);
            let n = [-h.c_y / cn, h.c_x / cn];
            let gn = g[0] * n[0] + g[1] * n[1];
            let want =
                gait_acc - d_alpha * (s.alphadot - gait_rate) - k_alpha * (s.alpha - alpha_ref);
            let resid = want - (g0 + g[0] * a[0] + g[1] * a[1]);
            let sgain = gn * resid / (gn * gn + self.epsilon);
            a[0] += sgain * n[0];
            a[1] += sgain * n[1];
        }
        Command {
            accel: a,
            theta_des: th_d,
            thetadot_des: thd_d,
        }
    }

    /// The joint angle the pursuit law steers with (see [`Law::Pursuit`]). For targets other
    /// than waypoints it turns at the desired rate `thetadot_des` at the design speed.
    fn pursuit_alpha(
        &self,
        p: &tl::Params,
        s: &RobotState,
        alpha_min: f64,
        alpha_max: f64,
        thetadot_des: f64,
    ) -> f64 {
        let side = if alpha_min < 0.0 { -1.0 } else { 1.0 };
        let (amin, amax) = (alpha_min.abs(), alpha_max.abs().max(alpha_min.abs()));
        let kappa = |a: f64| 2.0 * a.sin() / (p.lambda_h + p.lambda_t * a.cos());
        let (kmin, kmax) = (kappa(amin), kappa(amax));
        let want = match &self.target {
            Target::Waypoints { points, .. } => {
                let q = points[self.waypoint.min(points.len() - 1)];
                let (dx, dy) = (q[0] - s.x, q[1] - s.y);
                let d = dx.hypot(dy).max(1e-9);
                let e = side * wrap(dy.atan2(dx) - s.theta);
                if e < 0.0 {
                    kmax
                } else {
                    (2.0 * e.sin() / d).clamp(kmin, kmax)
                }
            }
            _ => (side * thetadot_des / s.v.abs().max(1e-3)).clamp(kmin, kmax),
        };
        // kappa is increasing on [0, amax]: invert by bisection (straight-line, 40 halvings).
        let (mut lo, mut hi) = (amin, amax);
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if kappa(mid) < want {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        side * 0.5 * (lo + hi)
    }

    /// Supervisor update after an accepted step. Returns true when the target changed.
    pub fn after_step(&mut self, t: f64, sys: &System, y: &[f64]) -> bool {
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
        let s = sys.robot_state(t, y, 0);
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

/// The joint angle that turns the robot at `omega` [rad/s] in steady rolling at forward speed
/// `v` [m/s]: from the reconstruction `thetadot = (2 v sin(alpha) - lambda_h alphadot) /
/// (lambda_h + lambda_t cos(alpha))` with `alphadot = 0`, i.e.
/// `2 v sin(alpha) - lambda_t omega cos(alpha) = lambda_h omega`. Its sign is that of
/// `omega v`; its magnitude is at most `alpha_max`.
pub fn alpha_reference(p: &tl::Params, v: f64, omega: f64, alpha_max: f64) -> f64 {
    let sign = if omega * v >= 0.0 { 1.0 } else { -1.0 };
    let (v, om) = (v.abs(), omega.abs());
    let r = (4.0 * v * v + (p.lambda_t * om).powi(2)).sqrt();
    let mag = if r <= 1e-12 || p.lambda_h * om >= r {
        alpha_max
    } else {
        let phi = (p.lambda_t * om).atan2(2.0 * v);
        phi + (p.lambda_h * om / r).asin()
    };
    sign * mag.min(alpha_max)
}
