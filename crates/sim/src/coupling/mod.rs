//! Immersed boundary coupling: the discrete delta kernels, interpolation of the fluid velocity at
//! membrane nodes and spreading of nodal forces onto the lattice force field.
//!
//! One file per concept:
//! - [`kernel`]: the discrete delta kernels and a point's stencil;
//! - [`window`]: the box of lattice cells around the membrane, its node map and its fit to the
//!   points (which cells the stencils cover);
//! - [`sample`]: the fluid velocity at the window's cells, sampled from the populations or read
//!   from the velocity the collision stored;
//! - [`interpolate`]: that velocity interpolated at the membrane nodes;
//! - [`spread`]: the nodal forces spread onto the window (or straight into the lattice field);
//! - [`field`]: the window's rows added to and cleared from the lattice's force field;
//! - [`walls`]: the kernel renormalised next to walls, the membrane's wall repulsion and the
//!   nodes' contact with the wall;
//! - [`moments`]: density and velocity of lattice nodes read from the raw populations.
//!
//! # The step contract with the lattice
//! The coupling meets the lattice at three points per step, in this order, and nowhere else:
//! 1. it writes the nodal forces into the lattice's force field and grows each row's forced span
//!    over the cells it wrote (`Lattice::force_field_rows_mut`); every non-zero value lies in a
//!    forced span;
//! 2. the lattice steps with [`squeeze_lattice::FieldStep`]: whether the collision may zero the
//!    field as it reads it (no one reads the field or the step velocity before the next
//!    spreading) and where the forced rows split between the two threads;
//! 3. it reads the velocity the collision used at the forced nodes (`Lattice::step_velocity`)
//!    or, where that is not stored, the populations, located through the lattice's
//!    `Lattice::slots` (the AA parity and the direction stride, stated by the lattice).
//!
//! # Walls
//! The stencil of a node close to a wall reaches solid lattice nodes. Both interpolation and
//! spreading then use only the stencil's fluid nodes, with the weights renormalised to sum to
//! one: a node next to a wall moves with the velocity of the fluid around it (which the
//! bounce-back wall already brings to the wall velocity at the wall), and its force goes entirely
//! into the fluid, so total force and torque stay conserved and interpolation and spreading stay
//! adjoint. Taking the solid nodes' zero velocity instead would make near-wall nodes lag behind
//! the fluid around them and let fluid leak through the membrane (volume loss in a tight neck);
//! dropping the solid share of the force would lose momentum. What keeps a node out of the wall
//! is a kinematic no-penetration condition in the node update (`walls::move_node`, called by
//! `Coupled::step`): a node that would pass the wall loses the velocity component along the
//! wall normal.
//!
//! # Performance and determinism
//! All work happens on a window: the bounding box of the membrane grown by the kernel reach. Fluid
//! velocities are read once per covered window cell (not once per node-stencil pair), in the
//! coupled step from the velocities the collision stored (`Window::read_step_velocity`), the
//! force is accumulated into the window in vertex order (in parallel over z slabs, each cell
//! summed by one thread) and each slab's rows are added to the lattice's force field at the
//! covered cells by the thread that summed them, growing each row's forced span over them (so
//! clearing and the forced collision cost scale with the membrane, not the domain). The passes
//! that touch lattice lines a few cells per row at a time (reading the step velocity, clearing
//! the field) ask for them a few rows ahead: after a sweep they are cold, and such short pieces
//! of rows give the hardware prefetcher nothing to follow. The result is independent of the
//! thread count: every parallel loop computes independent per-item values.

pub mod field;
pub mod interpolate;
pub mod kernel;
pub mod moments;
pub mod sample;
pub mod spread;
pub mod walls;
pub mod window;

#[cfg(test)]
mod tests;

pub use kernel::{Kernel, Stencil};
pub use moments::{fast_velocity, fluid_fields, max_fluid_speed};
pub use walls::{solid_fraction, solid_fraction_grad, WallRepulsion};
pub use window::Window;

/// Whether the four-wide paths run: the lattice's kernels use AVX2 or AVX-512
/// ([`squeeze_lattice::isa`], detected once), so the CPU has AVX2 and FMA, the instruction set
/// of [`squeeze_lattice::simd::F64x4`] that those paths are written in.
#[cfg(target_arch = "x86_64")]
#[inline]
fn avx() -> bool {
    !matches!(squeeze_lattice::isa(), squeeze_lattice::Isa::Generic)
}
