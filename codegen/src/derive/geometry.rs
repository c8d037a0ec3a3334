//! The geometric kernels of a model's `[geometry]`: the local connection `A(r)`, the constraint
//! curvature, and for a mixed system `Gamma(r)` and the coefficients of `pdot`.
//!
//! Conventions (the field's, Hatton & Choset): the body velocity `xi = (xi_x, xi_y, xi_theta)`
//! is the frame origin's velocity in the frame's own axes and the frame's turning rate; the
//! reconstruction is `xi = -A(r) rdot` (kinematic) or `xi = -A(r) rdot + Gamma(r) p` (mixed).
//! Everything is derived with the group at its identity (group coordinates zero); the
//! derivation first checks, at sampled points, that the constraints and the frame make the
//! result independent of the group (SE(2) symmetry), and refuses a model where they do not.

use super::*;
use crate::model::{Geometry, GeometryPart, MOMENTUM};

/// The body velocity of the geometry, with what the parts read from it.
struct BodyVelocity {
    /// `xi` as functions of the shape, the shape velocities and (mixed) `p`, at the identity.
    xi: Vec<Atom>,
    /// Shape velocity names, in the order of `shape`.
    rates: Vec<String>,
    /// `pdot` at the identity (mixed systems).
    pdot: Option<Atom>,
    /// The determinant the reconstruction divides by, and its Hadamard bound (squared).
    det: Atom,
    hadamard: Atom,
}

fn geometry(model: &Model) -> &Geometry {
    model
        .geometry
        .as_ref()
        .expect("a geometry kernel comes from [geometry]")
}

/// Coordinate velocities `qdot` in terms of the shape velocities (and `p`), the determinant
/// and its bound.
fn reconstruction(
    model: &Model,
    g: &Geometry,
    rates: &[String],
) -> Result<(Vec<Atom>, Option<Atom>, Atom, Atom), DeriveError> {
    let n = model.coordinates.len();
    let hadamard = |m: &[Vec<Atom>]| {
        let mut h = Atom::num(1);
        for row in m {
            h *= sum(row.iter().map(|a| a * a));
        }
        h
    };
    match g.momentum {
        None => {
            let wg: Vec<Vec<Atom>> = model
                .constraints
                .iter()
                .map(|(_, row)| g.group.iter().map(|&j| row[j].clone()).collect())
                .collect();
            let rhs: Vec<Atom> = model
                .constraints
                .iter()
                .map(|(_, row)| {
                    -sum(g
                        .shape
                        .iter()
                        .zip(rates)
                        .map(|(&j, r)| &row[j] * model.var(r)))
                })
                .collect();
            let gdot = crate::linalg::solve_cramer(&wg, &rhs);
            let mut qdot = vec![Atom::num(0); n];
            for (k, &j) in g.group.iter().enumerate() {
                qdot[j] = gdot[k].clone();
            }
            for (&j, r) in g.shape.iter().zip(rates) {
                qdot[j] = model.var(r);
            }
            Ok((qdot, None, mat_det(&wg), hadamard(&wg)))
        }
        Some((chart, field)) => {
            let cs = cached_subs(model, chart)?;
            let (pdot, w) = momentum_in_chart(model, &cs, field, MOMENTUM)?;
            let uf = &cs.u[field];
            let qdot = (0..n).map(|i| subst(model, &cs.qdot[i], uf, &w)).collect();
            let pdot = subst(model, &pdot, uf, &w);
            let m = chart_matrix(model, chart);
            Ok((qdot, Some(pdot), mat_det(&m), hadamard(&m)))
        }
    }
}

fn body_velocity(model: &Model) -> Result<BodyVelocity, DeriveError> {
    let g = geometry(model);
    let rates: Vec<String> = g
        .shape
        .iter()
        .map(|&i| velocity_name(&model.coordinates[i]))
        .collect();
    let (qdot, pdot, det, hadamard) = reconstruction(model, g, &rates)?;
    let rate = |e: &Atom| {
        sum(model
            .coordinates
            .iter()
            .zip(&qdot)
            .map(|(q, qd)| e.derivative(model.sym(q)) * qd))
    };
    let (pxd, pyd, phid) = (rate(&g.position[0]), rate(&g.position[1]), rate(&g.heading));
    let (c, s) = (g.heading.clone().cos(), g.heading.clone().sin());
    let xi = [&c * &pxd + &s * &pyd, -(&s * &pxd) + &c * &pyd, phid];
    // the geometry is that of a fixed platform: its motion (the inputs) is zero
    let fixed = |e: &Atom| {
        let mut e = e.clone();
        for inp in &model.inputs {
            e = subst(model, &e, &inp.name, &Atom::num(0));
        }
        e
    };
    let xi: Vec<Atom> = xi.iter().map(fixed).collect();
    let pdot = pdot.as_ref().map(fixed);
    let mut all = xi.clone();
    all.extend(pdot.iter().cloned());
    all.push(det.clone());
    let identity = |e: &Atom| {
        let mut e = e.clone();
        for &j in &g.group {
            e = subst(model, &e, &model.coordinates[j], &Atom::num(0));
        }
        e
    };
    check_invariant(model, g, &rates, &all, &identity)?;
    Ok(BodyVelocity {
        xi: xi.iter().map(identity).collect(),
        rates,
        pdot: pdot.as_ref().map(identity),
        det: identity(&det),
        hadamard: identity(&hadamard),
    })
}

/// The body velocity, `pdot` and the determinant must not depend on the group coordinates:
/// compared at sampled configurations with the group at the identity.
fn check_invariant(
    model: &Model,
    g: &Geometry,
    rates: &[String],
    exprs: &[Atom],
    identity: &dyn Fn(&Atom) -> Atom,
) -> Result<(), DeriveError> {
    let mut vars: Vec<Atom> = model.coordinates.iter().map(|q| model.var(q)).collect();
    vars.extend(rates.iter().map(|r| model.var(r)));
    vars.push(model.var(MOMENTUM));
    let n_sampled = vars.len();
    vars.extend(model.parameters.iter().map(|p| model.var(&p.name)));
    let at_identity: Vec<Atom> = exprs.iter().map(identity).collect();
    let mut rng = Lcg(0x9e0);
    let mut compared = 0;
    for _ in 0..16 {
        let mut vals: Vec<f64> = (0..n_sampled).map(|_| rng.sample() * 2.0 - 1.0).collect();
        vals.extend(model.parameters.iter().map(|p| p.typical));
        let (Some(a), Some(b)) = (
            eval_numeric(exprs, &vars, &vals),
            eval_numeric(&at_identity, &vars, &vals),
        ) else {
            continue;
        };
        if a.iter().chain(&b).any(|v| !v.is_finite()) {
            continue;
        }
        compared += 1;
        for (k, (x, y)) in a.iter().zip(&b).enumerate() {
            if (x - y).abs() > 1e-9 * (1.0 + x.abs().max(y.abs())) {
                let what = match k {
                    0 => "xi_x".to_string(),
                    1 => "xi_y".to_string(),
                    2 => "xi_theta".to_string(),
                    k if k + 1 == exprs.len() => "the determinant".to_string(),
                    _ => "pdot".to_string(),
                };
                let group: Vec<String> = g
                    .group
                    .iter()
                    .map(|&j| format!("{} = {:.3}", model.coordinates[j], vals[j]))
                    .collect();
                return Err(DeriveError::NotInvariant {
                    what,
                    at: group.join(", "),
                    value: *x,
                    identity: *y,
                });
            }
        }
        if compared == 4 {
            break;
        }
    }
    Ok(())
}

fn shape_args(model: &Model, g: &Geometry, args: &mut Vec<Arg>) {
    for &i in &g.shape {
        let q = &model.coordinates[i];
        args.push(state(
            q,
            format!("shape coordinate `{q}`"),
            &model.coordinate_units[i],
        ));
    }
}

const BODY: [&str; 3] = ["x", "y", "theta"];

/// The `Geometry` kind of [`derive_kernel`].
pub(super) fn derive_geometry(
    model: &Model,
    parts: &mut Parts,
    part: GeometryPart,
) -> Result<Vec<Atom>, DeriveError> {
    let g = geometry(model);
    let frame = format!(
        "body frame: origin ({}, {}), heading {}",
        g.frame_text[0], g.frame_text[1], g.frame_text[2]
    );
    parts.formula.push(frame);
    // the shape is every part's input but the frame's (which takes the configuration)
    let prepare = |parts: &mut Parts| -> Result<BodyVelocity, DeriveError> {
        shape_args(model, g, &mut parts.args);
        body_velocity(model)
    };
    let shape: Vec<&String> = g.shape.iter().map(|&i| &model.coordinates[i]).collect();
    Ok(match part {
        GeometryPart::Frame => {
            parts.args.extend(coord_args(model));
            for (n, d) in [("x", "origin x"), ("y", "origin y"), ("heading", "heading")] {
                parts.outputs.push((n.into(), format!("body frame {d}")));
            }
            vec![
                g.position[0].clone(),
                g.position[1].clone(),
                g.heading.clone(),
            ]
        }
        GeometryPart::Connection => {
            let bv = prepare(parts)?;
            parts
                .formula
                .push("xi = -A(r) rdot: A_ij = -d xi_i / d rdot_j".into());
            let a = connection_of(model, &bv);
            let mut ex = Vec::new();
            for (i, row) in a.into_iter().enumerate() {
                for (j, e) in row.into_iter().enumerate() {
                    parts.outputs.push((
                        format!("A_{}_{}", BODY[i], shape[j]),
                        format!("connection, body {} per unit `{}`", BODY[i], bv.rates[j]),
                    ));
                    ex.push(e);
                }
            }
            ex
        }
        GeometryPart::ConnectionPartials => {
            let bv = prepare(parts)?;
            parts
                .formula
                .push("dA_ij / dr_k, A_ij = -d xi_i / d rdot_j".into());
            let a = connection_of(model, &bv);
            let mut ex = Vec::new();
            for (i, row) in a.iter().enumerate() {
                for (j, e) in row.iter().enumerate() {
                    for r in &shape {
                        parts.outputs.push((
                            format!("dA_{}_{}_d_{r}", BODY[i], shape[j]),
                            format!("d A_{}_{} / d {r}", BODY[i], shape[j]),
                        ));
                        ex.push(e.derivative(model.sym(r)));
                    }
                }
            }
            ex
        }
        GeometryPart::Curvature => {
            let bv = prepare(parts)?;
            curvature(model, &shape, &bv, parts)
        }
        GeometryPart::Gamma => {
            let bv = prepare(parts)?;
            parts
                .formula
                .push("xi = -A(r) rdot + Gamma(r) p: Gamma_i = d xi_i / d p".into());
            let mut ex = Vec::new();
            for (i, x) in bv.xi.iter().enumerate() {
                ex.push(x.derivative(model.sym(MOMENTUM)));
                parts.outputs.push((
                    format!("Gamma_{}", BODY[i]),
                    format!("body {} per unit momentum `p`", BODY[i]),
                ));
            }
            ex
        }
        GeometryPart::MomentumRate => {
            let bv = prepare(parts)?;
            momentum_rate(model, &bv, parts)?
        }
        GeometryPart::Singular => {
            let bv = prepare(parts)?;
            parts.outputs.push((
                "det".into(),
                "the determinant the reconstruction divides by".into(),
            ));
            parts.outputs.push((
                "hadamard".into(),
                "the product of its rows' squared norms (|det|^2 <= hadamard)".into(),
            ));
            vec![bv.det.clone(), bv.hadamard.clone()]
        }
    })
}

/// The curvature: `-(dA_2/dr_1 - dA_1/dr_2) + [A_1, A_2]`.
fn curvature(model: &Model, shape: &[&String], bv: &BodyVelocity, parts: &mut Parts) -> Vec<Atom> {
    let a = connection_of(model, bv);
    let (r1, r2) = (model.sym(shape[0]), model.sym(shape[1]));
    let col = |j: usize| -> Vec<&Atom> { a.iter().map(|row| &row[j]).collect() };
    let (a1, a2) = (col(0), col(1));
    // [A_1, A_2] in se(2), (x, y, theta): (th2 y1 - th1 y2, th1 x2 - th2 x1, 0)
    let bracket = [
        a2[2] * a1[1] - a1[2] * a2[1],
        a1[2] * a2[0] - a2[2] * a1[0],
        Atom::num(0),
    ];
    parts.formula.push(format!(
        "F = -(dA_2/d{} - dA_1/d{}) + [A_1, A_2], A_j the column of `{}`",
        shape[0], shape[1], bv.rates[0]
    ));
    let mut ex = Vec::new();
    for i in 0..3 {
        let da = a2[i].derivative(r1) - a1[i].derivative(r2);
        ex.push(-da + &bracket[i]);
        parts.outputs.push((
            format!("F_{}", BODY[i]),
            format!("constraint curvature, body {}", BODY[i]),
        ));
    }
    ex
}

/// The connection `A_ij = -d xi_i / d rdot_j`, rows by body velocity.
fn connection_of(model: &Model, bv: &BodyVelocity) -> Vec<Vec<Atom>> {
    bv.xi
        .iter()
        .map(|x| {
            bv.rates
                .iter()
                .map(|r| -x.derivative(model.sym(r)))
                .collect()
        })
        .collect()
}

/// `pdot = sum_{a <= b} c_ab z_a z_b` over `z = (rdot, p)`: each coefficient by second
/// derivatives, after checking that `pdot` is such a quadratic form.
fn momentum_rate(
    model: &Model,
    bv: &BodyVelocity,
    parts: &mut Parts,
) -> Result<Vec<Atom>, DeriveError> {
    let pdot = bv.pdot.clone().ok_or(DeriveError::NoMomentum)?;
    let mut z: Vec<String> = bv.rates.clone();
    z.push(MOMENTUM.to_string());
    let mut ex = Vec::new();
    let mut quad = Atom::num(0);
    for a in 0..z.len() {
        for b in a..z.len() {
            let d2 = pdot
                .derivative(model.sym(&z[a]))
                .derivative(model.sym(&z[b]));
            let c = if a == b { d2 / Atom::num(2) } else { d2 };
            quad += &c * model.var(&z[a]) * model.var(&z[b]);
            parts.outputs.push((
                format!("pdot_{}_{}", z[a], z[b]),
                format!("coefficient of `{}*{}` in pdot", z[a], z[b]),
            ));
            ex.push(c);
        }
    }
    // the remainder must vanish: pdot is homogeneous of degree two in (rdot, p)
    let g = geometry(model);
    let mut vars: Vec<Atom> = g
        .shape
        .iter()
        .map(|&i| model.var(&model.coordinates[i]))
        .collect();
    vars.extend(z.iter().map(|n| model.var(n)));
    let n_sampled = vars.len();
    vars.extend(model.parameters.iter().map(|p| model.var(&p.name)));
    let mut rng = Lcg(0x9e1);
    for _ in 0..4 {
        let mut vals: Vec<f64> = (0..n_sampled).map(|_| rng.sample() * 2.0 - 1.0).collect();
        vals.extend(model.parameters.iter().map(|p| p.typical));
        if let Some(v) = eval_numeric(&[pdot.clone(), quad.clone()], &vars, &vals) {
            if v.iter().all(|x| x.is_finite()) && (v[0] - v[1]).abs() > 1e-9 * (1.0 + v[0].abs()) {
                return Err(DeriveError::NotQuadratic {
                    value: v[0],
                    quadratic: v[1],
                });
            }
        }
    }
    parts
        .formula
        .push("pdot = sum_{a <= b} c_ab z_a z_b, z = (rdot, p); fixed platform".into());
    Ok(ex)
}
