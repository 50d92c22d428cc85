//! The checkpoint file `DIR/checkpoint.bin` of a coupled run: a magic, a JSON header (the config,
//! the time, the sizes and the run state), the membrane nodes' positions and velocities, the raw
//! populations, and an FNV-1a checksum of everything before it.

use std::path::Path;

use serde::{Deserialize, Serialize};
use squeeze_lattice::{Lattice, Precision, Real};
use squeeze_limits::hash::fnv1a;

use crate::config::RunConfig;
use crate::coupled::{precision_of, AnyCoupled, Coupled, RunState};
use crate::SimError;

pub(crate) const CHECKPOINT: &str = "checkpoint.bin";
/// Version 4: written by the physics of [`crate::PHYSICS_VERSION`] 4 (interpolated walls, wall
/// repulsion and contact, the volume control's pressure, the stuck rule's state). Version 3
/// files come from physics 3, whose configs without `wall_contact` or `volume_control_time`
/// meant neither; version 2 files from the staircase walls (a config without `walls` there
/// meant the staircase); version 1 files hold the vertices in the icosphere's own order: none
/// of them can be resumed.
const MAGIC: &[u8; 8] = b"SQZCKPT4";
const MAGIC_OLD: [&[u8; 8]; 3] = [b"SQZCKPT1", b"SQZCKPT2", b"SQZCKPT3"];

#[derive(Serialize, Deserialize)]
struct CheckpointHeader {
    config: RunConfig,
    time: u64,
    precision: Precision,
    vertices: usize,
    populations: usize,
    state: RunState,
    /// The volume control's pressure ([`crate::coupled::VolumeControl`]; 0 when it is off).
    #[serde(default)]
    volume_pressure: f64,
}

pub(crate) fn write_checkpoint<T: Real>(
    path: &Path,
    cfg: &RunConfig,
    sim: &Coupled<T>,
    state: &RunState,
) -> Result<(), SimError> {
    // The populations in the dense layout, whatever the lattice's own, so a checkpoint reads
    // back into either layout.
    let populations = sim.fluid.export();
    let raw_len = populations.len();
    let header = CheckpointHeader {
        config: cfg.clone(),
        time: sim.time(),
        precision: precision_of::<T>(),
        vertices: sim.capsule.x.len(),
        populations: raw_len,
        state: state.clone(),
        volume_pressure: sim.capsule.volume.pressure,
    };
    let json = serde_json::to_vec(&header).expect("checkpoint header serialises");
    let mut b = Vec::with_capacity(64 + json.len() + 48 * header.vertices + 8 * raw_len);
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&(json.len() as u64).to_le_bytes());
    b.extend_from_slice(&json);
    for v in sim.capsule.x.iter().chain(&sim.capsule.u).flatten() {
        b.extend_from_slice(&v.to_le_bytes());
    }
    populations.iter().for_each(|v| v.write_le(&mut b));
    let h = fnv1a(&b);
    b.extend_from_slice(&h.to_le_bytes());
    squeeze_limits::fsx::write_atomic(path, &b).map_err(|e| SimError::io(path, e))
}

fn bad_checkpoint(path: &Path, why: &str) -> SimError {
    SimError::io(
        path,
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not a valid checkpoint: {why}"),
        ),
    )
}

/// The config saved in `DIR/checkpoint.bin` (checked in full when the run resumes).
pub fn read_checkpoint_config(dir: &Path) -> Result<RunConfig, SimError> {
    Ok(read_checkpoint(dir)?.0)
}

/// Reads `DIR/checkpoint.bin`: the config it was written with, the simulation and the run state.
pub fn read_checkpoint(dir: &Path) -> Result<(RunConfig, AnyCoupled, RunState), SimError> {
    let path = dir.join(CHECKPOINT);
    let b = std::fs::read(&path).map_err(|e| SimError::io(&path, e))?;
    if b.len() >= 8 && MAGIC_OLD.iter().any(|m| &b[..8] == *m) {
        return Err(bad_checkpoint(
            &path,
            "written by an earlier squeeze, whose walls, wall contact, volume control or mesh \
             numbering differ; this one cannot resume it (start the run again)",
        ));
    }
    if b.len() < 24 || &b[..8] != MAGIC {
        return Err(bad_checkpoint(&path, "wrong magic"));
    }
    let (body, tail) = b.split_at(b.len() - 8);
    if fnv1a(body) != u64::from_le_bytes(tail.try_into().expect("8 bytes")) {
        return Err(bad_checkpoint(
            &path,
            "checksum mismatch (truncated or corrupted)",
        ));
    }
    let hlen = u64::from_le_bytes(body[8..16].try_into().expect("8 bytes"));
    let hlen = match usize::try_from(hlen) {
        Ok(h) if h <= body.len() - 16 => h,
        _ => {
            return Err(bad_checkpoint(
                &path,
                &format!(
                    "header length {hlen} exceeds the {} bytes of the file",
                    b.len()
                ),
            ))
        }
    };
    let header: CheckpointHeader = serde_json::from_slice(&body[16..16 + hlen])
        .map_err(|e| bad_checkpoint(&path, &e.to_string()))?;
    let cfg = header.config;
    let geom = cfg.validate()?;
    let container = cfg
        .container
        .as_ref()
        .ok_or_else(|| bad_checkpoint(&path, "no container"))?;
    let mut sim = AnyCoupled::new(&geom, &cfg.fluid, container)?;
    let data = &body[16 + hlen..];
    let (nv, np, t) = (header.vertices, header.populations, header.time);
    let p = header.volume_pressure;
    match &mut sim {
        AnyCoupled::F64(s) => restore(s, data, nv, np, header.precision, t, p, &path)?,
        AnyCoupled::F32(s) => restore(s, data, nv, np, header.precision, t, p, &path)?,
    }
    Ok((cfg, sim, header.state))
}

/// Fills a fresh run's nodes, volume-control pressure and populations from a checkpoint's
/// data (after the header) and its header's pressure.
fn restore<T: Real>(
    sim: &mut Coupled<T>,
    body: &[u8],
    nv: usize,
    populations: usize,
    precision: Precision,
    time: u64,
    volume_pressure: f64,
    path: &Path,
) -> Result<(), SimError> {
    sim.capsule.volume.pressure = volume_pressure;
    let mut pos = 0;
    let width = match precision {
        Precision::F64 => f64::BYTES,
        Precision::F32 => f32::BYTES,
    };
    let expected = nv
        .checked_mul(48)
        .and_then(|v| width.checked_mul(populations)?.checked_add(v))
        .and_then(|v| v.checked_add(pos));
    if nv != sim.capsule.x.len() || expected != Some(body.len()) {
        return Err(bad_checkpoint(path, "sizes do not match the config"));
    }
    let f64_at = |pos: &mut usize| {
        let v = f64::from_le_bytes(body[*pos..*pos + 8].try_into().expect("8 bytes"));
        *pos += 8;
        v
    };
    for k in 0..nv {
        sim.capsule.x[k] = [f64_at(&mut pos), f64_at(&mut pos), f64_at(&mut pos)];
    }
    for k in 0..nv {
        sim.capsule.u[k] = [f64_at(&mut pos), f64_at(&mut pos), f64_at(&mut pos)];
    }
    let data = &body[pos..];
    restore_populations(&mut sim.fluid, data, time, path)
}

/// Restores the populations of `l` from their little-endian bytes `data` and the time.
fn restore_populations<T: Real>(
    l: &mut Lattice<T>,
    data: &[u8],
    time: u64,
    path: &Path,
) -> Result<(), SimError> {
    let v: Vec<T> = data.chunks_exact(T::BYTES).map(T::read_le).collect();
    l.import(&v, time).map_err(|why| {
        bad_checkpoint(
            path,
            &format!(
                "population count: {why} (written for another grid or by another squeeze version)"
            ),
        )
    })
}
