//! A stable-Rust fuzzer for the scenario loader and the sweep `--param` parser (no nightly,
//! no cargo-fuzz): deterministic mutations of the shipped scenario files and of `--param`
//! strings, each fed to `Scenario::parse` + `setup` (and a run capped at 300 steps) and to
//! `sweep::Param::parse`, with panics caught. Run through `fuzz/run`:
//! `cargo run --release --example fuzz -- [SECONDS] [SEED]`.
//! Prints the executions, and every input that panicked (saved under target/fuzz-findings/).
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const TOKENS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e-320",
    "0",
    "-1",
    "0.0",
    "18446744073709551615",
    "[",
    "]",
    "{",
    "}",
    "=",
    ",",
    "\"",
    "\n",
    "[[robots]]",
    "[platform]",
    "kind = \"free\"",
    "mass = ",
    "\"../x\"",
    "\"\"",
    "[1, 2, 99, \"junk\"]",
    "[2, 2, 2]",
    "max_steps = 0",
    "rtol = 1",
    "model = \"three_link\"",
    "model = \"nope\"",
    "prescribed = { a2 = { amplitude = 1e9, frequency = 1e9 } }",
    "initial = { v = nan }",
    "params = { k = -1 }",
    "[checks]",
    "wall_limit = 0",
];

fn mutate(rng: &mut Rng, s: &str) -> String {
    let mut b: Vec<u8> = s.as_bytes().to_vec();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(b.len() + 1);
        match rng.below(5) {
            0 if !b.is_empty() => {
                let n = 1 + rng.below(8).min(b.len() - at.min(b.len()));
                let end = (at + n).min(b.len());
                b.drain(at.min(b.len())..end);
            }
            1 => {
                let t = TOKENS[rng.below(TOKENS.len())];
                b.splice(at..at, t.bytes());
            }
            2 if !b.is_empty() => {
                let i = at.min(b.len() - 1);
                let alphabet = b" 0123456789.-+e=[]{}\",\nabcxyz";
                b[i] = alphabet[rng.below(alphabet.len())];
            }
            3 => {
                // duplicate a line
                let text = String::from_utf8_lossy(&b).into_owned();
                let lines: Vec<&str> = text.lines().collect();
                if !lines.is_empty() {
                    let l = lines[rng.below(lines.len())].to_string();
                    b.splice(at..at, (l + "\n").bytes());
                }
            }
            _ => {
                let digits = format!("{}", rng.next() as i64 as f64 / 1e3);
                b.splice(at..at, digits.bytes());
            }
        }
    }
    String::from_utf8_lossy(&b).into_owned()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let secs: u64 = args.first().and_then(|s| s.parse().ok()).unwrap_or(60);
    let seed: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(0x5eed);
    let mut seeds = Vec::new();
    for dir in ["scenarios/paper", "scenarios/models", "scenarios/sweeps"] {
        for e in std::fs::read_dir(dir)
            .expect("run from the repository root")
            .flatten()
        {
            if e.path().extension().is_some_and(|x| x == "toml") {
                seeds.push(std::fs::read_to_string(e.path()).unwrap());
            }
        }
    }
    let param_seeds = [
        "robots.1.heading=0:6.28:16",
        "robots.0.joint.phase=-1:1:3",
        "duration=1:2:2",
    ];
    std::panic::set_hook(Box::new(|_| {}));
    let out = std::path::Path::new("target/fuzz-findings");
    let mut rng = Rng(seed | 1);
    let (mut execs, mut runs, mut findings) = (0u64, 0u64, 0u64);
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(secs) {
        let k = rng.below(seeds.len());
        let text = mutate(&mut rng, &seeds[k]);
        let r = catch_unwind(AssertUnwindSafe(|| {
            if let Ok(sc) = shoal::scenario::Scenario::parse("fuzz.toml", &text) {
                if let Ok(mut setup) = sc.setup_planned("fuzz.toml", |_, _| {}) {
                    setup.options.budget.max_steps = 300;
                    let _ = shoal::dynamics::driver::run(
                        &setup.system,
                        setup.controller.clone(),
                        &setup.options,
                        |_| {},
                    );
                    return true;
                }
            }
            false
        }));
        execs += 1;
        match r {
            Ok(true) => runs += 1,
            Ok(false) => {}
            Err(_) => {
                findings += 1;
                std::fs::create_dir_all(out).unwrap();
                std::fs::write(out.join(format!("scenario-{findings}.toml")), &text).unwrap();
            }
        }
        let k = rng.below(param_seeds.len());
        let p = mutate(&mut rng, param_seeds[k]);
        execs += 1;
        if catch_unwind(|| shoal::sweep::Param::parse(&p)).is_err() {
            findings += 1;
            std::fs::create_dir_all(out).unwrap();
            std::fs::write(out.join(format!("param-{findings}.txt")), &p).unwrap();
        }
    }
    let _ = std::panic::take_hook();
    println!(
        "fuzz: {execs} executions in {secs} s (seed {seed}): {runs} mutated scenarios valid enough to run, {findings} panics{}",
        if findings > 0 { " (inputs in target/fuzz-findings/)" } else { "" }
    );
    if findings > 0 {
        std::process::exit(1);
    }
}
