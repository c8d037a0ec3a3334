//! File writing that cannot leave a half-written file: every file is written to a temporary
//! name in its target folder and renamed into place, so a killed run leaves either the complete
//! file or none; a manifest (`.shoal-manifest`) lists the files a run owns, so that a rerun into
//! the same folder first removes what the last run wrote and no stale figure survives.

use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The manifest's file name inside an output folder.
pub const MANIFEST: &str = ".shoal-manifest";

/// Write `bytes` to `path` atomically: a temporary file in the same folder, flushed to disk,
/// then renamed over `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or_else(|| Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let mut f = std::fs::File::create(&tmp)?;
    f.write_all(bytes)?;
    f.sync_all()?;
    drop(f);
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

/// An output folder: checked, cleared of the files its last run owned, and recording the files
/// this run writes.
#[derive(Debug)]
pub struct OutDir {
    dir: PathBuf,
    written: Vec<String>,
}

impl OutDir {
    /// Open `dir` for a run: create it if needed (an existing file of that name is an error
    /// that says so), then remove every file the previous run's manifest lists, and the
    /// manifest itself, so that a failed or interrupted rerun leaves nothing stale.
    pub fn open(dir: &Path) -> std::io::Result<OutDir> {
        if dir.exists() && !dir.is_dir() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                format!(
                    "{} exists and is not a folder; --out names the folder to write into",
                    dir.display()
                ),
            ));
        }
        std::fs::create_dir_all(dir)?;
        // temporary files of a run that was killed
        for e in std::fs::read_dir(dir)?.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if n.starts_with('.') && n.contains(".tmp-") {
                let _ = std::fs::remove_file(e.path());
            } else if n.starts_with(".figures-tmp-") {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
        let manifest = dir.join(MANIFEST);
        if let Ok(old) = std::fs::read_to_string(&manifest) {
            // newest first: summary.json (written last) goes before the trajectory it
            // vouches for, so a kill during this cleanup never leaves a summary without it
            for name in old
                .lines()
                .rev()
                .map(str::trim)
                .filter(|n| is_plain_name(n))
            {
                let _ = std::fs::remove_file(dir.join(name));
            }
            std::fs::remove_file(&manifest)?;
        }
        Ok(OutDir {
            dir: dir.to_path_buf(),
            written: Vec::new(),
        })
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Write one file of this run (a plain file name inside the folder), atomically.
    pub fn write(&mut self, name: &str, bytes: &[u8]) -> std::io::Result<()> {
        assert!(is_plain_name(name), "output file names are plain: {name}");
        // record first: a kill between the rename and the manifest must not orphan the file
        if !self.written.iter().any(|n| n == name) {
            self.written.push(name.to_string());
            self.save_manifest()?;
        }
        write_atomic(&self.dir.join(name), bytes)
    }

    /// Record a file written by someone else into this folder (figures written by plotters).
    pub fn own(&mut self, name: &str) -> std::io::Result<()> {
        if !self.written.iter().any(|n| n == name) {
            self.written.push(name.to_string());
            self.save_manifest()?;
        }
        Ok(())
    }

    /// Move every file of the folder `tmp` into this one (each by one rename, recorded in the
    /// manifest), then remove `tmp`.
    pub fn adopt(&mut self, tmp: &Path) -> std::io::Result<()> {
        let mut names: Vec<String> = std::fs::read_dir(tmp)?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        for n in names {
            self.own(&n)?;
            std::fs::rename(tmp.join(&n), self.dir.join(&n))?;
        }
        let _ = std::fs::remove_dir_all(tmp);
        Ok(())
    }

    fn save_manifest(&self) -> std::io::Result<()> {
        let mut text = self.written.join("\n");
        text.push('\n');
        write_atomic(&self.dir.join(MANIFEST), text.as_bytes())
    }
}

/// A file name with no folder part, not `.`/`..`, not empty.
pub fn is_plain_name(n: &str) -> bool {
    !n.is_empty() && n != "." && n != ".." && !n.contains(['/', '\\', '\0'])
}

/// Why `name` cannot name an output folder, if it cannot: empty, a path (separators, `..`),
/// hidden (leading `.`), or with control characters.
pub fn unsafe_name_reason(name: &str) -> Option<&'static str> {
    if name.trim().is_empty() {
        Some("it is empty")
    } else if name.contains(['/', '\\']) {
        Some("it contains a path separator")
    } else if name == "." || name == ".." || name.contains("..") {
        Some("it contains `..`")
    } else if name.starts_with('.') {
        Some("it starts with `.`")
    } else if name.chars().any(|c| c.is_control()) {
        Some("it contains a control character")
    } else if name.len() > 200 {
        Some("it is longer than 200 bytes")
    } else {
        None
    }
}
