//! The convergence figure: the best value found against the evaluations, one curve per start.

use std::path::Path;

use plotters::prelude::*;

use super::Optimum;
use crate::output::plot::{svg_to_png, FigureError, COLORS};

fn e<E: std::fmt::Display>(x: E) -> String {
    x.to_string()
}

/// Write `file` (SVG) and its PNG.
pub fn convergence_figure(file: &Path, opt: &Optimum) -> Result<(), FigureError> {
    svg(file, opt).map_err(FigureError::at(file))?;
    svg_to_png(file)
}

fn svg(file: &Path, opt: &Optimum) -> Result<(), String> {
    let root = SVGBackend::new(file, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let n = opt
        .runs
        .iter()
        .map(|r| r.history.len())
        .max()
        .unwrap_or(1)
        .max(2);
    let vals = opt.runs.iter().flat_map(|r| r.history.iter().copied());
    let (mut lo, mut hi) = vals.fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
    if lo > hi {
        (lo, hi) = (0.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-12);
    let mut ch = ChartBuilder::on(&root)
        .caption(
            format!(
                "{} {} by {}: best value so far",
                if opt.maximize { "maximize" } else { "minimize" },
                opt.metric,
                opt.method.name()
            ),
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(1usize..n, (lo - pad)..(hi + pad))
        .map_err(e)?;
    ch.configure_mesh()
        .x_desc("evaluation")
        .y_desc(opt.metric.as_str())
        .draw()
        .map_err(e)?;
    for (k, r) in opt.runs.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        let pts: Vec<(usize, f64)> = r
            .history
            .iter()
            .enumerate()
            .map(|(i, v)| (i + 1, *v))
            .collect();
        ch.draw_series(LineSeries::new(pts, c.stroke_width(2)))
            .map_err(e)?
            .label(format!(
                "start {k}{}",
                if k == opt.best { " (best)" } else { "" }
            ))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    ch.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}
