//! The fields over a grid of shapes (`shoal geometry --grid`), and their CSV.
//!
//! The grid is one row-major table, a row per shape and a column per field (the CSV's
//! header), filled in parallel without allocating per point: each kernel writes its outputs
//! straight into the row. Fields that are not defined (the singular set) are NaN in the table
//! and empty in the CSV.

use rayon::prelude::*;

use super::{coefficient_names, Fields, Geometry, GeometryError, GROUP, REGULARITY_MIN};
use crate::model::LANES;

/// Most shape coordinates a grid may have.
pub const MAX_GRID_SHAPE: usize = 8;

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

/// Where each group of fields sits in a row.
#[derive(Debug, Clone, Copy)]
struct Layout {
    s: usize,
    connection: usize,
    curvature: Option<usize>,
    gamma: Option<usize>,
    momentum: Option<(usize, usize)>,
    width: usize,
}

impl Layout {
    fn of(g: &Geometry) -> Layout {
        let s = g.info().shape.len();
        let connection = s + 2;
        let mut at = connection + 3 * s;
        let mut next = |n: usize| {
            let here = at;
            at += n;
            here
        };
        let curvature = g.info().curvature.map(|_| next(3));
        let gamma = g.info().gamma.map(|_| next(3));
        let momentum = g.info().momentum_rate.map(|k| {
            let n = g.model().descriptor().kernels[k].outputs.len();
            (next(n), n)
        });
        Layout {
            s,
            connection,
            curvature,
            gamma,
            momentum,
            width: at,
        }
    }
}

/// The fields at every grid point; the first axis varies slowest.
#[derive(Debug, Clone)]
pub struct Grid {
    pub names: Vec<&'static str>,
    pub axes: Vec<Axis>,
    /// The column names (the CSV's header).
    pub header: Vec<String>,
    /// Row-major, `len() x header.len()`; NaN where a field is not defined.
    pub values: Vec<f64>,
    layout: Layout,
}

impl Geometry {
    /// One grid row at `shape` into `row` (see [`Grid`]'s layout).
    fn row_into(&self, shape: &[f64], row: &mut [f64], l: &Layout) {
        row[..l.s].copy_from_slice(shape);
        let reg = self.regularity(shape);
        row[l.s] = reg;
        let singular = reg < REGULARITY_MIN;
        row[l.s + 1] = if singular { 1.0 } else { 0.0 };
        if singular {
            row[l.connection..].fill(f64::NAN);
            return;
        }
        let (m, p, info) = (self.model(), self.params(), self.info());
        m.call_kernel(
            info.connection,
            p,
            shape,
            &mut row[l.connection..l.connection + 3 * l.s],
        );
        if let (Some(k), Some(c)) = (info.curvature, l.curvature) {
            m.call_kernel(k, p, shape, &mut row[c..c + 3]);
        }
        if let (Some(k), Some(c)) = (info.gamma, l.gamma) {
            m.call_kernel(k, p, shape, &mut row[c..c + 3]);
        }
        if let (Some(k), Some((c, n))) = (info.momentum_rate, l.momentum) {
            m.call_kernel(k, p, shape, &mut row[c..c + n]);
        }
    }
}

impl Geometry {
    /// [`LANES`] grid rows at once (`shapes[l]` into `rows[l]`), through the kernels' batched
    /// forms; false (nothing written) if the model has none.
    fn rows_into_lanes(
        &self,
        shapes: &[[f64; MAX_GRID_SHAPE]; LANES],
        rows: &mut [&mut [f64]],
        l: &Layout,
    ) -> bool {
        let (m, p, info) = (self.model(), self.params(), self.info());
        let x: Vec<[f64; LANES]> = (0..l.s)
            .map(|d| std::array::from_fn(|k| shapes[k][d]))
            .collect();
        let mut sing = [[0.0; LANES]; 2];
        if !m.call_kernel_lanes(info.singular, p, &x, &mut sing) {
            return false;
        }
        let mut buf = vec![[0.0; LANES]; l.width];
        let fill = |kernel: Option<usize>,
                    at: Option<usize>,
                    n: usize,
                    buf: &mut Vec<[f64; LANES]>|
         -> bool {
            match (kernel, at) {
                (Some(k), Some(c)) => m.call_kernel_lanes(k, p, &x, &mut buf[c..c + n]),
                _ => true,
            }
        };
        let ok = fill(Some(info.connection), Some(l.connection), 3 * l.s, &mut buf)
            && fill(info.curvature, l.curvature, 3, &mut buf)
            && fill(info.gamma, l.gamma, 3, &mut buf)
            && fill(
                info.momentum_rate,
                l.momentum.map(|m| m.0),
                l.momentum.map_or(0, |m| m.1),
                &mut buf,
            );
        if !ok {
            return false;
        }
        for (k, row) in rows.iter_mut().enumerate() {
            row[..l.s].copy_from_slice(&shapes[k][..l.s]);
            let (det, h) = (sing[0][k], sing[1][k]);
            // as `Geometry::regularity`
            let reg = if h > 0.0 && det.is_finite() && h.is_finite() {
                det.abs() / h.sqrt()
            } else {
                0.0
            };
            row[l.s] = reg;
            let singular = reg < REGULARITY_MIN;
            row[l.s + 1] = if singular { 1.0 } else { 0.0 };
            for c in l.connection..l.width {
                row[c] = if singular { f64::NAN } else { buf[c][k] };
            }
        }
        true
    }
}

impl Grid {
    /// Evaluate over `axes` (one per shape coordinate), in parallel, [`LANES`] points at a
    /// time where the model's kernels have batched forms.
    pub fn new(g: &Geometry, axes: &[Axis]) -> Result<Self, GeometryError> {
        let names = g.shape_names();
        let input = |what: String| GeometryError::Input {
            model: g.model().descriptor().name.to_string(),
            what,
        };
        if axes.len() != names.len() {
            return Err(input(format!(
                "{} grid axes given; the shape is ({})",
                axes.len(),
                names.join(", ")
            )));
        }
        if names.len() > MAX_GRID_SHAPE {
            return Err(input(format!(
                "grids take at most {MAX_GRID_SHAPE} shape coordinates"
            )));
        }
        let layout = Layout::of(g);
        let total: usize = axes.iter().map(|a| a.n).product();
        let mut values = vec![0.0; total * layout.width];
        let shape_of = |k: usize| {
            let mut rest = k;
            let mut shape = [0.0; MAX_GRID_SHAPE];
            for (d, a) in axes.iter().enumerate().rev() {
                shape[d] = a.value(rest % a.n);
                rest /= a.n;
            }
            shape
        };
        let width = layout.width;
        values
            .par_chunks_mut(width * LANES)
            .enumerate()
            .for_each(|(b, block)| {
                let first = b * LANES;
                let n = block.len() / width;
                // a short last block repeats its last point in the spare lanes
                let shapes: [[f64; MAX_GRID_SHAPE]; LANES] =
                    std::array::from_fn(|k| shape_of(first + k.min(n - 1)));
                let mut rows: Vec<&mut [f64]> = block.chunks_mut(width).collect();
                if !g.rows_into_lanes(&shapes, &mut rows, &layout) {
                    for (k, row) in rows.into_iter().enumerate() {
                        g.row_into(&shapes[k][..axes.len()], row, &layout);
                    }
                }
            });
        let mut grid = Grid {
            names,
            axes: axes.to_vec(),
            header: Vec::new(),
            values,
            layout,
        };
        grid.header = grid.make_header(g);
        Ok(grid)
    }

    /// Points on the grid.
    pub fn len(&self) -> usize {
        self.values.len() / self.layout.width
    }
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
    /// Point `k`'s row.
    pub fn row(&self, k: usize) -> &[f64] {
        &self.values[k * self.layout.width..(k + 1) * self.layout.width]
    }
    /// Points on the singular set.
    pub fn singular_points(&self) -> usize {
        (0..self.len())
            .filter(|&k| self.row(k)[self.layout.s + 1] != 0.0)
            .count()
    }

    /// Point `k` as [`Fields`].
    pub fn point(&self, k: usize) -> Fields {
        let (l, r) = (&self.layout, self.row(k));
        let singular = r[l.s + 1] != 0.0;
        let three = |c: usize| [r[c], r[c + 1], r[c + 2]];
        let names = coefficient_names(&self.names);
        Fields {
            shape: r[..l.s].to_vec(),
            regularity: r[l.s],
            connection: (!singular).then(|| {
                (0..3)
                    .map(|i| r[l.connection + i * l.s..l.connection + (i + 1) * l.s].to_vec())
                    .collect()
            }),
            curvature: l.curvature.filter(|_| !singular).map(three),
            gamma: l.gamma.filter(|_| !singular).map(three),
            momentum: l.momentum.filter(|_| !singular).map(|(c, n)| {
                names
                    .iter()
                    .cloned()
                    .zip(r[c..c + n].iter().copied())
                    .collect()
            }),
        }
    }

    fn make_header(&self, g: &Geometry) -> Vec<String> {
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

    /// The grid as CSV text (empty cells where a field is not defined).
    pub fn csv(&self) -> String {
        use std::fmt::Write;
        let mut out = self.header.join(",");
        out.push('\n');
        let flag = self.layout.s + 1;
        for k in 0..self.len() {
            for (j, v) in self.row(k).iter().enumerate() {
                if j > 0 {
                    out.push(',');
                }
                if j == flag {
                    out.push(if *v != 0.0 { '1' } else { '0' });
                } else if v.is_finite() {
                    let _ = write!(out, "{v:e}");
                }
            }
            out.push('\n');
        }
        out
    }
}
