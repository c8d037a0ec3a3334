//! A sweep's figures: the heatmap of its metric over two parameters (a curve over one), and the
//! files a finished sweep leaves in its folder. Sweeps sit above the output layer: they draw
//! with its plotting helpers, and nothing below them knows what a sweep is.

use std::path::Path;

use plotters::prelude::*;

use super::SweepError;
use super::{Param, SweepResult};
use crate::output::plot::{svg_to_png, FigureError, COLORS};

type Res = Result<(), String>;

fn e<E: std::fmt::Display>(x: E) -> String {
    x.to_string()
}

/// Viridis, by linear interpolation between 9 of its stops; `t` in [0, 1].
fn viridis(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let lerp = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}

/// A sweep's figure: a heatmap with a colour bar for two parameters, a curve for one.
/// Points without a value are drawn grey. Nothing is drawn for three or more parameters.
pub fn sweep_figure(file: &Path, sw: &SweepResult) -> Result<(), FigureError> {
    sweep_svg(file, sw).map_err(FigureError::at(file))?;
    svg_to_png(file)
}

fn sweep_svg(file: &Path, sw: &SweepResult) -> Res {
    let sc = Scale::of(sw);
    let root = SVGBackend::new(file, (900, 760)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    match sw.params.as_slice() {
        [p] => curve(&root, sw, p, &sc)?,
        [px, py] => heatmap(&root, sw, px, py, &sc)?,
        _ => return Ok(()),
    }
    root.present().map_err(e)?;
    Ok(())
}

/// How a sweep's metric is drawn: as its log10 over three decades or more (a heading error,
/// say), in scientific notation when tiny or huge, over `[lo, hi]`, with its axis name.
struct Scale {
    log: bool,
    sci: bool,
    lo: f64,
    hi: f64,
    mname: String,
}

impl Scale {
    fn of(sw: &SweepResult) -> Scale {
        let raw: Vec<f64> = sw
            .points
            .iter()
            .filter_map(|p| p.metric.as_ref().ok().copied())
            .collect();
        // a metric over three decades or more (a heading error, say) is drawn as its log10
        let (rlo, rhi) = raw
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
        let log = !raw.is_empty() && rlo > 0.0 && rhi / rlo >= 1e3;
        let tr = |v: f64| if log { v.log10() } else { v };
        let vals: Vec<f64> = raw.iter().map(|v| tr(*v)).collect();
        // tiny or huge values (a heading error of 1e-14 rad) in scientific notation
        let sci = !log && !raw.is_empty() && (rhi.abs().max(rlo.abs()) < 1e-2 || rhi.abs() >= 1e5);
        let (lo, hi) = vals
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
        let (lo, hi) = if vals.is_empty() {
            (0.0, 1.0)
        } else if hi > lo {
            (lo, hi)
        } else {
            (lo - 0.5, hi + 0.5)
        };
        let mname = if log {
            format!("log10 {} [{}]", sw.metric.name(), sw.metric.unit())
        } else {
            format!("{} [{}]", sw.metric.name(), sw.metric.unit())
        };
        Scale {
            log,
            sci,
            lo,
            hi,
            mname,
        }
    }

    /// A metric value on the drawn scale.
    fn tr(&self, v: f64) -> f64 {
        if self.log {
            v.log10()
        } else {
            v
        }
    }
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// One parameter: the metric as a curve.
fn curve(root: &Area, sw: &SweepResult, p: &Param, sc: &Scale) -> Res {
    let Scale { lo, hi, .. } = *sc;
    let mname = sc.mname.as_str();
    let tr = |v: f64| sc.tr(v);
    let mut ch = ChartBuilder::on(root)
        .caption(format!("{}: sweep", sw.name), ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(p.lo.min(p.hi)..p.hi.max(p.lo), lo..hi)
        .map_err(e)?;
    ch.configure_mesh()
        .x_desc(p.label())
        .y_desc(mname)
        .draw()
        .map_err(e)?;
    ch.draw_series(LineSeries::new(
        sw.points
            .iter()
            .filter_map(|q| q.metric.as_ref().ok().map(|m| (q.values[0], tr(*m)))),
        COLORS[0].stroke_width(2),
    ))
    .map_err(e)?
    .label(sw.metric.name())
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], COLORS[0].stroke_width(2)));
    ch.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    Ok(())
}

/// Two parameters: the metric as a heatmap over the grid with a colour bar, the best point
/// circled, points without a value grey.
fn heatmap(root: &Area, sw: &SweepResult, px: &Param, py: &Param, sc: &Scale) -> Res {
    let Scale {
        log, sci, lo, hi, ..
    } = *sc;
    let mname = sc.mname.as_str();
    let tr = |v: f64| sc.tr(v);
    let fmt_value = |v: &f64| format!("{v:.2e}");
    let (main, bar) = root.split_horizontally(if sci { 750 } else { 770 });
    let step = |p: &Param| {
        if p.n > 1 {
            (p.hi - p.lo) / (p.n - 1) as f64
        } else {
            1.0
        }
    };
    // Grid point (i, j): i over the first parameter (x axis), j over the second (y).
    let (dx, dy) = (step(px), step(py));
    let xr = (px.lo - dx / 2.0)..(px.hi + dx / 2.0);
    let yr = (py.lo - dy / 2.0)..(py.hi + dy / 2.0);
    let mut ch = ChartBuilder::on(&main)
        .caption(
            format!("{}: {} over the grid", sw.name, sw.metric.name()),
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(xr, yr)
        .map_err(e)?;
    ch.configure_mesh()
        .disable_mesh()
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .x_desc(px.label())
        .y_desc(py.label())
        .draw()
        .map_err(e)?;
    ch.draw_series(sw.points.iter().map(|q| {
        let (x, y) = (q.values[0], q.values[1]);
        let c = match &q.metric {
            Ok(m) => viridis((tr(*m) - lo) / (hi - lo)).filled(),
            Err(_) => RGBColor(160, 160, 160).filled(),
        };
        Rectangle::new(
            [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
            c,
        )
    }))
    .map_err(e)?;
    if let Some(b) = sw.best() {
        let (x, y) = (b.values[0], b.values[1]);
        ch.draw_series(std::iter::once(Circle::new(
            (x, y),
            6,
            WHITE.stroke_width(2),
        )))
        .map_err(e)?
        .label({
            let m = b.metric.as_ref().unwrap_or(&0.0);
            if log || sci {
                format!("largest: {m:.3e} {}", sw.metric.unit())
            } else {
                format!("largest: {m:.3} {}", sw.metric.unit())
            }
        })
        .legend(|(x, y)| Circle::new((x + 10, y), 5, BLACK.stroke_width(2)));
        ch.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
    }
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(50)
        .margin_bottom(55)
        .margin_right(10)
        .y_label_area_size(if sci { 82 } else { 60 })
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(e)?;
    let mut mesh = cb.configure_mesh();
    mesh.disable_mesh()
        .disable_x_axis()
        .y_label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 14))
        .y_desc(mname);
    if sci {
        mesh.y_label_formatter(&fmt_value);
    }
    mesh.draw().map_err(e)?;
    let n = 100;
    cb.draw_series((0..n).map(|k| {
        let a = lo + (hi - lo) * k as f64 / n as f64;
        let b = lo + (hi - lo) * (k + 1) as f64 / n as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            viridis((k as f64 + 0.5) / n as f64).filled(),
        )
    }))
    .map_err(e)?;
    Ok(())
}

/// Write a finished sweep into `dir`: `sweep.csv` (`csv`, from [`SweepResult::csv`](super::SweepResult::csv) or a merge)
/// and, when `figures` and the sweep has one or two parameters, the heatmap (`sweep.svg`,
/// `sweep.png`). Returns notes about what was not drawn. The CLI and the Python bindings both
/// write through this.
pub fn sweep_files(
    res: &SweepResult,
    csv: &str,
    dir: &mut crate::fs::OutDir,
    figures: bool,
) -> Result<Vec<String>, SweepError> {
    let out = dir.path().to_path_buf();
    let io = |e: std::io::Error| SweepError::Write {
        path: out.display().to_string(),
        why: e.to_string(),
    };
    dir.write("sweep.csv", csv.as_bytes()).map_err(io)?;
    let mut notes = Vec::new();
    if !figures {
    } else if res.params.len() <= 2 {
        let tmp = out.join(format!(".figures-tmp-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::create_dir_all(&tmp).map_err(io)?;
        sweep_figure(&tmp.join("sweep.svg"), res)?;
        dir.adopt(&tmp).map_err(io)?;
    } else {
        notes.push(format!(
            "no heatmap: a sweep over {} parameters has no 2-D picture (sweep 1 or 2 parameters for one)",
            res.params.len()
        ));
    }
    Ok(notes)
}
