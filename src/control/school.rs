//! Mixed schools: active robots steer a passive robot through a free platform (the objective
//! the paper ends with).
//!
//! On a free platform of mass `M`, conservation of linear momentum gives the platform
//! acceleration `a` from every robot's generated coupling kernel:
//! `(M I + sum_i G_i) a = -sum_i (dp0_i + sum_k D_ik w_ik)`, with `G_i = dp_da`,
//! `D_ik = dp_dud[k]` (the momentum rate per unit acceleration of actuated joint `k`, derived
//! symbolically with the rest of the kernel) and `w` the joint inputs. So `a = a0 + B w`, affine
//! in the joint accelerations, `B = -(M I + sum G)^-1 [D ...]`. The passive robot's heading
//! obeys `thetaddot = Phi + c . a` (its generated `heading` kernel) and its joint
//! `alphaddot = g0 + g . a` (its coupling kernel), so both are affine in `w` too:
//! `thetaddot = Phi + c . a0 + h . w` with `h = B^T c`.
//!
//! **Tasks.** The heading task is the feedback linearization of the driven-platform laws,
//! `h . w = r1 = thetaddot_des - d1 (thetadot - thetadot_des) - d2 (theta - theta_des) - Phi -
//! c . a0`. Around a centring command `w_c` (each active joint pulled to the middle of its band,
//! `w_c = -k (alpha - mid) - d alphadot`), `w_ref = w_c + h (r1 - h . w_c) / |h|^2` is its
//! min-norm step. Optionally (`hold_passive_joint`) a second task holds the passive joint at the
//! task-priority law's `alpha_ref` in the directions that leave the heading alone (damped by
//! `mu`); with two active joints there is no room left for the centring then.
//!
//! **The box.** `w = clamp(w_ref + lambda h, lo, hi)` with `lambda` chosen so that the heading
//! task holds exactly, `h . w = r1`. The left side is non-decreasing and piecewise linear in
//! `lambda`, so `lambda` is found exactly from its breakpoints; this `w` minimises
//! `|w - w_ref|` subject to the task and the box (its KKT conditions). Where the box cannot
//! meet the task, the command is saturated and says so.
//!
//! **Joint limits** as control barrier functions. For a joint at `alpha` in the band
//! `[alpha_lo, alpha_hi]` (on one side of 0: the coupling dies at `alpha = 0`) with
//! `|alphadot| <= rate_max`, the box is `w <= p^2 (alpha_hi - alpha) - 2 p alphadot`,
//! `w <= k_r (rate_max - alphadot)`, and their mirror images below. The first makes
//! `s = alpha_hi - alpha` obey `s'' + 2 p s' + p^2 s >= 0`, whose solutions stay `>= 0` from
//! any start with `s >= 0` and `s' + p s >= 0` (at rest inside the band, for one). The second
//! keeps `r = rate_max - alphadot >= 0` by comparison with `r' = -k_r r`. So the bands and the
//! rate bound hold for the exact trajectory; the integrator adds only its own error.
//!
//! **Under a zero-order hold** of period `dt` (`controller.period`) the joint acceleration `w`
//! is constant over each period, so the state within it is known exactly:
//! `s(tau) = s + s' tau - w tau^2 / 2`, `s'(tau) = s' - w tau`. With `psi = s' + p s`,
//! `psi(tau) - (1 - p tau) psi = tau (X - w (1 + p tau / 2))`, where
//! `X = p^2 (alpha_hi - alpha) - 2 p alphadot` is the continuous bound. That is `>= 0` for every
//! `tau` in `(0, dt]` iff `w <= X / (1 + p dt / 2)` when `X >= 0` (the worst `tau` is the
//! period's end) and `w <= X` when `X < 0` (its start). So `psi >= (1 - p tau) psi(0) >= 0`
//! throughout the period when `p dt <= 1`, hence `s' >= -p s` and `s >= 0`; and `psi` is
//! still `>= 0` at the next period's start. The rate bound is linear in `tau`:
//! `r(tau) = r - w tau >= (1 - k_r tau) r >= 0` from `w <= k_r r`, when `k_r dt <= 1`. So under
//! a hold the box divides a positive angle bound by `1 + p dt / 2` and uses the gains
//! `min(p, 1/dt)` and `min(k_r, 1/dt)`; then the bands and the rate bound hold at every instant,
//! not only at the samples (`joint_box`; `tests/mixed.rs` checks it in closed form). Without
//! these, held commands break them for long periods (with `p = 4`, `k_r = 8`, measured on the
//! closed-form motion: the rate bound within one period from `dt = 0.18 s`, the band over
//! repeated periods of `0.2 s`).
//!
//! The box is never empty inside the safe set (`psi >= 0` on both sides, `|alphadot| <=
//! rate_max`) when `k_r >= p / 2`: the two angle bounds differ by `p^2 (alpha_hi - alpha_lo)`
//! and the stretch is at most 3/2; where the upper angle bound is negative, `alphadot > p s / 2`
//! and `psi >= 0` give it `>= -p alphadot >= -k_r (rate_max + alphadot)`; and mirrored. The
//! scenario requires `rate_gain >= barrier / 2` (then the capped gains satisfy it too).
//!
//! **Circle waypoints** (`law = "lqr"`, `circle_waypoints`). On the steady turn the passive
//! robot's reference point rolls on a circle of radius `R = |v / omega|` about
//! `C = x + (v / omega) i e^{i theta}` (complex notation). With the heading `theta = omega t +
//! phi`, `C' = -(v / omega) phi' e^{i theta}` (at constant `v`): a heading modulation at the
//! turn's own frequency moves the centre. `phi = -(k / omega) sin(theta - delta - beta)` gives
//! `phi' = -k cos(theta - delta - beta)` and, averaged over a turn, `C' = (v k / (2 omega))
//! e^{i (delta + beta)}`: for `beta = 0` the centre drifts along the bearing `delta`. The law
//! refers the passive heading of the LQR to `omega t + phi`, with `delta` the bearing from `C`
//! to the current waypoint and `k` scaled by `tanh((|C - p| - R) / circle_tolerance)`, so that
//! the robot's circle comes to pass through the waypoint (the scale changes sign, smoothly,
//! where it does). The closed loop tracks the modulation with a lag; the
//! drift measured with `beta = 0` runs 90 degrees to the left of the bearing, so `beta`
//! defaults to `-pi/2` (`circle_phase`). A waypoint is reached when the reference point comes
//! within `circle_tolerance` of it; after the last one `phi = 0`.
//!
//! On a driven platform (`kind = "heading"` with a ramp target, `HeadingController::circle`)
//! the same modulation is put on the nominal heading `psi` of the ramp, with its derivatives
//! fed forward, so `circle_phase` defaults to 0 there. The heading laws follow it partly
//! through the forward speed, which does not move a circle of constant curvature, so the
//! centre's drift is slower than `v k / (2 omega)`: measured 0.011-0.014 m/s at `k = 0.1` on the
//! drift-steering law's turn (against 0.044), roughly along the bearing
//! (`scenarios/limits/circle_waypoints_limited.toml`).
//!
//! **Not reachable.** `|h|` is the joints' authority: heading acceleration per unit joint
//! acceleration. Where it falls below `authority_min` (one active robot placed where
//! `c . b = 0`, for instance), or where the box has kept the heading task from being met for
//! `max_saturated` seconds on end (a sustained demand pins the joints at their band edges),
//! the run stops with a report instead of diverging.

use crate::control::lqr::TurnLqr;
use crate::control::{Command, HeadingController};

use crate::dynamics::system::{Platform, System, MAX_INPUTS};

/// One active joint's band and rate bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointBand {
    /// `[alpha_lo, alpha_hi]` \[rad\], on one side of 0.
    pub band: [f64; 2],
    /// Largest |alphadot| [rad/s].
    pub rate_max: f64,
}

/// The mixed-school controller.
#[derive(Debug, Clone, PartialEq)]
pub struct SchoolController {
    /// The passive robot's target, heading gains `d1`, `d2` and waypoint supervisor (its
    /// `robot` is the passive robot; its `law` is not used).
    pub outer: HeadingController,
    /// One band per joint input ([`System::inputs`] order).
    pub bands: Vec<JointBand>,
    /// Barrier gain `p` of the angle bands [1/s] and `k_r` of the rate bound [1/s].
    pub barrier: f64,
    pub rate_gain: f64,
    /// The controller's period \[s\] under a zero-order hold (`controller.period`): the box is
    /// then written for the held command (module docs, [`joint_box`]).
    pub period: Option<f64>,
    /// Centring of each joint in its band, `w_c = -k (alpha - mid) - d alphadot` [1/s^2, 1/s].
    pub centre_stiffness: f64,
    pub centre_damping: f64,
    /// Damping `mu` of the joint task's step [(rad/s^2 per rad/s^2)^2].
    pub mu: f64,
    /// The passive joint task (as [`crate::control::Law::TaskPriority`]): design speed [m/s],
    /// largest |alpha_ref| \[rad\], gains [1/s^2, 1/s].
    pub v_ref: f64,
    pub alpha_max: f64,
    /// Whether the joint task holds the passive joint at `alpha_ref` (a second task); without
    /// it the directions that leave the heading alone centre the active joints.
    pub hold_passive_joint: bool,
    pub k_alpha: f64,
    pub d_alpha: f64,
    /// Below this authority `|h|` the target is not reachable and the run stops.
    pub authority_min: f64,
    /// A heading task saturated by the joint limits for this long \[s\] (consecutive samples)
    /// is not reachable either: the run stops with a report.
    pub max_saturated: f64,
    /// `law = "lqr"`: the steady turn the run starts on, held by state feedback
    /// ([`TurnLqr`]); the joints' box still applies. Designed at setup.
    pub lqr: Option<Box<TurnLqr>>,
    /// `law = "lqr"`: points the passive robot's circle is steered through, in order (module
    /// docs); their progress is kept in `outer.waypoint` and `outer.reached`.
    pub circle: Option<Box<CircleWaypoints>>,
}

/// Circle waypoints: of the lqr law here (see the module docs), and of a driven platform's
/// ramp target ([`crate::control::HeadingController::circle`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CircleWaypoints {
    /// Points on the platform \[m\].
    pub points: Vec<[f64; 2]>,
    /// Modulation gain `k` [rad/s]: the heading reference moves by at most `k / omega`.
    pub gain: f64,
    /// Phase `beta` added to the bearing \[rad\].
    pub phase: f64,
    /// A point is reached when the passive robot's reference point is this close \[m\].
    pub tolerance: f64,
    /// When the steering starts \[s\] (`circle_start`): from then the modulation fades in over a
    /// turn; `None` steers from the start.
    pub start: Option<f64>,
}

impl CircleWaypoints {
    /// The modulation's weight at time `t` for the turning rate `omega`, with its first two
    /// time derivatives: 1 without a start; from `start` on `1 - (1 + x) e^-x`, `x = (t -
    /// start) / tau`, `tau` one turn, so the reference and its rate stay continuous; 0 before.
    pub fn fade(&self, t: f64, omega: f64) -> [f64; 3] {
        match self.start {
            None => [1.0, 0.0, 0.0],
            Some(t0) if t < t0 => [0.0; 3],
            Some(t0) => {
                let tau = std::f64::consts::TAU / omega.abs();
                let x = (t - t0) / tau;
                let e = (-x).exp();
                [
                    1.0 - (1.0 + x) * e,
                    x * e / tau,
                    -(x - 1.0) * e / (tau * tau),
                ]
            }
        }
    }

    /// Where to move the circle the robot at `pose` rolls on at the turning rate `omega`,
    /// centred at `C = x + (v / omega) i e^{i theta}` with radius `R = |v / omega|`: the bearing
    /// `delta` from `C` to `p` and the amplitude `tanh((|C - p| - R) / circle_tolerance)` of
    /// the modulation (module docs). The amplitude changes sign, smoothly, where the circle
    /// passes through `p`, so the centre settles where it does (the bearing from `C` to the
    /// nearest centre whose circle passes through `p` would flip by pi there).
    pub fn steer(&self, p: [f64; 2], pose: &super::Pose, omega: f64) -> (f64, f64) {
        let (v, th) = (pose.speed, pose.theta);
        let r = (v / omega).abs();
        let c = [pose.x - v / omega * th.sin(), pose.y + v / omega * th.cos()];
        let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
        let amplitude = ((dx.hypot(dy) - r) / self.tolerance).tanh();
        (dy.atan2(dx), amplitude)
    }
}

/// A free platform's acceleration as an affine function of the joint inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlatformAffine {
    /// At zero joint acceleration [m/s^2].
    pub a0: [f64; 2],
    /// `d a / d w_j` for each input `j` [m/s^2 per rad/s^2].
    pub b: [[f64; 2]; MAX_INPUTS],
    pub n: usize,
}

impl PlatformAffine {
    /// `a0 + B w`.
    pub fn at(&self, w: &[f64]) -> [f64; 2] {
        let mut a = self.a0;
        for (bj, wj) in self.b[..self.n].iter().zip(w) {
            a[0] += bj[0] * wj;
            a[1] += bj[1] * wj;
        }
        a
    }
}

/// The free platform's acceleration, affine in the joint inputs (see the module docs).
pub fn platform_affine(sys: &System, t: f64, y: &[f64]) -> PlatformAffine {
    let Platform::Free { mass } = sys.platform else {
        panic!("platform_affine needs a free platform")
    };
    let vel = sys.platform_velocity(y);
    let mut g = [[mass, 0.0], [0.0, mass]];
    let mut f = [0.0; 2];
    let n = sys.inputs().len();
    let mut d = [[0.0; 2]; MAX_INPUTS];
    for i in 0..sys.robots.len() {
        let s = sys.robot_state(t, y, i);
        let c = sys.coupling(&s, i, vel);
        for a in 0..2 {
            f[a] -= c.dp0[a];
            g[a][0] += c.dp_da[a][0];
            g[a][1] += c.dp_da[a][1];
        }
        for (j, &(ri, k)) in sys.inputs().iter().enumerate() {
            if ri == i {
                d[j] = [c.dp_dud[k][0], c.dp_dud[k][1]];
            }
        }
    }
    let det = g[0][0] * g[1][1] - g[0][1] * g[1][0];
    let solve = |r: [f64; 2]| {
        [
            (r[0] * g[1][1] - g[0][1] * r[1]) / det,
            (g[0][0] * r[1] - g[1][0] * r[0]) / det,
        ]
    };
    let mut b = [[0.0; 2]; MAX_INPUTS];
    for j in 0..n {
        b[j] = solve([-d[j][0], -d[j][1]]);
    }
    PlatformAffine { a0: solve(f), b, n }
}

/// `lambda` with `sum_j h_j clamp(r_j + lambda h_j, lo_j, hi_j) = target`, and whether the
/// target was out of reach (then the extreme on its side is used).
fn primary_lambda(h: &[f64], r: &[f64], lo: &[f64], hi: &[f64], target: f64) -> (f64, bool) {
    let f = |l: f64| -> f64 {
        h.iter()
            .zip(r)
            .zip(lo.iter().zip(hi))
            .map(|((hj, rj), (l0, h0))| hj * (rj + l * hj).clamp(*l0, *h0))
            .sum()
    };
    // breakpoints, where a coordinate reaches a bound
    let mut br: Vec<f64> = Vec::with_capacity(2 * h.len());
    for j in 0..h.len() {
        if h[j] != 0.0 {
            br.push((lo[j] - r[j]) / h[j]);
            br.push((hi[j] - r[j]) / h[j]);
        }
    }
    if br.is_empty() {
        return (0.0, f(0.0) != target);
    }
    br.sort_by(|a, b| a.total_cmp(b));
    let (first, last) = (br[0], br[br.len() - 1]);
    if target <= f(first) {
        return (first, target < f(first));
    }
    if target >= f(last) {
        return (last, target > f(last));
    }
    // f is linear between consecutive breakpoints
    let mut prev = (first, f(first));
    for &l in &br[1..] {
        let v = f(l);
        if v >= target {
            if v == prev.1 {
                return (l, false);
            }
            return (
                prev.0 + (target - prev.1) * (l - prev.0) / (v - prev.1),
                false,
            );
        }
        prev = (l, v);
    }
    (last, false)
}

/// The box `[lo, hi]` of one active joint's acceleration at `alpha`, `alphadot`: the barrier
/// functions of its band (gain `barrier`) and of its rate bound (gain `rate_gain`), written for
/// a command held over `period` when there is one (module docs, "Joint limits" and "Under a
/// zero-order hold"). Where the two sides conflict (a state outside the barriers' safe set),
/// the box is their midpoint.
pub fn joint_box(
    jb: &JointBand,
    barrier: f64,
    rate_gain: f64,
    period: Option<f64>,
    alpha: f64,
    alphadot: f64,
) -> [f64; 2] {
    let JointBand { band, rate_max } = *jb;
    let (p, kr, stretch) = match period {
        Some(dt) => {
            let p = barrier.min(1.0 / dt);
            (p, rate_gain.min(1.0 / dt), 1.0 + 0.5 * p * dt)
        }
        None => (barrier, rate_gain, 1.0),
    };
    // the angle bounds, a positive (negative) one shrunk for a held command
    let x_up = p * p * (band[1] - alpha) - 2.0 * p * alphadot;
    let x_dn = p * p * (band[0] - alpha) - 2.0 * p * alphadot;
    let x_up = if x_up >= 0.0 { x_up / stretch } else { x_up };
    let x_dn = if x_dn <= 0.0 { x_dn / stretch } else { x_dn };
    let up = x_up.min(kr * (rate_max - alphadot));
    let dn = x_dn.max(-kr * (rate_max + alphadot));
    if dn <= up {
        [dn, up]
    } else {
        let m = 0.5 * (dn + up);
        [m, m]
    }
}

impl SchoolController {
    /// The joint accelerations at `t`, state `y` (in [`Command::joint`]), with the platform
    /// acceleration they give (`accel`), the outer law's wish (`demand`), the authority and
    /// whether the box kept the heading task from being met.
    pub fn command(&self, t: f64, sys: &System, y: &[f64]) -> Command {
        let pa = platform_affine(sys, t, y);
        let n = pa.n;
        let ip = self.outer.robot;
        let rob = &sys.robots[ip];
        let d = sys.descriptor(ip);
        let roles = d.control.expect("setup checked [runtime.control]");
        let hc = d.heading.expect("setup checked runtime.heading");
        let s = sys.robot_state(t, y, ip);
        let vel = sys.platform_velocity(y);
        // the passive robot: thetaddot = Phi + c . a, alphaddot = g0 + g . a (generated kernels)
        let [phi, cx, cy] = rob
            .model
            .heading_affine(sys.prepared(ip), s.q(), s.u())
            .expect("setup checked the heading kernel");
        let cp = sys.coupling(&s, ip, vel);
        let (g0, g) = (
            cp.udot0[roles.joint_velocity],
            cp.udot_da[roles.joint_velocity],
        );
        let pose = super::pose(sys, ip, &s);
        let (th_d, thd_d, thdd_d) = self.outer.desired(t, &pose);
        let thetadot = cp.qdot[hc];
        let (alpha, alphadot) = (s.q()[roles.joint], s.u()[roles.joint_velocity]);
        let thdd_cmd =
            thdd_d - self.outer.d1 * (thetadot - thd_d) - self.outer.d2 * (pose.theta - th_d);
        // task 1 (heading): h . w = r1; task 2 (the passive joint held at alpha_ref, on the side
        // of 0 that the turn needs, so that c does not vanish): g2 . w = r2
        let alpha_ref = super::alpha_reference(sys, ip, &s, self.v_ref, thd_d, self.alpha_max);
        let aldd_cmd = -self.k_alpha * (alpha - alpha_ref) - self.d_alpha * alphadot;
        let r1 = thdd_cmd - phi - (cx * pa.a0[0] + cy * pa.a0[1]);
        let r2 = aldd_cmd - g0 - (g[0] * pa.a0[0] + g[1] * pa.a0[1]);
        let mut h = [0.0; MAX_INPUTS];
        let mut g2 = [0.0; MAX_INPUTS];
        let (mut lo, mut hi, mut wc) = ([0.0; MAX_INPUTS], [0.0; MAX_INPUTS], [0.0; MAX_INPUTS]);
        for (j, &(ri, k)) in sys.inputs().iter().enumerate() {
            h[j] = cx * pa.b[j][0] + cy * pa.b[j][1];
            g2[j] = g[0] * pa.b[j][0] + g[1] * pa.b[j][1];
            let dj = sys.descriptor(ri);
            let o = sys.offset(ri);
            let (al, ad) = (
                y[o + sys.input_coordinate(j)],
                y[o + dj.coordinates.len() + k],
            );
            let jb = self.bands[j];
            [lo[j], hi[j]] = joint_box(&jb, self.barrier, self.rate_gain, self.period, al, ad);
            let mid = 0.5 * (jb.band[0] + jb.band[1]);
            wc[j] = -self.centre_stiffness * (al - mid) - self.centre_damping * ad;
        }
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let (h, g2, wc) = (&h[..n], &g2[..n], &wc[..n]);
        // task priority around the centring command: the heading's min-norm step, then the
        // joint task in the directions that leave the heading alone (damped by mu)
        let hh = dot(h, h);
        let s1 = if hh > 0.0 {
            (r1 - dot(h, wc)) / hh
        } else {
            0.0
        };
        let mut wref = [0.0; MAX_INPUTS];
        for j in 0..n {
            wref[j] = wc[j] + s1 * h[j];
        }
        let gh = if hh > 0.0 { dot(g2, h) / hh } else { 0.0 };
        let mut gp = [0.0; MAX_INPUTS];
        for j in 0..n {
            gp[j] = g2[j] - gh * h[j];
        }
        let gpn = if self.hold_passive_joint {
            dot(&gp[..n], &gp[..n])
        } else {
            0.0
        };
        let s2 = (r2 - dot(g2, &wref[..n])) * gpn.sqrt() / (gpn + self.mu);
        if gpn > 0.0 {
            for j in 0..n {
                wref[j] += s2 * gp[j] / gpn.sqrt();
            }
        }
        // the box: the heading task exact where it can be (lambda along h)
        let mut cmd = Command {
            theta_des: th_d,
            thetadot_des: thd_d,
            ..Command::default()
        };
        let saturated = if let Some(lqr) = &self.lqr {
            // the steady turn's state feedback, clamped to the box
            let mut w = [0.0; MAX_INPUTS];
            let steer = self.circle_steer(t, sys, ip, &s, lqr.omega);
            lqr.command_steered(t, y, steer, &mut w[..n]);
            wref[..n].copy_from_slice(&w[..n]);
            let mut clamped = false;
            for j in 0..n {
                cmd.joint[j] = w[j].clamp(lo[j], hi[j]);
                clamped |= cmd.joint[j] != w[j];
            }
            clamped
        } else {
            let (lambda, saturated) = primary_lambda(h, &wref[..n], &lo[..n], &hi[..n], r1);
            for j in 0..n {
                cmd.joint[j] = (wref[j] + lambda * h[j]).clamp(lo[j], hi[j]);
            }
            saturated
        };
        cmd.accel = pa.at(&cmd.joint[..n]);
        // the unconstrained two-task command's platform acceleration, before the box
        cmd.demand = pa.at(&wref[..n]);
        cmd.saturated = saturated;
        cmd.authority = hh.sqrt();
        cmd
    }

    /// The passive heading's reference offset `phi` towards the current circle waypoint, with
    /// the heading's state index (module docs); `None` without waypoints or after the last.
    fn circle_steer(
        &self,
        t: f64,
        sys: &System,
        ip: usize,
        s: &crate::dynamics::system::RobotState,
        omega: f64,
    ) -> Option<(usize, f64)> {
        let cw = self.circle.as_ref()?;
        let p = *cw.points.get(self.outer.waypoint)?;
        let d = sys.descriptor(ip);
        let hc = d.heading.expect("setup checked runtime.heading");
        let pose = super::pose(sys, ip, s);
        let (bearing, amp) = cw.steer(p, &pose, omega);
        let fade = cw.fade(t, omega)[0];
        let phi = -(cw.gain * amp * fade / omega) * (pose.theta - bearing - cw.phase).sin();
        Some((sys.offset(ip) + hc, phi))
    }

    /// Circle waypoints: marks the current one reached when the passive robot's reference
    /// point is within the tolerance, and moves on. True when the target changed.
    pub fn after_step(&mut self, t: f64, sys: &System, y: &[f64]) -> bool {
        let Some(cw) = &self.circle else {
            return self.outer.after_step(t, sys, y);
        };
        let Some(p) = cw.points.get(self.outer.waypoint) else {
            return false;
        };
        let ip = self.outer.robot;
        let pose = super::pose(sys, ip, &sys.robot_state(t, y, ip));
        if (pose.x - p[0]).hypot(pose.y - p[1]) < cw.tolerance {
            self.outer.reached[self.outer.waypoint] = Some(t);
            self.outer.waypoint += 1;
            return true;
        }
        false
    }

    /// Why the target is not reachable at this command, if it is not; `saturated_for` is how
    /// long the heading task has been saturated without a break \[s\].
    /// Returns the stop's name (`joint_limits` or `authority`) and its message.
    pub fn unreachable(
        &self,
        t: f64,
        cmd: &Command,
        saturated_for: f64,
    ) -> Option<(&'static str, String)> {
        if saturated_for > self.max_saturated {
            return Some(("joint_limits", format!(
                "the target is not reachable within the joint limits at t = {t:.6} s: the joints' box kept the heading task from being met for {saturated_for:.3} s on end (max_saturated = {} s); the authority is |h| = {:.3e} (rad/s^2 per rad/s^2), so a sustained heading demand drives the joints to the edges of their bands",
                self.max_saturated, cmd.authority
            )));
        }
        (cmd.authority < self.authority_min).then(|| {
            ("authority", format!(
                "the target is not reachable at t = {t:.6} s: the joints' authority over the passive robot's heading is |h| = {:.3e} (rad/s^2 per rad/s^2), below authority_min = {:e}; no joint motion within the limits steers it (h = B^T c: the platform accelerations the joints can give are orthogonal to the passive robot's c)",
                cmd.authority, self.authority_min
            ))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::primary_lambda;

    #[test]
    fn the_primary_task_is_met_exactly_inside_the_box_and_saturates_outside() {
        let h = [1.0, -2.0, 0.5];
        let r = [0.1, 0.2, -0.3];
        let lo = [-1.0, -1.0, -1.0];
        let hi = [1.0, 1.0, 1.0];
        let f = |l: f64| -> f64 {
            (0..3)
                .map(|j| h[j] * (r[j] + l * h[j]).clamp(lo[j], hi[j]))
                .sum()
        };
        for target in [-2.5, -0.7, 0.0, 0.3, 3.1] {
            let (l, sat) = primary_lambda(&h, &r, &lo, &hi, target);
            assert!(!sat);
            assert!((f(l) - target).abs() < 1e-12, "target {target}: {}", f(l));
        }
        // the most that the box gives is sum |h_j| = 3.5
        let (l, sat) = primary_lambda(&h, &r, &lo, &hi, 4.0);
        assert!(sat && (f(l) - 3.5).abs() < 1e-12);
        let (l, sat) = primary_lambda(&h, &r, &lo, &hi, -4.0);
        assert!(sat && (f(l) + 3.5).abs() < 1e-12);
    }
}
