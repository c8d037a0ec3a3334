//! A mixed school's steady turn, held by LQR (`kind = "school"`, `law = "lqr"`).
//!
//! **The steady turn.** On a free platform every robot may roll on a circle about its own
//! instantaneous centre at one common rate `omega`, its joint fixed, with the robots' linear
//! momenta summing to zero: the platform then stays at rest, each robot is on a steady turn
//! as on a fixed platform, and the passive robot's heading is `theta0 + omega t` with no input
//! at all. `controller.start = "steady_turn"` sets such a start from the generated kernels
//! ([`steady_school`]); the law designs around whatever initial state it is given and refuses
//! one that is not steady.
//!
//! **Why feedback linearization fails there.** Holding the heading exactly through the small
//! authority `|h|` makes the other states' dynamics (the zero dynamics) unstable: measured on
//! that scenario, any round-off grows at about 8 1/s (18-fold every 0.35 s), whatever the
//! heading gains. A PD law without the cancellation is unstable too, more slowly (growth rate
//! about in proportion to its rate gain). So the whole state is fed back.
//!
//! **Reduction.** The dynamics are invariant under a translation of any one robot on the
//! platform (the platform is uniform) and under one rotation of every robot together with the
//! platform's velocity. So positions are left out, every heading is measured from
//! `psi = omega t + delta`, and the platform velocity is not a state: it follows from the
//! robots' states by momentum conservation (total momentum 0; a Galilean boost changes no
//! relative motion). In these coordinates `z` the steady turn is an equilibrium `z*` of a
//! time-invariant system `z' = F(z, w)`, `w` the joint accelerations. Leaving the platform's
//! velocity out also removes the one mode no joint can move: the conserved total momentum.
//!
//! **Design.** `A = dF/dz`, `B = dF/dw` by central differences of the runtime's right-hand
//! side (generated kernels; nothing physical here), a zero-order-hold discretization
//! `exp([[A, B], [0, 0]] dt)`, and the discrete Riccati equation solved by the structured
//! doubling algorithm, on the subspace the joints reach (Kalman's controllable subspace `T`).
//! Two directions `N` they do not reach to first order (on a steady turn the joints are at
//! rest and do no work): their coordinates `eta = N' (z - z*)` stay put, and with `eta != 0`
//! the loop would settle on a neighbouring steady turn with a heading error (second order in
//! the initial error, measured). So the reference follows the steady turn with the same `eta`
//! and no heading error, `xi_ref = L eta`. The law is `w = -K_c (T' (z - z*) - L eta)`,
//! clamped to the joints' barrier box by the caller. Setup fails, with the residual or the eigenvalue, where the initial state is not a
//! steady turn or the design does not stabilize it.

use nalgebra::{DMatrix, DVector};

use crate::dynamics::system::{Platform, System};

/// Sampling interval of the design's discretization \[s\].
const DESIGN_DT: f64 = 0.01;

/// The relative size of a steady-turn residual that is accepted: `|F(z*, 0)|` against the
/// size of the rates it is made of.
const STEADY_TOL: f64 = 1e-8;

/// Singular values of the (block-normalized) controllability matrix below this fraction of
/// the largest mark directions no input reaches.
const CONTROLLABLE_TOL: f64 = 1e-7;

/// Why no LQR law could be designed.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum LqrError {
    #[error("the lqr law needs a free platform")]
    NotFree,
    #[error("the lqr law needs a target `ramp` with rise = 0 (the steady turn's rate)")]
    Target,
    #[error("the initial state is not a steady turn at {omega} rad/s: its rate of `{name}` is {residual:e} (relative to the state's rates, the lqr law accepts {tol:e}); start every robot on its circle, with the robots' momenta summing to 0")]
    NotSteady {
        omega: f64,
        name: String,
        residual: f64,
        tol: f64,
    },
    #[error("the model is not symmetric under the rotation the lqr law uses: `{name}` changes by {diff:e}")]
    NotSymmetric { name: String, diff: f64 },
    #[error("the Riccati iteration did not converge in {iterations} steps (the steady turn is not stabilizable by the joints)")]
    Riccati { iterations: usize },
    #[error("the designed loop is not stable: its slowest mode grows at {growth:e} 1/s")]
    Unstable { growth: f64 },
}

/// Why a school cannot be put on a steady turn ([`steady_school`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SteadyError {
    #[error("the steady turn needs a rate, got {omega}")]
    NoRate { omega: f64 },
    #[error("a school's steady turn is set for one passive and two active robots (the momenta's triangle); this school has {robots} robots")]
    NotThree { robots: usize },
    #[error("robot {robot}'s model `{model}` has no [runtime.control] or heading: its turn cannot be set")]
    NoControl { robot: usize, model: &'static str },
    #[error("robot {robot}'s model `{model}` has no turn kernel: its turn cannot be set")]
    NoTurnKernel { robot: usize, model: &'static str },
    #[error("robot {robot} turns at {kappa:e} rad/s per m/s at its joint angle {alpha}: no steady turn (bend its joint)")]
    Straight {
        robot: usize,
        kappa: f64,
        alpha: f64,
    },
    #[error("on their turns the active robots' momenta ({n1:.4} and {n2:.4} kg m/s) cannot cancel the passive robot's ({n0:.4} kg m/s): change their masses or joint angles")]
    NoTriangle { n0: f64, n1: f64, n2: f64 },
}

/// The designed law.
#[derive(Debug, Clone, PartialEq)]
pub struct TurnLqr {
    /// The steady turn's rate [rad/s] and phase: headings are measured from `omega t + delta`.
    pub omega: f64,
    pub delta: f64,
    /// The state entries kept in `z`, and whether each is a heading.
    idx: Vec<usize>,
    heading: Vec<bool>,
    z_star: Vec<f64>,
    /// `K`, inputs by reduced states.
    gain: DMatrix<f64>,
    /// The largest real part of the continuous closed loop's eigenvalues on the
    /// controllable subspace [1/s] (negative).
    pub slowest: f64,
    /// Directions of the linearization no joint input reaches (see the module docs).
    pub uncontrollable: usize,
}

/// Reduced coordinates and their map from and to the full state.
struct Reduction<'a> {
    sys: &'a System,
    template: Vec<f64>,
    idx: Vec<usize>,
    heading: Vec<bool>,
    omega: f64,
}

impl Reduction<'_> {
    fn new<'a>(sys: &'a System, y0: &[f64], omega: f64) -> Reduction<'a> {
        let mut idx = Vec::new();
        let mut heading = Vec::new();
        for i in 0..sys.robots.len() {
            let d = sys.descriptor(i);
            let o = sys.offset(i);
            let n = d.coordinates.len() + d.velocities.len();
            for k in 0..n {
                if k < d.coordinates.len() && d.position.contains(&k) {
                    continue;
                }
                idx.push(o + k);
                heading.push(d.heading == Some(k));
            }
        }
        Reduction {
            sys,
            template: y0.to_vec(),
            idx,
            heading,
            omega,
        }
    }

    /// The full state at `psi = 0` for reduced `z`, the platform velocity from zero momentum.
    fn full(&self, z: &[f64]) -> Vec<f64> {
        let mut y = self.template.clone();
        for (&k, &v) in self.idx.iter().zip(z) {
            y[k] = v;
        }
        // the momentum is affine in the platform velocity
        y[2] = 0.0;
        y[3] = 0.0;
        let p0 = self.sys.momentum(0.0, &y);
        y[2] = 1.0;
        let px = self.sys.momentum(0.0, &y);
        y[2] = 0.0;
        y[3] = 1.0;
        let py = self.sys.momentum(0.0, &y);
        let m = [
            [px[0] - p0[0], py[0] - p0[0]],
            [px[1] - p0[1], py[1] - p0[1]],
        ];
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        y[2] = (-p0[0] * m[1][1] + m[0][1] * p0[1]) / det;
        y[3] = (-m[0][0] * p0[1] + m[1][0] * p0[0]) / det;
        y
    }

    fn reduce(&self, y: &[f64], psi: f64) -> Vec<f64> {
        self.idx
            .iter()
            .zip(&self.heading)
            .map(|(&k, &h)| if h { y[k] - psi } else { y[k] })
            .collect()
    }

    /// `F(z, w)`.
    fn rates(&self, z: &[f64], w: &[f64]) -> Vec<f64> {
        let y = self.full(z);
        let mut dy = vec![0.0; y.len()];
        self.sys.rhs_with(0.0, &y, &mut dy, [0.0; 2], w);
        self.idx
            .iter()
            .zip(&self.heading)
            .map(|(&k, &h)| if h { dy[k] - self.omega } else { dy[k] })
            .collect()
    }
}

/// Solves `P = Q + A' P A - A' P B (R + B' P B)^-1 B' P A` by the structured doubling
/// algorithm (quadratic convergence).
fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let rinv = r.clone().try_inverse()?;
    let mut ak = a.clone();
    let mut gk = b * rinv * b.transpose();
    let mut hk = q.clone();
    let id = DMatrix::<f64>::identity(n, n);
    for _ in 0..60 {
        let winv = (&id + &gk * &hk).try_inverse()?;
        let a1 = &ak * &winv * &ak;
        let g1 = &gk + &ak * &winv * &gk * ak.transpose();
        let h1 = &hk + ak.transpose() * &hk * &winv * &ak;
        let change = (&h1 - &hk).norm();
        let size = h1.norm();
        ak = a1;
        gk = (&g1 + g1.transpose()) * 0.5;
        hk = (&h1 + h1.transpose()) * 0.5;
        if !size.is_finite() {
            return None;
        }
        if change <= 1e-13 * size {
            return Some(hk);
        }
    }
    None
}

impl TurnLqr {
    /// Designs the law around the steady turn that `y0` starts on, at rate `omega`, with the
    /// passive robot's heading target `offset + omega t`; `heading_weight` weighs its heading
    /// error against the other reduced states (weight 1) and `input_weight` the joint
    /// accelerations.
    pub fn design(
        sys: &System,
        y0: &[f64],
        passive: usize,
        omega: f64,
        offset: f64,
        heading_weight: f64,
        input_weight: f64,
    ) -> Result<TurnLqr, LqrError> {
        if !matches!(sys.platform, Platform::Free { .. }) {
            return Err(LqrError::NotFree);
        }
        let red = Reduction::new(sys, y0, omega);
        let names = sys.state_names();
        let z_star = red.reduce(y0, 0.0);
        let m = sys.inputs().len();
        let n = z_star.len();
        let zero = vec![0.0; m];
        // the steady turn: F(z*, 0) = 0 relative to the rates it is made of
        let f0 = red.rates(&z_star, &zero);
        let y_star = red.full(&z_star);
        let mut dy = vec![0.0; y_star.len()];
        sys.rhs_with(0.0, &y_star, &mut dy, [0.0; 2], &zero);
        let scale = dy.iter().fold(omega.abs(), |s, v| s.max(v.abs())).max(1.0);
        check_steady(&red, &names, &f0, omega, scale)?;
        // the symmetry the reduction relies on: turning every robot (headings, positions
        // about the origin) and the platform velocity leaves the reduced rates unchanged
        check_symmetric(sys, &red, &names, &y_star, &dy, scale)?;
        // A and B by central differences
        let (a, b) = jacobians(&red, &z_star, m);
        // the controllable subspace (Kalman)
        let Controllable {
            t_basis,
            rank,
            n_basis,
        } = controllable(&a, &b);
        let a_full = a.clone();
        let b_full = b.clone();
        let a = t_basis.transpose() * &a_full * &t_basis;
        let b = t_basis.transpose() * &b_full;
        let n_full = n;
        let n = rank;
        // zero-order hold
        let mut aug = DMatrix::<f64>::zeros(n + m, n + m);
        aug.view_mut((0, 0), (n, n)).copy_from(&(&a * DESIGN_DT));
        aug.view_mut((0, n), (n, m)).copy_from(&(&b * DESIGN_DT));
        let e = aug.exp();
        let ad = e.view((0, 0), (n, n)).into_owned();
        let bd = e.view((0, n), (n, m)).into_owned();
        let mut q = DMatrix::<f64>::identity(n_full, n_full) * DESIGN_DT;
        let ph = sys.offset(passive)
            + sys
                .descriptor(passive)
                .heading
                .expect("the passive robot has a heading");
        let hk = red
            .idx
            .iter()
            .position(|&k| k == ph)
            .expect("headings are kept");
        q[(hk, hk)] = heading_weight * DESIGN_DT;
        let q = t_basis.transpose() * q * &t_basis;
        let r = DMatrix::<f64>::identity(m, m) * (input_weight * DESIGN_DT);
        let p = dare(&ad, &bd, &q, &r).ok_or(LqrError::Riccati { iterations: 60 })?;
        let btp = bd.transpose() * &p;
        let gain_c = (&r + &btp * &bd)
            .try_inverse()
            .ok_or(LqrError::Riccati { iterations: 60 })?
            * btp
            * &ad;
        // the continuous loop it gives, on the controllable subspace
        let closed = &a - &b * &gain_c;
        let uncontrollable = n_full - rank;
        // The reference on the family of steady turns: the directions N that no joint reaches
        // keep their coordinates eta = N' dz (to first order), and with eta != 0 the loop would
        // settle where A_c xi + T' A N eta = 0 with a heading error. So the reference is moved
        // to the steady turn with the same eta and no heading error: xi_ref = L eta, from
        // [A_c; e_h' T] xi_ref = -[T' A N; e_h' N] eta (least squares). The law
        // w = -K_c (xi - xi_ref) = -K_c (T' - L N') dz.
        let gain = if let (true, Some(n_basis)) = (uncontrollable > 0, &n_basis) {
            let mut lhs = DMatrix::<f64>::zeros(rank + 1, rank);
            lhs.view_mut((0, 0), (rank, rank)).copy_from(&a);
            lhs.row_mut(rank).copy_from(&t_basis.row(hk));
            let mut rhs = DMatrix::<f64>::zeros(rank + 1, uncontrollable);
            rhs.view_mut((0, 0), (rank, uncontrollable))
                .copy_from(&(-(t_basis.transpose() * &a_full * n_basis)));
            rhs.row_mut(rank).copy_from(&(-n_basis.row(hk)));
            let l = lhs
                .svd(true, true)
                .solve(&rhs, 1e-12)
                .map_err(|_| LqrError::Riccati { iterations: 60 })?;
            &gain_c * (t_basis.transpose() - l * n_basis.transpose())
        } else {
            &gain_c * t_basis.transpose()
        };
        let slowest = closed
            .complex_eigenvalues()
            .iter()
            .map(|l| l.re)
            .fold(f64::NEG_INFINITY, f64::max);
        if slowest.is_nan() || slowest >= 0.0 {
            return Err(LqrError::Unstable { growth: slowest });
        }
        let theta0 = y0[ph];
        Ok(TurnLqr {
            omega,
            delta: offset - theta0,
            idx: red.idx,
            heading: red.heading,
            z_star,
            gain,
            slowest,
            uncontrollable,
        })
    }

    /// How many states the reduced system has.
    pub fn reduced_states(&self) -> usize {
        self.idx.len()
    }

    /// The joint accelerations `w = -K (z - z*)` at `t`, state `y` (before the joints' box).
    pub fn command(&self, t: f64, y: &[f64], w: &mut [f64]) {
        self.command_steered(t, y, None, w)
    }

    /// [`TurnLqr::command`] with the heading at state index `steer.0` referred to
    /// `omega t + delta + steer.1` instead: a small modulation of one robot's heading
    /// reference (the circle waypoints of `crate::control::school`).
    pub fn command_steered(&self, t: f64, y: &[f64], steer: Option<(usize, f64)>, w: &mut [f64]) {
        let psi = self.omega * t + self.delta;
        let dz = DVector::from_iterator(
            self.idx.len(),
            self.idx
                .iter()
                .zip(&self.heading)
                .zip(&self.z_star)
                .map(|((&k, &h), zs)| {
                    let extra = match steer {
                        Some((ks, phi)) if ks == k => phi,
                        _ => 0.0,
                    };
                    (if h { y[k] - psi - extra } else { y[k] }) - zs
                }),
        );
        let u = -(&self.gain * dz);
        for (wj, uj) in w.iter_mut().zip(u.iter()) {
            *wj = *uj;
        }
    }
}

/// A steady turn of a whole mixed school (`controller.start = "steady_turn"` with
/// `kind = "school"`): every robot's forward speed and the two active robots' headings.
#[derive(Debug, Clone, PartialEq)]
pub struct SteadySchool {
    /// Per robot: the forward speed of its turn at `omega` (joint rate 0) [m/s].
    pub speed: Vec<f64>,
    /// Per robot: its heading, the active robots' turned so that the momenta cancel \[rad\].
    pub heading: Vec<f64>,
}

/// Puts every robot of `sys` (at its initial joint angle and heading) on a turn at `omega`
/// about its own instantaneous centre, the speed from the generated turn kernel, and turns the
/// two robots other than `passive` so that the robots' linear momenta (generated coupling
/// kernels, at rest platform) sum to zero: a triangle of the three momenta. The platform then
/// stays at rest (module docs).
pub fn steady_school(
    sys: &System,
    passive: usize,
    omega: f64,
) -> Result<SteadySchool, SteadyError> {
    if !(omega.is_finite() && omega != 0.0) {
        return Err(SteadyError::NoRate { omega });
    }
    let n = sys.robots.len();
    if n != 3 {
        return Err(SteadyError::NotThree { robots: n });
    }
    let y0 = sys.initial_state();
    let mut speed = vec![0.0; n];
    let mut heading = vec![0.0; n];
    let mut p = vec![[0.0; 2]; n];
    for i in 0..n {
        let d = sys.descriptor(i);
        let (Some(c), Some(h)) = (d.control, d.heading) else {
            return Err(SteadyError::NoControl {
                robot: i,
                model: d.name,
            });
        };
        let s = sys.robot_state(0.0, &y0, i);
        let alpha = s.q()[c.joint];
        let unit = s.with_u(c.joint_velocity, 0.0).with_u(c.speed, 1.0);
        let r = &sys.robots[i];
        let Some(turn) = r.model.turn(&r.params, unit.q(), unit.u()) else {
            return Err(SteadyError::NoTurnKernel {
                robot: i,
                model: d.name,
            });
        };
        let kappa = turn.rate;
        if !(kappa.is_finite() && kappa.abs() > 1e-9) {
            return Err(SteadyError::Straight {
                robot: i,
                kappa,
                alpha,
            });
        }
        speed[i] = omega / kappa;
        heading[i] = s.q()[h];
        let st = s.with_u(c.joint_velocity, 0.0).with_u(c.speed, speed[i]);
        p[i] = sys.coupling(&st, i, [0.0, 0.0]).momentum;
    }
    let act: Vec<usize> = (0..n).filter(|&i| i != passive).collect();
    let norm = |v: [f64; 2]| v[0].hypot(v[1]);
    let (n0, n1, n2) = (norm(p[passive]), norm(p[act[0]]), norm(p[act[1]]));
    if !(n0 <= n1 + n2 && n1 <= n0 + n2 && n2 <= n0 + n1) || n0 == 0.0 {
        return Err(SteadyError::NoTriangle { n0, n1, n2 });
    }
    let towards = (-p[passive][1]).atan2(-p[passive][0]);
    let g1 = ((n0 * n0 + n1 * n1 - n2 * n2) / (2.0 * n0 * n1))
        .clamp(-1.0, 1.0)
        .acos();
    let g2 = ((n0 * n0 + n2 * n2 - n1 * n1) / (2.0 * n0 * n2))
        .clamp(-1.0, 1.0)
        .acos();
    for (k, g) in [(act[0], g1), (act[1], -g2)] {
        heading[k] += towards + g - p[k][1].atan2(p[k][0]);
    }
    Ok(SteadySchool { speed, heading })
}

/// The steady turn: the reduced rates `f0` at it vanish, relative to `scale` (the largest
/// rate it is made of), within [`STEADY_TOL`].
fn check_steady(
    red: &Reduction,
    names: &[String],
    f0: &[f64],
    omega: f64,
    scale: f64,
) -> Result<(), LqrError> {
    if let Some((k, r)) = f0
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
    {
        if r.abs() > STEADY_TOL * scale {
            return Err(LqrError::NotSteady {
                omega,
                name: names[red.idx[k]].clone(),
                residual: r / scale,
                tol: STEADY_TOL,
            });
        }
    }
    Ok(())
}

/// The symmetry [`Reduction`] relies on: turning every robot (headings, positions about the
/// origin) and the platform velocity by 0.3 rad leaves the reduced rates `dy` at `y_star`
/// unchanged.
fn check_symmetric(
    sys: &System,
    red: &Reduction,
    names: &[String],
    y_star: &[f64],
    dy: &[f64],
    scale: f64,
) -> Result<(), LqrError> {
    let zero = vec![0.0; sys.inputs().len()];
    let turn = 0.3_f64;
    let (s, c) = turn.sin_cos();
    let mut yr = y_star.to_vec();
    for i in 0..sys.robots.len() {
        let d = sys.descriptor(i);
        let o = sys.offset(i);
        let [px, py] = d.position;
        let (x, y) = (yr[o + px], yr[o + py]);
        yr[o + px] = c * x - s * y;
        yr[o + py] = s * x + c * y;
        if let Some(h) = d.heading {
            yr[o + h] += turn;
        }
    }
    let (vx, vy) = (yr[2], yr[3]);
    yr[2] = c * vx - s * vy;
    yr[3] = s * vx + c * vy;
    let mut dyr = vec![0.0; yr.len()];
    sys.rhs_with(0.0, &yr, &mut dyr, [0.0; 2], &zero);
    for (&k, _) in red.idx.iter().zip(&red.heading) {
        let diff = (dyr[k] - dy[k]).abs();
        if diff > 1e-9 * scale {
            return Err(LqrError::NotSymmetric {
                name: names[k].clone(),
                diff,
            });
        }
    }
    Ok(())
}

/// `A = dF/dz` and `B = dF/dw` of the reduced rates at `(z_star, 0)` by central differences
/// (steps `1e-6 (1 + |z_j|)` and `1e-6`).
fn jacobians(red: &Reduction, z_star: &[f64], m: usize) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = z_star.len();
    let zero = vec![0.0; m];
    let mut a = DMatrix::<f64>::zeros(n, n);
    for j in 0..n {
        let e = 1e-6 * (1.0 + z_star[j].abs());
        let (mut zp, mut zm) = (z_star.to_vec(), z_star.to_vec());
        zp[j] += e;
        zm[j] -= e;
        let (fp, fm) = (red.rates(&zp, &zero), red.rates(&zm, &zero));
        for i in 0..n {
            a[(i, j)] = (fp[i] - fm[i]) / (2.0 * e);
        }
    }
    let mut b = DMatrix::<f64>::zeros(n, m);
    for j in 0..m {
        let e = 1e-6;
        let (mut wp, mut wm) = (zero.clone(), zero.clone());
        wp[j] = e;
        wm[j] = -e;
        let (fp, fm) = (red.rates(z_star, &wp), red.rates(z_star, &wm));
        for i in 0..n {
            b[(i, j)] = (fp[i] - fm[i]) / (2.0 * e);
        }
    }
    (a, b)
}

/// [`TurnLqr::design`]'s controllable subspace: orthonormal bases of it and of the rest.
struct Controllable {
    t_basis: DMatrix<f64>,
    rank: usize,
    /// The directions no joint reaches (left singular vectors past `rank`), if any.
    n_basis: Option<DMatrix<f64>>,
}

/// The controllable subspace of `(A, B)` (Kalman).
fn controllable(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Controllable {
    let n = a.nrows();
    let m = b.ncols();
    // the controllable subspace (Kalman): its orthonormal basis T, from the SVD of
    // [B, AB, ..., A^(n-1) B], each block scaled to unit size so that no power dominates
    let mut blocks = Vec::with_capacity(n * m);
    let mut blk = b.clone();
    for _ in 0..n {
        let s = blk.norm();
        if s > 0.0 {
            blk /= s;
        }
        blocks.extend(blk.column_iter().map(|c| c.into_owned()));
        blk = a * blk;
    }
    let svd = DMatrix::from_columns(&blocks).svd(true, false);
    let sv = &svd.singular_values;
    let top = sv.iter().fold(0.0_f64, |s, v| s.max(*v));
    let mut order: Vec<usize> = (0..sv.len()).collect();
    order.sort_by(|i, j| sv[*j].total_cmp(&sv[*i]));
    let rank = order
        .iter()
        .filter(|&&k| sv[k] > CONTROLLABLE_TOL * top)
        .count();
    let u = svd.u.expect("asked for U");
    let t_basis = DMatrix::from_columns(
        &order[..rank]
            .iter()
            .map(|&k| u.column(k).into_owned())
            .collect::<Vec<_>>(),
    );
    let rest: Vec<_> = order[rank..]
        .iter()
        .map(|&k| u.column(k).into_owned())
        .collect();
    let n_basis = (!rest.is_empty()).then(|| DMatrix::from_columns(&rest));
    Controllable {
        t_basis,
        rank,
        n_basis,
    }
}

#[cfg(test)]
mod tests {
    use super::dare;
    use nalgebra::DMatrix;

    /// The scalar case has a closed form: `a = 2, b = q = r = 1` gives
    /// `P = 1 + 4P - 4P^2/(1 + P)`, i.e. `P^2 - 4P - 1 = 0`, `P = 2 + sqrt(5)`.
    #[test]
    fn the_doubling_algorithm_solves_the_scalar_riccati_equation() {
        let one = DMatrix::from_element(1, 1, 1.0);
        let p = dare(&DMatrix::from_element(1, 1, 2.0), &one, &one, &one).expect("converges");
        assert!(
            (p[(0, 0)] - (2.0 + 5f64.sqrt())).abs() < 1e-12,
            "{}",
            p[(0, 0)]
        );
    }

    /// An unstable, coupled 3-state system: the solution satisfies the equation to rounding and
    /// its gain makes the loop stable (every closed-loop eigenvalue inside the unit circle).
    #[test]
    fn the_doubling_algorithm_satisfies_the_equation_and_stabilizes() {
        let a = DMatrix::from_row_slice(3, 3, &[1.1, 0.2, 0.0, 0.0, 0.9, 0.3, 0.1, 0.0, 1.05]);
        let b = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, 1.0]);
        let q = DMatrix::<f64>::identity(3, 3);
        let r = DMatrix::from_element(1, 1, 0.5);
        let p = dare(&a, &b, &q, &r).expect("converges");
        let btp = b.transpose() * &p;
        let s = (&r + &btp * &b).try_inverse().expect("invertible");
        let rhs = &q + a.transpose() * &p * &a - a.transpose() * &p * &b * &s * &btp * &a;
        assert!(
            (&rhs - &p).norm() < 1e-10 * p.norm(),
            "residual {}",
            (&rhs - &p).norm()
        );
        let k = s * btp * &a;
        let worst = (&a - &b * k)
            .complex_eigenvalues()
            .iter()
            .map(|l| l.norm())
            .fold(0.0, f64::max);
        assert!(worst < 1.0, "closed-loop spectral radius {worst}");
    }
}
