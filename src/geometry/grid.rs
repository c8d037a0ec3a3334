//! The fields over a grid of shapes (`shoal geometry --grid`), and their CSV.

use rayon::prelude::*;

use super::{coefficient_names, Fields, Geometry, GeometryError, GROUP};

/// One grid axis: `n` points from `lo` to `hi`, ends included.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    pub lo: f64,
    pub hi: f64,
    pub n: usize,
}

impl Axis {
    pub fn value(&self, i: usize) -> f64 {
        if self.n <= 1 {
            self.lo
        } else {
            self.lo + (self.hi - self.lo) * i as f64 / (self.n - 1) as f64
        }
    }
    pub fn step(&self) -> f64 {
        if self.n <= 1 {
            1.0
        } else {
            (self.hi - self.lo) / (self.n - 1) as f64
        }
    }
}

/// The fields at every grid point; the first axis varies slowest.
#[derive(Debug, Clone)]
pub struct Grid {
    pub names: Vec<&'static str>,
    pub axes: Vec<Axis>,
    pub points: Vec<Fields>,
}

impl Grid {
    /// Evaluate over `axes` (one per shape coordinate), in parallel.
    pub fn new(g: &Geometry, axes: &[Axis]) -> Result<Self, GeometryError> {
        let names = g.shape_names();
        if axes.len() != names.len() {
            return Err(GeometryError::Input {
                model: g.model().descriptor().name.to_string(),
                what: format!(
                    "{} grid axes given; the shape is ({})",
                    axes.len(),
                    names.join(", ")
                ),
            });
        }
        let total: usize = axes.iter().map(|a| a.n).product();
        let points = (0..total)
            .into_par_iter()
            .map(|k| {
                let mut rest = k;
                let mut shape = vec![0.0; axes.len()];
                for (d, a) in axes.iter().enumerate().rev() {
                    shape[d] = a.value(rest % a.n);
                    rest /= a.n;
                }
                g.at(&shape)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Grid {
            names,
            axes: axes.to_vec(),
            points,
        })
    }

    /// The CSV header: shape, regularity, singular, then the fields (empty cells on the
    /// singular set).
    pub fn header(&self, g: &Geometry) -> Vec<String> {
        let mut h: Vec<String> = self.names.iter().map(|s| s.to_string()).collect();
        h.push("regularity".into());
        h.push("singular".into());
        for r in GROUP {
            for c in &self.names {
                h.push(format!("A_{r}_{c}"));
            }
        }
        if g.info().curvature.is_some() {
            h.extend(GROUP.iter().map(|r| format!("F_{r}")));
        }
        if g.mixed() {
            h.extend(GROUP.iter().map(|r| format!("Gamma_{r}")));
            h.extend(
                coefficient_names(&self.names)
                    .iter()
                    .map(|c| format!("pdot_{}", c.replace('*', "_"))),
            );
        }
        h
    }

    /// The grid as CSV text.
    pub fn csv(&self, g: &Geometry) -> String {
        let header = self.header(g);
        let mut out = header.join(",");
        out.push('\n');
        let width = header.len();
        for p in &self.points {
            let mut row: Vec<String> = p.shape.iter().map(|v| format!("{v:e}")).collect();
            row.push(format!("{:e}", p.regularity));
            row.push(if p.singular() { "1" } else { "0" }.into());
            if let Some(a) = &p.connection {
                row.extend(a.iter().flatten().map(|v| format!("{v:e}")));
                row.extend(p.curvature.iter().flatten().map(|v| format!("{v:e}")));
                row.extend(p.gamma.iter().flatten().map(|v| format!("{v:e}")));
                row.extend(p.momentum.iter().flatten().map(|(_, v)| format!("{v:e}")));
            }
            row.resize(width, String::new());
            out.push_str(&row.join(","));
            out.push('\n');
        }
        out
    }
}
