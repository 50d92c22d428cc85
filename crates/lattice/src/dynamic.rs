//! A lattice whose storage precision is chosen at run time.

use crate::config::{FluidConfig, Precision};
use crate::geometry::Geometry;
use crate::lattice::{Collision, FieldStep, Lattice, Pattern};
use crate::layout::Layout;
use crate::ConfigError;

/// `Lattice<f64>` or `Lattice<f32>`, dispatched once per call (never per node).
pub enum Fluid {
    F64(Lattice<f64>),
    F32(Lattice<f32>),
}

macro_rules! delegate {
    ($self:ident, $l:ident => $e:expr) => {
        match $self {
            Fluid::F64($l) => $e,
            Fluid::F32($l) => $e,
        }
    };
}

impl Fluid {
    /// Builds the lattice a validated config asks for.
    pub fn from_config(geom: &Geometry, cfg: &FluidConfig) -> Result<Self, ConfigError> {
        let coll = cfg.validate()?;
        Ok(Self::new(
            geom,
            cfg.tau,
            coll,
            cfg.body_force,
            cfg.pattern,
            cfg.precision,
            cfg.layout,
        ))
    }

    pub fn new(
        geom: &Geometry,
        tau: f64,
        coll: Collision,
        body: [f64; 3],
        pattern: Pattern,
        precision: Precision,
        layout: Layout,
    ) -> Self {
        match precision {
            Precision::F64 => {
                Fluid::F64(Lattice::with_layout(geom, tau, coll, body, pattern, layout))
            }
            Precision::F32 => {
                Fluid::F32(Lattice::with_layout(geom, tau, coll, body, pattern, layout))
            }
        }
    }

    pub fn precision(&self) -> Precision {
        match self {
            Fluid::F64(_) => Precision::F64,
            Fluid::F32(_) => Precision::F32,
        }
    }
    pub fn step(&mut self) {
        delegate!(self, l => l.step())
    }
    pub fn run(&mut self, n: u64) {
        delegate!(self, l => l.run(n))
    }
    pub fn time(&self) -> u64 {
        delegate!(self, l => l.time())
    }
    pub fn geometry(&self) -> &Geometry {
        delegate!(self, l => l.geometry())
    }
    pub fn len(&self) -> usize {
        delegate!(self, l => l.len())
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn n_fluid(&self) -> usize {
        delegate!(self, l => l.n_fluid())
    }
    pub fn dims(&self) -> [usize; 3] {
        delegate!(self, l => l.dims())
    }
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        delegate!(self, l => l.index(i, j, k))
    }
    pub fn is_solid(&self, node: usize) -> bool {
        delegate!(self, l => l.is_solid(node))
    }
    pub fn solid_mask(&self) -> &[bool] {
        delegate!(self, l => l.solid_mask())
    }
    pub fn inner_mask(&self) -> &[bool] {
        delegate!(self, l => l.inner_mask())
    }
    pub fn moments(&self, node: usize) -> (f64, [f64; 3]) {
        delegate!(self, l => l.moments(node))
    }
    pub fn velocity(&self, node: usize) -> [f64; 3] {
        delegate!(self, l => l.velocity(node))
    }
    pub fn mass(&self) -> f64 {
        delegate!(self, l => l.mass())
    }
    pub fn viscosity(&self) -> f64 {
        delegate!(self, l => l.viscosity())
    }
    pub fn enable_force_field(&mut self) {
        delegate!(self, l => l.enable_force_field())
    }
    pub fn step_with(&mut self, field_use: FieldStep) {
        delegate!(self, l => l.step_with(field_use))
    }
    pub fn field_is_zero(&self) -> bool {
        delegate!(self, l => l.field_is_zero())
    }
    pub fn clear_force_field(&mut self) {
        delegate!(self, l => l.clear_force_field())
    }
    pub fn add_force(&mut self, node: usize, f: [f64; 3]) {
        delegate!(self, l => l.add_force(node, f))
    }
    pub fn set_body_force(&mut self, f: [f64; 3]) {
        delegate!(self, l => l.set_body_force(f))
    }
    pub fn body_force(&self) -> [f64; 3] {
        delegate!(self, l => l.body_force())
    }
    pub fn bytes_per_update(&self) -> usize {
        match self {
            Fluid::F64(l) => l.pattern().values_per_update() * 8,
            Fluid::F32(l) => l.pattern().values_per_update() * 4,
        }
    }
}
