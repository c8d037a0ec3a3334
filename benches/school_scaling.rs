//! Cost of one right-hand side per robot, for schools of N robots on a free platform
//! (issue 11, part 4): `cargo bench --bench school_scaling`. Prints a table of ns per robot per
//! right-hand-side evaluation at N = 1, 10, 100, 1000, 10^4, 10^5 and the process's peak
//! resident memory after each N (VmHWM, so each row includes the ones before it), on one
//! thread and on rayon's threads (the parallel path of `System::rhs_with`), with and without
//! the batched coupling kernels (`System::with_lanes`; on x86_64 they run on AVX, `Wide`, where
//! the processor has it, and are the scalar kernels otherwise).
//!
//! `ns/robot/rhs` is the mean over 0.3 s of evaluations; `best window` the fastest run of 8 of
//! them (the less loaded figure on a shared machine).
//!
//! The robots are the paper's (two_link, typical parameters), with prescribed gaits of
//! different phases and positions, so that no two evaluate the same numbers.

use std::hint::black_box;
use std::time::Instant;

use shoal::dynamics::system::{Gait, Platform, Robot, System};

fn school(n: usize) -> System {
    let model = shoal::model::find("two_link").expect("two_link has a [runtime]");
    let robots = (0..n)
        .map(|i| {
            let mut r = Robot::new(model).expect("a free mode");
            let f = i as f64;
            r.set_initial("x", (f * 0.37).sin() * 10.0).unwrap();
            r.set_initial("y", (f * 0.91).cos() * 10.0).unwrap();
            r.set_initial("theta", f * 0.13).unwrap();
            r.set_param("k", 0.0).unwrap();
            r.prescribe(
                "alpha",
                Gait {
                    amplitude: 0.5,
                    frequency: 1.0,
                    phase: f * 0.7,
                    offset: 0.0,
                    fourier: None,
                },
            )
            .unwrap();
            r
        })
        .collect();
    System::new(Platform::Free { mass: 1.0 }, robots)
}

fn peak_rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

fn main() {
    // `cargo bench` passes `--bench`; a filter argument is ignored
    println!(
        "{:>8} {:>10} {:>8} {:>14} {:>12} {:>12} {:>14}",
        "N", "threads", "batched", "ns/robot/rhs", "best window", "evaluations", "peak RSS [MiB]"
    );
    // SCHOOL_SCALING_ONLY=N,batched (or N,scalar): only that row on one thread, 16 evaluations,
    // for an instruction count, e.g.
    // `valgrind --tool=callgrind --toggle-collect='*rhs_with*'`
    if let Ok(only) = std::env::var("SCHOOL_SCALING_ONLY") {
        let (n, mode) = only.split_once(',').unwrap_or((only.as_str(), "batched"));
        let n: usize = n.parse().expect("SCHOOL_SCALING_ONLY=N,batched|scalar");
        let sys = school(n)
            .with_parallel_min(usize::MAX)
            .with_lanes(mode == "batched");
        let (y, mut dy) = start(&sys);
        evaluate(&sys, &y, &mut dy, 16);
        black_box(&dy);
        println!("{n} robots, {mode}: 16 evaluations");
        return;
    }
    // SCHOOL_SCALING_BEST=N: the fastest of 200 single evaluations at N robots, batched, on one
    // thread and on rayon's threads (the least loaded reading on a shared machine, for
    // comparing two builds run alternately)
    if let Ok(n) = std::env::var("SCHOOL_SCALING_BEST") {
        let n: usize = n.parse().expect("SCHOOL_SCALING_BEST=N");
        for parallel in [false, true] {
            let sys = school(n).with_parallel_min(if parallel { 1 } else { usize::MAX });
            let (y, mut dy) = start(&sys);
            evaluate(&sys, &y, &mut dy, 3);
            let best = (0..200)
                .map(|_| {
                    let w = Instant::now();
                    evaluate(&sys, &y, &mut dy, 1);
                    w.elapsed().as_secs_f64()
                })
                .fold(f64::INFINITY, f64::min);
            black_box(&dy);
            let threads = if parallel {
                rayon::current_num_threads()
            } else {
                1
            };
            println!(
                "{n} robots, {threads} thread(s): best {:.1} ns/robot/rhs",
                best * 1e9 / n as f64
            );
        }
        return;
    }
    let batched = if shoal::model::lanes::wide() {
        "avx"
    } else {
        "yes"
    };
    for n in [1usize, 10, 100, 1_000, 2_000, 5_000, 10_000, 100_000] {
        for (parallel, lanes) in [(false, "no"), (false, batched), (true, batched)] {
            if parallel && n < 100 {
                continue;
            }
            let sys = school(n)
                .with_parallel_min(if parallel { 1 } else { usize::MAX })
                .with_lanes(lanes != "no");
            let threads = if parallel {
                format!("{}", rayon::current_num_threads())
            } else {
                "1".to_string()
            };
            measure(&sys, n, &threads, lanes);
        }
    }
}

/// The school's initial state (gaits applied) and a derivative buffer.
fn start(sys: &System) -> (Vec<f64>, Vec<f64>) {
    let mut y = sys.initial_state();
    sys.apply_prescribed(0.0, &mut y);
    (y, vec![0.0; sys.dim()])
}

/// `count` right-hand sides at t = 0.1, 0.101, ...
fn evaluate(sys: &System, y: &[f64], dy: &mut [f64], count: usize) {
    for k in 0..count {
        sys.rhs(black_box(0.1 + k as f64 * 1e-3), black_box(y), dy, [0.0; 2]);
    }
}

fn measure(sys: &System, n: usize, threads: &str, lanes: &str) {
    {
        let (y, mut dy) = start(sys);
        // warm up, then repeat until 0.3 s have passed
        for _ in 0..3 {
            sys.rhs(0.1, &y, &mut dy, [0.0; 2]);
        }
        let mut evals = 0u64;
        // the fastest window of 8 evaluations too: on a shared machine the mean carries the
        // other tenants' load
        let mut best = f64::INFINITY;
        let start = Instant::now();
        while start.elapsed().as_secs_f64() < 0.3 {
            let w = Instant::now();
            evaluate(sys, &y, &mut dy, 8);
            best = best.min(w.elapsed().as_secs_f64());
            evals += 8;
        }
        let secs = start.elapsed().as_secs_f64();
        black_box(&dy);
        let ns = secs * 1e9 / (evals as f64 * n as f64);
        let best = best * 1e9 / (8.0 * n as f64);
        let rss = peak_rss_kib()
            .map(|k| k as f64 / 1024.0)
            .unwrap_or(f64::NAN);
        println!("{n:>8} {threads:>10} {lanes:>8} {ns:>14.1} {best:>12.1} {evals:>12} {rss:>14.1}");
    }
}
