//! Figures (SVG, with `plotters`): paths with robot snapshots, heading tracking, joint angle,
//! platform motion, spring release and energy split.

use std::path::Path;

use plotters::prelude::*;

use crate::sim::RunResult;
use crate::system::{Joint, Platform, System, PLATFORM_DOF, ROBOT_DOF};

type Res = Result<(), String>;

/// Render an SVG file to a PNG beside it (pure Rust, `resvg`; text uses the system's fonts).
pub fn svg_to_png(svg: &Path) -> Res {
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

const COLORS: [RGBColor; 6] = [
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

/// Robot outline at one state: (tail link, head link, tail wheel, head wheel) segments.
fn robot_segments(sys: &System, i: usize, y: &[f64]) -> Vec<[(f64, f64); 2]> {
    let r = &sys.robots[i];
    let o = PLATFORM_DOF + ROBOT_DOF * i;
    let (x, yy, th, al) = (y[o], y[o + 1], y[o + 2], y[o + 3]);
    let (lt, lh) = (r.tail.length, r.head.length);
    let et = (th.cos(), th.sin());
    let eh = ((th + al).cos(), (th + al).sin());
    let tail_end = (x - lt / 2.0 * et.0, yy - lt / 2.0 * et.1);
    let joint = (x + lt / 2.0 * et.0, yy + lt / 2.0 * et.1);
    let head_end = (joint.0 + lh * eh.0, joint.1 + lh * eh.1);
    let hw = (joint.0 + lh / 2.0 * eh.0, joint.1 + lh / 2.0 * eh.1);
    let w = 0.15 * lt.min(lh);
    vec![
        [tail_end, joint],
        [joint, head_end],
        [(x - w * et.0, yy - w * et.1), (x + w * et.0, yy + w * et.1)],
        [
            (hw.0 - w * eh.0, hw.1 - w * eh.1),
            (hw.0 + w * eh.0, hw.1 + w * eh.1),
        ],
    ]
}

/// Paths of all robots relative to the platform, with snapshots, the platform's path (free
/// platform) and the waypoint targets, if any.
pub fn paths(dir: &Path, name: &str, sys: &System, res: &RunResult, targets: &[[f64; 2]]) -> Res {
    let file = dir.join("paths.svg");
    let root = SVGBackend::new(&file, (800, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let n = sys.robots.len();
    // a free platform is drawn with the robots; a driven one travels far, so it gets its own figure
    let moving = matches!(sys.platform, Platform::Free { .. });
    let all = res.samples.iter().flat_map(|s| {
        let mut v: Vec<(f64, f64)> = (0..n)
            .map(|i| {
                (
                    s.y[PLATFORM_DOF + ROBOT_DOF * i],
                    s.y[PLATFORM_DOF + ROBOT_DOF * i + 1],
                )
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
        let o = PLATFORM_DOF + ROBOT_DOF * i;
        ch.draw_series(LineSeries::new(
            res.samples.iter().map(|s| (s.y[o], s.y[o + 1])),
            c.stroke_width(2),
        ))
        .map_err(e)?
        .label(format!("robot {i} (tail wheel)"))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        let k = res.samples.len();
        for j in [0, k / 3, 2 * k / 3, k - 1] {
            let s = &res.samples[j.min(k - 1)];
            for seg in robot_segments(sys, i, &s.y) {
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
    svg_to_png(&file)
}

/// Time series: several named curves against t.
fn series(file: &Path, title: &str, ylabel: &str, t: &[f64], curves: &[(&str, Vec<f64>)]) -> Res {
    let root = SVGBackend::new(file, (900, 450)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for (_, c) in curves {
        for v in c {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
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
    svg_to_png(file)
}

/// Every figure that applies to this run.
pub fn figures(dir: &Path, name: &str, sys: &System, res: &RunResult, targets: &[[f64; 2]]) -> Res {
    paths(dir, name, sys, res, targets)?;
    let t: Vec<f64> = res.samples.iter().map(|s| s.t).collect();
    let col = |k: usize| -> Vec<f64> { res.samples.iter().map(|s| s.y[k]).collect() };
    if sys.platform == Platform::Driven {
        platform_path(&dir.join("platform_path.svg"), name, res)?;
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
    let o = PLATFORM_DOF;
    if res.samples.first().is_some_and(|s| s.command.is_some()) {
        let tau = std::f64::consts::TAU;
        let th: Vec<f64> = col(o + 2).iter().map(|x| x.rem_euclid(tau)).collect();
        let des: Vec<f64> = res
            .samples
            .iter()
            .map(|s| {
                s.command
                    .map(|c| c.theta_des)
                    .unwrap_or(0.0)
                    .rem_euclid(tau)
            })
            .collect();
        series(
            &dir.join("heading.svg"),
            &format!("{name}: heading (mod 2 pi)"),
            "angle [rad]",
            &t,
            &[("theta", th), ("theta_des", des)],
        )?;
        series(
            &dir.join("joint.svg"),
            &format!("{name}: joint angle"),
            "alpha [rad]",
            &t,
            &[("alpha", col(o + 3))],
        )?;
    }
    if let Joint::Spring {
        stiffness, alpha0, ..
    } = sys.robots[0].joint
    {
        let r = &sys.robots[0];
        let v_inf = alpha0.abs() * (stiffness / (r.head.mass + r.tail.mass)).sqrt();
        if sys.platform == Platform::Fixed {
            series(
                &dir.join("spring.svg"),
                &format!("{name}: joint decay and forward speed"),
                "[rad], [m/s]",
                &t,
                &[
                    ("alpha [rad]", col(o + 3)),
                    ("v [m/s]", col(o + 5)),
                    ("v_inf [m/s]", vec![v_inf; t.len()]),
                ],
            )?;
            let spring: Vec<f64> = col(o + 3).iter().map(|a| 0.5 * stiffness * a * a).collect();
            let total: Vec<f64> = res.samples.iter().map(|s| sys.energy(s.t, &s.y)).collect();
            let kin: Vec<f64> = total.iter().zip(&spring).map(|(a, b)| a - b).collect();
            series(
                &dir.join("energy.svg"),
                &format!("{name}: energy split"),
                "energy [J]",
                &t,
                &[("kinetic", kin), ("spring", spring), ("total", total)],
            )?;
        }
    }
    Ok(())
}

/// Several runs' robot-0 paths on one plot (help or hinder).
pub fn overlay(file: &Path, title: &str, runs: &[(String, &RunResult)]) -> Res {
    let root = SVGBackend::new(file, (800, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let o = PLATFORM_DOF;
    let ((x0, x1), (y0, y1)) = square_bounds(
        runs.iter()
            .flat_map(|(_, r)| r.samples.iter().map(move |s| (s.y[o], s.y[o + 1]))),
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
            r.samples.iter().map(|s| (s.y[o], s.y[o + 1])),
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
    svg_to_png(file)
}

/// The platform's inertial path (X, Y), equal aspect.
pub fn platform_path(file: &Path, name: &str, res: &RunResult) -> Res {
    let root = SVGBackend::new(file, (800, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let ((x0, x1), (y0, y1)) = square_bounds(res.samples.iter().map(|s| (s.y[0], s.y[1])));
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
    svg_to_png(file)
}
