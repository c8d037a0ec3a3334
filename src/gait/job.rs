//! `shoal gait FILE --out DIR`: one cycle of a scenario's gait, written as `gait.json` and
//! figures. The CLI and the Python bindings both call [`gait_job`].

use std::path::{Path, PathBuf};

use serde_json::json;

use super::{finish, kinematic_cycle, log, relative, Cycle, GaitError, ShapePath};
use crate::dynamics::driver::{self, RunResult};
use crate::dynamics::system::{Platform, System};
use crate::geometry::Geometry;
use crate::scenario::{Scenario, Setup};

/// Output samples per period of the cycle's run.
pub const RUN_SAMPLES: usize = 2048;

/// Why `shoal gait` failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GaitJobError {
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    #[error("{file}: {source}")]
    Gait { file: String, source: GaitError },
    #[error("{file}: `shoal gait` takes a scenario of one robot on a fixed platform; {why}")]
    Shape { file: String, why: String },
    #[error("{file}: the cycle's run failed: {source}")]
    Run {
        file: String,
        source: crate::dynamics::driver::SimError,
    },
    #[error("{0}")]
    Write(String),
    #[error(transparent)]
    Figure(#[from] crate::output::plot::FigureError),
}

/// A cycle with what it came from.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct GaitReport {
    pub model: &'static str,
    pub shape: Vec<&'static str>,
    /// The constraints fix the body velocity from the shape velocity.
    pub kinematic: bool,
    pub cycle: Cycle,
    /// The net displacement read off the run of the scenario over the period.
    pub net_displacement_run: [f64; 3],
    /// The run's accepted steps and its tolerances `(rtol, atol)`.
    pub run_steps: usize,
    pub run_tolerances: (f64, f64),
    /// Files written.
    pub files: Vec<PathBuf>,
}

impl GaitReport {
    /// `gait.json`.
    pub fn json(&self) -> serde_json::Value {
        let mut v = self.cycle.json();
        let o = v.as_object_mut().expect("an object");
        o.insert("model".into(), json!(self.model));
        o.insert("shape".into(), json!(self.shape));
        o.insert("kinematic".into(), json!(self.kinematic));
        o.insert(
            "net_displacement_source".into(),
            json!(if self.kinematic {
                "reconstruction"
            } else {
                "run"
            }),
        );
        o.insert(
            "net_displacement_run".into(),
            json!(self.net_displacement_run),
        );
        v
    }
}

/// The body frame of robot 0 at a sample of `res`.
fn frame_at(sys: &System, res: &RunResult, g: &Geometry, k: usize) -> [f64; 3] {
    let r = &sys.robots[0];
    let d = r.descriptor();
    let q: Vec<f64> = d
        .coordinates
        .iter()
        .map(|c| {
            let name = format!("r0_{}", c.name);
            let i = res
                .names
                .iter()
                .position(|n| *n == name)
                .expect("robot 0's coordinate");
            res.samples[k].y[i]
        })
        .collect();
    let mut out = [0.0; 3];
    r.model
        .call_kernel(g.info().frame_kernel, &r.params, &q, &mut out);
    out
}

/// The scenario's one robot on a fixed platform, with its geometry and shape path.
pub fn gait_of_setup(file: &str, setup: &Setup) -> Result<(Geometry, ShapePath), GaitJobError> {
    let shape = |why: String| GaitJobError::Shape {
        file: file.to_string(),
        why,
    };
    let sys = &setup.system;
    if sys.robots.len() != 1 {
        return Err(shape(format!("this one has {} robots", sys.robots.len())));
    }
    if !matches!(sys.platform, Platform::Fixed) {
        return Err(shape("this one's platform is not fixed".into()));
    }
    if setup.controller.is_some() {
        return Err(shape("this one runs a controller".into()));
    }
    let r = &sys.robots[0];
    let gait = |source| GaitJobError::Gait {
        file: file.to_string(),
        source,
    };
    let g = Geometry::new(r.model, &r.params).map_err(|e| gait(e.into()))?;
    let path = ShapePath::of(r, &g).map_err(gait)?;
    Ok((g, path))
}

/// One cycle of `setup`'s gait, without writing anything. A kinematic cycle is read from the
/// geometry alone when `run` is false (what an optimizer's step needs); otherwise the scenario
/// runs for one period too, and the run is returned. `progress` sees the run's time.
pub fn evaluate(
    name: &str,
    setup: &mut Setup,
    run: bool,
    progress: impl FnMut(f64),
) -> Result<(GaitReport, Option<RunResult>), GaitJobError> {
    let (g, path) = gait_of_setup(name, setup)?;
    let kinematic = !g.mixed();
    let gerr = |source| GaitJobError::Gait {
        file: name.to_string(),
        source,
    };
    let report = |cycle, net_run, steps| GaitReport {
        model: setup.system.robots[0].descriptor().name,
        shape: path.names.clone(),
        kinematic,
        cycle,
        net_displacement_run: net_run,
        run_steps: steps,
        run_tolerances: (setup.options.tol.rtol, setup.options.tol.atol),
        files: Vec::new(),
    };
    if kinematic && !run {
        let cycle = kinematic_cycle(&g, &path).map_err(gerr)?;
        let net = cycle.net_displacement;
        return Ok((report(cycle, net, 0), None));
    }
    setup.options.duration = path.period;
    setup.options.output_interval = path.period / RUN_SAMPLES as f64;
    let res = driver::run(&setup.system, None, &setup.options, progress).map_err(|source| {
        GaitJobError::Run {
            file: name.to_string(),
            source,
        }
    })?;
    let sys = &setup.system;
    let last = res.samples.len() - 1;
    let frames: Vec<[f64; 3]> = (0..=last).map(|k| frame_at(sys, &res, &g, k)).collect();
    let net_run = relative(frames[0], frames[last]);
    let cycle = if kinematic {
        kinematic_cycle(&g, &path).map_err(gerr)?
    } else {
        // the body-velocity integral as the sum of the samples' relative motions' logarithms
        // (second order in the sample spacing), extrapolated from every sample and every
        // other one (Richardson); their difference is the error estimate
        let sum = |stride: usize| {
            let mut bvi = [0.0; 3];
            let picked: Vec<&[f64; 3]> = frames.iter().step_by(stride).collect();
            for w in picked.windows(2) {
                let l = log(relative(*w[0], *w[1]));
                for i in 0..3 {
                    bvi[i] += l[i];
                }
            }
            bvi
        };
        let (fine, coarse) = (sum(1), sum(2));
        let bvi = std::array::from_fn(|i| fine[i] + (fine[i] - coarse[i]) / 3.0);
        let err = (0..3)
            .map(|i| (fine[i] - coarse[i]).abs() / 3.0)
            .fold(0.0, f64::max);
        finish(&g, &path, net_run, bvi, err)
    };
    let steps = res.stats.steps;
    Ok((report(cycle, net_run, steps), Some(res)))
}

/// Run `file`'s gait over one period into `out`: `gait.json` and (unless `no_figures`) the
/// figures. `progress` sees the run's time.
pub fn gait_job(
    file: &Path,
    out: &Path,
    no_figures: bool,
    progress: impl FnMut(f64),
) -> Result<GaitReport, GaitJobError> {
    let name = file.display().to_string();
    let sc = Scenario::load(file)?;
    let mut setup = sc.setup(&name)?;
    let (mut report, res) = evaluate(&name, &mut setup, true, progress)?;
    let res = res.expect("evaluate runs when asked to");
    let (g, path) = gait_of_setup(&name, &setup)?;
    let wr = |e: std::io::Error| GaitJobError::Write(format!("{}: {e}", out.display()));
    let mut dir = crate::fs::OutDir::open(out).map_err(wr)?;
    if !no_figures {
        let tmp = tempdir(out)?;
        let files = super::gait_figures(&tmp, &g, &path, Some((&setup.system, &res)))?;
        dir.adopt(&tmp).map_err(wr)?;
        report.files = files
            .iter()
            .filter_map(|f| f.file_name())
            .map(|f| out.join(f))
            .collect();
    }
    let text = serde_json::to_string_pretty(&report.json()).expect("JSON of numbers") + "\n";
    dir.write("gait.json", text.as_bytes())
        .map_err(|e| GaitJobError::Write(format!("{}: {e}", out.join("gait.json").display())))?;
    report.files.push(out.join("gait.json"));
    Ok(report)
}

/// A fresh temporary folder inside `out` for the figures (adopted into it when done).
fn tempdir(out: &Path) -> Result<PathBuf, GaitJobError> {
    let t = out.join(format!(".figures-tmp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&t);
    std::fs::create_dir_all(&t)
        .map_err(|e| GaitJobError::Write(format!("{}: {e}", t.display())))?;
    Ok(t)
}
