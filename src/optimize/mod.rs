//! `shoal optimize`: the best point of a scenario's keys for a metric, by argmin.
//!
//! The keys are any that `shoal sweep` takes (`robots.0.prescribed.COORD.cos.1`, ...), each within
//! its bounds `LO:HI`; the metric is any sweep metric (the run's) or a gait metric
//! ([`crate::gait::GAIT_METRICS`]: one cycle of the scenario's gait). Bounds are respected by
//! construction: the solvers work on unbounded `z`, and each key is
//! `lo + (hi - lo) (1 + sin z) / 2`. Nelder-Mead needs no gradient. L-BFGS takes only a gait
//! metric of a kinematic model (a smooth objective computed from the geometry, without a run);
//! when every key is a parameter of the robot's shape gaits (`offset`, `amplitude`, `phase`,
//! `cos.K`, `sin.K`) its gradient comes from the generated kernels (the reconstruction's
//! sensitivity, [`gait::metric_gradient`]); for other keys, from central differences. `restarts` multi-starts run in
//! parallel (rayon): the first from the centre of the box, the others from deterministic
//! pseudo-random points.
//!
//! Optimization sits at the top, beside [`crate::sweep`]: it evaluates scenarios as a sweep does.

mod figure;

pub use figure::convergence_figure;

use std::sync::Mutex;

use argmin::core::{CostFunction, Executor, Gradient, State, TerminationReason, TerminationStatus};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::neldermead::NelderMead;
use argmin::solver::quasinewton::LBFGS;
use rayon::prelude::*;

use crate::dynamics::driver;
use crate::gait::{self, GAIT_METRICS};
use crate::scenario::Scenario;
use crate::sweep::{set_path, Metric};

/// Why an optimization could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OptimizeError {
    #[error("{file}: {why}")]
    Scenario { file: String, why: String },
    #[error("--param `{param}`: {why} (the form is KEY=LO:HI)")]
    Param { param: String, why: String },
    #[error("--metric `{0}`: not a metric (sweep metrics: r<i>_displacement, platform_displacement, heading_rms_error, max_momentum_error, last_waypoint_time; gait metrics: net_x, net_y, net_theta, efficiency, path_length)")]
    Metric(String),
    #[error("{0}")]
    Method(String),
    #[error("the optimizer failed: {0}")]
    Solver(String),
    #[error("no start found a value; the first failure: {0}")]
    NoValue(String),
}

/// One key and its bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct Bound {
    pub path: String,
    pub lo: f64,
    pub hi: f64,
}

impl Bound {
    /// `KEY=LO:HI`.
    pub fn parse(s: &str) -> Result<Bound, OptimizeError> {
        let bad = |why: &str| OptimizeError::Param {
            param: s.to_string(),
            why: why.to_string(),
        };
        let (path, range) = s.split_once('=').ok_or_else(|| bad("no `=`"))?;
        let (lo, hi) = range.split_once(':').ok_or_else(|| bad("no `:`"))?;
        let num = |x: &str| {
            x.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(&format!("`{x}` is not a finite number")))
        };
        let (lo, hi) = (num(lo)?, num(hi)?);
        if hi <= lo || path.trim().is_empty() {
            return Err(bad("LO must be below HI, and KEY not empty"));
        }
        Ok(Bound {
            path: path.trim().to_string(),
            lo,
            hi,
        })
    }
    fn of(&self, z: f64) -> f64 {
        self.lo + (self.hi - self.lo) * (1.0 + z.sin()) / 2.0
    }
}

/// What is optimized.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Objective {
    /// A sweep metric of the run.
    Run(Metric),
    /// A gait metric of one cycle.
    Gait(&'static str),
}

impl Objective {
    pub fn parse(s: &str) -> Result<Objective, OptimizeError> {
        if let Some(m) = GAIT_METRICS.iter().find(|m| **m == s) {
            return Ok(Objective::Gait(m));
        }
        Metric::parse(s)
            .map(Objective::Run)
            .map_err(|_| OptimizeError::Metric(s.to_string()))
    }
    pub fn name(&self) -> String {
        match self {
            Objective::Run(m) => m.name(),
            Objective::Gait(m) => m.to_string(),
        }
    }
}

/// The solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    NelderMead,
    Lbfgs,
}

impl Method {
    pub fn parse(s: &str) -> Result<Method, OptimizeError> {
        match s {
            "nelder-mead" => Ok(Method::NelderMead),
            "lbfgs" => Ok(Method::Lbfgs),
            _ => Err(OptimizeError::Method(format!(
                "--method `{s}`: nelder-mead or lbfgs"
            ))),
        }
    }
    pub fn name(&self) -> &'static str {
        match self {
            Method::NelderMead => "nelder-mead",
            Method::Lbfgs => "lbfgs",
        }
    }
}

/// A scenario, the keys to vary and the objective.
#[derive(Debug, Clone)]
pub struct Problem {
    pub file: String,
    base: toml::Value,
    pub bounds: Vec<Bound>,
    pub objective: Objective,
    pub maximize: bool,
}

impl Problem {
    /// From a scenario's text; `file` names it in messages.
    pub fn from_source(
        file: &str,
        src: &str,
        params: &[String],
        metric: &str,
        maximize: bool,
    ) -> Result<Problem, OptimizeError> {
        let scen = |why: String| OptimizeError::Scenario {
            file: file.to_string(),
            why,
        };
        let base: toml::Value = toml::from_str(src).map_err(|e| scen(e.to_string()))?;
        if params.is_empty() {
            return Err(OptimizeError::Method(
                "give at least one --param KEY=LO:HI".into(),
            ));
        }
        let bounds = params
            .iter()
            .map(|p| Bound::parse(p))
            .collect::<Result<Vec<_>, _>>()?;
        let p = Problem {
            file: file.to_string(),
            base,
            bounds,
            objective: Objective::parse(metric)?,
            maximize,
        };
        // every key must name a number of the scenario: checked once, at the centre
        let centre: Vec<f64> = p.bounds.iter().map(|b| (b.lo + b.hi) / 2.0).collect();
        p.scenario_at(&centre).map_err(scen)?;
        Ok(p)
    }

    /// From a scenario file.
    pub fn load(
        file: &std::path::Path,
        params: &[String],
        metric: &str,
        maximize: bool,
    ) -> Result<Problem, OptimizeError> {
        let name = file.display().to_string();
        let src = std::fs::read_to_string(file).map_err(|e| OptimizeError::Scenario {
            file: name.clone(),
            why: e.to_string(),
        })?;
        Problem::from_source(&name, &src, params, metric, maximize)
    }

    /// The scenario at the keys' values `x`.
    pub fn scenario_at(&self, x: &[f64]) -> Result<Scenario, String> {
        let mut doc = self.base.clone();
        for (b, v) in self.bounds.iter().zip(x) {
            set_path(&mut doc, &b.path, *v).map_err(|e| e.to_string())?;
        }
        let src = toml::to_string(&doc).map_err(|e| e.to_string())?;
        Scenario::parse(&self.file, &src).map_err(|e| e.to_string())
    }

    /// The metric at `x` (as measured, not negated).
    pub fn value(&self, x: &[f64]) -> Result<f64, String> {
        let sc = self.scenario_at(x)?;
        match self.objective {
            Objective::Gait(m) => {
                let mut setup = sc.setup(&self.file).map_err(|e| e.to_string())?;
                let (rep, _) = gait::evaluate(&self.file, &mut setup, false, |_| {})
                    .map_err(|e| e.to_string())?;
                rep.cycle
                    .metric(m)
                    .ok_or_else(|| format!("no gait metric `{m}`"))
            }
            Objective::Run(metric) => {
                let setup = sc
                    .setup_planned(&self.file, |_, _| {})
                    .map_err(|e| e.to_string())?;
                let res = driver::run(
                    &setup.system,
                    setup.controller.clone(),
                    &setup.options,
                    |_| {},
                )
                .map_err(|e| e.to_string())?;
                if let Some(st) = &res.stopped {
                    return Err(format!("the run stopped at t = {}: {}", st.t, st.message));
                }
                metric
                    .measure(&res, setup.system.robots.len())
                    .map_err(|e| e.to_string())
            }
        }
    }

    /// A smooth objective computed without a run: L-BFGS may take its differences.
    fn geometric(&self) -> bool {
        if !matches!(self.objective, Objective::Gait(_)) {
            return false;
        }
        let centre: Vec<f64> = self.bounds.iter().map(|b| (b.lo + b.hi) / 2.0).collect();
        self.scenario_at(&centre)
            .ok()
            .and_then(|sc| sc.setup(&self.file).ok())
            .and_then(|s| gait::gait_of_setup(&self.file, &s).ok())
            .is_some_and(|(g, _)| !g.mixed())
    }

    /// Each key as a parameter of robot 0's shape gaits (`robots.0.prescribed.<shape
    /// coordinate>.offset | amplitude | phase | cos.K | sin.K`), if all of them are: then a gait
    /// metric's gradient comes from the generated kernels ([`gait::metric_gradient`]).
    fn gait_keys(&self) -> Option<Vec<(usize, gait::GaitParam)>> {
        let centre: Vec<f64> = self.bounds.iter().map(|b| (b.lo + b.hi) / 2.0).collect();
        let setup = self.scenario_at(&centre).ok()?.setup(&self.file).ok()?;
        let (g, _) = gait::gait_of_setup(&self.file, &setup).ok()?;
        let names = g.shape_names();
        self.bounds
            .iter()
            .map(|b| {
                let rest = b.path.strip_prefix("robots.0.prescribed.")?;
                let (coord, tail) = rest.split_once('.')?;
                let c = names.iter().position(|n| *n == coord)?;
                Some((c, gait::GaitParam::parse(tail)?))
            })
            .collect()
    }

    /// The metric and its gradient by the keys at `x`, from the generated kernels.
    fn value_and_gradient(
        &self,
        x: &[f64],
        keys: &[(usize, gait::GaitParam)],
    ) -> Result<(f64, Vec<f64>), String> {
        let Objective::Gait(m) = self.objective else {
            return Err("not a gait metric".into());
        };
        let setup = self
            .scenario_at(x)?
            .setup(&self.file)
            .map_err(|e| e.to_string())?;
        let (g, path) = gait::gait_of_setup(&self.file, &setup).map_err(|e| e.to_string())?;
        gait::metric_gradient(&g, &path, keys, m).map_err(|e| e.to_string())
    }

    fn x_of(&self, z: &[f64]) -> Vec<f64> {
        self.bounds.iter().zip(z).map(|(b, z)| b.of(*z)).collect()
    }
}

/// One start's result.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Run {
    pub start: Vec<f64>,
    pub point: Vec<f64>,
    pub value: f64,
    pub iterations: u64,
    pub evaluations: u64,
    pub converged: bool,
    /// The best value found after each evaluation (the convergence figure's curve).
    pub history: Vec<f64>,
}

/// The optimum over all starts.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Optimum {
    pub metric: String,
    pub maximize: bool,
    pub method: Method,
    pub keys: Vec<String>,
    pub runs: Vec<Run>,
    /// Index of the best run.
    pub best: usize,
}

/// The cost argmin minimizes, with the evaluations' log.
struct Cost<'a, F: Fn() + Sync> {
    problem: &'a Problem,
    /// The keys as gait parameters, when the gradient comes from the kernels.
    keys: Option<&'a [(usize, gait::GaitParam)]>,
    log: &'a Mutex<(Vec<f64>, Option<String>)>,
    done: &'a F,
}

impl<F: Fn() + Sync> Cost<'_, F> {
    fn eval(&self, z: &[f64]) -> f64 {
        let x = self.problem.x_of(z);
        let v = self.problem.value(&x);
        (self.done)();
        let mut log = self.log.lock().expect("no panic holds it");
        match v {
            Ok(v) if v.is_finite() => {
                let best = log.0.last().copied();
                let better = match best {
                    None => v,
                    Some(b) if self.problem.maximize => b.max(v),
                    Some(b) => b.min(v),
                };
                log.0.push(better);
                if self.problem.maximize {
                    -v
                } else {
                    v
                }
            }
            other => {
                if log.1.is_none() {
                    log.1 = Some(match other {
                        Err(e) => e,
                        Ok(v) => format!("the metric is {v}"),
                    });
                }
                // Nelder-Mead treats a point without a value as the worst
                if let Some(b) = log.0.last().copied() {
                    log.0.push(b);
                }
                f64::INFINITY
            }
        }
    }
}

impl<F: Fn() + Sync> CostFunction for Cost<'_, F> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, z: &Self::Param) -> Result<f64, argmin::core::Error> {
        Ok(self.eval(z))
    }
}

/// Step of the central differences of L-BFGS's gradient in `z` (the objective's own error,
/// about 1e-15 relative for a kinematic cycle, gives a gradient error near 1e-15 / h = 1e-9).
const GRADIENT_STEP: f64 = 1e-6;

impl<F: Fn() + Sync> Gradient for Cost<'_, F> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, z: &Self::Param) -> Result<Vec<f64>, argmin::core::Error> {
        if let Some(keys) = self.keys {
            // d cost / d z = d metric / d x * dx/dz, dx/dz = (hi - lo) cos z / 2
            let x = self.problem.x_of(z);
            let (_, gx) = self
                .problem
                .value_and_gradient(&x, keys)
                .map_err(argmin::core::Error::msg)?;
            (self.done)();
            let sign = if self.problem.maximize { -1.0 } else { 1.0 };
            return Ok(self
                .problem
                .bounds
                .iter()
                .zip(z)
                .zip(gx)
                .map(|((b, z), g)| sign * g * (b.hi - b.lo) * z.cos() / 2.0)
                .collect());
        }
        let mut g = vec![0.0; z.len()];
        for i in 0..z.len() {
            let (mut a, mut b) = (z.clone(), z.clone());
            a[i] += GRADIENT_STEP;
            b[i] -= GRADIENT_STEP;
            let (fa, fb) = (self.eval(&a), self.eval(&b));
            if !(fa.is_finite() && fb.is_finite()) {
                return Err(argmin::core::Error::msg("no value beside the point"));
            }
            g[i] = (fa - fb) / (2.0 * GRADIENT_STEP);
        }
        Ok(g)
    }
}

/// Default iteration limit of each start.
pub const MAX_ITERATIONS: u64 = 200;

/// Optimize from `restarts` starts (at least one) with at most `max_iters` iterations each.
/// `done` is called after every evaluation (from any thread).
pub fn optimize(
    problem: &Problem,
    method: Method,
    restarts: usize,
    max_iters: u64,
    done: impl Fn() + Sync,
) -> Result<Optimum, OptimizeError> {
    if method == Method::Lbfgs && !problem.geometric() {
        return Err(OptimizeError::Method(
            "--method lbfgs takes a gait metric of a kinematic model (a smooth objective from the geometry, without a run); use nelder-mead".into(),
        ));
    }
    let n = problem.bounds.len();
    let mut seed = 0x5eed_u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64) / ((1u64 << 53) as f64)
    };
    let starts: Vec<Vec<f64>> = (0..restarts.max(1))
        .map(|k| {
            (0..n)
                .map(|_| if k == 0 { 0.0 } else { (rnd() - 0.5) * 3.0 })
                .collect()
        })
        .collect();
    let results: Vec<Result<Run, String>> = starts
        .par_iter()
        .map(|z0| run_one(problem, method, z0, max_iters, &done))
        .collect();
    let mut runs = Vec::new();
    let mut first_err = None;
    for r in results {
        match r {
            Ok(r) => runs.push(r),
            Err(e) => {
                first_err.get_or_insert(e);
            }
        }
    }
    let best = (0..runs.len())
        .filter(|&i| runs[i].value.is_finite())
        .max_by(|&a, &b| {
            let (va, vb) = (runs[a].value, runs[b].value);
            if problem.maximize {
                va.total_cmp(&vb)
            } else {
                vb.total_cmp(&va)
            }
        })
        .ok_or_else(|| OptimizeError::NoValue(first_err.clone().unwrap_or_default()))?;
    Ok(Optimum {
        metric: problem.objective.name(),
        maximize: problem.maximize,
        method,
        keys: problem.bounds.iter().map(|b| b.path.clone()).collect(),
        runs,
        best,
    })
}

fn run_one(
    problem: &Problem,
    method: Method,
    z0: &[f64],
    max_iters: u64,
    done: &(impl Fn() + Sync),
) -> Result<Run, String> {
    let log = Mutex::new((Vec::new(), None));
    let keys = match method {
        Method::Lbfgs => problem.gait_keys(),
        Method::NelderMead => None,
    };
    let cost = Cost {
        problem,
        keys: keys.as_deref(),
        log: &log,
        done,
    };
    let e = |e: argmin::core::Error| e.to_string();
    let (z, iterations, status) = match method {
        Method::NelderMead => {
            let mut simplex = vec![z0.to_vec()];
            for i in 0..z0.len() {
                let mut v = z0.to_vec();
                v[i] += 0.3;
                simplex.push(v);
            }
            let solver = NelderMead::new(simplex)
                .with_sd_tolerance(1e-10)
                .map_err(e)?;
            let res = Executor::new(cost, solver)
                .configure(|s| s.max_iters(max_iters))
                .run()
                .map_err(e)?;
            let st = res.state();
            (
                st.get_best_param().cloned().unwrap_or_else(|| z0.to_vec()),
                st.get_iter(),
                st.get_termination_status().clone(),
            )
        }
        Method::Lbfgs => {
            let solver = LBFGS::new(MoreThuenteLineSearch::new(), 7)
                .with_tolerance_grad(1e-8)
                .map_err(e)?;
            let res = Executor::new(cost, solver)
                .configure(|s| s.param(z0.to_vec()).max_iters(max_iters))
                .run()
                .map_err(e)?;
            let st = res.state();
            (
                st.get_best_param().cloned().unwrap_or_else(|| z0.to_vec()),
                st.get_iter(),
                st.get_termination_status().clone(),
            )
        }
    };
    let (history, failure) = log.into_inner().expect("no panic holds it");
    let point = problem.x_of(&z);
    // the value reported is what a fresh evaluation at the point gives
    let value = problem
        .value(&point)
        .map_err(|e| failure.clone().unwrap_or(e))?;
    let converged = matches!(
        status,
        TerminationStatus::Terminated(TerminationReason::SolverConverged)
    );
    Ok(Run {
        start: problem.x_of(z0),
        point,
        value,
        iterations,
        evaluations: history.len() as u64,
        converged,
        history,
    })
}

impl Optimum {
    /// `optimum.json`.
    pub fn json(&self) -> serde_json::Value {
        use serde_json::{json, Map, Value};
        let table = |x: &[f64]| {
            let mut m = Map::new();
            for (k, v) in self.keys.iter().zip(x) {
                m.insert(k.clone(), json!(v));
            }
            Value::Object(m)
        };
        let b = &self.runs[self.best];
        json!({
            "metric": self.metric,
            "maximize": self.maximize,
            "method": self.method.name(),
            "point": table(&b.point),
            "value": b.value,
            "iterations": b.iterations,
            "evaluations": self.runs.iter().map(|r| r.evaluations).sum::<u64>(),
            "converged": b.converged,
            "restarts": self.runs.iter().map(|r| json!({
                "start": table(&r.start),
                "point": table(&r.point),
                "value": r.value,
                "iterations": r.iterations,
                "evaluations": r.evaluations,
                "converged": r.converged,
            })).collect::<Vec<_>>(),
        })
    }
}
