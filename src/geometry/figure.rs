//! The geometry's figures: the connection's vector fields (one panel per body direction) and
//! the constraint curvature's heat maps over the shape plane, with the singular set marked;
//! over one shape variable, the fields as curves. A gait's path can be drawn over the heat maps.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::{Geometry, Grid, GROUP};
use crate::output::plot::{svg_to_png, FigureError, COLORS};

type Res = Result<(), String>;

fn e<E: std::fmt::Display>(x: E) -> String {
    x.to_string()
}

/// The files [`grid_figures`] writes for two shape variables (one variable: the first only).
pub const GEOMETRY_FIGURES: [&str; 2] = ["connection.svg", "curvature.svg"];

/// Blue (negative) - white (zero) - red (positive); `t` in [-1, 1].
fn diverging(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let (lo, mid, hi) = (
        (33.0, 102.0, 172.0),
        (247.0, 247.0, 247.0),
        (178.0, 24.0, 43.0),
    );
    let (a, b, f) = if t < 0.0 { (mid, lo, -t) } else { (mid, hi, t) };
    let l = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(l(a.0, b.0), l(a.1, b.1), l(a.2, b.2))
}

/// Write the figures of `grid` into `dir` (SVG and PNG); returns the SVG files written.
/// `path`: a gait's shape path, drawn over the curvature maps.
pub fn grid_figures(
    dir: &Path,
    g: &Geometry,
    grid: &Grid,
    path: Option<&[(f64, f64)]>,
) -> Result<Vec<PathBuf>, FigureError> {
    let mut files = Vec::new();
    if grid.axes.len() == 1 {
        let f = dir.join(GEOMETRY_FIGURES[0]);
        curves_svg(&f, g, grid).map_err(FigureError::at(&f))?;
        svg_to_png(&f)?;
        files.push(f);
        return Ok(files);
    }
    let f = dir.join(GEOMETRY_FIGURES[0]);
    quiver_svg(&f, g, grid).map_err(FigureError::at(&f))?;
    svg_to_png(&f)?;
    files.push(f);
    if g.info().curvature.is_some() {
        let f = dir.join(GEOMETRY_FIGURES[1]);
        curvature_svg(&f, g, grid, path).map_err(FigureError::at(&f))?;
        svg_to_png(&f)?;
        files.push(f);
    }
    Ok(files)
}

fn model_name(g: &Geometry) -> &'static str {
    g.model().descriptor().name
}

/// One shape variable: the connection's rows, and `Gamma` for a mixed system, over it.
fn curves_svg(file: &Path, g: &Geometry, grid: &Grid) -> Res {
    let root = SVGBackend::new(file, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let points: Vec<super::Fields> = (0..grid.len()).map(|k| grid.point(k)).collect();
    let mut curves: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for (i, r) in GROUP.iter().enumerate() {
        let pts = points
            .iter()
            .filter_map(|p| Some((p.shape[0], p.connection.as_ref()?[i][0])))
            .collect();
        curves.push((format!("A_{r}"), pts));
    }
    if g.mixed() {
        for (i, r) in GROUP.iter().enumerate() {
            let pts = points
                .iter()
                .filter_map(|p| Some((p.shape[0], p.gamma?[i])))
                .collect();
            curves.push((format!("Gamma_{r}"), pts));
        }
    }
    let ys = curves.iter().flat_map(|c| c.1.iter().map(|p| p.1));
    let (mut lo, mut hi) = ys.fold((f64::MAX, f64::MIN), |(a, b), y| (a.min(y), b.max(y)));
    if lo > hi {
        (lo, hi) = (-1.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-12);
    let ax = grid.axes[0];
    let mut ch = ChartBuilder::on(&root)
        .caption(
            format!("{}: the connection over {}", model_name(g), grid.names[0]),
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(ax.lo..ax.hi, (lo - pad)..(hi + pad))
        .map_err(e)?;
    ch.configure_mesh()
        .x_desc(grid.names[0])
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    for (k, (name, pts)) in curves.into_iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        ch.draw_series(LineSeries::new(pts, c.stroke_width(2)))
            .map_err(e)?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    ch.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}

/// Two shape variables: `-A_i` (the shape direction that moves the body along `i`) as arrows,
/// one panel per body direction, on a grid of at most 21 x 21 arrows (lengths relative to the
/// 90th percentile, clipped at one cell); singular points as crosses.
fn quiver_svg(file: &Path, g: &Geometry, grid: &Grid) -> Res {
    let root = SVGBackend::new(file, (1500, 540)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let (title, body) = root.split_vertically(40);
    title
        .titled(
            &format!(
                "{}: connection vector fields -A_i (xi_i = -A_i . rdot)",
                model_name(g)
            ),
            ("sans-serif", 20),
        )
        .map_err(e)?;
    let panels = body.split_evenly((1, 3));
    let (ax, ay) = (grid.axes[0], grid.axes[1]);
    let stride = |n: usize| n.div_ceil(21).max(1);
    let (sx, sy) = (stride(ax.n), stride(ay.n));
    let idx = |i: usize, j: usize| i * ay.n + j;
    for (r, panel) in panels.iter().enumerate() {
        let mut ch = ChartBuilder::on(panel)
            .caption(format!("body {}", GROUP[r]), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(ax.lo..ax.hi, ay.lo..ay.hi)
            .map_err(e)?;
        ch.configure_mesh()
            .disable_mesh()
            .x_desc(grid.names[0])
            .y_desc(grid.names[1])
            .draw()
            .map_err(e)?;
        let mut arrows = Vec::new();
        let mut singular = Vec::new();
        for i in (0..ax.n).step_by(sx) {
            for j in (0..ay.n).step_by(sy) {
                let p = grid.point(idx(i, j));
                match &p.connection {
                    Some(a) => arrows.push((p.shape[0], p.shape[1], -a[r][0], -a[r][1])),
                    None => singular.push((p.shape[0], p.shape[1])),
                }
            }
        }
        // lengths scaled by their 90th percentile, longer arrows clipped to the cell: the
        // growth near the singular set does not shrink the rest to dots
        let mut lens: Vec<f64> = arrows.iter().map(|a| a.2.hypot(a.3)).collect();
        lens.sort_by(f64::total_cmp);
        let big = lens
            .get((lens.len() as f64 * 0.9) as usize)
            .or(lens.last())
            .copied()
            .unwrap_or(1.0)
            .max(1e-300);
        let len = 0.9 * (ax.step() * sx as f64).min(ay.step() * sy as f64);
        for (x, y, u, v) in arrows {
            let m = u.hypot(v).max(1e-300);
            let scale = (m / big).min(1.0) * len / m;
            let (u, v) = (u * scale, v * scale);
            let (hx, hy) = (x + u, y + v);
            let (bx, by) = (-0.3 * u, -0.3 * v);
            let (c, s) = (0.5f64.cos(), 0.5f64.sin());
            let head = |sg: f64| (hx + c * bx - sg * s * by, hy + sg * s * bx + c * by);
            ch.draw_series(std::iter::once(PathElement::new(
                vec![(x, y), (hx, hy)],
                COLORS[0].stroke_width(1),
            )))
            .map_err(e)?;
            ch.draw_series(std::iter::once(PathElement::new(
                vec![head(1.0), (hx, hy), head(-1.0)],
                COLORS[0].stroke_width(1),
            )))
            .map_err(e)?;
        }
        ch.draw_series(
            singular
                .into_iter()
                .map(|p| Cross::new(p, 3, BLACK.stroke_width(1))),
        )
        .map_err(e)?;
    }
    root.present().map_err(e)
}

/// Two shape variables: the curvature's three components as heat maps (blue negative, red
/// positive, the colour scale clipped at the 95th percentile of |F| so that the growth near the
/// singular set does not wash out the rest), singular cells black, and a gait's path.
fn curvature_svg(file: &Path, g: &Geometry, grid: &Grid, path: Option<&[(f64, f64)]>) -> Res {
    let root = SVGBackend::new(file, (1500, 540)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let (title, body) = root.split_vertically(40);
    title
        .titled(
            &format!(
                "{}: constraint curvature (black: singular set){}",
                model_name(g),
                if path.is_some() {
                    ", with the gait"
                } else {
                    ""
                }
            ),
            ("sans-serif", 20),
        )
        .map_err(e)?;
    let panels = body.split_evenly((1, 3));
    let (ax, ay) = (grid.axes[0], grid.axes[1]);
    let (dx, dy) = (ax.step(), ay.step());
    let points: Vec<super::Fields> = (0..grid.len()).map(|k| grid.point(k)).collect();
    for (r, panel) in panels.iter().enumerate() {
        let mut mags: Vec<f64> = points
            .iter()
            .filter_map(|p| p.curvature.map(|c| c[r].abs()))
            .filter(|v| v.is_finite())
            .collect();
        mags.sort_by(f64::total_cmp);
        let scale = mags
            .get((mags.len() as f64 * 0.95) as usize)
            .or(mags.last())
            .copied()
            .unwrap_or(1.0)
            .max(1e-300);
        let mut ch = ChartBuilder::on(panel)
            .caption(
                format!("F_{} (colour scale +-{scale:.3})", GROUP[r]),
                ("sans-serif", 16),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(
                (ax.lo - dx / 2.0)..(ax.hi + dx / 2.0),
                (ay.lo - dy / 2.0)..(ay.hi + dy / 2.0),
            )
            .map_err(e)?;
        ch.configure_mesh()
            .disable_mesh()
            .x_desc(grid.names[0])
            .y_desc(grid.names[1])
            .draw()
            .map_err(e)?;
        ch.draw_series(points.iter().map(|p| {
            let (x, y) = (p.shape[0], p.shape[1]);
            let c = match p.curvature {
                Some(c) => diverging(c[r] / scale).filled(),
                None => BLACK.filled(),
            };
            Rectangle::new(
                [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
                c,
            )
        }))
        .map_err(e)?;
        if let Some(path) = path {
            ch.draw_series(std::iter::once(PathElement::new(
                path.to_vec(),
                BLACK.stroke_width(2),
            )))
            .map_err(e)?;
        }
    }
    root.present().map_err(e)
}
