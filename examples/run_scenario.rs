//! Run a scenario from Rust: load a file, build its system, integrate it, read the result.
//!
//! `cargo run --release --example run_scenario -- scenarios/paper/school_of_two.toml`
use std::path::Path;

fn main() -> Result<(), shoal::Error> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenarios/paper/school_of_two.toml".into());
    // parse and validate the file (every error names the file, line and key)
    let scenario = shoal::Scenario::load(Path::new(&path))?;
    // bind it to its models: the system, the controller and the run's options; a scenario with
    // `controller.start = "plan"` also plans its start here (the only step besides the run that
    // simulates), reporting each iteration
    let setup = scenario.setup_planned(&path, |k, excess| {
        eprintln!("planning the start, iteration {k}: squared excess {excess:.3e}")
    })?;
    // integrate; the closure sees the simulated time after every accepted step
    let result = shoal::run(
        &setup.system,
        setup.controller.clone(),
        &setup.options,
        |_| {},
    )?;

    let last = result
        .samples
        .last()
        .expect("a run keeps its first sample at least");
    println!(
        "{}: {} steps, {} right-hand sides, t = {} s",
        scenario.name, result.stats.steps, result.stats.rhs_evaluations, last.t
    );
    for (name, value) in result.names.iter().zip(&last.y) {
        println!("  {name} = {value:.9}");
    }
    Ok(())
}
