//! Gradients of gait metrics by the gait's own parameters, from the generated kernels: the
//! reconstruction `g' = g xi`, `xi = -A(r) rdot`, is integrated together with its forward
//! sensitivity, whose right-hand side takes the connection's shape derivatives (the
//! `connection_partials` kernel). L-BFGS (`shoal optimize --method lbfgs`) uses them.
//!
//! With `X = (x, y, theta)` the body frame in its initial frame, `X' = f(X, xi)`:
//! `f = (R(theta) xi_xy, xi_theta)`, so for a gait parameter `c`,
//! `dX'/dc = df/dtheta dtheta/dc + R(theta) dxi/dc`, and
//! `dxi/dc = -(sum_k dA/dr_k dr_k/dc) rdot - A drdot/dc`.

use super::{GaitError, ShapePath, MAX_SHAPE, RECONSTRUCTION_STEPS};
use crate::dynamics::system::Gait;
use crate::geometry::Geometry;

/// A parameter of one shape coordinate's gait.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GaitParam {
    Offset,
    Amplitude,
    Phase,
    /// The coefficient of `cos(k s)`, `k` = index + 1.
    Cos(usize),
    /// The coefficient of `sin(k s)`.
    Sin(usize),
}

impl GaitParam {
    /// The key's last part: `offset`, `amplitude`, `phase`, `cos.K`, `sin.K`.
    pub fn parse(tail: &str) -> Option<GaitParam> {
        Some(match tail {
            "offset" => GaitParam::Offset,
            "amplitude" => GaitParam::Amplitude,
            "phase" => GaitParam::Phase,
            _ => {
                let (kind, k) = tail.split_once('.')?;
                let k: usize = k.parse().ok()?;
                match kind {
                    "cos" => GaitParam::Cos(k),
                    "sin" => GaitParam::Sin(k),
                    _ => return None,
                }
            }
        })
    }
}

/// `(dr/dc, drdot/dc)` of `gait` at `t`.
fn sensitivity(gait: &Gait, p: GaitParam, t: f64) -> (f64, f64) {
    let w = gait.frequency;
    let s = w * t + gait.phase;
    let harmonic = |k: f64, c: f64, d: f64| {
        let (sn, cs) = (k * s).sin_cos();
        (c * cs + d * sn, k * w * (d * cs - c * sn))
    };
    match (p, &gait.fourier) {
        (GaitParam::Offset, _) => (1.0, 0.0),
        (GaitParam::Amplitude, None) => harmonic(1.0, 1.0, 0.0),
        (GaitParam::Phase, None) => {
            let (sn, cs) = s.sin_cos();
            (-gait.amplitude * sn, -gait.amplitude * w * cs)
        }
        (GaitParam::Phase, Some(f)) => {
            // d/ds of the series, and its rate
            let (mut dv, mut dr) = (0.0, 0.0);
            for k in 0..f.n {
                let kk = (k + 1) as f64;
                let (sn, cs) = (kk * s).sin_cos();
                dv += kk * (f.sin[k] * cs - f.cos[k] * sn);
                dr -= kk * kk * w * (f.cos[k] * cs + f.sin[k] * sn);
            }
            (dv, dr)
        }
        (GaitParam::Cos(k), Some(_)) => harmonic((k + 1) as f64, 1.0, 0.0),
        (GaitParam::Sin(k), Some(_)) => harmonic((k + 1) as f64, 0.0, 1.0),
        _ => (0.0, 0.0),
    }
}

/// Most parameters a gradient takes at once.
pub const MAX_GRADIENT: usize = 16;

/// The net displacement `X(T)` and its derivatives by `params` (`(shape coordinate index,
/// parameter)`), integrated by RK4 with `n` steps.
pub fn net_gradient(
    g: &Geometry,
    path: &ShapePath,
    params: &[(usize, GaitParam)],
    n: usize,
) -> Result<([f64; 3], Vec<[f64; 3]>), GaitError> {
    let s = path.gaits.len().min(MAX_SHAPE);
    let m = params.len().min(MAX_GRADIENT);
    let h = path.period / n as f64;
    // the state: X (3), then dX/dc for each parameter (3 each)
    let dim = 3 + 3 * m;
    let f = |t: f64, x: &[f64]| -> Result<Vec<f64>, GaitError> {
        let (mut r, mut rd) = ([0.0; MAX_SHAPE], [0.0; MAX_SHAPE]);
        for (j, gait) in path.gaits.iter().take(s).enumerate() {
            let (v, d, _) = gait.at(t);
            (r[j], rd[j]) = (v, d);
        }
        let mut a = [0.0; 3 * MAX_SHAPE];
        let mut da = [0.0; 3 * MAX_SHAPE * MAX_SHAPE];
        if !g.connection_partials_into(&r[..s], &mut a[..3 * s], &mut da[..3 * s * s]) {
            return Err(GaitError::Singular {
                t,
                shape: super::shape_text(&path.names, &r[..s]),
            });
        }
        let mut xi = [0.0; 3];
        for (i, x) in xi.iter_mut().enumerate() {
            *x = -(0..s).map(|j| a[i * s + j] * rd[j]).sum::<f64>();
        }
        let (sn, cs) = x[2].sin_cos();
        let mut out = vec![0.0; dim];
        out[0] = cs * xi[0] - sn * xi[1];
        out[1] = sn * xi[0] + cs * xi[1];
        out[2] = xi[2];
        for (q, &(c, p)) in params.iter().take(m).enumerate() {
            let (dr, drd) = sensitivity(&path.gaits[c], p, t);
            let mut dxi = [0.0; 3];
            for (i, d) in dxi.iter_mut().enumerate() {
                // -(dA_ij/dr_c dr) rdot_j - A_ic drdot
                let mut v = -a[i * s + c] * drd;
                for j in 0..s {
                    v -= da[(i * s + j) * s + c] * dr * rd[j];
                }
                *d = v;
            }
            let st = x[3 + 3 * q + 2];
            let o = &mut out[3 + 3 * q..6 + 3 * q];
            o[0] = (-sn * xi[0] - cs * xi[1]) * st + cs * dxi[0] - sn * dxi[1];
            o[1] = (cs * xi[0] - sn * xi[1]) * st + sn * dxi[0] + cs * dxi[1];
            o[2] = dxi[2];
        }
        Ok(out)
    };
    let mut x = vec![0.0; dim];
    let at = |j: usize| super::stage_time(path, n, j);
    for k in 0..n {
        let add = |x: &[f64], k: &[f64], a: f64| -> Vec<f64> {
            x.iter().zip(k).map(|(x, k)| x + a * k).collect()
        };
        let d1 = f(at(2 * k), &x)?;
        let d2 = f(at(2 * k + 1), &add(&x, &d1, h / 2.0))?;
        let d3 = f(at(2 * k + 1), &add(&x, &d2, h / 2.0))?;
        let d4 = f(at(2 * k + 2), &add(&x, &d3, h))?;
        for i in 0..dim {
            x[i] += h / 6.0 * (d1[i] + 2.0 * d2[i] + 2.0 * d3[i] + d4[i]);
        }
    }
    let grads = (0..m)
        .map(|q| [x[3 + 3 * q], x[4 + 3 * q], x[5 + 3 * q]])
        .collect();
    Ok(([x[0], x[1], x[2]], grads))
}

/// The path length and its derivatives by `params` (periodic trapezoid rule, `n` points).
pub fn length_gradient(
    path: &ShapePath,
    params: &[(usize, GaitParam)],
    n: usize,
) -> (f64, Vec<f64>) {
    // summed as `path_length` sums, so that the length is the same number
    let h = path.period / n as f64;
    let (mut len, mut grad) = (0.0, vec![0.0; params.len()]);
    for k in 0..n {
        let t = k as f64 * h;
        let rd: Vec<f64> = path.gaits.iter().map(|g| g.at(t).1).collect();
        let speed = rd.iter().map(|v| v.powi(2)).sum::<f64>().sqrt();
        len += speed;
        if speed > 0.0 {
            for (q, &(c, p)) in params.iter().enumerate() {
                grad[q] += rd[c] * sensitivity(&path.gaits[c], p, t).1 / speed;
            }
        }
    }
    (len * h, grad.into_iter().map(|g| g * h).collect())
}

/// A gait metric (`net_x`, `net_y`, `net_theta`, `efficiency`, `path_length`) and its
/// gradient by `params`.
pub fn metric_gradient(
    g: &Geometry,
    path: &ShapePath,
    params: &[(usize, GaitParam)],
    metric: &str,
) -> Result<(f64, Vec<f64>), GaitError> {
    if metric == "path_length" {
        return Ok(length_gradient(path, params, super::LENGTH_POINTS));
    }
    let (net, dnet) = net_gradient(g, path, params, RECONSTRUCTION_STEPS)?;
    let pick = |i: usize| (net[i], dnet.iter().map(|d| d[i]).collect());
    Ok(match metric {
        "net_x" => pick(0),
        "net_y" => pick(1),
        "net_theta" => pick(2),
        _ => {
            // efficiency = |(x, y)| / L
            let (len, dlen) = length_gradient(path, params, super::LENGTH_POINTS);
            let d = net[0].hypot(net[1]);
            let e = if len > 0.0 { d / len } else { 0.0 };
            let grad = dnet
                .iter()
                .zip(&dlen)
                .map(|(dn, dl)| {
                    let dd = if d > 0.0 {
                        (net[0] * dn[0] + net[1] * dn[1]) / d
                    } else {
                        0.0
                    };
                    dd / len - d * dl / (len * len)
                })
                .collect();
            (e, grad)
        }
    })
}
