//! An independent oracle: full-coordinate dynamics with Lagrange multipliers, written here with
//! nalgebra from the link kinematics. It uses no generated kernel.
//!
//! Coordinates `q = (X, Y, x_1, y_1, theta_1, alpha_1, ...)`: the platform's inertial position
//! and each robot's pose relative to it. Each step solves
//! `[M -A^T; A 0] [qddot; lambda] = [F - bias; -Adot qdot (+ prescribed alphaddot)]`.
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector};

#[derive(Clone, Copy, Debug)]
pub struct OParams {
    pub m_h: f64,
    pub m_t: f64,
    pub l_h: f64,
    pub l_t: f64,
    pub j_h: f64,
    pub j_t: f64,
    pub k: f64,
    pub c: f64,
}

#[derive(Clone, Copy, Debug)]
pub enum OJoint {
    /// alpha = a cos(w t + phi)
    Prescribed(f64, f64, f64),
    Spring,
}

#[derive(Clone, Debug)]
pub struct Oracle {
    pub robots: Vec<(OParams, OJoint)>,
    /// None: platform held fixed; Some(M): free with mass M.
    pub platform_mass: Option<f64>,
}

impl Oracle {
    pub fn n(&self) -> usize {
        2 + 4 * self.robots.len()
    }

    /// qddot from (t, q, qdot).
    pub fn accel(&self, t: f64, q: &[f64], qd: &[f64]) -> Vec<f64> {
        let n = self.n();
        let mut mm = DMatrix::<f64>::zeros(n, n);
        let mut rhs_dyn = DVector::<f64>::zeros(n);
        let mut rows: Vec<(Vec<(usize, f64)>, f64)> = Vec::new(); // (A row, rhs)
        if let Some(m) = self.platform_mass {
            mm[(0, 0)] += m;
            mm[(1, 1)] += m;
        } else {
            rows.push((vec![(0, 1.0)], 0.0));
            rows.push((vec![(1, 1.0)], 0.0));
        }
        for (r, (p, joint)) in self.robots.iter().enumerate() {
            let o = 2 + 4 * r;
            let (x, y, th, al) = (o, o + 1, o + 2, o + 3);
            let (s, c) = q[th].sin_cos();
            let (sa2, ca2) = (q[th] + q[al]).sin_cos();
            let (thd, ald) = (qd[th], qd[al]);
            // tail link: velocity (Xd + xd, Yd + yd)
            let jt: [Vec<(usize, f64)>; 2] = [vec![(0, 1.0), (x, 1.0)], vec![(1, 1.0), (y, 1.0)]];
            // head link midpoint
            let jh: [Vec<(usize, f64)>; 2] = [
                vec![
                    (0, 1.0),
                    (x, 1.0),
                    (th, -p.l_t / 2.0 * s - p.l_h / 2.0 * sa2),
                    (al, -p.l_h / 2.0 * sa2),
                ],
                vec![
                    (1, 1.0),
                    (y, 1.0),
                    (th, p.l_t / 2.0 * c + p.l_h / 2.0 * ca2),
                    (al, p.l_h / 2.0 * ca2),
                ],
            ];
            let jh_dot_qd = [
                -p.l_t / 2.0 * c * thd * thd - p.l_h / 2.0 * ca2 * (thd + ald).powi(2),
                -p.l_t / 2.0 * s * thd * thd - p.l_h / 2.0 * sa2 * (thd + ald).powi(2),
            ];
            for (jac, m) in [(&jt, p.m_t), (&jh, p.m_h)] {
                for row in jac.iter() {
                    for &(a, va) in row {
                        for &(b, vb) in row {
                            mm[(a, b)] += m * va * vb;
                        }
                    }
                }
            }
            for (d, row) in jh.iter().enumerate() {
                for &(a, va) in row {
                    rhs_dyn[a] -= p.m_h * va * jh_dot_qd[d];
                }
            }
            mm[(th, th)] += p.j_t + p.j_h;
            mm[(th, al)] += p.j_h;
            mm[(al, th)] += p.j_h;
            mm[(al, al)] += p.j_h;
            // constraints
            rows.push((vec![(x, -s), (y, c)], -(-c * thd * qd[x] - s * thd * qd[y])));
            rows.push((
                vec![
                    (x, -sa2),
                    (y, ca2),
                    (th, (p.l_h + p.l_t * q[al].cos()) / 2.0),
                    (al, p.l_h / 2.0),
                ],
                -(-ca2 * (thd + ald) * qd[x]
                    - sa2 * (thd + ald) * qd[y]
                    - p.l_t / 2.0 * q[al].sin() * ald * thd),
            ));
            match *joint {
                OJoint::Prescribed(a, w, phi) => {
                    rows.push((vec![(al, 1.0)], -a * w * w * (w * t + phi).cos()))
                }
                OJoint::Spring => rhs_dyn[al] += -p.k * q[al] - p.c * ald,
            }
        }
        let m = rows.len();
        let mut kkt = DMatrix::<f64>::zeros(n + m, n + m);
        let mut b = DVector::<f64>::zeros(n + m);
        kkt.view_mut((0, 0), (n, n)).copy_from(&mm);
        b.rows_mut(0, n).copy_from(&rhs_dyn);
        for (i, (row, r)) in rows.iter().enumerate() {
            for &(j, v) in row {
                kkt[(n + i, j)] += v;
                kkt[(j, n + i)] -= v;
            }
            b[n + i] = *r;
        }
        let sol = kkt.lu().solve(&b).expect("KKT system is regular");
        sol.rows(0, n).iter().copied().collect()
    }

    /// Classic RK4 on (q, qdot) with a fixed step; returns samples at every `every` steps.
    pub fn simulate(
        &self,
        q0: Vec<f64>,
        qd0: Vec<f64>,
        t_end: f64,
        h: f64,
        every: usize,
    ) -> Vec<(f64, Vec<f64>, Vec<f64>)> {
        let n = self.n();
        let f = |t: f64, s: &[f64]| -> Vec<f64> {
            let a = self.accel(t, &s[..n], &s[n..]);
            let mut d = s[n..].to_vec();
            d.extend(a);
            d
        };
        let mut s: Vec<f64> = q0.into_iter().chain(qd0).collect();
        let steps = (t_end / h).round() as usize;
        let mut out = vec![(0.0, s[..n].to_vec(), s[n..].to_vec())];
        for i in 0..steps {
            let t = i as f64 * h;
            let k1 = f(t, &s);
            let s2: Vec<f64> = s.iter().zip(&k1).map(|(a, k)| a + 0.5 * h * k).collect();
            let k2 = f(t + 0.5 * h, &s2);
            let s3: Vec<f64> = s.iter().zip(&k2).map(|(a, k)| a + 0.5 * h * k).collect();
            let k3 = f(t + 0.5 * h, &s3);
            let s4: Vec<f64> = s.iter().zip(&k3).map(|(a, k)| a + h * k).collect();
            let k4 = f(t + h, &s4);
            for j in 0..s.len() {
                s[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
            if (i + 1) % every == 0 {
                out.push(((i + 1) as f64 * h, s[..n].to_vec(), s[n..].to_vec()));
            }
        }
        out
    }
}
