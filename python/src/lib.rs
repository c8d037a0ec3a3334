//! `shoal._shoal`: the native module under the Python package `shoal`.
//!
//! A thin layer over the shoal library: every function parses its arguments, calls one library
//! function and converts the result. The Python classes (`Scenario`, `Result`) live in
//! `shoal/__init__.py` and hold no more than these functions return. Long work (a run, a sweep,
//! a kernel over many points) releases the GIL; a run checks for Ctrl-C every
//! `SIGNAL_CHECK` of wall time.

use std::collections::HashMap;
use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use numpy::{ndarray::Array2, IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use shoal::{Scenario, ScenarioError as ScErr};

create_exception!(
    _shoal,
    ScenarioError,
    PyValueError,
    "A scenario that cannot be read or set up. Attributes: message, file, line, column, key (None where they do not apply)."
);
create_exception!(
    _shoal,
    SweepError,
    PyValueError,
    "A sweep that cannot start (parameters, metric, grid size)."
);
create_exception!(
    _shoal,
    SimulationError,
    PyRuntimeError,
    "A run that had to stop (integration failure, singular chart). Attribute: t (None if unknown)."
);
create_exception!(
    _shoal,
    KernelError,
    PyValueError,
    "A kernel call with an unknown model or kernel, or inputs of the wrong shape."
);

/// How often a run looks for a pending Ctrl-C.
const SIGNAL_CHECK: Duration = Duration::from_millis(50);

fn scenario_err(py: Python<'_>, e: &ScErr) -> PyErr {
    let err = ScenarioError::new_err(e.to_string());
    let (file, line, column, key, message): (
        &str,
        Option<usize>,
        Option<usize>,
        Option<&str>,
        String,
    ) = match e {
        ScErr::Io { path, source } => (path, None, None, None, source.to_string()),
        ScErr::Parse {
            path,
            line,
            column,
            message,
        } => (path, Some(*line), Some(*column), None, message.clone()),
        ScErr::Invalid { path, message } => (path, None, None, None, message.clone()),
        ScErr::InvalidAt {
            path,
            line,
            column,
            key,
            message,
        } => (path, Some(*line), Some(*column), Some(key), message.clone()),
        other => ("", None, None, None, other.to_string()),
    };
    let v = err.value(py);
    let _ = v.setattr("file", file);
    let _ = v.setattr("line", line);
    let _ = v.setattr("column", column);
    let _ = v.setattr("key", key);
    let _ = v.setattr("message", message);
    err
}

fn parse(py: Python<'_>, label: &str, text: &str) -> PyResult<Scenario> {
    Scenario::parse(label, text).map_err(|e| scenario_err(py, &e))
}

/// Check a scenario; returns its name and description.
#[pyfunction]
fn scenario_check(py: Python<'_>, label: &str, text: &str) -> PyResult<(String, String)> {
    let sc = parse(py, label, text)?;
    sc.setup(label).map_err(|e| scenario_err(py, &e))?;
    Ok((sc.name, sc.description))
}

/// The scenario's text with dotted keys set (`robots.1.joint.phase`, as `shoal sweep`); the
/// result is checked as a scenario.
#[pyfunction]
fn scenario_with_values(
    py: Python<'_>,
    label: &str,
    text: &str,
    values: HashMap<String, f64>,
) -> PyResult<String> {
    let mut doc: toml::Value =
        toml::from_str(text).map_err(|e| ScenarioError::new_err(format!("{label}: {e}")))?;
    let mut keys: Vec<_> = values.into_iter().collect();
    keys.sort_by(|a, b| a.0.cmp(&b.0));
    let keys_set = keys.clone();
    for (k, v) in keys {
        shoal::sweep::set_path(&mut doc, &k, v)
            .map_err(|e| ScenarioError::new_err(format!("{label}: {e}")))?;
    }
    let out = toml::to_string(&doc).map_err(|e| ScenarioError::new_err(e.to_string()))?;
    // errors name the values set: their line numbers are those of the rewritten text
    let set: Vec<String> = keys_set.iter().map(|(k, v)| format!("{k} = {v}")).collect();
    let at = format!("{label} (with {})", set.join(", "));
    let sc = parse(py, &at, &out)?;
    sc.setup(&at).map_err(|e| scenario_err(py, &e))?;
    Ok(out)
}

type RunOut<'py> = (
    Bound<'py, PyArray1<f64>>,
    Vec<String>,
    Bound<'py, PyArray2<f64>>,
    String,
);

/// Run a scenario: `(t, columns, array, summary.json text)`. The GIL is released during the
/// run; Ctrl-C raises KeyboardInterrupt.
#[pyfunction]
fn run<'py>(py: Python<'py>, label: &str, text: &str) -> PyResult<RunOut<'py>> {
    let sc = parse(py, label, text)?;
    // a planned start (`controller.start = "plan"`) is planned here, before the run
    let setup = sc
        .setup_planned(label, |_, _| {})
        .map_err(|e| scenario_err(py, &e))?;
    let mut interrupt: Option<PyErr> = None;
    let res = py.detach(|| {
        let mut last = Instant::now();
        shoal::run_with(
            &setup.system,
            setup.controller.clone(),
            &setup.options,
            |_| {
                if last.elapsed() < SIGNAL_CHECK {
                    return ControlFlow::Continue(());
                }
                last = Instant::now();
                match Python::attach(|py| py.check_signals()) {
                    Ok(()) => ControlFlow::Continue(()),
                    Err(e) => {
                        interrupt = Some(e);
                        ControlFlow::Break(())
                    }
                }
            },
        )
    });
    let res = match res {
        Ok(r) => r,
        Err(e) => {
            if let Some(i) = interrupt {
                return Err(i);
            }
            let t = e.t();
            let err = SimulationError::new_err(format!("{label}: {e}"));
            let _ = err.value(py).setattr("t", t);
            return Err(err);
        }
    };
    let summary = shoal::output::run_summary(&sc.name, &setup, &res, &[]);
    let controlled = res.samples.first().is_some_and(|s| s.command.is_some());
    let columns = shoal::output::columns(&res, controlled);
    let rows = shoal::output::rows(&res);
    let t: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let (n, m) = (rows.len(), columns.len());
    let flat: Vec<f64> = rows.into_iter().flatten().collect();
    let array =
        Array2::from_shape_vec((n, m), flat).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok((
        t.into_pyarray(py),
        columns,
        array.into_pyarray(py),
        summary.to_string(),
    ))
}

/// The generated models' descriptors, as JSON.
#[pyfunction]
fn models_json() -> String {
    let ms: Vec<serde_json::Value> = shoal::model::all()
        .iter()
        .map(|m| {
            let d = m.descriptor();
            let q = |v: &[shoal::model::Quantity]| -> serde_json::Value {
                v.iter()
                    .map(|q| serde_json::json!({"name": q.name, "unit": q.unit, "doc": q.doc}))
                    .collect()
            };
            serde_json::json!({
                "name": d.name,
                "doc": d.doc,
                "source": d.source,
                "coordinates": q(d.coordinates),
                "velocities": q(d.velocities),
                "chart": d.chart,
                "parameters": d.params.iter().map(|p| serde_json::json!({
                    "name": p.name, "unit": p.unit, "doc": p.doc, "typical": p.typical
                })).collect::<Vec<_>>(),
                "inputs": q(d.inputs),
                "kernels": d.kernels.iter().map(|k| serde_json::json!({
                    "name": k.name, "kind": k.kind, "doc": k.doc, "ops": k.ops,
                    "inputs": k.inputs, "outputs": k.outputs
                })).collect::<Vec<_>>(),
                "shorthand": d.shorthand.map(|sh| {
                    let n = |ix: &[usize]| ix.iter().map(|&i| d.params[i].name).collect::<Vec<_>>();
                    serde_json::json!({"head": n(&sh.head), "tail": n(&sh.tail), "spring": n(&sh.spring)})
                }),
                "modes": d.modes.iter().map(|md| serde_json::json!({
                    "prescribed": md.coordinates.iter().chain(md.bordered).map(|&i| d.coordinates[i].name).collect::<Vec<_>>(),
                })).collect::<Vec<_>>(),
                "geometry": d.geometry.map(|g| serde_json::json!({
                    "shape": g.shape.iter().map(|&i| d.coordinates[i].name).collect::<Vec<_>>(),
                    "frame": {"position": [g.frame[0], g.frame[1]], "heading": g.frame[2]},
                    "mixed": g.gamma.is_some(),
                })),
            })
        })
        .collect();
    serde_json::Value::Array(ms).to_string()
}

/// Call a generated kernel at many points: `inputs[i]` is the kernel's input `i` (length n or
/// 1); returns one array per output. The GIL is released while it computes.
#[pyfunction]
fn call_kernel<'py>(
    py: Python<'py>,
    model: &str,
    kernel: &str,
    params: Vec<f64>,
    inputs: Vec<PyReadonlyArray1<'py, f64>>,
) -> PyResult<Vec<Bound<'py, PyArray1<f64>>>> {
    let m = shoal::model::model_named(model).map_err(|e| KernelError::new_err(e.to_string()))?;
    let cols: Vec<&[f64]> = inputs
        .iter()
        .map(|a| a.as_slice())
        .collect::<Result<_, _>>()
        .map_err(|e| KernelError::new_err(e.to_string()))?;
    let outs = py
        .detach(|| shoal::model::call_kernel(m, kernel, &params, &cols))
        .map_err(|e| KernelError::new_err(e.to_string()))?;
    Ok(outs.into_iter().map(|v| v.into_pyarray(py)).collect())
}

type SweepOut<'py> = (
    Vec<String>,
    Vec<usize>,
    Bound<'py, PyArray2<f64>>,
    String,
    Bound<'py, PyArray1<f64>>,
    Vec<String>,
);

/// Run a sweep: `(parameter paths, grid shape, values [points x params], metric name, metric values (NaN
/// where a point has none), status per point ("ok" or why))`.
#[pyfunction]
#[pyo3(signature = (label, text, params, metric=None, threads=None))]
fn sweep<'py>(
    py: Python<'py>,
    label: &str,
    text: &str,
    params: Vec<String>,
    metric: Option<String>,
    threads: Option<usize>,
) -> PyResult<SweepOut<'py>> {
    let sw = shoal::Sweep::from_source(label, text, &params, metric.as_deref())
        .map_err(|e| SweepError::new_err(e.to_string()))?;
    let pool = {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(n) = threads {
            if n == 0 {
                return Err(SweepError::new_err("threads must be at least 1"));
            }
            b = b.num_threads(n);
        }
        b.build().map_err(|e| SweepError::new_err(e.to_string()))?
    };
    let res = py.detach(|| pool.install(|| sw.run(|| {})));
    let paths: Vec<String> = res.params.iter().map(|p| p.path.clone()).collect();
    let (n, m) = (res.points.len(), paths.len());
    let flat: Vec<f64> = res.points.iter().flat_map(|p| p.values.clone()).collect();
    let values =
        Array2::from_shape_vec((n, m), flat).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let metric_values: Vec<f64> = res
        .points
        .iter()
        .map(|p| *p.metric.as_ref().unwrap_or(&f64::NAN))
        .collect();
    let status: Vec<String> = res
        .points
        .iter()
        .map(|p| match &p.metric {
            Ok(_) => "ok".to_string(),
            Err(why) => why.clone(),
        })
        .collect();
    let shape = res.params.iter().map(|p| p.n).collect();
    Ok((
        paths,
        shape,
        values.into_pyarray(py),
        res.metric.name(),
        metric_values.into_pyarray(py),
        status,
    ))
}

/// Run shard `index` of `count` of a sweep into `out` (`part-I.csv`, `part-I.json`), as
/// `shoal sweep FILE --shard I/N --out DIR`; returns the CSV's path.
#[pyfunction]
#[pyo3(signature = (label, text, params, metric, index, count, out, threads=None))]
#[allow(clippy::too_many_arguments)]
fn sweep_shard(
    py: Python<'_>,
    label: &str,
    text: &str,
    params: Vec<String>,
    metric: Option<String>,
    index: usize,
    count: usize,
    out: std::path::PathBuf,
    threads: Option<usize>,
) -> PyResult<String> {
    use shoal::sweep::shard;
    let sh = shard::Shard::parse(&format!("{index}/{count}"))
        .map_err(|e| SweepError::new_err(e.to_string()))?;
    let sw = shoal::Sweep::from_source(label, text, &params, metric.as_deref())
        .map_err(|e| SweepError::new_err(e.to_string()))?;
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        b = b.num_threads(n.max(1));
    }
    let pool = b.build().map_err(|e| SweepError::new_err(e.to_string()))?;
    py.detach(|| {
        let ks = sh.points(sw.len());
        let points = pool.install(|| sw.run_points(&ks, || {}));
        shard::write_part(&out, &sw, sh, &ks, &points)
    })
    .map(|p| p.display().to_string())
    .map_err(|e| SweepError::new_err(e.to_string()))
}

/// Merge the shards in `dir` into `sweep.csv` and the heatmap, as `shoal sweep merge DIR`;
/// returns the number of points.
#[pyfunction]
#[pyo3(signature = (dir, figures=true))]
fn sweep_merge(py: Python<'_>, dir: std::path::PathBuf, figures: bool) -> PyResult<usize> {
    py.detach(|| {
        let merged = shoal::sweep::shard::merge(&dir).map_err(|e| e.to_string())?;
        let mut out =
            shoal::fs::OutDir::open(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        shoal::sweep::figure::sweep_files(&merged.result, &merged.csv, &mut out, figures)
            .map_err(|e| e.to_string())?;
        Ok::<usize, String>(merged.result.points.len())
    })
    .map_err(SweepError::new_err)
}

create_exception!(
    _shoal,
    GeometryError,
    PyValueError,
    "A geometry, gait or optimization that cannot be evaluated (no [geometry], a shape off the model, a singular gait)."
);

/// A model's parameters: typical values with `params` (by name) overriding.
fn params_of(
    model: &'static dyn shoal::Model,
    params: &HashMap<String, f64>,
) -> PyResult<Vec<f64>> {
    let d = model.descriptor();
    let mut p = d.typical();
    for (k, v) in params {
        let i = d.param(k).ok_or_else(|| {
            GeometryError::new_err(format!("model `{}` has no parameter `{k}`", d.name))
        })?;
        p[i] = *v;
    }
    Ok(p)
}

/// The fields at one shape, as the JSON of `shoal geometry MODEL --at ...`.
#[pyfunction]
fn geometry_at(model: &str, shape: Vec<f64>, params: HashMap<String, f64>) -> PyResult<String> {
    let m = shoal::model::model_named(model).map_err(|e| GeometryError::new_err(e.to_string()))?;
    let g = shoal::geometry::Geometry::new(m, &params_of(m, &params)?)
        .map_err(|e| GeometryError::new_err(e.to_string()))?;
    let f = g
        .at(&shape)
        .map_err(|e| GeometryError::new_err(e.to_string()))?;
    Ok(g.json(&f).to_string())
}

type GridOut<'py> = (Vec<String>, Vec<String>, Bound<'py, PyArray2<f64>>);

/// The fields over a grid: `(shape names, CSV header, values [points x columns])`, empty cells
/// (the singular set) as NaN.
#[pyfunction]
fn geometry_grid<'py>(
    py: Python<'py>,
    model: &str,
    axes: Vec<(f64, f64, usize)>,
    params: HashMap<String, f64>,
) -> PyResult<GridOut<'py>> {
    let m = shoal::model::model_named(model).map_err(|e| GeometryError::new_err(e.to_string()))?;
    let g = shoal::geometry::Geometry::new(m, &params_of(m, &params)?)
        .map_err(|e| GeometryError::new_err(e.to_string()))?;
    let axes: Vec<shoal::geometry::Axis> = axes
        .into_iter()
        .map(|(lo, hi, n)| shoal::geometry::Axis { lo, hi, n })
        .collect();
    let grid = py
        .detach(|| shoal::geometry::Grid::new(&g, &axes))
        .map_err(|e| GeometryError::new_err(e.to_string()))?;
    let header = grid.header.clone();
    let a = Array2::from_shape_vec((grid.len(), header.len()), grid.values)
        .map_err(|e| GeometryError::new_err(e.to_string()))?;
    let names = grid.names.iter().map(|s| s.to_string()).collect();
    Ok((names, header, a.into_pyarray(py)))
}

/// One cycle of a scenario's gait, as `gait.json`.
#[pyfunction]
fn gait(py: Python<'_>, label: &str, text: &str) -> PyResult<String> {
    let sc = parse(py, label, text)?;
    let mut setup = sc.setup(label).map_err(|e| scenario_err(py, &e))?;
    let (report, _) = py
        .detach(|| shoal::gait::evaluate(label, &mut setup, true, |_| {}))
        .map_err(|e| GeometryError::new_err(e.to_string()))?;
    Ok(report.json().to_string())
}

/// `shoal optimize` on a scenario's text, as `optimum.json`.
#[pyfunction]
#[pyo3(signature = (label, text, params, metric, maximize=false, restarts=1, method="nelder-mead", max_iters=200))]
#[allow(clippy::too_many_arguments)]
fn optimize(
    py: Python<'_>,
    label: &str,
    text: &str,
    params: Vec<String>,
    metric: &str,
    maximize: bool,
    restarts: usize,
    method: &str,
    max_iters: u64,
) -> PyResult<String> {
    use shoal::optimize::{Method, Problem};
    let err = |e: shoal::optimize::OptimizeError| GeometryError::new_err(e.to_string());
    let p = Problem::from_source(label, text, &params, metric, maximize).map_err(err)?;
    let method = Method::parse(method).map_err(err)?;
    let opt = py
        .detach(|| shoal::optimize::optimize(&p, method, restarts.clamp(1, 256), max_iters, || {}))
        .map_err(err)?;
    Ok(opt.json().to_string())
}

#[pymodule]
fn _shoal(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("SweepError", py.get_type::<SweepError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    m.add("KernelError", py.get_type::<KernelError>())?;
    m.add("GeometryError", py.get_type::<GeometryError>())?;
    m.add_function(wrap_pyfunction!(scenario_check, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_with_values, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(models_json, m)?)?;
    m.add_function(wrap_pyfunction!(call_kernel, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_shard, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_merge, m)?)?;
    m.add_function(wrap_pyfunction!(geometry_at, m)?)?;
    m.add_function(wrap_pyfunction!(geometry_grid, m)?)?;
    m.add_function(wrap_pyfunction!(gait, m)?)?;
    m.add_function(wrap_pyfunction!(optimize, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
