//! Render SVG files to PNG next to them (resvg, as the figures are): used by bench/compare for
//! the work-precision diagram. `cargo run --release --example svg_png -- FILE.svg ...` (built as
//! an example, from `tools/`: see Cargo.toml)
fn main() {
    for f in std::env::args().skip(1) {
        if let Err(e) = shoal::output::plot::svg_to_png(std::path::Path::new(&f)) {
            eprintln!("{f}: {e}");
            std::process::exit(1);
        }
    }
}
