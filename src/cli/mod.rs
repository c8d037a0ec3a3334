//! The gait-design verbs of the `shoal` tool: `geometry`, `gait` and `optimize`. Each parses
//! its arguments and calls the library (`shoal::geometry`, `shoal::gait`, `shoal::optimize`).

use std::path::Path;

use shoal::geometry::{grid_figures, Axis, Geometry, Grid};

/// `NAME=V,NAME=V` into pairs; `what` names the option in errors.
pub fn pairs(text: &str, what: &str) -> Result<Vec<(String, f64)>, String> {
    let mut out = Vec::new();
    for item in text.split(',').filter(|s| !s.trim().is_empty()) {
        let (k, v) = item
            .split_once('=')
            .ok_or_else(|| format!("{what}: `{item}` is not NAME=VALUE"))?;
        let v: f64 = v
            .trim()
            .parse()
            .map_err(|_| format!("{what}: `{item}`: `{v}` is not a number"))?;
        if !v.is_finite() {
            return Err(format!("{what}: `{item}`: the value must be finite"));
        }
        out.push((k.trim().to_string(), v));
    }
    Ok(out)
}

/// `NAME=LO:HI:N,...` into axes by name.
pub fn axes(text: &str) -> Result<Vec<(String, Axis)>, String> {
    let mut out = Vec::new();
    for item in text.split(',').filter(|s| !s.trim().is_empty()) {
        let bad = |why: &str| format!("--grid: `{item}`: {why} (the form is NAME=LO:HI:N)");
        let (k, spec) = item.split_once('=').ok_or_else(|| bad("no `=`"))?;
        let parts: Vec<&str> = spec.split(':').collect();
        if parts.len() != 3 {
            return Err(bad("not three fields"));
        }
        let lo: f64 = parts[0]
            .trim()
            .parse()
            .map_err(|_| bad("LO is not a number"))?;
        let hi: f64 = parts[1]
            .trim()
            .parse()
            .map_err(|_| bad("HI is not a number"))?;
        let n: usize = parts[2]
            .trim()
            .parse()
            .map_err(|_| bad("N is not a whole number"))?;
        if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
            return Err(bad("LO and HI must be finite with LO < HI"));
        }
        if !(2..=2001).contains(&n) {
            return Err(bad("N must be 2 to 2001"));
        }
        out.push((k.trim().to_string(), Axis { lo, hi, n }));
    }
    Ok(out)
}

/// The model's parameters: typical values, with `given` overriding by name.
fn params_of(
    model: &'static dyn shoal::Model,
    given: &[(String, f64)],
) -> Result<Vec<f64>, String> {
    let d = model.descriptor();
    let mut p = d.typical();
    for (k, v) in given {
        let i = d.param(k).ok_or_else(|| {
            format!(
                "--params: model `{}` has no parameter `{k}` (its parameters: {})",
                d.name,
                d.params
                    .iter()
                    .map(|p| p.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })?;
        p[i] = *v;
    }
    Ok(p)
}

/// In the order of the shape: each shape coordinate's entry of `given`, all of them and no
/// other.
fn by_shape<T: Clone>(g: &Geometry, given: &[(String, T)], what: &str) -> Result<Vec<T>, String> {
    let names = g.shape_names();
    for (k, _) in given {
        if !names.contains(&k.as_str()) {
            return Err(format!(
                "{what}: `{k}` is not a shape coordinate of model `{}` (its shape: {})",
                g.model().descriptor().name,
                names.join(", ")
            ));
        }
    }
    names
        .iter()
        .map(|n| {
            given
                .iter()
                .find(|(k, _)| k == n)
                .map(|(_, v)| v.clone())
                .ok_or_else(|| {
                    format!(
                        "{what}: give every shape coordinate ({}); `{n}` is missing",
                        names.join(", ")
                    )
                })
        })
        .collect()
}

/// `shoal geometry MODEL (--at ... | --grid ... --out DIR) [--params ...]`.
pub fn geometry(
    model: &str,
    at: Option<&str>,
    params: Option<&str>,
    grid: Option<&str>,
    out: Option<&Path>,
    no_figures: bool,
) -> Result<(), String> {
    let m = shoal::model::model_named(model).map_err(|e| e.to_string())?;
    let given = match params {
        Some(p) => pairs(p, "--params")?,
        None => Vec::new(),
    };
    let g = Geometry::new(m, &params_of(m, &given)?).map_err(|e| e.to_string())?;
    match (at, grid, out) {
        (Some(at), None, None) => {
            let r = by_shape(&g, &pairs(at, "--at")?, "--at")?;
            let f = g.at(&r).map_err(|e| e.to_string())?;
            println!(
                "{}",
                serde_json::to_string_pretty(&g.json(&f)).expect("JSON of numbers")
            );
            Ok(())
        }
        (None, Some(grid), Some(out)) => {
            let ax = by_shape(&g, &axes(grid)?, "--grid")?;
            let total: usize = ax.iter().map(|a| a.n).product();
            let t0 = std::time::Instant::now();
            let res = Grid::new(&g, &ax).map_err(|e| e.to_string())?;
            let secs = t0.elapsed().as_secs_f64();
            let mut dir =
                shoal::fs::OutDir::open(out).map_err(|e| format!("{}: {e}", out.display()))?;
            let io = |e: std::io::Error| format!("{}: {e}", out.display());
            dir.write("geometry.csv", res.csv().as_bytes())
                .map_err(io)?;
            let singular = res.singular_points();
            let mut summary = g.json(&res.point(0));
            let o = summary.as_object_mut().expect("an object");
            for k in [
                "at",
                "regularity",
                "singular",
                "connection",
                "curvature",
                "gamma",
                "momentum_coefficients",
            ] {
                o.remove(k);
            }
            o.insert(
                "grid".into(),
                serde_json::json!(res
                    .names
                    .iter()
                    .zip(&ax)
                    .map(|(n, a)| serde_json::json!({"name": n, "lo": a.lo, "hi": a.hi, "n": a.n}))
                    .collect::<Vec<_>>()),
            );
            o.insert("points".into(), serde_json::json!(total));
            o.insert("singular_points".into(), serde_json::json!(singular));
            let text = serde_json::to_string_pretty(&summary).expect("JSON of numbers") + "\n";
            dir.write("geometry.json", text.as_bytes()).map_err(io)?;
            if !no_figures {
                let tmp = out.join(format!(".figures-tmp-{}", std::process::id()));
                let _ = std::fs::remove_dir_all(&tmp);
                std::fs::create_dir_all(&tmp).map_err(io)?;
                grid_figures(&tmp, &g, &res, None).map_err(|e| e.to_string())?;
                dir.adopt(&tmp).map_err(io)?;
            }
            println!(
                "{model}: {total} shapes in {secs:.3} s, {singular} on the singular set; wrote {}",
                out.join("geometry.csv").display()
            );
            Ok(())
        }
        (Some(_), Some(_), _) => Err("give --at or --grid, not both".into()),
        (None, Some(_), None) => Err("--grid writes files: give --out DIR".into()),
        (Some(_), None, Some(_)) => Err("--at prints JSON; --out goes with --grid".into()),
        (None, None, _) => {
            Err("give --at NAME=V,... (one shape) or --grid NAME=LO:HI:N,... --out DIR".into())
        }
    }
}

/// `shoal gait FILE --out DIR`.
pub fn gait(file: &Path, out: &Path, no_figures: bool) -> Result<(), String> {
    let report = shoal::gait::gait_job(file, out, no_figures, |_| {}).map_err(|e| e.to_string())?;
    println!(
        "{}",
        serde_json::to_string_pretty(&report.json()).expect("JSON of numbers")
    );
    eprintln!("wrote {}", out.join("gait.json").display());
    Ok(())
}

/// How `shoal optimize` searches.
pub struct Starts<'a> {
    pub restarts: usize,
    pub method: &'a str,
    pub max_iters: u64,
}

/// `shoal optimize FILE --param KEY=LO:HI ... --metric NAME [--maximize] --out DIR`.
pub fn optimize(
    file: &Path,
    params: &[String],
    metric: &str,
    maximize: bool,
    starts: Starts,
    out: &Path,
    no_figures: bool,
) -> Result<(), String> {
    use shoal::optimize::{convergence_figure, optimize, Method, Problem};
    let problem = Problem::load(file, params, metric, maximize).map_err(|e| e.to_string())?;
    let method = Method::parse(starts.method).map_err(|e| e.to_string())?;
    if !(1..=256).contains(&starts.restarts) {
        return Err(format!("--restarts {}: 1 to 256", starts.restarts));
    }
    let pb = indicatif::ProgressBar::new_spinner();
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} {pos} evaluations  {elapsed_precise}  {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
    );
    pb.set_message(format!(
        "{} {metric}",
        if maximize { "maximizing" } else { "minimizing" }
    ));
    let opt = optimize(&problem, method, starts.restarts, starts.max_iters, || {
        pb.inc(1)
    })
    .map_err(|e| e.to_string())?;
    pb.finish_and_clear();
    let mut dir = shoal::fs::OutDir::open(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let io = |e: std::io::Error| format!("{}: {e}", out.display());
    if !no_figures {
        let tmp = out.join(format!(".figures-tmp-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::create_dir_all(&tmp).map_err(io)?;
        convergence_figure(&tmp.join("convergence.svg"), &opt).map_err(|e| e.to_string())?;
        dir.adopt(&tmp).map_err(io)?;
    }
    let json = opt.json();
    let text = serde_json::to_string_pretty(&json).expect("JSON of numbers") + "\n";
    dir.write("optimum.json", text.as_bytes()).map_err(io)?;
    println!(
        "{}",
        serde_json::to_string_pretty(&json["point"]).unwrap_or_default()
    );
    println!(
        "{metric} = {} ({} evaluations, {}); wrote {}",
        json["value"],
        json["evaluations"],
        if json["converged"] == true {
            "converged"
        } else {
            "not converged: the iteration limit stopped it"
        },
        out.join("optimum.json").display()
    );
    Ok(())
}
