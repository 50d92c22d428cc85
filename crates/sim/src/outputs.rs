//! What a coupled run writes besides its checkpoints: the rows of `timeseries.csv`, the VTK
//! snapshots of the membrane and the fluid with their `run.pvd` collection, and the shapes kept
//! for `shape.png`.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use squeeze_lattice::{Lattice, Real};

use crate::config::RunConfig;
use crate::coupled::{Coupled, RunState};
use crate::rules::NeckSpan;
use crate::vtk::{self, Array, Data};
use crate::SimError;

/// One row of `timeseries.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub step: u64,
    pub com: [f64; 3],
    pub vel: [f64; 3],
    pub area: f64,
    pub volume: f64,
    pub strain: f64,
    pub bending: f64,
    pub e_volume: f64,
    pub e_area: f64,
    pub e_area_local: f64,
    pub total: f64,
    pub max_node_speed: f64,
    pub max_fluid_speed: f64,
    pub front: f64,
    pub rear: f64,
}

pub const CSV_HEADER: &str = "step,x,y,z,vx,vy,vz,area,volume,e_strain,e_bending,e_volume,e_area,e_area_local,e_total,max_node_speed,max_fluid_speed,front,rear";

impl Sample {
    pub fn csv_row(&self) -> String {
        let v = [
            self.com[0],
            self.com[1],
            self.com[2],
            self.vel[0],
            self.vel[1],
            self.vel[2],
            self.area,
            self.volume,
            self.strain,
            self.bending,
            self.e_volume,
            self.e_area,
            self.e_area_local,
            self.total,
            self.max_node_speed,
            self.max_fluid_speed,
            self.front,
            self.rear,
        ];
        let mut s = self.step.to_string();
        for x in v {
            s.push(',');
            s.push_str(&format!("{x:e}"));
        }
        s
    }
}

/// A membrane outline kept for `shape.png`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Shape {
    pub step: u64,
    pub label: String,
    pub x: Vec<[f64; 3]>,
}

pub(crate) struct Outputs {
    pub(crate) dir: PathBuf,
    pub(crate) csv: std::fs::File,
}

impl Outputs {
    pub(crate) fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }
    pub(crate) fn row(&mut self, s: &Sample) -> Result<(), SimError> {
        let p = self.path("timeseries.csv");
        writeln!(self.csv, "{}", s.csv_row()).map_err(|e| SimError::io(&p, e))
    }
}

pub(crate) fn snapshot<T: Real>(
    cfg: &RunConfig,
    sim: &Coupled<T>,
    state: &mut RunState,
    out: &Outputs,
) -> Result<(), SimError> {
    if !cfg.output.vtk {
        return Ok(());
    }
    let step = sim.time();
    if state.pvd.iter().any(|e| e.0 == step as f64) {
        return Ok(());
    }
    let name = format!("membrane_{step:08}.vtp");
    let p = out.path(&name);
    sim.write_membrane_vtp(&p)
        .map_err(|e| SimError::io(&p, e))?;
    state.pvd.push((step as f64, name, 0));
    if cfg.output.fluid_vtk {
        let name = format!("fluid_{step:08}.vti");
        let p = out.path(&name);
        write_fluid_snapshot(&sim.fluid, &p).map_err(|e| SimError::io(&p, e))?;
        state.pvd.push((step as f64, name, 1));
    }
    let p = out.path("run.pvd");
    vtk::write_pvd(&p, &state.pvd).map_err(|e| SimError::io(&p, e))
}

/// The fluid as .vti: velocity, density, solid.
pub fn write_fluid_snapshot<T: Real>(fluid: &Lattice<T>, path: &Path) -> std::io::Result<()> {
    let (rho, u) = crate::coupling::fluid_fields(fluid);
    let vel: Vec<f64> = u.iter().flatten().copied().collect();
    let solid: Vec<u8> = fluid.solid_mask().iter().map(|&s| s as u8).collect();
    vtk::write_vti(
        path,
        fluid.dims(),
        &[
            Array::new("velocity", 3, Data::F64(&vel)),
            Array::new("density", 1, Data::F64(&rho)),
            Array::new("solid", 1, Data::U8(&solid)),
        ],
    )
}

/// Records the shape at the instants of a passage: release, front at the entry, centre at the
/// entry, middle and exit of the neck, rear past the exit.
pub(crate) fn record_shapes<T: Real>(
    sim: &Coupled<T>,
    state: &mut RunState,
    neck: Option<NeckSpan>,
    s: &Sample,
) {
    let mark = |k: u32, label: &str, state: &mut RunState| {
        if state.shape_marks & (1 << k) == 0 {
            state.shape_marks |= 1 << k;
            state.shapes.push(Shape {
                step: s.step,
                label: label.into(),
                x: sim.capsule.x.clone(),
            });
        }
    };
    if s.step == 0 {
        mark(0, "release", state);
    }
    let Some(n) = neck else { return };
    let mid = 0.5 * (n.x_in + n.x_out);
    if s.front >= n.x_in {
        mark(1, "front at entry", state);
    }
    if s.com[0] >= n.x_in {
        mark(2, "centre at entry", state);
    }
    if s.com[0] >= mid {
        mark(3, "centre mid-neck", state);
    }
    if s.com[0] >= n.x_out {
        mark(4, "centre at exit", state);
    }
    if s.rear > n.x_out {
        mark(5, "rear past exit", state);
    }
}

impl<T: Real> Coupled<T> {
    /// Writes the membrane as .vtp (node velocity and force, per-face I1, I2 and area ratio),
    /// shifted by a multiple of nx so that its centre lies in the periodic domain.
    pub fn write_membrane_vtp(&self, path: &Path) -> std::io::Result<()> {
        let cap = &self.capsule;
        let nx = self.fluid.geometry().nx as f64;
        let shift = (self.com()[0] / nx).floor() * nx;
        let pts: Vec<[f64; 3]> = cap.x.iter().map(|p| [p[0] - shift, p[1], p[2]]).collect();
        let mut f = vec![[0.0; 3]; pts.len()];
        cap.membrane.forces(&cap.x, &mut f);
        let mut inv = vec![[0.0; 2]; cap.membrane.faces().len()];
        cap.membrane.strain_invariants(&cap.x, &mut inv);
        let vel: Vec<f64> = cap.u.iter().flatten().copied().collect();
        let force: Vec<f64> = f.iter().flatten().copied().collect();
        let i1: Vec<f64> = inv.iter().map(|v| v[0]).collect();
        let i2: Vec<f64> = inv.iter().map(|v| v[1]).collect();
        vtk::write_vtp(
            path,
            &pts,
            cap.membrane.faces(),
            &[
                Array::new("velocity", 3, Data::F64(&vel)),
                Array::new("force", 3, Data::F64(&force)),
            ],
            &[
                Array::new("I1", 1, Data::F64(&i1)),
                Array::new("I2", 1, Data::F64(&i2)),
            ],
        )
    }
}
