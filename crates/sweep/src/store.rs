//! `DIR/points.jsonl`: the sweep's only record of finished points.
//!
//! Line 1 is a header (`{"kind":"sweep",...}`: the checked sweep, so that plots need nothing
//! else); every further line is one finished point (`{"kind":"point",...}`). A point is appended
//! as one `write` of the whole line followed by `fsync`, only after its run has ended, so a sweep
//! killed at any moment leaves at most a torn last line: it has no newline and is cut off when
//! the file is opened again. Points are keyed by the hash of their run config; a hash is never
//! appended twice. When a sweep completes, the file is rewritten (to a temporary file, fsync,
//! rename) in canonical order: the header, then the points sorted by their parameter values in
//! axis order, so that an interrupted and resumed sweep ends with the same bytes as an
//! uninterrupted one.

use std::collections::{BTreeMap, HashMap};
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::spec::Sweep;
use crate::SweepError;

pub const POINTS: &str = "points.jsonl";

/// The end of a run: the simulation's own outcome.
pub use squeeze_sim::rules::Outcome;

/// What a runner reports for one point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointResult {
    pub outcome: Outcome,
    /// Smallest centre-of-mass velocity inside the neck (lattice units).
    pub v_min: Option<f64>,
    /// Steps from the front at the entry to the rear past the exit.
    pub passage_time: Option<u64>,
    pub steps: u64,
    /// Free-flow speed of the approach.
    pub v_free: Option<f64>,
}

/// One line of points.jsonl.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointRecord {
    pub kind: String,
    pub hash: String,
    pub params: BTreeMap<String, f64>,
    pub outcome: Outcome,
    pub v_min: Option<f64>,
    pub passage_time: Option<u64>,
    pub steps: u64,
    pub v_free: Option<f64>,
    /// Relative to the sweep folder.
    pub run_dir: String,
}

impl PointRecord {
    pub fn new(p: &crate::spec::PointSpec, r: &PointResult) -> Self {
        PointRecord {
            kind: "point".into(),
            hash: p.hash.clone(),
            params: p.params.iter().cloned().collect(),
            outcome: r.outcome,
            v_min: r.v_min,
            passage_time: r.passage_time,
            steps: r.steps,
            v_free: r.v_free,
            run_dir: p.run_dir.clone(),
        }
    }
}

#[derive(Serialize, Deserialize)]
struct Header {
    kind: String,
    sweep: Sweep,
}

/// The header and points of a points.jsonl.
pub struct Loaded {
    pub sweep: Option<Sweep>,
    pub points: Vec<PointRecord>,
    /// Bytes of whole, valid lines (a torn last line lies past it).
    pub valid_len: u64,
}

/// Reads points.jsonl: a torn last line (no newline, or not valid JSON) is ignored; any other bad
/// line is an error naming it. Duplicate hashes keep the first record.
pub fn load(path: &Path) -> Result<Loaded, SweepError> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok(Loaded {
                sweep: None,
                points: vec![],
                valid_len: 0,
            })
        }
        Err(e) => return Err(SweepError::io(path, e)),
    };
    let mut sweep = None;
    let mut points: Vec<PointRecord> = vec![];
    let mut seen = std::collections::HashSet::new();
    let mut pos = 0usize;
    let mut lineno = 0;
    while pos < bytes.len() {
        lineno += 1;
        let Some(nl) = bytes[pos..].iter().position(|&b| b == b'\n') else {
            break; // torn last line
        };
        let line = &bytes[pos..pos + nl];
        let last = pos + nl + 1 == bytes.len();
        let v: serde_json::Value = match serde_json::from_slice(line) {
            Ok(v) => v,
            Err(_) if last => break,
            Err(e) => {
                return Err(SweepError::Store {
                    path: path.to_path_buf(),
                    message: format!("line {lineno} is not valid JSON ({e}); fix or remove it"),
                })
            }
        };
        let bad = |m: String| SweepError::Store {
            path: path.to_path_buf(),
            message: format!("line {lineno}: {m}"),
        };
        match v.get("kind").and_then(|k| k.as_str()) {
            Some("sweep") => {
                let h: Header = serde_json::from_value(v).map_err(|e| bad(e.to_string()))?;
                sweep = Some(h.sweep);
            }
            Some("point") => {
                let r: PointRecord = serde_json::from_value(v).map_err(|e| bad(e.to_string()))?;
                if seen.insert(r.hash.clone()) {
                    points.push(r);
                }
            }
            _ => return Err(bad("neither a sweep header nor a point".into())),
        }
        pos += nl + 1;
    }
    Ok(Loaded {
        sweep,
        points,
        valid_len: pos as u64,
    })
}

fn header_line(sweep: &Sweep) -> String {
    let mut s = serde_json::to_string(&Header {
        kind: "sweep".into(),
        sweep: sweep.clone(),
    })
    .expect("headers serialise");
    s.push('\n');
    s
}

/// Writes `text` to `path` through a temporary file of its own (unique per process and call),
/// fsync and rename.
pub fn write_atomic(path: &Path, text: &[u8]) -> Result<(), SweepError> {
    squeeze_limits::fsx::write_atomic(path, text).map_err(|e| SweepError::io(path, e))
}

/// The open store of a running sweep.
pub struct Store {
    path: PathBuf,
    file: File,
    sweep: Sweep,
    by_hash: HashMap<String, usize>,
    pub points: Vec<PointRecord>,
}

impl Store {
    /// Opens (or creates) DIR/points.jsonl for `sweep`: keeps its points (those of other sweeps
    /// in the same folder too: they are matched by config hash), cuts a torn last line, and
    /// writes the header of `sweep` if it differs from the one there.
    pub fn open(dir: &Path, sweep: &Sweep) -> Result<Self, SweepError> {
        std::fs::create_dir_all(dir).map_err(|e| SweepError::io(dir, e))?;
        let path = dir.join(POINTS);
        let loaded = load(&path)?;
        if loaded.sweep.as_ref() != Some(sweep) {
            // New header, same points: one atomic rewrite.
            let mut text = header_line(sweep);
            for p in &loaded.points {
                text.push_str(&serde_json::to_string(p).expect("records serialise"));
                text.push('\n');
            }
            write_atomic(&path, text.as_bytes())?;
        } else {
            let f = OpenOptions::new()
                .write(true)
                .open(&path)
                .map_err(|e| SweepError::io(&path, e))?;
            if f.metadata().map_err(|e| SweepError::io(&path, e))?.len() != loaded.valid_len {
                f.set_len(loaded.valid_len)
                    .map_err(|e| SweepError::io(&path, e))?;
                f.sync_all().map_err(|e| SweepError::io(&path, e))?;
            }
        }
        let file = OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(|e| SweepError::io(&path, e))?;
        let by_hash = loaded
            .points
            .iter()
            .enumerate()
            .map(|(i, p)| (p.hash.clone(), i))
            .collect();
        Ok(Store {
            path,
            file,
            sweep: sweep.clone(),
            by_hash,
            points: loaded.points,
        })
    }

    pub fn get(&self, hash: &str) -> Option<&PointRecord> {
        self.by_hash.get(hash).map(|&i| &self.points[i])
    }

    /// Appends a finished point (one write, then fsync). A hash already there is not written
    /// again.
    pub fn append(&mut self, r: PointRecord) -> Result<bool, SweepError> {
        if self.by_hash.contains_key(&r.hash) {
            return Ok(false);
        }
        let mut line = serde_json::to_string(&r).expect("records serialise");
        line.push('\n');
        self.file
            .write_all(line.as_bytes())
            .map_err(|e| SweepError::io(&self.path, e))?;
        self.file
            .sync_data()
            .map_err(|e| SweepError::io(&self.path, e))?;
        self.by_hash.insert(r.hash.clone(), self.points.len());
        self.points.push(r);
        Ok(true)
    }

    /// Rewrites the file in canonical order (header; points by their values in axis order, those
    /// without this sweep's parameters last, by hash).
    pub fn canonicalise(&mut self) -> Result<(), SweepError> {
        let mut pts = self.points.clone();
        sort_canonical(&self.sweep, &mut pts);
        let mut text = header_line(&self.sweep);
        for p in &pts {
            text.push_str(&serde_json::to_string(p).expect("records serialise"));
            text.push('\n');
        }
        write_atomic(&self.path, text.as_bytes())?;
        self.file = OpenOptions::new()
            .append(true)
            .open(&self.path)
            .map_err(|e| SweepError::io(&self.path, e))?;
        self.by_hash = pts
            .iter()
            .enumerate()
            .map(|(i, p)| (p.hash.clone(), i))
            .collect();
        self.points = pts;
        Ok(())
    }
}

/// Canonical order of points.
pub fn sort_canonical(sweep: &Sweep, pts: &mut [PointRecord]) {
    pts.sort_by(|a, b| {
        let va = sweep.values_of(&a.params);
        let vb = sweep.values_of(&b.params);
        match (va, vb) {
            (Some(x), Some(y)) => x
                .iter()
                .zip(&y)
                .map(|(p, q)| p.total_cmp(q))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
                .then_with(|| a.hash.cmp(&b.hash)),
            (Some(_), None) => std::cmp::Ordering::Less,
            (None, Some(_)) => std::cmp::Ordering::Greater,
            (None, None) => a.hash.cmp(&b.hash),
        }
    });
}
