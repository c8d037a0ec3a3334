//! Result files: `trajectory.csv` and `summary.json`.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::{json, Map, Value};

use crate::dynamics::driver::RunResult;

/// CSV header names of a run.
pub fn columns(res: &RunResult, controlled: bool) -> Vec<String> {
    let mut c = vec!["t".to_string()];
    c.extend(res.names.iter().cloned());
    if controlled {
        c.extend(["u_x", "u_y", "theta_des"].iter().map(|s| s.to_string()));
        // mixed schools: the joint accelerations the controller set, then its authority
        if !res.inputs.is_empty() {
            c.extend(res.inputs.iter().cloned());
            c.push("authority".to_string());
        }
    }
    c
}

/// The rows of a run, one per sample, in column order.
pub fn rows(res: &RunResult) -> Vec<Vec<f64>> {
    res.samples
        .iter()
        .map(|s| {
            let mut r = vec![s.t];
            r.extend_from_slice(&s.y);
            if let Some(c) = &s.command {
                r.extend_from_slice(&[c.accel[0], c.accel[1], c.theta_des]);
                if !res.inputs.is_empty() {
                    r.extend_from_slice(&c.joint[..res.inputs.len()]);
                    r.push(c.authority);
                }
            }
            r
        })
        .collect()
}

/// `trajectory.csv` text. Numbers use Rust's shortest round-trip formatting, so the same run
/// gives the same bytes.
pub fn trajectory_csv(res: &RunResult) -> String {
    let controlled = res.samples.first().is_some_and(|s| s.command.is_some());
    let mut out = columns(res, controlled).join(",");
    out.push('\n');
    for r in rows(res) {
        let line: Vec<String> = r.iter().map(|v| format!("{v}")).collect();
        let _ = writeln!(out, "{}", line.join(","));
    }
    out
}

fn opt(v: Option<f64>) -> Value {
    v.map(Value::from).unwrap_or(Value::Null)
}

/// `summary.json`: the run's final values, diagnostics and statistics; `complete` (false
/// when a budget stopped the run, with `stopped` saying why, when and where); `notes` and
/// `warnings` when there are any. The one writer of a summary: `shoal run`, `shoal paper`, the
/// Python bindings and [`write()`] all go through it.
pub fn summary(name: &str, res: &RunResult, notes: &[String], warnings: &[String]) -> Value {
    let controlled = res.samples.first().is_some_and(|s| s.command.is_some());
    let cols = columns(res, controlled);
    let mut fin = Map::new();
    if let Some(last) = rows(res).last() {
        for (c, v) in cols.iter().zip(last) {
            fin.insert(c.clone(), json!(v));
        }
    }
    let d = &res.diagnostics;
    let reached = match &d.waypoints_reached {
        None => Value::Null,
        Some(v) => Value::Array(v.iter().map(|x| opt(*x)).collect()),
    };
    let mut s = json!({
        "name": name,
        "final": Value::Object(fin),
        "diagnostics": {
            "max_momentum_error": opt(d.max_momentum_error),
            "max_energy_drift_rel": opt(d.max_energy_drift_rel),
            "max_constraint_residual": d.max_constraint_residual,
            "heading_rms_error": opt(d.heading_rms_error),
            "heading_max_error": opt(d.heading_max_error),
            "waypoints_reached": reached,
            "max_platform_speed": d.max_platform_speed,
            "max_platform_excursion": d.max_platform_excursion,
            "max_platform_acceleration": d.max_platform_acceleration,
            "max_platform_offset_x": d.max_platform_offset[0],
            "max_platform_offset_y": d.max_platform_offset[1],
            "saturated_seconds": opt(d.saturated_seconds),
            "peak_demand": opt(d.peak_demand),
        },
        "stats": {
            "method": res.method.name(),
            "steps": res.stats.steps,
            "rejected_steps": res.stats.rejected_steps,
            "rhs_evaluations": res.stats.rhs_evaluations,
            "wall_seconds": res.wall_seconds,
        }
    });
    s["complete"] = json!(res.stopped.is_none());
    if let Some(st) = &res.stopped {
        let state: Map<String, Value> = st
            .state
            .iter()
            .map(|(n, v)| (n.clone(), json!(v)))
            .collect();
        s["stopped"] = json!({
            "limit": st.limit,
            "message": st.message,
            "t": st.t,
            "state": Value::Object(state),
        });
    }
    if !notes.is_empty() {
        s["notes"] = json!(notes);
    }
    if !warnings.is_empty() {
        s["warnings"] = json!(warnings);
    }
    s
}

/// `summary.json` of a run of `setup`, as `shoal run` writes it: the setup's and the run's
/// notes, then `extra_notes` (the CLI's, about skipped figures); the setup's warnings, then every
/// `[checks]` threshold the run exceeded.
pub fn run_summary(
    name: &str,
    setup: &crate::scenario::Setup,
    res: &RunResult,
    extra_notes: &[String],
) -> Value {
    let mut notes = setup.notes.clone();
    notes.extend(res.notes.iter().cloned());
    notes.extend(extra_notes.iter().cloned());
    let mut warnings = setup.warnings.clone();
    warnings.extend(setup.checks.exceeded(res));
    summary(name, res, &notes, &warnings)
}

/// Write both files into `dir`, each atomically, summary.json last.
pub fn write(dir: &Path, name: &str, res: &RunResult, notes: &[String]) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    crate::fs::write_atomic(&dir.join("trajectory.csv"), trajectory_csv(res).as_bytes())?;
    let s = serde_json::to_string_pretty(&summary(name, res, notes, &[])).expect("json");
    crate::fs::write_atomic(&dir.join("summary.json"), (s + "\n").as_bytes())
}
