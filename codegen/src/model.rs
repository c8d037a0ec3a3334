//! Model files: TOML holding expression strings. Loading validates everything a user can get
//! wrong and reports it as a [`ModelError`] naming the file, line, key and cause.
//!
//! See `model/README.md` for the format.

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

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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
    /// Chart accelerations and the reconstruction.
    Accelerations {
        chart: usize,
        route: Route,
        prescribed: Vec<usize>,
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
    /// `(coordinate, chart velocity)` of each prescribed coordinate.
    pub prescribed: Vec<(usize, usize)>,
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
}

/// The scenario shorthand `head`/`tail`/`joint` (two_link's): which parameters are a link's
/// mass, length and inertia, which are the joint's stiffness and damping, and the joint.
#[derive(Debug, Clone)]
pub struct Shorthand {
    pub head: [usize; 3],
    pub tail: [usize; 3],
    pub spring: [usize; 2],
    pub joint: usize,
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

thread_local! {
    static NAMESPACE: std::cell::RefCell<String> = const { std::cell::RefCell::new(String::new()) };
}

/// Make `model` the namespace of the symbols [`sym`] creates from now on (on this thread).
///
/// symbolica orders terms by the order in which symbols were first created, and that order
/// shapes CSE and so the rounding of the emitted code. Giving each model its own namespace
/// makes a model's symbols, and its generated code, independent of which other models were
/// derived before it in the same process (the build script derives all of `model/`).
pub fn enter(model: &str) {
    NAMESPACE.with(|n| *n.borrow_mut() = model.to_string());
}

/// The symbolica symbol for a model name, in the current model's namespace (see [`enter`]).
pub fn sym(name: &str) -> Symbol {
    NAMESPACE.with(|n| {
        let n = n.borrow();
        if n.is_empty() {
            symbol!(name)
        } else {
            let full = format!("{}::{name}", n);
            symbol!(full.as_str())
        }
    })
}
pub fn var(name: &str) -> Atom {
    Atom::var(sym(name))
}

impl Model {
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
    pub fn dt(&self, e: &Atom) -> Result<Atom, String> {
        dt(e, self.coordinates, self.inputs)
    }
}

/// Total time derivative: chain rule through coordinates, their velocities and the inputs
/// that declare a derivative. Accelerations and inputs without one may not be differentiated.
pub fn dt(e: &Atom, coordinates: &[String], inputs: &[Input]) -> Result<Atom, String> {
    let mut out = Atom::num(0);
    for q in coordinates {
        let dq = e.derivative(sym(q));
        if !dq.is_zero() {
            out += dq * var(&velocity_name(q));
        }
        let dv = e.derivative(sym(&velocity_name(q)));
        if !dv.is_zero() {
            out += dv * var(&acceleration_name(q));
        }
        if !e.derivative(sym(&acceleration_name(q))).is_zero() {
            return Err(format!(
                "dt() of an expression holding the acceleration `{}`: third derivatives are not supported",
                acceleration_name(q)
            ));
        }
    }
    for inp in inputs {
        let d = e.derivative(sym(&inp.name));
        if d.is_zero() {
            continue;
        }
        match inp.derivative {
            Some(j) => out += d * var(&inputs[j].name),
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
            Some(_) => var(n),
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
                "dt" => scope.dt(&x).map_err(|m| ld.err(at.base + off, &at.key, m))?,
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

/// Load and validate a model from text; `file` names it in errors.
pub fn load_str(file: &str, src: &str) -> Result<Model, ModelError> {
    let ld = Loader {
        file: file.to_string(),
        src,
    };
    if src.trim().is_empty() {
        return Err(ld.err(
            0,
            "",
            "the model file is empty; see model/README.md for the format",
        ));
    }
    let raw: RawModel = toml::from_str(src).map_err(|e| {
        let off = e.span().map(|s| s.start).unwrap_or(0);
        ld.err(off, "", format!("TOML: {}", e.message()))
    })?;
    let missing = |what: &str| {
        ld.err(
            0,
            what,
            format!("missing section `{what}`; every model needs it"),
        )
    };

    let name = raw.name.ok_or_else(|| missing("name"))?;
    let name_str = name.get_ref().clone();
    if !is_ident(&name_str) {
        return Err(ld.err(
            name.span().start,
            "name",
            "model name must be a Rust identifier",
        ));
    }
    enter(&format!("shoal_model_{name_str}"));

    // --- names and duplicates
    let mut kinds: HashMap<String, NameKind> = HashMap::new();
    let mut declare = |n: &Spanned<String>, kind: NameKind, key: &str| -> Result<(), ModelError> {
        let s = n.get_ref();
        if !is_ident(s) {
            return Err(ld.err(n.span().start, key, format!("`{s}` is not a valid name")));
        }
        if crate::expr::FUNCTIONS.contains(&s.as_str()) {
            return Err(ld.err(n.span().start, key, format!("`{s}` is a function name")));
        }
        if let Some(why) = reserved_reason(s) {
            return Err(ld.err(n.span().start, key, why));
        }
        if kinds.insert(s.clone(), kind).is_some() {
            return Err(ld.err(n.span().start, key, format!("duplicate name `{s}`")));
        }
        Ok(())
    };
    let coords_raw = raw.coordinates.ok_or_else(|| missing("coordinates"))?;
    if coords_raw.get_ref().is_empty() {
        return Err(ld.err(
            coords_raw.span().start,
            "coordinates",
            "no coordinates declared",
        ));
    }
    let mut coordinates = Vec::new();
    for (i, c) in coords_raw.get_ref().iter().enumerate() {
        declare(c, NameKind::Coordinate(i), "coordinates")?;
        let sc = |s: String| Spanned::new(c.span(), s);
        declare(
            &sc(velocity_name(c.get_ref())),
            NameKind::Velocity(i),
            "coordinates",
        )?;
        declare(
            &sc(acceleration_name(c.get_ref())),
            NameKind::Acceleration(i),
            "coordinates",
        )?;
        coordinates.push(c.get_ref().clone());
    }
    let mut coordinate_units = vec![String::new(); coordinates.len()];
    for (q, u) in raw.units.unwrap_or_default() {
        let i = coordinates
            .iter()
            .position(|c| c == q.get_ref())
            .ok_or_else(|| {
                ld.err(
                    q.span().start,
                    &format!("units.{}", q.get_ref()),
                    format!("`{}` is not a coordinate", q.get_ref()),
                )
            })?;
        coordinate_units[i] = u;
    }
    let mut parameters = Vec::new();
    let raw_params = raw.parameters.unwrap_or_default();
    let mut param_order: Vec<usize> = (0..raw_params.len()).collect();
    let starts: Vec<usize> = raw_params.keys().map(|k| k.span().start).collect();
    param_order.sort_by_key(|&i| starts[i]);
    for (i, (n, p)) in raw_params.into_iter().enumerate() {
        declare(
            &n,
            NameKind::Parameter(i),
            &format!("parameters.{}", n.get_ref()),
        )?;
        parameters.push(Param {
            name: n.get_ref().clone(),
            doc: p.doc.unwrap_or_default(),
            unit: p.unit.unwrap_or_default(),
            typical: p.typical.unwrap_or(1.0),
        });
    }
    let raw_inputs: Vec<_> = raw.inputs.unwrap_or_default().into_iter().collect();
    for (i, (n, _)) in raw_inputs.iter().enumerate() {
        declare(n, NameKind::Input(i), &format!("inputs.{}", n.get_ref()))?;
    }
    let mut inputs = Vec::new();
    for (n, r) in &raw_inputs {
        let derivative = match &r.derivative {
            None => None,
            Some(d) => Some(
                raw_inputs
                    .iter()
                    .position(|(m, _)| m.get_ref() == d.get_ref())
                    .ok_or_else(|| {
                        ld.err(
                            d.span().start,
                            &format!("inputs.{}.derivative", n.get_ref()),
                            format!("`{}` is not a declared input", d.get_ref()),
                        )
                    })?,
            ),
        };
        inputs.push(Input {
            name: n.get_ref().clone(),
            doc: r.doc.clone().unwrap_or_default(),
            unit: r.unit.clone().unwrap_or_default(),
            derivative,
        });
    }
    let mut raw_defs = HashMap::new();
    for (n, e) in raw.definitions.unwrap_or_default() {
        let key = format!("definitions.{}", n.get_ref());
        declare(&n, NameKind::Definition, &key)?;
        let base = ld.inner(&e);
        let parsed = expr::parse(e.get_ref()).map_err(|er| {
            ld.err(
                base + er.offset,
                &key,
                format!("syntax error: {}", er.message),
            )
        })?;
        raw_defs.insert(n.get_ref().clone(), (parsed, SExprLoc { key, base }));
    }
    // Definitions are checked eagerly so that errors in unused ones are reported too.
    let mut scope = Scope {
        kinds,
        coordinates: &coordinates,
        inputs: &inputs,
        raw_defs: raw_defs.clone(),
        defs: HashMap::new(),
    };
    let mut def_names: Vec<_> = raw_defs.keys().cloned().collect();
    def_names.sort();
    for n in def_names {
        let (ex, loc) = raw_defs[&n].clone();
        if !scope.defs.contains_key(&n) {
            let a = lower(&ld, &mut scope, &ex, &loc, &mut vec![n.clone()])?;
            scope.defs.insert(n, a);
        }
    }

    let n = coordinates.len();
    let forces_of = |ld: &Loader,
                     scope: &mut Scope,
                     raw: &BTreeMap<Spanned<String>, SExpr>,
                     sect: &str|
     -> Result<Vec<Atom>, ModelError> {
        let mut f = vec![Atom::num(0); n];
        for (q, e) in raw {
            let key = format!("{sect}.forces.{}", q.get_ref());
            let i = coordinates
                .iter()
                .position(|c| c == q.get_ref())
                .ok_or_else(|| {
                    ld.err(
                        q.span().start,
                        &key,
                        format!("`{}` is not a coordinate", q.get_ref()),
                    )
                })?;
            f[i] = ld.expr_in(scope, e, &key)?;
        }
        Ok(f)
    };

    // --- Lagrangian
    let lag = raw.lagrangian.ok_or_else(|| missing("lagrangian"))?;
    let lagrangian = ld.expr_in(
        &mut scope,
        &lag.get_ref().expression,
        "lagrangian.expression",
    )?;
    let forces = forces_of(&ld, &mut scope, &lag.get_ref().forces, "lagrangian")?;
    for a in scope_accels(&coordinates) {
        if !lagrangian.derivative(sym(&a)).is_zero() {
            return Err(ld.err(
                ld.inner(&lag.get_ref().expression),
                "lagrangian.expression",
                format!("the Lagrangian depends on the acceleration `{a}`"),
            ));
        }
    }
    check_quadratic(
        &ld,
        &lagrangian,
        &coordinates,
        &inputs,
        &lag.get_ref().expression,
    )?;

    let appellian = match raw.appellian {
        None => None,
        Some(app) => {
            let s = ld.expr_in(
                &mut scope,
                &app.get_ref().expression,
                "appellian.expression",
            )?;
            let f = forces_of(&ld, &mut scope, &app.get_ref().forces, "appellian")?;
            Some((s, f))
        }
    };

    // --- constraints
    let cons_raw = raw.constraints.ok_or_else(|| missing("constraints"))?;
    let mut constraints = Vec::new();
    for (cn, form) in cons_raw {
        let key = format!("constraints.{}", cn.get_ref());
        if form.get_ref().len() != n {
            return Err(ld.err(
                form.span().start,
                &key,
                format!(
                    "one-form has {} coefficients but there are {n} coordinates ({})",
                    form.get_ref().len(),
                    coordinates.join(", ")
                ),
            ));
        }
        let mut row = Vec::new();
        for (j, c) in form.get_ref().iter().enumerate() {
            let a = ld.expr_in(&mut scope, c, &format!("{key}[{j}]"))?;
            only_configuration(&ld, &a, &coordinates, c, &format!("{key}[{j}]"))?;
            row.push(a);
        }
        constraints.push((cn.get_ref().clone(), row));
    }

    // --- charts
    let charts_raw = raw.charts.ok_or_else(|| missing("charts"))?;
    let mut charts = Vec::new();
    let mut chart_spans = Vec::new();
    for (cn, ch) in charts_raw {
        let key = format!("charts.{}", cn.get_ref());
        let c = ch.get_ref();
        let m = n - constraints.len();
        if c.velocities.len() != m || c.forms.get_ref().len() != m {
            return Err(ld.err(
                ch.span().start,
                &key,
                format!(
                    "a chart needs {m} velocities and {m} forms ({n} coordinates minus {} constraints); it has {} and {}",
                    constraints.len(),
                    c.velocities.len(),
                    c.forms.get_ref().len()
                ),
            ));
        }
        let mut velocities = Vec::new();
        for (k, v) in c.velocities.iter().enumerate() {
            let is_coord_vel = matches!(scope.kinds.get(v.get_ref()), Some(NameKind::Velocity(_)));
            if !is_ident(v.get_ref()) {
                return Err(ld.err(
                    v.span().start,
                    &key,
                    format!("`{}` is not a valid name", v.get_ref()),
                ));
            }
            if let Some(why) = reserved_reason(v.get_ref()) {
                return Err(ld.err(v.span().start, &format!("{key}.velocities[{k}]"), why));
            }
            if !is_coord_vel && scope.kinds.contains_key(v.get_ref()) {
                return Err(ld.err(
                    v.span().start,
                    &format!("{key}.velocities[{k}]"),
                    format!("duplicate name `{}`: chart velocities must be new names or coordinate velocities", v.get_ref()),
                ));
            }
            velocities.push(v.get_ref().clone());
        }
        let mut forms = Vec::new();
        for (k, f) in c.forms.get_ref().iter().enumerate() {
            let fkey = format!("{key}.forms[{k}]");
            if f.get_ref().len() != n {
                return Err(ld.err(
                    f.span().start,
                    &fkey,
                    format!(
                        "one-form has {} coefficients but there are {n} coordinates",
                        f.get_ref().len()
                    ),
                ));
            }
            let mut row = Vec::new();
            for (j, e) in f.get_ref().iter().enumerate() {
                let a = ld.expr_in(&mut scope, e, &format!("{fkey}[{j}]"))?;
                only_configuration(&ld, &a, &coordinates, e, &format!("{fkey}[{j}]"))?;
                row.push(a);
            }
            forms.push(row);
        }
        let mut units: Vec<String> = velocities
            .iter()
            .map(|v| match scope.kinds.get(v) {
                Some(NameKind::Velocity(i)) if !coordinate_units[*i].is_empty() => {
                    format!("{}/s", coordinate_units[*i])
                }
                _ => String::new(),
            })
            .collect();
        for (v, un) in c.units.clone().unwrap_or_default() {
            let k = velocities
                .iter()
                .position(|x| x == v.get_ref())
                .ok_or_else(|| {
                    ld.err(
                        v.span().start,
                        &format!("{key}.units.{}", v.get_ref()),
                        format!("`{}` is not a velocity of this chart", v.get_ref()),
                    )
                })?;
            units[k] = un;
        }
        chart_spans.push((ch.span().start, key.clone()));
        charts.push(Chart {
            name: cn.get_ref().clone(),
            velocities,
            forms,
            units,
        });
    }

    // --- kernels
    let kernels_raw = raw.kernels.ok_or_else(|| missing("kernels"))?;
    let mut kernels = Vec::new();
    let mut kernel_names = HashSet::new();
    for (ki, k) in kernels_raw.iter().enumerate() {
        let kr = k.get_ref();
        let key = format!("kernels[{ki}]");
        let at = k.span().start;
        if !is_ident(kr.name.get_ref()) {
            return Err(ld.err(
                kr.name.span().start,
                &key,
                "kernel name must be a Rust identifier",
            ));
        }
        if let Some(why) = reserved_reason(kr.name.get_ref()) {
            return Err(ld.err(kr.name.span().start, &format!("{key}.name"), why));
        }
        if kr.name.get_ref() == "draw" || kr.name.get_ref() == "regularity" {
            return Err(ld.err(
                kr.name.span().start,
                &format!("{key}.name"),
                format!(
                    "kernel name `{}` is reserved: shoal generates it from [drawing] or [runtime]",
                    kr.name.get_ref()
                ),
            ));
        }
        if !kernel_names.insert(kr.name.get_ref().clone()) {
            return Err(ld.err(
                kr.name.span().start,
                &key,
                format!("duplicate kernel name `{}`", kr.name.get_ref()),
            ));
        }
        let chart_of = |ld: &Loader| -> Result<usize, ModelError> {
            let c = kr
                .chart
                .as_ref()
                .ok_or_else(|| ld.err(at, &key, "this kind needs `chart`"))?;
            charts
                .iter()
                .position(|ch| &ch.name == c.get_ref())
                .ok_or_else(|| {
                    ld.err(
                        c.span().start,
                        &format!("{key}.chart"),
                        format!("no chart named `{}`", c.get_ref()),
                    )
                })
        };
        let route_of = |ld: &Loader| -> Result<Route, ModelError> {
            match kr.route.as_ref().map(|r| r.get_ref().as_str()) {
                None | Some("lagrange") => Ok(Route::Lagrange),
                Some("appell") => {
                    if appellian.is_none() {
                        return Err(ld.err(
                            at,
                            &key,
                            "route `appell` needs an [appellian] section",
                        ));
                    }
                    Ok(Route::Appell)
                }
                Some(other) => Err(ld.err(
                    kr.route.as_ref().unwrap().span().start,
                    &format!("{key}.route"),
                    format!("unknown route `{other}` (use \"lagrange\" or \"appell\")"),
                )),
            }
        };
        let chart_vel =
            |ld: &Loader, c: usize, v: &Spanned<String>, what: &str| -> Result<usize, ModelError> {
                charts[c]
                    .velocities
                    .iter()
                    .position(|u| u == v.get_ref())
                    .ok_or_else(|| {
                        ld.err(
                            v.span().start,
                            &format!("{key}.{what}"),
                            format!(
                                "`{}` is not a velocity of chart `{}`",
                                v.get_ref(),
                                charts[c].name
                            ),
                        )
                    })
            };
        let input_list =
            |ld: &Loader, list: &[Spanned<String>], what: &str| -> Result<Vec<usize>, ModelError> {
                list.iter()
                    .map(|s| {
                        inputs
                            .iter()
                            .position(|i| &i.name == s.get_ref())
                            .ok_or_else(|| {
                                ld.err(
                                    s.span().start,
                                    &format!("{key}.{what}"),
                                    format!("`{}` is not a declared input", s.get_ref()),
                                )
                            })
                    })
                    .collect()
            };
        // Keys that do not belong to this kind are errors, not silently ignored.
        let present: Vec<(&str, Option<usize>)> = [
            ("chart", kr.chart.as_ref().map(|v| v.span().start)),
            ("route", kr.route.as_ref().map(|v| v.span().start)),
            ("field", kr.field.as_ref().map(|v| v.span().start)),
            ("momentum", kr.momentum.as_ref().map(|v| v.span().start)),
            ("prescribed", kr.prescribed.first().map(|v| v.span().start)),
            ("target", kr.target.as_ref().map(|v| v.span().start)),
            ("affine_in", kr.affine_in.first().map(|v| v.span().start)),
            (
                "momentum_of",
                kr.momentum_of.first().map(|v| v.span().start),
            ),
            ("outputs", kr.outputs.first().map(|v| v.span().start)),
            (
                "expressions",
                kr.expressions.keys().next().map(|v| v.span().start),
            ),
            ("of", kr.of.first().map(|v| v.span().start)),
            ("wrt", kr.wrt.first().map(|v| v.span().start)),
        ]
        .into_iter()
        .filter(|(_, at)| at.is_some())
        .collect();
        let allowed: &[&str] = match kr.kind.get_ref().as_str() {
            "momentum" => &["chart", "field"],
            "momentum_equation" => &["chart", "field", "momentum"],
            "accelerations" => &["chart", "route", "prescribed"],
            "coupling" => &["chart", "route", "prescribed", "momentum_of", "affine_in"],
            "control_affine" => &["chart", "route", "target", "affine_in", "outputs"],
            "expressions" => &["expressions"],
            "constraints" => &[],
            "determinant" => &["chart"],
            "partials" => &["chart", "of", "wrt"],
            _ => &[
                "chart",
                "route",
                "field",
                "momentum",
                "prescribed",
                "target",
                "affine_in",
                "momentum_of",
                "outputs",
                "expressions",
                "of",
                "wrt",
            ],
        };
        if let Some((k, at)) = present.iter().find(|(k, _)| !allowed.contains(k)) {
            return Err(ld.err(
                at.unwrap_or(0),
                &format!("{key}.{k}"),
                format!(
                    "`{k}` does not belong to the kernel kind `{}` (its keys: name, kind, doc, set, keep{}{})",
                    kr.kind.get_ref(),
                    if allowed.is_empty() { "" } else { ", " },
                    allowed.join(", ")
                ),
            ));
        }
        let kind = match kr.kind.get_ref().as_str() {
            "momentum" | "momentum_equation" => {
                let c = chart_of(&ld)?;
                let f = kr.field.as_ref().ok_or_else(|| ld.err(at, &key, "this kind needs `field`"))?;
                let field = chart_vel(&ld, c, f, "field")?;
                if kr.kind.get_ref() == "momentum" {
                    KernelKind::Momentum { chart: c, field }
                } else {
                    let momentum = kr.momentum.as_ref().map(|m| m.get_ref().clone()).unwrap_or_else(|| "p".into());
                    if scope.kinds.contains_key(&momentum) || charts[c].velocities.contains(&momentum) {
                        return Err(ld.err(at, &format!("{key}.momentum"), format!("duplicate name `{momentum}`")));
                    }
                    KernelKind::MomentumEquation { chart: c, field, momentum }
                }
            }
            "accelerations" | "coupling" => {
                let c = chart_of(&ld)?;
                let route = route_of(&ld)?;
                let mut prescribed = Vec::new();
                for p in &kr.prescribed {
                    let k = chart_vel(&ld, c, p, "prescribed")?;
                    if !is_coordinate_form(&charts[c].forms[k], &charts[c].velocities[k], &coordinates) {
                        return Err(ld.err(
                            p.span().start,
                            &format!("{key}.prescribed"),
                            format!("`{}` can be prescribed only if it is a coordinate velocity whose form is that coordinate's d()", p.get_ref()),
                        ));
                    }
                    prescribed.push(k);
                }
                if kr.kind.get_ref() == "accelerations" {
                    KernelKind::Accelerations { chart: c, route, prescribed }
                } else {
                    let momentum_of = input_list(&ld, &kr.momentum_of, "momentum_of")?;
                    let affine_in = input_list(&ld, &kr.affine_in, "affine_in")?;
                    if momentum_of.is_empty() || affine_in.len() != momentum_of.len() {
                        return Err(ld.err(at, &key, "`coupling` needs `momentum_of` and `affine_in` of equal, non-zero length"));
                    }
                    KernelKind::Coupling { chart: c, route, prescribed, momentum_of, affine_in }
                }
            }
            "control_affine" => {
                let c = chart_of(&ld)?;
                let route = route_of(&ld)?;
                let t = kr.target.as_ref().ok_or_else(|| ld.err(at, &key, "this kind needs `target`"))?;
                let target = coordinates.iter().position(|q| q == t.get_ref()).ok_or_else(|| {
                    ld.err(t.span().start, &format!("{key}.target"), format!("`{}` is not a coordinate", t.get_ref()))
                })?;
                let affine_in = input_list(&ld, &kr.affine_in, "affine_in")?;
                if kr.outputs.len() != affine_in.len() + 1 {
                    return Err(ld.err(at, &format!("{key}.outputs"), format!(
                        "`outputs` must name the drift and one coefficient per `affine_in` entry ({} names)",
                        affine_in.len() + 1
                    )));
                }
                KernelKind::ControlAffine { chart: c, route, target, affine_in }
            }
            "expressions" => {
                let mut exprs = Vec::new();
                for (n, e) in &kr.expressions {
                    let ekey = format!("{key}.expressions.{}", n.get_ref());
                    if !is_ident(n.get_ref()) {
                        return Err(ld.err(n.span().start, &ekey, "output name must be an identifier"));
                    }
                    if let Some(why) = reserved_reason(n.get_ref()) {
                        return Err(ld.err(n.span().start, &ekey, why));
                    }
                    exprs.push((n.get_ref().clone(), ld.expr_in(&mut scope, e, &ekey)?));
                }
                if exprs.is_empty() {
                    return Err(ld.err(at, &key, "`expressions` kernel has no expressions"));
                }
                KernelKind::Expressions { exprs }
            }
            "constraints" => KernelKind::Constraints,
            "determinant" => KernelKind::Determinant { chart: chart_of(&ld)? },
            "partials" => {
                let c = chart_of(&ld)?;
                let mut of = Vec::new();
                for o in &kr.of {
                    let i = coordinates.iter().position(|q| velocity_name(q) == *o.get_ref()).ok_or_else(|| {
                        ld.err(o.span().start, &format!("{key}.of"), format!("`{}` is not a coordinate velocity (one of {})", o.get_ref(), coordinates.iter().map(|q| velocity_name(q)).collect::<Vec<_>>().join(", ")))
                    })?;
                    of.push(i);
                }
                if of.is_empty() {
                    return Err(ld.err(at, &key, "`partials` needs `of`: the coordinate velocities to differentiate"));
                }
                let mut wrt = Vec::new();
                for w in &kr.wrt {
                    if let Some(i) = coordinates.iter().position(|q| q == w.get_ref()) {
                        wrt.push(Wrt::Coordinate(i));
                    } else if let Some(k) = charts[c].velocities.iter().position(|u| u == w.get_ref()) {
                        wrt.push(Wrt::ChartVelocity(k));
                    } else {
                        return Err(ld.err(w.span().start, &format!("{key}.wrt"), format!("`{}` is neither a coordinate nor a velocity of chart `{}`", w.get_ref(), charts[c].name)));
                    }
                }
                KernelKind::Partials { chart: c, of, wrt }
            }
            other => {
                return Err(ld.err(
                    kr.kind.span().start,
                    &format!("{key}.kind"),
                    format!("unknown kernel kind `{other}` (momentum, momentum_equation, accelerations, control_affine, coupling, expressions, constraints, partials, determinant)"),
                ))
            }
        };
        let mut set = Vec::new();
        for (inp, e) in &kr.set {
            let skey = format!("{key}.set.{}", inp.get_ref());
            let i = inputs
                .iter()
                .position(|x| &x.name == inp.get_ref())
                .ok_or_else(|| {
                    ld.err(
                        inp.span().start,
                        &skey,
                        format!("`{}` is not a declared input", inp.get_ref()),
                    )
                })?;
            set.push((i, ld.expr_in(&mut scope, e, &skey)?));
        }
        kernels.push(KernelSpec {
            name: kr.name.get_ref().clone(),
            doc: kr.doc.clone().unwrap_or_default(),
            kind,
            set,
            outputs: kr.outputs.iter().map(|o| o.get_ref().clone()).collect(),
            keep: kr.keep.iter().map(|o| o.get_ref().clone()).collect(),
            line: ld.loc(at).0,
        });
    }
    if kernels.is_empty() {
        return Err(ld.err(0, "kernels", "no kernels requested"));
    }

    // --- drawing: a `draw` kernel of points, and the segments between them
    let mut drawing = None;
    if let Some(dr) = &raw.drawing {
        let d = dr.get_ref();
        let mut points = Vec::new();
        let mut names = Vec::new();
        for (pn, xy) in &d.points {
            let key = format!("drawing.points.{}", pn.get_ref());
            if !is_ident(pn.get_ref()) {
                return Err(ld.err(pn.span().start, &key, "point name must be an identifier"));
            }
            if xy.get_ref().len() != 2 {
                return Err(ld.err(
                    xy.span().start,
                    &key,
                    format!("a point is [x, y]; this has {} entries", xy.get_ref().len()),
                ));
            }
            let x = ld.expr_in(&mut scope, &xy.get_ref()[0], &format!("{key}[0]"))?;
            only_configuration(
                &ld,
                &x,
                &coordinates,
                &xy.get_ref()[0],
                &format!("{key}[0]"),
            )?;
            let y = ld.expr_in(&mut scope, &xy.get_ref()[1], &format!("{key}[1]"))?;
            only_configuration(
                &ld,
                &y,
                &coordinates,
                &xy.get_ref()[1],
                &format!("{key}[1]"),
            )?;
            names.push(pn.get_ref().clone());
            points.push((pn.get_ref().clone(), x, y));
        }
        if points.is_empty() {
            return Err(ld.err(dr.span().start, "drawing.points", "no points to draw"));
        }
        let segs = |list: &[Spanned<Vec<Spanned<String>>>],
                    what: &str|
         -> Result<Vec<(usize, usize)>, ModelError> {
            let mut out = Vec::new();
            for (j, sg) in list.iter().enumerate() {
                let key = format!("drawing.{what}[{j}]");
                if sg.get_ref().len() != 2 {
                    return Err(ld.err(
                        sg.span().start,
                        &key,
                        "a segment is [\"point\", \"point\"]",
                    ));
                }
                let mut ends = [0usize; 2];
                for (e, nm) in sg.get_ref().iter().enumerate() {
                    ends[e] = names
                        .iter()
                        .position(|x| x == nm.get_ref())
                        .ok_or_else(|| {
                            ld.err(
                                nm.span().start,
                                &key,
                                format!(
                                    "`{}` is not a point of [drawing.points] ({})",
                                    nm.get_ref(),
                                    names.join(", ")
                                ),
                            )
                        })?;
                }
                out.push((ends[0], ends[1]));
            }
            Ok(out)
        };
        let links = segs(&d.links, "links")?;
        let wheels = segs(&d.wheels, "wheels")?;
        kernels.push(KernelSpec {
            name: "draw".into(),
            doc: "Points to draw (from the model's [drawing] section), relative to the platform."
                .into(),
            kind: KernelKind::Points { points },
            set: Vec::new(),
            outputs: Vec::new(),
            keep: Vec::new(),
            line: ld.loc(dr.span().start).0,
        });
        drawing = Some((kernels.len() - 1, links, wheels));
    }

    // --- runtime
    let runtime = match &raw.runtime {
        None => None,
        Some(rt) => Some(load_runtime(
            &ld,
            rt,
            &coordinates,
            &inputs,
            &charts,
            &mut kernels,
            drawing,
            &forces,
            &parameters,
        )?),
    };

    let model = Model {
        name: name_str,
        doc: raw.doc.unwrap_or_default(),
        path: file.to_string(),
        coordinates,
        coordinate_units,
        parameters,
        inputs,
        lagrangian,
        forces,
        appellian,
        constraints,
        charts,
        kernels,
        param_order,
        runtime,
    };
    // Charts must span the constraint distribution: [A; C] must be invertible.
    for (ci, (off, key)) in chart_spans.iter().enumerate() {
        let matrix: Vec<Vec<Atom>> = model
            .constraints
            .iter()
            .map(|(_, row)| row.clone())
            .chain(model.charts[ci].forms.iter().cloned())
            .collect();
        let mut vars: Vec<Atom> = model.coordinates.iter().map(|q| var(q)).collect();
        vars.extend(model.parameters.iter().map(|p| var(&p.name)));
        let fixed: Vec<f64> = model.parameters.iter().map(|p| p.typical).collect();
        if !crate::linalg::regular_somewhere(&matrix, &vars, model.coordinates.len(), &fixed) {
            return Err(ld.err(
                *off,
                key,
                "this chart does not span the constraint distribution: the matrix [constraints; chart forms] is singular at every sampled configuration",
            ));
        }
    }
    Ok(model)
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
            if !a.derivative(sym(&v)).is_zero() {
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
        let da = l.derivative(sym(a));
        if da.is_zero() {
            continue;
        }
        for b in &vels {
            let dab = da.derivative(sym(b));
            if dab.is_zero() {
                continue;
            }
            for c in &vels {
                let dabc = dab.derivative(sym(c)).expand();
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

/// The `draw` kernel's index, and the links and wheels between its points.
type Drawing = (usize, Vec<(usize, usize)>, Vec<(usize, usize)>);

/// Validate the `[runtime]` section against the kernels it names; adds the `regularity`
/// kernel (the determinant of the runtime chart).
#[allow(clippy::too_many_arguments)]
fn load_runtime(
    ld: &Loader,
    rt: &Spanned<RawRuntime>,
    coordinates: &[String],
    inputs: &[Input],
    charts: &[Chart],
    kernels: &mut Vec<KernelSpec>,
    drawing: Option<Drawing>,
    forces: &[Atom],
    parameters: &[Param],
) -> Result<Runtime, ModelError> {
    let r = rt.get_ref();
    let at = rt.span().start;
    let chart = charts
        .iter()
        .position(|c| &c.name == r.chart.get_ref())
        .ok_or_else(|| {
            ld.err(
                r.chart.span().start,
                "runtime.chart",
                format!("no chart named `{}`", r.chart.get_ref()),
            )
        })?;
    let coord = |s: &Spanned<String>, key: &str| -> Result<usize, ModelError> {
        coordinates
            .iter()
            .position(|q| q == s.get_ref())
            .ok_or_else(|| {
                ld.err(
                    s.span().start,
                    key,
                    format!(
                        "`{}` is not a coordinate ({})",
                        s.get_ref(),
                        coordinates.join(", ")
                    ),
                )
            })
    };
    let chart_vel = |s: &Spanned<String>, key: &str| -> Result<usize, ModelError> {
        charts[chart]
            .velocities
            .iter()
            .position(|u| u == s.get_ref())
            .ok_or_else(|| {
                ld.err(
                    s.span().start,
                    key,
                    format!(
                        "`{}` is not a velocity of chart `{}` ({})",
                        s.get_ref(),
                        charts[chart].name,
                        charts[chart].velocities.join(", ")
                    ),
                )
            })
    };
    let kernel = |s: &Spanned<String>, key: &str| -> Result<usize, ModelError> {
        kernels
            .iter()
            .position(|k| &k.name == s.get_ref())
            .ok_or_else(|| {
                ld.err(
                    s.span().start,
                    key,
                    format!("no kernel named `{}`", s.get_ref()),
                )
            })
    };
    let wrong = |s: &Spanned<String>, key: &str, want: &str| {
        ld.err(
            s.span().start,
            key,
            format!("kernel `{}` must be {want}", s.get_ref()),
        )
    };
    let pos = r.position.get_ref();
    if pos.len() != 2 {
        return Err(ld.err(
            r.position.span().start,
            "runtime.position",
            "`position` names two coordinates, [x, y]",
        ));
    }
    let position = [
        coord(&pos[0], "runtime.position")?,
        coord(&pos[1], "runtime.position")?,
    ];
    let heading = match &r.heading {
        None => None,
        Some(h) => Some(coord(h, "runtime.heading")?),
    };
    let platform = match &r.platform_velocity {
        None => None,
        Some(pv) => {
            let v = pv.get_ref();
            if v.len() != 2 {
                return Err(ld.err(
                    pv.span().start,
                    "runtime.platform_velocity",
                    "`platform_velocity` names two inputs, [X velocity, Y velocity]",
                ));
            }
            let mut vel = [0usize; 2];
            let mut acc = [0usize; 2];
            for a in 0..2 {
                vel[a] = inputs
                    .iter()
                    .position(|i| &i.name == v[a].get_ref())
                    .ok_or_else(|| {
                        ld.err(
                            v[a].span().start,
                            "runtime.platform_velocity",
                            format!("`{}` is not a declared input", v[a].get_ref()),
                        )
                    })?;
                acc[a] = inputs[vel[a]].derivative.ok_or_else(|| {
                    ld.err(
                        v[a].span().start,
                        "runtime.platform_velocity",
                        format!(
                            "input `{}` declares no `derivative` (the platform acceleration)",
                            v[a].get_ref()
                        ),
                    )
                })?;
            }
            Some((vel, acc))
        }
    };
    if r.modes.is_empty() {
        return Err(ld.err(
            at,
            "runtime.modes",
            "at least one mode is needed (the kernels that integrate the model)",
        ));
    }
    let mut modes = Vec::new();
    for (mi, m) in r.modes.iter().enumerate() {
        let mr = m.get_ref();
        let key = format!("runtime.modes[{mi}]");
        let mut prescribed = Vec::new();
        for p in &mr.prescribed {
            let i = coord(p, &format!("{key}.prescribed"))?;
            let k = charts[chart]
                .velocities
                .iter()
                .position(|u| *u == velocity_name(&coordinates[i]))
                .ok_or_else(|| {
                    ld.err(
                        p.span().start,
                        &format!("{key}.prescribed"),
                        format!(
                            "`{}` can be prescribed only if `{}` is a velocity of chart `{}`",
                            p.get_ref(),
                            velocity_name(&coordinates[i]),
                            charts[chart].name
                        ),
                    )
                })?;
            prescribed.push((i, k));
        }
        let mut want_pres: Vec<usize> = prescribed.iter().map(|p| p.1).collect();
        want_pres.sort();
        let ak = kernel(&mr.accelerations, &format!("{key}.accelerations"))?;
        match &kernels[ak].kind {
            KernelKind::Accelerations {
                chart: c,
                prescribed: kp,
                ..
            } if *c == chart && {
                let mut kp = kp.clone();
                kp.sort();
                kp == want_pres
            } => {}
            _ => {
                return Err(wrong(
                    &mr.accelerations,
                    &format!("{key}.accelerations"),
                    &format!(
                        "an `accelerations` kernel of chart `{}` with prescribed = [{}]",
                        charts[chart].name,
                        want_pres
                            .iter()
                            .map(|&k| format!("\"{}\"", charts[chart].velocities[k]))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ))
            }
        }
        if !kernels[ak].keep.is_empty() {
            return Err(wrong(
                &mr.accelerations,
                &format!("{key}.accelerations"),
                "a kernel with all its outputs (no `keep`)",
            ));
        }
        let coupling = match &mr.coupling {
            None => None,
            Some(cn) => {
                let ck = kernel(cn, &format!("{key}.coupling"))?;
                let ok = match (&kernels[ck].kind, platform) {
                    (
                        KernelKind::Coupling {
                            chart: c,
                            prescribed: kp,
                            momentum_of,
                            affine_in,
                            ..
                        },
                        Some((vel, acc)),
                    ) => {
                        let mut kp = kp.clone();
                        kp.sort();
                        *c == chart
                            && kp == want_pres
                            && momentum_of[..] == vel[..]
                            && affine_in[..] == acc[..]
                            && kernels[ck].keep.is_empty()
                    }
                    _ => false,
                };
                if !ok {
                    return Err(wrong(
                        cn,
                        &format!("{key}.coupling"),
                        "a `coupling` kernel of the runtime chart, with the mode's `prescribed`, momentum_of = runtime.platform_velocity, affine_in = their derivatives, and no `keep` (and [runtime] needs `platform_velocity`)",
                    ));
                }
                Some(ck)
            }
        };
        modes.push(Mode {
            prescribed,
            accelerations: ak,
            coupling,
        });
    }
    let energy = match &r.energy {
        None => None,
        Some(e) => {
            let k = kernel(e, "runtime.energy")?;
            match &kernels[k].kind {
                KernelKind::Expressions { exprs }
                    if exprs.iter().any(|(n, _)| n == "kinetic")
                        && exprs
                            .iter()
                            .all(|(n, _)| n == "kinetic" || n == "potential") => {}
                _ => return Err(wrong(
                    e,
                    "runtime.energy",
                    "an `expressions` kernel with outputs `kinetic` and, optionally, `potential`",
                )),
            }
            Some(k)
        }
    };
    let residuals = match &r.residuals {
        None => None,
        Some(e) => {
            let k = kernel(e, "runtime.residuals")?;
            if !matches!(kernels[k].kind, KernelKind::Constraints) || !kernels[k].keep.is_empty() {
                return Err(wrong(
                    e,
                    "runtime.residuals",
                    "a `constraints` kernel without `keep`",
                ));
            }
            Some(k)
        }
    };
    let control = match &r.control {
        None => None,
        Some(c) => {
            let cr = c.get_ref();
            let h = heading.ok_or_else(|| {
                ld.err(
                    c.span().start,
                    "runtime.control",
                    "heading control needs `runtime.heading`",
                )
            })?;
            let (_, acc) = platform.ok_or_else(|| {
                ld.err(
                    c.span().start,
                    "runtime.control",
                    "heading control needs `runtime.platform_velocity` (the platform is the input)",
                )
            })?;
            let joint = coord(&cr.joint, "runtime.control.joint")?;
            let jv = charts[chart]
                .velocities
                .iter()
                .position(|u| *u == velocity_name(&coordinates[joint]))
                .ok_or_else(|| {
                    ld.err(
                        cr.joint.span().start,
                        "runtime.control.joint",
                        format!(
                            "`{}` must be a velocity of chart `{}`",
                            velocity_name(&coordinates[joint]),
                            charts[chart].name
                        ),
                    )
                })?;
            let speed = chart_vel(&cr.speed, "runtime.control.speed")?;
            let hk = kernel(&cr.heading, "runtime.control.heading")?;
            match &kernels[hk].kind {
                KernelKind::ControlAffine {
                    chart: c,
                    target,
                    affine_in,
                    ..
                } if *c == chart && *target == h && affine_in[..] == acc[..] => {}
                _ => {
                    return Err(wrong(
                        &cr.heading,
                        "runtime.control.heading",
                        "a `control_affine` kernel of the runtime chart, target = runtime.heading, affine_in = the platform acceleration",
                    ))
                }
            }
            let tk = kernel(&cr.turn, "runtime.control.turn")?;
            match &kernels[tk].kind {
                KernelKind::Partials { chart: c, of, wrt }
                    if *c == chart
                        && of[..] == [h]
                        && wrt[..]
                            == [
                                Wrt::Coordinate(joint),
                                Wrt::ChartVelocity(jv),
                                Wrt::ChartVelocity(speed),
                            ]
                        && kernels[tk].keep.is_empty() => {}
                _ => {
                    return Err(wrong(
                        &cr.turn,
                        "runtime.control.turn",
                        &format!(
                            "a `partials` kernel of the runtime chart with of = [\"{}\"] and wrt = [\"{}\", \"{}\", \"{}\"]",
                            velocity_name(&coordinates[h]),
                            coordinates[joint],
                            charts[chart].velocities[jv],
                            charts[chart].velocities[speed]
                        ),
                    ))
                }
            }
            Some(Control {
                heading: hk,
                turn: tk,
                joint,
                joint_velocity: jv,
                speed,
            })
        }
    };
    kernels.push(KernelSpec {
        name: "regularity".into(),
        doc: format!(
            "Determinant of [constraints; forms of chart `{}`]: the runtime chart is regular where it is not zero.",
            charts[chart].name
        ),
        kind: KernelKind::Determinant { chart },
        set: Vec::new(),
        outputs: Vec::new(),
        keep: Vec::new(),
        line: ld.loc(at).0,
    });
    let regularity = kernels.len() - 1;
    let dissipation = parameters
        .iter()
        .enumerate()
        .filter(|(_, p)| forces.iter().any(|f| !f.derivative(sym(&p.name)).is_zero()))
        .map(|(i, _)| i)
        .collect();
    let shorthand = match &r.shorthand {
        None => None,
        Some(sh) => {
            let shr = sh.get_ref();
            let params_of =
                |list: &[Spanned<String>], key: &str, n: usize| -> Result<Vec<usize>, ModelError> {
                    if list.len() != n {
                        return Err(ld.err(
                            sh.span().start,
                            key,
                            format!("`{key}` names {n} parameters"),
                        ));
                    }
                    list.iter()
                        .map(|p| {
                            parameters
                                .iter()
                                .position(|q| &q.name == p.get_ref())
                                .ok_or_else(|| {
                                    ld.err(
                                        p.span().start,
                                        key,
                                        format!("`{}` is not a parameter", p.get_ref()),
                                    )
                                })
                        })
                        .collect()
                };
            let h = params_of(&shr.head, "runtime.shorthand.head", 3)?;
            let t = params_of(&shr.tail, "runtime.shorthand.tail", 3)?;
            let sp = params_of(&shr.spring, "runtime.shorthand.spring", 2)?;
            let joint = coord(&shr.joint, "runtime.shorthand.joint")?;
            if !charts[chart]
                .velocities
                .contains(&velocity_name(&coordinates[joint]))
            {
                return Err(ld.err(
                    shr.joint.span().start,
                    "runtime.shorthand.joint",
                    format!(
                        "`{}` must be a velocity of chart `{}`",
                        velocity_name(&coordinates[joint]),
                        charts[chart].name
                    ),
                ));
            }
            Some(Shorthand {
                head: [h[0], h[1], h[2]],
                tail: [t[0], t[1], t[2]],
                spring: [sp[0], sp[1]],
                joint,
            })
        }
    };
    let (draw, links, wheels) = match drawing {
        Some((k, l, w)) => (Some(k), l, w),
        None => (None, Vec::new(), Vec::new()),
    };
    Ok(Runtime {
        chart,
        position,
        heading,
        platform,
        modes,
        energy,
        residuals,
        regularity,
        draw,
        links,
        wheels,
        control,
        dissipation,
        shorthand,
    })
}
