//! Gaits in shape space (`shoal gait`): one cycle of a robot whose every shape coordinate is
//! prescribed, read geometrically.
//!
//! For one period `T` of the shape path `r(t)`:
//! - `net_displacement`: `g(0)^-1 g(T)`, the body frame's motion over the cycle in the body
//!   frame at `t = 0`, `(x, y, theta)`. For a kinematic system it comes from integrating the
//!   reconstruction `g' = g xi`, `xi = -A(r) rdot` (RK4 on SE(2), step-doubling error
//!   estimate); for a mixed one from the full run of the scenario.
//! - `bvi`: the body-velocity integral, `int_0^T xi dt`.
//! - `stokes`: the curvature's integral over the area the path encloses, signed by its winding
//!   (two shape variables): to second order in the gait's size, the net displacement.
//! - `path_length`: `int_0^T |rdot| dt`, and `efficiency`: `|(net_x, net_y)| / path_length`.
//!
//! Gaits sit above the scenario and the driver (a cycle is a scenario's robot, and a mixed
//! system's cycle is a run) and beside [`crate::geometry`], whose fields they integrate.

mod figure;
mod gradient;
mod job;
mod se2;

pub use gradient::{metric_gradient, net_gradient, GaitParam};

pub use figure::gait_figures;
pub use job::{evaluate, gait_job, gait_of_setup, GaitJobError, GaitReport};
pub use se2::{compose, log, relative};

use crate::dynamics::system::{Gait, Robot};
use crate::geometry::{Geometry, GeometryError};

/// Steps of the reconstruction per period (RK4; the estimate compares with half as many).
pub const RECONSTRUCTION_STEPS: usize = 2048;
/// Points of the periodic trapezoid rule for the Stokes line integral.
pub const QUADRATURE_POINTS: usize = 256;
/// Points of the periodic trapezoid rule for the path length (`|rdot|` has kinks where a
/// coordinate turns, so the rule is second order there).
pub const LENGTH_POINTS: usize = 4096;

/// Why a gait could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GaitError {
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    #[error("model `{model}`: shape coordinate `{coordinate}` is not prescribed; a gait prescribes every shape coordinate ({shape})")]
    NotPrescribed {
        model: String,
        coordinate: String,
        shape: String,
    },
    #[error("the shape gaits have no common period: `{coordinate}` has frequency {frequency} rad/s, not a whole multiple of the slowest, {base} rad/s")]
    NoCommonPeriod {
        coordinate: String,
        frequency: f64,
        base: f64,
    },
    #[error("every shape gait has frequency 0: the shape does not move")]
    Still,
    #[error("the shape has {0} coordinates; gaits take at most {MAX_SHAPE}")]
    TooLarge(usize),
    #[error("the gait reaches the singular set at t = {t:.6} s (shape {shape}): the connection is not defined there")]
    Singular { t: f64, shape: String },
}

/// The shape path of a robot's prescribed shape coordinates.
#[derive(Debug, Clone)]
pub struct ShapePath {
    pub names: Vec<&'static str>,
    pub gaits: Vec<Gait>,
    /// The common period \[s\].
    pub period: f64,
}

impl ShapePath {
    /// The gaits `robot` prescribes on the shape coordinates of `geometry`.
    pub fn of(robot: &Robot, geometry: &Geometry) -> Result<Self, GaitError> {
        let d = robot.descriptor();
        let names = geometry.shape_names();
        if names.len() > MAX_SHAPE {
            return Err(GaitError::TooLarge(names.len()));
        }
        let mut gaits = Vec::new();
        for (&c, n) in geometry.info().shape.iter().zip(&names) {
            let p = robot
                .prescribed
                .iter()
                .find(|p| p.coordinate == c)
                .ok_or_else(|| GaitError::NotPrescribed {
                    model: d.name.to_string(),
                    coordinate: n.to_string(),
                    shape: names.join(", "),
                })?;
            gaits.push(p.gait);
        }
        let period = common_period(&names, &gaits)?;
        Ok(ShapePath {
            names,
            gaits,
            period,
        })
    }
    /// Shape and shape velocity at `t`.
    pub fn at(&self, t: f64) -> (Vec<f64>, Vec<f64>) {
        self.gaits
            .iter()
            .map(|g| {
                let (v, r, _) = g.at(t);
                (v, r)
            })
            .unzip()
    }
}

/// The common period of gaits whose frequencies are whole multiples of the slowest.
fn common_period(names: &[&str], gaits: &[Gait]) -> Result<f64, GaitError> {
    let base = gaits
        .iter()
        .map(|g| g.frequency.abs())
        .filter(|w| *w > 0.0)
        .fold(f64::INFINITY, f64::min);
    if !base.is_finite() {
        return Err(GaitError::Still);
    }
    for (n, g) in names.iter().zip(gaits) {
        let ratio = g.frequency.abs() / base;
        if (ratio - ratio.round()).abs() > 1e-9 * ratio.max(1.0) {
            return Err(GaitError::NoCommonPeriod {
                coordinate: n.to_string(),
                frequency: g.frequency,
                base,
            });
        }
    }
    Ok(2.0 * std::f64::consts::PI / base)
}

/// What one cycle gives (`gait.json`).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Cycle {
    pub period: f64,
    pub net_displacement: [f64; 3],
    pub bvi: [f64; 3],
    pub stokes: Option<[f64; 3]>,
    pub path_length: f64,
    pub efficiency: f64,
    /// Largest component of the error estimate of the net displacement (kinematic: the
    /// reconstruction's step doubling) or of the body-velocity integral (mixed: from the run's
    /// samples, by halving them).
    pub error_estimate: f64,
}

pub(crate) fn shape_text(names: &[&str], r: &[f64]) -> String {
    names
        .iter()
        .zip(r)
        .map(|(n, v)| format!("{n} = {v:.6}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Most shape coordinates a gait may have (the reconstruction's buffers are on the stack).
pub const MAX_SHAPE: usize = 8;

/// The body velocity `-A(r) rdot` at time `t` of a kinematic gait.
fn xi_at(g: &Geometry, path: &ShapePath, t: f64) -> Result<[f64; 3], GaitError> {
    let s = path.gaits.len().min(MAX_SHAPE);
    let (mut r, mut rd) = ([0.0; MAX_SHAPE], [0.0; MAX_SHAPE]);
    for (j, gait) in path.gaits.iter().take(s).enumerate() {
        let (v, d, _) = gait.at(t);
        (r[j], rd[j]) = (v, d);
    }
    let mut a = [0.0; 3 * MAX_SHAPE];
    if !g.connection_into(&r[..s], &mut a[..3 * s]) {
        return Err(GaitError::Singular {
            t,
            shape: shape_text(&path.names, &r[..s]),
        });
    }
    let mut xi = [0.0; 3];
    for (i, x) in xi.iter_mut().enumerate() {
        *x = -(0..s).map(|j| a[i * s + j] * rd[j]).sum::<f64>();
    }
    Ok(xi)
}

/// The time of the `j`-th half step of an `n`-step integration over the period: RK4's stage
/// times, shared by [`reconstruct`] and [`net_gradient`] so that both see the same gait values.
pub fn stage_time(path: &ShapePath, n: usize, j: usize) -> f64 {
    j as f64 * (path.period / (2 * n) as f64)
}

/// RK4 over `n` steps of `X' = (R(theta) xi_xy, xi_theta)` and of `int xi`, with the body
/// velocity given at the half steps (`xi[j]` at [`stage_time`] `j * stride` of the finest
/// integration): the body velocity of a kinematic gait depends on time alone, so each half step
/// is evaluated once, and a coarser integration (`stride` 2) reuses the finer one's values.
fn rk4_on(xi: &[[f64; 3]], n: usize, stride: usize, h: f64) -> ([f64; 3], [f64; 3]) {
    let f = |xi: &[f64; 3], x: &[f64; 6]| -> [f64; 6] {
        let (s, c) = x[2].sin_cos();
        [
            c * xi[0] - s * xi[1],
            s * xi[0] + c * xi[1],
            xi[2],
            xi[0],
            xi[1],
            xi[2],
        ]
    };
    let add = |x: &[f64; 6], k: &[f64; 6], a: f64| -> [f64; 6] {
        std::array::from_fn(|i| x[i] + a * k[i])
    };
    let mut x = [0.0; 6];
    for k in 0..n {
        let (a, m, b) = (
            &xi[2 * k * stride],
            &xi[(2 * k + 1) * stride],
            &xi[(2 * k + 2) * stride],
        );
        let d1 = f(a, &x);
        let d2 = f(m, &add(&x, &d1, h / 2.0));
        let d3 = f(m, &add(&x, &d2, h / 2.0));
        let d4 = f(b, &add(&x, &d3, h));
        for i in 0..6 {
            x[i] += h / 6.0 * (d1[i] + 2.0 * d2[i] + 2.0 * d3[i] + d4[i]);
        }
    }
    ([x[0], x[1], x[2]], [x[3], x[4], x[5]])
}

/// The body velocity at the `2 n + 1` half steps of an `n`-step integration.
fn half_steps(g: &Geometry, path: &ShapePath, n: usize) -> Result<Vec<[f64; 3]>, GaitError> {
    (0..=2 * n)
        .map(|j| xi_at(g, path, stage_time(path, n, j)))
        .collect()
}

/// Integrate `g' = g xi`, `g(0) = identity`, over one period with `n` RK4 steps (in the
/// coordinates `(x, y, theta)` of the body frame in its initial frame), and the integral of
/// `xi` alongside. Returns `(g(T), bvi)`.
pub fn reconstruct(
    g: &Geometry,
    path: &ShapePath,
    n: usize,
) -> Result<([f64; 3], [f64; 3]), GaitError> {
    let xi = half_steps(g, path, n)?;
    Ok(rk4_on(&xi, n, 1, path.period / n as f64))
}

/// `(g(T), bvi)` of [`reconstruct`].
type Reconstructed = ([f64; 3], [f64; 3]);

/// [`reconstruct`] with `n` steps and with `n / 2` (`n` even), from one set of body-velocity
/// evaluations.
fn reconstruct_twice(
    g: &Geometry,
    path: &ShapePath,
    n: usize,
) -> Result<(Reconstructed, [f64; 3]), GaitError> {
    let xi = half_steps(g, path, n)?;
    let fine = rk4_on(&xi, n, 1, path.period / n as f64);
    let (coarse, _) = rk4_on(&xi, n / 2, 2, path.period / (n / 2) as f64);
    Ok((fine, coarse))
}

/// The path length `int |rdot| dt` (periodic trapezoid rule, `n` points).
pub fn path_length(path: &ShapePath, n: usize) -> f64 {
    let h = path.period / n as f64;
    (0..n)
        .map(|k| {
            let t = k as f64 * h;
            path.gaits
                .iter()
                .map(|g| g.at(t).1.powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .sum::<f64>()
        * h
}

/// Gauss-Legendre nodes and weights on [-1, 1], 8 points.
const GL8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// The curvature's integral over the area the path encloses, signed by its winding number:
/// by Green's theorem, `oint G dr2` with `G(r1, r2) = int_c^r1 F(s, r2) ds`, `c` the path's
/// mean `r1` (the inner integral by 8-point Gauss-Legendre on 2 panels, the outer by the
/// periodic trapezoid rule). `None` for other than two shape variables or where the inner
/// segments meet the singular set.
pub fn stokes(g: &Geometry, path: &ShapePath, n: usize) -> Option<[f64; 3]> {
    if path.names.len() != 2 || g.info().curvature.is_none() {
        return None;
    }
    let h = path.period / n as f64;
    let samples: Vec<(Vec<f64>, Vec<f64>)> = (0..n).map(|k| path.at(k as f64 * h)).collect();
    let c = samples.iter().map(|(r, _)| r[0]).sum::<f64>() / n as f64;
    let mut total = [0.0; 3];
    const PANELS: usize = 2;
    for (r, rd) in &samples {
        let mut inner = [0.0; 3];
        let w = (r[0] - c) / PANELS as f64;
        for p in 0..PANELS {
            let mid = c + (p as f64 + 0.5) * w;
            for (x, wt) in GL8 {
                let f = g.curvature(&[mid + x * w / 2.0, r[1]])?;
                for i in 0..3 {
                    inner[i] += wt * w / 2.0 * f[i];
                }
            }
        }
        for i in 0..3 {
            total[i] += inner[i] * rd[1] * h;
        }
    }
    Some(total)
}

/// One kinematic cycle from the geometry alone: the reconstruction, Stokes and the path.
pub fn kinematic_cycle(g: &Geometry, path: &ShapePath) -> Result<Cycle, GaitError> {
    let ((net, bvi), coarse) = reconstruct_twice(g, path, RECONSTRUCTION_STEPS)?;
    let err = (0..3)
        .map(|i| (net[i] - coarse[i]).abs() / 15.0)
        .fold(0.0, f64::max);
    Ok(finish(g, path, net, bvi, err))
}

/// A cycle whose net displacement and body-velocity integral come from elsewhere (a run).
pub fn finish(g: &Geometry, path: &ShapePath, net: [f64; 3], bvi: [f64; 3], err: f64) -> Cycle {
    let length = path_length(path, LENGTH_POINTS);
    Cycle {
        period: path.period,
        net_displacement: net,
        bvi,
        stokes: stokes(g, path, QUADRATURE_POINTS),
        path_length: length,
        efficiency: if length > 0.0 {
            net[0].hypot(net[1]) / length
        } else {
            0.0
        },
        error_estimate: err,
    }
}

impl Cycle {
    /// `gait.json`'s fields.
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "period": self.period,
            "net_displacement": self.net_displacement,
            "bvi": self.bvi,
            "stokes": self.stokes,
            "path_length": self.path_length,
            "efficiency": self.efficiency,
            "error_estimate": self.error_estimate,
        })
    }
    /// A gait metric by name: `net_x`, `net_y`, `net_theta`, `efficiency`, `path_length`.
    pub fn metric(&self, name: &str) -> Option<f64> {
        Some(match name {
            "net_x" => self.net_displacement[0],
            "net_y" => self.net_displacement[1],
            "net_theta" => self.net_displacement[2],
            "efficiency" => self.efficiency,
            "path_length" => self.path_length,
            _ => return None,
        })
    }
}

/// The gait metrics [`Cycle::metric`] knows.
pub const GAIT_METRICS: [&str; 5] = ["net_x", "net_y", "net_theta", "efficiency", "path_length"];
