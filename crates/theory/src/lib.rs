//! squeeze-theory: the limiting (analytical) models of a spherical container squeezed through a
//! cylindrical neck, in SI units.
//!
//! - [`geometry`]: closed forms of the building blocks and a numerically integrated meridian
//!   profile that verifies them;
//! - [`passage`]: the stages I-IV of a capsule (volume kept, area-stretching energy) or a vesicle
//!   (area kept, Helfrich bending energy), energy `E(x)` and force `dE/dx` along the passage,
//!   barrier heights and the steepest rise;
//! - [`dynamics`]: inertial and overdamped motion under a constant driving force, pass/stuck,
//!   `v_min`, passage time, critical force and critical `d/R0` by root search, phase boundaries;
//! - [`params`]: the models' inputs ([`params::ModelParams`]) and their allowed ranges;
//! - [`energy`], [`barrier`], [`phase`], [`spine`], [`vmin`]: the tables and curves built from
//!   them: the energy along a passage and its landmarks, barriers over neck radii and lengths,
//!   pass/stuck phase boundaries, the critical force of a dendritic spine's endosome, `v_min`
//!   against a parameter;
//! - [`trajectory`], [`critical`]: the summaries of an integrated passage and of a critical
//!   force or d/R0;
//! - [`quantity`], [`grid`]: numbers with SI units and prefixes (`1um`, `2pN`) and
//!   `from:to:n` grids, as written on a command line;
//! - [`units`]: lattice <-> SI conversion for the coupled simulation.
//!
//! No dependency on the lattice or membrane crates. Derivations: `docs/theory.md`.
//!
//! The barrier and the critical force of a capsule of radius 1 um through a neck of radius
//! 0.4 um and length 1 um:
//!
//! ```
//! use squeeze_theory::dynamics::{critical_force, DEFAULT_ETA};
//! use squeeze_theory::{Dynamics, Material, NeckGeometry, Passage};
//!
//! let geom = NeckGeometry::new(1e-6, 0.4e-6, 1e-6);
//! let p = Passage::new(geom, Material::capsule(1e-5)).unwrap();
//! assert!(p.barrier().value > 0.0);
//! let c = critical_force(&p, DEFAULT_ETA, Dynamics::Overdamped, 1e-9).unwrap();
//! // Overdamped, the smallest force that passes is the steepest rise of the energy.
//! assert!(c.force > 0.0 && c.max_slope > 0.0);
//! ```

pub mod barrier;
pub mod critical;
pub mod dual;
pub mod dynamics;
pub mod energy;
pub mod geometry;
pub mod grid;
pub mod params;
pub mod passage;
pub mod phase;
pub mod quantity;
pub mod roots;
pub mod spine;
pub mod trajectory;
pub mod units;
pub mod vmin;

pub use dynamics::{Drive, Dynamics, Outcome, Trajectory};
pub use params::{ModelKind, ModelParams};
pub use passage::{Convention, Material, NeckGeometry, Passage, Stage, State};
pub use units::Units;

/// Errors of the limiting models: always name the offending field and its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TheoryError {
    #[error("invalid {field} = {}: must be {allowed}", fmt_num(*value))]
    Invalid {
        field: &'static str,
        value: f64,
        allowed: String,
    },
    /// A grid of values (`from:to:n`) outside the allowed range.
    #[error("invalid {field} = {grid}: {requirement}")]
    InvalidGrid {
        field: &'static str,
        grid: grid::Grid,
        requirement: String,
    },
    /// A count outside its range.
    #[error("invalid {field} = {value}: must be {allowed}")]
    InvalidCount {
        field: &'static str,
        value: usize,
        allowed: String,
    },
    /// Two values that must hold together, e.g. the smallest and the largest of a range.
    #[error(
        "invalid {}/{} = {:e}/{:e}: need {requirement}",
        fields[0],
        fields[1],
        values.0,
        values.1
    )]
    InvalidPair {
        fields: [&'static str; 2],
        values: (f64, f64),
        requirement: String,
    },
    /// A result that is not finite: the inputs lie where the model's arithmetic fails.
    #[error(
        "the result is not finite ({name} = {value}): the model's arithmetic fails for these inputs"
    )]
    NotFinite { name: &'static str, value: f64 },
    #[error("{0}")]
    Failed(String),
}

/// A number as a person would write it in a message: plain for moderate magnitudes, scientific
/// otherwise.
pub fn fmt_num(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || !a.is_finite() || (1e-3..1e4).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

pub type Result<T> = std::result::Result<T, TheoryError>;

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(field: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(TheoryError::Invalid {
            field,
            value,
            allowed: "a finite number > 0".into(),
        })
    }
}
