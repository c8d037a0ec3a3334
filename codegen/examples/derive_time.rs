//! Time the derivation of every model, as the build script runs it:
//! `cargo run --release -p shoal-codegen --example derive_time -- model`
use std::time::Instant;

fn main() {
    std::env::set_var("SYMBOLICA_HIDE_BANNER", "1");
    let dir = std::env::args().nth(1).unwrap_or_else(|| "model".into());
    let out = std::env::temp_dir().join("shoal-derive-time");
    std::fs::create_dir_all(&out).expect("temp dir");
    let t0 = Instant::now();
    let report =
        shoal_codegen::generate_dir(std::path::Path::new(&dir), &out).unwrap_or_else(|e| {
            eprintln!("error: {e}");
            std::process::exit(1)
        });
    let dt = t0.elapsed().as_secs_f64();
    for m in &report.models {
        for (k, ops) in &m.ops {
            println!(
                "{:>18} {:>22}: {:>4} ops ({} add, {} mul, {} div, {} fn)",
                m.model,
                k,
                ops.total(),
                ops.adds,
                ops.muls,
                ops.divs,
                ops.funcs
            );
        }
    }
    println!("derivation of {} models: {dt:.2} s", report.models.len());
}
