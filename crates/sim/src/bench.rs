//! Cost of the coupling: a coupled step against a bare fluid step on the same lattice.

use std::time::Instant;

use serde::Serialize;
use squeeze_lattice::{Fluid, FluidConfig, GeometryConfig};

use crate::config::ContainerConfig;
use crate::coupled::{Coupled, PhaseTimes};
use crate::SimError;

/// The benchmark case of the coupling: the paper's domain (208 × 52 × 52, neck d = 5.5, L = 100),
/// body force 1e-4 along x, and a default capsule of radius `r0`.
pub fn paper_case(r0: f64) -> (GeometryConfig, FluidConfig, ContainerConfig) {
    (
        GeometryConfig::constriction(208, 52, 52, 5.5, 100),
        FluidConfig {
            body_force: [1e-4, 0.0, 0.0],
            ..FluidConfig::default()
        },
        ContainerConfig::with_radius(r0),
    )
}

/// Timings of [`coupled_overhead`].
#[derive(Clone, Debug, Serialize)]
pub struct Overhead {
    /// Seconds per bare fluid step (no force field), median over the interleaved cycles.
    pub fluid_step: f64,
    /// Seconds per bare fluid step with the per-node force field enabled (zero).
    pub fluid_field_step: f64,
    /// Seconds per full coupled step.
    pub coupled_step: f64,
    /// coupled / bare - 1.
    pub overhead: f64,
    /// Mean seconds per coupled step in each phase (see [`PhaseTimes`]).
    pub phases: PhaseTimes,
    pub fluid_nodes: usize,
    pub vertices: usize,
    pub steps: u64,
}

/// Times bare fluid steps, bare steps with the (zero) force field enabled, and coupled steps on
/// `geometry` with the capsule `container`, interleaved two steps (one AA cycle) at a time so
/// that all three see the same machine: `repeats` rounds of `steps` cycles each, and the
/// median cycle of each kind is reported (per step). Interleaving this finely keeps the ratio
/// stable on a machine whose speed drifts from second to second.
pub fn coupled_overhead(
    geometry: &GeometryConfig,
    fluid: &FluidConfig,
    container: &ContainerConfig,
    steps: u64,
    repeats: usize,
) -> Result<Overhead, SimError> {
    let geom = geometry.resolve()?;
    let mut bare = Fluid::from_config(&geom, fluid)?;
    let mut field = Fluid::from_config(&geom, fluid)?;
    field.enable_force_field();
    let mut sim = Coupled::new(&geom, fluid, container)?;
    bare.run(2);
    field.run(2);
    for _ in 0..2 {
        sim.step()?;
    }
    let cycles = (steps.max(2) / 2) as usize * repeats.max(1);
    sim.reset_times();
    let mut t = [Vec::new(), Vec::new(), Vec::new()];
    // All three on a pool thread (as `Coupled::step` runs itself), so that neither side pays
    // for handing its parallel sweeps to the pool from outside.
    rayon::scope(|_| -> Result<(), SimError> {
        for _ in 0..cycles {
            let s = Instant::now();
            bare.run(2);
            t[0].push(s.elapsed().as_secs_f64() / 2.0);
            let s = Instant::now();
            field.run(2);
            t[1].push(s.elapsed().as_secs_f64() / 2.0);
            let s = Instant::now();
            sim.step()?;
            sim.step()?;
            t[2].push(s.elapsed().as_secs_f64() / 2.0);
        }
        Ok(())
    })?;
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let [mut a, mut b, mut c] = t;
    let best = [median(&mut a), median(&mut b), median(&mut c)];
    Ok(Overhead {
        fluid_step: best[0],
        fluid_field_step: best[1],
        coupled_step: best[2],
        overhead: best[2] / best[0] - 1.0,
        phases: sim.times.per_step(),
        fluid_nodes: bare.n_fluid(),
        vertices: sim.capsule.x.len(),
        steps: cycles as u64 * 2,
    })
}
