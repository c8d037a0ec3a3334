//! Symbolic derivation: from a [`Model`] to kernel expressions ([`KernelIr`]).
//!
//! Everything here is generic in the model. Notation: coordinates `q` (n of them), constraint
//! one-forms `A(q) qdot = 0` (r rows), a chart of m = n - r quasi-velocities `u = C(q) qdot`.
//!
//! * **Fields.** `[A; C] qdot = [0; u]` gives `qdot = S(q) u`; `S` is the last m columns of
//!   `[A; C]^-1`, by cofactors, so every entry is `polynomial / det[A; C]`.
//! * **Lagrange-d'Alembert.** `E_i = d/dt dL/dqdot_i - dL/dq_i - Q_i`; the reduced equations are
//!   `R_k = sum_i S_ik E_i = 0`, with `qdot = S u`, `qddot = S udot + Sdot u`.
//! * **Gibbs-Appell.** `R_k = dS_app/d udot_k - sum_i S_ik Q_i`, same substitution.
//! * Both are linear in `udot`: `K udot = f`, solved by Cramer's rule for the free velocities.
//! * **Momentum along a field `F`** (Bloch-Krishnaprasad-Marsden-Murray):
//!   `p = <dL/dqdot, F>`, `pdot = <dL/dq + Q, F> + <dL/dqdot, dF/dt>`.

use symbolica::atom::{Atom, AtomCore};
use symbolica::evaluate::OptimizationSettings;

use crate::model::{
    self, acceleration_name, derivative_name, sym, var, velocity_name, KernelKind, KernelSpec,
    Model, Route,
};

/// Where a kernel argument comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum ArgGroup {
    Param,
    State,
}

#[derive(Debug, Clone)]
pub struct Arg {
    pub name: String,
    pub doc: String,
    pub unit: String,
    pub group: ArgGroup,
}

/// A kernel ready for emission: named inputs, named outputs and one expression per output.
#[derive(Debug, Clone)]
pub struct KernelIr {
    pub name: String,
    pub doc: String,
    pub formula: Vec<String>,
    pub args: Vec<Arg>,
    pub outputs: Vec<(String, String)>,
    pub exprs: Vec<Atom>,
}

fn mat_det(m: &[Vec<Atom>]) -> Atom {
    let n = m.len();
    if n == 1 {
        return m[0][0].clone();
    }
    if n == 2 {
        return &m[0][0] * &m[1][1] - &m[0][1] * &m[1][0];
    }
    let mut out = Atom::num(0);
    for (j, a) in m[0].iter().enumerate() {
        if a.is_zero() {
            continue;
        }
        let minor: Vec<Vec<Atom>> = m[1..]
            .iter()
            .map(|row| {
                row.iter()
                    .enumerate()
                    .filter(|(c, _)| *c != j)
                    .map(|(_, x)| x.clone())
                    .collect()
            })
            .collect();
        let term = a * mat_det(&minor);
        out = if j % 2 == 0 { out + term } else { out - term };
    }
    out
}

fn minor(m: &[Vec<Atom>], row: usize, col: usize) -> Vec<Vec<Atom>> {
    m.iter()
        .enumerate()
        .filter(|(r, _)| *r != row)
        .map(|(_, rw)| {
            rw.iter()
                .enumerate()
                .filter(|(c, _)| *c != col)
                .map(|(_, x)| x.clone())
                .collect()
        })
        .collect()
}

/// `[A; C]` for a chart.
fn chart_matrix(model: &Model, chart: usize) -> Vec<Vec<Atom>> {
    model
        .constraints
        .iter()
        .map(|(_, row)| row.clone())
        .chain(model.charts[chart].forms.iter().cloned())
        .collect()
}

/// The chart's fields: `S[i][k]`, coordinate velocity i per unit of chart velocity k.
pub fn chart_fields(model: &Model, chart: usize) -> Vec<Vec<Atom>> {
    let b = chart_matrix(model, chart);
    let n = b.len();
    let r = model.constraints.len();
    let m = n - r;
    let det = mat_det(&b);
    let inv_det = Atom::num(1) / det;
    (0..n)
        .map(|i| {
            (0..m)
                .map(|k| {
                    let row = r + k;
                    let c = mat_det(&minor(&b, row, i));
                    if c.is_zero() {
                        return Atom::num(0);
                    }
                    let c = if (row + i).is_multiple_of(2) { c } else { -c };
                    c * &inv_det
                })
                .collect()
        })
        .collect()
}

/// Numeric evaluation at one point, for validation (not for emitted code).
pub fn eval_numeric(exprs: &[Atom], vars: &[Atom], vals: &[f64]) -> Option<Vec<f64>> {
    let ev = Atom::evaluator_multiple(exprs, vars)
        .optimization_settings(
            OptimizationSettings::default()
                .horner_iterations(0)
                .cores(1),
        )
        .build()
        .ok()?;
    let mut ev = ev.map_coeff(&|c| c.re.to_f64());
    let mut out = vec![0.0; exprs.len()];
    ev.evaluate(vals, &mut out);
    Some(out)
}

/// A small deterministic generator for sample points.
pub struct Lcg(pub u64);
impl Lcg {
    pub fn sample(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
    }
}

/// Does `[A; C]` have full rank at some sampled configuration (typical parameters)?
pub fn chart_is_regular_somewhere(model: &Model, chart: usize) -> bool {
    let det = mat_det(&chart_matrix(model, chart));
    let mut vars: Vec<Atom> = model.coordinates.iter().map(|q| var(q)).collect();
    vars.extend(model.parameters.iter().map(|p| var(&p.name)));
    let mut rng = Lcg(0x5eed);
    for _ in 0..8 {
        let mut vals: Vec<f64> = model
            .coordinates
            .iter()
            .map(|_| rng.sample() * 6.0 - 3.0)
            .collect();
        vals.extend(model.parameters.iter().map(|p| p.typical));
        match eval_numeric(std::slice::from_ref(&det), &vars, &vals) {
            Some(v) if v[0].is_finite() && v[0].abs() > 1e-9 => return true,
            _ => {}
        }
    }
    false
}

/// The substitution `qdot = S u`, `qddot = S udot + Sdot u` for one chart.
struct ChartSubs {
    s: Vec<Vec<Atom>>,
    u: Vec<String>,
    udot: Vec<String>,
    qdot: Vec<Atom>,
    qddot: Vec<Atom>,
}

impl ChartSubs {
    fn new(model: &Model, chart: usize) -> Result<Self, String> {
        let s = chart_fields(model, chart);
        let u: Vec<String> = model.charts[chart].velocities.clone();
        let udot: Vec<String> = u.iter().map(|x| derivative_name(x)).collect();
        let n = model.coordinates.len();
        let qdot: Vec<Atom> = (0..n)
            .map(|i| sum((0..u.len()).map(|k| &s[i][k] * var(&u[k]))))
            .collect();
        let mut this = ChartSubs {
            s,
            u,
            udot,
            qdot,
            qddot: Vec::new(),
        };
        let mut qddot = Vec::new();
        for i in 0..n {
            let mut acc = Atom::num(0);
            for k in 0..this.u.len() {
                if this.s[i][k].is_zero() {
                    continue;
                }
                let ds = model::dt(&this.s[i][k], &model.coordinates, &model.inputs)?;
                let ds = this.sub_qdot(model, &ds);
                acc = acc + &this.s[i][k] * var(&this.udot[k]) + ds * var(&this.u[k]);
            }
            qddot.push(acc);
        }
        this.qddot = qddot;
        Ok(this)
    }
    fn sub_qdot(&self, model: &Model, e: &Atom) -> Atom {
        let mut e = e.clone();
        for (i, q) in model.coordinates.iter().enumerate() {
            e = e.replace(var(&velocity_name(q))).with(self.qdot[i].clone());
        }
        e
    }
    fn sub_all(&self, model: &Model, e: &Atom) -> Atom {
        let mut e = e.clone();
        for (i, q) in model.coordinates.iter().enumerate() {
            e = e
                .replace(var(&acceleration_name(q)))
                .with(self.qddot[i].clone());
        }
        self.sub_qdot(model, &e)
    }
}

fn sum<I: IntoIterator<Item = Atom>>(it: I) -> Atom {
    let mut out = Atom::num(0);
    for a in it {
        if !a.is_zero() {
            out += a;
        }
    }
    out
}

fn subst(e: &Atom, name: &str, with: &Atom) -> Atom {
    e.replace(var(name)).with(with.clone())
}

/// Reduced equations `R_k` (k over all chart velocities), linear in the chart accelerations.
fn reduced_equations(model: &Model, cs: &ChartSubs, route: Route) -> Result<Vec<Atom>, String> {
    let n = model.coordinates.len();
    let m = cs.u.len();
    match route {
        Route::Lagrange => {
            let l = &model.lagrangian;
            let mut e = Vec::with_capacity(n);
            for (i, q) in model.coordinates.iter().enumerate() {
                let dldv = l.derivative(sym(&velocity_name(q)));
                let ddt = model::dt(&dldv, &model.coordinates, &model.inputs)?;
                let ei = ddt - l.derivative(sym(q)) - &model.forces[i];
                e.push(cs.sub_all(model, &ei));
            }
            Ok((0..m)
                .map(|k| {
                    sum((0..n)
                        .filter(|i| !cs.s[*i][k].is_zero())
                        .map(|i| &cs.s[i][k] * &e[i]))
                })
                .collect())
        }
        Route::Appell => {
            let (sa, qa) = model.appellian.as_ref().ok_or("no appellian")?;
            let sa = cs.sub_all(model, sa);
            Ok((0..m)
                .map(|k| {
                    let gen_force = sum((0..n).map(|i| &cs.s[i][k] * cs.sub_qdot(model, &qa[i])));
                    sa.derivative(sym(&cs.udot[k])) - gen_force
                })
                .collect())
        }
    }
}

/// Solve the reduced equations for the free chart accelerations (Cramer's rule).
/// Returns one expression per free index, in order.
fn solve_free(cs: &ChartSubs, r: &[Atom], free: &[usize]) -> Result<Vec<Atom>, String> {
    if free.len() > 3 {
        return Err(format!(
            "{} free chart velocities: at most 3 are supported",
            free.len()
        ));
    }
    let zero = Atom::num(0);
    let kmat: Vec<Vec<Atom>> = free
        .iter()
        .map(|&a| {
            free.iter()
                .map(|&b| r[a].derivative(sym(&cs.udot[b])))
                .collect()
        })
        .collect();
    let rhs: Vec<Atom> = free
        .iter()
        .map(|&a| {
            let mut e = r[a].clone();
            for &b in free {
                e = subst(&e, &cs.udot[b], &zero);
            }
            -e
        })
        .collect();
    let inv_det = Atom::num(1) / mat_det(&kmat);
    Ok((0..free.len())
        .map(|l| {
            let mut ml = kmat.clone();
            for (row, f) in ml.iter_mut().zip(&rhs) {
                row[l] = f.clone();
            }
            mat_det(&ml) * &inv_det
        })
        .collect())
}

/// Time derivative along solutions: coordinates through `S u`, chart velocities through the
/// solved accelerations (or the prescribed ones), inputs through their declared derivatives.
fn flow_dt(model: &Model, cs: &ChartSubs, e: &Atom, udot: &[Atom]) -> Result<Atom, String> {
    let mut out = Atom::num(0);
    for (i, q) in model.coordinates.iter().enumerate() {
        let d = e.derivative(sym(q));
        if !d.is_zero() {
            out += d * &cs.qdot[i];
        }
    }
    for (k, u) in cs.u.iter().enumerate() {
        let d = e.derivative(sym(u));
        if !d.is_zero() {
            out += d * &udot[k];
        }
    }
    for inp in &model.inputs {
        let d = e.derivative(sym(&inp.name));
        if d.is_zero() {
            continue;
        }
        match inp.derivative {
            Some(j) => out += d * var(&model.inputs[j].name),
            None => return Err(format!("input `{}` has no declared derivative", inp.name)),
        }
    }
    Ok(out)
}

fn param_args(model: &Model) -> Vec<Arg> {
    model
        .parameters
        .iter()
        .map(|p| Arg {
            name: p.name.clone(),
            doc: p.doc.clone(),
            unit: p.unit.clone(),
            group: ArgGroup::Param,
        })
        .collect()
}

fn state(name: &str, doc: String, unit: &str) -> Arg {
    Arg {
        name: name.to_string(),
        doc,
        unit: unit.to_string(),
        group: ArgGroup::State,
    }
}

fn coord_args(model: &Model) -> Vec<Arg> {
    model
        .coordinates
        .iter()
        .zip(&model.coordinate_units)
        .map(|(q, u)| state(q, format!("coordinate `{q}`"), u))
        .collect()
}

fn rate_unit(u: &str) -> String {
    if u.is_empty() {
        String::new()
    } else {
        format!("{u}/s")
    }
}

fn qdot_args(model: &Model) -> Vec<Arg> {
    model
        .coordinates
        .iter()
        .zip(&model.coordinate_units)
        .map(|(q, u)| {
            state(
                &velocity_name(q),
                format!("velocity of `{q}`"),
                &rate_unit(u),
            )
        })
        .collect()
}

fn input_args(model: &Model, spec: &KernelSpec) -> Vec<Arg> {
    model
        .inputs
        .iter()
        .enumerate()
        .filter(|(i, _)| !spec.set.iter().any(|(j, _)| j == i))
        .map(|(_, inp)| state(&inp.name, inp.doc.clone(), &inp.unit))
        .collect()
}

fn apply_set(spec: &KernelSpec, model: &Model, exprs: Vec<Atom>) -> Vec<Atom> {
    exprs
        .into_iter()
        .map(|mut e| {
            for (i, v) in &spec.set {
                e = subst(&e, &model.inputs[*i].name, v);
            }
            e
        })
        .collect()
}

fn chart_vel_doc(model: &Model, chart: usize, k: usize) -> String {
    let c = &model.charts[chart];
    format!("chart `{}` velocity `{}`", c.name, c.velocities[k])
}

/// Derive one kernel.
pub fn derive_kernel(model: &Model, spec: &KernelSpec) -> Result<KernelIr, String> {
    model::enter(&format!("shoal_model_{}", model.name));
    let mut args = param_args(model);
    let mut outputs = Vec::new();
    let mut formula = Vec::new();
    let exprs: Vec<Atom>;
    match &spec.kind {
        KernelKind::Momentum { chart, field } => {
            let s = chart_fields(model, *chart);
            args.extend(coord_args(model));
            args.extend(qdot_args(model));
            let p =
                sum(model.coordinates.iter().enumerate().map(|(i, q)| {
                    model.lagrangian.derivative(sym(&velocity_name(q))) * &s[i][*field]
                }));
            let u = &model.charts[*chart].velocities[*field];
            formula.push(format!(
                "p = <dL/dqdot, F_{u}>, F_{u} the field of `{u}` in chart `{}`",
                model.charts[*chart].name
            ));
            outputs.push((
                "p".to_string(),
                format!("momentum along the field of `{u}`"),
            ));
            exprs = vec![p];
        }
        KernelKind::MomentumEquation {
            chart,
            field,
            momentum,
        } => {
            let cs = ChartSubs::new(model, *chart)?;
            args.extend(coord_args(model));
            for (k, u) in cs.u.iter().enumerate() {
                if k != *field {
                    args.push(state(u, chart_vel_doc(model, *chart, k), ""));
                }
            }
            args.push(state(
                momentum,
                format!("momentum along the field of `{}`", cs.u[*field]),
                "",
            ));
            let l = &model.lagrangian;
            let n = model.coordinates.len();
            let f: Vec<&Atom> = (0..n).map(|i| &cs.s[i][*field]).collect();
            let mut pdot = Atom::num(0);
            let mut p = Atom::num(0);
            for (i, q) in model.coordinates.iter().enumerate() {
                if f[i].is_zero() {
                    continue;
                }
                let dl_dq = l.derivative(sym(q)) + &model.forces[i];
                let dl_dv = l.derivative(sym(&velocity_name(q)));
                let df = model::dt(f[i], &model.coordinates, &model.inputs)?;
                pdot = pdot + dl_dq * f[i] + &dl_dv * df;
                p += dl_dv * f[i];
            }
            let pdot = cs.sub_qdot(model, &pdot);
            let p = cs.sub_qdot(model, &p);
            let uf = &cs.u[*field];
            let b = p.derivative(sym(uf));
            let a = subst(&p, uf, &Atom::num(0));
            let w = (var(momentum) - a) / b;
            let mut ex = vec![subst(&pdot, uf, &w)];
            outputs.push((derivative_name(momentum), format!("rate of `{momentum}`")));
            for (i, q) in model.coordinates.iter().enumerate() {
                ex.push(subst(&cs.qdot[i], uf, &w));
                outputs.push((velocity_name(q), format!("reconstructed velocity of `{q}`")));
            }
            formula.push(format!("{momentum} = <dL/dqdot, F>, F the field of `{uf}`"));
            formula.push(format!(
                "{}dot = <dL/dq + Q, F> + <dL/dqdot, dF/dt>",
                momentum
            ));
            exprs = ex;
        }
        KernelKind::Accelerations {
            chart,
            route,
            prescribed,
        } => {
            let cs = ChartSubs::new(model, *chart)?;
            args.extend(coord_args(model));
            for (k, u) in cs.u.iter().enumerate() {
                args.push(state(u, chart_vel_doc(model, *chart, k), ""));
            }
            for &k in prescribed {
                args.push(state(
                    &cs.udot[k],
                    format!("prescribed derivative of `{}`", cs.u[k]),
                    "",
                ));
            }
            let r = reduced_equations(model, &cs, *route)?;
            let free: Vec<usize> = (0..cs.u.len())
                .filter(|k| !prescribed.contains(k))
                .collect();
            let sol = solve_free(&cs, &r, &free)?;
            let mut ex = Vec::new();
            for (j, &k) in free.iter().enumerate() {
                outputs.push((cs.udot[k].clone(), format!("derivative of `{}`", cs.u[k])));
                ex.push(sol[j].clone());
            }
            for (i, q) in model.coordinates.iter().enumerate() {
                outputs.push((velocity_name(q), format!("reconstructed velocity of `{q}`")));
                ex.push(cs.qdot[i].clone());
            }
            formula.push(route_formula(*route));
            exprs = ex;
        }
        KernelKind::ControlAffine {
            chart,
            route,
            target,
            affine_in,
        } => {
            let cs = ChartSubs::new(model, *chart)?;
            args.extend(coord_args(model));
            for (k, u) in cs.u.iter().enumerate() {
                args.push(state(u, chart_vel_doc(model, *chart, k), ""));
            }
            let r = reduced_equations(model, &cs, *route)?;
            let free: Vec<usize> = (0..cs.u.len()).collect();
            let udot = solve_free(&cs, &r, &free)?;
            let qd = cs.qdot[*target].clone();
            let qdd = flow_dt(model, &cs, &qd, &udot)?;
            let mut drift = qdd.clone();
            for &a in affine_in {
                drift = subst(&drift, &model.inputs[a].name, &Atom::num(0));
            }
            let tq = &model.coordinates[*target];
            let mut ex = vec![drift];
            outputs.push((
                spec.outputs[0].clone(),
                format!("drift of `{}`", acceleration_name(tq)),
            ));
            for (j, &a) in affine_in.iter().enumerate() {
                ex.push(qdd.derivative(sym(&model.inputs[a].name)));
                outputs.push((
                    spec.outputs[j + 1].clone(),
                    format!(
                        "coefficient of `{}` in `{}`",
                        model.inputs[a].name,
                        acceleration_name(tq)
                    ),
                ));
            }
            let ins: Vec<&str> = affine_in
                .iter()
                .map(|&a| model.inputs[a].name.as_str())
                .collect();
            formula.push(format!(
                "{} = {} + {}",
                acceleration_name(tq),
                spec.outputs[0],
                spec.outputs[1..]
                    .iter()
                    .zip(&ins)
                    .map(|(c, i)| format!("{c} {i}"))
                    .collect::<Vec<_>>()
                    .join(" + ")
            ));
            formula.push(route_formula(*route));
            exprs = ex;
        }
        KernelKind::Coupling {
            chart,
            route,
            prescribed,
            momentum_of,
            affine_in,
        } => {
            let cs = ChartSubs::new(model, *chart)?;
            args.extend(coord_args(model));
            for (k, u) in cs.u.iter().enumerate() {
                args.push(state(u, chart_vel_doc(model, *chart, k), ""));
            }
            for &k in prescribed {
                args.push(state(
                    &cs.udot[k],
                    format!("prescribed derivative of `{}`", cs.u[k]),
                    "",
                ));
            }
            let r = reduced_equations(model, &cs, *route)?;
            let free: Vec<usize> = (0..cs.u.len())
                .filter(|k| !prescribed.contains(k))
                .collect();
            let sol = solve_free(&cs, &r, &free)?;
            let mut udot: Vec<Atom> = cs.udot.iter().map(|n| var(n)).collect();
            for (j, &k) in free.iter().enumerate() {
                udot[k] = sol[j].clone();
            }
            let zero_affine = |e: &Atom| {
                let mut e = e.clone();
                for &a in affine_in {
                    e = subst(&e, &model.inputs[a].name, &Atom::num(0));
                }
                e
            };
            let mut ex = Vec::new();
            let an: Vec<&str> = affine_in
                .iter()
                .map(|&a| model.inputs[a].name.as_str())
                .collect();
            for &k in &free {
                let name = &cs.udot[k];
                ex.push(zero_affine(&udot[k]));
                outputs.push((
                    format!("{name}_0"),
                    format!("`{name}` at zero `{}`", an.join("`, `")),
                ));
                for a in &an {
                    ex.push(udot[k].derivative(sym(a)));
                    outputs.push((format!("{name}_{a}"), format!("d `{name}` / d `{a}`")));
                }
            }
            for &mo in momentum_of {
                let mname = &model.inputs[mo].name;
                let p = cs.sub_qdot(model, &model.lagrangian.derivative(sym(mname)));
                let dp = flow_dt(model, &cs, &p, &udot)?;
                ex.push(p.clone());
                outputs.push((
                    format!("p_{mname}"),
                    format!("linear momentum dL/d`{mname}`"),
                ));
                ex.push(zero_affine(&dp));
                outputs.push((
                    format!("dp_{mname}_0"),
                    format!("its rate at zero `{}`", an.join("`, `")),
                ));
                for a in &an {
                    ex.push(dp.derivative(sym(a)));
                    outputs.push((format!("dp_{mname}_{a}"), format!("d rate / d `{a}`")));
                }
            }
            for (i, q) in model.coordinates.iter().enumerate() {
                outputs.push((velocity_name(q), format!("reconstructed velocity of `{q}`")));
                ex.push(cs.qdot[i].clone());
            }
            formula.push(route_formula(*route));
            formula.push("p = dL/d(platform velocity); rate and accelerations are affine in the platform acceleration".into());
            exprs = ex;
        }
        KernelKind::Expressions { exprs: list } => {
            args.extend(coord_args(model));
            args.extend(qdot_args(model));
            for (n, _) in list {
                outputs.push((n.clone(), format!("model expression `{n}`")));
            }
            formula.push("named expressions from the model file".into());
            exprs = list.iter().map(|(_, e)| e.clone()).collect();
        }
        KernelKind::Constraints => {
            args.extend(coord_args(model));
            args.extend(qdot_args(model));
            let mut ex = Vec::new();
            for (name, row) in &model.constraints {
                ex.push(sum(model
                    .coordinates
                    .iter()
                    .enumerate()
                    .map(|(i, q)| &row[i] * var(&velocity_name(q)))));
                outputs.push((name.clone(), format!("residual of constraint `{name}`")));
            }
            formula.push("omega_k . qdot for each constraint one-form".into());
            exprs = ex;
        }
        KernelKind::Partials { chart, of, wrt } => {
            let cs = ChartSubs::new(model, *chart)?;
            args.extend(coord_args(model));
            for (k, u) in cs.u.iter().enumerate() {
                args.push(state(u, chart_vel_doc(model, *chart, k), ""));
            }
            let mut ex = Vec::new();
            for &i in of {
                let qd = velocity_name(&model.coordinates[i]);
                ex.push(cs.qdot[i].clone());
                outputs.push((qd.clone(), format!("reconstructed `{qd}`")));
                for w in wrt {
                    let wn = match w {
                        model::Wrt::Coordinate(j) => model.coordinates[*j].clone(),
                        model::Wrt::ChartVelocity(k) => cs.u[*k].clone(),
                    };
                    ex.push(cs.qdot[i].derivative(sym(&wn)));
                    outputs.push((
                        format!("d_{qd}_d_{wn}"),
                        format!("partial derivative of `{qd}` by `{wn}`"),
                    ));
                }
            }
            formula.push(format!(
                "qdot = S(q) u in chart `{}`, and its partial derivatives",
                model.charts[*chart].name
            ));
            exprs = ex;
        }
        KernelKind::Determinant { chart } => {
            args.extend(coord_args(model));
            outputs.push((
                "det".to_string(),
                format!("det [A; C] of chart `{}`", model.charts[*chart].name),
            ));
            formula.push("det [constraints; chart forms]".into());
            exprs = vec![mat_det(&chart_matrix(model, *chart))];
        }
        KernelKind::Points { points } => {
            args.extend(coord_args(model));
            let mut ex = Vec::new();
            for (n, x, y) in points {
                outputs.push((format!("{n}_x"), format!("point `{n}`, x")));
                ex.push(x.clone());
                outputs.push((format!("{n}_y"), format!("point `{n}`, y")));
                ex.push(y.clone());
            }
            formula.push("points of the model's [drawing] section".into());
            exprs = ex;
        }
    }
    let mut exprs = apply_set(spec, model, exprs);
    if !spec.keep.is_empty() {
        let mut kept = Vec::new();
        for name in &spec.keep {
            let i = outputs.iter().position(|(o, _)| o == name).ok_or_else(|| {
                let all: Vec<&str> = outputs.iter().map(|(o, _)| o.as_str()).collect();
                format!(
                    "`keep` names `{name}`, which is not an output of this kernel (outputs: {})",
                    all.join(", ")
                )
            })?;
            kept.push((outputs[i].clone(), exprs[i].clone()));
        }
        (outputs, exprs) = kept.into_iter().unzip();
    }
    // Inputs enter a kernel's signature only if its expressions use them.
    let used: std::collections::HashSet<String> = exprs
        .iter()
        .flat_map(|e| e.get_all_symbols(false))
        .map(|s| s.get_stripped_name().to_string())
        .collect();
    args.extend(
        input_args(model, spec)
            .into_iter()
            .filter(|a| used.contains(&a.name)),
    );
    for (i, v) in &spec.set {
        formula.push(format!("with {} = {}", model.inputs[*i].name, v));
    }
    Ok(KernelIr {
        name: spec.name.clone(),
        doc: spec.doc.clone(),
        formula,
        args,
        outputs,
        exprs,
    })
}

fn route_formula(route: Route) -> String {
    match route {
        Route::Lagrange => {
            "Lagrange-d'Alembert: sum_i S_ik (d/dt dL/dqdot_i - dL/dq_i - Q_i) = 0, qdot = S u"
                .into()
        }
        Route::Appell => "Gibbs-Appell: dS/d(udot_k) = sum_i S_ik Q_i, qdot = S u".into(),
    }
}
