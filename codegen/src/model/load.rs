//! Loading a model file, one function per section: name, coordinates, parameters, inputs,
//! definitions, Lagrangian, Appellian, constraints, charts, kernels (in `kernels.rs`), drawing
//! and runtime (in `runtime.rs`). Each returns the validated section or a located
//! [`ModelError`]; [`load_str`] only strings them together.

use super::kernels::load_kernels;
use super::*;

/// Load and validate a model from text; `file` names it in errors.
pub fn load_str(file: &str, src: &str) -> Result<Model, ModelError> {
    let ld = Loader {
        file: file.to_string(),
        src,
        ns: Namespace::named("shoal_unnamed_model"),
    };
    let raw = parse_raw(&ld, src)?;
    let RawModel {
        name,
        doc,
        coordinates: raw_coordinates,
        units,
        parameters: raw_parameters,
        inputs: raw_inputs,
        definitions,
        lagrangian: raw_lagrangian,
        appellian: raw_appellian,
        constraints: raw_constraints,
        charts: raw_charts,
        kernels: raw_kernels,
        runtime: raw_runtime,
        drawing: raw_drawing,
        geometry: raw_geometry,
    } = raw;
    let name = load_name(&ld, name)?;
    let ld = Loader {
        ns: Namespace::of_model(&name),
        ..ld
    };

    let mut kinds: HashMap<String, NameKind> = HashMap::new();
    let (coordinates, coordinate_units) =
        load_coordinates(&ld, &mut kinds, raw_coordinates, units)?;
    let (parameters, param_order) = load_parameters(&ld, &mut kinds, raw_parameters)?;
    let inputs = load_inputs(&ld, &mut kinds, raw_inputs)?;
    let raw_defs = parse_definitions(&ld, &mut kinds, definitions)?;
    let mut scope = Scope {
        kinds,
        coordinates: &coordinates,
        inputs: &inputs,
        raw_defs,
        defs: HashMap::new(),
    };
    lower_definitions(&ld, &mut scope)?;
    let (lagrangian, forces) = load_lagrangian(&ld, &mut scope, raw_lagrangian)?;
    let appellian = load_appellian(&ld, &mut scope, raw_appellian)?;
    let constraints = load_constraints(&ld, &mut scope, raw_constraints)?;
    let (charts, chart_spans) = load_charts(
        &ld,
        &mut scope,
        raw_charts,
        &coordinate_units,
        constraints.len(),
    )?;
    let mut kernels = load_kernels(&ld, &mut scope, raw_kernels, &charts, appellian.is_some())?;
    let drawing = match &raw_drawing {
        None => None,
        Some(dr) => Some(load_drawing(&ld, &mut scope, dr, &mut kernels)?),
    };
    let runtime = match &raw_runtime {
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

    let geometry = match &raw_geometry {
        None => None,
        Some(g) => Some(super::geometry::load_geometry(
            &ld,
            &mut scope,
            g,
            &charts,
            constraints.len(),
            &mut kernels,
        )?),
    };

    let model = Model {
        name,
        doc: doc.unwrap_or_default(),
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
        geometry,
        fingerprint: fingerprint(file, src),
        namespace: ld.ns.clone(),
        memo: Default::default(),
    };
    check_charts_span(&ld, &model, &chart_spans)?;
    Ok(model)
}

fn fingerprint(file: &str, src: &str) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    file.hash(&mut h);
    src.hash(&mut h);
    h.finish()
}

fn missing(ld: &Loader, what: &str) -> ModelError {
    ld.err(
        0,
        what,
        format!("missing section `{what}`; every model needs it"),
    )
}

fn parse_raw(ld: &Loader, src: &str) -> Result<RawModel, ModelError> {
    if src.trim().is_empty() {
        return Err(ld.err(
            0,
            "",
            "the model file is empty; see docs/models.md for the format",
        ));
    }
    toml::from_str(src).map_err(|e| {
        let off = e.span().map(|s| s.start).unwrap_or(0);
        ld.err(off, "", format!("TOML: {}", e.message()))
    })
}

/// `name`: a Rust identifier (it names the generated module).
fn load_name(ld: &Loader, name: Option<Spanned<String>>) -> Result<String, ModelError> {
    let name = name.ok_or_else(|| missing(ld, "name"))?;
    if !is_ident(name.get_ref()) {
        return Err(ld.err(
            name.span().start,
            "name",
            "model name must be a Rust identifier",
        ));
    }
    Ok(name.into_inner())
}

/// Declare a new name of the model; names are identifiers, not functions, not reserved by the
/// emitter, and declared once.
fn declare(
    ld: &Loader,
    kinds: &mut HashMap<String, NameKind>,
    n: &Spanned<String>,
    kind: NameKind,
    key: &str,
) -> Result<(), ModelError> {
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
}

/// `coordinates` (with their velocity and acceleration names) and `units`.
fn load_coordinates(
    ld: &Loader,
    kinds: &mut HashMap<String, NameKind>,
    raw: Option<Spanned<Vec<Spanned<String>>>>,
    units: Option<BTreeMap<Spanned<String>, String>>,
) -> Result<(Vec<String>, Vec<String>), ModelError> {
    let coords_raw = raw.ok_or_else(|| missing(ld, "coordinates"))?;
    if coords_raw.get_ref().is_empty() {
        return Err(ld.err(
            coords_raw.span().start,
            "coordinates",
            "no coordinates declared",
        ));
    }
    let mut coordinates = Vec::new();
    for (i, c) in coords_raw.get_ref().iter().enumerate() {
        declare(ld, kinds, c, NameKind::Coordinate(i), "coordinates")?;
        let sc = |s: String| Spanned::new(c.span(), s);
        declare(
            ld,
            kinds,
            &sc(velocity_name(c.get_ref())),
            NameKind::Velocity(i),
            "coordinates",
        )?;
        declare(
            ld,
            kinds,
            &sc(acceleration_name(c.get_ref())),
            NameKind::Acceleration(i),
            "coordinates",
        )?;
        coordinates.push(c.get_ref().clone());
    }
    let mut coordinate_units = vec![String::new(); coordinates.len()];
    for (q, u) in units.unwrap_or_default() {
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
    Ok((coordinates, coordinate_units))
}

/// `[parameters]`, alphabetical (as TOML tables iterate), with the file's declaration order.
fn load_parameters(
    ld: &Loader,
    kinds: &mut HashMap<String, NameKind>,
    raw: Option<BTreeMap<Spanned<String>, RawParam>>,
) -> Result<(Vec<Param>, Vec<usize>), ModelError> {
    let raw_params = raw.unwrap_or_default();
    let mut param_order: Vec<usize> = (0..raw_params.len()).collect();
    let starts: Vec<usize> = raw_params.keys().map(|k| k.span().start).collect();
    param_order.sort_by_key(|&i| starts[i]);
    let mut parameters = Vec::new();
    for (i, (n, p)) in raw_params.into_iter().enumerate() {
        declare(
            ld,
            kinds,
            &n,
            NameKind::Parameter(i),
            &format!("parameters.{}", n.get_ref()),
        )?;
        let key = format!("parameters.{}", n.get_ref());
        let at = n.span().start;
        let (min, max) = (
            p.min.unwrap_or(f64::NEG_INFINITY),
            p.max.unwrap_or(f64::INFINITY),
        );
        let positive = p.positive.unwrap_or(false);
        let typical = p.typical.unwrap_or(1.0);
        if min.is_nan() || max.is_nan() || min > max || (positive && max <= 0.0) {
            return Err(ld.err(
                at,
                &key,
                format!(
                    "the range min = {min}, max = {max}, positive = {positive} admits no value"
                ),
            ));
        }
        if !(min <= typical && typical <= max && (!positive || typical > 0.0)) {
            return Err(ld.err(
                at,
                &key,
                format!(
                    "typical = {typical} is outside the declared range (min = {min}, max = {max}, positive = {positive})"
                ),
            ));
        }
        parameters.push(Param {
            name: n.get_ref().clone(),
            doc: p.doc.unwrap_or_default(),
            unit: p.unit.unwrap_or_default(),
            typical,
            min,
            max,
            positive,
        });
    }
    Ok((parameters, param_order))
}

/// `[inputs]`, each optionally naming another input as its time derivative.
fn load_inputs(
    ld: &Loader,
    kinds: &mut HashMap<String, NameKind>,
    raw: Option<BTreeMap<Spanned<String>, RawInput>>,
) -> Result<Vec<Input>, ModelError> {
    let raw_inputs: Vec<_> = raw.unwrap_or_default().into_iter().collect();
    for (i, (n, _)) in raw_inputs.iter().enumerate() {
        declare(
            ld,
            kinds,
            n,
            NameKind::Input(i),
            &format!("inputs.{}", n.get_ref()),
        )?;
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
    Ok(inputs)
}

/// `[definitions]`: declared and parsed here, lowered by [`lower_definitions`] once the scope
/// exists (a definition may use another).
fn parse_definitions(
    ld: &Loader,
    kinds: &mut HashMap<String, NameKind>,
    raw: Option<BTreeMap<Spanned<String>, SExpr>>,
) -> Result<HashMap<String, (Expr, SExprLoc)>, ModelError> {
    let mut raw_defs = HashMap::new();
    for (n, e) in raw.unwrap_or_default() {
        let key = format!("definitions.{}", n.get_ref());
        declare(ld, kinds, &n, NameKind::Definition, &key)?;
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
    Ok(raw_defs)
}

/// Lower every definition, used or not, so that errors in unused ones are reported too.
fn lower_definitions(ld: &Loader, scope: &mut Scope) -> Result<(), ModelError> {
    let mut def_names: Vec<_> = scope.raw_defs.keys().cloned().collect();
    def_names.sort();
    for n in def_names {
        let (ex, loc) = scope.raw_defs[&n].clone();
        if !scope.defs.contains_key(&n) {
            let a = lower(ld, scope, &ex, &loc, &mut vec![n.clone()])?;
            scope.defs.insert(n, a);
        }
    }
    Ok(())
}

/// Generalized forces `forces = { q = "..." }` of the Lagrangian or the Appellian.
fn load_forces(
    ld: &Loader,
    scope: &mut Scope,
    raw: &BTreeMap<Spanned<String>, SExpr>,
    sect: &str,
) -> Result<Vec<Atom>, ModelError> {
    let coordinates = scope.coordinates;
    let mut f = vec![Atom::num(0); coordinates.len()];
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
}

/// `[lagrangian]`: free of accelerations, at most quadratic in the velocities.
fn load_lagrangian(
    ld: &Loader,
    scope: &mut Scope,
    raw: Option<Spanned<RawEnergy>>,
) -> Result<(Atom, Vec<Atom>), ModelError> {
    let lag = raw.ok_or_else(|| missing(ld, "lagrangian"))?;
    let lag = lag.get_ref();
    let lagrangian = ld.expr_in(scope, &lag.expression, "lagrangian.expression")?;
    let forces = load_forces(ld, scope, &lag.forces, "lagrangian")?;
    for a in scope_accels(scope.coordinates) {
        if !lagrangian.derivative(ld.ns.sym(&a)).is_zero() {
            return Err(ld.err(
                ld.inner(&lag.expression),
                "lagrangian.expression",
                format!("the Lagrangian depends on the acceleration `{a}`"),
            ));
        }
    }
    check_quadratic(
        ld,
        &lagrangian,
        scope.coordinates,
        scope.inputs,
        &lag.expression,
    )?;
    Ok((lagrangian, forces))
}

/// `[appellian]` (optional): the Gibbs-Appell function and its forces.
fn load_appellian(
    ld: &Loader,
    scope: &mut Scope,
    raw: Option<Spanned<RawEnergy>>,
) -> Result<Option<(Atom, Vec<Atom>)>, ModelError> {
    let Some(app) = raw else {
        return Ok(None);
    };
    let app = app.get_ref();
    let s = ld.expr_in(scope, &app.expression, "appellian.expression")?;
    let f = load_forces(ld, scope, &app.forces, "appellian")?;
    Ok(Some((s, f)))
}

/// `[constraints]`: one one-form per constraint, `A(q) qdot = 0`.
fn load_constraints(
    ld: &Loader,
    scope: &mut Scope,
    raw: Option<BTreeMap<Spanned<String>, Spanned<Vec<SExpr>>>>,
) -> Result<Vec<(String, Vec<Atom>)>, ModelError> {
    let cons_raw = raw.ok_or_else(|| missing(ld, "constraints"))?;
    let n = scope.coordinates.len();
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
                    scope.coordinates.join(", ")
                ),
            ));
        }
        let row = load_form(ld, scope, form.get_ref(), &key)?;
        constraints.push((cn.get_ref().clone(), row));
    }
    Ok(constraints)
}

/// Where each chart was declared, for the spanning check after loading.
type ChartSpans = Vec<(usize, String)>;

/// `[charts.NAME]`: m = n - r chart velocities (new names or coordinate velocities), their
/// one-forms and units.
fn load_charts(
    ld: &Loader,
    scope: &mut Scope,
    raw: Option<BTreeMap<Spanned<String>, Spanned<RawChart>>>,
    coordinate_units: &[String],
    n_constraints: usize,
) -> Result<(Vec<Chart>, ChartSpans), ModelError> {
    let charts_raw = raw.ok_or_else(|| missing(ld, "charts"))?;
    let n = scope.coordinates.len();
    let mut charts = Vec::new();
    let mut chart_spans = Vec::new();
    for (cn, ch) in charts_raw {
        let key = format!("charts.{}", cn.get_ref());
        let c = ch.get_ref();
        let m = n - n_constraints;
        if c.velocities.len() != m || c.forms.get_ref().len() != m {
            return Err(ld.err(
                ch.span().start,
                &key,
                format!(
                    "a chart needs {m} velocities and {m} forms ({n} coordinates minus {n_constraints} constraints); it has {} and {}",
                    c.velocities.len(),
                    c.forms.get_ref().len()
                ),
            ));
        }
        let velocities = chart_velocities(ld, scope, &c.velocities, &key)?;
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
            forms.push(load_form(ld, scope, f.get_ref(), &fkey)?);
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
    Ok((charts, chart_spans))
}

/// A chart's velocity names: new names, or velocities of the coordinates.
fn chart_velocities(
    ld: &Loader,
    scope: &Scope,
    raw: &[Spanned<String>],
    key: &str,
) -> Result<Vec<String>, ModelError> {
    let mut velocities = Vec::new();
    for (k, v) in raw.iter().enumerate() {
        let is_coord_vel = matches!(scope.kinds.get(v.get_ref()), Some(NameKind::Velocity(_)));
        if !is_ident(v.get_ref()) {
            return Err(ld.err(
                v.span().start,
                key,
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
    Ok(velocities)
}

/// `[drawing]`: a `draw` kernel of points (appended to `kernels`), and the links and wheels
/// between them.
fn load_drawing(
    ld: &Loader,
    scope: &mut Scope,
    dr: &Spanned<RawDrawing>,
    kernels: &mut Vec<KernelSpec>,
) -> Result<Drawing, ModelError> {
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
        let row = load_form(ld, scope, xy.get_ref(), &key)?;
        names.push(pn.get_ref().clone());
        points.push((pn.get_ref().clone(), row[0].clone(), row[1].clone()));
    }
    if points.is_empty() {
        return Err(ld.err(dr.span().start, "drawing.points", "no points to draw"));
    }
    let links = drawing_segments(ld, &d.links, "links", &names)?;
    let wheels = drawing_segments(ld, &d.wheels, "wheels", &names)?;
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
    Ok((kernels.len() - 1, links, wheels))
}

/// `links` or `wheels` of `[drawing]`: pairs of point names.
fn drawing_segments(
    ld: &Loader,
    list: &[Spanned<Vec<Spanned<String>>>],
    what: &str,
    names: &[String],
) -> Result<Vec<(usize, usize)>, ModelError> {
    let mut out = Vec::new();
    for (j, sg) in list.iter().enumerate() {
        let key = format!("drawing.{what}[{j}]");
        if sg.get_ref().len() != 2 {
            return Err(ld.err(sg.span().start, &key, "a segment is [\"point\", \"point\"]"));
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
}

/// Charts must span the constraint distribution: `[A; C]` must be invertible somewhere.
fn check_charts_span(ld: &Loader, model: &Model, spans: &ChartSpans) -> Result<(), ModelError> {
    for (ci, (off, key)) in spans.iter().enumerate() {
        let matrix: Vec<Vec<Atom>> = model
            .constraints
            .iter()
            .map(|(_, row)| row.clone())
            .chain(model.charts[ci].forms.iter().cloned())
            .collect();
        let mut vars: Vec<Atom> = model.coordinates.iter().map(|q| model.var(q)).collect();
        vars.extend(model.parameters.iter().map(|p| model.var(&p.name)));
        let fixed: Vec<f64> = model.parameters.iter().map(|p| p.typical).collect();
        if !crate::linalg::regular_somewhere(&matrix, &vars, model.coordinates.len(), &fixed) {
            return Err(ld.err(
                *off,
                key,
                "this chart does not span the constraint distribution: the matrix [constraints; chart forms] is singular at every sampled configuration",
            ));
        }
    }
    Ok(())
}
