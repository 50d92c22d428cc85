//! Fluid-only runs: drive the channel to steady state and report.

use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;
use squeeze_lattice::{Geometry, Lattice, Precision, Real};

use crate::config::RunConfig;
use crate::{Progress, SimError};

/// The `summary.json` of a fluid-only run.
#[derive(Clone, Debug, Serialize)]
pub struct FluidSummary {
    pub squeeze_version: &'static str,
    pub kind: &'static str,
    pub steps: u64,
    /// Whether the steady-state rule fired before `max_steps`.
    pub converged: bool,
    /// Relative change of the mean velocity over the last check interval.
    pub last_relative_change: f64,
    /// Mean velocity over all fluid nodes.
    pub mean_velocity: [f64; 3],
    /// Largest speed of any fluid node.
    pub max_velocity: f64,
    /// Volume flux along x through a cross-section (averaged over all x planes).
    pub flow_rate: f64,
    /// (M(end) - M(0)) / M(0).
    pub mass_drift: f64,
    /// Million fluid-node updates per second over the whole run.
    pub mlups: f64,
    pub wall_seconds: f64,
    pub fluid_nodes: usize,
    pub threads: usize,
    /// The config with every default filled in.
    pub config: RunConfig,
    /// The geometry as resolved from it.
    pub geometry: Geometry,
}

/// Field statistics: mean velocity, max speed, flux.
pub fn flow_stats<T: Real>(fluid: &Lattice<T>) -> ([f64; 3], f64) {
    let n = fluid.len();
    let (sum, max) = (0..n)
        .into_par_iter()
        .filter(|&i| !fluid.is_solid(i))
        .map(|i| {
            let u = fluid.velocity(i);
            (u, (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt())
        })
        .fold(
            || ([0.0; 3], 0.0f64),
            |(s, m), (u, sp)| ([s[0] + u[0], s[1] + u[1], s[2] + u[2]], m.max(sp)),
        )
        .reduce(
            || ([0.0; 3], 0.0),
            |(a, m), (b, k)| ([a[0] + b[0], a[1] + b[1], a[2] + b[2]], m.max(k)),
        );
    let nf = fluid.n_fluid() as f64;
    ([sum[0] / nf, sum[1] / nf, sum[2] / nf], max)
}

/// Writes `fluid.vti` with velocity, density and the solid flag.
pub fn write_fluid_vti<T: Real>(fluid: &Lattice<T>, path: &Path) -> std::io::Result<()> {
    crate::outputs::write_fluid_snapshot(fluid, path)?;
    // The same fields as legacy VTK, for readers without ImageData (meshio).
    let (rho, u) = crate::coupling::fluid_fields(fluid);
    let vel: Vec<f64> = u.iter().flatten().copied().collect();
    let solid: Vec<f64> = fluid.solid_mask().iter().map(|&s| s as u8 as f64).collect();
    crate::vtk_legacy::write_structured_points(
        &path.with_extension("vtk"),
        fluid.dims(),
        &[
            ("velocity", 3, &vel),
            ("density", 1, &rho),
            ("solid", 1, &solid),
        ],
    )
}

/// Runs the fluid alone to steady state (or `max_steps`) and writes `summary.json` (and
/// `fluid.vti`) into `out`.
pub fn run_fluid(
    cfg: &RunConfig,
    out: &Path,
    progress: &mut dyn FnMut(&Progress),
) -> Result<FluidSummary, SimError> {
    let geom = cfg.validate()?;
    std::fs::create_dir_all(out).map_err(|e| SimError::io(out, e))?;
    squeeze_limits::fsx::clean_stale_temps(out);
    let f = &cfg.fluid;
    let coll = f.validate()?;
    // The precision's one dispatch: the run itself is generic over it.
    match f.precision {
        Precision::F64 => {
            let l =
                Lattice::<f64>::with_layout(&geom, f.tau, coll, f.body_force, f.pattern, f.layout);
            fluid_on(cfg, geom, l, out, progress)
        }
        Precision::F32 => {
            let l =
                Lattice::<f32>::with_layout(&geom, f.tau, coll, f.body_force, f.pattern, f.layout);
            fluid_on(cfg, geom, l, out, progress)
        }
    }
}

/// The rest of [`run_fluid`], in the precision `T` of the lattice.
fn fluid_on<T: Real>(
    cfg: &RunConfig,
    geom: Geometry,
    mut fluid: Lattice<T>,
    out: &Path,
    progress: &mut dyn FnMut(&Progress),
) -> Result<FluidSummary, SimError> {
    let m0 = fluid.mass();
    let rc = &cfg.run;
    let start = Instant::now();
    let mut last_mean: Option<[f64; 3]> = None;
    let mut converged = false;
    let mut change = f64::INFINITY;
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    while fluid.time() < rc.max_steps {
        let n = rc.check_interval.min(rc.max_steps - fluid.time());
        fluid.run(n);
        let (mean, umax) = flow_stats(&fluid);
        if !umax.is_finite() || umax > 0.5 {
            return Err(SimError::Unstable {
                step: fluid.time(),
                cause: format!("fluid speed {umax:e} (NaN or above 0.5)"),
                advice: "lower the body force or raise tau".into(),
            });
        }
        if let Some(prev) = last_mean {
            let d = norm([mean[0] - prev[0], mean[1] - prev[1], mean[2] - prev[2]]);
            let scale = norm(mean);
            change = if scale > 0.0 {
                d / scale * 1000.0 / n as f64
            } else if d == 0.0 {
                0.0
            } else {
                f64::INFINITY
            };
            if change < rc.steady_tolerance {
                converged = true;
            }
        }
        last_mean = Some(mean);
        let secs = start.elapsed().as_secs_f64();
        progress(&Progress {
            step: fluid.time(),
            max_steps: rc.max_steps,
            mlups: fluid.n_fluid() as f64 * fluid.time() as f64 / secs / 1e6,
            message: format!("mean u {:.4e}  change {:.1e}", mean[0], change),
        });
        if converged {
            break;
        }
    }
    let secs = start.elapsed().as_secs_f64();
    let (mean, umax) = flow_stats(&fluid);
    let m1 = fluid.mass();
    let area = fluid.n_fluid() as f64 / geom.nx as f64;
    let summary = FluidSummary {
        squeeze_version: env!("CARGO_PKG_VERSION"),
        kind: "fluid",
        steps: fluid.time(),
        converged,
        last_relative_change: change,
        mean_velocity: mean,
        max_velocity: umax,
        flow_rate: mean[0] * area,
        mass_drift: (m1 - m0) / m0,
        mlups: fluid.n_fluid() as f64 * fluid.time() as f64 / secs / 1e6,
        wall_seconds: secs,
        fluid_nodes: fluid.n_fluid(),
        threads: rayon::current_num_threads(),
        config: cfg.clone(),
        geometry: geom,
    };
    // The answer first: a snapshot that cannot be written (a full disk) must not lose it.
    let p = out.join("summary.json");
    let json = serde_json::to_string_pretty(&summary).expect("summary serialises");
    squeeze_limits::fsx::write_atomic(&p, json.as_bytes()).map_err(|e| SimError::io(&p, e))?;
    if cfg.output.vtk {
        let p = out.join("fluid.vti");
        write_fluid_vti(&fluid, &p).map_err(|e| {
            SimError::io(
                &p,
                std::io::Error::new(e.kind(), format!("{e} (summary.json was written)")),
            )
        })?;
    }
    Ok(summary)
}
