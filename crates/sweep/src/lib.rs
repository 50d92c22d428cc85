//! squeeze-sweep: parameter sweeps of the coupled simulation and pass/stuck phase diagrams.
//!
//! - [`spec`]: the sweep file (a base run config, axes over config keys, grid or boundary mode);
//! - [`store`]: `DIR/points.jsonl`, appended with an fsync per finished point;
//! - [`plan`]: the grid and the boundary bisections;
//! - [`engine`]: the loop, N points at once ([`engine::PointRunner`] runs one point);
//! - [`runner`]: the real runner (squeeze-sim's coupled run, resumed from checkpoints);
//! - [`output`]: phase.csv, boundary.csv, phase.png, vmin.png and the limiting model's overlay;
//! - `mpi` (cargo feature `mpi`): points spread over MPI ranks, rank 0 owning points.jsonl.
//!
//! Usage and file format: `docs/sweep.md`.

// Negated comparisons are how NaN is rejected along with out-of-range values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod engine;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod output;
pub mod plan;
pub mod runner;
pub mod spec;
pub mod store;

use std::path::{Path, PathBuf};

pub use engine::{run_local, PointRunner, RunOptions, SweepProgress, SweepReport};
pub use runner::SimRunner;
pub use spec::{PointSpec, Sweep};
pub use store::{Outcome, PointRecord, PointResult};

/// Errors of a sweep: bad input names the key and the allowed range.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error("invalid sweep: {key}: {message}")]
    Spec { key: String, message: String },
    #[error("invalid point ({point}): {key}: {message}")]
    Point {
        point: String,
        key: String,
        message: String,
    },
    // (Not a `source`: the message holds it; a chain would print it twice.)
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{}: {message}", path.display())]
    Store { path: PathBuf, message: String },
    #[error("run of point {point} failed: {message}")]
    Run { point: String, message: String },
    #[error("plot: {0}")]
    Plot(String),
}

impl SweepError {
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        SweepError::Io {
            path: path.to_path_buf(),
            error: source,
        }
    }
}
