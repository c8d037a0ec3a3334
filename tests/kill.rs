//! Claim: killing `shoal run` at any moment leaves no truncated file that looks complete.
//! Every file is written to a temporary name and renamed into place, and `summary.json` is
//! written last, so after a kill the output folder holds, besides temporary (dot-named) files
//! and the manifest, only complete files: a `trajectory.csv` has every row and ends with a
//! newline, and a `summary.json` parses and comes with a complete `trajectory.csv`. The run is
//! killed (SIGKILL, from this test, a parent process) at eight moments spread over the time a
//! whole run takes, writing a 200,001-row trajectory; a rerun afterwards succeeds and removes
//! the dead run's temporary files.

use std::process::Command;
use std::time::Instant;

const ROWS: usize = 200_001;

fn check(dir: &std::path::Path, when: &str) {
    let csv = dir.join("trajectory.csv");
    let summary = dir.join("summary.json");
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        assert!(
            n == "trajectory.csv" || n == "summary.json" || n.starts_with('.'),
            "{when}: unexpected file {n}"
        );
    }
    if csv.exists() {
        let text = std::fs::read_to_string(&csv).unwrap();
        assert!(text.ends_with('\n'), "{when}: trajectory.csv is truncated");
        assert_eq!(text.lines().count(), ROWS + 1, "{when}: rows missing");
    }
    if summary.exists() {
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&summary).unwrap())
                .unwrap_or_else(|e| panic!("{when}: summary.json does not parse: {e}"));
        assert_eq!(s["complete"], true, "{when}");
        assert!(csv.exists(), "{when}: a summary without its trajectory");
    }
}

#[test]
fn a_killed_run_leaves_complete_files_or_none() {
    let exe = env!("CARGO_BIN_EXE_shoal");
    let dir = std::env::temp_dir().join(format!("shoal-kill-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let base = std::fs::read_to_string("scenarios/paper/solitary.toml").unwrap();
    let text: String = base
        .lines()
        .map(|l| {
            if l.starts_with("duration") {
                "duration = 20.0".to_string()
            } else if l.starts_with("output_interval") {
                "output_interval = 1e-4".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let file = dir.join("big.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    let run = || {
        let mut c = Command::new(exe);
        c.arg("run")
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .arg("--no-figures")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null());
        c
    };
    // a whole run, for its duration and for the previous results
    let t0 = Instant::now();
    assert!(run().status().unwrap().success());
    let whole = t0.elapsed();
    check(&out, "after a whole run");
    for k in 0..8 {
        let at = whole.mul_f64(k as f64 / 7.0);
        let mut child = run().spawn().unwrap();
        std::thread::sleep(at);
        let _ = child.kill();
        let _ = child.wait();
        check(&out, &format!("killed after {at:?} of {whole:?}"));
    }
    assert!(run().status().unwrap().success(), "a rerun succeeds");
    check(&out, "after the rerun");
    let leftovers: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
