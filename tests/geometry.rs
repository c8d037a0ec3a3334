//! Claims about gait design's geometry (`shoal::geometry`), each against an independent path:
//!
//! 1. The generated connection is the body velocity of the constraints' numerical solution:
//!    at random configurations (random world position and heading, random regular shapes) the
//!    constraint one-forms are read off the `residuals` kernel (linear in the velocities: one
//!    call per unit velocity), `omega_g gdot = -omega_r rdot` is solved by nalgebra's LU, and the
//!    body velocity is the body frame's velocity (the `body_frame` kernel, differentiated along
//!    `qdot` by a central difference) in its own axes. It equals `-A(r) rdot`, whatever the
//!    world heading.
//! 2. The curvature is `-(dA_2/dr_1 - dA_1/dr_2) + [A_1, A_2]` with the derivatives by central
//!    differences of the connection.
//! 3. For `two_link` (a mixed system), `-A alphadot + Gamma p` is the body velocity of the paper's
//!    reconstruction (`paper_pdot`), and the quadratic form of the momentum coefficients is its
//!    `pdot`.
//!
//! Bounds. A central difference `D(h) = (f(h) - f(-h)) / 2h` errs by `h^2/6 f''' + O(h^4)` and by
//! rounding `~ eps max|f| / h`. We estimate `f'''`'s term from the same data, `|D(h) - D(2h)| / 3`
//! (the `h^2` terms of `D(h)` and `D(2h)` are in ratio 1:4), and allow twice it plus the rounding
//! term. The other comparisons are two straight-line evaluations of equal expressions: they
//! differ by rounding, at most a few hundred operations times eps on terms of the size of the
//! values compared: `1e-12 (1 + |value|)`.

use nalgebra::{DMatrix, DVector};
use shoal::geometry::Geometry;
use shoal::model::{self, Model};

const EPS: f64 = f64::EPSILON;

fn kernel(m: &'static dyn Model, name: &str, p: &[f64], x: &[f64]) -> Vec<f64> {
    let (k, info) = model::kernel_named(m, name).expect("kernel");
    let mut out = vec![0.0; info.outputs.len()];
    m.call_kernel(k, p, x, &mut out);
    out
}

mod common;
use common::Lcg;

/// `(D(h), estimated error)` of the central difference of `f` at 0.
fn central(f: &dyn Fn(f64) -> Vec<f64>, h: f64) -> (Vec<f64>, Vec<f64>) {
    let d = |h: f64| -> Vec<f64> {
        let (a, b) = (f(h), f(-h));
        a.iter().zip(&b).map(|(a, b)| (a - b) / (2.0 * h)).collect()
    };
    let (d1, d2) = (d(h), d(2.0 * h));
    let size = f(0.0).iter().fold(1.0f64, |m, v| m.max(v.abs()));
    let err = d1
        .iter()
        .zip(&d2)
        .map(|(a, b)| 2.0 * (a - b).abs() / 3.0 + 8.0 * EPS * size / h)
        .collect();
    (d1, err)
}

#[test]
fn connection_is_the_numerical_solution_of_the_constraints_at_any_world_heading() {
    let m = model::model_named("three_link").unwrap();
    let d = m.descriptor();
    let g = Geometry::new(m, &d.typical()).unwrap();
    let p = d.typical();
    let n = d.coordinates.len();
    let info = *g.info();
    let mut rng = Lcg(7);
    let mut checked = 0;
    while checked < 40 {
        let mut q: Vec<f64> = (0..n).map(|_| rng.in_range(-2.0, 2.0)).collect();
        q[info.group[2]] = rng.in_range(-3.1, 3.1); // the world heading
        let r: Vec<f64> = info.shape.iter().map(|&i| q[i]).collect();
        if g.regularity(&r) < 0.05 {
            continue; // far from the singular set, where the LU is well conditioned
        }
        let rdot: Vec<f64> = r.iter().map(|_| rng.in_range(-1.0, 1.0)).collect();
        // the one-forms, column by column
        let k = d.constraints.len();
        let mut omega = DMatrix::<f64>::zeros(k, n);
        for j in 0..n {
            let mut x = q.clone();
            x.extend((0..n).map(|i| if i == j { 1.0 } else { 0.0 }));
            let col = kernel(m, "residuals", &p, &x);
            for i in 0..k {
                omega[(i, j)] = col[i];
            }
        }
        let wg = DMatrix::from_fn(k, 3, |i, j| omega[(i, info.group[j])]);
        let rhs = DVector::from_fn(k, |i, _| {
            -info
                .shape
                .iter()
                .zip(&rdot)
                .map(|(&j, v)| omega[(i, j)] * v)
                .sum::<f64>()
        });
        let gdot = wg.lu().solve(&rhs).expect("regular");
        let mut qdot = vec![0.0; n];
        for (a, &j) in info.group.iter().enumerate() {
            qdot[j] = gdot[a];
        }
        for (&j, v) in info.shape.iter().zip(&rdot) {
            qdot[j] = *v;
        }
        let frame = |e: f64| -> Vec<f64> {
            let x: Vec<f64> = q.iter().zip(&qdot).map(|(a, b)| a + e * b).collect();
            kernel(m, "body_frame", &p, &x)
        };
        let (rate, err) = central(&frame, 1e-4);
        let phi = frame(0.0)[2];
        let (s, c) = phi.sin_cos();
        let xi = [
            c * rate[0] + s * rate[1],
            -s * rate[0] + c * rate[1],
            rate[2],
        ];
        let xi_err = [err[0] + err[1], err[0] + err[1], err[2]];
        let ours = g.at(&r).unwrap().body_velocity(&rdot, 0.0).unwrap();
        for i in 0..3 {
            assert!(
                (xi[i] - ours[i]).abs() <= xi_err[i] + 1e-12 * (1.0 + xi[i].abs()),
                "q = {q:?}, rdot = {rdot:?}: xi[{i}] = {} (numerical), {} (connection); bound {}",
                xi[i],
                ours[i],
                xi_err[i]
            );
        }
        checked += 1;
    }
}

#[test]
fn curvature_is_the_exterior_derivative_plus_the_bracket() {
    let g = Geometry::typical("three_link").unwrap();
    let mut rng = Lcg(11);
    let mut checked = 0;
    while checked < 40 {
        let r = [rng.in_range(-2.0, 2.0), rng.in_range(-2.0, 2.0)];
        if g.regularity(&r) < 0.05 {
            continue;
        }
        let a = |r: [f64; 2]| g.connection(&r).expect("regular near r");
        let h = 1e-4;
        let (d1, e1) = central(&|t| a([r[0] + t, r[1]]), h); // dA/dr1
        let (d2, e2) = central(&|t| a([r[0], r[1] + t]), h); // dA/dr2
        let a0 = a(r);
        // rows x, y, theta; columns r1, r2: A_j = column j
        let col = |j: usize| [a0[j], a0[2 + j], a0[4 + j]];
        let (c1, c2) = (col(0), col(1));
        let bracket = [
            c2[2] * c1[1] - c1[2] * c2[1],
            c1[2] * c2[0] - c2[2] * c1[0],
            0.0,
        ];
        let f = g.curvature(&r).unwrap();
        for i in 0..3 {
            // dA_2/dr1 is entry (i, 1) of dA/dr1; dA_1/dr2 is entry (i, 0) of dA/dr2
            let fd = -(d1[2 * i + 1] - d2[2 * i]) + bracket[i];
            let bound = e1[2 * i + 1] + e2[2 * i] + 1e-12 * (1.0 + fd.abs());
            assert!(
                (fd - f[i]).abs() <= bound,
                "r = {r:?}: F[{i}] = {} (kernel), {fd} (differences); bound {bound}",
                f[i]
            );
        }
        checked += 1;
    }
}

#[test]
fn two_link_gamma_and_momentum_coefficients_reproduce_the_papers_reconstruction_and_pdot() {
    let m = model::model_named("two_link").unwrap();
    let d = m.descriptor();
    let p = d.typical();
    let g = Geometry::new(m, &p).unwrap();
    assert!(g.mixed());
    let (_, info) = model::kernel_named(m, "paper_pdot").unwrap();
    let mut rng = Lcg(3);
    let mut checked = 0;
    while checked < 40 {
        let alpha = rng.in_range(-1.4, 1.4);
        if g.regularity(&[alpha]) < 0.05 {
            continue;
        }
        let (theta, alphadot, mom) = (
            rng.in_range(-3.0, 3.0),
            rng.in_range(-1.0, 1.0),
            rng.in_range(-2.0, 2.0),
        );
        let value = |n: &str| match n {
            "x" | "y" => 0.3,
            "theta" => theta,
            "alpha" => alpha,
            "alphadot" => alphadot,
            "p" => mom,
            other => panic!("paper_pdot input {other}"),
        };
        let x: Vec<f64> = info.inputs.iter().map(|n| value(n)).collect();
        let out = kernel(m, "paper_pdot", &p, &x);
        let at = |n: &str| out[info.outputs.iter().position(|o| *o == n).unwrap()];
        let (s, c) = theta.sin_cos();
        let xi = [
            c * at("xdot") + s * at("ydot"),
            -s * at("xdot") + c * at("ydot"),
            at("thetadot"),
        ];
        let f = g.at(&[alpha]).unwrap();
        let ours = f.body_velocity(&[alphadot], mom).unwrap();
        for i in 0..3 {
            assert!(
                (xi[i] - ours[i]).abs() <= 1e-12 * (1.0 + xi[i].abs()),
                "alpha = {alpha}: xi[{i}] = {} (paper_pdot), {} (A, Gamma)",
                xi[i],
                ours[i]
            );
        }
        let coeff = f.momentum.unwrap();
        let z = [alphadot, mom];
        let mut quad = 0.0;
        let mut k = 0;
        for a in 0..2 {
            for b in a..2 {
                quad += coeff[k].1 * z[a] * z[b];
                k += 1;
            }
        }
        let pdot = at("pdot");
        assert!(
            (quad - pdot).abs() <= 1e-12 * (1.0 + pdot.abs()),
            "alpha = {alpha}: pdot = {pdot} (paper_pdot), {quad} (coefficients)"
        );
        checked += 1;
    }
}

#[test]
fn the_singular_set_is_reported_not_divided_by() {
    // equal links: every shape with a1 = a2 bends the robot into an arc, whose three wheel
    // axles meet at its centre, so the constraints lose rank there
    let g = Geometry::typical("three_link").unwrap();
    let f = g.at(&[0.4, 0.4]).unwrap();
    assert!(f.singular() && f.curvature.is_none(), "{f:?}");
    assert!(f.regularity < shoal::geometry::REGULARITY_MIN);
    let json = g.json(&f);
    assert_eq!(json["singular"], true);
    assert!(json["connection"].is_null());
    // and beside it the fields are finite
    let f = g.at(&[0.4, 0.3]).unwrap();
    assert!(!f.singular());
    assert!(f
        .connection
        .unwrap()
        .iter()
        .flatten()
        .all(|v| v.is_finite()));
}

/// Claim: the grid (filled through the kernels' batched forms, four shapes at a time, a short
/// last block padded) holds, bit for bit, what the scalar kernels give at each of its shapes.
#[test]
fn the_batched_grid_equals_the_scalar_fields_at_every_shape() {
    use shoal::geometry::{Axis, Grid};
    for (model, axes) in [
        (
            "three_link",
            vec![
                Axis {
                    lo: -1.3,
                    hi: 1.1,
                    n: 13,
                },
                Axis {
                    lo: -0.9,
                    hi: 1.2,
                    n: 11,
                },
            ],
        ),
        (
            "two_link",
            vec![Axis {
                lo: -1.4,
                hi: 1.4,
                n: 23,
            }],
        ),
    ] {
        let g = Geometry::typical(model).unwrap();
        let grid = Grid::new(&g, &axes).unwrap();
        assert_eq!(grid.len(), axes.iter().map(|a| a.n).product::<usize>());
        for k in 0..grid.len() {
            let p = grid.point(k);
            let q = g.at(&p.shape).unwrap();
            let same = |a: Option<Vec<f64>>, b: Option<Vec<f64>>| match (a, b) {
                (Some(a), Some(b)) => a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
                (None, None) => true,
                _ => false,
            };
            assert_eq!(
                p.regularity.to_bits(),
                q.regularity.to_bits(),
                "{model} point {k}"
            );
            assert!(
                same(
                    p.connection.clone().map(|c| c.concat()),
                    q.connection.clone().map(|c| c.concat())
                ),
                "{model} point {k}"
            );
            assert!(
                same(
                    p.curvature.map(|c| c.to_vec()),
                    q.curvature.map(|c| c.to_vec())
                ),
                "{model} point {k}"
            );
            assert!(
                same(p.gamma.map(|c| c.to_vec()), q.gamma.map(|c| c.to_vec())),
                "{model} point {k}"
            );
            assert!(
                same(
                    p.momentum.clone().map(|m| m.iter().map(|x| x.1).collect()),
                    q.momentum.clone().map(|m| m.iter().map(|x| x.1).collect())
                ),
                "{model} point {k}"
            );
        }
    }
}
