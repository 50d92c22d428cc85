//! The `[fluid]` table of a config and the error type for bad input.

use serde::{Deserialize, Serialize};

use crate::lattice::{Collision, Pattern};
use crate::layout::Layout;

/// A config value out of range: names the key and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct ConfigError {
    /// Dotted key, e.g. `fluid.tau`.
    pub key: String,
    pub message: String,
}

impl ConfigError {
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        ConfigError {
            key: key.into(),
            message: message.into(),
        }
    }
}

/// Storage precision of the populations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    #[default]
    F64,
    /// f32 storage of f - w_i.
    F32,
}

/// Collision operator name in configs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum CollisionKind {
    Bgk,
    #[default]
    Trt,
}

/// Fluid parameters, lattice units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidConfig {
    /// Relaxation time, > 0.5 (nu = (tau - 1/2)/3).
    #[serde(default = "default_tau")]
    pub tau: f64,
    #[serde(default)]
    pub collision: CollisionKind,
    /// TRT magic parameter Lambda (3/16 puts halfway bounce-back walls exactly halfway).
    #[serde(default = "default_lambda")]
    pub lambda: f64,
    /// Body force density on every fluid node.
    #[serde(default)]
    pub body_force: [f64; 3],
    #[serde(default)]
    pub precision: Precision,
    #[serde(default = "default_pattern")]
    pub pattern: Pattern,
    /// Population layout: `auto` (compact where the geometry leaves many nodes solid), `dense`
    /// or `compact`; no choice changes a value (see [`crate::layout`]). Not written when
    /// `auto`, so configs and their hashes read as before the key existed.
    #[serde(default, skip_serializing_if = "Layout::is_auto")]
    pub layout: Layout,
}

fn default_tau() -> f64 {
    1.0
}
fn default_lambda() -> f64 {
    3.0 / 16.0
}
fn default_pattern() -> Pattern {
    Pattern::Aa
}

impl Default for FluidConfig {
    fn default() -> Self {
        FluidConfig {
            tau: default_tau(),
            collision: CollisionKind::default(),
            lambda: default_lambda(),
            body_force: [0.0; 3],
            precision: Precision::F64,
            pattern: Pattern::Aa,
            layout: Layout::Auto,
        }
    }
}

impl FluidConfig {
    /// Range checks; returns the collision operator.
    pub fn validate(&self) -> Result<Collision, ConfigError> {
        if !(self.tau.is_finite() && self.tau > 0.5 && self.tau <= 20.0) {
            return Err(ConfigError::new(
                "fluid.tau",
                format!(
                    "must lie in (0.5, 20] (nu = (tau - 1/2)/3 > 0), got {}",
                    self.tau
                ),
            ));
        }
        if !(self.lambda.is_finite() && self.lambda > 0.0 && self.lambda <= 10.0) {
            return Err(ConfigError::new(
                "fluid.lambda",
                format!(
                    "must lie in (0, 10] (3/16 is exact for walls), got {}",
                    self.lambda
                ),
            ));
        }
        for (a, v) in self.body_force.iter().enumerate() {
            if !(v.is_finite() && v.abs() <= 1e-2) {
                return Err(ConfigError::new(
                    format!("fluid.body_force[{a}]"),
                    format!("must be finite with |value| <= 1e-2 lattice units, got {v}"),
                ));
            }
        }
        Ok(match self.collision {
            CollisionKind::Bgk => Collision::Bgk,
            CollisionKind::Trt => Collision::Trt {
                lambda: self.lambda,
            },
        })
    }
}
