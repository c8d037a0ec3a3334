//! Model files: TOML holding expression strings. Loading validates everything a user can get
//! wrong and reports it as a [`ModelError`] naming the file, line, key and cause.
//!
//! The format is described in the user guide, `docs/models.md`.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::fmt;
use std::path::Path;

use serde::Deserialize;
use symbolica::atom::{Atom, AtomCore, Symbol};
use symbolica::symbol;
use toml::Spanned;

use crate::expr::{self, Expr};

/// An error in a model file, with its location.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelError {
    pub file: String,
    pub line: usize,
    pub column: usize,
    /// The TOML key (dotted path) that holds the problem, or "" for the file as a whole.
    pub key: String,
    pub message: String,
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(
                f,
                "{}:{}:{}: {}",
                self.file, self.line, self.column, self.message
            )
        } else {
            write!(
                f,
                "{}:{}:{}: in `{}`: {}",
                self.file, self.line, self.column, self.key, self.message
            )
        }
    }
}

impl std::error::Error for ModelError {}

// ---------------------------------------------------------------- raw TOML shape

type SExpr = Spanned<String>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawModel {
    name: Option<Spanned<String>>,
    doc: Option<String>,
    coordinates: Option<Spanned<Vec<Spanned<String>>>>,
    units: Option<BTreeMap<Spanned<String>, String>>,
    parameters: Option<BTreeMap<Spanned<String>, RawParam>>,
    inputs: Option<BTreeMap<Spanned<String>, RawInput>>,
    definitions: Option<BTreeMap<Spanned<String>, SExpr>>,
    lagrangian: Option<Spanned<RawEnergy>>,
    appellian: Option<Spanned<RawEnergy>>,
    constraints: Option<BTreeMap<Spanned<String>, Spanned<Vec<SExpr>>>>,
    charts: Option<BTreeMap<Spanned<String>, Spanned<RawChart>>>,
    kernels: Option<Vec<Spanned<RawKernel>>>,
    runtime: Option<Spanned<RawRuntime>>,
    drawing: Option<Spanned<RawDrawing>>,
    geometry: Option<Spanned<geometry::RawGeometry>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRuntime {
    chart: Spanned<String>,
    position: Spanned<Vec<Spanned<String>>>,
    heading: Option<Spanned<String>>,
    platform_velocity: Option<Spanned<Vec<Spanned<String>>>>,
    modes: Vec<Spanned<RawMode>>,
    energy: Option<Spanned<String>>,
    residuals: Option<Spanned<String>>,
    control: Option<Spanned<RawControl>>,
    shorthand: Option<Spanned<RawShorthand>>,
    /// This model is the one a scenario that names none uses (one model file at most).
    #[serde(default)]
    scenario_default: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawShorthand {
    head: Vec<Spanned<String>>,
    tail: Vec<Spanned<String>>,
    spring: Vec<Spanned<String>>,
    joint: Spanned<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMode {
    #[serde(default)]
    prescribed: Vec<Spanned<String>>,
    accelerations: Spanned<String>,
    coupling: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawControl {
    heading: Spanned<String>,
    turn: Spanned<String>,
    joint: Spanned<String>,
    speed: Spanned<String>,
    step: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDrawing {
    points: BTreeMap<Spanned<String>, Spanned<Vec<SExpr>>>,
    #[serde(default)]
    links: Vec<Spanned<Vec<Spanned<String>>>>,
    #[serde(default)]
    wheels: Vec<Spanned<Vec<Spanned<String>>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawParam {
    doc: Option<String>,
    unit: Option<String>,
    typical: Option<f64>,
    min: Option<f64>,
    max: Option<f64>,
    positive: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInput {
    doc: Option<String>,
    unit: Option<String>,
    derivative: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEnergy {
    expression: SExpr,
    #[serde(default)]
    forces: BTreeMap<Spanned<String>, SExpr>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawChart {
    velocities: Vec<Spanned<String>>,
    units: Option<BTreeMap<Spanned<String>, String>>,
    forms: Spanned<Vec<Spanned<Vec<SExpr>>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawKernel {
    name: Spanned<String>,
    kind: Spanned<String>,
    doc: Option<String>,
    chart: Option<Spanned<String>>,
    route: Option<Spanned<String>>,
    field: Option<Spanned<String>>,
    momentum: Option<Spanned<String>>,
    #[serde(default)]
    prescribed: Vec<Spanned<String>>,
    target: Option<Spanned<String>>,
    #[serde(default)]
    affine_in: Vec<Spanned<String>>,
    #[serde(default)]
    momentum_of: Vec<Spanned<String>>,
    #[serde(default)]
    outputs: Vec<Spanned<String>>,
    #[serde(default)]
    keep: Vec<Spanned<String>>,
    #[serde(default)]
    expressions: BTreeMap<Spanned<String>, SExpr>,
    #[serde(default)]
    set: BTreeMap<Spanned<String>, SExpr>,
    #[serde(default)]
    of: Vec<Spanned<String>>,
    #[serde(default)]
    wrt: Vec<Spanned<String>>,
}

// ---------------------------------------------------------------- validated model

/// What a name in a model file stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NameKind {
    Coordinate(usize),
    Velocity(usize),
    Acceleration(usize),
    Parameter(usize),
    Input(usize),
    Definition,
}

#[derive(Debug, Clone)]
pub struct Param {
    pub name: String,
    pub doc: String,
    pub unit: String,
    pub typical: f64,
    /// Admissible range: `min <= value <= max` (infinite where the model states none)...
    pub min: f64,
    pub max: f64,
    /// ... and `value > 0` where it says `positive = true`.
    pub positive: bool,
}

#[derive(Debug, Clone)]
pub struct Input {
    pub name: String,
    pub doc: String,
    pub unit: String,
    /// Index into `inputs` of this input's time derivative, if declared.
    pub derivative: Option<usize>,
}

#[derive(Debug, Clone)]
pub struct Chart {
    pub name: String,
    /// Names of the chart's independent velocities (quasi-velocities).
    pub velocities: Vec<String>,
    /// One one-form per velocity: `u_k = forms[k] . qdot`.
    pub forms: Vec<Vec<Atom>>,
    /// Unit of each velocity ("" where the model gives none; a coordinate velocity takes its
    /// coordinate's unit per second).
    pub units: Vec<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Route {
    Lagrange,
    Appell,
}

#[derive(Debug, Clone)]
pub enum KernelKind {
    /// `p = <dL/dqdot, field>` from coordinates and coordinate velocities.
    Momentum { chart: usize, field: usize },
    /// `pdot` and the reconstruction `qdot`, from the chart's other velocities and `p`.
    MomentumEquation {
        chart: usize,
        field: usize,
        momentum: String,
    },
    /// Chart accelerations and the reconstruction. `prescribed`: chart velocities given as
    /// inputs; `bordered`: coordinates whose motion is prescribed although their velocity is not
    /// a chart velocity (their acceleration is an input, their actuator force an output).
    Accelerations {
        chart: usize,
        route: Route,
        prescribed: Vec<usize>,
        bordered: Vec<usize>,
    },
    /// `target_ddot = drift + sum_j c_j affine_in_j`.
    ControlAffine {
        chart: usize,
        route: Route,
        target: usize,
        affine_in: Vec<usize>,
    },
    /// Linear momentum `dL/d(momentum_of)` and its rate, both affine in `affine_in`.
    Coupling {
        chart: usize,
        route: Route,
        prescribed: Vec<usize>,
        bordered: Vec<usize>,
        momentum_of: Vec<usize>,
        affine_in: Vec<usize>,
    },
    /// Named expressions of coordinates, velocities and inputs.
    Expressions { exprs: Vec<(String, Atom)> },
    /// The constraint one-forms applied to the velocities (the residuals).
    Constraints,
    /// Reconstructed coordinate velocities `qdot_i = S_i u` and their partial derivatives with
    /// respect to coordinates and chart velocities.
    Partials {
        chart: usize,
        of: Vec<usize>,
        wrt: Vec<Wrt>,
    },
    /// `det [A; C]` of a chart: the chart is regular where it is not zero.
    Determinant { chart: usize },
    /// Points to draw, `(name, x, y)`, functions of the configuration.
    Points { points: Vec<(String, Atom, Atom)> },
    /// Several earlier kernels as one function (`of`: their indices): the union of their
    /// inputs, their outputs as `<kernel>_<output>`, one CSE over all, so shared terms (the
    /// angles' sines and cosines, the solve's pivots) are computed once.
    Fused { parts: Vec<usize> },
    /// A geometric object of the model's `[geometry]` (see [`GeometryPart`]).
    Geometry { part: GeometryPart },
}

impl KernelKind {
    /// The `kind` key of this kernel kind.
    pub fn name(&self) -> &'static str {
        match self {
            KernelKind::Momentum { .. } => "momentum",
            KernelKind::MomentumEquation { .. } => "momentum_equation",
            KernelKind::Accelerations { .. } => "accelerations",
            KernelKind::ControlAffine { .. } => "control_affine",
            KernelKind::Coupling { .. } => "coupling",
            KernelKind::Expressions { .. } => "expressions",
            KernelKind::Constraints => "constraints",
            KernelKind::Partials { .. } => "partials",
            KernelKind::Determinant { .. } => "determinant",
            KernelKind::Points { .. } => "points",
            KernelKind::Fused { .. } => "fused",
            KernelKind::Geometry { .. } => "geometry",
        }
    }
}

/// A variable to differentiate by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wrt {
    Coordinate(usize),
    ChartVelocity(usize),
}

/// One joint mode of the runtime: which coordinates follow a prescribed gait, and the kernels
/// that integrate it.
#[derive(Debug, Clone)]
pub struct Mode {
    /// `(coordinate, chart velocity)` of each prescribed coordinate whose velocity is a chart
    /// velocity.
    pub prescribed: Vec<(usize, usize)>,
    /// Prescribed coordinates whose velocity is not a chart velocity (bordered solve).
    pub bordered: Vec<usize>,
    /// Index into `kernels` of the `accelerations` kernel.
    pub accelerations: usize,
    /// Index into `kernels` of the `coupling` kernel, if the model rides a free platform.
    pub coupling: Option<usize>,
}

/// What the heading controllers need of a model.
#[derive(Debug, Clone)]
pub struct Control {
    /// `control_affine` kernel of the heading.
    pub heading: usize,
    /// `partials` kernel: the heading rate and its partials by joint, joint rate, speed.
    pub turn: usize,
    /// The joint coordinate and its chart velocity.
    pub joint: usize,
    pub joint_velocity: usize,
    /// The forward-speed chart velocity.
    pub speed: usize,
    /// A `fused` kernel of `heading`, `turn` and a `coupling` kernel of the free mode (its
    /// accelerations affine in the platform acceleration): one call gives a heading law and the
    /// driven right-hand side everything they need of the robot. `(fused kernel, that coupling
    /// part)`.
    pub step: Option<(usize, usize)>,
}

/// The `[runtime]` section: how `shoal` integrates this model.
#[derive(Debug, Clone)]
pub struct Runtime {
    pub chart: usize,
    /// Coordinates of the point whose path is reported and drawn.
    pub position: [usize; 2],
    pub heading: Option<usize>,
    /// Inputs that are the platform's velocity; their declared derivatives are its acceleration.
    pub platform: Option<([usize; 2], [usize; 2])>,
    pub modes: Vec<Mode>,
    pub energy: Option<usize>,
    pub residuals: Option<usize>,
    /// Index of the generated `regularity` kernel.
    pub regularity: usize,
    /// Index of the generated `draw` kernel, if the model has a `[drawing]`.
    pub draw: Option<usize>,
    pub links: Vec<(usize, usize)>,
    pub wheels: Vec<(usize, usize)>,
    pub control: Option<Control>,
    /// Parameters (indices) that appear in the Lagrangian's non-conservative forces: energy is
    /// conserved when they are all zero and nothing is prescribed.
    pub dissipation: Vec<usize>,
    pub shorthand: Option<Shorthand>,
    /// `scenario_default = true`: a scenario that names no model uses this one.
    pub scenario_default: bool,
}

/// The scenario shorthand `head`/`tail`/`joint` (two_link's): which parameters are a link's
/// mass, length and inertia, which are the joint's stiffness and damping, and the joint.
#[derive(Debug, Clone)]
pub struct Shorthand {
    pub head: [usize; 3],
    pub tail: [usize; 3],
    pub spring: [usize; 2],
    pub joint: usize,
    /// The joint's velocity in the runtime chart.
    pub joint_velocity: usize,
}

#[derive(Debug, Clone)]
pub struct KernelSpec {
    pub name: String,
    pub doc: String,
    pub kind: KernelKind,
    /// Inputs fixed to expressions (for example a stationary platform).
    pub set: Vec<(usize, Atom)>,
    /// Output names chosen by the model, where the kind allows it.
    pub outputs: Vec<String>,
    /// If not empty, only these outputs are emitted (any kind), in this order.
    pub keep: Vec<String>,
    /// Line of the kernel's table in the model file, for errors.
    pub line: usize,
}

/// A memo kept on a [`Model`] by a later stage, of a type this layer does not know. A clone
/// starts empty (it is a cache).
#[derive(Default)]
pub struct Memo(pub(crate) std::cell::RefCell<Option<Box<dyn std::any::Any>>>);

impl Clone for Memo {
    fn clone(&self) -> Self {
        Memo::default()
    }
}

impl fmt::Debug for Memo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let held = self.0.borrow().is_some();
        write!(f, "Memo({})", if held { "held" } else { "empty" })
    }
}

/// A loaded, validated model.
#[derive(Debug, Clone)]
pub struct Model {
    pub name: String,
    pub doc: String,
    /// The file it came from, as given.
    pub path: String,
    pub coordinates: Vec<String>,
    /// Unit of each coordinate ("" where the model gives none).
    pub coordinate_units: Vec<String>,
    pub parameters: Vec<Param>,
    pub inputs: Vec<Input>,
    pub lagrangian: Atom,
    /// Non-conservative generalized forces for the Lagrange route, one per coordinate.
    pub forces: Vec<Atom>,
    /// The Appellian and its generalized forces, one per coordinate.
    pub appellian: Option<(Atom, Vec<Atom>)>,
    pub constraints: Vec<(String, Vec<Atom>)>,
    pub charts: Vec<Chart>,
    pub kernels: Vec<KernelSpec>,
    /// Parameters (indices into `parameters`) in the order the model file declares them.
    pub param_order: Vec<usize>,
    pub runtime: Option<Runtime>,
    /// The `[geometry]` section: shape, body frame, momentum, and its kernels.
    pub geometry: Option<Geometry>,
    /// A hash of the file name and text: identifies the model in generated headers.
    pub fingerprint: u64,
    /// The namespace of its symbols.
    pub namespace: Namespace,
    /// What the derivation remembers between this model's kernels (chart solutions; its
    /// type is the derivation's own, so this layer does not name it).
    pub(crate) memo: Memo,
}

/// Names the emitted code uses for itself (function arguments and temporaries), and Rust
/// keywords: a model may not use them for a name that becomes a Rust identifier.
pub fn reserved_reason(s: &str) -> Option<String> {
    const KEYWORDS: &[&str] = &[
        "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum",
        "extern", "false", "fn", "for", "if", "impl", "in", "let", "loop", "match", "mod", "move",
        "mut", "pub", "ref", "return", "self", "Self", "static", "struct", "super", "trait",
        "true", "type", "unsafe", "use", "where", "while", "abstract", "become", "box", "do",
        "final", "macro", "override", "priv", "typeof", "unsized", "virtual", "yield", "try",
        "gen", "union",
    ];
    if KEYWORDS.contains(&s) {
        return Some(format!("`{s}` is a Rust keyword; choose another name"));
    }
    if s == "params" || s == "input" {
        return Some(format!(
            "`{s}` is reserved: generated kernels take their arguments as `params` and `input`"
        ));
    }
    let b = s.as_bytes();
    if b.len() >= 2 && (b[0] == b't' || b[0] == b'o') && b[1..].iter().all(u8::is_ascii_digit) {
        return Some(format!(
            "`{s}` is reserved: generated kernels name their temporaries t<N> and outputs o<N>"
        ));
    }
    None
}

/// Naming conventions: `q` has velocity `qdot` and acceleration `qddot`; a chart velocity `u`
/// has derivative `udot`, except that `qdot` becomes `qddot`.
pub fn velocity_name(q: &str) -> String {
    format!("{q}dot")
}
pub fn acceleration_name(q: &str) -> String {
    format!("{q}ddot")
}
pub fn derivative_name(u: &str) -> String {
    match u.strip_suffix("dot") {
        Some(stem) => format!("{stem}ddot"),
        None => format!("{u}dot"),
    }
}

/// The namespace a model's symbols live in: `shoal_model_<name>::<symbol>`.
///
/// symbolica orders terms by the order in which symbols were first created, and that order
/// shapes CSE and so the rounding of the emitted code. Giving each model its own namespace
/// makes a model's symbols, and its generated code, independent of which other models were
/// derived before it in the same process (the build script derives all of `model/`). The
/// namespace is a value the loader and the derivation carry (no thread-local state).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Namespace(String);

impl Namespace {
    /// The namespace of the model called `name`.
    pub fn of_model(name: &str) -> Self {
        Namespace(format!("shoal_model_{name}"))
    }
    /// A namespace of one's own (tests that build expressions by hand).
    pub fn named(prefix: &str) -> Self {
        Namespace(prefix.to_string())
    }
    /// The symbolica symbol for a model name in this namespace.
    pub fn sym(&self, name: &str) -> Symbol {
        let full = format!("{}::{name}", self.0);
        symbol!(full.as_str())
    }
    /// [`Namespace::sym`] as an expression.
    pub fn var(&self, name: &str) -> Atom {
        Atom::var(self.sym(name))
    }
}

impl Model {
    /// The symbol for one of this model's names (see [`Namespace`]).
    pub fn sym(&self, name: &str) -> Symbol {
        self.namespace.sym(name)
    }
    /// [`Model::sym`] as an expression.
    pub fn var(&self, name: &str) -> Atom {
        self.namespace.var(name)
    }
    pub fn velocity_names(&self) -> Vec<String> {
        self.coordinates.iter().map(|q| velocity_name(q)).collect()
    }
    pub fn acceleration_names(&self) -> Vec<String> {
        self.coordinates
            .iter()
            .map(|q| acceleration_name(q))
            .collect()
    }
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|i| i.name == name)
    }
}

// ---------------------------------------------------------------- loading

struct Loader<'a> {
    file: String,
    src: &'a str,
    /// The namespace of the model being loaded (known once its name is).
    ns: Namespace,
}

impl Loader<'_> {
    fn loc(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.src.len());
        let before = &self.src[..offset];
        let line = before.matches('\n').count() + 1;
        let col = offset - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
        (line, col)
    }
    fn err(&self, offset: usize, key: &str, message: impl Into<String>) -> ModelError {
        let (line, column) = self.loc(offset);
        ModelError {
            file: self.file.clone(),
            line,
            column,
            key: key.to_string(),
            message: message.into(),
        }
    }
    /// Offset of the first character inside a spanned string value (after its quote).
    fn inner(&self, s: &SExpr) -> usize {
        let start = s.span().start;
        match self.src.as_bytes().get(start) {
            Some(b'"') | Some(b'\'') => {
                if self.src[start..].starts_with("\"\"\"") || self.src[start..].starts_with("'''") {
                    start + 3
                } else {
                    start + 1
                }
            }
            _ => start,
        }
    }
}

/// Symbol context: what each name means, and lowering of expressions to symbolica atoms.
pub struct Scope<'m> {
    pub kinds: HashMap<String, NameKind>,
    pub coordinates: &'m [String],
    pub inputs: &'m [Input],
    raw_defs: HashMap<String, (Expr, SExprLoc)>,
    defs: HashMap<String, Atom>,
}

#[derive(Clone)]
struct SExprLoc {
    key: String,
    base: usize,
}

impl Scope<'_> {
    pub fn dt(&self, ns: &Namespace, e: &Atom) -> Result<Atom, String> {
        dt(ns, e, self.coordinates, self.inputs)
    }
}

/// Total time derivative: chain rule through coordinates, their velocities and the inputs
/// that declare a derivative. Accelerations and inputs without one may not be differentiated.
pub fn dt(
    ns: &Namespace,
    e: &Atom,
    coordinates: &[String],
    inputs: &[Input],
) -> Result<Atom, String> {
    let mut out = Atom::num(0);
    for q in coordinates {
        let dq = e.derivative(ns.sym(q));
        if !dq.is_zero() {
            out += dq * ns.var(&velocity_name(q));
        }
        let dv = e.derivative(ns.sym(&velocity_name(q)));
        if !dv.is_zero() {
            out += dv * ns.var(&acceleration_name(q));
        }
        if !e.derivative(ns.sym(&acceleration_name(q))).is_zero() {
            return Err(format!(
                "dt() of an expression holding the acceleration `{}`: third derivatives are not supported",
                acceleration_name(q)
            ));
        }
    }
    for inp in inputs {
        let d = e.derivative(ns.sym(&inp.name));
        if d.is_zero() {
            continue;
        }
        match inp.derivative {
            Some(j) => out += d * ns.var(&inputs[j].name),
            None => {
                return Err(format!(
                    "dt() of an expression holding input `{}`, which declares no `derivative`",
                    inp.name
                ))
            }
        }
    }
    Ok(out)
}

fn lower(
    ld: &Loader,
    scope: &mut Scope,
    e: &Expr,
    at: &SExprLoc,
    stack: &mut Vec<String>,
) -> Result<Atom, ModelError> {
    Ok(match e {
        Expr::Num(v, text) => number(*v, text),
        Expr::Name(n, off) => match scope.kinds.get(n) {
            None => {
                return Err(ld.err(
                    at.base + off,
                    &at.key,
                    format!("undeclared symbol `{n}` (declare it under [parameters], [inputs], [definitions] or coordinates)"),
                ))
            }
            Some(NameKind::Definition) => {
                if let Some(a) = scope.defs.get(n) {
                    a.clone()
                } else {
                    if stack.contains(n) {
                        return Err(ld.err(
                            at.base + off,
                            &at.key,
                            format!("definition cycle: {} -> {n}", stack.join(" -> ")),
                        ));
                    }
                    let (ex, loc) = scope.raw_defs.get(n).cloned().expect("declared definition");
                    stack.push(n.clone());
                    let a = lower(ld, scope, &ex, &loc, stack)?;
                    stack.pop();
                    scope.defs.insert(n.clone(), a.clone());
                    a
                }
            }
            Some(_) => ld.ns.var(n),
        },
        Expr::Neg(a) => -lower(ld, scope, a, at, stack)?,
        Expr::Add(a, b) => lower(ld, scope, a, at, stack)? + lower(ld, scope, b, at, stack)?,
        Expr::Sub(a, b) => lower(ld, scope, a, at, stack)? - lower(ld, scope, b, at, stack)?,
        Expr::Mul(a, b) => lower(ld, scope, a, at, stack)? * lower(ld, scope, b, at, stack)?,
        Expr::Div(a, b) => lower(ld, scope, a, at, stack)? / lower(ld, scope, b, at, stack)?,
        Expr::Pow(a, b) => {
            let base = lower(ld, scope, a, at, stack)?;
            let exp = lower(ld, scope, b, at, stack)?;
            base.pow(exp)
        }
        Expr::Call(f, a, off) => {
            let x = lower(ld, scope, a, at, stack)?;
            match f.as_str() {
                "sin" => x.sin(),
                "cos" => x.cos(),
                "sqrt" => x.sqrt(),
                "exp" => x.exp(),
                "log" => x.log(),
                "dt" => scope.dt(&ld.ns, &x).map_err(|m| ld.err(at.base + off, &at.key, m))?,
                _ => unreachable!("parser admits only known functions"),
            }
        }
    })
}

/// An exact rational for a decimal literal, so that `0.5` stays exact in the algebra.
fn number(v: f64, text: &str) -> Atom {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        return Atom::num(v as i64);
    }
    // decimal mantissa / 10^k, when the literal is a plain decimal
    if !text.contains(['e', 'E']) {
        if let Some((int, frac)) = text.split_once('.') {
            let digits = format!("{int}{frac}");
            if let Ok(n) = digits.parse::<i64>() {
                let den = 10i64.pow(frac.len() as u32);
                return Atom::num(n) / Atom::num(den);
            }
        }
    }
    Atom::num(v)
}

impl Loader<'_> {
    fn expr_in(&self, scope: &mut Scope, s: &SExpr, key: &str) -> Result<Atom, ModelError> {
        let base = self.inner(s);
        let parsed = expr::parse(s.get_ref())
            .map_err(|e| self.err(base + e.offset, key, format!("syntax error: {}", e.message)))?;
        let loc = SExprLoc {
            key: key.to_string(),
            base,
        };
        lower(self, scope, &parsed, &loc, &mut Vec::new())
    }
}

/// Load and validate a model file.
pub fn load(path: &Path) -> Result<Model, ModelError> {
    let file = path.display().to_string();
    let src = std::fs::read_to_string(path).map_err(|e| ModelError {
        file: file.clone(),
        line: 0,
        column: 0,
        key: String::new(),
        message: format!("cannot read model file: {e}"),
    })?;
    load_str(&file, &src)
}

fn scope_accels(coords: &[String]) -> Vec<String> {
    coords.iter().map(|q| acceleration_name(q)).collect()
}

fn is_ident(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(ch) if ch.is_ascii_alphabetic() || ch == '_')
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

fn is_coordinate_form(form: &[Atom], velocity: &str, coords: &[String]) -> bool {
    let Some(i) = coords.iter().position(|q| velocity_name(q) == velocity) else {
        return false;
    };
    form.iter()
        .enumerate()
        .all(|(j, a)| if j == i { a.is_one() } else { a.is_zero() })
}

/// One row of one-form coefficients, in the order of `coordinates`, configuration-only.
fn load_form(
    ld: &Loader,
    scope: &mut Scope,
    form: &[SExpr],
    key: &str,
) -> Result<Vec<Atom>, ModelError> {
    let mut row = Vec::new();
    for (j, c) in form.iter().enumerate() {
        let a = ld.expr_in(scope, c, &format!("{key}[{j}]"))?;
        only_configuration(ld, &a, scope.coordinates, c, &format!("{key}[{j}]"))?;
        row.push(a);
    }
    Ok(row)
}

/// One-form coefficients may depend on the configuration and parameters only.
fn only_configuration(
    ld: &Loader,
    a: &Atom,
    coords: &[String],
    s: &SExpr,
    key: &str,
) -> Result<(), ModelError> {
    for q in coords {
        for v in [velocity_name(q), acceleration_name(q)] {
            if !a.derivative(ld.ns.sym(&v)).is_zero() {
                return Err(ld.err(
                    ld.inner(s),
                    key,
                    format!("a one-form coefficient may not depend on the velocity `{v}`"),
                ));
            }
        }
    }
    Ok(())
}

/// The Lagrangian must be at most quadratic in the velocities (coordinate velocities and
/// inputs that are the derivative of nothing else are treated alike here: coordinate ones).
fn check_quadratic(
    ld: &Loader,
    l: &Atom,
    coords: &[String],
    _inputs: &[Input],
    s: &SExpr,
) -> Result<(), ModelError> {
    let vels: Vec<String> = coords.iter().map(|q| velocity_name(q)).collect();
    for a in &vels {
        let da = l.derivative(ld.ns.sym(a));
        if da.is_zero() {
            continue;
        }
        for b in &vels {
            let dab = da.derivative(ld.ns.sym(b));
            if dab.is_zero() {
                continue;
            }
            for c in &vels {
                let dabc = dab.derivative(ld.ns.sym(c)).expand();
                if !dabc.is_zero() {
                    return Err(ld.err(
                        ld.inner(s),
                        "lagrangian.expression",
                        format!("the Lagrangian is not quadratic in the velocities: d3L/d{a} d{b} d{c} = {dabc} is not zero"),
                    ));
                }
            }
        }
    }
    Ok(())
}

mod geometry;
mod kernels;
mod load;
mod runtime;
pub use geometry::{Geometry, GeometryPart, MOMENTUM};
pub use load::load_str;
use runtime::{load_runtime, Drawing};
