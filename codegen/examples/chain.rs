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
        // `--rhs-dir DIR`: also write each chain's kernels (without the runtime glue) and a
        // timing harness there, for bench/compare to compile with rustc and run
        let rhs_dir = match args.get(2).map(String::as_str) {
            Some("--rhs-dir") => {
                Some(std::path::PathBuf::from(args.get(3).unwrap_or_else(|| {
                    fail("--rhs-dir needs a directory".into())
                })))
            }
            Some(other) => fail(format!("unknown argument `{other}`")),
            None => None,
        };
        if let Some(d) = &rhs_dir {
            std::fs::create_dir_all(d).unwrap_or_else(|e| fail(format!("{}: {e}", d.display())));
        }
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
            if let Some(d) = &rhs_dir {
                write_harness(d, n, &g.source).unwrap_or_else(|e| fail(e.to_string()));
            }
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

/// `chainN.rs`: the generated kernels without the runtime glue; `rhs_N.rs`: a program timing
/// one `spring` call (the passive chain's right-hand side) at varying states, best of 7.
fn write_harness(dir: &std::path::Path, n: usize, source: &str) -> std::io::Result<()> {
    let cut = source
        .find("/// What the runtime knows about this model")
        .unwrap_or(source.len());
    std::fs::write(dir.join(format!("chain{n}.rs")), &source[..cut])?;
    let mut set = String::new();
    let mut tp = String::new();
    for j in 1..n {
        tp.push_str(&format!("    tp.a{j} = 0.2;\n"));
    }
    for j in 1..n {
        set.push_str(&format!("        inp.a{j} = 0.3 * (s + {j}.0).sin();\n"));
    }
    // The kernels call the runtime's `crate::model::sin_cos` and lane types: the harness gets a
    // `model` module of the runtime's own trig and lanes files, and its generic `sin_cos`.
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../src/model");
    let src = src.canonicalize()?;
    let (trig, lanes) = (src.join("trig.rs"), src.join("lanes.rs"));
    let prog = format!(
        r#"#![allow(warnings)]
mod model {{
    #[path = {trig:?}]
    pub mod trig;
    #[path = {lanes:?}]
    pub mod lanes;
    pub use lanes::{{IntoLanes, LaneOps, Lanes, Wide, LANES}};
    pub fn sin_cos<T: SinCos>(x: T) -> (T, T) {{
        x.sin_cos_pair()
    }}
    pub trait SinCos: Sized {{
        fn sin_cos_pair(self) -> (Self, Self);
    }}
    impl SinCos for f64 {{
        fn sin_cos_pair(self) -> (f64, f64) {{
            trig::sin_cos(self)
        }}
    }}
}}
mod k {{ include!("chain{n}.rs"); }}
fn main() {{
    let p = k::Params::TYPICAL;
    let mut inp = k::SpringIn::default();
    inp.v = 0.7;
    inp.a1dot = 0.2;
    inp.Xdot = 0.1;
    inp.Xddot = -0.05;
    // the test point of bench/sympy_chain.py
    let mut tp = inp;
    tp.theta = 0.3;
{tp}    let check = k::spring(&p, &tp).vdot;
    let calls = 200_000;
    let mut best = f64::MAX;
    let mut acc = 0.0;
    for _ in 0..7 {{
        let t0 = std::time::Instant::now();
        for i in 0..calls {{
            let s = i as f64 * 1e-3;
            inp.theta = s;
{set}            let o = k::spring(std::hint::black_box(&p), std::hint::black_box(&inp));
            acc += o.vdot;
        }}
        best = best.min(t0.elapsed().as_secs_f64() / calls as f64);
    }}
    println!("{{{{\"links\": {n}, \"ns_per_rhs\": {{:.1}}, \"vdot_at_test_point\": {{:e}}, \"checksum\": {{}}}}}}", best * 1e9, check, acc);
}}
"#
    );
    std::fs::write(dir.join(format!("rhs_{n}.rs")), prog)
}
