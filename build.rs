//! Build script: derive the kernels of every model in `model/` and write them to `OUT_DIR`.
//! All the work lives in the `shoal-codegen` crate; this file only wires it to cargo.
use std::path::Path;

fn main() {
    println!("cargo:rerun-if-changed=model");
    println!("cargo:rerun-if-env-changed=SHOAL_CODEGEN_BUDGET");
    let out_dir = std::env::var("OUT_DIR").expect("cargo sets OUT_DIR");
    match shoal_codegen::generate_dir(Path::new("model"), Path::new(&out_dir)) {
        Ok(report) => {
            for file in &report.inputs {
                println!("cargo:rerun-if-changed={}", file.display());
            }
            // Say what took time, and what was emitted without the normal form.
            for g in &report.models {
                if g.seconds > 5.0 {
                    println!(
                        "cargo:warning=shoal-codegen: model `{}` took {:.1} s to derive and emit (SHOAL_CODEGEN_VERBOSE=1 prints each stage)",
                        g.model, g.seconds
                    );
                }
                for n in &g.notes {
                    println!("cargo:warning=shoal-codegen: {n}");
                }
            }
        }
        Err(err) => {
            // cargo shows `cargo:warning` lines even on failure; the error names file, line and cause.
            for line in err.to_string().lines() {
                println!("cargo:warning={line}");
            }
            eprintln!("error: {err}");
            std::process::exit(1);
        }
    }
}
