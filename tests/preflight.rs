//! `tools/preflight`, the first step of `./run-tests`: on a machine that lacks a package the
//! tests need, it names the package and stops with exit 2 when installing is switched off
//! (`SHOAL_NO_INSTALL=1`), and calls the installer (`apt-get update`, then `apt-get install`
//! with the package) when it is on.
//!
//! Each case runs the script with a `PATH` of one scratch folder that holds only what the
//! script calls (`id`, and a stub `apt-get` or `sudo` where the case says), so the machine's own
//! browser, Slurm and installer are out of sight. The stub `apt-get` records its arguments and,
//! for `install`, puts stand-ins for the packages' commands into that folder, as a real install
//! puts them on `PATH`.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A scratch `PATH` folder holding `id` and, for a non-root run, a `sudo` that runs its command
/// (so the script's passwordless-sudo path is taken where the tests do not run as root).
fn scratch_path(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("shoal-preflight-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let id = which("id").expect("`id` on PATH");
    std::os::unix::fs::symlink(id, dir.join("id")).unwrap();
    for tool in ["env", "true"] {
        let exe = which(tool).unwrap_or_else(|| panic!("`{tool}` on PATH"));
        std::os::unix::fs::symlink(exe, dir.join(tool)).unwrap();
    }
    if !is_root() {
        write_script(&dir.join("sudo"), "[ \"$1\" = -n ] && shift\nexec \"$@\"\n");
    }
    dir
}

fn which(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

fn is_root() -> bool {
    let out = Command::new(which("id").unwrap())
        .arg("-u")
        .output()
        .unwrap();
    String::from_utf8_lossy(&out.stdout).trim() == "0"
}

fn write_script(path: &Path, body: &str) {
    use std::os::unix::fs::PermissionsExt;
    let bash = which("bash").expect("bash on PATH");
    std::fs::write(path, format!("#!{}\n{body}", bash.display())).unwrap();
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755)).unwrap();
}

/// A stub `apt-get` in `dir` that appends its arguments to `dir/apt.log`; with `provide`, an
/// `install` also creates each package's commands in `dir`.
fn stub_apt(dir: &Path, provide: bool) {
    let provide = if provide {
        r#"
if [ "$1" = install ]; then
  for a in "$@"; do
    case "$a" in
      chromium) cmds="chromium" ;;
      slurm-wlm) cmds="slurmctld slurmd sbatch squeue scontrol sinfo scancel" ;;
      munge) cmds="munged" ;;
      *) cmds="" ;;
    esac
    for c in $cmds; do printf '#!/bin/sh\n' > "$D/$c"; "$CHMOD" +x "$D/$c"; done
  done
fi"#
    } else {
        ""
    };
    write_script(
        &dir.join("apt-get"),
        &format!(
            "D={}\nCHMOD={}\necho \"$*\" >> \"$D/apt.log\"{provide}\n",
            dir.display(),
            which("chmod").expect("chmod on PATH").display()
        ),
    );
}

/// Runs tools/preflight with `PATH=dir` and the given environment (the Python check points at
/// this machine's python3 by its full path, so it passes or fails as the machine would).
fn preflight(dir: &Path, vars: &[(&str, &str)]) -> Output {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut cmd = Command::new(which("bash").unwrap());
    cmd.arg(root.join("tools/preflight"))
        .env_clear()
        .env("PATH", dir)
        .env("HOME", std::env::temp_dir())
        .env(
            "PYTHON",
            which("python3").unwrap_or_else(|| PathBuf::from("/nonexistent/python3")),
        )
        // the Python and Slurm checks have cases of their own below
        .env("SHOAL_SKIP_PYTHON", "1")
        .env("SHOAL_SKIP_SLURM", "1");
    for (k, v) in vars {
        cmd.env(k, v);
    }
    cmd.output().unwrap()
}

fn apt_log(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("apt.log")).unwrap_or_default()
}

#[test]
fn missing_browser_with_installing_off_names_the_package_and_exits_2() {
    let dir = scratch_path("off");
    stub_apt(&dir, true);
    let out = preflight(&dir, &[("SHOAL_NO_INSTALL", "1")]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert!(
        err.contains("apt-get install chromium fonts-dejavu-core"),
        "{err}"
    );
    assert!(err.contains("SHOAL_NO_INSTALL=1"), "{err}");
    assert_eq!(
        apt_log(&dir),
        "",
        "nothing may be installed with SHOAL_NO_INSTALL=1"
    );
}

#[test]
fn missing_browser_with_installing_on_calls_the_installer() {
    let dir = scratch_path("on");
    stub_apt(&dir, true);
    let out = preflight(&dir, &[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr: {err}");
    assert!(
        err.contains("installing chromium fonts-dejavu-core"),
        "{err}"
    );
    let log = apt_log(&dir);
    let lines: Vec<&str> = log.lines().collect();
    assert_eq!(lines.len(), 2, "{log}");
    assert!(lines[0].starts_with("update"), "{log}");
    assert!(lines[1].starts_with("install -y"), "{log}");
    assert!(lines[1].contains(" chromium fonts-dejavu-core"), "{log}");
}

#[test]
fn an_install_that_does_not_provide_the_package_exits_2() {
    let dir = scratch_path("fails");
    stub_apt(&dir, false);
    let out = preflight(&dir, &[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert!(err.contains("did not provide it"), "{err}");
    assert!(err.contains("chromium"), "{err}");
    assert_eq!(apt_log(&dir).lines().count(), 2);
}

#[test]
fn nothing_missing_installs_nothing() {
    let dir = scratch_path("none");
    stub_apt(&dir, true);
    let out = preflight(&dir, &[("CHROMIUM", "/some/browser")]);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    assert_eq!(apt_log(&dir), "");
}

#[test]
fn no_python_with_installing_off_names_python3_venv() {
    let dir = scratch_path("python");
    stub_apt(&dir, true);
    let out = preflight(
        &dir,
        &[
            ("SHOAL_NO_INSTALL", "1"),
            ("SHOAL_SKIP_BROWSER", "1"),
            ("SHOAL_SKIP_PYTHON", ""),
            ("PYTHON", "/nonexistent/python3"),
        ],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert!(err.contains("apt-get install python3-venv"), "{err}");
}

/// As root the cluster test runs, so Slurm and munge are required and installed; elsewhere they
/// are neither (run-tests then says the cluster test was not run).
#[test]
fn slurm_is_installed_as_root_only() {
    let dir = scratch_path("slurm");
    stub_apt(&dir, true);
    let out = preflight(
        &dir,
        &[("SHOAL_SKIP_BROWSER", "1"), ("SHOAL_SKIP_SLURM", "")],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr: {err}");
    let log = apt_log(&dir);
    if is_root() {
        assert!(log.contains(" slurm-wlm munge"), "{log}");
        assert!(dir.join("slurmctld").exists());
    } else {
        assert_eq!(
            log, "",
            "no cluster test without root, so nothing to install"
        );
    }
}
