//! An independent oracle for a chain of rigid links, each with a no-slip wheel at its midpoint,
//! on a translating platform: full-coordinate dynamics with Lagrange multipliers, written here
//! from the link kinematics with nalgebra. It uses no generated kernel and no model file.
//!
//! Coordinates `q = (X, Y, then per robot x, y, theta, a_1 .. a_{n-1})`: the platform's inertial
//! position and each robot's pose relative to it, `(x, y)` the first link's midpoint, link `i`
//! pointing along `phi_i = theta + a_1 + ... + a_i`. Each step solves
//! `[M -A^T; A 0] [qddot; lambda] = [Q - b; -Adot qdot (+ prescribed a_jddot)]`, with `b` the
//! velocity-product terms. Link midpoints are sums `sum_l c_l e(phi_l)` of unit vectors, so their
//! Jacobians and the velocity-product accelerations `-sum_l c_l phidot_l^2 e(phi_l)` are exact.
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector};

/// One link: mass, length, inertia about its midpoint.
#[derive(Clone, Copy, Debug)]
pub struct CLink {
    pub m: f64,
    pub l: f64,
    pub j: f64,
}

/// A joint: spring `k`, damping `c`, or prescribed `a cos(w t + phi)`.
#[derive(Clone, Copy, Debug)]
pub enum CJoint {
    Spring { k: f64, c: f64 },
    Prescribed(f64, f64, f64),
}

#[derive(Clone, Debug)]
pub struct CRobot {
    pub links: Vec<CLink>,
    /// One per joint (links - 1).
    pub joints: Vec<CJoint>,
}

#[derive(Clone, Debug)]
pub struct Chain {
    pub robots: Vec<CRobot>,
    /// None: platform held fixed; Some(M): free with mass M.
    pub platform_mass: Option<f64>,
}

fn e(a: f64) -> [f64; 2] {
    [a.cos(), a.sin()]
}
fn ep(a: f64) -> [f64; 2] {
    [-a.sin(), a.cos()]
}

impl Chain {
    pub fn n(&self) -> usize {
        2 + self.robots.iter().map(|r| 2 + r.links.len()).sum::<usize>()
    }

    fn offset(&self, r: usize) -> usize {
        2 + self.robots[..r]
            .iter()
            .map(|r| 2 + r.links.len())
            .sum::<usize>()
    }

    /// qddot from (t, q, qdot).
    pub fn accel(&self, t: f64, q: &[f64], qd: &[f64]) -> Vec<f64> {
        let n = self.n();
        let mut mm = DMatrix::<f64>::zeros(n, n);
        let mut f = DVector::<f64>::zeros(n);
        let mut rows: Vec<(DVector<f64>, f64)> = Vec::new();
        if let Some(m) = self.platform_mass {
            mm[(0, 0)] += m;
            mm[(1, 1)] += m;
        } else {
            for k in 0..2 {
                let mut a = DVector::zeros(n);
                a[k] = 1.0;
                rows.push((a, 0.0));
            }
        }
        for (ri, r) in self.robots.iter().enumerate() {
            let o = self.offset(ri);
            let nl = r.links.len();
            // absolute angles and rates; dphi_i/dq: theta and a_1..a_i
            let mut phi = vec![0.0; nl];
            let mut phid = vec![0.0; nl];
            for i in 0..nl {
                phi[i] = q[o + 2] + (1..=i).map(|j| q[o + 2 + j]).sum::<f64>();
                phid[i] = qd[o + 2] + (1..=i).map(|j| qd[o + 2 + j]).sum::<f64>();
            }
            let angle_cols = |i: usize| (0..=i).map(move |j| o + 2 + j);
            // midpoint of link i relative to the platform: (x, y) + sum of terms c e(phi_l)
            // terms: (link l, coefficient) for l < i: l0/2 for l = 0, l_l for 0 < l < i; then l_i/2
            let terms = |i: usize| -> Vec<(usize, f64)> {
                if i == 0 {
                    return Vec::new();
                }
                let mut v = vec![(0, r.links[0].l / 2.0)];
                for l in 1..i {
                    v.push((l, r.links[l].l));
                }
                v.push((i, r.links[i].l / 2.0));
                v
            };
            for i in 0..nl {
                let lk = r.links[i];
                // Jacobian of the inertial midpoint velocity (2 x n), and the bias acceleration
                let mut jp = DMatrix::<f64>::zeros(2, n);
                jp[(0, 0)] = 1.0;
                jp[(1, 1)] = 1.0;
                jp[(0, o)] = 1.0;
                jp[(1, o + 1)] = 1.0;
                let mut bias = [0.0; 2];
                for (l, c) in terms(i) {
                    let d = ep(phi[l]);
                    for col in angle_cols(l) {
                        jp[(0, col)] += c * d[0];
                        jp[(1, col)] += c * d[1];
                    }
                    let u = e(phi[l]);
                    bias[0] -= c * phid[l] * phid[l] * u[0];
                    bias[1] -= c * phid[l] * phid[l] * u[1];
                }
                // M += m Jp^T Jp + J Jw^T Jw; f -= m Jp^T bias
                mm += lk.m * jp.transpose() * &jp;
                for a in angle_cols(i) {
                    for b in angle_cols(i) {
                        mm[(a, b)] += lk.j;
                    }
                }
                for col in 0..n {
                    f[col] -= lk.m * (jp[(0, col)] * bias[0] + jp[(1, col)] * bias[1]);
                }
                // the wheel: n . (relative midpoint velocity) = 0, n = e_perp(phi_i)
                let nv = ep(phi[i]);
                let mut a = DVector::zeros(n);
                for col in 2..n {
                    a[col] = nv[0] * jp[(0, col)] + nv[1] * jp[(1, col)];
                }
                // d/dt (n . v_rel) = n . a_rel + ndot . v_rel, with ndot = -phidot e(phi)
                let vrel: [f64; 2] = {
                    let mut v = [qd[o], qd[o + 1]];
                    for (l, c) in terms(i) {
                        let d = ep(phi[l]);
                        v[0] += c * phid[l] * d[0];
                        v[1] += c * phid[l] * d[1];
                    }
                    v
                };
                let ui = e(phi[i]);
                let adot_qd = nv[0] * bias[0] + nv[1] * bias[1]
                    - phid[i] * (ui[0] * vrel[0] + ui[1] * vrel[1]);
                rows.push((a, -adot_qd));
            }
            for (j, jt) in r.joints.iter().enumerate() {
                let col = o + 3 + j;
                match *jt {
                    CJoint::Spring { k, c } => f[col] += -k * q[col] - c * qd[col],
                    CJoint::Prescribed(a, w, p) => {
                        let mut row = DVector::zeros(n);
                        row[col] = 1.0;
                        rows.push((row, -a * w * w * (w * t + p).cos()));
                    }
                }
            }
        }
        let m = rows.len();
        let mut big = DMatrix::<f64>::zeros(n + m, n + m);
        let mut rhs = DVector::<f64>::zeros(n + m);
        big.view_mut((0, 0), (n, n)).copy_from(&mm);
        rhs.rows_mut(0, n).copy_from(&f);
        for (k, (a, b)) in rows.iter().enumerate() {
            for c in 0..n {
                big[(n + k, c)] = a[c];
                big[(c, n + k)] = -a[c];
            }
            rhs[n + k] = *b;
        }
        let sol = big.lu().solve(&rhs).expect("regular multiplier system");
        sol.rows(0, n).iter().copied().collect()
    }

    /// Classical RK4 with step `h`; returns `(t, q, qdot)` every `every` steps (and at 0).
    pub fn simulate(
        &self,
        q0: Vec<f64>,
        qd0: Vec<f64>,
        t_end: f64,
        h: f64,
        every: usize,
    ) -> Vec<(f64, Vec<f64>, Vec<f64>)> {
        let n = self.n();
        let steps = (t_end / h).round() as usize;
        let (mut q, mut qd) = (q0, qd0);
        let mut out = vec![(0.0, q.clone(), qd.clone())];
        let add = |a: &[f64], b: &[f64], s: f64| -> Vec<f64> {
            a.iter().zip(b).map(|(x, y)| x + s * y).collect()
        };
        for k in 0..steps {
            let t = k as f64 * h;
            let a1 = self.accel(t, &q, &qd);
            let (q2, v2) = (add(&q, &qd, h / 2.0), add(&qd, &a1, h / 2.0));
            let a2 = self.accel(t + h / 2.0, &q2, &v2);
            let (q3, v3) = (add(&q, &v2, h / 2.0), add(&qd, &a2, h / 2.0));
            let a3 = self.accel(t + h / 2.0, &q3, &v3);
            let (q4, v4) = (add(&q, &v3, h), add(&qd, &a3, h));
            let a4 = self.accel(t + h, &q4, &v4);
            for i in 0..n {
                q[i] += h / 6.0 * (qd[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
                qd[i] += h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
            }
            if (k + 1) % every == 0 {
                out.push(((k + 1) as f64 * h, q.clone(), qd.clone()));
            }
        }
        out
    }
}
