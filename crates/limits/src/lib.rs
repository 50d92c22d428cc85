//! squeeze-limits: the bounds that every size read from input is checked against, and the
//! file-system primitives that every output goes through.
//!
//! - [`memory`]: the memory budget of this machine and the one check every size goes through
//!   (grid nodes, mesh faces, sweep points, table rows, file header counts);
//! - [`fsx`]: atomic writes (a temporary file in the same folder, fsync, rename), the cleanup of
//!   temporary files left by killed processes, and the lock file of an output folder;
//! - [`text`]: values echoed in messages, clipped to a readable length.

pub mod fsx;
pub mod memory;
pub mod text;

pub use memory::{budget, check_bytes, product, Budget, LimitError};
