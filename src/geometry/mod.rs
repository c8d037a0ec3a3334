//! Gait design's geometry: the local connection `A(r)`, the constraint curvature, and for a
//! mixed system `Gamma(r)` and the coefficients of `pdot`, evaluated from the kernels that
//! codegen derives from a model's `[geometry]`.
//!
//! Conventions (the book's `docs/geometry.md`): the body velocity `xi = (x, y, theta)` is the
//! body frame's velocity in its own axes and its turning rate; `xi = -A(r) rdot`
//! (+ `Gamma(r) p` for a mixed system). The connection has one row per body velocity and one
//! column per shape velocity. A shape where the constraints lose rank is *singular*: the
//! fields are not evaluated there (they would divide by zero), and it is reported as such.
//!
//! This layer sits on [`crate::model`] only; gaits ([`crate::gait`]) build on it.

mod figure;
mod grid;

pub use figure::{grid_figures, GEOMETRY_FIGURES};
pub use grid::{Axis, Grid};

use crate::model::{self, GeometryInfo, Model};

/// Below this, `|det| / sqrt(hadamard)` (the determinant the connection divides by, over the
/// product of its rows' norms: in [0, 1]) marks a singular shape. The fields there carry the
/// kernels' rounding error amplified by at least `1 / 1e-9`, so they are not reported.
pub const REGULARITY_MIN: f64 = 1e-9;

/// The body velocity's directions, the rows of the connection.
pub const GROUP: [&str; 3] = ["x", "y", "theta"];

/// Why a geometric field could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GeometryError {
    #[error("model `{model}` declares no [geometry] (models with one: {with})")]
    NoGeometry { model: String, with: String },
    #[error("model `{model}`: {what}")]
    Input { model: String, what: String },
    #[error(transparent)]
    Kernel(#[from] model::KernelCallError),
}

/// A model's geometry at one parameter set.
#[derive(Clone)]
pub struct Geometry {
    model: &'static dyn Model,
    info: GeometryInfo,
    params: Vec<f64>,
}

/// The fields at one shape.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Fields {
    /// The shape, in the order of [`Geometry::shape_names`].
    pub shape: Vec<f64>,
    /// `|det| / sqrt(hadamard)` in [0, 1]: how far the shape is from the singular set.
    pub regularity: f64,
    /// The connection, `[row][column]` = (body velocity, shape velocity); `None` on the
    /// singular set.
    pub connection: Option<Vec<Vec<f64>>>,
    /// The constraint curvature `(x, y, theta)`, for two shape variables.
    pub curvature: Option<[f64; 3]>,
    /// `Gamma(r)`, for a mixed system.
    pub gamma: Option<[f64; 3]>,
    /// The coefficients of `pdot`, by name (`"<rate>*p"`), for a mixed system.
    pub momentum: Option<Vec<(String, f64)>>,
}

impl Fields {
    pub fn singular(&self) -> bool {
        self.connection.is_none()
    }
    /// `xi = -A rdot + Gamma p` at this shape (`p` ignored for a kinematic system).
    pub fn body_velocity(&self, rdot: &[f64], p: f64) -> Option<[f64; 3]> {
        let a = self.connection.as_ref()?;
        let mut xi = [0.0; 3];
        for (i, row) in a.iter().enumerate() {
            xi[i] = -row.iter().zip(rdot).map(|(a, r)| a * r).sum::<f64>();
            if let Some(g) = self.gamma {
                xi[i] += g[i] * p;
            }
        }
        Some(xi)
    }
}

/// The models that declare a `[geometry]`.
pub fn models_with_geometry() -> Vec<&'static str> {
    model::all()
        .iter()
        .filter(|m| m.descriptor().geometry.is_some())
        .map(|m| m.descriptor().name)
        .collect()
}

impl Geometry {
    /// The geometry of `model` at `params` (declaration order, one per parameter).
    pub fn new(model: &'static dyn Model, params: &[f64]) -> Result<Self, GeometryError> {
        let d = model.descriptor();
        let info = d.geometry.ok_or_else(|| GeometryError::NoGeometry {
            model: d.name.to_string(),
            with: models_with_geometry().join(", "),
        })?;
        if params.len() != d.params.len() {
            return Err(GeometryError::Input {
                model: d.name.to_string(),
                what: format!(
                    "{} parameters given, the model has {}",
                    params.len(),
                    d.params.len()
                ),
            });
        }
        for (p, v) in d.params.iter().zip(params) {
            p.check(*v).map_err(|e| GeometryError::Input {
                model: d.name.to_string(),
                what: format!("parameter {}: {e}", p.name),
            })?;
        }
        Ok(Geometry {
            model,
            info,
            params: params.to_vec(),
        })
    }

    /// The geometry of the model named `name` at its typical parameters.
    pub fn typical(name: &str) -> Result<Self, GeometryError> {
        let m = model::model_named(name)?;
        Self::new(m, &m.descriptor().typical())
    }

    pub fn model(&self) -> &'static dyn Model {
        self.model
    }
    pub fn info(&self) -> &GeometryInfo {
        &self.info
    }
    pub fn params(&self) -> &[f64] {
        &self.params
    }
    /// The shape coordinates' names.
    pub fn shape_names(&self) -> Vec<&'static str> {
        let d = self.model.descriptor();
        self.info
            .shape
            .iter()
            .map(|&i| d.coordinates[i].name)
            .collect()
    }
    /// A mixed system (its constraints leave a group direction free).
    pub fn mixed(&self) -> bool {
        self.info.gamma.is_some()
    }

    fn call(&self, kernel: usize, shape: &[f64], out: &mut Vec<f64>) {
        let k = &self.model.descriptor().kernels[kernel];
        out.clear();
        out.resize(k.outputs.len(), 0.0);
        self.model.call_kernel(kernel, &self.params, shape, out);
    }

    /// `|det| / sqrt(hadamard)` at `shape`.
    pub fn regularity(&self, shape: &[f64]) -> f64 {
        let mut o = [0.0; 2];
        self.model
            .call_kernel(self.info.singular, &self.params, shape, &mut o);
        let (det, h) = (o[0], o[1]);
        if h > 0.0 && det.is_finite() && h.is_finite() {
            det.abs() / h.sqrt()
        } else {
            0.0
        }
    }

    /// Every field at `shape` (one value per shape coordinate).
    pub fn at(&self, shape: &[f64]) -> Result<Fields, GeometryError> {
        let names = self.shape_names();
        if shape.len() != names.len() {
            return Err(GeometryError::Input {
                model: self.model.descriptor().name.to_string(),
                what: format!(
                    "{} shape values given; the shape is ({})",
                    shape.len(),
                    names.join(", ")
                ),
            });
        }
        let regularity = self.regularity(shape);
        let mut f = Fields {
            shape: shape.to_vec(),
            regularity,
            connection: None,
            curvature: None,
            gamma: None,
            momentum: None,
        };
        if regularity < REGULARITY_MIN {
            return Ok(f);
        }
        let mut o = Vec::new();
        let s = names.len();
        self.call(self.info.connection, shape, &mut o);
        f.connection = Some((0..3).map(|i| o[i * s..(i + 1) * s].to_vec()).collect());
        let three = |o: &[f64]| [o[0], o[1], o[2]];
        if let Some(k) = self.info.curvature {
            self.call(k, shape, &mut o);
            f.curvature = Some(three(&o));
        }
        if let Some(k) = self.info.gamma {
            self.call(k, shape, &mut o);
            f.gamma = Some(three(&o));
        }
        if let Some(k) = self.info.momentum_rate {
            self.call(k, shape, &mut o);
            f.momentum = Some(
                coefficient_names(&names)
                    .into_iter()
                    .zip(o.iter().copied())
                    .collect(),
            );
        }
        Ok(f)
    }

    /// The connection at `shape` flattened row by row (the singular set: `None`).
    pub fn connection(&self, shape: &[f64]) -> Option<Vec<f64>> {
        let mut o = vec![0.0; 3 * shape.len()];
        self.connection_into(shape, &mut o).then_some(o)
    }

    /// [`Geometry::connection`] into `out` (`3 x shape.len()`, row by row), without allocating;
    /// false (and `out` untouched) on the singular set.
    pub fn connection_into(&self, shape: &[f64], out: &mut [f64]) -> bool {
        if self.regularity(shape) < REGULARITY_MIN {
            return false;
        }
        self.model
            .call_kernel(self.info.connection, &self.params, shape, out);
        true
    }

    /// The connection and its partial derivatives by the shape at `shape`, into `a`
    /// (`3 x s`, row by row) and `da` (`3 x s x s`: entry `(i * s + j) * s + k` is
    /// `d A_ij / d r_k`), without allocating; false on the singular set.
    pub fn connection_partials_into(&self, shape: &[f64], a: &mut [f64], da: &mut [f64]) -> bool {
        if !self.connection_into(shape, a) {
            return false;
        }
        self.model
            .call_kernel(self.info.connection_partials, &self.params, shape, da);
        true
    }

    /// The curvature at `shape` (two shape variables; the singular set: `None`).
    pub fn curvature(&self, shape: &[f64]) -> Option<[f64; 3]> {
        let k = self.info.curvature?;
        if self.regularity(shape) < REGULARITY_MIN {
            return None;
        }
        let mut o = [0.0; 3];
        self.model.call_kernel(k, &self.params, shape, &mut o);
        Some(o)
    }

    /// The JSON of `shoal geometry MODEL --at ...`.
    pub fn json(&self, f: &Fields) -> serde_json::Value {
        use serde_json::{json, Map, Value};
        let d = self.model.descriptor();
        let names = self.shape_names();
        let mut at = Map::new();
        for (n, v) in names.iter().zip(&f.shape) {
            at.insert(n.to_string(), json!(v));
        }
        let mut params = Map::new();
        for (p, v) in d.params.iter().zip(&self.params) {
            params.insert(p.name.to_string(), json!(v));
        }
        let mut o = Map::new();
        o.insert("model".into(), json!(d.name));
        o.insert(
            "frame".into(),
            json!({
                "position": [self.info.frame[0], self.info.frame[1]],
                "heading": self.info.frame[2],
            }),
        );
        o.insert("group".into(), json!(GROUP));
        o.insert("shape".into(), json!(names));
        o.insert("at".into(), Value::Object(at));
        o.insert("params".into(), Value::Object(params));
        o.insert("regularity".into(), json!(f.regularity));
        o.insert("singular".into(), json!(f.singular()));
        o.insert("connection".into(), json!(f.connection));
        if self.info.curvature.is_some() {
            o.insert("curvature".into(), json!(f.curvature));
        }
        if self.mixed() {
            if let Some((chart, field)) = self.info.momentum {
                o.insert(
                    "momentum".into(),
                    json!({ "chart": chart, "field": field, "name": "p" }),
                );
            }
            o.insert("gamma".into(), json!(f.gamma));
            let coeff = f.momentum.as_ref().map(|c| {
                let mut m = Map::new();
                for (n, v) in c {
                    m.insert(n.clone(), json!(v));
                }
                Value::Object(m)
            });
            o.insert("momentum_coefficients".into(), json!(coeff));
        }
        Value::Object(o)
    }
}

/// The names of `pdot`'s coefficients, in the kernel's output order: `z_a*z_b` for `a <= b`
/// over `z = (shape velocities, p)` (`<rate>*<rate>`, `<rate>*p`, `p*p`).
pub fn coefficient_names(shape: &[&str]) -> Vec<String> {
    let mut z: Vec<String> = shape.iter().map(|n| format!("{n}dot")).collect();
    z.push("p".into());
    let mut out = Vec::new();
    for a in 0..z.len() {
        for b in a..z.len() {
            out.push(format!("{}*{}", z[a], z[b]));
        }
    }
    out
}
