//! The run config: a TOML file with `[geometry]`, `[fluid]`, `[run]` and `[output]` tables.
//!
//! Unknown keys are rejected and every value is range-checked; errors name the key.

use serde::{Deserialize, Serialize};
use squeeze_lattice::{ConfigError, Duct, FluidConfig, Geometry, GeometryConfig, Neck};
use squeeze_membrane::{frequency_for_faces, BendingModel, Moduli, StrainLaw, KN_SPHERE_FACTOR};

use squeeze_lattice::{Pattern, Precision};
use squeeze_limits::text::echo;

use crate::coupling::Kernel;

/// Bytes a node needs besides its populations (see [`RunConfig::memory_estimate`]).
pub const BYTES_PER_NODE: u64 = 128;
/// Bytes a capsule vertex needs (mesh, forces, coupling stencils, recorded shapes).
pub const BYTES_PER_VERTEX: u64 = 4096;

/// The keys whose values are 3-vectors.
const VECTOR_KEYS: [(&str, &str); 4] = [
    ("geometry", "wall_velocity"),
    ("fluid", "body_force"),
    ("container", "position"),
    ("container", "external_force"),
];

/// Every 3-vector holds exactly three values.
fn check_vectors(t: &toml::Table) -> Result<(), ConfigError> {
    for (table, key) in VECTOR_KEYS {
        let v = t
            .get(table)
            .and_then(|v| v.as_table())
            .and_then(|t| t.get(key));
        if let Some(toml::Value::Array(a)) = v {
            if a.len() != 3 {
                return Err(ConfigError::new(
                    format!("{table}.{key}"),
                    format!("must hold exactly 3 numbers [x, y, z], got {}", a.len()),
                ));
            }
        }
    }
    Ok(())
}

/// A number for a message: as written, or in exponent form when it is huge or tiny.
fn fmt_value(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-3..1e6).contains(&a) || !a.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Run control.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunControl {
    /// Hard limit on the number of steps.
    #[serde(default = "default_max_steps")]
    pub max_steps: u64,
    /// Steps between steady-state checks (fluid only) and progress updates.
    #[serde(default = "default_check")]
    pub check_interval: u64,
    /// Steady state: relative change of the mean velocity per check interval below this.
    #[serde(default = "default_tol")]
    pub steady_tolerance: f64,
    /// Worker threads (0: all cores).
    #[serde(default)]
    pub threads: usize,
    /// Steps between rows of `timeseries.csv` and evaluations of the stop rules (coupled runs).
    #[serde(default = "default_sample")]
    pub sample_interval: u64,
    /// Steps between checkpoints (0: none).
    #[serde(default = "default_checkpoint")]
    pub checkpoint_interval: u64,
    /// Stuck rule: the front, at or in the neck, advances less than this many nodes ...
    #[serde(default = "default_stuck_advance")]
    pub stuck_advance: f64,
    /// ... over this many capsule time scales R0 / v_free.
    #[serde(default = "default_stuck_time")]
    pub stuck_time: f64,
    /// End the run when the pass rule fires.
    #[serde(default = "yes")]
    pub stop_on_pass: bool,
    /// Stability guard: a capsule whose volume has changed by more than this fraction of its
    /// initial volume ends the run `unstable` (the membrane leaks; a passage bought by losing
    /// volume is no answer). The soft volume penalty alone moves it by a few per cent.
    #[serde(default = "default_max_volume_change")]
    pub max_volume_change: f64,
}

fn default_max_volume_change() -> f64 {
    0.1
}

fn default_sample() -> u64 {
    100
}
fn default_checkpoint() -> u64 {
    10_000
}
fn default_stuck_advance() -> f64 {
    0.2
}
fn default_stuck_time() -> f64 {
    10.0
}

fn default_max_steps() -> u64 {
    100_000
}
fn default_check() -> u64 {
    1000
}
fn default_tol() -> f64 {
    1e-6
}

impl Default for RunControl {
    fn default() -> Self {
        RunControl {
            max_steps: default_max_steps(),
            check_interval: default_check(),
            steady_tolerance: default_tol(),
            threads: 0,
            sample_interval: default_sample(),
            checkpoint_interval: default_checkpoint(),
            stuck_advance: default_stuck_advance(),
            stuck_time: default_stuck_time(),
            stop_on_pass: true,
            max_volume_change: default_max_volume_change(),
        }
    }
}

/// What to write.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// Write `fluid.vti` at the end (fluid only); membrane/fluid snapshots (coupled runs).
    #[serde(default = "yes")]
    pub vtk: bool,
    /// Steps between VTK snapshots of a coupled run (0: only the first and the last state).
    #[serde(default = "default_vtk_interval")]
    pub vtk_interval: u64,
    /// Include the fluid (.vti) in each snapshot, not only the membrane (.vtp).
    #[serde(default = "yes")]
    pub fluid_vtk: bool,
    /// Write `trajectory.png` and `shape.png` (coupled runs).
    #[serde(default = "yes")]
    pub plots: bool,
}

fn default_vtk_interval() -> u64 {
    5000
}

fn yes() -> bool {
    true
}

impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig {
            vtk: true,
            vtk_interval: default_vtk_interval(),
            fluid_vtk: true,
            plots: true,
        }
    }
}

/// A whole run config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    pub geometry: GeometryConfig,
    #[serde(default)]
    pub fluid: FluidConfig,
    #[serde(default)]
    pub run: RunControl,
    #[serde(default)]
    pub output: OutputConfig,
    /// The capsule (absent: a fluid-only run).
    #[serde(default)]
    pub container: Option<ContainerConfig>,
}

/// Bending discretisation named in configs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum BendingKind {
    /// Jülicher with the reference sphere's curvature as spontaneous curvature (stress-free).
    #[default]
    JulicherReference,
    /// Jülicher, zero spontaneous curvature.
    Julicher,
    /// Kantor-Nelson dihedral model, calibrated to the Helfrich sphere energy, flat preferred angle.
    KantorNelson,
}

/// The `[container]` table: an initially spherical capsule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContainerConfig {
    /// Radius R0 of the reference sphere.
    pub radius: f64,
    /// Triangles of the icosphere mesh, 20 n^2.
    #[serde(default = "default_faces")]
    pub faces: usize,
    #[serde(default = "default_kappa_s")]
    pub kappa_s: f64,
    #[serde(default = "default_kappa_alpha")]
    pub kappa_alpha: f64,
    #[serde(default = "default_kappa_b")]
    pub kappa_b: f64,
    #[serde(default = "default_kappa_v")]
    pub kappa_v: f64,
    #[serde(default)]
    pub kappa_a: f64,
    #[serde(default)]
    pub kappa_a_local: f64,
    #[serde(default)]
    pub law: StrainLaw,
    #[serde(default)]
    pub bending: BendingKind,
    /// Initial centre; default: on the axis, `release_distance` in front of the neck entry
    /// (a finite neck), else the centre of the domain.
    #[serde(default)]
    pub position: Option<[f64; 3]>,
    #[serde(default = "default_release")]
    pub release_distance: f64,
    #[serde(default)]
    pub kernel: Kernel,
    /// Total external force on the capsule, shared equally by its nodes (e.g. a drag test).
    #[serde(default)]
    pub external_force: [f64; 3],
    /// Range of the membrane's repulsion from the walls (nodes; 0: none, only the kinematic
    /// no-penetration condition). Interpolated walls only.
    #[serde(default = "default_wall_range")]
    pub wall_range: f64,
    /// Stiffness of that repulsion (force per node per node of approach).
    #[serde(default = "default_wall_stiffness")]
    pub wall_stiffness: f64,
    /// Distance from the true wall (nodes) within which a node lies on the wall, which then
    /// carries the part of the node's force that presses into it (0: none). Interpolated
    /// walls only.
    #[serde(default = "default_wall_contact")]
    pub wall_contact: f64,
    /// The volume control's integral time T (steps; 0: off, the volume penalty alone; absent,
    /// the default: [`AUTO_VOLUME_CONTROL`] times [`min_volume_control_time`] when kappa_v >
    /// 0). With it, the pressure `p_I`, which grows by `-kappa_v (V - V0)/V0 / T` each step,
    /// loads the membrane besides the penalty, so a lasting volume error is driven to zero in
    /// about `T (1 + 1/(3 kappa_v))` steps (see docs/simulation.md, "The volume control").
    /// [`ContainerConfig::volume_control_steps`] gives the T a run uses.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub volume_control_time: Option<f64>,
}

/// The default volume-control time in units of the shortest one allowed: half again as slow
/// as the stability bound (the inflated capsule at rest holds down to `R0 / c_s` at tau 0.75
/// to 2, a third of the bound at tau = 0.75), and for the paper's capsules (R0 5.5 to 8.5 at
/// tau = 1) 27 to 65 steps, short against any passage.
pub const AUTO_VOLUME_CONTROL: f64 = 1.5;

/// The shortest volume-control time allowed for a capsule of radius `r0` in a fluid of
/// relaxation time `tau`: the longer of its acoustic time `R0 / c_s` and a tenth of its
/// interior's viscous time `R0^2 / nu`. The control must be slower than the interior's
/// pressure waves and than their damping; below about half this time an inflated capsule at
/// rest rings up at tau = 0.6, and at tau 0.75 to 2 it stays stable down to `R0 / c_s`, a
/// third of it at tau = 0.75 (`crates/sim/tests/validation.rs` runs it at the minimum).
pub fn min_volume_control_time(r0: f64, tau: f64) -> f64 {
    let nu = (tau - 0.5) / 3.0;
    (r0 * 3f64.sqrt()).max(0.1 * r0 * r0 / nu)
}

fn default_wall_contact() -> f64 {
    0.05
}
fn default_wall_range() -> f64 {
    1.0
}
fn default_wall_stiffness() -> f64 {
    0.1
}

fn default_faces() -> usize {
    1280
}
fn default_kappa_s() -> f64 {
    0.5
}
fn default_kappa_alpha() -> f64 {
    0.018
}
fn default_kappa_b() -> f64 {
    0.05
}
fn default_kappa_v() -> f64 {
    1.0
}
fn default_release() -> f64 {
    25.0
}

impl ContainerConfig {
    /// A capsule of radius `radius` with the paper's defaults.
    pub fn with_radius(radius: f64) -> Self {
        ContainerConfig {
            radius,
            faces: default_faces(),
            kappa_s: default_kappa_s(),
            kappa_alpha: default_kappa_alpha(),
            kappa_b: default_kappa_b(),
            kappa_v: default_kappa_v(),
            kappa_a: 0.0,
            kappa_a_local: 0.0,
            law: StrainLaw::Skalak,
            bending: BendingKind::JulicherReference,
            position: None,
            release_distance: default_release(),
            kernel: Kernel::Peskin4,
            external_force: [0.0; 3],
            wall_range: default_wall_range(),
            wall_stiffness: default_wall_stiffness(),
            wall_contact: default_wall_contact(),
            volume_control_time: None,
        }
    }

    /// The volume control's time T (steps, 0: off) a run uses at relaxation time `tau`: the
    /// configured one, or without one [`AUTO_VOLUME_CONTROL`] times the shortest allowed (off
    /// when kappa_v = 0, where there is no penalty to take the integral of).
    pub fn volume_control_steps(&self, tau: f64) -> f64 {
        match self.volume_control_time {
            Some(t) => t,
            None if self.kappa_v > 0.0 => {
                AUTO_VOLUME_CONTROL * min_volume_control_time(self.radius, tau)
            }
            None => 0.0,
        }
    }

    /// The membrane moduli.
    pub fn moduli(&self) -> Moduli {
        Moduli {
            kappa_s: self.kappa_s,
            kappa_alpha: self.kappa_alpha,
            kappa_b: self.kappa_b,
            kappa_v: self.kappa_v,
            kappa_a: self.kappa_a,
            kappa_a_local: self.kappa_a_local,
            law: self.law,
            bending: match self.bending {
                BendingKind::JulicherReference => BendingModel::JulicherReference,
                BendingKind::Julicher => BendingModel::Julicher { c0: 0.0 },
                BendingKind::KantorNelson => BendingModel::KantorNelson {
                    factor: KN_SPHERE_FACTOR,
                },
            },
        }
    }

    /// The initial centre in `geom`.
    pub fn centre(&self, geom: &Geometry) -> [f64; 3] {
        if let Some(p) = self.position {
            return p;
        }
        let (yc, zc) = geom.axis();
        let x = match geom.neck {
            Neck::Finite { entry, .. } => entry as f64 - 0.5 - self.release_distance,
            _ => (geom.nx as f64 - 1.0) / 2.0,
        };
        [x, yc, zc]
    }

    /// Range checks against the geometry and the fluid's relaxation time `tau`.
    pub fn validate(&self, geom: &Geometry, tau: f64) -> Result<(), ConfigError> {
        let err = |key: &str, msg: String| Err(ConfigError::new(format!("container.{key}"), msg));
        // Largest radius that fits the outer channel with two nodes to spare.
        let cross = match geom.duct {
            Duct::Periodic => geom.ny.min(geom.nz) as f64,
            Duct::Slit => geom.width.min(geom.ny as f64),
            _ => geom.width,
        };
        let rmax = (cross / 2.0 - 2.0).min(geom.nx as f64 / 2.0 - 2.0);
        if !(self.radius.is_finite() && self.radius >= 1.0 && self.radius <= rmax) {
            return err(
                "radius",
                format!(
                    "must lie in [1, {rmax}] (half the channel cross-section less 2 nodes), got {}",
                    self.radius
                ),
            );
        }
        match frequency_for_faces(self.faces) {
            Some(n) if (1..=64).contains(&n) => {}
            _ => {
                return err(
                    "faces",
                    format!(
                        "must be 20 n^2 with n in [1, 64] (80, 320, 720, 1280, 2000, ...), got {}",
                        self.faces
                    ),
                )
            }
        }
        for (key, v) in [
            ("kappa_s", self.kappa_s),
            ("kappa_alpha", self.kappa_alpha),
            ("kappa_b", self.kappa_b),
            ("kappa_v", self.kappa_v),
            ("kappa_a", self.kappa_a),
            ("kappa_a_local", self.kappa_a_local),
        ] {
            if !(v.is_finite() && (0.0..=100.0).contains(&v)) {
                return err(
                    key,
                    format!("must lie in [0, 100] (lattice units), got {v}"),
                );
            }
        }
        if !(self.release_distance.is_finite() && self.release_distance >= 0.0) {
            return err(
                "release_distance",
                format!(
                    "must be finite and >= 0, got {}",
                    fmt_value(self.release_distance)
                ),
            );
        }
        if !(self.wall_range.is_finite() && (0.0..=3.0).contains(&self.wall_range)) {
            return err(
                "wall_range",
                format!("must lie in [0, 3] nodes, got {}", self.wall_range),
            );
        }
        // Explicit time step: a node's own repulsion must stay well below the membrane's
        // stiffest moduli (stable up to about 1 with tau = 1).
        if !(self.wall_stiffness.is_finite() && (0.0..=1.0).contains(&self.wall_stiffness)) {
            return err(
                "wall_stiffness",
                format!("must lie in [0, 1], got {}", self.wall_stiffness),
            );
        }
        if !(self.wall_contact.is_finite() && (0.0..=0.5).contains(&self.wall_contact)) {
            return err(
                "wall_contact",
                format!(
                    "must lie in [0, 0.5] nodes (0: no contact), got {}",
                    fmt_value(self.wall_contact)
                ),
            );
        }
        let t = self.volume_control_time.unwrap_or(0.0);
        let t_min = min_volume_control_time(self.radius, tau);
        if !(t.is_finite() && (t == 0.0 || (t_min..=1e9).contains(&t))) {
            return err(
                "volume_control_time",
                format!(
                    "must be 0 (off) or lie in [{t_min:.1}, 1e9] steps (for this capsule and \
                     tau, the longer of R0/c_s and 0.1 R0^2/nu), got {}",
                    fmt_value(t)
                ),
            );
        }
        if t > 0.0 && self.kappa_v == 0.0 {
            return err(
                "volume_control_time",
                "needs kappa_v > 0 (the control's gain is kappa_v / T); set it to 0 for none"
                    .into(),
            );
        }
        for (a, v) in self.external_force.iter().enumerate() {
            if !(v.is_finite() && v.abs() <= 1.0) {
                return err(
                    &format!("external_force[{a}]"),
                    format!("must be finite with |value| <= 1, got {v}"),
                );
            }
        }
        let c = self.centre(geom);
        let key = if self.position.is_some() {
            "position"
        } else {
            "release_distance"
        };
        if let Some(p) = self.position {
            if !p.iter().all(|v| v.is_finite()) {
                return err("position", format!("must be finite, got {p:?}"));
            }
        }
        if self.position.is_some() {
            // An explicit centre: inside the domain (the node range), and not past the neck's
            // exit face (a run drives the capsule through the neck from its entry side).
            let dims = [geom.nx, geom.ny, geom.nz];
            for (a, (&v, n)) in c.iter().zip(dims).enumerate() {
                let hi = (n - 1) as f64;
                if !(v >= 0.0 && v <= hi) {
                    return err(
                        "position",
                        format!(
                            "the centre must lie inside the domain: {} in [0, {} - 1 = {hi}], got {}",
                            ["x", "y", "z"][a],
                            ["nx", "ny", "nz"][a],
                            fmt_value(v)
                        ),
                    );
                }
            }
            if let Neck::Finite { length, entry, .. } = geom.neck {
                let exit = entry as f64 + length as f64 - 0.5;
                if c[0] > exit {
                    return err(
                        "position",
                        format!(
                            "the centre x = {} lies past the neck's exit face x = {exit}; a capsule \
                             starts in front of the neck or in it (x <= {exit})",
                            fmt_value(c[0])
                        ),
                    );
                }
            }
        } else if let Neck::Finite { length, .. } = geom.neck {
            // The default centre, release_distance in front of the entry face, may lie below
            // x = 0 (the channel is periodic along x), but within one period: in front of the
            // periodic image of the neck's exit.
            let max = (geom.nx - length) as f64;
            if self.release_distance > max {
                return err(
                    "release_distance",
                    format!(
                        "must lie in [0, nx - neck_length = {max}] (the capsule starts within one \
                         period in front of the neck entry), got {}",
                        fmt_value(self.release_distance)
                    ),
                );
            }
        }
        // The whole sphere (with a node of margin) must start in the fluid.
        let r = self.radius + 1.0;
        let steps = 24;
        for a in 0..=steps {
            let th = std::f64::consts::PI * a as f64 / steps as f64;
            for b in 0..2 * steps {
                let ph = std::f64::consts::PI * b as f64 / steps as f64;
                let p = [
                    c[0] + r * th.sin() * ph.cos(),
                    c[1] + r * th.sin() * ph.sin(),
                    c[2] + r * th.cos(),
                ];
                if geom.is_solid(
                    p[0].round() as i64,
                    p[1].round() as i64,
                    p[2].round() as i64,
                ) {
                    return err(
                        key,
                        format!(
                            "the capsule (centre {:?}, radius {}) must start in the fluid, clear of the walls by a node; \
                             it reaches the wall near {:?}",
                            c,
                            self.radius,
                            p.map(|v| (v * 10.0).round() / 10.0)
                        ),
                    );
                }
            }
        }
        Ok(())
    }
}

impl RunConfig {
    /// Parses and validates a TOML config.
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        // Fixed-size arrays: serde would take the first three values of a longer one and
        // drop the rest without a word.
        if let Ok(t) = text.parse::<toml::Table>() {
            check_vectors(&t)?;
        }
        let cfg: RunConfig = toml::from_str(text).map_err(|e| {
            let msg = echo(e.message()).into_owned();
            let at = e
                .span()
                .map(|s| {
                    let start = s.start.min(text.len());
                    let line = text[..start].matches('\n').count() + 1;
                    let content = text.lines().nth(line - 1).unwrap_or("").trim();
                    format!(" (line {line}: `{}`)", echo(content))
                })
                .unwrap_or_default();
            ConfigError::new("config", format!("{msg}{at}"))
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Bytes a run of this config plans to use at most: per node, the populations (19 values,
    /// one lattice with the AA pattern, two with AB) twice over (a checkpoint is built from a
    /// copy of them) and [`BYTES_PER_NODE`] for the masks, the force field, the coupling's
    /// buffers and the fields of a snapshot; per capsule vertex [`BYTES_PER_VERTEX`]. None:
    /// too large to count.
    pub fn memory_estimate(&self) -> Option<u64> {
        let g = &self.geometry;
        let nodes = squeeze_limits::product([g.nx as u64, g.ny as u64, g.nz as u64])?;
        let width = match self.fluid.precision {
            Precision::F64 => 8,
            Precision::F32 => 4,
        };
        let lattices = match self.fluid.pattern {
            Pattern::Aa => 1,
            Pattern::Ab => 2,
        };
        let per_node = 2 * 19 * width * lattices + BYTES_PER_NODE;
        let vertices = self
            .container
            .as_ref()
            .map_or(0, |c| c.faces as u64 / 2 + 2);
        nodes
            .checked_mul(per_node)?
            .checked_add(vertices.checked_mul(BYTES_PER_VERTEX)?)
    }

    /// Range checks of every table; returns the resolved geometry.
    pub fn validate(&self) -> Result<Geometry, ConfigError> {
        let geom = self.geometry.resolve()?;
        self.fluid.validate()?;
        let g = &self.geometry;
        squeeze_limits::check_bytes(
            "geometry",
            &format!(
                "a grid of nx * ny * nz = {} * {} * {} nodes ({} populations, {} pattern)",
                g.nx,
                g.ny,
                g.nz,
                match self.fluid.precision {
                    Precision::F64 => "f64",
                    Precision::F32 => "f32",
                },
                match self.fluid.pattern {
                    Pattern::Aa => "aa",
                    Pattern::Ab => "ab",
                }
            ),
            self.memory_estimate(),
        )
        .map_err(|e| ConfigError::new(e.key, e.message))?;
        let r = &self.run;
        if r.max_steps == 0 || r.max_steps > 1 << 40 {
            return Err(ConfigError::new(
                "run.max_steps",
                format!("must lie in [1, 2^40], got {}", r.max_steps),
            ));
        }
        if r.check_interval == 0 || r.check_interval > r.max_steps {
            return Err(ConfigError::new(
                "run.check_interval",
                format!(
                    "must lie in [1, max_steps = {}], got {}",
                    r.max_steps, r.check_interval
                ),
            ));
        }
        if !(r.steady_tolerance.is_finite() && r.steady_tolerance > 0.0 && r.steady_tolerance < 1.0)
        {
            return Err(ConfigError::new(
                "run.steady_tolerance",
                format!("must lie in (0, 1), got {}", r.steady_tolerance),
            ));
        }
        if !(r.max_volume_change > 0.0 && r.max_volume_change <= 1.0) {
            return Err(ConfigError::new(
                "run.max_volume_change",
                format!("must lie in (0, 1], got {}", r.max_volume_change),
            ));
        }
        if r.threads > 1024 {
            return Err(ConfigError::new(
                "run.threads",
                format!("must lie in [0, 1024], got {}", r.threads),
            ));
        }
        if r.sample_interval == 0 || r.sample_interval > r.max_steps {
            return Err(ConfigError::new(
                "run.sample_interval",
                format!(
                    "must lie in [1, max_steps = {}], got {}",
                    r.max_steps, r.sample_interval
                ),
            ));
        }
        if !(r.stuck_advance.is_finite() && r.stuck_advance > 0.0 && r.stuck_advance <= 10.0) {
            return Err(ConfigError::new(
                "run.stuck_advance",
                format!("must lie in (0, 10] nodes, got {}", r.stuck_advance),
            ));
        }
        if !(r.stuck_time.is_finite() && r.stuck_time >= 1.0 && r.stuck_time <= 1000.0) {
            return Err(ConfigError::new(
                "run.stuck_time",
                format!(
                    "must lie in [1, 1000] capsule time scales R0 / v_free, got {}",
                    r.stuck_time
                ),
            ));
        }
        if let Some(c) = &self.container {
            c.validate(&geom, self.fluid.tau)?;
        }
        Ok(geom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key_of(text: &str) -> String {
        RunConfig::from_toml(text).unwrap_err().key
    }

    #[test]
    fn bad_configs_name_the_key() {
        let base = "[geometry]\nnx = 20\nny = 10\nnz = 10\n";
        assert!(RunConfig::from_toml(base).is_ok());
        assert_eq!(key_of(&format!("{base}[fluid]\ntau = 0.5\n")), "fluid.tau");
        assert_eq!(
            key_of(&format!("{base}[fluid]\nbody_force = [1.0, 0, 0]\n")),
            "fluid.body_force[0]"
        );
        assert_eq!(
            key_of(&format!("{base}[run]\nmax_steps = 0\n")),
            "run.max_steps"
        );
        assert_eq!(
            key_of(&format!(
                "{base}neck = \"finite\"\nneck_radius = -1\nneck_length = 5\n"
            )),
            "geometry.neck_radius"
        );
        assert_eq!(
            key_of(&format!(
                "{base}neck = \"finite\"\nneck_radius = 8\nneck_length = 5\n"
            )),
            "geometry.neck_radius"
        );
        assert_eq!(
            key_of(&format!(
                "{base}neck = \"finite\"\nneck_radius = 3\nneck_length = 50\n"
            )),
            "geometry.neck_length"
        );
        let unknown = RunConfig::from_toml(&format!("{base}[fluid]\ntaux = 1\n")).unwrap_err();
        assert!(unknown.message.contains("taux"), "{}", unknown.message);
        let missing = RunConfig::from_toml("[fluid]\ntau = 1\n").unwrap_err();
        assert!(missing.message.contains("geometry"), "{}", missing.message);
    }
}
