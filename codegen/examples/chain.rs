//! Print the model file of an n-link chain (see `shoal_codegen::chain`):
//! `cargo run -p shoal-codegen --example chain -- 4 > model/chain4.toml`
//! `... -- 4 --prescribed 2 --prescribed 1,3` adds joint modes (each joint prescribed or spring).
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
    // `--prescribed 2,3` adds a mode with joints 2 and 3 prescribed (repeatable)
    let mut modes = Vec::new();
    let mut rest = args[1..].iter();
    while let Some(a) = rest.next() {
        if a != "--prescribed" {
            fail(format!(
                "unknown argument `{a}` (usage: chain N [--prescribed J,K ...])"
            ));
        }
        let list = rest
            .next()
            .unwrap_or_else(|| fail("--prescribed needs a list of joints, e.g. 2,3".into()));
        let js: Vec<usize> = list
            .split(',')
            .map(|j| {
                j.trim().parse().unwrap_or_else(|_| {
                    fail(format!("`{j}` in --prescribed is not a joint number"))
                })
            })
            .collect();
        modes.push(js);
    }
    let text = shoal_codegen::chain::model_text_with_modes(n, &format!("chain{n}"), &modes)
        .unwrap_or_else(|e| fail(e));
    print!("{text}");
}
