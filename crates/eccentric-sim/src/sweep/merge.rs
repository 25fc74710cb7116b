//! `sweep-merge`: the shards of one grid, run apart, joined into the folder the whole
//! grid would have given.
//!
//! Each shard's `sweep.json` says which grid it is a slice of (the scenario's
//! fingerprint, the axes, the seeds, the number of points, the columns) and which points
//! it holds. The shards must be of the same grid and tile its points exactly once (any
//! mix of shard counts will do, as long as the slices cover `0 … len` without overlap);
//! their rows are then concatenated in point order, and their traces gathered (hard
//! links where the file system allows, copies otherwise).

use super::{CSV, MANIFEST, RunError, TRACES, write_manifest};
use serde_json::Value as Json;
use std::path::{Path, PathBuf};

/// Why shards could not be merged.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// The folders are not the shards of one grid, or do not cover it.
    #[error("{0}")]
    Input(String),
    /// A file could not be read or written.
    #[error(transparent)]
    Io(#[from] RunError),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> MergeError + '_ {
    move |source| {
        MergeError::Io(RunError::Io {
            path: path.to_owned(),
            source,
        })
    }
}

/// One shard's folder and what its manifest says.
struct Part {
    dir: PathBuf,
    manifest: Json,
    first: u64,
    end: u64,
}

/// The manifest fields every shard of one grid shares.
const SAME: [&str; 6] = [
    "scenario_fingerprint",
    "axes",
    "seeds",
    "points",
    "columns",
    "traces",
];

fn read_part(dir: &Path) -> Result<Part, MergeError> {
    let path = dir.join(MANIFEST);
    let text =
        crate::scenario::read_input(&path, crate::scenario::MAX_INPUT_BYTES).map_err(|e| {
            MergeError::Input(format!(
                "{}: not a sweep folder ({e}); give the folders `eccentric sweep --out` wrote",
                path.display()
            ))
        })?;
    let manifest: Json = serde_json::from_str(&text)
        .map_err(|e| MergeError::Input(format!("{}: {e}", path.display())))?;
    let num = |k: &str| {
        manifest[k]
            .as_u64()
            .ok_or_else(|| MergeError::Input(format!("{}: no `{k}`", path.display())))
    };
    let (first, end) = (num("first")?, num("end")?);
    Ok(Part {
        dir: dir.to_owned(),
        manifest,
        first,
        end,
    })
}

/// What [`merge`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Merged {
    /// The shards joined.
    pub shards: usize,
    /// The rows written.
    pub rows: usize,
    /// `out/sweep.csv`.
    pub csv: PathBuf,
}

/// Joins the sweep folders `dirs` (the shards of one grid) into `out`.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Merged, MergeError> {
    if dirs.is_empty() {
        return Err(MergeError::Input("no sweep folder to merge".into()));
    }
    let mut parts = dirs
        .iter()
        .map(|d| read_part(d))
        .collect::<Result<Vec<_>, _>>()?;
    parts.sort_by_key(|p| (p.first, p.end));
    let head = &parts[0];
    for p in &parts[1..] {
        for k in SAME {
            if p.manifest[k] != head.manifest[k] {
                return Err(MergeError::Input(format!(
                    "{} and {} are not shards of the same sweep: their `{k}` differ",
                    head.dir.display(),
                    p.dir.display()
                )));
            }
        }
    }
    let total = head.manifest["points"].as_u64().unwrap_or(0);
    let mut next = 0;
    for p in &parts {
        if p.first != next {
            return Err(MergeError::Input(if p.first > next {
                format!(
                    "points {next} to {} are in none of the folders (the next, {}, starts at {})",
                    p.first - 1,
                    p.dir.display(),
                    p.first
                )
            } else {
                format!(
                    "{} holds points {} to {}, some of them already in another folder",
                    p.dir.display(),
                    p.first,
                    p.end.saturating_sub(1)
                )
            }));
        }
        next = p.end;
    }
    if next != total {
        return Err(MergeError::Input(format!(
            "points {next} to {} of {total} are in none of the folders",
            total - 1
        )));
    }
    std::fs::create_dir_all(out).map_err(io(out))?;
    let pid = std::process::id();
    let partial = out.join(format!(".{CSV}.partial-{pid}"));
    let partial_traces = out.join(format!(".{TRACES}.partial-{pid}"));
    let result = join(&parts, &partial, &partial_traces);
    let cleanup = || {
        let _ = std::fs::remove_file(&partial);
        let _ = std::fs::remove_dir_all(&partial_traces);
    };
    let rows = match result {
        Ok(rows) => rows,
        Err(e) => {
            cleanup();
            return Err(e);
        }
    };
    let mut manifest = head.manifest.clone();
    manifest["shard"] = serde_json::json!({ "index": 1, "count": 1 });
    manifest["first"] = 0.into();
    manifest["end"] = total.into();
    manifest["rows"] = rows.into();
    manifest["merged_from"] = parts
        .iter()
        .map(|p| Json::from(p.dir.display().to_string()))
        .collect();
    let finish = || -> Result<(), MergeError> {
        if partial_traces.exists() {
            let traces = out.join(TRACES);
            if traces.exists() {
                std::fs::remove_dir_all(&traces).map_err(io(&traces))?;
            }
            std::fs::rename(&partial_traces, &traces).map_err(io(&traces))?;
        }
        let csv = out.join(CSV);
        std::fs::rename(&partial, &csv).map_err(io(&csv))?;
        write_manifest(out, &manifest)?;
        Ok(())
    };
    if let Err(e) = finish() {
        cleanup();
        return Err(e);
    }
    Ok(Merged {
        shards: parts.len(),
        rows,
        csv: out.join(CSV),
    })
}

/// Concatenates the shards' rows into `csv` and gathers their traces into `traces`.
fn join(parts: &[Part], csv: &Path, traces: &Path) -> Result<usize, MergeError> {
    let header: Vec<String> = parts[0].manifest["columns"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|v| v.as_str().map(str::to_owned))
                .collect()
        })
        .unwrap_or_default();
    let file = std::fs::File::create(csv).map_err(io(csv))?;
    let mut w = csv::Writer::from_writer(std::io::BufWriter::new(file));
    let werr = |e: csv::Error| io(csv)(std::io::Error::other(e));
    w.write_record(&header).map_err(werr)?;
    let mut total = 0;
    for p in parts {
        let path = p.dir.join(CSV);
        if !path.is_file() {
            return Err(MergeError::Input(format!(
                "{}: not a regular file; give the folders `eccentric sweep --out` wrote",
                path.display()
            )));
        }
        let mut r =
            csv::Reader::from_path(&path).map_err(|e| io(&path)(std::io::Error::other(e)))?;
        let got: Vec<String> = r
            .headers()
            .map_err(|e| io(&path)(std::io::Error::other(e)))?
            .iter()
            .map(str::to_owned)
            .collect();
        if got != header {
            return Err(MergeError::Input(format!(
                "{}: its header is not the one its {MANIFEST} names",
                path.display()
            )));
        }
        let mut rows = 0u64;
        for record in r.byte_records() {
            let record = record.map_err(|e| io(&path)(std::io::Error::other(e)))?;
            w.write_byte_record(&record).map_err(werr)?;
            rows += 1;
        }
        if Some(rows) != p.manifest["rows"].as_u64() {
            return Err(MergeError::Input(format!(
                "{}: {rows} rows, its {MANIFEST} says {} (a shard still running, or a damaged file?)",
                path.display(),
                p.manifest["rows"]
            )));
        }
        total += rows as usize;
        let from = p.dir.join(TRACES);
        if from.is_dir() {
            gather(&from, traces)?;
        }
    }
    w.flush().map_err(io(csv))?;
    Ok(total)
}

/// Links (or copies) every file under `from` into the same place under `to`.
fn gather(from: &Path, to: &Path) -> Result<(), MergeError> {
    std::fs::create_dir_all(to).map_err(io(to))?;
    for entry in std::fs::read_dir(from).map_err(io(from))? {
        let entry = entry.map_err(io(from))?;
        let (src, dst) = (entry.path(), to.join(entry.file_name()));
        if src.is_dir() {
            gather(&src, &dst)?;
        } else if dst.exists() {
            return Err(MergeError::Input(format!(
                "{}: the same trace is in two shards",
                dst.display()
            )));
        } else if std::fs::hard_link(&src, &dst).is_err() {
            std::fs::copy(&src, &dst).map_err(io(&dst))?;
        }
    }
    Ok(())
}
