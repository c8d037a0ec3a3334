//! Time the derivation of every model, as the build script runs it:
//! `cargo run --release -p shoal-codegen --example derive_time -- model`
//! Prints one line per kernel (op counts), one per model (seconds: parse, derive, choose the
//! cheapest form, emit and format) and the total of `generate_dir` (which also writes files).
use std::time::Instant;

fn main() {
    std::env::set_var("SYMBOLICA_HIDE_BANNER", "1");
    let dir = std::env::args().nth(1).unwrap_or_else(|| "model".into());
    let dir = std::path::Path::new(&dir);
    let fail = |e: shoal_codegen::CodegenError| -> ! {
        eprintln!("error: {e}");
        std::process::exit(1)
    };
    for f in shoal_codegen::model_files(dir).unwrap_or_else(|e| fail(e)) {
        let name = f.display().to_string();
        // The symbolic derivation alone: load, then derive every kernel (no form choice, no
        // CSE, no emission). Best of 3.
        let mut best = f64::MAX;
        for _ in 0..3 {
            let t0 = Instant::now();
            let m = shoal_codegen::model::load(&f).unwrap_or_else(|e| fail(e.into()));
            for k in &m.kernels {
                shoal_codegen::derive::derive_kernel(&m, k).unwrap_or_else(|e| {
                    eprintln!("error: {name}: kernel {}: {e}", k.name);
                    std::process::exit(1)
                });
            }
            best = best.min(t0.elapsed().as_secs_f64());
        }
        println!("symbolic derivation of {name} (all kernels, best of 3): {best:.3} s");
        let t0 = Instant::now();
        let g = shoal_codegen::generate_file(&f, &name).unwrap_or_else(|e| fail(e));
        let dt = t0.elapsed().as_secs_f64();
        for (k, ops) in &g.ops {
            println!(
                "{:>18} {:>22}: {:>4} ops ({} add, {} mul, {} div, {} fn)",
                g.model,
                k,
                ops.total(),
                ops.adds,
                ops.muls,
                ops.divs,
                ops.funcs
            );
        }
        println!("full pipeline for {name} (derive, choose form, CSE, emit, format): {dt:.2} s");
    }
    let out = std::env::temp_dir().join("shoal-derive-time");
    std::fs::create_dir_all(&out).expect("temp dir");
    let t0 = Instant::now();
    let report = shoal_codegen::generate_dir(dir, &out).unwrap_or_else(|e| fail(e));
    let dt = t0.elapsed().as_secs_f64();
    println!("derivation of {} models: {dt:.2} s", report.models.len());
}
