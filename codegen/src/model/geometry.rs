//! `[geometry]`: the shape coordinates a gait prescribes, the body frame the group velocity is
//! expressed in, and (for a mixed system, whose constraints leave a group direction free) the
//! chart and field of its nonholonomic momentum. Loading appends the geometric kernels
//! (`connection`, `curvature`, `gamma`, `momentum_rate`, `geometry_singular`) to the model's
//! kernels; [`crate::geometry`] derives them.

use super::*;

/// The momentum's name in a mixed system's geometric kernels.
pub const MOMENTUM: &str = "p";

/// `[geometry]` as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawGeometry {
    shape: Spanned<Vec<Spanned<String>>>,
    frame: Spanned<RawFrame>,
    momentum: Option<Spanned<RawMomentum>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFrame {
    position: Spanned<Vec<SExpr>>,
    heading: SExpr,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMomentum {
    chart: Spanned<String>,
    field: Spanned<String>,
}

/// Which geometric object a `Geometry` kernel computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GeometryPart {
    /// The local connection `A(r)`: `xi = -A(r) rdot (+ Gamma(r) p)`, rows by body velocity
    /// `(x, y, theta)`, columns by shape velocity.
    Connection,
    /// The constraint curvature `-(dA_2/dr_1 - dA_1/dr_2) + [A_1, A_2]` (two shape variables).
    Curvature,
    /// `Gamma(r)`: the body velocity per unit nonholonomic momentum (mixed systems).
    Gamma,
    /// The coefficients of `pdot`, quadratic in `(rdot, p)` (mixed systems).
    MomentumRate,
    /// The determinant that the connection divides by, and its Hadamard bound.
    Singular,
    /// The body frame's origin and heading, from the configuration.
    Frame,
    /// The connection's partial derivatives by each shape coordinate (gradients of gait
    /// metrics).
    ConnectionPartials,
}

/// A validated `[geometry]`.
#[derive(Debug, Clone)]
pub struct Geometry {
    /// Shape coordinates (indices into `coordinates`), in the order written.
    pub shape: Vec<usize>,
    /// The other coordinates: the group's (three of them, in coordinate order).
    pub group: Vec<usize>,
    /// The body frame's origin and heading, functions of the configuration and parameters.
    pub position: [Atom; 2],
    pub heading: Atom,
    /// The frame as written: `[x, y, heading]`.
    pub frame_text: [String; 3],
    /// A mixed system's momentum: its chart and the field's index among the chart velocities.
    pub momentum: Option<(usize, usize)>,
    /// Kernel indices.
    pub connection: usize,
    pub curvature: Option<usize>,
    pub gamma: Option<usize>,
    pub momentum_rate: Option<usize>,
    pub singular: usize,
    pub frame: usize,
    pub connection_partials: usize,
}

/// `[geometry]`: validate it and append its kernels.
pub(super) fn load_geometry(
    ld: &Loader,
    scope: &mut Scope,
    raw: &Spanned<RawGeometry>,
    charts: &[Chart],
    n_constraints: usize,
    kernels: &mut Vec<KernelSpec>,
) -> Result<Geometry, ModelError> {
    let g = raw.get_ref();
    let coords = scope.coordinates;
    let shape = load_shape(ld, &g.shape, coords)?;
    let group: Vec<usize> = (0..coords.len()).filter(|i| !shape.contains(i)).collect();
    if group.len() != 3 {
        return Err(ld.err(
            g.shape.span().start,
            "geometry.shape",
            format!(
                "the coordinates that are not shape ({}) must be the three of the plane's group SE(2); there are {}",
                group.iter().map(|&i| coords[i].as_str()).collect::<Vec<_>>().join(", "),
                group.len()
            ),
        ));
    }
    let f = g.frame.get_ref();
    if f.position.get_ref().len() != 2 {
        return Err(ld.err(
            f.position.span().start,
            "geometry.frame.position",
            format!(
                "the frame's position is [x, y]; this has {} entries",
                f.position.get_ref().len()
            ),
        ));
    }
    let pos = load_form(ld, scope, f.position.get_ref(), "geometry.frame.position")?;
    let heading = ld.expr_in(scope, &f.heading, "geometry.frame.heading")?;
    only_configuration(ld, &heading, coords, &f.heading, "geometry.frame.heading")?;
    let momentum = match &g.momentum {
        None => None,
        Some(m) => {
            if scope.kinds.contains_key(MOMENTUM) {
                return Err(ld.err(
                    m.span().start,
                    "geometry.momentum",
                    format!(
                        "the geometric kernels name the momentum `{}`, which this model already uses for something else; rename that",
                        MOMENTUM
                    ),
                ));
            }
            Some(load_momentum(ld, m.get_ref(), charts, coords, &shape)?)
        }
    };
    check_kind(ld, raw, n_constraints, momentum.is_some())?;
    let k = push_kernels(
        kernels,
        ld.loc(raw.span().start).0,
        shape.len(),
        momentum.is_some(),
    );
    let text = |e: &SExpr| e.get_ref().clone();
    Ok(Geometry {
        shape,
        group,
        position: [pos[0].clone(), pos[1].clone()],
        heading,
        frame_text: [
            text(&f.position.get_ref()[0]),
            text(&f.position.get_ref()[1]),
            text(&f.heading),
        ],
        momentum,
        connection: k.connection,
        curvature: k.curvature,
        gamma: k.gamma,
        momentum_rate: k.momentum_rate,
        singular: k.singular,
        frame: k.frame,
        connection_partials: k.connection_partials,
    })
}

/// The indices of the geometric kernels, appended by [`push_kernels`].
struct GeometryKernels {
    connection: usize,
    curvature: Option<usize>,
    gamma: Option<usize>,
    momentum_rate: Option<usize>,
    singular: usize,
    frame: usize,
    connection_partials: usize,
}

/// Append the geometric kernels (from the section at `line`).
fn push_kernels(
    kernels: &mut Vec<KernelSpec>,
    line: usize,
    n_shape: usize,
    mixed: bool,
) -> GeometryKernels {
    let mut push = |name: &str, doc: String, part: GeometryPart| {
        kernels.push(KernelSpec {
            name: name.into(),
            doc,
            kind: KernelKind::Geometry { part },
            set: Vec::new(),
            outputs: Vec::new(),
            keep: Vec::new(),
            line,
        });
        kernels.len() - 1
    };
    let connection = push(
        "connection",
        "The local connection A(r) of the model's [geometry]: the body velocity is xi = -A(r) rdot (+ Gamma(r) p), rows x, y, theta.".into(),
        GeometryPart::Connection,
    );
    let curvature = (n_shape == 2).then(|| {
        push(
            "curvature",
            "The constraint curvature over the shape plane: -(dA_2/dr_1 - dA_1/dr_2) + [A_1, A_2] (SE(2) bracket), rows x, y, theta.".into(),
            GeometryPart::Curvature,
        )
    });
    let (gamma, momentum_rate) = match mixed {
        false => (None, None),
        true => (
            Some(push(
                "gamma",
                "Gamma(r): the body velocity per unit nonholonomic momentum p (xi = -A rdot + Gamma p).".into(),
                GeometryPart::Gamma,
            )),
            Some(push(
                "momentum_rate",
                "The coefficients of pdot, a quadratic form in (rdot, p) with shape-dependent coefficients.".into(),
                GeometryPart::MomentumRate,
            )),
        ),
    };
    let singular = push(
        "geometry_singular",
        "The determinant the connection divides by (zero on the singular set) and its Hadamard bound (the product of its rows' norms, squared).".into(),
        GeometryPart::Singular,
    );
    let frame = push(
        "body_frame",
        "The body frame of the model's [geometry]: its origin (x, y) and heading, from the configuration.".into(),
        GeometryPart::Frame,
    );
    let connection_partials = push(
        "connection_partials",
        "The connection's partial derivatives by each shape coordinate, `dA_<row>_<column>_d_<coordinate>` (for gradients of gait metrics).".into(),
        GeometryPart::ConnectionPartials,
    );
    GeometryKernels {
        connection,
        curvature,
        gamma,
        momentum_rate,
        singular,
        frame,
        connection_partials,
    }
}

/// `shape`: coordinates, each once, at least one.
fn load_shape(
    ld: &Loader,
    raw_shape: &Spanned<Vec<Spanned<String>>>,
    coords: &[String],
) -> Result<Vec<usize>, ModelError> {
    let mut shape = Vec::new();
    for (j, s) in raw_shape.get_ref().iter().enumerate() {
        let key = format!("geometry.shape[{j}]");
        let Some(i) = coords.iter().position(|q| q == s.get_ref()) else {
            return Err(ld.err(
                s.span().start,
                &key,
                format!(
                    "`{}` is not a coordinate (coordinates: {})",
                    s.get_ref(),
                    coords.join(", ")
                ),
            ));
        };
        if shape.contains(&i) {
            return Err(ld.err(
                s.span().start,
                &key,
                format!("`{}` is listed twice", s.get_ref()),
            ));
        }
        shape.push(i);
    }
    if shape.is_empty() {
        return Err(ld.err(
            raw_shape.span().start,
            "geometry.shape",
            "no shape coordinates",
        ));
    }
    Ok(shape)
}

/// Three constraints: kinematic, no momentum; two: mixed, with one.
fn check_kind(
    ld: &Loader,
    raw: &Spanned<RawGeometry>,
    n_constraints: usize,
    momentum: bool,
) -> Result<(), ModelError> {
    match (n_constraints, momentum) {
        (3, false) => {}
        (3, true) => {
            return Err(ld.err(
                raw.span().start,
                "geometry.momentum",
                "three constraints fix the group velocity from the shape velocity (a kinematic system): remove `momentum`",
            ))
        }
        (2, true) => {}
        (k, false) => {
            return Err(ld.err(
                raw.span().start,
                "geometry",
                format!(
                    "{k} constraints leave {} group directions free: a mixed system declares its momentum, `momentum = {{ chart = \"...\", field = \"...\" }}` (a chart whose velocities are the shape velocities and the field's)",
                    3usize.saturating_sub(k)
                ),
            ))
        }
        (k, true) => {
            return Err(ld.err(
                raw.span().start,
                "geometry.momentum",
                format!("shoal's geometry covers three constraints (kinematic) or two (one momentum); this model has {k}"),
            ))
        }
    }
    Ok(())
}

/// `momentum = { chart, field }`: the chart's velocities are the shape velocities (as
/// coordinate forms) and the field's.
fn load_momentum(
    ld: &Loader,
    m: &RawMomentum,
    charts: &[Chart],
    coords: &[String],
    shape: &[usize],
) -> Result<(usize, usize), ModelError> {
    let Some(ci) = charts.iter().position(|c| &c.name == m.chart.get_ref()) else {
        return Err(ld.err(
            m.chart.span().start,
            "geometry.momentum.chart",
            format!(
                "no chart `{}` (charts: {})",
                m.chart.get_ref(),
                charts
                    .iter()
                    .map(|c| c.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    };
    let chart = &charts[ci];
    let Some(fi) = chart.velocities.iter().position(|v| v == m.field.get_ref()) else {
        return Err(ld.err(
            m.field.span().start,
            "geometry.momentum.field",
            format!(
                "`{}` is not a velocity of chart `{}` ({})",
                m.field.get_ref(),
                chart.name,
                chart.velocities.join(", ")
            ),
        ));
    };
    let mut rates: Vec<usize> = Vec::new();
    for (k, v) in chart.velocities.iter().enumerate() {
        if k == fi {
            continue;
        }
        let on_shape = shape
            .iter()
            .find(|&&i| velocity_name(&coords[i]) == *v)
            .filter(|_| is_coordinate_form(&chart.forms[k], v, coords));
        match on_shape {
            Some(&i) => rates.push(i),
            None => {
                return Err(ld.err(
                    m.chart.span().start,
                    "geometry.momentum.chart",
                    format!(
                        "chart `{}`: velocity `{v}` is not a shape velocity given as its coordinate form; the momentum's chart takes the shape velocities and the field",
                        chart.name
                    ),
                ))
            }
        }
    }
    if rates.len() != shape.len() {
        return Err(ld.err(
            m.chart.span().start,
            "geometry.momentum.chart",
            format!(
                "chart `{}` has {} shape velocities; the shape has {}",
                chart.name,
                rates.len(),
                shape.len()
            ),
        ));
    }
    Ok((ci, fi))
}
