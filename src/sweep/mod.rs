//! Parameter sweeps: one scenario file, a grid over dotted keys of it, one metric per point.
//!
//! A parameter is `path=lo:hi:n`: the dotted key path into the scenario's TOML (array entries by
//! index from 0, e.g. `robots.1.joint.phase`) and `n` evenly spaced values from `lo` to `hi`
//! inclusive. The grid is the product of all parameters, the first one varying slowest. Points
//! run in parallel (`rayon`); each is an ordinary run of the modified scenario, so every check a
//! scenario file gets (unknown keys, positivity, ...) applies to every point.

use std::path::Path;

use rayon::prelude::*;

use crate::dynamics::driver::{self, RunResult};
use crate::scenario::Scenario;

pub mod figure;
pub mod shard;

/// The `[sweep]` section's schema lives with the scenario's (so that the scenario module does
/// not depend on this one).
pub use crate::scenario::SweepSpec;

/// One swept parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    pub path: String,
    pub lo: f64,
    pub hi: f64,
    pub n: usize,
    /// The unit the model's descriptor gives the swept key, where it is one of the model's own
    /// (`robots.N.params.NAME`, `robots.N.initial.NAME`, `robots.N.prescribed.NAME.amplitude`
    /// or `.offset`); [`Sweep::from_source`] sets it.
    pub model_unit: Option<&'static str>,
}

impl Param {
    /// Parse `path=lo:hi:n`.
    pub fn parse(s: &str) -> Result<Param, SweepError> {
        let bad = |why: &str| SweepError::Param {
            param: s.to_string(),
            why: why.to_string(),
        };
        let (path, range) = s
            .split_once('=')
            .ok_or_else(|| bad("expected path=lo:hi:n"))?;
        let parts: Vec<&str> = range.split(':').collect();
        if parts.len() != 3 || path.trim().is_empty() {
            return Err(bad("expected path=lo:hi:n"));
        }
        let num = |x: &str| -> Result<f64, SweepError> {
            x.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(&format!("`{x}` is not a finite number")))
        };
        let (lo, hi) = (num(parts[0])?, num(parts[1])?);
        let n: usize = parts[2]
            .trim()
            .parse()
            .map_err(|_| bad(&format!("`{}` is not a count", parts[2])))?;
        if n == 0 {
            return Err(bad("the count must be at least 1"));
        }
        Ok(Param {
            path: path.trim().to_string(),
            lo,
            hi,
            n,
            model_unit: None,
        })
    }

    /// The unit of the swept key: the model's, for the model's own keys; for the scenario's
    /// own keys and the two-link shorthand, from the key's name (empty if unknown).
    pub fn unit(&self) -> &'static str {
        if let Some(u) = self.model_unit {
            return u;
        }
        let keys: Vec<&str> = self.path.split('.').collect();
        let last = keys.last().copied().unwrap_or("");
        let parent = if keys.len() >= 2 {
            keys[keys.len() - 2]
        } else {
            ""
        };
        match last {
            "phase" | "heading" | "amplitude" | "alpha0" | "offset" => "rad",
            "frequency" | "alphadot0" | "rate" => "rad/s",
            "mass" => "kg",
            "length" | "radius" => "m",
            "inertia" => "kg m^2",
            "stiffness" => "N m/rad",
            "damping" => "N m s/rad",
            "duration" | "output_interval" | "transient" => "s",
            _ if parent == "position" => "m",
            _ => "",
        }
    }

    /// The axis label: the path and its unit.
    pub fn label(&self) -> String {
        match self.unit() {
            "" => self.path.clone(),
            u => format!("{} [{u}]", self.path),
        }
    }

    /// `path=lo:hi:n`, with the shortest decimals that read back to the same numbers.
    pub fn spec(&self) -> String {
        format!("{}={:e}:{:e}:{}", self.path, self.lo, self.hi, self.n)
    }

    /// The `j`-th value.
    pub fn value(&self, j: usize) -> f64 {
        if self.n == 1 {
            self.lo
        } else {
            self.lo + (self.hi - self.lo) * j as f64 / (self.n - 1) as f64
        }
    }
}

/// What is measured at each grid point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Metric {
    /// `r{i}_displacement`: distance between robot i's tail wheel at the end and at the start,
    /// relative to the platform \[m\].
    Displacement(usize),
    /// `platform_displacement`: the platform's inertial displacement \[m\].
    PlatformDisplacement,
    /// `heading_rms_error` \[rad\] (controlled runs).
    HeadingRms,
    /// `max_momentum_error` [kg m/s] (free platform).
    MaxMomentumError,
    /// `last_waypoint_time`: when the last waypoint was reached \[s\] (a point that does not
    /// reach every waypoint has no value, and says how many it reached).
    LastWaypointTime,
}

impl Metric {
    pub fn parse(s: &str) -> Result<Metric, SweepError> {
        let m = match s {
            "platform_displacement" => Metric::PlatformDisplacement,
            "heading_rms_error" => Metric::HeadingRms,
            "max_momentum_error" => Metric::MaxMomentumError,
            "last_waypoint_time" => Metric::LastWaypointTime,
            _ => s
                .strip_prefix('r')
                .and_then(|r| r.strip_suffix("_displacement"))
                .and_then(|i| i.parse().ok())
                .map(Metric::Displacement)
                .ok_or_else(|| SweepError::Metric(s.to_string()))?,
        };
        Ok(m)
    }

    pub fn name(&self) -> String {
        match self {
            Metric::Displacement(i) => format!("r{i}_displacement"),
            Metric::PlatformDisplacement => "platform_displacement".into(),
            Metric::HeadingRms => "heading_rms_error".into(),
            Metric::MaxMomentumError => "max_momentum_error".into(),
            Metric::LastWaypointTime => "last_waypoint_time".into(),
        }
    }

    pub fn unit(&self) -> &'static str {
        match self {
            Metric::Displacement(_) | Metric::PlatformDisplacement => "m",
            Metric::HeadingRms => "rad",
            Metric::MaxMomentumError => "kg m/s",
            Metric::LastWaypointTime => "s",
        }
    }

    /// The metric of a finished run.
    pub fn measure(&self, res: &RunResult, n_robots: usize) -> Result<f64, NoValue> {
        let (first, last) = match (res.samples.first(), res.samples.last()) {
            (Some(a), Some(b)) => (&a.y, &b.y),
            _ => return Err(NoValue::NoSamples),
        };
        match *self {
            Metric::Displacement(i) if i < n_robots => {
                let [a, b] = res.positions[i];
                Ok((last[a] - first[a]).hypot(last[b] - first[b]))
            }
            Metric::Displacement(i) => Err(NoValue::NoRobot {
                robot: i,
                robots: n_robots,
            }),
            Metric::PlatformDisplacement => Ok((last[0] - first[0]).hypot(last[1] - first[1])),
            Metric::HeadingRms => res
                .diagnostics
                .heading_rms_error
                .ok_or(NoValue::NoController),
            Metric::MaxMomentumError => res.diagnostics.max_momentum_error.ok_or(NoValue::NotFree),
            Metric::LastWaypointTime => {
                let reached = res
                    .diagnostics
                    .waypoints_reached
                    .as_ref()
                    .ok_or(NoValue::NoWaypoints)?;
                match reached.last() {
                    Some(Some(t)) => Ok(*t),
                    _ => Err(NoValue::WaypointsMissed {
                        reached: reached.iter().flatten().count(),
                        of: reached.len(),
                    }),
                }
            }
        }
    }
}

/// Parameter values of point `k` of the row-major grid over `params` (the first varies slowest).
pub fn grid_values(params: &[Param], mut k: usize) -> Vec<f64> {
    let mut out = vec![0.0; params.len()];
    for (j, p) in params.iter().enumerate().rev() {
        out[j] = p.value(k % p.n);
        k /= p.n;
    }
    out
}

/// The first line of `sweep.csv`: one column per parameter (its path), the metric, `status`.
pub fn csv_header(params: &[Param], metric: Metric) -> String {
    let mut s = String::new();
    for p in params {
        s.push_str(&p.path);
        s.push(',');
    }
    s.push_str(&metric.name());
    s.push_str(",status\n");
    s
}

/// One point's line of `sweep.csv` (with its newline). Numbers are written with the shortest
/// decimals that read back to the same `f64`, so a merged sweep is byte for byte a single one.
pub fn csv_row(pt: &Point) -> String {
    let mut s = String::new();
    for v in &pt.values {
        s.push_str(&format!("{v:e},"));
    }
    match &pt.metric {
        Ok(m) => s.push_str(&format!("{m:e},ok\n")),
        Err(why) => {
            let why = why.replace('"', "'").replace('\n', " ");
            s.push_str(&format!(",\"{why}\"\n"));
        }
    }
    s
}

/// Errors that stop a sweep before it runs.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    #[error("--param `{param}`: {why}")]
    Param { param: String, why: String },
    #[error(
        "unknown metric `{0}`: expected r<i>_displacement, platform_displacement, heading_rms_error or max_momentum_error"
    )]
    Metric(String),
    #[error("{file}: {why}")]
    Scenario { file: String, why: String },
    #[error("metric `{metric}` does not apply: {why}")]
    MetricDoesNotApply { metric: String, why: String },
    #[error("{file}: no parameters: pass --param or give the file a [sweep] section")]
    NoParams { file: String },
    /// A sweep's output that could not be written.
    #[error("{path}: {why}")]
    Write { path: String, why: String },
    /// A sweep's figure that could not be drawn.
    #[error("figure {0}")]
    Figure(#[from] crate::output::plot::FigureError),
}

/// A `--param` path that does not lead to a value of the scenario.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {why}")]
pub struct PathError {
    pub path: String,
    pub why: String,
}

/// Why a grid point has no value (its text is what `sweep.csv` records).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NoValue {
    #[error("the run has no samples")]
    NoSamples,
    #[error("metric r{robot}_displacement: the scenario has {robots} robot(s)")]
    NoRobot { robot: usize, robots: usize },
    #[error("heading_rms_error: the scenario has no controller")]
    NoController,
    #[error("max_momentum_error: the platform is not free")]
    NotFree,
    #[error("last_waypoint_time: the scenario has no waypoints")]
    NoWaypoints,
    #[error("{reached} of {of} waypoints reached")]
    WaypointsMissed { reached: usize, of: usize },
    /// A parameter's path.
    #[error(transparent)]
    Path(#[from] PathError),
    /// The rewritten scenario could not be written as TOML.
    #[error("{0}")]
    Toml(String),
    /// The point's scenario (its values) is invalid.
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    /// Its run failed.
    #[error(transparent)]
    Run(#[from] crate::dynamics::driver::SimError),
    /// Its run stopped at a budget: a metric of part of the run would mislead.
    #[error("stopped ({limit}) at t = {t}: {message}")]
    Stopped {
        limit: String,
        t: f64,
        message: String,
    },
}

/// The TOML value written for `value` at a key that now holds `old`: an integer where the key
/// holds an integer or is new and `value` is a whole number (so integer keys such as
/// `max_steps` can be set; float keys accept integers too), a float otherwise.
fn toml_number(old: Option<&toml::Value>, value: f64) -> toml::Value {
    let whole = value.fract() == 0.0 && value.abs() < 9.0e15;
    match old {
        Some(toml::Value::Integer(_)) | None if whole => toml::Value::Integer(value as i64),
        _ => toml::Value::Float(value),
    }
}

/// Set `path` (dotted, array indices as numbers) in a TOML document to `value`.
pub fn set_path(doc: &mut toml::Value, path: &str, value: f64) -> Result<(), PathError> {
    let err = |why: String| PathError {
        path: path.to_string(),
        why,
    };
    let keys: Vec<&str> = path.split('.').collect();
    let mut cur = doc;
    for (depth, key) in keys.iter().enumerate() {
        let here = keys[..depth].join(".");
        let last = depth + 1 == keys.len();
        cur = match cur {
            toml::Value::Table(t) => {
                if last {
                    let v = toml_number(t.get(*key), value);
                    t.insert(key.to_string(), v);
                    return Ok(());
                }
                t.get_mut(*key).ok_or_else(|| {
                    let at = if here.is_empty() {
                        "the top level"
                    } else {
                        &here
                    };
                    err(format!("no key `{key}` at {at}"))
                })?
            }
            toml::Value::Array(a) => {
                let len = a.len();
                let i: usize = key
                    .parse()
                    .map_err(|_| err(format!("`{here}` is an array; `{key}` is not an index")))?;
                let slot = a.get_mut(i).ok_or_else(|| {
                    err(format!(
                        "`{here}` has {len} entries, index {i} is out of range"
                    ))
                })?;
                if last {
                    *slot = toml_number(Some(slot), value);
                    return Ok(());
                }
                slot
            }
            _ => return Err(err(format!("`{here}` is a value, not a table or array"))),
        };
    }
    Err(err("empty path".into()))
}

/// One grid point's outcome.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Point {
    pub values: Vec<f64>,
    /// The metric, or why this point has none (a failed run is reported, never a NaN).
    pub metric: Result<f64, String>,
}

/// A finished sweep.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct SweepResult {
    pub name: String,
    pub params: Vec<Param>,
    pub metric: Metric,
    /// Row-major over the parameters (the first varies slowest).
    pub points: Vec<Point>,
}

/// The unit `sc`'s robot's model gives a model key (`robots.N.params.NAME`, `.initial.NAME`,
/// `.prescribed.NAME.amplitude` or `.offset`), from its descriptor.
fn model_unit(sc: &Scenario, path: &str) -> Option<&'static str> {
    let keys: Vec<&str> = path.split('.').collect();
    let ["robots", i, table, name, rest @ ..] = keys.as_slice() else {
        return None;
    };
    let spec = sc.robots.get(i.parse::<usize>().ok()?)?;
    let model = spec
        .model
        .as_ref()
        .or(sc.model.as_ref())
        .map(|m| m.get_ref().as_str())
        .or(crate::scenario::DEFAULT_MODEL)?;
    let d = crate::model::find(model)?.descriptor();
    let quantity = |n: &str| {
        d.coordinates
            .iter()
            .chain(d.velocities)
            .find(|q| q.name == n)
            .map(|q| q.unit)
    };
    match (*table, rest) {
        ("params", []) => d.params.iter().find(|p| p.name == *name).map(|p| p.unit),
        ("initial", []) => quantity(name),
        ("prescribed", ["amplitude" | "offset"]) => quantity(name),
        _ => None,
    }
    .filter(|u| !u.is_empty())
}

/// Most points a sweep grid may have (the product of the counts).
pub const MAX_POINTS: usize = 1_000_000;

/// A sweep ready to run: the base document, the grid and the metric.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub file: String,
    pub base: toml::Value,
    pub name: String,
    pub params: Vec<Param>,
    pub metric: Metric,
}

impl Sweep {
    /// Read `file`; `params` and `metric` override the file's `[sweep]` section.
    pub fn load(file: &Path, params: &[String], metric: Option<&str>) -> Result<Sweep, SweepError> {
        let fname = file.display().to_string();
        let src = std::fs::read_to_string(file).map_err(|e| SweepError::Scenario {
            file: fname.clone(),
            why: e.to_string(),
        })?;
        Sweep::from_source(&fname, &src, params, metric)
    }

    /// As [`Sweep::load`], from the scenario's text; `file` names it in messages.
    pub fn from_source(
        file: &str,
        src: &str,
        params: &[String],
        metric: Option<&str>,
    ) -> Result<Sweep, SweepError> {
        let fname = file.to_string();
        let scen_err = |why: String| SweepError::Scenario {
            file: fname.clone(),
            why,
        };
        let sc = Scenario::parse(file, src).map_err(|e| scen_err(e.to_string()))?;
        let mut base: toml::Value = toml::from_str(src).map_err(|e| scen_err(e.to_string()))?;
        if let toml::Value::Table(t) = &mut base {
            t.remove("sweep");
        }
        let (spec_params, spec_metric) = match &sc.sweep {
            Some(s) => (s.params.clone(), Some(s.metric.clone())),
            None => (Vec::new(), None),
        };
        let params = if params.is_empty() {
            spec_params
        } else {
            params.to_vec()
        };
        if params.is_empty() {
            return Err(SweepError::NoParams {
                file: file.to_string(),
            });
        }
        let mut params = params
            .iter()
            .map(|p| Param::parse(p))
            .collect::<Result<Vec<_>, _>>()?;
        for p in &mut params {
            p.model_unit = model_unit(&sc, &p.path);
        }
        for (i, p) in params.iter().enumerate() {
            if params[..i].iter().any(|q| q.path == p.path) {
                return Err(SweepError::Param {
                    param: p.path.clone(),
                    why: "given twice; each parameter may appear once".into(),
                });
            }
        }
        // checked product: the grid size has a documented ceiling
        let mut points: usize = 1;
        for p in &params {
            points = points
                .checked_mul(p.n)
                .filter(|&n| n <= MAX_POINTS)
                .ok_or_else(|| SweepError::Param {
                    param: p.path.clone(),
                    why: format!(
                        "the grid would have more than {MAX_POINTS} points (the counts multiply: {})",
                        params.iter().map(|q| q.n.to_string()).collect::<Vec<_>>().join(" x ")
                    ),
                })?;
        }
        let metric = metric
            .map(str::to_string)
            .or(spec_metric)
            .unwrap_or_else(|| "r0_displacement".into());
        let metric = Metric::parse(&metric)?;
        let sweep = Sweep {
            file: fname.clone(),
            base,
            name: sc.name,
            params,
            metric,
        };
        // Every path must resolve, and the metric must apply: check the first point before
        // spending time on the grid.
        let first: Vec<f64> = sweep.params.iter().map(|p| p.value(0)).collect();
        let sc0 = sweep
            .scenario_at(&first)
            .map_err(|e| scen_err(e.to_string()))?;
        let why = match sweep.metric {
            Metric::HeadingRms if sc0.controller.is_none() => {
                Some("heading_rms_error needs a [controller]; the scenario has none".to_string())
            }
            Metric::LastWaypointTime
                if !sc0.controller.as_ref().is_some_and(|c| {
                    c.circle_waypoints.is_some()
                        || matches!(c.target, crate::scenario::TargetSpec::Waypoints { .. })
                }) =>
            {
                Some("last_waypoint_time needs waypoints: controller.target with kind = \"waypoints\", or controller.circle_waypoints".to_string())
            }
            Metric::MaxMomentumError
                if !matches!(sc0.platform, crate::scenario::PlatformSpec::Free { .. }) =>
            {
                Some("max_momentum_error needs platform.kind = \"free\"".to_string())
            }
            Metric::Displacement(i) if i >= sc0.robots.len() => Some(format!(
                "r{i}_displacement: the scenario has {} robot(s) (r0 .. r{})",
                sc0.robots.len(),
                sc0.robots.len().saturating_sub(1)
            )),
            _ => None,
        };
        if let Some(why) = why {
            return Err(SweepError::MetricDoesNotApply {
                metric: sweep.metric.name(),
                why,
            });
        }
        Ok(sweep)
    }

    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.params.iter().map(|p| p.n).product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Parameter values of grid point `k`.
    pub fn values(&self, k: usize) -> Vec<f64> {
        grid_values(&self.params, k)
    }

    /// The scenario with the parameters set to `values`.
    pub fn scenario_at(&self, values: &[f64]) -> Result<Scenario, NoValue> {
        let mut doc = self.base.clone();
        for (p, v) in self.params.iter().zip(values) {
            set_path(&mut doc, &p.path, *v)?;
        }
        let src = toml::to_string(&doc).map_err(|e| NoValue::Toml(e.to_string()))?;
        Ok(Scenario::parse(&self.file, &src)?)
    }

    fn run_point(&self, values: &[f64]) -> Result<f64, NoValue> {
        let sc = self.scenario_at(values)?;
        let setup = sc.setup_planned(&self.file, |_, _| {})?;
        let res = driver::run(
            &setup.system,
            setup.controller.clone(),
            &setup.options,
            |_| {},
        )?;
        // a run cut short has no value: its metric would describe part of the run
        if let Some(st) = &res.stopped {
            return Err(NoValue::Stopped {
                limit: st.limit.to_string(),
                t: st.t,
                message: st.message.clone(),
            });
        }
        self.metric.measure(&res, setup.system.robots.len())
    }

    /// Run every point in parallel; `done` is called once per finished point (any thread).
    pub fn run(&self, done: impl Fn() + Sync) -> SweepResult {
        let all: Vec<usize> = (0..self.len()).collect();
        self.result(self.run_points(&all, done))
    }

    /// Run the grid points `ks` (indices into the row-major grid) in parallel, in the order
    /// given; `done` is called once per finished point (any thread).
    pub fn run_points(&self, ks: &[usize], done: impl Fn() + Sync) -> Vec<Point> {
        ks.par_iter()
            .map(|&k| {
                let values = self.values(k);
                let metric = self.run_point(&values).map_err(|e| e.to_string());
                done();
                Point { values, metric }
            })
            .collect()
    }

    /// The parameters as `path=lo:hi:n`, in a form [`Param::parse`] reads back exactly.
    pub fn param_specs(&self) -> Vec<String> {
        self.params.iter().map(Param::spec).collect()
    }

    /// A result of this sweep's grid from its points (row-major, all of them).
    pub fn result(&self, points: Vec<Point>) -> SweepResult {
        SweepResult {
            name: self.name.clone(),
            params: self.params.clone(),
            metric: self.metric,
            points,
        }
    }
}

impl SweepResult {
    /// `sweep.csv`: one column per parameter (its path), the metric, and `status` (`ok` or the
    /// reason a point has no value; the metric is then empty).
    pub fn csv(&self) -> String {
        let mut s = csv_header(&self.params, self.metric);
        for pt in &self.points {
            s.push_str(&csv_row(pt));
        }
        s
    }

    /// Number of points without a value.
    pub fn failures(&self) -> usize {
        self.points.iter().filter(|p| p.metric.is_err()).count()
    }

    /// The point with the largest metric.
    pub fn best(&self) -> Option<&Point> {
        self.points
            .iter()
            .filter(|p| p.metric.is_ok())
            .max_by(|a, b| {
                let (a, b) = (
                    a.metric.as_ref().unwrap_or(&0.0),
                    b.metric.as_ref().unwrap_or(&0.0),
                );
                a.total_cmp(b)
            })
    }
}
