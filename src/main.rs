//! The `shoal` command-line tool.
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use shoal::dynamics::driver;
use shoal::output;
use shoal::scenario::Scenario;

/// Exit codes (also in `shoal --help`).
const EXIT_CODES: &str = "Exit codes: 0 done; 1 bad input, a failed setup or run, or an output error (nothing is left half-written); 2 bad command line; 3 a run stopped at a budget (max_steps, wall_limit): its rows up to there are written and summary.json says \"complete\": false; 4 with --strict, a diagnostic exceeded its [checks] threshold.";

#[derive(Parser)]
#[command(
    name = "shoal",
    version,
    about = "Simulate jointed robots rolling on a moving platform",
    after_help = EXIT_CODES
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

mod cli;

#[derive(Subcommand)]
enum Cmd {
    /// Gait design: a model's local connection, constraint curvature and (mixed systems)
    /// Gamma and the momentum's rate at one shape (JSON on stdout), or over a grid (CSV, figures).
    Geometry {
        /// The model's name.
        model: String,
        /// One shape: `NAME=V,NAME=V`, every shape coordinate of the model's [geometry].
        #[arg(long)]
        at: Option<String>,
        /// Parameters other than their typical values: `NAME=V,...` (the model's names).
        #[arg(long)]
        params: Option<String>,
        /// A grid: `NAME=LO:HI:N,...` per shape coordinate; writes DIR/geometry.csv, geometry.json and figures.
        #[arg(long)]
        grid: Option<String>,
        #[arg(long)]
        out: Option<PathBuf>,
        /// Skip the figures.
        #[arg(long)]
        no_figures: bool,
    },
    /// The best point of a scenario's keys for a metric (argmin: Nelder-Mead, or L-BFGS for a
    /// gait metric of a kinematic model): writes DIR/optimum.json and DIR/convergence.svg.
    Optimize {
        file: PathBuf,
        /// `KEY=LO:HI`, a key as `shoal sweep` takes it (`robots.0.prescribed.COORD.cos.1=-0.2:0.2`); repeat.
        #[arg(long = "param", required = true)]
        params: Vec<String>,
        /// A sweep metric or a gait metric (net_x, net_y, net_theta, efficiency, path_length).
        #[arg(long)]
        metric: String,
        /// Maximize (default: minimize).
        #[arg(long)]
        maximize: bool,
        /// Starts, run in parallel: the centre of the box, then pseudo-random points.
        #[arg(long, default_value_t = 1)]
        restarts: usize,
        /// nelder-mead or lbfgs.
        #[arg(long, default_value = "nelder-mead")]
        method: String,
        /// Iterations per start.
        #[arg(long, default_value_t = shoal::optimize::MAX_ITERATIONS)]
        max_iters: u64,
        #[arg(long)]
        out: PathBuf,
        /// Skip the figure.
        #[arg(long)]
        no_figures: bool,
    },
    /// One cycle of a scenario's gait (its one robot prescribes every shape coordinate):
    /// writes DIR/gait.json (period, net_displacement, bvi, stokes, path_length, efficiency) and figures.
    Gait {
        file: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Skip the figures.
        #[arg(long)]
        no_figures: bool,
    },
    /// Run one scenario file; writes DIR/trajectory.csv, DIR/summary.json, figures and DIR/animation.html.
    #[command(after_help = EXIT_CODES)]
    Run {
        file: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Skip the figures and the animation.
        #[arg(long)]
        no_figures: bool,
        /// A diagnostic over its [checks] threshold is an error (exit 4), not a warning.
        #[arg(long)]
        strict: bool,
    },
    /// Run every paper scenario into DIR/<name>/ (all files are validated before any runs).
    #[command(after_help = EXIT_CODES)]
    Paper {
        #[arg(long)]
        out: PathBuf,
        /// Folder of scenario files.
        #[arg(long, default_value = "scenarios/paper")]
        scenarios: PathBuf,
        /// Skip the figures and the animations.
        #[arg(long)]
        no_figures: bool,
        /// A diagnostic over its [checks] threshold is an error (exit 4), not a warning.
        #[arg(long)]
        strict: bool,
    },
    /// Run a grid of variants of one scenario in parallel; writes DIR/sweep.csv and a heatmap.
    /// `--shard I/N` runs one shard (DIR/part-I.csv); `shoal sweep merge DIR` joins them.
    #[command(
        after_help = EXIT_CODES,
        args_conflicts_with_subcommands = true,
        subcommand_negates_reqs = true
    )]
    Sweep {
        #[command(subcommand)]
        action: Option<SweepCmd>,
        #[arg(required = true)]
        file: Option<PathBuf>,
        /// `path=lo:hi:n`, e.g. `robots.1.joint.phase=0:6.283:32`; repeat for a grid (at most
        /// 1,000,000 points in all). Defaults to the file's [sweep] section.
        #[arg(long = "param")]
        params: Vec<String>,
        /// `r<i>_displacement`, `platform_displacement`, `heading_rms_error`,
        /// `max_momentum_error` or `last_waypoint_time`. Defaults to the file's [sweep] section.
        #[arg(long)]
        metric: Option<String>,
        #[arg(long, required = true)]
        out: Option<PathBuf>,
        /// Worker threads, 1 to 256 (default: SLURM_CPUS_PER_TASK where Slurm sets it, else one
        /// per core).
        #[arg(long)]
        jobs: Option<usize>,
        /// Run only shard I of N (0 <= I < N): the grid points k with k % N == I, written to
        /// DIR/part-I.csv and DIR/part-I.json; no heatmap. Re-running a shard rewrites the same
        /// files.
        #[arg(long)]
        shard: Option<String>,
        /// Skip the heatmap.
        #[arg(long)]
        no_figures: bool,
    },
}

#[derive(Subcommand)]
enum SweepCmd {
    /// Join the shards in DIR into DIR/sweep.csv and the heatmap, the same files, byte for
    /// byte, as one unsharded sweep; a missing or unfinished shard is named (exit 1).
    #[command(after_help = EXIT_CODES)]
    Merge {
        dir: PathBuf,
        /// Skip the heatmap.
        #[arg(long)]
        no_figures: bool,
    },
}

/// Above this many drawn points (samples times robots), figures and the animation are skipped
/// with a note: their files would be hundreds of megabytes.
const FIGURE_POINT_LIMIT: usize = 2_000_000;

/// Above this distance from the origin \[m\], figures and the animation are skipped with a note.
const FIGURE_COORD_LIMIT: f64 = 1e9;

/// Most worker threads a sweep may ask for.
const MAX_JOBS: usize = 256;

/// How a command failed, and its exit code.
#[derive(Debug)]
enum Failure {
    /// Input, setup, run or output error (exit 1).
    Error(String),
    /// A run stopped at a budget (exit 3).
    Incomplete(String),
    /// --strict and a diagnostic over its threshold (exit 4).
    Check(String),
}

impl From<String> for Failure {
    fn from(s: String) -> Self {
        Failure::Error(s)
    }
}

#[derive(Debug, Clone, Copy)]
struct Flags {
    no_figures: bool,
    strict: bool,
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

/// A validated scenario, ready to run.
struct Prepared {
    file: PathBuf,
    sc: Scenario,
    setup: shoal::scenario::Setup,
}

fn prepare(file: &Path) -> Result<Prepared, String> {
    let sc = Scenario::load(file).map_err(|e| e.to_string())?;
    let path = file.display().to_string();
    // a planned start simulates: its progress only where someone watches (a terminal)
    let watched = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let setup = sc
        .setup_planned(&path, |k, f| {
            if watched {
                eprintln!("{path}: planning the spin-up, iteration {k}: squared excess over the margins {f:.3e}");
            }
        })
        .map_err(|e| e.to_string())?;
    Ok(Prepared {
        file: file.to_path_buf(),
        sc,
        setup,
    })
}

/// Move the files of a temporary figure folder into `out`, each by one rename.
fn adopt(out: &mut shoal::fs::OutDir, tmp: &Path) -> Result<(), String> {
    out.adopt(tmp)
        .map_err(|e| format!("{}: {e}", out.path().display()))
}

/// Run one prepared scenario into `out` (CSV, JSON, figures); returns the summary, the run and
/// how it ended. summary.json is written last.
fn run_prepared(
    p: &Prepared,
    out: &Path,
    flags: Flags,
) -> Result<(serde_json::Value, driver::RunResult, Option<Failure>), Failure> {
    let (file, sc, setup) = (&p.file, &p.sc, &p.setup);
    let mut dir = shoal::fs::OutDir::open(out).map_err(|e| e.to_string())?;
    for w in &setup.warnings {
        eprintln!("warning: {}: {w}", file.display());
    }
    let pb = progress(setup.options.duration, &sc.name);
    let res = driver::run(
        &setup.system,
        setup.controller.clone(),
        &setup.options,
        |t| pb.set_position((t * 1000.0) as u64),
    )
    .map_err(|e| format!("{}: {e}", file.display()))?;
    pb.finish_and_clear();
    let io = |e: std::io::Error| Failure::Error(format!("{}: {e}", out.display()));
    dir.write("trajectory.csv", output::trajectory_csv(&res).as_bytes())
        .map_err(io)?;
    let mut notes = setup.notes.clone();
    notes.extend(res.notes.iter().cloned());
    let points = res.samples.len().saturating_mul(setup.system.robots.len());
    // the largest drawn coordinate: beyond FIGURE_COORD_LIMIT a plot cannot resolve the motion
    // (plotters' axis ticks do not terminate on a range of width 0 at 1e308)
    let far = res
        .samples
        .iter()
        .flat_map(|s| {
            res.positions
                .iter()
                .flat_map(|p| [s.y[p[0]], s.y[p[1]]])
                .chain([s.y[0], s.y[1]])
                .collect::<Vec<_>>()
        })
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let figures = !flags.no_figures && points <= FIGURE_POINT_LIMIT && far <= FIGURE_COORD_LIMIT;
    if !flags.no_figures && points > FIGURE_POINT_LIMIT {
        notes.push(format!(
            "figures and the animation were skipped: {points} drawn points exceed {FIGURE_POINT_LIMIT} (raise output_interval)"
        ));
    } else if !flags.no_figures && !figures {
        notes.push(format!(
            "figures and the animation were skipped: a position of {far:e} m exceeds {FIGURE_COORD_LIMIT:e} m, where a figure cannot resolve the motion"
        ));
    }
    if figures {
        let targets = match setup.controller.as_ref() {
            Some(c) if c.circle_waypoints().is_some() => c
                .circle_waypoints()
                .map(|cw| cw.points.clone())
                .unwrap_or_default(),
            Some(c) => match &c.heading().target {
                shoal::control::Target::Waypoints { points, .. } => points.clone(),
                _ => Vec::new(),
            },
            None => Vec::new(),
        };
        let tmp = out.join(format!(".figures-tmp-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::create_dir_all(&tmp).map_err(io)?;
        let workspace = setup
            .controller
            .as_ref()
            .and_then(|c| c.limits())
            .and_then(|l| l.half_workspace);
        shoal::output::plot::figures(&tmp, &sc.name, &setup.system, &res, &targets, workspace)
            .map_err(|e| format!("{}: figures: {e}", out.display()))?;
        adopt(&mut dir, &tmp)?;
        dir.write(
            "animation.html",
            shoal::output::animate::animation_html(&sc.name, &setup.system, &res).as_bytes(),
        )
        .map_err(io)?;
    }
    for n in &notes {
        eprintln!("note: {}: {n}", file.display());
    }
    let exceeded = setup.checks.exceeded(&res);
    for w in &exceeded {
        eprintln!("warning: {}: {w}", file.display());
    }
    // the same summary the library gives (`output::run_summary`), with the CLI's figure notes
    let figure_notes = &notes[setup.notes.len() + res.notes.len()..];
    let summary = output::run_summary(&sc.name, setup, &res, figure_notes);
    let text = serde_json::to_string_pretty(&summary).unwrap_or_default() + "\n";
    dir.write("summary.json", text.as_bytes()).map_err(io)?;
    let ending = if let Some(st) = &res.stopped {
        Some(Failure::Incomplete(format!(
            "{}: {} (rows up to t = {} are written; summary.json says \"complete\": false)",
            file.display(),
            st.message,
            st.t
        )))
    } else if flags.strict && !exceeded.is_empty() {
        Some(Failure::Check(format!(
            "{}: --strict: {}",
            file.display(),
            exceeded.join("; ")
        )))
    } else {
        None
    };
    Ok((summary, res, ending))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.cmd {
        Cmd::Geometry {
            model,
            at,
            params,
            grid,
            out,
            no_figures,
        } => cli::geometry(
            &model,
            at.as_deref(),
            params.as_deref(),
            grid.as_deref(),
            out.as_deref(),
            no_figures,
        )
        .map_err(Failure::Error),
        Cmd::Gait {
            file,
            out,
            no_figures,
        } => cli::gait(&file, &out, no_figures).map_err(Failure::Error),
        Cmd::Optimize {
            file,
            params,
            metric,
            maximize,
            restarts,
            method,
            max_iters,
            out,
            no_figures,
        } => cli::optimize(
            &file,
            &params,
            &metric,
            maximize,
            cli::Starts {
                restarts,
                method: &method,
                max_iters,
            },
            &out,
            no_figures,
        )
        .map_err(Failure::Error),
        Cmd::Run {
            file,
            out,
            no_figures,
            strict,
        } => prepare(&file)
            .map_err(Failure::Error)
            .and_then(|p| run_prepared(&p, &out, Flags { no_figures, strict }))
            .and_then(|(s, _, ending)| {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&s["diagnostics"]).unwrap_or_default()
                );
                ending.map_or(Ok(()), Err)
            }),
        Cmd::Paper {
            out,
            scenarios,
            no_figures,
            strict,
        } => paper(&scenarios, &out, Flags { no_figures, strict }),
        Cmd::Sweep {
            action: Some(SweepCmd::Merge { dir, no_figures }),
            ..
        } => merge(&dir, no_figures).map_err(Failure::Error),
        Cmd::Sweep {
            action: None,
            file,
            params,
            metric,
            out,
            jobs,
            shard,
            no_figures,
        } => match (file, out) {
            (Some(file), Some(out)) => sweep(
                &file,
                &params,
                metric.as_deref(),
                &out,
                jobs,
                shard.as_deref(),
                no_figures,
            )
            .map_err(Failure::Error),
            _ => Err(Failure::Error("sweep needs FILE and --out DIR".into())),
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Error(e)) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
        Err(Failure::Incomplete(e)) => {
            eprintln!("error: {e}");
            ExitCode::from(3)
        }
        Err(Failure::Check(e)) => {
            eprintln!("error: {e}");
            ExitCode::from(4)
        }
    }
}

/// Runs by scenario name, in the set's order.
type NamedRuns = Vec<(String, driver::RunResult)>;

fn paper(dir: &Path, out: &Path, flags: Flags) -> Result<(), Failure> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(Failure::Error(format!(
            "{}: no scenario files",
            dir.display()
        )));
    }
    // validate every file before running any; names must be unique (each is a folder)
    let mut prepared: Vec<Prepared> = Vec::new();
    let mut errors = Vec::new();
    for f in &files {
        match prepare(f) {
            Ok(p) => {
                if let Some(q) = prepared.iter().find(|q| q.sc.name == p.sc.name) {
                    errors.push(format!(
                        "{}: name {:?} is also the name of {}; each scenario writes into out/<name>/",
                        f.display(),
                        p.sc.name,
                        q.file.display()
                    ));
                } else if p.sc.name == "summary.json" || p.sc.name == "results.md" {
                    errors.push(format!(
                        "{}: name {:?} is reserved for paper's own output",
                        f.display(),
                        p.sc.name
                    ));
                } else {
                    prepared.push(p);
                }
            }
            Err(e) => errors.push(e),
        }
    }
    if !errors.is_empty() {
        return Err(Failure::Error(format!(
            "{} of {} scenario files are invalid; nothing was run:\n{}",
            errors.len(),
            files.len(),
            errors.join("\n")
        )));
    }
    let mut top = shoal::fs::OutDir::open(out).map_err(|e| e.to_string())?;
    let mut all = Vec::new();
    // `[overlay]`: the runs that name the same figure, in the set's order
    let mut overlays: Vec<(String, String, NamedRuns)> = Vec::new();
    let mut worst: Option<Failure> = None;
    for p in &prepared {
        let (s, res, ending) = run_prepared(p, &out.join(&p.sc.name), flags)?;
        eprintln!("{:>24}: done ({} steps)", p.sc.name, s["stats"]["steps"]);
        if let Some(o) = &p.sc.overlay {
            let file = o.file.get_ref();
            match overlays.iter_mut().find(|(f, ..)| f == file) {
                Some((_, title, runs)) if *title == o.title => runs.push((p.sc.name.clone(), res)),
                Some((_, title, _)) => {
                    return Err(Failure::Error(format!(
                        "{}: overlay.title = {:?}, but an earlier scenario gives {file} the title {title:?}",
                        p.file.display(),
                        o.title
                    )))
                }
                None => overlays.push((file.clone(), o.title.clone(), vec![(p.sc.name.clone(), res)])),
            }
        }
        all.push(s);
        if let Some(e) = ending {
            eprintln!(
                "error: {}",
                match &e {
                    Failure::Error(m) | Failure::Incomplete(m) | Failure::Check(m) => m,
                }
            );
            if !matches!(worst, Some(Failure::Incomplete(_))) {
                worst = Some(e);
            }
        }
    }
    for (file, title, runs) in overlays.iter().filter(|_| !flags.no_figures) {
        let runs: Vec<(String, &driver::RunResult)> = runs
            .iter()
            .map(|(n, r)| (format!("robot 0, {n}"), r))
            .collect();
        let tmp = out.join(format!(".figures-tmp-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::create_dir_all(&tmp).map_err(|e| e.to_string())?;
        shoal::output::plot::overlay(&tmp.join(file), title, &runs).map_err(|e| e.to_string())?;
        adopt(&mut top, &tmp)?;
    }
    let table = shoal::output::report::results_table(&all);
    let io = |e: std::io::Error| Failure::Error(format!("{}: {e}", out.display()));
    top.write("results.md", table.as_bytes()).map_err(io)?;
    top.write(
        "summary.json",
        (serde_json::to_string_pretty(&all).unwrap_or_default() + "\n").as_bytes(),
    )
    .map_err(io)?;
    println!("{table}");
    worst.map_or(Ok(()), Err)
}

/// The worker threads: `--jobs`, else `SLURM_CPUS_PER_TASK` (what Slurm gave this task), else
/// none (rayon's default, one per core).
fn worker_threads(jobs: Option<usize>) -> Result<Option<usize>, String> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if let Some(j) = jobs {
        if !(1..=MAX_JOBS).contains(&j) {
            return Err(format!(
                "--jobs {j}: use 1 to {MAX_JOBS} worker threads (this machine has {cores} cores)"
            ));
        }
        return Ok(Some(j));
    }
    match std::env::var("SLURM_CPUS_PER_TASK") {
        Ok(v) => match v.trim().parse::<usize>() {
            Ok(j) if (1..=MAX_JOBS).contains(&j) => Ok(Some(j)),
            _ => Err(format!(
                "SLURM_CPUS_PER_TASK = `{v}`: expected 1 to {MAX_JOBS} (or pass --jobs)"
            )),
        },
        Err(_) => Ok(None),
    }
}

fn sweep(
    file: &Path,
    params: &[String],
    metric: Option<&str>,
    out: &Path,
    jobs: Option<usize>,
    shard: Option<&str>,
    no_figures: bool,
) -> Result<(), String> {
    let jobs = worker_threads(jobs)?;
    let shard = shard
        .map(shoal::sweep::shard::Shard::parse)
        .transpose()
        .map_err(|e| e.to_string())?;
    // everything is checked before the grid runs: parameters, metric, grid size, --out
    let sw = shoal::sweep::Sweep::load(file, params, metric).map_err(|e| e.to_string())?;
    if let Some(j) = jobs {
        rayon::ThreadPoolBuilder::new()
            .num_threads(j)
            .build_global()
            .map_err(|e| e.to_string())?;
    }
    if let Some(sh) = shard {
        // a shard writes only its own two files: other shards may be writing beside it
        if out.exists() && !out.is_dir() {
            return Err(format!(
                "{} exists and is not a folder; --out names the folder to write into",
                out.display()
            ));
        }
        let ks = sh.points(sw.len());
        let pb = sweep_bar(ks.len(), &format!("{} {}/{}", sw.name, sh.index, sh.count));
        let points = sw.run_points(&ks, || pb.inc(1));
        pb.finish_and_clear();
        let path = shoal::sweep::shard::write_part(out, &sw, sh, &ks, &points)
            .map_err(|e| e.to_string())?;
        let failed = points.iter().filter(|p| p.metric.is_err()).count();
        println!(
            "{}: shard {}/{}: {} of {} points, {failed} without a value; wrote {}",
            sw.name,
            sh.index,
            sh.count,
            points.len(),
            sw.len(),
            path.display()
        );
        if failed > 0 && failed == points.len() {
            return Err(format!(
                "every one of the shard's {} points failed; the first: {}",
                points.len(),
                points[0].metric.as_ref().err().cloned().unwrap_or_default()
            ));
        }
        return Ok(());
    }
    let mut dir = shoal::fs::OutDir::open(out).map_err(|e| e.to_string())?;
    let pb = sweep_bar(sw.len(), &sw.name);
    let res = sw.run(|| pb.inc(1));
    pb.finish_and_clear();
    let csv = res.csv();
    finish_sweep(&res, &csv, &mut dir, no_figures)
}

/// `shoal sweep merge DIR`.
fn merge(dir: &Path, no_figures: bool) -> Result<(), String> {
    let merged = shoal::sweep::shard::merge(dir).map_err(|e| e.to_string())?;
    let mut out = shoal::fs::OutDir::open(dir).map_err(|e| e.to_string())?;
    println!("{}: merged {} shards", merged.result.name, merged.shards);
    finish_sweep(&merged.result, &merged.csv, &mut out, no_figures)
}

fn sweep_bar(len: usize, prefix: &str) -> ProgressBar {
    let pb = ProgressBar::new(len as u64);
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix:>24} [{bar:40}] {pos:>5}/{len:5} runs  {elapsed_precise} (eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    pb.set_prefix(prefix.to_string());
    pb
}

/// Write `sweep.csv` and the heatmap, and report: the same for one sweep and a merged one.
fn finish_sweep(
    res: &shoal::sweep::SweepResult,
    csv: &str,
    dir: &mut shoal::fs::OutDir,
    no_figures: bool,
) -> Result<(), String> {
    let out = dir.path().to_path_buf();
    for note in
        shoal::sweep::figure::sweep_files(res, csv, dir, !no_figures).map_err(|e| e.to_string())?
    {
        eprintln!("note: {note}");
    }
    println!(
        "{}: {} points, {} without a value; wrote {}",
        res.name,
        res.points.len(),
        res.failures(),
        out.join("sweep.csv").display()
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
    if res.failures() == res.points.len() {
        return Err(format!(
            "every one of the {} points failed; the first: {}",
            res.points.len(),
            res.points
                .first()
                .and_then(|p| p.metric.as_ref().err().cloned())
                .unwrap_or_default()
        ));
    }
    Ok(())
}
