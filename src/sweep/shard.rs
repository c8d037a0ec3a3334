//! A sweep split into shards, for job arrays (Slurm) or several machines.
//!
//! Shard `I` of `N` runs the grid points `k` with `k % N == I` (round robin, so that every
//! shard gets a share of each region of the grid, whose points cost alike). It writes
//! `part-I.csv` (the column `point`, then `sweep.csv`'s columns) and then `part-I.json` (what
//! sweep it belongs to, and its row count). The JSON is written last, and both atomically, so
//! a part with its JSON is complete; re-running a shard rewrites the same two files.
//!
//! [`merge`] reads every part in a folder, checks that they belong to one sweep and cover its
//! grid exactly once, and returns the same [`SweepResult`] and the same `sweep.csv` text, byte
//! for byte, as one unsharded run (each row is re-derived from the point index and checked).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{csv_header, csv_row, grid_values, Metric, Param, Point, Sweep, SweepResult};
use crate::fs::write_atomic;

/// Shard `index` of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

/// Most shards a sweep may be split into.
pub const MAX_SHARDS: usize = 100_000;

/// Version of the part files' layout.
const FORMAT: u32 = 1;

impl Shard {
    /// Parse `I/N` (0 <= I < N).
    pub fn parse(s: &str) -> Result<Shard, ShardError> {
        let bad = |why: String| ShardError::Spec {
            spec: s.to_string(),
            why,
        };
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| bad("expected I/N, e.g. 0/4 for the first of 4 shards".into()))?;
        let num = |x: &str| {
            x.trim()
                .parse::<usize>()
                .map_err(|_| bad(format!("`{x}` is not a whole number")))
        };
        let (index, count) = (num(i)?, num(n)?);
        if count == 0 || count > MAX_SHARDS {
            return Err(bad(format!("N must be 1 to {MAX_SHARDS}")));
        }
        if index >= count {
            return Err(bad(format!(
                "I counts from 0: shard {index} of {count} does not exist (use 0 to {})",
                count - 1
            )));
        }
        Ok(Shard { index, count })
    }

    /// The grid points of this shard, of a grid of `len` points.
    pub fn points(&self, len: usize) -> Vec<usize> {
        (self.index..len).step_by(self.count).collect()
    }
}

/// `part-I.json`: which sweep a part belongs to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartInfo {
    pub format: u32,
    pub name: String,
    pub file: String,
    /// `path=lo:hi:n`, read back exactly by [`Param::parse`].
    pub params: Vec<String>,
    pub metric: String,
    /// Points in the whole grid.
    pub points: usize,
    pub shard: usize,
    pub shards: usize,
    /// Rows in `part-I.csv` (a shorter file was cut off).
    pub rows: usize,
    /// FNV-1a hash of the base scenario (without its `[sweep]` section), as TOML text.
    pub base_hash: String,
}

/// Errors of sharding and merging; each names the file it is about.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ShardError {
    #[error("--shard `{spec}`: {why}")]
    Spec { spec: String, why: String },
    #[error("{dir}: no part-*.json: no shard has finished here (run `shoal sweep FILE --shard I/N --out {dir}` for each I)")]
    NoParts { dir: String },
    #[error("{dir}: {} of {shards} shard(s) missing or unfinished: {}; re-run each with `shoal sweep {file} --shard I/{shards} --out {dir}`", missing.len(), missing.iter().map(|(i, why)| format!("shard {i} ({why})")).collect::<Vec<_>>().join(", "))]
    Missing {
        dir: String,
        file: String,
        shards: usize,
        missing: Vec<(usize, String)>,
    },
    #[error("{file}: {why}")]
    Mismatch { file: String, why: String },
    #[error("{file}:{line}: {why}")]
    Corrupt {
        file: String,
        line: usize,
        why: String,
    },
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> ShardError + '_ {
    move |source| ShardError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// `part-I.csv`.
pub fn part_csv(index: usize) -> String {
    format!("part-{index}.csv")
}

/// `part-I.json`.
pub fn part_json(index: usize) -> String {
    format!("part-{index}.json")
}

/// FNV-1a, 64 bits, as hex: stable across builds (unlike std's hasher).
fn fnv1a(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.as_bytes() {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// What a part of `sweep` says about itself.
pub fn part_info(sweep: &Sweep, shard: Shard, rows: usize) -> PartInfo {
    PartInfo {
        format: FORMAT,
        name: sweep.name.clone(),
        file: sweep.file.clone(),
        params: sweep.param_specs(),
        metric: sweep.metric.name(),
        points: sweep.len(),
        shard: shard.index,
        shards: shard.count,
        rows,
        base_hash: fnv1a(&toml::to_string(&sweep.base).unwrap_or_default()),
    }
}

/// Write shard `shard`'s points (`ks[j]` is the index of `points[j]`) into `dir`: the CSV, then
/// the JSON. Returns the CSV's path.
pub fn write_part(
    dir: &Path,
    sweep: &Sweep,
    shard: Shard,
    ks: &[usize],
    points: &[Point],
) -> Result<PathBuf, ShardError> {
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let mut text = String::from("point,");
    text.push_str(&csv_header(&sweep.params, sweep.metric));
    for (k, pt) in ks.iter().zip(points) {
        text.push_str(&format!("{k},"));
        text.push_str(&csv_row(pt));
    }
    let csv = dir.join(part_csv(shard.index));
    write_atomic(&csv, text.as_bytes()).map_err(io_err(&csv))?;
    let info = part_info(sweep, shard, points.len());
    let json = dir.join(part_json(shard.index));
    let body = serde_json::to_string_pretty(&info).unwrap_or_default() + "\n";
    write_atomic(&json, body.as_bytes()).map_err(io_err(&json))?;
    Ok(csv)
}

/// A merged sweep: the result (for the heatmap) and `sweep.csv`'s text.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct Merged {
    pub result: SweepResult,
    pub csv: String,
    pub shards: usize,
}

/// Merge the parts in `dir` into one sweep.
pub fn merge(dir: &Path) -> Result<Merged, ShardError> {
    let dname = dir.display().to_string();
    let infos = read_infos(dir)?;
    let Some((_, first)) = infos.first() else {
        return Err(ShardError::NoParts { dir: dname });
    };
    let first = first.clone();
    if first.format != FORMAT {
        return Err(ShardError::Mismatch {
            file: dir.join(part_json(infos[0].0)).display().to_string(),
            why: format!("part format {} (this shoal reads {FORMAT})", first.format),
        });
    }
    check_agree(dir, &infos, &first)?;
    let (params, metric, len) = grid_of(dir, &infos, &first)?;
    check_complete(dir, &infos, &first)?;
    let rows = read_rows(dir, &infos, &first, &params, metric, len)?;
    let mut csv = csv_header(&params, metric);
    let mut points = Vec::with_capacity(len);
    for (k, r) in rows.into_iter().enumerate() {
        let (row, point) = r.ok_or_else(|| ShardError::Mismatch {
            file: dir.join(part_csv(k % first.shards)).display().to_string(),
            why: format!("point {k} is missing"),
        })?;
        csv.push_str(&row);
        points.push(point);
    }
    Ok(Merged {
        result: SweepResult {
            name: first.name.clone(),
            params,
            metric,
            points,
        },
        csv,
        shards: first.shards,
    })
}

/// The `part-<i>.json` files in `dir`, by shard index.
fn read_infos(dir: &Path) -> Result<Vec<(usize, PartInfo)>, ShardError> {
    let mut infos: Vec<(usize, PartInfo)> = Vec::new();
    for e in std::fs::read_dir(dir).map_err(io_err(dir))?.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(i) = name
            .strip_prefix("part-")
            .and_then(|r| r.strip_suffix(".json"))
            .and_then(|i| i.parse::<usize>().ok())
        else {
            continue;
        };
        let path = e.path();
        let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
        let info: PartInfo = serde_json::from_str(&text).map_err(|err| ShardError::Corrupt {
            file: path.display().to_string(),
            line: err.line(),
            why: err.to_string(),
        })?;
        if info.shard != i {
            return Err(ShardError::Mismatch {
                file: path.display().to_string(),
                why: format!("says it is shard {}, its name says {i}", info.shard),
            });
        }
        infos.push((i, info));
    }
    infos.sort_by_key(|(i, _)| *i);
    Ok(infos)
}

/// Every part belongs to the same sweep as the first: its shard count, grid, metric and
/// scenario.
fn check_agree(
    dir: &Path,
    infos: &[(usize, PartInfo)],
    first: &PartInfo,
) -> Result<(), ShardError> {
    for (i, info) in infos {
        let file = dir.join(part_json(*i)).display().to_string();
        let differ = |what: &str, a: String, b: String| {
            ShardError::Mismatch {
            file: file.clone(),
            why: format!(
                "belongs to another sweep: its {what} is {a}, {} has {b} (clear the folder or use another --out)",
                part_json(infos[0].0)
            ),
        }
        };
        if info.shards != first.shards {
            return Err(differ(
                "shard count",
                info.shards.to_string(),
                first.shards.to_string(),
            ));
        }
        if info.params != first.params {
            return Err(differ(
                "grid",
                info.params.join(" "),
                first.params.join(" "),
            ));
        }
        if info.metric != first.metric {
            return Err(differ("metric", info.metric.clone(), first.metric.clone()));
        }
        if info.base_hash != first.base_hash || info.name != first.name {
            return Err(differ(
                "scenario",
                format!("{} ({})", info.name, info.base_hash),
                format!("{} ({})", first.name, first.base_hash),
            ));
        }
        if *i >= first.shards {
            return Err(ShardError::Mismatch {
                file,
                why: format!("shard {i} of a sweep of {} shards", first.shards),
            });
        }
    }
    Ok(())
}

/// The sweep's grid and metric, as the first part states them, and its number of points.
fn grid_of(
    dir: &Path,
    infos: &[(usize, PartInfo)],
    first: &PartInfo,
) -> Result<(Vec<Param>, Metric, usize), ShardError> {
    let params = first
        .params
        .iter()
        .map(|p| Param::parse(p))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| ShardError::Mismatch {
            file: dir.join(part_json(infos[0].0)).display().to_string(),
            why: e.to_string(),
        })?;
    let metric = Metric::parse(&first.metric).map_err(|e| ShardError::Mismatch {
        file: dir.join(part_json(infos[0].0)).display().to_string(),
        why: e.to_string(),
    })?;
    let len: usize = params.iter().map(|p| p.n).product();
    if len != first.points {
        return Err(ShardError::Mismatch {
            file: dir.join(part_json(infos[0].0)).display().to_string(),
            why: format!("says {} points, its grid has {len}", first.points),
        });
    }
    Ok((params, metric, len))
}

/// Every shard present, each part complete.
fn check_complete(
    dir: &Path,
    infos: &[(usize, PartInfo)],
    first: &PartInfo,
) -> Result<(), ShardError> {
    let dname = dir.display().to_string();
    let mut missing = Vec::new();
    for i in 0..first.shards {
        if !infos.iter().any(|(j, _)| *j == i) {
            let why = if dir.join(part_csv(i)).exists() {
                format!("{} absent: it did not finish", part_json(i))
            } else {
                format!("{} absent", part_csv(i))
            };
            missing.push((i, why));
        } else if !dir.join(part_csv(i)).exists() {
            missing.push((i, format!("{} absent", part_csv(i))));
        }
    }
    if !missing.is_empty() {
        return Err(ShardError::Missing {
            dir: dname,
            file: first.file.clone(),
            shards: first.shards,
            missing,
        });
    }
    Ok(())
}

/// Each point's row and metric from the parts' `sweep.csv` rows, in grid order.
#[allow(clippy::type_complexity)]
fn read_rows(
    dir: &Path,
    infos: &[(usize, PartInfo)],
    first: &PartInfo,
    params: &[Param],
    metric: Metric,
    len: usize,
) -> Result<Vec<Option<(String, Point)>>, ShardError> {
    let header = format!("point,{}", csv_header(params, metric));
    let mut rows: Vec<Option<(String, Point)>> = vec![None; len];
    for (i, info) in infos {
        let path = dir.join(part_csv(*i));
        let file = path.display().to_string();
        let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
        let corrupt = |line: usize, why: String| ShardError::Corrupt {
            file: file.clone(),
            line,
            why,
        };
        let mut lines = text.split_inclusive('\n');
        if lines.next() != Some(header.as_str()) {
            return Err(corrupt(
                1,
                format!("the header is not `{}`", header.trim_end()),
            ));
        }
        let mut count = 0;
        for (n, line) in lines.enumerate() {
            let lineno = n + 2;
            if !line.ends_with('\n') {
                return Err(corrupt(lineno, "the file is cut off".into()));
            }
            let (k, row) = line
                .split_once(',')
                .ok_or_else(|| corrupt(lineno, "no point index".into()))?;
            let k: usize = k
                .parse()
                .map_err(|_| corrupt(lineno, format!("`{k}` is not a point index")))?;
            if k >= len || k % first.shards != *i {
                return Err(corrupt(
                    lineno,
                    format!("point {k} is not one of shard {i}/{}'s", first.shards),
                ));
            }
            let point = parse_row(row, grid_values(params, k))
                .ok_or_else(|| corrupt(lineno, "not a row of this sweep".into()))?;
            if csv_row(&point) != row {
                return Err(corrupt(
                    lineno,
                    format!("point {k}'s parameter values are not the grid's"),
                ));
            }
            if rows[k].is_some() {
                return Err(corrupt(lineno, format!("point {k} appears twice")));
            }
            rows[k] = Some((row.to_string(), point));
            count += 1;
        }
        if count != info.rows {
            return Err(corrupt(
                count + 1,
                format!("{count} rows, {} says {}", part_json(*i), info.rows),
            ));
        }
    }
    Ok(rows)
}

/// Read a `sweep.csv` row (its values are `values`): the metric, or the reason it has none.
fn parse_row(row: &str, values: Vec<f64>) -> Option<Point> {
    let mut rest = row.strip_suffix('\n')?;
    for _ in &values {
        rest = rest.split_once(',')?.1;
    }
    let (m, status) = rest.split_once(',')?;
    let metric = if status == "ok" {
        Ok(m.parse::<f64>().ok()?)
    } else {
        let why = status.strip_prefix('"')?.strip_suffix('"')?;
        Err(why.to_string())
    };
    Some(Point { values, metric })
}
