//! Figures (SVG, with `plotters`): paths with robot snapshots, heading tracking, joint angle,
//! platform motion, spring release and energy split.

use std::path::Path;

use plotters::prelude::*;

use crate::dynamics::driver::RunResult;
use crate::dynamics::system::{Platform, System};

/// Inside this module a figure's failure is its cause; the public functions attach the file.
type Res = Result<(), String>;

/// A figure that could not be drawn or written: the file (or folder) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {why}", file.display())]
pub struct FigureError {
    pub file: std::path::PathBuf,
    pub why: String,
}

impl FigureError {
    pub(crate) fn at(file: &Path) -> impl FnOnce(String) -> FigureError + '_ {
        move |why| FigureError {
            file: file.to_path_buf(),
            why,
        }
    }
}

/// Render an SVG file to a PNG beside it (pure Rust, `resvg`; text uses the system's fonts).
fn svg_to_png_svg(svg: &Path) -> Res {
    use resvg::{tiny_skia, usvg};
    let data = std::fs::read(svg).map_err(e)?;
    let mut opt = usvg::Options::default();
    opt.fontdb_mut().load_system_fonts();
    opt.fontdb_mut().set_sans_serif_family("DejaVu Sans");
    opt.font_family = "DejaVu Sans".into();
    let tree = usvg::Tree::from_data(&data, &opt).map_err(e)?;
    let size = tree.size().to_int_size();
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height()).ok_or("empty figure")?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
    pixmap.save_png(svg.with_extension("png")).map_err(e)
}

fn e<E: std::fmt::Display>(x: E) -> String {
    x.to_string()
}

pub(crate) const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// Square bounds with a margin around all points (equal aspect).
fn square_bounds(pts: impl Iterator<Item = (f64, f64)>) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        return ((-1.0, 1.0), (-1.0, 1.0));
    }
    let span = (x1 - x0).max(y1 - y0).max(1.0) * 1.1;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    (
        (cx - span / 2.0, cx + span / 2.0),
        (cy - span / 2.0, cy + span / 2.0),
    )
}

/// Robot outline at one state: the model's links, then its wheels, as segments between the
/// points of its generated `draw` kernel.
fn robot_segments(sys: &System, i: usize, t: f64, y: &[f64]) -> Vec<[(f64, f64); 2]> {
    let d = sys.descriptor(i);
    let pts = sys.points(t, y, i);
    if pts.is_empty() {
        return Vec::new();
    }
    d.links
        .iter()
        .chain(d.wheels.iter())
        .map(|&(a, b)| [pts[a], pts[b]])
        .collect()
}

/// Paths of all robots relative to the platform, with snapshots, the platform's path (free
/// platform) and the waypoint targets, if any.
fn paths_svg(dir: &Path, name: &str, sys: &System, res: &RunResult, targets: &[[f64; 2]]) -> Res {
    let file = dir.join("paths.svg");
    let root = SVGBackend::new(&file, (800, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let n = sys.robots.len();
    // a free platform is drawn with the robots; a driven one travels far, so it gets its own figure
    let moving = matches!(sys.platform, Platform::Free { .. });
    let all = res.samples.iter().flat_map(|s| {
        let mut v: Vec<(f64, f64)> = (0..n)
            .map(|i| {
                let p = sys.position(&s.y, i);
                (p[0], p[1])
            })
            .collect();
        if moving {
            v.push((s.y[0], s.y[1]));
        }
        v
    });
    let ((x0, x1), (y0, y1)) = square_bounds(all.chain(targets.iter().map(|p| (p[0], p[1]))));
    let mut ch = ChartBuilder::on(&root)
        .caption(
            format!("{name}: paths (robots relative to the platform)"),
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    ch.configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .draw()
        .map_err(e)?;
    for i in 0..n {
        let c = COLORS[i % COLORS.len()];
        let d = sys.descriptor(i);
        let pname = format!(
            "({}, {})",
            d.coordinates[d.position[0]].name, d.coordinates[d.position[1]].name
        );
        ch.draw_series(LineSeries::new(
            res.samples.iter().map(|s| {
                let p = sys.position(&s.y, i);
                (p[0], p[1])
            }),
            c.stroke_width(2),
        ))
        .map_err(e)?
        .label(format!("robot {i} {pname}"))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        let k = res.samples.len();
        for j in [0, k / 3, 2 * k / 3, k - 1] {
            let s = &res.samples[j.min(k - 1)];
            for seg in robot_segments(sys, i, s.t, &s.y) {
                ch.draw_series(std::iter::once(PathElement::new(
                    seg.to_vec(),
                    BLACK.stroke_width(2),
                )))
                .map_err(e)?;
            }
        }
    }
    if !targets.is_empty() {
        ch.draw_series(
            targets
                .iter()
                .map(|p| Cross::new((p[0], p[1]), 8, RED.stroke_width(3))),
        )
        .map_err(e)?
        .label("waypoint targets")
        .legend(|(x, y)| Cross::new((x + 10, y), 5, RED.stroke_width(2)));
    }
    if moving {
        ch.draw_series(LineSeries::new(
            res.samples.iter().map(|s| (s.y[0], s.y[1])),
            BLACK.mix(0.5).stroke_width(1),
        ))
        .map_err(e)?
        .label("platform (X, Y), inertial")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.5)));
    }
    ch.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    drop(ch);
    drop(root);
    svg_to_png_svg(&file)
}

/// Time series: several named curves against t.
fn series(file: &Path, title: &str, ylabel: &str, t: &[f64], curves: &[(&str, Vec<f64>)]) -> Res {
    let root = SVGBackend::new(file, (900, 450)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for (_, c) in curves {
        for v in c.iter().filter(|v| v.is_finite()) {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    if lo > hi {
        // nothing finite to draw: an empty frame rather than an unbounded axis
        (lo, hi) = (-1.0, 1.0);
    }
    if lo >= hi {
        lo -= 1.0;
        hi += 1.0;
    }
    let pad = 0.05 * (hi - lo);
    let mut ch = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(t[0]..*t.last().unwrap_or(&1.0), (lo - pad)..(hi + pad))
        .map_err(e)?;
    ch.configure_mesh()
        .x_desc("t [s]")
        .y_desc(ylabel)
        .draw()
        .map_err(e)?;
    for (k, (label, c)) in curves.iter().enumerate() {
        let col = COLORS[k % COLORS.len()];
        ch.draw_series(LineSeries::new(
            t.iter().copied().zip(c.iter().copied()),
            col.stroke_width(2),
        ))
        .map_err(e)?
        .label(*label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
    }
    ch.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    drop(ch);
    drop(root);
    svg_to_png_svg(file)
}

fn refs(v: &[(String, Vec<f64>)]) -> Vec<(&str, Vec<f64>)> {
    v.iter().map(|(n, c)| (n.as_str(), c.clone())).collect()
}

/// Every figure that applies to this run; `workspace` is a driven platform's workspace as
/// half-widths about the origin (drawn on its path).
fn figures_svg(
    dir: &Path,
    name: &str,
    sys: &System,
    res: &RunResult,
    targets: &[[f64; 2]],
    workspace: Option<[f64; 2]>,
) -> Res {
    paths_svg(dir, name, sys, res, targets)?;
    let t: Vec<f64> = res.samples.iter().map(|s| s.t).collect();
    let col = |k: usize| -> Vec<f64> { res.samples.iter().map(|s| s.y[k]).collect() };
    if sys.platform == Platform::Driven {
        platform_path_svg(&dir.join("platform_path.svg"), name, res, workspace)?;
    }
    if sys.platform != Platform::Fixed {
        let speed: Vec<f64> = res
            .samples
            .iter()
            .map(|s| (s.y[2] * s.y[2] + s.y[3] * s.y[3]).sqrt())
            .collect();
        series(
            &dir.join("platform.svg"),
            &format!("{name}: platform motion"),
            "[m], [m/s]",
            &t,
            &[("X [m]", col(0)), ("Y [m]", col(1)), ("speed [m/s]", speed)],
        )?;
    }
    if !sys.inputs().is_empty() && res.samples.first().is_some_and(|s| s.command.is_some()) {
        // mixed school: the active joints (angle and rate) and the controller's authority
        let mut curves: Vec<(String, Vec<f64>)> = Vec::new();
        for (j, &(ri, k)) in sys.inputs().iter().enumerate() {
            let dr = sys.descriptor(ri);
            let q = sys.input_coordinate(j);
            let or = sys.offset(ri);
            curves.push((
                format!(
                    "r{ri} {} [{}]",
                    dr.coordinates[q].name, dr.coordinates[q].unit
                ),
                col(or + q),
            ));
            curves.push((
                format!(
                    "r{ri} {} [{}]",
                    dr.velocities[k].name, dr.velocities[k].unit
                ),
                col(or + dr.coordinates.len() + k),
            ));
        }
        curves.push((
            "authority |h|".to_string(),
            res.samples
                .iter()
                .map(|s| s.command.map(|c| c.authority).unwrap_or(f64::NAN))
                .collect(),
        ));
        let refs: Vec<(&str, Vec<f64>)> = curves
            .iter()
            .map(|(n, v)| (n.as_str(), v.clone()))
            .collect();
        series(
            &dir.join("joints.svg"),
            &format!("{name}: active joints and authority"),
            "[rad], [rad/s], [-]",
            &t,
            &refs,
        )?;
    }
    let o = sys.offset(0);
    let d = sys.descriptor(0);
    let nq = d.coordinates.len();
    // the shape: coordinates other than the reference point and the heading
    let shape: Vec<usize> = (0..nq)
        .filter(|&c| !d.position.contains(&c) && d.heading != Some(c))
        .collect();
    let shape_curves = || -> Vec<(String, Vec<f64>)> {
        shape
            .iter()
            .map(|&c| {
                let q = &d.coordinates[c];
                (format!("{} [{}]", q.name, q.unit), col(o + c))
            })
            .collect()
    };
    if let (true, Some(h)) = (
        res.samples.first().is_some_and(|s| s.command.is_some()),
        d.heading,
    ) {
        let tau = std::f64::consts::TAU;
        let th_raw = col(o + h);
        let des_raw: Vec<f64> = res
            .samples
            .iter()
            .map(|s| s.command.map(|c| c.theta_des).unwrap_or(0.0))
            .collect();
        // Wrap only when the heading leaves (-pi, pi] (a circle); an undulation stays readable.
        let pi = std::f64::consts::PI;
        let wraps = th_raw.iter().chain(&des_raw).any(|x| x.abs() > pi);
        let wrap = |v: &[f64]| -> Vec<f64> {
            v.iter()
                .map(|x| if wraps { x.rem_euclid(tau) } else { *x })
                .collect()
        };
        let title = if wraps {
            format!("{name}: heading (mod 2 pi)")
        } else {
            format!("{name}: heading")
        };
        let hn = d.coordinates[h].name;
        let hdes = format!("{hn}_des");
        series(
            &dir.join("heading.svg"),
            &title,
            "angle [rad]",
            &t,
            &[(hn, wrap(&th_raw)), (hdes.as_str(), wrap(&des_raw))],
        )?;
        if !shape.is_empty() {
            series(
                &dir.join("joint.svg"),
                &format!("{name}: joint angle"),
                "shape",
                &t,
                &refs(&shape_curves()),
            )?;
        }
    }
    // A passive robot on a fixed platform: its joints decay as their energy becomes motion.
    if sys.platform == Platform::Fixed && sys.robots[0].prescribed.is_empty() && d.energy {
        let mut curves = shape_curves();
        if let Some(c) = d.control {
            let sp = &d.velocities[c.speed];
            curves.push((format!("{} [{}]", sp.name, sp.unit), col(o + nq + c.speed)));
            // the speed that holds all the initial energy at the final shape:
            // v_inf = sqrt(E0 / T(v = 1)), T(v = 1) the kinetic energy at unit speed
            if let (Some(first), Some(last)) = (res.samples.first(), res.samples.last()) {
                let e0 = sys.energy(first.t, &first.y).unwrap_or(0.0);
                let mut y1 = last.y.clone();
                for k in 0..d.velocities.len() {
                    y1[o + nq + k] = if k == c.speed { 1.0 } else { 0.0 };
                }
                if let Some((t1, _)) = sys.robot_energy(last.t, &y1, 0) {
                    if t1 > 0.0 && e0 >= 0.0 && sys.robots.len() == 1 {
                        curves.push((
                            format!(
                                "{}_inf = sqrt(E0 / T({} = 1)) [{}]",
                                sp.name, sp.name, sp.unit
                            ),
                            vec![(e0 / t1).sqrt(); t.len()],
                        ));
                    }
                }
            }
        }
        if !curves.is_empty() {
            series(
                &dir.join("spring.svg"),
                &format!("{name}: joint decay and forward speed"),
                "[rad], [m/s]",
                &t,
                &refs(&curves),
            )?;
        }
        let mut kin = Vec::new();
        let mut pot = Vec::new();
        let mut total = Vec::new();
        for s in &res.samples {
            let (mut k, mut p) = (0.0, 0.0);
            for i in 0..sys.robots.len() {
                if let Some((a, b)) = sys.robot_energy(s.t, &s.y, i) {
                    k += a;
                    p += b;
                }
            }
            kin.push(k);
            pot.push(p);
            total.push(k + p);
        }
        series(
            &dir.join("energy.svg"),
            &format!("{name}: energy split"),
            "energy [J]",
            &t,
            &[("kinetic", kin), ("potential", pot), ("total", total)],
        )?;
    }
    Ok(())
}

/// Several runs' robot-0 paths on one plot (help or hinder).
fn overlay_svg(file: &Path, title: &str, runs: &[(String, &RunResult)]) -> Res {
    let root = SVGBackend::new(file, (800, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let pos = |r: &RunResult, y: &[f64]| {
        let [a, b] = r.positions[0];
        (y[a], y[b])
    };
    let ((x0, x1), (y0, y1)) = square_bounds(
        runs.iter()
            .flat_map(|(_, r)| r.samples.iter().map(move |s| pos(r, &s.y))),
    );
    let mut ch = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    ch.configure_mesh()
        .x_desc("x [m] (relative to the platform)")
        .y_desc("y [m]")
        .draw()
        .map_err(e)?;
    for (k, (label, r)) in runs.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        ch.draw_series(LineSeries::new(
            r.samples.iter().map(|s| pos(r, &s.y)),
            c.stroke_width(2),
        ))
        .map_err(e)?
        .label(label.clone())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    ch.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    drop(ch);
    drop(root);
    svg_to_png_svg(file)
}

/// The platform's inertial path (X, Y), equal aspect, with its workspace (half-widths about
/// the origin) when it has one.
fn platform_path_svg(file: &Path, name: &str, res: &RunResult, workspace: Option<[f64; 2]>) -> Res {
    let root = SVGBackend::new(file, (800, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let corners: Vec<(f64, f64)> = workspace
        .map(|[hx, hy]| vec![(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy), (-hx, -hy)])
        .unwrap_or_default();
    let ((x0, x1), (y0, y1)) = square_bounds(
        res.samples
            .iter()
            .map(|s| (s.y[0], s.y[1]))
            .chain(corners.iter().copied()),
    );
    let mut ch = ChartBuilder::on(&root)
        .caption(
            format!("{name}: platform path (inertial)"),
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    ch.configure_mesh()
        .x_desc("X [m]")
        .y_desc("Y [m]")
        .draw()
        .map_err(e)?;
    if !corners.is_empty() {
        ch.draw_series(LineSeries::new(
            corners.iter().copied(),
            RED.stroke_width(2),
        ))
        .map_err(e)?
        .label("workspace (its centre stays inside)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
    }
    ch.draw_series(LineSeries::new(
        res.samples.iter().map(|s| (s.y[0], s.y[1])),
        BLACK.stroke_width(2),
    ))
    .map_err(e)?
    .label("platform")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    ch.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    drop(ch);
    drop(root);
    svg_to_png_svg(file)
}

/// Render an SVG file to a PNG beside it (pure Rust, `resvg`; text uses the system's fonts).
pub fn svg_to_png(svg: &Path) -> Result<(), FigureError> {
    svg_to_png_svg(svg).map_err(FigureError::at(svg))
}

/// Paths of all robots relative to the platform, with snapshots, the platform's path (free
/// platform) and the waypoint targets, if any.
pub fn paths(
    dir: &Path,
    name: &str,
    sys: &System,
    res: &RunResult,
    targets: &[[f64; 2]],
) -> Result<(), FigureError> {
    paths_svg(dir, name, sys, res, targets).map_err(FigureError::at(&dir.join("paths.svg")))
}

/// Every figure that applies to this run; `workspace` is a driven platform's workspace as
/// half-widths about the origin (drawn on its path).
pub fn figures(
    dir: &Path,
    name: &str,
    sys: &System,
    res: &RunResult,
    targets: &[[f64; 2]],
    workspace: Option<[f64; 2]>,
) -> Result<(), FigureError> {
    figures_svg(dir, name, sys, res, targets, workspace).map_err(FigureError::at(dir))
}

/// Several runs' robot-0 paths on one plot (help or hinder).
pub fn overlay(file: &Path, title: &str, runs: &[(String, &RunResult)]) -> Result<(), FigureError> {
    overlay_svg(file, title, runs).map_err(FigureError::at(file))
}

/// The platform's inertial path (X, Y), equal aspect, with its workspace (half-widths about
/// the origin) when it has one.
pub fn platform_path(
    file: &Path,
    name: &str,
    res: &RunResult,
    workspace: Option<[f64; 2]>,
) -> Result<(), FigureError> {
    platform_path_svg(file, name, res, workspace).map_err(FigureError::at(file))
}
