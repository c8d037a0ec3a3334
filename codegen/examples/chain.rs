//! Print the model file of an n-link chain (see `shoal_codegen::chain`):
//! `cargo run -p shoal-codegen --example chain -- 4 > model/chain4.toml`
//! With `--growth N`, derive chains of 2 ..= N links instead and print, per n, the symbolic
//! derivation time, the full pipeline time and the op counts of the `spring` kernel.
use std::time::Instant;

fn main() {
    std::env::set_var("SYMBOLICA_HIDE_BANNER", "1");
    let args: Vec<String> = std::env::args().skip(1).collect();
    let fail = |m: String| -> ! {
        eprintln!("error: {m}");
        std::process::exit(2)
    };
    let num = |s: Option<&String>| -> usize {
        s.and_then(|v| v.parse().ok())
            .unwrap_or_else(|| fail("usage: chain N | chain --growth N".into()))
    };
    if args.first().map(String::as_str) == Some("--growth") {
        let top = num(args.get(1));
        println!("| links | symbolic derivation [s] | full pipeline [s] | spring ops | coupling_spring ops |");
        println!("|---|---|---|---|---|");
        for n in 2..=top {
            let name = format!("chain{n}");
            let text = shoal_codegen::chain::model_text(n, &name).unwrap_or_else(|e| fail(e));
            let t0 = Instant::now();
            let m = shoal_codegen::model::load_str(&name, &text)
                .unwrap_or_else(|e| fail(e.to_string()));
            for k in &m.kernels {
                shoal_codegen::derive::derive_kernel(&m, k).unwrap_or_else(|e| fail(e.to_string()));
            }
            let derive = t0.elapsed().as_secs_f64();
            let t0 = Instant::now();
            let g =
                shoal_codegen::generate_str(&name, &text).unwrap_or_else(|e| fail(e.to_string()));
            let full = t0.elapsed().as_secs_f64();
            let ops = |k: &str| {
                g.ops
                    .iter()
                    .find(|(n, _)| n == k)
                    .map(|(_, o)| o.total())
                    .unwrap_or(0)
            };
            println!(
                "| {n} | {derive:.2} | {full:.2} | {} | {} |",
                ops("spring"),
                ops("coupling_spring")
            );
        }
        return;
    }
    let n = num(args.first());
    let text =
        shoal_codegen::chain::model_text(n, &format!("chain{n}")).unwrap_or_else(|e| fail(e));
    print!("{text}");
}
