//! A real platform's limits: bounded acceleration, speed and travel.
//!
//! The controller's wish `a_des` is made admissible by a small convex program in the plane of
//! the platform acceleration `a`:
//!
//! * `|a| <= max_acceleration` (the actuators);
//! * speed: the control barrier `h = v_max^2 - |V|^2 >= 0` with `dh/dt >= -k h`, i.e.
//!   `V . a <= k (v_max^2 - |V|^2) / 2`: the speed approaches `v_max` at most exponentially and
//!   never crosses it (in continuous time);
//! * workspace, per axis and side: the braking barrier `h = d - v^2 / (2 b) >= 0` (`d` the
//!   distance to the wall, `v > 0` the speed towards it, `b = BRAKE * max_acceleration`) with
//!   `dh/dt >= -gamma h`, i.e. `a_toward <= b (gamma h - v) / v`: the platform can always stop
//!   before the wall with deceleration `b`. `BRAKE = 0.6 < 1/sqrt 2`, so braking on both axes
//!   at once stays inside the acceleration disk, and braking also lowers the speed: the three
//!   kinds of constraint are compatible on the boundary of the admissible states.
//!
//! Under a zero-order hold of period `dt` (`controller.period`), a command held from the
//! state `V` gives `|V + a dt|^2 = |V|^2 + 2 dt V . a + dt^2 |a|^2`, so the speed at the
//! period's end stays within `v_max` if `V . a <= (v_max^2 - |V|^2) / (2 dt) - dt |a|^2 / 2`
//! (the speed is a convex function of the time within a period, so its end bounds it). With
//! `|a| <= max_acceleration` and `k dt <= 1` this follows from
//! `V . a <= k (v_max^2 - |V|^2) / 2 - dt max_acceleration^2 / 2`, which the barrier then uses:
//! the speed settles `dt max_acceleration^2 / (2 k v_max)` below `v_max` (0.025 m/s for
//! 20 m/s^2, 5 m/s and 10 ms) and never crosses it at a period's end, hence never.
//!
//! The workspace barrier under a hold: a command `a >= 0` towards the wall, held for `dt`
//! from distance `d` and speed `s >= 0`, leaves
//! `h(dt) = h - s dt (1 + a / b) - a dt^2 / 2 - a^2 dt^2 / (2 b)` (while the platform still
//! moves towards the wall). With `a^2 <= max_acceleration a`, `h(dt) >= (1 - gamma dt) h` holds
//! if `a <= (gamma h - s) / (s / b + dt (1 + max_acceleration / b) / 2)`, which stays finite at
//! `s = 0` (where the continuous barrier allows anything). For a gentle braking command
//! (`-b < a < 0`) the dropped term `a^2 dt^2 / (2 b) <= b dt^2 / 2` per period would let `h`
//! settle `b dt / (2 gamma)` below 0, so the wall is moved in by that much (0.03 m for
//! 20 m/s^2 and 10 ms). A platform moving away (`s < 0`) is treated as at rest.
//!
//! A law names its primary task as one linear equation `g . a = w` (the heading's, for the
//! heading laws). If the line meets the admissible set, the command is the point of the line
//! closest to `a_des` (the primary task stays exact, the secondary tasks give way); otherwise
//! the command is the admissible point with the least primary-task residual, and the step
//! counts as saturated. Without a primary task, `a_des` is projected onto the admissible set.

/// The limits of a driven platform (from `[platform]`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Limits {
    /// Largest |acceleration| [m/s^2].
    pub max_acceleration: Option<f64>,
    /// Largest |velocity| [m/s].
    pub max_speed: Option<f64>,
    /// Half-widths of the rectangle the platform's centre must stay in, around `centre` \[m\].
    pub half_workspace: Option<[f64; 2]>,
    /// Centre of the workspace (the platform's start) \[m\].
    pub centre: [f64; 2],
    /// Width and depth of the platform \[m\], centred on its origin: every drawn point of every
    /// robot must stay on it (the driver stops a run when one leaves it).
    pub size: Option<[f64; 2]>,
    /// The controller's period \[s\] when its command is held between periods (zero-order
    /// hold): the speed barrier then keeps the speed at the period's end, not only its rate at
    /// the start (see `Limits::half_planes`).
    pub period: Option<f64>,
}

/// Braking deceleration used by the workspace barrier, as a fraction of `max_acceleration`.
pub const BRAKE: f64 = 0.6;
/// Rate of the workspace barrier [1/s].
pub const GAMMA: f64 = 2.0;

/// What the limits did to one command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limited {
    pub accel: [f64; 2],
    /// The primary task could not be met within the limits.
    pub saturated: bool,
}

impl Limits {
    pub fn any(&self) -> bool {
        self.max_acceleration.is_some() || self.max_speed.is_some() || self.half_workspace.is_some()
    }

    /// The half-planes `g . a <= h` of the speed and workspace barriers at platform position
    /// `x`, velocity `v`.
    fn half_planes(&self, x: [f64; 2], v: [f64; 2]) -> Vec<([f64; 2], f64)> {
        let mut hp = Vec::new();
        if let Some(vmax) = self.max_speed {
            let k = match self.max_acceleration {
                Some(a) => 2.0 * a / vmax,
                None => 2.0,
            };
            let v2 = v[0] * v[0] + v[1] * v[1];
            if v2 > 0.0 {
                let h = vmax * vmax - v2;
                let bound = match (self.period, self.max_acceleration) {
                    // held commands: the speed at the period's end (module docs)
                    (Some(dt), Some(a)) => (0.5 * k * h).min(0.5 * h / dt) - 0.5 * dt * a * a,
                    _ => 0.5 * k * h,
                };
                hp.push((v, bound));
            }
        }
        if let (Some(half), Some(amax)) = (self.half_workspace, self.max_acceleration) {
            let b = BRAKE * amax;
            for axis in 0..2 {
                for side in [1.0, -1.0] {
                    // distance to the wall on this side, speed towards it
                    let d = half[axis] - side * (x[axis] - self.centre[axis]);
                    let s = side * v[axis];
                    let mut g = [0.0; 2];
                    g[axis] = side;
                    match self.period {
                        // held commands: the barrier at the period's end (module docs)
                        Some(dt) => {
                            let s = s.max(0.0);
                            let h = d - s * s / (2.0 * b) - 0.5 * b * dt / GAMMA;
                            let den = s / b + 0.5 * dt * (1.0 + amax / b);
                            hp.push((g, (GAMMA * h - s) / den));
                        }
                        None => {
                            if s <= 0.0 {
                                continue;
                            }
                            let h = d - s * s / (2.0 * b);
                            hp.push((g, b * (GAMMA * h - s) / s));
                        }
                    }
                }
            }
        }
        hp
    }

    /// The admissible command closest to `want`, keeping `g . a = w` exact where the limits
    /// allow (`primary = Some((g, w))`). The result is continuous in its inputs (the exact
    /// disk, no polygon), which the adaptive integrator needs.
    pub fn apply(
        &self,
        want: [f64; 2],
        primary: Option<([f64; 2], f64)>,
        x: [f64; 2],
        v: [f64; 2],
    ) -> Limited {
        if !self.any() {
            return Limited {
                accel: want,
                saturated: false,
            };
        }
        let mut hp = self.half_planes(x, v);
        // a state outside a barrier (which the barriers never cause) must not leave nothing:
        // drop the last constraints until the set is not empty
        let r = self.max_acceleration.unwrap_or(UNBOUNDED);
        while !hp.is_empty() && support(r, &hp, [1.0, 0.0], want).is_none() {
            hp.pop();
        }
        if let Some((g, w)) = primary {
            let g2 = g[0] * g[0] + g[1] * g[1];
            if g2 > 0.0 {
                // the line a = a0 + s n
                let a0 = [w * g[0] / g2, w * g[1] / g2];
                let gn = g2.sqrt();
                let n = [-g[1] / gn, g[0] / gn];
                let r2 = r * r - (a0[0] * a0[0] + a0[1] * a0[1]);
                let (mut lo, mut hi) = if r2 < 0.0 {
                    (1.0, 0.0)
                } else {
                    (-r2.sqrt(), r2.sqrt())
                };
                for (gh, h) in &hp {
                    let gn_ = gh[0] * n[0] + gh[1] * n[1];
                    let rest = h - (gh[0] * a0[0] + gh[1] * a0[1]);
                    if gn_.abs() < 1e-14 {
                        if rest < 0.0 {
                            lo = 1.0;
                            hi = 0.0;
                        }
                    } else if gn_ > 0.0 {
                        hi = hi.min(rest / gn_);
                    } else {
                        lo = lo.max(rest / gn_);
                    }
                }
                if lo <= hi {
                    let s_want = (want[0] - a0[0]) * n[0] + (want[1] - a0[1]) * n[1];
                    let s = s_want.clamp(lo, hi);
                    return Limited {
                        accel: [a0[0] + s * n[0], a0[1] + s * n[1]],
                        saturated: false,
                    };
                }
                // out of reach: the admissible point that goes furthest towards it
                // the line misses the set: the least primary residual, and among near-equal
                // residuals the point nearest `want` (a strictly convex program, so the
                // command moves continuously: a linear one would jump between the ends of an
                // edge that turns through the perpendicular of `g`)
                let mu = MU * g2;
                return Limited {
                    accel: least(r, &hp, g, w, mu, want).unwrap_or([0.0, 0.0]),
                    saturated: true,
                };
            }
        }
        if feasible(r, &hp, want, 0.0) {
            return Limited {
                accel: want,
                saturated: false,
            };
        }
        Limited {
            accel: project(r, &hp, want).unwrap_or([0.0, 0.0]),
            saturated: true,
        }
    }
}

/// The radius standing in for "no acceleration limit" [m/s^2].
const UNBOUNDED: f64 = 1e9;

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// Is `a` in the disk of radius `r` and every half-plane (to a relative slack)?
fn feasible(r: f64, hp: &[([f64; 2], f64)], a: [f64; 2], slack: f64) -> bool {
    let tol = slack * r.max(1.0);
    dot(a, a).sqrt() <= r + tol
        && hp
            .iter()
            .all(|(g, h)| dot(*g, a) <= h + tol * dot(*g, *g).sqrt())
}

/// The candidate points of the admissible set's boundary: the disk's points where each
/// half-plane's line crosses it, and the lines' pairwise crossings inside the disk.
fn vertices(r: f64, hp: &[([f64; 2], f64)]) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    for (g, h) in hp {
        let g2 = dot(*g, *g);
        if g2 == 0.0 {
            continue;
        }
        let foot = [h * g[0] / g2, h * g[1] / g2];
        let d2 = r * r - dot(foot, foot);
        if d2 >= 0.0 {
            let gn = g2.sqrt();
            let n = [-g[1] / gn, g[0] / gn];
            let d = d2.sqrt();
            out.push([foot[0] + d * n[0], foot[1] + d * n[1]]);
            out.push([foot[0] - d * n[0], foot[1] - d * n[1]]);
        }
    }
    for i in 0..hp.len() {
        for j in i + 1..hp.len() {
            let ((a, p), (b, q)) = (hp[i], hp[j]);
            let det = a[0] * b[1] - a[1] * b[0];
            if det.abs() > 1e-14 {
                out.push([(p * b[1] - q * a[1]) / det, (a[0] * q - b[0] * p) / det]);
            }
        }
    }
    out
}

/// The admissible point furthest along `dir` (ties: the one nearest `want`), or `None` if the
/// set is empty.
fn support(r: f64, hp: &[([f64; 2], f64)], dir: [f64; 2], want: [f64; 2]) -> Option<[f64; 2]> {
    let dn = dot(dir, dir).sqrt();
    let mut cands = vertices(r, hp);
    if dn > 0.0 {
        cands.push([r * dir[0] / dn, r * dir[1] / dn]);
    }
    let mut best: Option<([f64; 2], f64, f64)> = None;
    for c in cands {
        if !feasible(r, hp, c, 1e-12) {
            continue;
        }
        let (f, dist) = (dot(dir, c), (c[0] - want[0]).hypot(c[1] - want[1]));
        let better = match best {
            None => true,
            Some((_, bf, bd)) => f > bf + 1e-12 * dn * r || (f > bf - 1e-12 * dn * r && dist < bd),
        };
        if better {
            best = Some((c, f, dist));
        }
    }
    best.map(|(c, _, _)| c)
}

/// Weight of the distance to `want` against the primary residual, relative to `|g|^2`.
const MU: f64 = 1e-6;

/// The admissible minimizer of `(g . a - w)^2 + mu |a - want|^2`: the unconstrained one, else
/// the best on each constraint's boundary (each line in closed form, the circle by sampling
/// and refinement) or at their crossings.
fn least(
    r: f64,
    hp: &[([f64; 2], f64)],
    g: [f64; 2],
    w: f64,
    mu: f64,
    want: [f64; 2],
) -> Option<[f64; 2]> {
    let q = |a: [f64; 2]| {
        let e = dot(g, a) - w;
        e * e + mu * ((a[0] - want[0]).powi(2) + (a[1] - want[1]).powi(2))
    };
    let mut cands = vertices(r, hp);
    // unconstrained: (g g^T + mu I) a = g w + mu want
    let m = [
        [g[0] * g[0] + mu, g[0] * g[1]],
        [g[0] * g[1], g[1] * g[1] + mu],
    ];
    let b = [g[0] * w + mu * want[0], g[1] * w + mu * want[1]];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    if det != 0.0 {
        cands.push([
            (b[0] * m[1][1] - m[0][1] * b[1]) / det,
            (m[0][0] * b[1] - m[1][0] * b[0]) / det,
        ]);
    }
    // each line a = p + s d
    for (gh, h) in hp {
        let g2 = dot(*gh, *gh);
        if g2 == 0.0 {
            continue;
        }
        let p = [h * gh[0] / g2, h * gh[1] / g2];
        let gn = g2.sqrt();
        let d = [-gh[1] / gn, gh[0] / gn];
        let gd = dot(g, d);
        let den = gd * gd + mu;
        let s = -((dot(g, p) - w) * gd + mu * dot(d, [p[0] - want[0], p[1] - want[1]])) / den;
        cands.push([p[0] + s * d[0], p[1] + s * d[1]]);
    }
    // the circle: sample, then refine the best by golden sections
    let on = |t: f64| [r * t.cos(), r * t.sin()];
    const N: usize = 90;
    let step = std::f64::consts::TAU / N as f64;
    let vals: Vec<f64> = (0..N).map(|k| q(on(k as f64 * step))).collect();
    for k in 0..N {
        let (prev, next) = (vals[(k + N - 1) % N], vals[(k + 1) % N]);
        if vals[k] <= prev && vals[k] <= next {
            let (mut lo, mut hi) = ((k as f64 - 1.0) * step, (k as f64 + 1.0) * step);
            let phi = 0.5 * (5f64.sqrt() - 1.0);
            for _ in 0..60 {
                let (m1, m2) = (hi - phi * (hi - lo), lo + phi * (hi - lo));
                if q(on(m1)) < q(on(m2)) {
                    hi = m2;
                } else {
                    lo = m1;
                }
            }
            cands.push(on(0.5 * (lo + hi)));
        }
    }
    cands
        .into_iter()
        .filter(|c| feasible(r, hp, *c, 1e-12))
        .min_by(|a, b| q(*a).total_cmp(&q(*b)))
}

/// The admissible point nearest `q` (`q` not admissible): by enumerating the active sets.
fn project(r: f64, hp: &[([f64; 2], f64)], q: [f64; 2]) -> Option<[f64; 2]> {
    let qn = dot(q, q).sqrt();
    let mut cands = vertices(r, hp);
    if qn > r {
        cands.push([r * q[0] / qn, r * q[1] / qn]);
    }
    for (g, h) in hp {
        let g2 = dot(*g, *g);
        if g2 > 0.0 {
            let t = (dot(*g, q) - h) / g2;
            cands.push([q[0] - t * g[0], q[1] - t * g[1]]);
        }
    }
    cands
        .into_iter()
        .filter(|c| feasible(r, hp, *c, 1e-12))
        .min_by(|a, b| {
            let (da, db) = (
                (a[0] - q[0]).hypot(a[1] - q[1]),
                (b[0] - q[0]).hypot(b[1] - q[1]),
            );
            da.total_cmp(&db)
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_primary_task_stays_exact_while_the_limits_allow() {
        let l = Limits {
            max_acceleration: Some(20.0),
            max_speed: Some(5.0),
            half_workspace: Some([10.0, 10.0]),
            centre: [0.0, 0.0],
            size: None,
            period: None,
        };
        let g = [1.0, 2.0];
        let r = l.apply([30.0, 0.0], Some((g, 10.0)), [0.0, 0.0], [1.0, 0.0]);
        assert!(!r.saturated);
        assert!((g[0] * r.accel[0] + g[1] * r.accel[1] - 10.0).abs() < 1e-12);
        assert!(r.accel[0].hypot(r.accel[1]) <= 20.0);
        // unreachable: the line lies outside the disk; the command goes furthest along g, up
        // to the refinement on the circle (the `MU` term is constant there): a golden-section
        // search cannot tell angles apart closer than sqrt(eps q / q'') ~ 1e-8 rad (q ~ 3e3,
        // q'' ~ 5e3 here), i.e. ~2e-7 m/s^2 on the 20 m/s^2 circle
        let r = l.apply([0.0, 0.0], Some((g, 100.0)), [0.0, 0.0], [0.0, 0.0]);
        assert!(r.saturated && (r.accel[0].hypot(r.accel[1]) - 20.0).abs() < 1e-9);
        let gn = g[0].hypot(g[1]);
        assert!((r.accel[0] - 20.0 * g[0] / gn).abs() < 1e-6, "{:?}", r);
        // at the speed limit, moving +x: no acceleration along +x is admissible
        let r = l.apply([5.0, 0.0], None, [0.0, 0.0], [5.0, 0.0]);
        assert!(r.saturated && r.accel[0] <= 1e-12, "{:?}", r);
        // at the braking boundary towards +x: brake at least b
        let b = BRAKE * 20.0;
        let v = 4.0;
        let x = 10.0 - v * v / (2.0 * b);
        let r = l.apply([0.0, 0.0], None, [x, 0.0], [v, 0.0]);
        assert!(r.accel[0] <= -b + 1e-9, "{:?}", r);
    }
}
