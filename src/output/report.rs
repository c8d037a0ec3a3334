//! Text reports over several runs.

use serde_json::Value;

fn num(v: &Value) -> String {
    match v.as_f64() {
        Some(x) => format!("{x:.3e}"),
        None => "n/a".into(),
    }
}

/// A markdown table of the paper scenarios' diagnostics.
pub fn results_table(summaries: &[Value]) -> String {
    let mut s = String::from(
        "| scenario | t_end [s] | robot 0 final (x, y) [m] | platform final (X, Y) [m] | momentum err | energy drift | constraint residual | heading RMS [rad] | heading max [rad] | waypoints reached [s] | steps |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for v in summaries {
        let f = &v["final"];
        let d = &v["diagnostics"];
        let wp = match d["waypoints_reached"].as_array() {
            None => "n/a".to_string(),
            Some(a) => a
                .iter()
                .map(|x| x.as_f64().map(|t| format!("{t:.1}")).unwrap_or("-".into()))
                .collect::<Vec<_>>()
                .join(", "),
        };
        s.push_str(&format!(
            "| {} | {:.2} | ({:.3}, {:.3}) | ({:.3}, {:.3}) | {} | {} | {} | {} | {} | {} | {} |\n",
            v["name"].as_str().unwrap_or("?"),
            f["t"].as_f64().unwrap_or(f64::NAN),
            f["r0_x"].as_f64().unwrap_or(f64::NAN),
            f["r0_y"].as_f64().unwrap_or(f64::NAN),
            f["platform_x"].as_f64().unwrap_or(f64::NAN),
            f["platform_y"].as_f64().unwrap_or(f64::NAN),
            num(&d["max_momentum_error"]),
            num(&d["max_energy_drift_rel"]),
            num(&d["max_constraint_residual"]),
            num(&d["heading_rms_error"]),
            num(&d["heading_max_error"]),
            wp,
            v["stats"]["steps"],
        ));
    }
    s
}
