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

use std::collections::HashMap;
use std::rc::Rc;

use symbolica::atom::{Atom, AtomCore};

use crate::linalg::mat_det;
pub use crate::linalg::{eval_numeric, Lcg};

mod geometry;
pub use crate::model::MOMENTUM;

use crate::model::{
    self, acceleration_name, derivative_name, velocity_name, KernelKind, KernelSpec, Model, Route,
};

/// Why a kernel could not be derived.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeriveError {
    #[error("route `appell` needs an [appellian] section")]
    NoAppellian,
    #[error("input `{input}` has no declared derivative")]
    NoDerivative { input: String },
    #[error("`keep` names `{name}`, which is not an output of this kernel (outputs: {outputs})")]
    Keep { name: String, outputs: String },
    /// A total time derivative that the model cannot take (see [`model::dt`]).
    #[error("{0}")]
    TimeDerivative(String),
    /// The `[geometry]`'s body velocity depends on the group coordinates.
    #[error("[geometry]: {what} depends on the group coordinates ({at}: {value} against {identity} at the identity); the constraints and the frame must be invariant under the plane's rigid motions")]
    NotInvariant {
        what: String,
        at: String,
        value: f64,
        identity: f64,
    },
    #[error("[geometry]: the momentum's rate is not a quadratic form in the shape velocities and p ({value} against {quadratic}): a potential or a force acts along the momentum's field")]
    NotQuadratic { value: f64, quadratic: f64 },
    #[error("[geometry]: `momentum_rate` needs `momentum` in [geometry]")]
    NoMomentum,
}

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

/// Does `[A; C]` have full rank at some sampled configuration (typical parameters)?
pub fn chart_is_regular_somewhere(model: &Model, chart: usize) -> bool {
    let mut vars: Vec<Atom> = model.coordinates.iter().map(|q| model.var(q)).collect();
    vars.extend(model.parameters.iter().map(|p| model.var(&p.name)));
    let fixed: Vec<f64> = model.parameters.iter().map(|p| p.typical).collect();
    crate::linalg::regular_somewhere(
        &chart_matrix(model, chart),
        &vars,
        model.coordinates.len(),
        &fixed,
    )
}

/// The substitution `qdot = S u`, `qddot = S udot + Sdot u` for one chart.
pub(crate) struct ChartSubs {
    s: Vec<Vec<Atom>>,
    u: Vec<String>,
    udot: Vec<String>,
    qdot: Vec<Atom>,
    qddot: Vec<Atom>,
}

impl ChartSubs {
    fn new(model: &Model, chart: usize) -> Result<Self, DeriveError> {
        let s = chart_fields(model, chart);
        let u: Vec<String> = model.charts[chart].velocities.clone();
        let udot: Vec<String> = u.iter().map(|x| derivative_name(x)).collect();
        let n = model.coordinates.len();
        let qdot: Vec<Atom> = (0..n)
            .map(|i| sum((0..u.len()).map(|k| &s[i][k] * model.var(&u[k]))))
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
                let ds = model::dt(
                    &model.namespace,
                    &this.s[i][k],
                    &model.coordinates,
                    &model.inputs,
                )
                .map_err(DeriveError::TimeDerivative)?;
                let ds = this.sub_qdot(model, &ds);
                acc = acc + &this.s[i][k] * model.var(&this.udot[k]) + ds * model.var(&this.u[k]);
            }
            qddot.push(acc);
        }
        this.qddot = qddot;
        Ok(this)
    }
    fn sub_qdot(&self, model: &Model, e: &Atom) -> Atom {
        let mut e = e.clone();
        for (i, q) in model.coordinates.iter().enumerate() {
            e = e
                .replace(model.var(&velocity_name(q)))
                .with(self.qdot[i].clone());
        }
        e
    }
    fn sub_all(&self, model: &Model, e: &Atom) -> Atom {
        let mut e = e.clone();
        for (i, q) in model.coordinates.iter().enumerate() {
            e = e
                .replace(model.var(&acceleration_name(q)))
                .with(self.qddot[i].clone());
        }
        self.sub_qdot(model, &e)
    }
}

/// Chart substitutions, reduced equations and solved accelerations, shared by the kernels of
/// one model (an accelerations kernel and its coupling kernel solve the same system). Each
/// [`Model`] keeps one in its memo (`Model::memo`): memoization of pure functions of the model.
/// Chart, route, free chart velocities, bordered coordinates.
type SolutionKey = (usize, Route, Vec<usize>, Vec<usize>);

/// A chart's substitution, its free velocities, and their solved accelerations.
type Solved = (Rc<ChartSubs>, Vec<usize>, Vec<Atom>);

/// What the derivation of one model's kernels has solved so far (see [`cache_hits`]).
#[derive(Default, Clone)]
pub struct Derivations {
    subs: HashMap<usize, Rc<ChartSubs>>,
    reduced: HashMap<(usize, Route), Rc<Vec<Atom>>>,
    solved: HashMap<SolutionKey, Rc<Vec<Atom>>>,
    hits: usize,
}

impl std::fmt::Debug for Derivations {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Derivations")
            .field("charts", &self.subs.len())
            .field("reduced", &self.reduced.len())
            .field("solved", &self.solved.len())
            .field("hits", &self.hits)
            .finish()
    }
}

fn with_cache<T>(model: &Model, f: impl FnOnce(&mut Derivations) -> T) -> T {
    let mut slot = model.memo.0.borrow_mut();
    let memo = slot.get_or_insert_with(|| Box::new(Derivations::default()));
    f(memo
        .downcast_mut::<Derivations>()
        .expect("only the derivation keeps a memo on the model"))
}

/// Forget the model's cached chart solutions (for timing the derivation from scratch).
pub fn clear_cache(model: &Model) {
    *model.memo.0.borrow_mut() = None;
}

/// How many chart solutions the model's kernels have shared so far.
pub fn cache_hits(model: &Model) -> usize {
    with_cache(model, |c| c.hits)
}

fn cached_subs(model: &Model, chart: usize) -> Result<Rc<ChartSubs>, DeriveError> {
    if let Some(cs) = with_cache(model, |c| c.subs.get(&chart).cloned()) {
        with_cache(model, |c| c.hits += 1);
        return Ok(cs);
    }
    let cs = Rc::new(ChartSubs::new(model, chart)?);
    with_cache(model, |c| c.subs.insert(chart, cs.clone()));
    Ok(cs)
}

fn cached_reduced(model: &Model, chart: usize, route: Route) -> Result<Rc<Vec<Atom>>, DeriveError> {
    if let Some(r) = with_cache(model, |c| c.reduced.get(&(chart, route)).cloned()) {
        with_cache(model, |c| c.hits += 1);
        return Ok(r);
    }
    let cs = cached_subs(model, chart)?;
    let r = Rc::new(reduced_equations(model, &cs, route)?);
    with_cache(model, |c| c.reduced.insert((chart, route), r.clone()));
    Ok(r)
}

/// The free chart accelerations of `chart` under `route`, the others prescribed.
fn cached_solution(
    model: &Model,
    chart: usize,
    route: Route,
    free: &[usize],
    bordered: &[usize],
) -> Result<Rc<Vec<Atom>>, DeriveError> {
    let key = (chart, route, free.to_vec(), bordered.to_vec());
    if let Some(s) = with_cache(model, |c| c.solved.get(&key).cloned()) {
        with_cache(model, |c| c.hits += 1);
        return Ok(s);
    }
    let cs = cached_subs(model, chart)?;
    let r = cached_reduced(model, chart, route)?;
    let s = Rc::new(if bordered.is_empty() {
        solve_free(model, &cs, &r, free)?
    } else {
        solve_bordered(model, &cs, &r, free, bordered)
    });
    with_cache(model, |c| c.solved.insert(key, s.clone()));
    Ok(s)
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

fn subst(model: &Model, e: &Atom, name: &str, with: &Atom) -> Atom {
    e.replace(model.var(name)).with(with.clone())
}

/// Reduced equations `R_k` (k over all chart velocities), linear in the chart accelerations.
fn reduced_equations(
    model: &Model,
    cs: &ChartSubs,
    route: Route,
) -> Result<Vec<Atom>, DeriveError> {
    let n = model.coordinates.len();
    let m = cs.u.len();
    match route {
        Route::Lagrange => {
            let l = &model.lagrangian;
            let mut e = Vec::with_capacity(n);
            for (i, q) in model.coordinates.iter().enumerate() {
                let dldv = l.derivative(model.sym(&velocity_name(q)));
                let ddt = model::dt(&model.namespace, &dldv, &model.coordinates, &model.inputs)
                    .map_err(DeriveError::TimeDerivative)?;
                let ei = ddt - l.derivative(model.sym(q)) - &model.forces[i];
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
            let (sa, qa) = model.appellian.as_ref().ok_or(DeriveError::NoAppellian)?;
            let sa = cs.sub_all(model, sa);
            Ok((0..m)
                .map(|k| {
                    let gen_force = sum((0..n).map(|i| &cs.s[i][k] * cs.sub_qdot(model, &qa[i])));
                    sa.derivative(model.sym(&cs.udot[k])) - gen_force
                })
                .collect())
        }
    }
}

/// Up to this many free chart accelerations, `solve_free` uses Cramer's rule (a closed form
/// per acceleration, which the trigonometric normal form can simplify); above it, a symbolic
/// LDL^T elimination ([`crate::linalg::solve_ldl`]). Cramer's rule costs m! products of m
/// entries per determinant; the elimination grows like 4^m in tree size before CSE, and the
/// reduced mass matrix it factors is symmetric positive definite, so it needs no pivoting.
pub const CRAMER_MAX: usize = 3;

/// Solve the reduced equations `K udot = f` for the free chart accelerations: Cramer's rule up
/// to [`CRAMER_MAX`] unknowns, LDL^T elimination above. One expression per free index, in order.
fn solve_free(
    model: &Model,
    cs: &ChartSubs,
    r: &[Atom],
    free: &[usize],
) -> Result<Vec<Atom>, DeriveError> {
    let zero = Atom::num(0);
    let kmat: Vec<Vec<Atom>> = free
        .iter()
        .map(|&a| {
            free.iter()
                .map(|&b| r[a].derivative(model.sym(&cs.udot[b])))
                .collect()
        })
        .collect();
    let rhs: Vec<Atom> = free
        .iter()
        .map(|&a| {
            let mut e = r[a].clone();
            for &b in free {
                e = subst(model, &e, &cs.udot[b], &zero);
            }
            -e
        })
        .collect();
    if free.len() > CRAMER_MAX {
        return Ok(crate::linalg::solve_ldl(&kmat, &rhs));
    }
    Ok(crate::linalg::solve_cramer(&kmat, &rhs))
}

/// The actuator force that holds bordered coordinate `q` on its prescribed motion.
pub fn actuator_name(q: &str) -> String {
    format!("tau_{q}")
}

/// Solve with some coordinates prescribed whose velocities are not chart velocities. Unknowns:
/// the free chart accelerations `x` and one actuator force `tau_j` per bordered coordinate
/// `j`, acting along `dq_j`. Equations: the reduced equations with the actuator's share,
/// `R_k(x) - sum_j S_jk tau_j = 0` (k free), and each border row `qddot_j(x) = a_j`, the
/// prescribed acceleration. Up to [`CRAMER_MAX`] unknowns by Cramer's rule; above, by the
/// Schur complement: `K x = f + B tau`, `B^T x = g` with `B_kj = S_jk`, so
/// `(B^T K^-1 B) tau = g - B^T K^-1 f` (both matrices SPD, LDL^T). Returns `x`, then `tau`.
fn solve_bordered(
    model: &Model,
    cs: &ChartSubs,
    r: &[Atom],
    free: &[usize],
    bordered: &[usize],
) -> Vec<Atom> {
    let zero = Atom::num(0);
    let tau: Vec<String> = bordered
        .iter()
        .map(|&j| actuator_name(&model.coordinates[j]))
        .collect();
    let accel: Vec<String> = bordered
        .iter()
        .map(|&j| acceleration_name(&model.coordinates[j]))
        .collect();
    let unknowns: Vec<String> = free
        .iter()
        .map(|&k| cs.udot[k].clone())
        .chain(tau.iter().cloned())
        .collect();
    let zeroed = |e: &Atom| {
        let mut e = e.clone();
        for u in &unknowns {
            e = subst(model, &e, u, &zero);
        }
        e
    };
    if unknowns.len() <= CRAMER_MAX {
        let mut eqs = Vec::new();
        for &k in free {
            let mut e = r[k].clone();
            for (b, &j) in bordered.iter().enumerate() {
                if !cs.s[j][k].is_zero() {
                    e -= &cs.s[j][k] * model.var(&tau[b]);
                }
            }
            eqs.push(e);
        }
        for (b, &j) in bordered.iter().enumerate() {
            eqs.push(&cs.qddot[j] - model.var(&accel[b]));
        }
        let kmat: Vec<Vec<Atom>> = eqs
            .iter()
            .map(|e| {
                unknowns
                    .iter()
                    .map(|u| e.derivative(model.sym(u)))
                    .collect()
            })
            .collect();
        let rhs: Vec<Atom> = eqs.iter().map(|e| -zeroed(e)).collect();
        return crate::linalg::solve_cramer(&kmat, &rhs);
    }
    let kmat: Vec<Vec<Atom>> = free
        .iter()
        .map(|&a| {
            free.iter()
                .map(|&b| r[a].derivative(model.sym(&cs.udot[b])))
                .collect()
        })
        .collect();
    let f: Vec<Atom> = free.iter().map(|&k| -zeroed(&r[k])).collect();
    let bcol: Vec<Vec<Atom>> = bordered
        .iter()
        .map(|&j| free.iter().map(|&k| cs.s[j][k].clone()).collect())
        .collect();
    let g: Vec<Atom> = bordered
        .iter()
        .enumerate()
        .map(|(b, &j)| model.var(&accel[b]) - zeroed(&cs.qddot[j]))
        .collect();
    let w = crate::linalg::solve_ldl(&kmat, &f);
    let wb: Vec<Vec<Atom>> = bcol
        .iter()
        .map(|c| crate::linalg::solve_ldl(&kmat, c))
        .collect();
    let dot = |a: &[Atom], b: &[Atom]| sum(a.iter().zip(b).map(|(x, y)| x * y));
    let h: Vec<Vec<Atom>> = bcol
        .iter()
        .map(|ba| wb.iter().map(|wbb| dot(ba, wbb)).collect())
        .collect();
    let hr: Vec<Atom> = bcol
        .iter()
        .zip(&g)
        .map(|(ba, gb)| gb - dot(ba, &w))
        .collect();
    let t = crate::linalg::solve_ldl(&h, &hr);
    let mut x: Vec<Atom> = (0..free.len())
        .map(|k| &w[k] + sum(wb.iter().zip(&t).map(|(wbb, tb)| &wbb[k] * tb)))
        .collect();
    x.extend(t);
    x
}

/// Time derivative along solutions: coordinates through `S u`, chart velocities through the
/// solved accelerations (or the prescribed ones), inputs through their declared derivatives.
fn flow_dt(model: &Model, cs: &ChartSubs, e: &Atom, udot: &[Atom]) -> Result<Atom, DeriveError> {
    let mut out = Atom::num(0);
    for (i, q) in model.coordinates.iter().enumerate() {
        let d = e.derivative(model.sym(q));
        if !d.is_zero() {
            out += d * &cs.qdot[i];
        }
    }
    for (k, u) in cs.u.iter().enumerate() {
        let d = e.derivative(model.sym(u));
        if !d.is_zero() {
            out += d * &udot[k];
        }
    }
    for inp in &model.inputs {
        let d = e.derivative(model.sym(&inp.name));
        if d.is_zero() {
            continue;
        }
        match inp.derivative {
            Some(j) => out += d * model.var(&model.inputs[j].name),
            None => {
                return Err(DeriveError::NoDerivative {
                    input: inp.name.clone(),
                })
            }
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
                e = subst(model, &e, &model.inputs[*i].name, v);
            }
            e
        })
        .collect()
}

fn chart_vel_doc(model: &Model, chart: usize, k: usize) -> String {
    let c = &model.charts[chart];
    format!("chart `{}` velocity `{}`", c.name, c.velocities[k])
}

/// The chart substitution of `chart`, its state arguments (coordinates, chart velocities, the
/// prescribed chart accelerations), and the free chart accelerations solved from the reduced
/// equations of `route`: `(substitution, free indices, solutions)`.
fn solve_chart(
    model: &Model,
    chart: usize,
    route: Route,
    prescribed: &[usize],
    bordered: &[usize],
    args: &mut Vec<Arg>,
) -> Result<Solved, DeriveError> {
    let cs = cached_subs(model, chart)?;
    args.extend(coord_args(model));
    for (k, u) in cs.u.iter().enumerate() {
        args.push(state(u, chart_vel_doc(model, chart, k), ""));
    }
    for &k in prescribed {
        args.push(state(
            &cs.udot[k],
            format!("prescribed derivative of `{}`", cs.u[k]),
            "",
        ));
    }
    for &j in bordered {
        let q = &model.coordinates[j];
        let unit = rate_unit(&rate_unit(&model.coordinate_units[j]));
        args.push(state(
            &acceleration_name(q),
            format!("prescribed acceleration of `{q}`"),
            &unit,
        ));
    }
    let free: Vec<usize> = (0..cs.u.len())
        .filter(|k| !prescribed.contains(k))
        .collect();
    let sol = cached_solution(model, chart, route, &free, bordered)?
        .as_ref()
        .clone();
    Ok((cs, free, sol))
}

/// What a kernel kind's derivation fills in besides its expressions.
struct Parts {
    args: Vec<Arg>,
    outputs: Vec<(String, String)>,
    formula: Vec<String>,
}

/// The `Momentum` kind of [`derive_kernel`].
#[allow(unused_variables)]
fn derive_momentum(
    model: &Model,
    spec: &KernelSpec,
    parts: &mut Parts,
    chart: &usize,
    field: &usize,
) -> Result<Vec<Atom>, DeriveError> {
    let Parts {
        args,
        outputs,
        formula,
    } = parts;
    let s = chart_fields(model, *chart);
    args.extend(coord_args(model));
    args.extend(qdot_args(model));
    let p =
        sum(model.coordinates.iter().enumerate().map(|(i, q)| {
            model.lagrangian.derivative(model.sym(&velocity_name(q))) * &s[i][*field]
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
    Ok(vec![p])
}

/// The momentum `p = <dL/dqdot, F>` along the field `F` of chart velocity `field`, and its rate
/// `pdot = <dL/dq + Q, F> + <dL/dqdot, dF/dt>`, in the chart's velocities: returns `pdot` and
/// the field's velocity `w = (momentum - p|_{w=0}) / (dp/dw)` in terms of the momentum named
/// `momentum` (the momentum equation and the geometry's reconstruction substitute it).
pub(crate) fn momentum_in_chart(
    model: &Model,
    cs: &ChartSubs,
    field: usize,
    momentum: &str,
) -> Result<(Atom, Atom), DeriveError> {
    let l = &model.lagrangian;
    let n = model.coordinates.len();
    let f: Vec<&Atom> = (0..n).map(|i| &cs.s[i][field]).collect();
    let mut pdot = Atom::num(0);
    let mut p = Atom::num(0);
    for (i, q) in model.coordinates.iter().enumerate() {
        if f[i].is_zero() {
            continue;
        }
        let dl_dq = l.derivative(model.sym(q)) + &model.forces[i];
        let dl_dv = l.derivative(model.sym(&velocity_name(q)));
        let df = model::dt(&model.namespace, f[i], &model.coordinates, &model.inputs)
            .map_err(DeriveError::TimeDerivative)?;
        pdot = pdot + dl_dq * f[i] + &dl_dv * df;
        p += dl_dv * f[i];
    }
    let pdot = cs.sub_qdot(model, &pdot);
    let p = cs.sub_qdot(model, &p);
    let uf = &cs.u[field];
    let b = p.derivative(model.sym(uf));
    let a = subst(model, &p, uf, &Atom::num(0));
    Ok((pdot, (model.var(momentum) - a) / b))
}

/// The `MomentumEquation` kind of [`derive_kernel`].
#[allow(unused_variables)]
fn derive_momentum_equation(
    model: &Model,
    spec: &KernelSpec,
    parts: &mut Parts,
    chart: &usize,
    field: &usize,
    momentum: &str,
) -> Result<Vec<Atom>, DeriveError> {
    let Parts {
        args,
        outputs,
        formula,
    } = parts;
    let cs = cached_subs(model, *chart)?;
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
    let (pdot, w) = momentum_in_chart(model, &cs, *field, momentum)?;
    let uf = &cs.u[*field];
    let mut ex = vec![subst(model, &pdot, uf, &w)];
    outputs.push((derivative_name(momentum), format!("rate of `{momentum}`")));
    for (i, q) in model.coordinates.iter().enumerate() {
        ex.push(subst(model, &cs.qdot[i], uf, &w));
        outputs.push((velocity_name(q), format!("reconstructed velocity of `{q}`")));
    }
    formula.push(format!("{momentum} = <dL/dqdot, F>, F the field of `{uf}`"));
    formula.push(format!(
        "{}dot = <dL/dq + Q, F> + <dL/dqdot, dF/dt>",
        momentum
    ));
    Ok(ex)
}

/// The `Accelerations` kind of [`derive_kernel`].
#[allow(unused_variables)]
fn derive_accelerations(
    model: &Model,
    spec: &KernelSpec,
    parts: &mut Parts,
    chart: &usize,
    route: &Route,
    prescribed: &[usize],
    bordered: &[usize],
) -> Result<Vec<Atom>, DeriveError> {
    let Parts {
        args,
        outputs,
        formula,
    } = parts;
    let (cs, free, sol) = solve_chart(model, *chart, *route, prescribed, bordered, args)?;
    let mut ex = Vec::new();
    for (j, &k) in free.iter().enumerate() {
        outputs.push((cs.udot[k].clone(), format!("derivative of `{}`", cs.u[k])));
        ex.push(sol[j].clone());
    }
    for (i, q) in model.coordinates.iter().enumerate() {
        outputs.push((velocity_name(q), format!("reconstructed velocity of `{q}`")));
        ex.push(cs.qdot[i].clone());
    }
    for (b, &j) in bordered.iter().enumerate() {
        let q = &model.coordinates[j];
        outputs.push((
            actuator_name(q),
            format!(
                "actuator generalized force along `{q}` that holds it on its prescribed motion"
            ),
        ));
        ex.push(sol[free.len() + b].clone());
    }
    if !bordered.is_empty() {
        formula.push("prescribed coordinates outside the chart: border rows qddot_j = input, actuator forces tau_j along dq_j".into());
    }
    formula.push(route_formula(*route));
    Ok(ex)
}

/// The `ControlAffine` kind of [`derive_kernel`].
#[allow(unused_variables)]
fn derive_control_affine(
    model: &Model,
    spec: &KernelSpec,
    parts: &mut Parts,
    chart: &usize,
    route: &Route,
    target: &usize,
    affine_in: &[usize],
) -> Result<Vec<Atom>, DeriveError> {
    let Parts {
        args,
        outputs,
        formula,
    } = parts;
    let cs = cached_subs(model, *chart)?;
    args.extend(coord_args(model));
    for (k, u) in cs.u.iter().enumerate() {
        args.push(state(u, chart_vel_doc(model, *chart, k), ""));
    }
    let free: Vec<usize> = (0..cs.u.len()).collect();
    let udot = cached_solution(model, *chart, *route, &free, &[])?;
    let udot = udot.as_ref().clone();
    let qd = cs.qdot[*target].clone();
    let qdd = flow_dt(model, &cs, &qd, &udot)?;
    let mut drift = qdd.clone();
    for &a in affine_in {
        drift = subst(model, &drift, &model.inputs[a].name, &Atom::num(0));
    }
    let tq = &model.coordinates[*target];
    let mut ex = vec![drift];
    outputs.push((
        spec.outputs[0].clone(),
        format!("drift of `{}`", acceleration_name(tq)),
    ));
    for (j, &a) in affine_in.iter().enumerate() {
        ex.push(qdd.derivative(model.sym(&model.inputs[a].name)));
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
    Ok(ex)
}

/// The `Coupling` kind of [`derive_kernel`].
#[allow(unused_variables)]
#[allow(clippy::too_many_arguments)]
fn derive_coupling(
    model: &Model,
    spec: &KernelSpec,
    parts: &mut Parts,
    chart: &usize,
    route: &Route,
    prescribed: &[usize],
    bordered: &[usize],
    momentum_of: &[usize],
    affine_in: &[usize],
) -> Result<Vec<Atom>, DeriveError> {
    let Parts {
        args,
        outputs,
        formula,
    } = parts;
    let (cs, free, sol) = solve_chart(model, *chart, *route, prescribed, bordered, args)?;
    let mut udot: Vec<Atom> = cs.udot.iter().map(|n| model.var(n)).collect();
    for (j, &k) in free.iter().enumerate() {
        udot[k] = sol[j].clone();
    }
    let zero_affine = |e: &Atom| {
        let mut e = e.clone();
        for &a in affine_in {
            e = subst(model, &e, &model.inputs[a].name, &Atom::num(0));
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
            ex.push(udot[k].derivative(model.sym(a)));
            outputs.push((format!("{name}_{a}"), format!("d `{name}` / d `{a}`")));
        }
    }
    for &mo in momentum_of {
        let mname = &model.inputs[mo].name;
        let p = cs.sub_qdot(model, &model.lagrangian.derivative(model.sym(mname)));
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
            ex.push(dp.derivative(model.sym(a)));
            outputs.push((format!("dp_{mname}_{a}"), format!("d rate / d `{a}`")));
        }
        // the rate is affine in the prescribed accelerations too: their coefficients are
        // what a controller that actuates these joints needs (mixed schools)
        for &k in prescribed {
            let a = &cs.udot[k];
            ex.push(dp.derivative(model.sym(a)));
            outputs.push((
                format!("dp_{mname}_{a}"),
                format!("d rate / d `{a}` (prescribed)"),
            ));
        }
    }
    for (i, q) in model.coordinates.iter().enumerate() {
        outputs.push((velocity_name(q), format!("reconstructed velocity of `{q}`")));
        ex.push(cs.qdot[i].clone());
    }
    formula.push(route_formula(*route));
    formula.push("p = dL/d(platform velocity); rate and accelerations are affine in the platform acceleration".into());
    Ok(ex)
}

/// The `Expressions` kind of [`derive_kernel`].
#[allow(unused_variables)]
fn derive_expressions(
    model: &Model,
    spec: &KernelSpec,
    parts: &mut Parts,
    list: &[(String, Atom)],
) -> Result<Vec<Atom>, DeriveError> {
    let Parts {
        args,
        outputs,
        formula,
    } = parts;
    args.extend(coord_args(model));
    args.extend(qdot_args(model));
    for (n, _) in list {
        outputs.push((n.clone(), format!("model expression `{n}`")));
    }
    formula.push("named expressions from the model file".into());
    Ok(list.iter().map(|(_, e)| e.clone()).collect())
}

/// The `Constraints` kind of [`derive_kernel`].
#[allow(unused_variables)]
fn derive_constraints(
    model: &Model,
    spec: &KernelSpec,
    parts: &mut Parts,
) -> Result<Vec<Atom>, DeriveError> {
    let Parts {
        args,
        outputs,
        formula,
    } = parts;
    args.extend(coord_args(model));
    args.extend(qdot_args(model));
    let mut ex = Vec::new();
    for (name, row) in &model.constraints {
        ex.push(sum(model
            .coordinates
            .iter()
            .enumerate()
            .map(|(i, q)| &row[i] * model.var(&velocity_name(q)))));
        outputs.push((name.clone(), format!("residual of constraint `{name}`")));
    }
    formula.push("omega_k . qdot for each constraint one-form".into());
    Ok(ex)
}

/// The `Partials` kind of [`derive_kernel`].
#[allow(unused_variables)]
fn derive_partials(
    model: &Model,
    spec: &KernelSpec,
    parts: &mut Parts,
    chart: &usize,
    of: &[usize],
    wrt: &[model::Wrt],
) -> Result<Vec<Atom>, DeriveError> {
    let Parts {
        args,
        outputs,
        formula,
    } = parts;
    let cs = cached_subs(model, *chart)?;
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
            ex.push(cs.qdot[i].derivative(model.sym(&wn)));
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
    Ok(ex)
}

/// The `Determinant` kind of [`derive_kernel`].
#[allow(unused_variables)]
fn derive_determinant(
    model: &Model,
    spec: &KernelSpec,
    parts: &mut Parts,
    chart: &usize,
) -> Result<Vec<Atom>, DeriveError> {
    let Parts {
        args,
        outputs,
        formula,
    } = parts;
    args.extend(coord_args(model));
    outputs.push((
        "det".to_string(),
        format!("det [A; C] of chart `{}`", model.charts[*chart].name),
    ));
    formula.push("det [constraints; chart forms]".into());
    Ok(vec![mat_det(&chart_matrix(model, *chart))])
}

/// The `Points` kind of [`derive_kernel`].
#[allow(unused_variables)]
fn derive_points(
    model: &Model,
    spec: &KernelSpec,
    parts: &mut Parts,
    points: &[(String, Atom, Atom)],
) -> Result<Vec<Atom>, DeriveError> {
    let Parts {
        args,
        outputs,
        formula,
    } = parts;
    args.extend(coord_args(model));
    let mut ex = Vec::new();
    for (n, x, y) in points {
        outputs.push((format!("{n}_x"), format!("point `{n}`, x")));
        ex.push(x.clone());
        outputs.push((format!("{n}_y"), format!("point `{n}`, y")));
        ex.push(y.clone());
    }
    formula.push("points of the model's [drawing] section".into());
    Ok(ex)
}

/// The `Fused` kind of [`derive_kernel`]: each part derived as its own kernel (the heavy
/// solves are cached per chart and route), then their inputs merged by name and their outputs
/// renamed `<part>_<output>`. The form choice and CSE then run once over all of them.
fn derive_fused(
    model: &Model,
    _spec: &KernelSpec,
    parts: &mut Parts,
    ks: &[usize],
) -> Result<Vec<Atom>, DeriveError> {
    let mut ex = Vec::new();
    for &k in ks {
        let ir = derive_kernel(model, &model.kernels[k])?;
        let name = ir.name.clone();
        for a in ir.args {
            if !parts.args.iter().any(|b| b.name == a.name) {
                parts.args.push(a);
            }
        }
        for ((o, d), e) in ir.outputs.into_iter().zip(ir.exprs) {
            parts
                .outputs
                .push((format!("{name}_{o}"), format!("{d} (`{name}`)")));
            ex.push(e);
        }
        for f in ir.formula {
            parts.formula.push(format!("`{name}`: {f}"));
        }
    }
    Ok(ex)
}

/// Derive one kernel: one function per kind, then `set`, `keep` and the inputs it uses.
pub fn derive_kernel(model: &Model, spec: &KernelSpec) -> Result<KernelIr, DeriveError> {
    let args = param_args(model);
    let mut parts = Parts {
        args,
        outputs: Vec::new(),
        formula: Vec::new(),
    };
    let exprs: Vec<Atom> = match &spec.kind {
        KernelKind::Momentum { chart, field } => {
            derive_momentum(model, spec, &mut parts, chart, field)?
        }
        KernelKind::MomentumEquation {
            chart,
            field,
            momentum,
        } => derive_momentum_equation(model, spec, &mut parts, chart, field, momentum)?,
        KernelKind::Accelerations {
            chart,
            route,
            prescribed,
            bordered,
        } => derive_accelerations(model, spec, &mut parts, chart, route, prescribed, bordered)?,
        KernelKind::ControlAffine {
            chart,
            route,
            target,
            affine_in,
        } => derive_control_affine(model, spec, &mut parts, chart, route, target, affine_in)?,
        KernelKind::Coupling {
            chart,
            route,
            prescribed,
            bordered,
            momentum_of,
            affine_in,
        } => derive_coupling(
            model,
            spec,
            &mut parts,
            chart,
            route,
            prescribed,
            bordered,
            momentum_of,
            affine_in,
        )?,
        KernelKind::Expressions { exprs: list } => {
            derive_expressions(model, spec, &mut parts, list)?
        }
        KernelKind::Constraints => derive_constraints(model, spec, &mut parts)?,
        KernelKind::Partials { chart, of, wrt } => {
            derive_partials(model, spec, &mut parts, chart, of, wrt)?
        }
        KernelKind::Determinant { chart } => derive_determinant(model, spec, &mut parts, chart)?,
        KernelKind::Points { points } => derive_points(model, spec, &mut parts, points)?,
        KernelKind::Fused { parts: ks } => derive_fused(model, spec, &mut parts, ks)?,
        KernelKind::Geometry { part } => geometry::derive_geometry(model, &mut parts, *part)?,
    };
    let Parts {
        mut args,
        mut outputs,
        mut formula,
    } = parts;
    let mut exprs = apply_set(spec, model, exprs);
    if !spec.keep.is_empty() {
        let mut kept = Vec::new();
        for name in &spec.keep {
            let i = outputs.iter().position(|(o, _)| o == name).ok_or_else(|| {
                let all: Vec<&str> = outputs.iter().map(|(o, _)| o.as_str()).collect();
                DeriveError::Keep {
                    name: name.clone(),
                    outputs: all.join(", "),
                }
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
    let extra: Vec<Arg> = input_args(model, spec)
        .into_iter()
        .filter(|a| used.contains(&a.name) && !args.iter().any(|b| b.name == a.name))
        .collect();
    args.extend(extra);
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
