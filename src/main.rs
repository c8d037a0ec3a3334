//! The `shoal` command-line tool.
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use shoal::scenario::Scenario;
use shoal::{output, sim};

#[derive(Parser)]
#[command(
    name = "shoal",
    version,
    about = "Simulate jointed robots rolling on a moving platform"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run one scenario file; writes DIR/trajectory.csv, DIR/summary.json, figures and DIR/animation.html.
    Run {
        file: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// Run every paper scenario into DIR/<name>/.
    Paper {
        #[arg(long)]
        out: PathBuf,
        /// Folder of scenario files.
        #[arg(long, default_value = "scenarios/paper")]
        scenarios: PathBuf,
    },
    /// Run a grid of variants of one scenario in parallel; writes DIR/sweep.csv and a heatmap.
    Sweep {
        file: PathBuf,
        /// `path=lo:hi:n`, e.g. `robots.1.joint.phase=0:6.283:32`; repeat for a grid.
        /// Defaults to the file's [sweep] section.
        #[arg(long = "param")]
        params: Vec<String>,
        /// `r<i>_displacement`, `platform_displacement`, `heading_rms_error` or
        /// `max_momentum_error`. Defaults to the file's [sweep] section.
        #[arg(long)]
        metric: Option<String>,
        #[arg(long)]
        out: PathBuf,
        /// Worker threads (default: one per core).
        #[arg(long)]
        jobs: Option<usize>,
    },
}

fn progress(duration: f64, label: &str) -> ProgressBar {
    let pb = ProgressBar::new((duration * 1000.0).ceil() as u64);
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix:>24} [{bar:40}] {pos:>7}/{len:7} ms sim  {elapsed_precise}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    pb.set_prefix(label.to_string());
    pb
}

/// Run one scenario file into `out` (CSV, JSON, figures); returns the summary and the run.
fn run_file(file: &Path, out: &Path) -> Result<(serde_json::Value, sim::RunResult), String> {
    let sc = Scenario::load(file).map_err(|e| e.to_string())?;
    let setup = sc
        .setup(&file.display().to_string())
        .map_err(|e| e.to_string())?;
    let pb = progress(setup.options.duration, &sc.name);
    let res = sim::run(
        &setup.system,
        setup.controller.clone(),
        &setup.options,
        |t| pb.set_position((t * 1000.0) as u64),
    )
    .map_err(|e| format!("{}: {e}", file.display()))?;
    pb.finish_and_clear();
    output::write(out, &sc.name, &res, &setup.notes)
        .map_err(|e| format!("{}: {e}", out.display()))?;
    for n in &setup.notes {
        eprintln!("note: {}: {n}", file.display());
    }
    let targets = match setup.controller.as_ref().map(|c| &c.target) {
        Some(shoal::control::Target::Waypoints { points, .. }) => points.clone(),
        _ => Vec::new(),
    };
    shoal::plot::figures(out, &sc.name, &setup.system, &res, &targets)
        .map_err(|e| format!("{}: figures: {e}", out.display()))?;
    std::fs::write(
        out.join("animation.html"),
        shoal::animate::animation_html(&sc.name, &setup.system, &res),
    )
    .map_err(|e| format!("{}: {e}", out.display()))?;
    Ok((
        output::summary_with_notes(&sc.name, &res, &setup.notes),
        res,
    ))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.cmd {
        Cmd::Run { file, out } => run_file(&file, &out).map(|(s, _)| {
            println!(
                "{}",
                serde_json::to_string_pretty(&s["diagnostics"]).unwrap_or_default()
            );
        }),
        Cmd::Paper { out, scenarios } => paper(&scenarios, &out),
        Cmd::Sweep {
            file,
            params,
            metric,
            out,
            jobs,
        } => sweep(&file, &params, metric.as_deref(), &out, jobs),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn paper(dir: &Path, out: &Path) -> Result<(), String> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(format!("{}: no scenario files", dir.display()));
    }
    let mut all = Vec::new();
    let mut hh = Vec::new();
    for f in &files {
        let sc = Scenario::load(f).map_err(|e| e.to_string())?;
        let (s, res) = run_file(f, &out.join(&sc.name))?;
        eprintln!("{:>24}: done ({} steps)", sc.name, s["stats"]["steps"]);
        if sc.name.starts_with("hh-") {
            hh.push((sc.name.clone(), res));
        }
        all.push(s);
    }
    if !hh.is_empty() {
        let runs: Vec<(String, &sim::RunResult)> = hh
            .iter()
            .map(|(n, r)| (format!("robot 0, {n}"), r))
            .collect();
        shoal::plot::overlay(
            &out.join("help_or_hinder.svg"),
            "help or hinder: robot 0 over 8 cycles",
            &runs,
        )?;
    }
    let table = shoal::report::results_table(&all);
    std::fs::create_dir_all(out).map_err(|e| e.to_string())?;
    std::fs::write(out.join("results.md"), &table).map_err(|e| e.to_string())?;
    std::fs::write(
        out.join("summary.json"),
        serde_json::to_string_pretty(&all).unwrap_or_default() + "\n",
    )
    .map_err(|e| e.to_string())?;
    println!("{table}");
    Ok(())
}

fn sweep(
    file: &Path,
    params: &[String],
    metric: Option<&str>,
    out: &Path,
    jobs: Option<usize>,
) -> Result<(), String> {
    let sw = shoal::sweep::Sweep::load(file, params, metric).map_err(|e| e.to_string())?;
    if let Some(j) = jobs {
        rayon::ThreadPoolBuilder::new()
            .num_threads(j.max(1))
            .build_global()
            .map_err(|e| e.to_string())?;
    }
    let pb = ProgressBar::new(sw.len() as u64);
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix:>24} [{bar:40}] {pos:>5}/{len:5} runs  {elapsed_precise} (eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    pb.set_prefix(sw.name.clone());
    let res = sw.run(|| pb.inc(1));
    pb.finish_and_clear();
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let csv = out.join("sweep.csv");
    std::fs::write(&csv, res.csv()).map_err(|e| format!("{}: {e}", csv.display()))?;
    shoal::plot::sweep_figure(&out.join("sweep.svg"), &res)
        .map_err(|e| format!("{}: figure: {e}", out.display()))?;
    println!(
        "{}: {} points, {} without a value; wrote {}",
        res.name,
        res.points.len(),
        res.failures(),
        csv.display()
    );
    if let Some(b) = res.best() {
        let at: Vec<String> = res
            .params
            .iter()
            .zip(&b.values)
            .map(|(p, v)| format!("{} = {v:.4}", p.path))
            .collect();
        println!(
            "largest {}: {:.4} {} at {}",
            res.metric.name(),
            b.metric.as_ref().unwrap_or(&0.0),
            res.metric.unit(),
            at.join(", ")
        );
    }
    for p in res.points.iter().filter(|p| p.metric.is_err()).take(3) {
        eprintln!(
            "point {:?}: {}",
            p.values,
            p.metric.as_ref().err().cloned().unwrap_or_default()
        );
    }
    Ok(())
}
