//! A gait's figures: its shape path drawn over the constraint curvature (two shape variables)
//! or the connection (one), and the robot's motion over the cycle (`paths.svg`, from the run).

use std::path::{Path, PathBuf};

use super::ShapePath;
use crate::dynamics::driver::RunResult;
use crate::dynamics::system::System;
use crate::geometry::{grid_figures, Axis, Geometry, Grid};
use crate::output::plot::{paths, svg_to_png, FigureError};

/// Grid points per axis of the fields drawn under the gait.
pub const GAIT_GRID: usize = 121;

/// Write the gait's figures into `dir`; returns the SVG files written.
pub fn gait_figures(
    dir: &Path,
    g: &Geometry,
    path: &ShapePath,
    run: Option<(&System, &RunResult)>,
) -> Result<Vec<PathBuf>, FigureError> {
    let n = 400;
    let pts: Vec<Vec<f64>> = (0..=n)
        .map(|k| path.at(path.period * k as f64 / n as f64).0)
        .collect();
    // the fields over the path's bounding box, with a margin of half its size
    let axes: Vec<Axis> = (0..path.names.len())
        .map(|d| {
            let lo = pts.iter().map(|p| p[d]).fold(f64::INFINITY, f64::min);
            let hi = pts.iter().map(|p| p[d]).fold(f64::NEG_INFINITY, f64::max);
            let pad = 0.5 * (hi - lo).max(0.2);
            Axis {
                lo: lo - pad,
                hi: hi + pad,
                n: GAIT_GRID,
            }
        })
        .collect();
    let grid = Grid::new(g, &axes).map_err(|e| FigureError {
        file: dir.join("curvature.svg"),
        why: e.to_string(),
    })?;
    let overlay: Vec<(f64, f64)> = pts
        .iter()
        .map(|p| (p[0], p.get(1).copied().unwrap_or(0.0)))
        .collect();
    let mut files = grid_figures(dir, g, &grid, (pts[0].len() == 2).then_some(&overlay[..]))?;
    if let Some((sys, res)) = run {
        paths(dir, "one cycle", sys, res, &[])?;
        let f = dir.join("paths.svg");
        svg_to_png(&f)?;
        files.push(f);
    }
    Ok(files)
}
