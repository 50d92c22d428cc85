//! squeeze-lattice: a D3Q19 lattice Boltzmann fluid for body-force-driven channel flow.
//!
//! Lattice units throughout (spacing, time step, reference density 1). The collision is BGK or
//! TRT with Guo forcing; walls are halfway bounce-back (optionally moving), curved walls at their
//! true position by interpolated bounce-back (linear by default; quadratic or multireflection on
//! request); every face that is not a wall is periodic. See [`lattice`] for the memory layout and
//! the AA streaming pattern.
//!
//! A square duct driven by a body force along x, a few steps from rest:
//!
//! ```
//! use squeeze_lattice::{Duct, Fluid, FluidConfig, GeometryConfig};
//!
//! let geom = GeometryConfig::plain(8, 10, 10, Duct::Square).resolve().unwrap();
//! let cfg = FluidConfig { body_force: [1e-5, 0.0, 0.0], ..FluidConfig::default() };
//! let mut fluid = Fluid::from_config(&geom, &cfg).unwrap();
//! fluid.run(20);
//! // The fluid on the axis has started to move along the force, and mass is kept.
//! let u = fluid.velocity(fluid.index(4, 5, 5));
//! assert!(u[0] > 0.0);
//! assert!((fluid.mass() / fluid.n_fluid() as f64 - 1.0).abs() < 1e-12);
//! ```

pub mod bench;
pub mod config;
pub mod d3q19;
pub mod dynamic;
pub mod geometry;
pub mod kernel;
pub mod lattice;
pub mod layout;
pub mod real;
pub mod simd;

pub use config::{ConfigError, FluidConfig, Precision};
pub use dynamic::Fluid;
pub use geometry::{Duct, Geometry, GeometryConfig, Neck, NeckKind, Walls};
pub use lattice::{isa, isa_name, Collision, FieldStep, ForcedSpan, Isa, Lattice, Pattern, Slots};
pub use layout::{Layout, NodeMap};
pub use real::Real;
