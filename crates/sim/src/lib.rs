//! squeeze-sim: runs. Fluid-only channel runs to steady state ([`run_fluid`]) and coupled runs of
//! a capsule through the channel ([`run_coupled`]: immersed boundary coupling of the membrane to
//! the lattice Boltzmann fluid, see [`coupling`] and [`coupled`]; checkpoints in [`checkpoint`], the other outputs in
//! [`outputs`]).
//!
//! A capsule released in a small square duct, carried a few steps by the flow:
//!
//! ```
//! use squeeze_sim::{AnyCoupled, RunConfig};
//!
//! let cfg = RunConfig::from_toml(
//!     r#"
//! [geometry]
//! nx = 32
//! ny = 12
//! nz = 12
//! [fluid]
//! body_force = [1e-4, 0, 0]
//! [container]
//! radius = 2.0
//! faces = 80
//! "#,
//! )
//! .unwrap();
//! let geom = cfg.validate().unwrap();
//! // In the precision the config asks for (f64, the default); `Coupled::<f64>::new` gives the
//! // generic run itself.
//! let mut sim = AnyCoupled::new(&geom, &cfg.fluid, cfg.container.as_ref().unwrap()).unwrap();
//! let x0 = sim.com()[0];
//! for _ in 0..20 {
//!     sim.step().unwrap();
//! }
//! assert!(sim.com()[0] > x0);
//! ```

// Negated comparisons are how NaN is rejected along with out-of-range values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod bench;
pub mod checkpoint;
pub mod config;
pub mod coupled;
pub mod coupling;
pub mod fluid_run;
pub mod outputs;
pub mod plot;
pub mod rules;
pub mod validation;
pub mod vtk;
pub mod vtk_legacy;

use std::path::{Path, PathBuf};

/// The version of the physics: raised whenever a change alters what a run of the same config
/// computes (walls, coupling, membrane terms, stop rules). Sweeps hash it with each point's
/// config, so points computed by other physics are never reused, and `summary.json` records it.
/// 3: interpolated walls by default, the membrane's wall repulsion, the stuck rule on the
/// front's advance and the outcome `undecided`. 4: the wall contact (`container.wall_contact`)
/// and the volume control (`container.volume_control_time`) on by default.
pub const PHYSICS_VERSION: u32 = 4;

pub use config::{ContainerConfig, RunConfig};
pub use coupled::{run_coupled, AnyCoupled, Coupled, CoupledSummary, Start};
pub use coupling::WallRepulsion;
pub use fluid_run::{run_fluid, FluidSummary};
use squeeze_lattice::ConfigError;

/// What a run reports to its caller every check interval.
#[derive(Clone, Debug)]
pub struct Progress {
    pub step: u64,
    pub max_steps: u64,
    pub mlups: f64,
    pub message: String,
}

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    // (Not a `source`: the message already holds the inner error, and a chain would print it
    // twice.)
    #[error("invalid config: {0}")]
    Config(ConfigError),
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("unstable at step {step}: {cause}; {advice}")]
    Unstable {
        step: u64,
        cause: String,
        advice: String,
    },
}

impl From<ConfigError> for SimError {
    fn from(e: ConfigError) -> Self {
        SimError::Config(e)
    }
}

impl SimError {
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        SimError::Io {
            path: path.to_path_buf(),
            error: source,
        }
    }
}

/// The keys of the `[geometry]` table of the small duct the workspace's tests run in (40 x 16 x
/// 16 nodes, a finite neck of radius 3 and length 10), as a string literal for `concat!`.
#[doc(hidden)]
#[macro_export]
macro_rules! small_duct {
    () => {
        "nx = 40\nny = 16\nnz = 16\nneck = \"finite\"\nneck_radius = 3.0\nneck_length = 10\n"
    };
}
