//! Coupled runs: a capsule carried by the fluid through the channel (explicit immersed boundary).
//!
//! One step, from the state at time t (node positions x, fluid populations):
//! 1. membrane forces F(x), the volume control's pressure, the wall repulsion and the external
//!    force, if any; then the wall contact takes the inward part of F at the nodes on the wall;
//! 2. clear the force field where the previous step spread, spread F with the kernel;
//! 3. one lattice Boltzmann step (Guo forcing picks the field up in the collision, and the
//!    forced registers store the velocity u = (sum f c + F/2)/rho that the collision used);
//! 4. interpolate that velocity, the fluid's at time t with the half-force of F(x(t)), at x;
//! 5. move the nodes, x += u (dt = 1, forward Euler), and check them.

use std::io::Write as _;
use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use squeeze_lattice::{FieldStep, FluidConfig, Geometry, Lattice, Neck, Precision, Real};
use squeeze_membrane::{frequency_for_faces, icosphere, Edge, Energies, Membrane};

use crate::checkpoint::{read_checkpoint, write_checkpoint, CHECKPOINT};
use crate::config::{ContainerConfig, RunConfig};
use crate::coupling::walls::{move_node, norm};
use crate::coupling::{max_fluid_speed, Kernel, WallRepulsion, Window};
use crate::outputs::{record_shapes, snapshot, Outputs, Sample, Shape, CSV_HEADER};
use crate::rules::{NeckSpan, Outcome, Rules, Tracker};
use crate::{Progress, SimError};

/// Largest fluid speed (lattice units) before a run is declared unstable.
pub const MAX_FLUID_SPEED: f64 = 0.1;

const ADVICE: &str =
    "lower the body force, raise tau, or use a finer mesh (more faces) / a larger capsule";

/// The membrane and its node state.
pub struct Capsule {
    pub membrane: Membrane,
    pub kernel: Kernel,
    /// Node positions (unwrapped: x grows past nx as the capsule moves on).
    pub x: Vec<[f64; 3]>,
    /// Node velocities interpolated in the last step.
    pub u: Vec<[f64; 3]>,
    /// Nodal forces of the last step (membrane plus external).
    pub f: Vec<[f64; 3]>,
    /// External force per node.
    pub external: [f64; 3],
    pub energies: Energies,
    /// Nodes held back at a wall in the last step (see `Coupled::step`).
    pub contacts: usize,
    /// The wall's short-range repulsion (see [`WallRepulsion`]).
    pub wall: WallRepulsion,
    /// The volume control (see [`VolumeControl`]).
    pub volume: VolumeControl,
    edges: Vec<Edge>,
    dihedral: Vec<f64>,
}

/// The volume penalty's integral part: a uniform pressure `p` on the membrane that grows by
/// `-kappa_V (V - V0)/V0 / T` each step (the penalty `-kappa_V (V - V0)/V0` is its
/// proportional part). The lattice Boltzmann fluid inside is weakly compressible
/// (`p = c_s^2 rho`) and the coupling lets a little fluid through the membrane, so the penalty
/// alone holds a squeezed capsule below V0 by `P / (c_s^2 + kappa_V)` for a tension pressure
/// P; the integral part takes that load instead, and the volume returns to V0.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VolumeControl {
    /// Integral time T in steps (0: off).
    pub time: f64,
    /// The pressure `p` now (energy / volume; positive outward).
    pub pressure: f64,
}

impl VolumeControl {
    /// Adds the pressure's forces for the positions `x` whose volume is `volume`, then
    /// advances the pressure by that volume's error.
    fn apply(&mut self, membrane: &Membrane, x: &[[f64; 3]], volume: f64, f: &mut [[f64; 3]]) {
        if self.time == 0.0 {
            return;
        }
        membrane.add_pressure(x, self.pressure, f);
        let v0 = membrane.reference_volume();
        self.pressure -= membrane.moduli().kappa_v * (volume - v0) / v0 / self.time;
    }
}

/// Wall-clock seconds spent in each phase of [`Coupled::step`], summed over the steps (the
/// summary reports them per step, so a user sees where a run's time goes).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct PhaseTimes {
    /// Membrane forces, side by side with the window fit (clear and stencils).
    pub forces_and_fit: f64,
    /// Spreading the forces onto the window and adding them to the lattice force field.
    pub spread: f64,
    /// The lattice Boltzmann step.
    pub fluid: f64,
    /// Fluid velocity at the window cells.
    pub sample: f64,
    /// Interpolation to the nodes, the wall check and the node update.
    pub advect: f64,
    pub steps: u64,
}

impl PhaseTimes {
    /// Average seconds per step of each phase.
    pub fn per_step(&self) -> PhaseTimes {
        let n = self.steps.max(1) as f64;
        PhaseTimes {
            forces_and_fit: self.forces_and_fit / n,
            spread: self.spread / n,
            fluid: self.fluid / n,
            sample: self.sample / n,
            advect: self.advect / n,
            steps: self.steps,
        }
    }

    /// Everything but the fluid step, per step.
    pub fn coupling_per_step(&self) -> f64 {
        let p = self.per_step();
        p.forces_and_fit + p.spread + p.sample + p.advect
    }
}

/// Fluid plus capsule, the fluid's populations stored as `T` (f64 or f32; [`AnyCoupled`] picks
/// one from the config).
pub struct Coupled<T: Real> {
    pub fluid: Lattice<T>,
    pub capsule: Capsule,
    pub window: Window,
    fitted: bool,
    /// Time per phase since construction (or the last [`Coupled::reset_times`]).
    pub times: PhaseTimes,
}

/// Runs `work` on the rayon pool (on the calling thread when it is one of the pool's) with the
/// pool's other threads kept awake until it returns.
///
/// Why: a rayon thread that finds no work for a few tens of microseconds goes to sleep, and
/// waking it takes 30-40 µs on a virtual machine, longer than many of the coupled step's
/// parallel phases (30-100 µs), so without this the other thread slept through them and the
/// calling thread did their work alone (docs/simulation.md, Parallel work). How: each other
/// thread takes a job that asks the pool for work (`rayon::yield_now`) until `work` is done,
/// yielding to the operating system between jobs so that pools sharing cores lose little; a
/// job taken by the calling thread itself returns at once. No value depends on it.
///
/// No waiting job can be taken by a thread that is inside one of the work's jobs: thieves
/// take the oldest job of a queue first, and the waiting jobs are queued before the work
/// starts. On three or more threads the first thread to wake takes the other waiting jobs
/// itself, so one other thread is kept awake and the rest sleep and are woken as without it.
pub fn with_pool_awake<R: Send>(work: impl FnOnce() -> R + Send) -> R {
    use std::sync::atomic::{AtomicBool, Ordering};
    /// Ends the waiting jobs also when `work` panics (the scope waits for them).
    struct Done<'a>(&'a AtomicBool);
    impl Drop for Done<'_> {
        fn drop(&mut self) {
            self.0.store(true, Ordering::Release);
        }
    }
    let others = rayon::current_num_threads().saturating_sub(1);
    let done = AtomicBool::new(false);
    rayon::scope(|s| {
        let caller = rayon::current_thread_index();
        let done = &done;
        for _ in 0..others {
            s.spawn(move |_| {
                if rayon::current_thread_index() == caller {
                    return;
                }
                while !done.load(Ordering::Acquire) {
                    if rayon::yield_now() != Some(rayon::Yield::Executed) {
                        // (To the OS, not a spin: a thread of another pool that shares the
                        // core gets it, and with none the call returns at once.)
                        std::thread::yield_now();
                    }
                }
            });
        }
        let _done = Done(done);
        work()
    })
}

fn unstable(step: u64, cause: String) -> SimError {
    SimError::Unstable {
        step,
        cause,
        advice: ADVICE.into(),
    }
}

/// The precision that `T` stores.
pub fn precision_of<T: Real>() -> Precision {
    if std::any::TypeId::of::<T>() == std::any::TypeId::of::<f64>() {
        Precision::F64
    } else {
        Precision::F32
    }
}

/// A coupled run in the precision its config asks for: the one place that turns
/// `fluid.precision` into a type. Everything below it is generic over [`Real`].
pub enum AnyCoupled {
    F64(Coupled<f64>),
    F32(Coupled<f32>),
}

impl AnyCoupled {
    /// [`Coupled::new`] with the lattice precision of `fluid_cfg.precision`.
    pub fn new(
        geom: &Geometry,
        fluid_cfg: &FluidConfig,
        c: &ContainerConfig,
    ) -> Result<Self, SimError> {
        Ok(match fluid_cfg.precision {
            Precision::F64 => AnyCoupled::F64(Coupled::new(geom, fluid_cfg, c)?),
            Precision::F32 => AnyCoupled::F32(Coupled::new(geom, fluid_cfg, c)?),
        })
    }

    pub fn time(&self) -> u64 {
        match self {
            AnyCoupled::F64(s) => s.time(),
            AnyCoupled::F32(s) => s.time(),
        }
    }

    /// [`Coupled::step`] (the run's code, compiled in this crate, whatever calls it).
    pub fn step(&mut self) -> Result<(), SimError> {
        match self {
            AnyCoupled::F64(s) => s.step(),
            AnyCoupled::F32(s) => s.step(),
        }
    }

    /// [`Coupled::com`].
    pub fn com(&self) -> [f64; 3] {
        match self {
            AnyCoupled::F64(s) => s.com(),
            AnyCoupled::F32(s) => s.com(),
        }
    }
}

impl<T: Real> Coupled<T> {
    /// Builds the fluid at rest and the spherical capsule at its initial position. The config's
    /// `fluid.precision` must be `T`'s ([`AnyCoupled::new`] picks `T` from it).
    pub fn new(
        geom: &Geometry,
        fluid_cfg: &FluidConfig,
        c: &ContainerConfig,
    ) -> Result<Self, SimError> {
        let coll = fluid_cfg.validate()?;
        c.validate(geom, fluid_cfg.tau)?;
        if fluid_cfg.precision != precision_of::<T>() {
            return Err(squeeze_lattice::ConfigError::new(
                "fluid.precision",
                format!(
                    "{:?} asked for, but this run stores {}",
                    fluid_cfg.precision,
                    T::NAME
                ),
            )
            .into());
        }
        let mut fluid = Lattice::<T>::with_layout(
            geom,
            fluid_cfg.tau,
            coll,
            fluid_cfg.body_force,
            fluid_cfg.pattern,
            fluid_cfg.layout,
        );
        fluid.enable_force_field();
        let freq = frequency_for_faces(c.faces).expect("validated face count");
        let centre = c.centre(geom);
        // Vertices numbered along z: the halves of the per-node work (interpolation and
        // update) then fall on either side of the plane where the spreading, the sweep's
        // forced rows and the velocity read are cut (`Window::split_plane`), each thread
        // working on the same part of space in every phase.
        let mesh = icosphere(freq, c.radius)
            .sorted_along(2)
            .map_vertices(|p| [p[0] + centre[0], p[1] + centre[1], p[2] + centre[2]]);
        let membrane = Membrane::new(&mesh, c.moduli())
            .map_err(|e| squeeze_lattice::ConfigError::new("container", e.to_string()))?;
        let n = membrane.n_vertices();
        let edges = membrane.edges().to_vec();
        let external = c.external_force.map(|v| v / n as f64);
        let capsule = Capsule {
            energies: membrane.energies(&mesh.vertices),
            membrane,
            kernel: c.kernel,
            x: mesh.vertices.clone(),
            u: vec![[0.0; 3]; n],
            f: vec![[0.0; 3]; n],
            external,
            contacts: 0,
            wall: WallRepulsion {
                range: c.wall_range,
                stiffness: c.wall_stiffness,
                contact: c.wall_contact,
            },
            volume: VolumeControl {
                time: c.volume_control_steps(fluid_cfg.tau),
                pressure: 0.0,
            },
            dihedral: vec![0.0; edges.len()],
            edges,
        };
        Ok(Coupled {
            fluid,
            capsule,
            window: Window::default(),
            fitted: false,
            times: PhaseTimes::default(),
        })
    }

    pub fn time(&self) -> u64 {
        self.fluid.time()
    }

    /// One coupled step (see the module docs). Errors are instabilities.
    ///
    /// The step's half-dozen parallel phases are short (tens of microseconds): called from a
    /// thread outside the rayon pool, each would be handed to the pool and waited for, one
    /// wake-up per phase. The whole step is handed over once instead, and its phases then run
    /// on the pool's own threads, which [`with_pool_awake`] keeps from falling asleep between
    /// the phases.
    pub fn step(&mut self) -> Result<(), SimError> {
        with_pool_awake(|| self.step_on_pool(false))
    }

    /// [`Coupled::step`] for a step whose fluid nobody looks at before the next one (no
    /// sample, snapshot or velocity read): its collisions zero the force field as they read it
    /// ([`FieldStep::consume`]), so the next step need not clear it. The capsule and the
    /// populations move exactly as in [`Coupled::step`]; only [`Lattice::force_field`] and
    /// [`Lattice::step_velocity`] are not left for a reader.
    pub fn step_unobserved(&mut self) -> Result<(), SimError> {
        with_pool_awake(|| self.step_on_pool(true))
    }

    fn step_on_pool(&mut self, consume: bool) -> Result<(), SimError> {
        let t0 = Instant::now();
        let cap = &mut self.capsule;
        // The membrane forces and the window (which depends on the positions only) are
        // independent: compute them side by side.
        let (window, fluid, fitted) = (&mut self.window, &mut self.fluid, self.fitted);
        let (x, f, membrane, volume) = (&cap.x, &mut cap.f, &cap.membrane, &mut cap.volume);
        let (wall, geom) = (cap.wall, fluid.geometry().clone());
        let (energies, ()) = rayon::join(
            || {
                let e = membrane.forces(x, f);
                volume.apply(membrane, x, e.mesh_volume, f);
                wall.add(&geom, x, f);
                if cap.external != [0.0; 3] {
                    for f in f.iter_mut() {
                        for a in 0..3 {
                            f[a] += cap.external[a];
                        }
                    }
                }
                wall.hold(&geom, x, f);
                e
            },
            || {
                if fitted {
                    window.clear_in(fluid);
                }
                window.fit(cap.kernel, x, fluid.geometry(), fluid.solid_mask());
            },
        );
        cap.energies = energies;
        let t1 = Instant::now();
        self.window
            .spread_to(cap.kernel, &cap.x, &cap.f, &mut self.fluid);
        self.fitted = true;
        let split_row = self.window.split_row(self.fluid.geometry());
        let t2 = Instant::now();
        self.fluid.step_with(FieldStep { consume, split_row });
        let t3 = Instant::now();
        let step = self.fluid.time();
        // The velocity the collision used at the window's cells (Guo's velocity at time t, with
        // the half-force of the field just spread), and its largest value.
        let wmax = self.window.read_step_velocity(&self.fluid);
        let t4 = Instant::now();
        let times = &mut self.times;
        times.forces_and_fit += (t1 - t0).as_secs_f64();
        times.spread += (t2 - t1).as_secs_f64();
        times.fluid += (t3 - t2).as_secs_f64();
        times.sample += (t4 - t3).as_secs_f64();
        times.steps += 1;
        if wmax.is_nan() {
            return Err(unstable(
                step,
                "NaN in the fluid velocity next to the membrane".into(),
            ));
        }
        if wmax > MAX_FLUID_SPEED {
            return Err(unstable(
                step,
                format!(
                    "fluid speed {wmax:.3e} next to the membrane exceeds {MAX_FLUID_SPEED}{}",
                    self.where_fastest()
                ),
            ));
        }
        // Interpolation and node update, one node at a time in parallel (each node's update
        // reads only its own position and the window): the same values whatever the thread
        // count, and the first failing node in vertex order is the one reported.
        let (window, kernel) = (&self.window, cap.kernel);
        let geom = self.fluid.geometry();
        let result = cap
            .x
            .par_iter_mut()
            .zip(cap.u.par_iter_mut())
            .enumerate()
            .map(|(v, (x, u))| {
                *u = window.interpolate_one(kernel, v, *x);
                move_node(geom, window, v, x, u)
            })
            .reduce(
                || Ok(0),
                |a, b| match (a, b) {
                    (Ok(a), Ok(b)) => Ok(a + b),
                    (Err(a), Err(b)) => Err(if a.0 <= b.0 { a } else { b }),
                    (Err(e), Ok(_)) | (Ok(_), Err(e)) => Err(e),
                },
            );
        match result {
            Ok(contacts) => cap.contacts = contacts,
            Err((_, cause)) => return Err(unstable(step, cause)),
        }
        self.times.advect += t4.elapsed().as_secs_f64();
        Ok(())
    }

    /// Where the fastest fluid next to the membrane is: its lattice point, the nearest membrane
    /// node, that node's distance from the wall and the share of its kernel on fluid cells.
    fn where_fastest(&self) -> String {
        let Some((p, speed)) = self.window.fastest_cell() else {
            return String::new();
        };
        let pf = p.map(|c| c as f64);
        let d2 = |x: &[f64; 3]| (0..3).map(|a| (x[a] - pf[a]).powi(2)).sum::<f64>();
        let Some((v, x)) = self
            .capsule
            .x
            .iter()
            .enumerate()
            .min_by(|a, b| d2(a.1).total_cmp(&d2(b.1)))
        else {
            return String::new();
        };
        let geom = self.fluid.geometry();
        let (yc, zc) = geom.axis();
        format!(
            " (fastest cell ({}, {}, {}) at {speed:.3e}, r = {:.2} from the axis; nearest membrane node {v} at ({:.2}, {:.2}, {:.2}), {:.2} away, r = {:.2}, wall distance {:.2}, kernel weight on fluid {:.2}, node speed {:.3e})",
            p[0],
            p[1],
            p[2],
            ((pf[1] - yc).powi(2) + (pf[2] - zc).powi(2)).sqrt(),
            x[0],
            x[1],
            x[2],
            d2(x).sqrt(),
            ((x[1] - yc).powi(2) + (x[2] - zc).powi(2)).sqrt(),
            geom.wall_distance(*x).0,
            self.window.fluid_weight(self.capsule.kernel, *x),
            norm(self.capsule.u[v]),
        )
    }

    /// Restarts the per-phase clocks.
    pub fn reset_times(&mut self) {
        self.times = PhaseTimes::default();
    }

    /// Mesh sanity: no collapsed (area below 1% of the reference) or folded (dihedral angle
    /// above 115 degrees, i.e. a triangle flipped against its neighbour) triangles.
    pub fn check_mesh(&mut self) -> Result<(), SimError> {
        let step = self.time();
        let cap = &mut self.capsule;
        for (k, face) in cap.membrane.faces().iter().enumerate() {
            let [a, b, c] = face.map(|i| cap.x[i as usize]);
            let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let n = [
                e1[1] * e2[2] - e1[2] * e2[1],
                e1[2] * e2[0] - e1[0] * e2[2],
                e1[0] * e2[1] - e1[1] * e2[0],
            ];
            let ratio = 0.5 * norm(n) / cap.membrane.reference_face_area(k);
            if !(ratio >= 0.01) {
                return Err(unstable(
                    step,
                    format!("triangle {k} collapsed to {ratio:.2e} of its reference area"),
                ));
            }
        }
        cap.membrane.dihedral_angles(&cap.x, &mut cap.dihedral);
        if let Some(e) = cap.dihedral.iter().position(|t| !(t.abs() <= 2.0)) {
            let ed = cap.edges[e];
            return Err(unstable(
                step,
                format!(
                    "inverted triangle: faces at edge {}-{} fold by {:.0} degrees",
                    ed.i,
                    ed.j,
                    cap.dihedral[e].to_degrees()
                ),
            ));
        }
        Ok(())
    }

    /// Mean node position.
    pub fn com(&self) -> [f64; 3] {
        mean(&self.capsule.x)
    }
    /// Mean node velocity.
    pub fn com_velocity(&self) -> [f64; 3] {
        mean(&self.capsule.u)
    }
    /// Largest and smallest node x.
    pub fn front_rear(&self) -> (f64, f64) {
        self.capsule
            .x
            .iter()
            .fold((f64::MIN, f64::MAX), |(f, r), p| (f.max(p[0]), r.min(p[0])))
    }

    /// All observables of the current state.
    pub fn sample(&self) -> Sample {
        let cap = &self.capsule;
        let e = cap.membrane.energies(&cap.x);
        let (front, rear) = self.front_rear();
        Sample {
            step: self.time(),
            com: self.com(),
            vel: self.com_velocity(),
            area: e.mesh_area,
            volume: e.mesh_volume,
            strain: e.strain,
            bending: e.bending,
            e_volume: e.volume,
            e_area: e.area,
            e_area_local: e.area_local,
            total: e.total,
            max_node_speed: cap.u.iter().map(|&u| norm(u)).fold(0.0, f64::max),
            max_fluid_speed: max_fluid_speed(&self.fluid),
            front,
            rear,
        }
    }
}

fn mean(v: &[[f64; 3]]) -> [f64; 3] {
    let mut s = [0.0; 3];
    for p in v {
        for a in 0..3 {
            s[a] += p[a];
        }
    }
    s.map(|c| c / v.len() as f64)
}

/// Everything a run accumulates besides fluid and capsule (saved in checkpoints).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct RunState {
    pub samples: Vec<Sample>,
    pub tracker: Tracker,
    /// (time, file, part) of the .pvd collection.
    pub pvd: Vec<(f64, String, usize)>,
    pub shapes: Vec<Shape>,
    /// Bit k set: shape instant k has been recorded.
    pub shape_marks: u32,
    pub volume0: f64,
    pub max_volume_drift: f64,
}

/// Details of an unstable end.
#[derive(Clone, Debug, Serialize)]
pub struct UnstableInfo {
    pub step: u64,
    pub cause: String,
    pub advice: String,
}

/// The `summary.json` of a coupled run.
#[derive(Clone, Debug, Serialize)]
pub struct CoupledSummary {
    pub squeeze_version: &'static str,
    /// [`crate::PHYSICS_VERSION`].
    pub physics_version: u32,
    pub kind: &'static str,
    /// pass, stuck, unstable or undecided.
    pub outcome: String,
    /// The rule that fired, in words.
    pub stop_rule: String,
    pub steps: u64,
    /// Smallest centre-of-mass x velocity while any part is inside the neck.
    pub v_min: Option<f64>,
    pub v_min_step: Option<u64>,
    /// Free-flow (approach) speed the stuck rule compares with.
    pub v_free: f64,
    pub entry_step: Option<u64>,
    pub exit_step: Option<u64>,
    /// Steps from the front reaching the neck entry to the rear leaving the exit.
    pub passage_time: Option<u64>,
    pub final_com: [f64; 3],
    pub final_velocity: [f64; 3],
    pub volume0: f64,
    /// (V(end) - V0)/V0.
    pub volume_drift: f64,
    /// Largest |V - V0|/V0 over the samples.
    pub max_volume_drift: f64,
    /// The volume control's integral time in steps (0: off) and its pressure at the end.
    pub volume_control_time: f64,
    pub volume_control_pressure: f64,
    pub unstable: Option<UnstableInfo>,
    /// Million fluid-node updates per second since this process started or resumed the run.
    pub mlups: f64,
    pub wall_seconds: f64,
    /// Seconds per step of each phase of the coupled step, since this process started or resumed
    /// the run.
    pub phase_seconds: PhaseTimes,
    pub threads: usize,
    pub resumed_from: Option<u64>,
    pub fluid_nodes: usize,
    pub vertices: usize,
    pub faces: usize,
    pub config: RunConfig,
    pub geometry: Geometry,
    /// The neck's inscribed and area-equivalent radius as the fluid sees it
    /// ([`Geometry::neck_radii`]: the true radius with interpolated walls).
    pub neck_inscribed_radius: Option<f64>,
    pub neck_area_radius: Option<f64>,
    /// Outputs that could not be written after summary.json was (a failed plot); the run's
    /// result stands.
    #[serde(skip)]
    pub warnings: Vec<String>,
}

/// The neck span for the stop rules.
pub fn neck_span(geom: &Geometry) -> Option<NeckSpan> {
    match geom.neck {
        Neck::Finite { length, entry, .. } => Some(NeckSpan {
            x_in: entry as f64 - 0.5,
            x_out: (entry + length) as f64 - 0.5,
        }),
        _ => None,
    }
}

/// Where a coupled run starts.
pub enum Start {
    Fresh,
    /// Continue from `DIR/checkpoint.bin` in the output folder.
    Resume,
    /// Continue from the checkpoint with `run.max_steps` raised to this many steps (a run that
    /// ended `undecided`, given more time); must lie beyond the checkpoint's step.
    ResumeUntil(u64),
}

/// Runs a capsule through the channel and writes `timeseries.csv`, `summary.json`, VTK
/// snapshots with `run.pvd`, `trajectory.png`, `shape.png` and checkpoints into `out`.
///
/// An unstable run writes everything up to the failure (summary with outcome `unstable`) and
/// returns `SimError::Unstable`.
pub fn run_coupled(
    cfg: &RunConfig,
    out: &Path,
    start: Start,
    progress: &mut dyn FnMut(&Progress),
) -> Result<CoupledSummary, SimError> {
    std::fs::create_dir_all(out).map_err(|e| SimError::io(out, e))?;
    // Temporary files of a killed earlier run (a half-written checkpoint) are of no use.
    squeeze_limits::fsx::clean_stale_temps(out);
    let (cfg, sim, state, resumed_from) = match start {
        Start::Fresh => {
            let geom = cfg.validate()?;
            let c = cfg.container.as_ref().ok_or_else(|| {
                squeeze_lattice::ConfigError::new(
                    "container",
                    "a coupled run needs a [container] table",
                )
            })?;
            let sim = AnyCoupled::new(&geom, &cfg.fluid, c)?;
            // A checkpoint left by an earlier run in this folder must not be resumed later.
            let stale = out.join(CHECKPOINT);
            if stale.exists() {
                std::fs::remove_file(&stale).map_err(|e| SimError::io(&stale, e))?;
            }
            (cfg.clone(), sim, RunState::default(), None)
        }
        Start::Resume | Start::ResumeUntil(_) => {
            let (mut c, sim, st) = read_checkpoint(out)?;
            let t = sim.time();
            if let Start::ResumeUntil(n) = start {
                if n <= t {
                    return Err(squeeze_lattice::ConfigError::new(
                        "--max-steps",
                        format!(
                            "must be larger than the checkpoint's step {t} (got {n}); the run \
                             continues from there"
                        ),
                    )
                    .into());
                }
                c.run.max_steps = n;
            }
            (c, sim, st, Some(t))
        }
    };
    // The precision's one dispatch: the run itself is generic over it.
    match sim {
        AnyCoupled::F64(sim) => run_on(cfg, sim, state, resumed_from, out, progress),
        AnyCoupled::F32(sim) => run_on(cfg, sim, state, resumed_from, out, progress),
    }
}

/// The rest of [`run_coupled`], in the precision `T` of the run's lattice.
fn run_on<T: Real>(
    cfg: RunConfig,
    mut sim: Coupled<T>,
    mut state: RunState,
    resumed_from: Option<u64>,
    out: &Path,
    progress: &mut dyn FnMut(&Progress),
) -> Result<CoupledSummary, SimError> {
    let csv_path = out.join("timeseries.csv");
    let geom = cfg.validate()?;
    let rc = cfg.run.clone();
    let neck = neck_span(&geom);
    let rules = Rules {
        neck,
        radius: cfg.container.as_ref().map_or(1.0, |c| c.radius),
        stuck_advance: rc.stuck_advance,
        stuck_time: rc.stuck_time,
    };
    // timeseries.csv: rewritten from the saved samples on resume, so that it ends where the
    // checkpoint does.
    {
        let mut text = String::from(CSV_HEADER);
        text.push('\n');
        for s in &state.samples {
            text.push_str(&s.csv_row());
            text.push('\n');
        }
        squeeze_limits::fsx::write_atomic(&csv_path, text.as_bytes())
            .map_err(|e| SimError::io(&csv_path, e))?;
    }
    let csv = std::fs::OpenOptions::new()
        .append(true)
        .open(&csv_path)
        .map_err(|e| SimError::io(&csv_path, e))?;
    let mut o = Outputs {
        dir: out.to_path_buf(),
        csv,
    };
    let mut fired: Option<(Outcome, String)> = None;
    let mut failure: Option<SimError> = None;
    if resumed_from.is_none() {
        let s = sim.sample();
        state.volume0 = s.volume;
        o.row(&s)?;
        record_shapes(&sim, &mut state, neck, &s);
        state.samples.push(s);
        snapshot(&cfg, &sim, &mut state, &o)?;
    }
    let t0 = sim.time();
    let start_clock = Instant::now();
    while sim.time() < rc.max_steps {
        // A step whose fluid nobody looks at afterwards lets its collisions zero the force
        // field as they read it, so the next step need not clear it (`Coupled::
        // step_unobserved`); before a sample, a snapshot or the last step the field stays,
        // since the fluid velocities reported (Guo's, with half the force) use it.
        let next = sim.time() + 1;
        let observed = next.is_multiple_of(rc.sample_interval)
            || (cfg.output.vtk_interval > 0 && next.is_multiple_of(cfg.output.vtk_interval))
            || next >= rc.max_steps;
        let stepped = if observed {
            sim.step()
        } else {
            sim.step_unobserved()
        };
        if let Err(e) = stepped {
            failure = Some(e);
            break;
        }
        let step = sim.time();
        if step.is_multiple_of(rc.sample_interval) {
            if let Err(e) = sim.check_mesh() {
                failure = Some(e);
                break;
            }
            let s = sim.sample();
            o.row(&s)?;
            let change = ((s.volume - state.volume0) / state.volume0).abs();
            state.max_volume_drift = state.max_volume_drift.max(change);
            record_shapes(&sim, &mut state, neck, &s);
            fired = state
                .tracker
                .update(&rules, step, s.front, s.rear, s.vel[0]);
            let fast = s.max_fluid_speed;
            state.samples.push(s);
            if !(fast <= MAX_FLUID_SPEED) {
                failure = Some(unstable(
                    step,
                    format!("fluid speed {fast:.3e} exceeds {MAX_FLUID_SPEED} (or NaN)"),
                ));
                break;
            }
            if !(change <= rc.max_volume_change) {
                failure = Some(unstable(
                    step,
                    format!(
                        "the capsule's volume has changed by {:.1} % of its initial volume, more \
                         than run.max_volume_change = {}: the membrane leaks, as where it is \
                         pressed onto a wall",
                        100.0 * change,
                        rc.max_volume_change
                    ),
                ));
                break;
            }
            if matches!(fired, Some((Outcome::Pass, _))) && !rc.stop_on_pass {
                fired = None;
            }
            if fired.is_some() {
                break;
            }
        }
        if cfg.output.vtk_interval > 0 && step.is_multiple_of(cfg.output.vtk_interval) {
            snapshot(&cfg, &sim, &mut state, &o)?;
        }
        if rc.checkpoint_interval > 0
            && step.is_multiple_of(rc.checkpoint_interval)
            && step < rc.max_steps
        {
            o.csv.flush().map_err(|e| SimError::io(&csv_path, e))?;
            write_checkpoint(&out.join(CHECKPOINT), &cfg, &sim, &state)?;
        }
        if step.is_multiple_of(rc.check_interval) {
            let secs = start_clock.elapsed().as_secs_f64();
            let c = sim.com();
            progress(&Progress {
                step,
                max_steps: rc.max_steps,
                mlups: sim.fluid.n_fluid() as f64 * (step - t0) as f64 / secs / 1e6,
                message: format!("x {:.2}  v {:.3e}", c[0], sim.com_velocity()[0]),
            });
        }
    }
    let secs = start_clock.elapsed().as_secs_f64();
    let steps = sim.time();
    // The final state (at the failure, the last stable one is what the sample shows).
    let last = sim.sample();
    if state.samples.last().map(|s| s.step) != Some(steps) && failure.is_none() {
        o.row(&last)?;
        state.samples.push(last.clone());
    }
    o.csv.flush().map_err(|e| SimError::io(&csv_path, e))?;
    if failure.is_none() || last.com.iter().all(|c| c.is_finite()) {
        state.shapes.push(Shape {
            step: steps,
            label: "final".into(),
            x: sim.capsule.x.clone(),
        });
        snapshot(&cfg, &sim, &mut state, &o)?;
    }
    let (outcome, stop_rule, info) = match (&failure, &fired) {
        (
            Some(SimError::Unstable {
                step,
                cause,
                advice,
            }),
            _,
        ) => (
            Outcome::Unstable,
            format!("unstable at step {step}: {cause}"),
            Some(UnstableInfo {
                step: *step,
                cause: cause.clone(),
                advice: advice.clone(),
            }),
        ),
        (Some(e), _) => return Err(unstable(steps, e.to_string())),
        (None, Some((o, why))) => (*o, why.clone(), None),
        (None, None) => (
            Outcome::Undecided,
            format!(
                "undecided: neither passed nor at rest after max_steps = {} steps",
                rc.max_steps
            ),
            None,
        ),
    };
    let vol = sim.capsule.membrane.volume(&sim.capsule.x);
    let summary = CoupledSummary {
        squeeze_version: env!("CARGO_PKG_VERSION"),
        physics_version: crate::PHYSICS_VERSION,
        kind: "coupled",
        outcome: outcome.name().into(),
        stop_rule,
        steps,
        v_min: state.tracker.v_min,
        v_min_step: state.tracker.v_min_step,
        v_free: state.tracker.free_speed(),
        entry_step: state.tracker.entry_step,
        exit_step: state.tracker.exit_step,
        passage_time: state.tracker.passage_time(),
        final_com: last.com,
        final_velocity: last.vel,
        volume0: state.volume0,
        volume_drift: (vol - state.volume0) / state.volume0,
        max_volume_drift: state.max_volume_drift,
        volume_control_time: sim.capsule.volume.time,
        volume_control_pressure: sim.capsule.volume.pressure,
        unstable: info,
        mlups: sim.fluid.n_fluid() as f64 * (steps - t0) as f64 / secs.max(1e-9) / 1e6,
        wall_seconds: secs,
        phase_seconds: sim.times.per_step(),
        threads: rayon::current_num_threads(),
        resumed_from,
        fluid_nodes: sim.fluid.n_fluid(),
        vertices: sim.capsule.x.len(),
        faces: sim.capsule.membrane.faces().len(),
        config: cfg.clone(),
        neck_inscribed_radius: geom.neck_radii().map(|r| r.0),
        neck_area_radius: geom.neck_radii().map(|r| r.1),
        geometry: geom.clone(),
        warnings: Vec::new(),
    };
    // The run's answer first: a plot that cannot be written (a full disk) must not lose it.
    let p = out.join("summary.json");
    let json = serde_json::to_string_pretty(&summary).expect("summary serialises");
    squeeze_limits::fsx::write_atomic(&p, json.as_bytes()).map_err(|e| {
        let answer = format!(
            "{e}; the run had ended {} after {} steps ({})",
            summary.outcome, summary.steps, summary.stop_rule
        );
        SimError::io(&p, std::io::Error::new(e.kind(), answer))
    })?;
    let mut summary = summary;
    if cfg.output.plots {
        let p = out.join("trajectory.png");
        if let Err(e) = crate::plot::trajectory(&p, &state.samples, neck) {
            summary.warnings.push(format!("{}: {e}", p.display()));
        }
        let p = out.join("shape.png");
        if let Err(e) = crate::plot::shape(&p, &geom, sim.capsule.membrane.faces(), &state.shapes) {
            summary.warnings.push(format!("{}: {e}", p.display()));
        }
    }
    match failure {
        Some(e) => Err(e),
        None => Ok(summary),
    }
}
