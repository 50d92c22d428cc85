//! The sweep file: a base run config, axes over config keys, the mode, plot and overlay options.
//!
//! ```toml
//! mode = "boundary"                  # grid | boundary
//! base = "capsule-neck.toml"         # run config (path relative to this file), or a [base] table
//!
//! [[axis]]
//! key = "d/R0"                       # any dotted config key, or d/R0
//! via = "geometry.neck_radius"       # d/R0 through d (default) or "container.radius" (through R0)
//! values = [0.5, 0.6, 0.7]
//!
//! [[axis]]
//! key = "fluid.body_force[0]"
//! name = "F_m"
//! from = 5e-5
//! to = 4e-4                          # (grid: also steps = N, scale = "log" | "linear")
//!
//! [boundary]
//! axis = "F_m"                       # the bisected axis; from..to is its initial bracket
//! rel_tol = 0.05
//! pass = "above"                     # which side of the critical value passes
//! ```
//!
//! Every value is checked; errors name the key and the allowed range.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use squeeze_sim::RunConfig;

use crate::SweepError;

/// Largest number of points a grid may have.
pub const MAX_POINTS: usize = 100_000;

fn bad(key: impl Into<String>, msg: impl Into<String>) -> SweepError {
    SweepError::Spec {
        key: key.into(),
        message: msg.into(),
    }
}

/// Sweep mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Every combination of the axis values.
    #[default]
    Grid,
    /// For each value of the other axis, a bisection on the bisected axis.
    Boundary,
}

/// Spacing of a range.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scale {
    Linear,
    Log,
}

/// Which side of the critical value passes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PassSide {
    #[default]
    Above,
    Below,
}

/// How the overlay turns the config into the limiting model's driving force.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ForceModel {
    /// A capsule plugging the neck entry takes the pressure drop of the whole period:
    /// `F = f nx pi d^2` (f = `fluid.body_force[0]`), plus `container.external_force[0]`.
    #[default]
    Blocked,
    /// The pressure-gradient force on the capsule's volume: `F = f 4/3 pi R0^3`, plus the
    /// external force.
    Volume,
    /// `container.external_force[0]` alone.
    Direct,
}

/// One axis as written in the file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisSpec {
    /// Dotted config key (`fluid.body_force[0]`, `geometry.neck_length`, ...) or `d/R0`.
    pub key: String,
    /// Label in outputs (default: the key).
    #[serde(default)]
    pub name: Option<String>,
    /// For `d/R0`: the key it is expressed through, `geometry.neck_radius` (d = ratio R0, the
    /// default) or `container.radius` (R0 = d / ratio).
    #[serde(default)]
    pub via: Option<String>,
    #[serde(default)]
    pub values: Option<Vec<f64>>,
    #[serde(default)]
    pub from: Option<f64>,
    #[serde(default)]
    pub to: Option<f64>,
    #[serde(default)]
    pub steps: Option<usize>,
    #[serde(default)]
    pub scale: Option<Scale>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundarySpec {
    /// Name (or key) of the bisected axis.
    pub axis: String,
    #[serde(default = "default_rel_tol")]
    pub rel_tol: f64,
    #[serde(default)]
    pub pass: PassSide,
    /// Start each line from the brackets its finished neighbouring lines found.
    #[serde(default = "yes")]
    pub seed: bool,
}

fn default_rel_tol() -> f64 {
    0.05
}
fn yes() -> bool {
    true
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PlotSpec {
    /// Axis on the horizontal (default: the bisected axis, else the first).
    #[serde(default)]
    pub x: Option<String>,
    #[serde(default)]
    pub y: Option<String>,
    #[serde(default)]
    pub x_log: Option<bool>,
    #[serde(default)]
    pub y_log: Option<bool>,
}

/// The limiting model's boundary drawn on phase.png.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OverlaySpec {
    /// Only `capsule` (area-stretching, volume kept): the simulated membrane is a capsule.
    #[serde(default = "default_model")]
    pub model: String,
    /// Fluid for the lattice-to-SI conversion (water by default).
    #[serde(default = "default_nu")]
    pub nu: f64,
    #[serde(default = "default_cs")]
    pub cs: f64,
    #[serde(default = "default_rho")]
    pub rho: f64,
    #[serde(default)]
    pub force: ForceModel,
    /// Area modulus kappa_A in lattice units; default the small-strain area-dilation modulus of
    /// the Skalak membrane, (kappa_s + 2 kappa_alpha)/3.
    #[serde(default)]
    pub kappa_a: Option<f64>,
}

fn default_model() -> String {
    "capsule".into()
}
fn default_nu() -> f64 {
    1e-6
}
fn default_cs() -> f64 {
    27.8
}
fn default_rho() -> f64 {
    1000.0
}

/// The file as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    #[serde(default)]
    mode: Mode,
    base: toml::Value,
    axis: Vec<AxisSpec>,
    #[serde(default)]
    boundary: Option<BoundarySpec>,
    #[serde(default)]
    plot: PlotSpec,
    #[serde(default)]
    overlay: Option<OverlaySpec>,
}

/// What an axis sets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Target {
    /// A config key.
    Key { key: String },
    /// d/R0 through d (`geometry.neck_radius = v * container.radius`).
    RatioViaD,
    /// d/R0 through R0 (`container.radius = geometry.neck_radius / v`).
    RatioViaR0,
}

/// A resolved axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    pub name: String,
    pub target: Target,
    /// Grid values (boundary mode, bisected axis: the two ends of the initial bracket).
    pub values: Vec<f64>,
    pub scale: Scale,
    /// The key takes integers (values are rounded; bisection stops at a bracket of 1).
    pub integer: bool,
}

/// Boundary options, resolved.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Boundary {
    /// Index of the bisected axis.
    pub bisect: usize,
    /// Index of the other axis (the lines).
    pub outer: usize,
    pub lo: f64,
    pub hi: f64,
    pub rel_tol: f64,
    pub pass: PassSide,
    pub scale: Scale,
    pub seed: bool,
}

/// Plot options, resolved to axis indices.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plot {
    pub x: usize,
    pub y: Option<usize>,
    pub x_log: bool,
    pub y_log: bool,
}

/// A checked sweep: everything needed to plan, run and plot (this is also the header line of
/// points.jsonl, so that `--plot DIR` needs nothing else).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sweep {
    pub mode: Mode,
    pub axes: Vec<Axis>,
    pub boundary: Option<Boundary>,
    pub plot: Plot,
    pub overlay: Option<OverlaySpec>,
    /// The base run config (resolved, threads 0).
    pub base: RunConfig,
}

/// One point: parameter values and the run config they give.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointSpec {
    /// Hash of the point's run config (hex).
    pub hash: String,
    /// (axis name, value) in axis order.
    pub params: Vec<(String, f64)>,
    pub config: RunConfig,
    /// Run folder relative to the sweep folder.
    pub run_dir: String,
}

/// Hash of a run config and the physics version ([`squeeze_sim::PHYSICS_VERSION`]: a point
/// computed by other physics is never reused), independent of the thread count and the
/// population layout (results depend on neither, to the bit).
pub fn config_hash(cfg: &RunConfig) -> String {
    let mut c = cfg.clone();
    c.run.threads = 0;
    c.fluid.layout = squeeze_lattice::Layout::Auto;
    let mut bytes = format!("physics {}\n", squeeze_sim::PHYSICS_VERSION).into_bytes();
    bytes.extend(serde_json::to_vec(&c).expect("configs serialise"));
    format!("{:016x}", squeeze_limits::hash::fnv1a(&bytes))
}

fn fmt(v: f64) -> String {
    squeeze_theory::fmt_num(v)
}

/// A dotted key with an optional index: `fluid.body_force[0]` -> (["fluid", "body_force"], Some(0)).
fn parse_key(key: &str) -> Option<(Vec<String>, Option<usize>)> {
    let (path, index) = match key.find('[') {
        Some(i) => {
            let rest = key[i + 1..].strip_suffix(']')?;
            // Every array of a run config is a 3-vector.
            let index = rest.parse::<usize>().ok().filter(|&i| i < 3)?;
            (&key[..i], Some(index))
        }
        None => (key, None),
    };
    let parts: Vec<String> = path.split('.').map(str::to_string).collect();
    if parts.len() < 2
        || parts
            .iter()
            .any(|p| p.is_empty() || !p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'))
    {
        return None;
    }
    Some((parts, index))
}

/// The value at a key of a TOML table, if present.
fn get<'a>(t: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let (parts, index) = parse_key(key)?;
    let mut cur = t;
    for p in &parts[..parts.len() - 1] {
        cur = cur.get(p)?.as_table()?;
    }
    let v = cur.get(parts.last()?)?;
    match index {
        Some(i) => v.as_array()?.get(i),
        None => Some(v),
    }
}

fn as_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Sets `key` to `value` in `t` (tables and 3-vectors are created where missing); integers
/// where the key takes integers.
fn set(t: &mut toml::Table, key: &str, value: f64, integer: bool) -> Result<(), String> {
    let (parts, index) = parse_key(key).ok_or_else(|| format!("`{key}` is not a config key"))?;
    let mut cur = t;
    for p in &parts[..parts.len() - 1] {
        let e = cur
            .entry(p.clone())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = e
            .as_table_mut()
            .ok_or_else(|| format!("`{p}` in `{key}` is not a table"))?;
    }
    let v = if integer {
        if !(value.fract() == 0.0 && value.abs() < 9.0e15) {
            return Err(format!("`{key}` takes integers, got {}", fmt(value)));
        }
        toml::Value::Integer(value as i64)
    } else {
        toml::Value::Float(value)
    };
    let last = parts.last().expect("at least two parts").clone();
    match index {
        None => {
            cur.insert(last, v);
        }
        Some(i) => {
            let e = cur
                .entry(last)
                .or_insert_with(|| toml::Value::Array(vec![toml::Value::Float(0.0); 3.max(i + 1)]));
            let a = e
                .as_array_mut()
                .ok_or_else(|| format!("`{key}`: not an array"))?;
            if i >= a.len() {
                return Err(format!(
                    "`{key}`: index {i} past the array's {} entries",
                    a.len()
                ));
            }
            a[i] = v;
        }
    }
    Ok(())
}

fn config_table(cfg: &RunConfig) -> toml::Table {
    toml::Table::try_from(cfg).expect("run configs serialise to TOML")
}

impl Sweep {
    /// Reads and checks a sweep file (the base config path is relative to it).
    pub fn from_file(path: &Path) -> Result<Self, SweepError> {
        let text = std::fs::read_to_string(path).map_err(|e| SweepError::io(path, e))?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_toml(&text, &dir)
    }

    /// Parses and checks a sweep; `dir` resolves a relative base path.
    pub fn from_toml(text: &str, dir: &Path) -> Result<Self, SweepError> {
        let f: SweepFile = toml::from_str(text).map_err(|e| {
            let at = e
                .span()
                .map(|s| {
                    let line = text[..s.start.min(text.len())].matches('\n').count() + 1;
                    format!(" (line {line})")
                })
                .unwrap_or_default();
            bad(
                "sweep",
                format!("{}{at}", squeeze_limits::text::echo(e.message())),
            )
        })?;
        let base_text = match &f.base {
            toml::Value::String(p) => {
                let p = PathBuf::from(p);
                let p = if p.is_absolute() { p } else { dir.join(p) };
                std::fs::read_to_string(&p).map_err(|e| {
                    bad(
                        "base",
                        format!("cannot read the base config {}: {e}", p.display()),
                    )
                })?
            }
            toml::Value::Table(t) => toml::to_string(t).expect("tables serialise"),
            _ => {
                return Err(bad(
                    "base",
                    "must be a path to a run config or a [base] table",
                ))
            }
        };
        let mut base = RunConfig::from_toml(&base_text)
            .map_err(|e| bad(format!("base: {}", e.key), e.message))?;
        base.run.threads = 0;
        if base.container.is_none() {
            return Err(bad(
                "base",
                "the base config needs a [container] table (a sweep runs capsule passages)",
            ));
        }
        let table = config_table(&base);
        let n = f.axis.len();
        if !(1..=8).contains(&n) {
            return Err(bad("axis", format!("give 1 to 8 [[axis]] tables, got {n}")));
        }
        let mut axes = Vec::with_capacity(n);
        for (i, a) in f.axis.iter().enumerate() {
            axes.push(resolve_axis(i, a, &table, f.mode)?);
        }
        for i in 0..n {
            for j in 0..i {
                if axes[i].name == axes[j].name {
                    return Err(bad(
                        format!("axis[{i}].name"),
                        format!("`{}` names two axes", axes[i].name),
                    ));
                }
                if axes[i].target == axes[j].target {
                    return Err(bad(
                        format!("axis[{i}].key"),
                        format!("sets the same key as axis[{j}]"),
                    ));
                }
            }
        }
        let find = |what: &str, key: &str| -> Result<usize, SweepError> {
            axes.iter()
                .position(|a| {
                    a.name == what || matches!(&a.target, Target::Key { key } if key == what)
                })
                .ok_or_else(|| {
                    bad(
                        key,
                        format!(
                            "`{what}` is none of the axes ({})",
                            axes.iter()
                                .map(|a| a.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    )
                })
        };
        let boundary = match (f.mode, &f.boundary) {
            (Mode::Grid, Some(_)) => {
                return Err(bad(
                    "boundary",
                    "a [boundary] table needs mode = \"boundary\"",
                ))
            }
            (Mode::Grid, None) => None,
            (Mode::Boundary, None) => {
                return Err(bad(
                    "boundary",
                    "mode = \"boundary\" needs a [boundary] table",
                ))
            }
            (Mode::Boundary, Some(b)) => {
                if n != 2 {
                    return Err(bad(
                        "axis",
                        format!("boundary mode takes exactly 2 axes (the lines and the bisected one), got {n}"),
                    ));
                }
                let bisect = find(&b.axis, "boundary.axis")?;
                let ax = &axes[bisect];
                let (lo, hi) = (ax.values[0], ax.values[ax.values.len() - 1]);
                if !(lo < hi) {
                    return Err(bad(
                        format!("axis[{bisect}].to"),
                        format!(
                            "the bisected axis needs from < to (its initial bracket), got [{}, {}]",
                            fmt(lo),
                            fmt(hi)
                        ),
                    ));
                }
                if !(b.rel_tol.is_finite() && b.rel_tol >= 1e-6 && b.rel_tol < 1.0) {
                    return Err(bad(
                        "boundary.rel_tol",
                        format!("must lie in [1e-6, 1), got {}", fmt(b.rel_tol)),
                    ));
                }
                Some(Boundary {
                    bisect,
                    outer: 1 - bisect,
                    lo,
                    hi,
                    rel_tol: b.rel_tol,
                    pass: b.pass,
                    scale: ax.scale,
                    seed: b.seed,
                })
            }
        };
        let x = match &f.plot.x {
            Some(x) => find(x, "plot.x")?,
            None => boundary.as_ref().map_or(0, |b| b.bisect),
        };
        let y = match &f.plot.y {
            Some(y) => Some(find(y, "plot.y")?),
            None => (0..n).find(|&i| i != x),
        };
        if y == Some(x) {
            return Err(bad("plot.y", "must differ from plot.x"));
        }
        let log_ok = |i: usize| axes[i].values.iter().all(|&v| v > 0.0);
        let x_log = f.plot.x_log.unwrap_or(axes[x].scale == Scale::Log);
        let y_log = f
            .plot
            .y_log
            .unwrap_or(y.is_some_and(|y| axes[y].scale == Scale::Log));
        if x_log && !log_ok(x) {
            return Err(bad("plot.x_log", "a log axis needs positive values"));
        }
        if let Some(yi) = y {
            if y_log && !log_ok(yi) {
                return Err(bad("plot.y_log", "a log axis needs positive values"));
            }
        }
        if let Some(o) = &f.overlay {
            if o.model != "capsule" {
                return Err(bad(
                    "overlay.model",
                    format!(
                        "must be `capsule` (the simulated membrane), got `{}`",
                        o.model
                    ),
                ));
            }
            for (k, v) in [
                ("overlay.nu", o.nu),
                ("overlay.cs", o.cs),
                ("overlay.rho", o.rho),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(bad(
                        k,
                        format!("must be a finite number > 0, got {}", fmt(v)),
                    ));
                }
            }
            if let Some(k) = o.kappa_a {
                if !(k.is_finite() && k > 0.0) {
                    return Err(bad(
                        "overlay.kappa_a",
                        format!("must be > 0, got {}", fmt(k)),
                    ));
                }
            }
        }
        let sweep = Sweep {
            mode: f.mode,
            axes,
            boundary,
            plot: Plot { x, y, x_log, y_log },
            overlay: f.overlay.clone(),
            base,
        };
        sweep.check_points()?;
        Ok(sweep)
    }

    /// Every grid point (boundary mode: every line at both bracket ends) must give a valid
    /// run config.
    fn check_points(&self) -> Result<(), SweepError> {
        match &self.boundary {
            None => {
                let counts: Vec<String> = self
                    .axes
                    .iter()
                    .map(|a| a.values.len().to_string())
                    .collect();
                let total =
                    squeeze_limits::product(self.axes.iter().map(|a| a.values.len() as u64))
                        .filter(|&t| t <= MAX_POINTS as u64);
                if total.is_none() {
                    let approx: f64 = self.axes.iter().map(|a| a.values.len() as f64).product();
                    return Err(bad(
                        "axis",
                        format!(
                            "the grid has {} = {approx:.3e} points, more than {MAX_POINTS}",
                            counts.join(" x ")
                        ),
                    ));
                }
                // The grid's points and a config of each while they are checked.
                let bytes = total.and_then(|t| t.checked_mul(64 * self.axes.len() as u64 + 4096));
                squeeze_limits::check_bytes("axis", "the grid's points", bytes)
                    .map_err(|e| bad(e.key, e.message))?;
                for p in self.grid() {
                    self.point(&p)?;
                }
            }
            Some(b) => {
                for &o in &self.axes[b.outer].values {
                    for v in [b.lo, b.hi] {
                        let mut p = vec![0.0; 2];
                        p[b.outer] = o;
                        p[b.bisect] = v;
                        self.point(&p)?;
                    }
                }
            }
        }
        Ok(())
    }

    /// All grid points in canonical order (the last axis fastest).
    pub fn grid(&self) -> Vec<Vec<f64>> {
        let mut out = vec![vec![]];
        for a in &self.axes {
            let mut next = Vec::with_capacity(out.len() * a.values.len());
            for p in &out {
                for &v in &a.values {
                    let mut q = p.clone();
                    q.push(v);
                    next.push(q);
                }
            }
            out = next;
        }
        out
    }

    /// The run config of the point with these axis values (in axis order).
    pub fn point(&self, values: &[f64]) -> Result<PointSpec, SweepError> {
        assert_eq!(values.len(), self.axes.len());
        let mut t = config_table(&self.base);
        let describe = || {
            self.axes
                .iter()
                .zip(values)
                .map(|(a, v)| format!("{} = {}", a.name, fmt(*v)))
                .collect::<Vec<_>>()
                .join(", ")
        };
        // Plain keys first, then d/R0 (it reads the radius or neck radius they may have set).
        let mut order: Vec<usize> = (0..self.axes.len()).collect();
        order.sort_by_key(|&i| !matches!(self.axes[i].target, Target::Key { .. }));
        for i in order {
            let a = &self.axes[i];
            let v = values[i];
            let (key, value) = match &a.target {
                Target::Key { key } => (key.clone(), v),
                Target::RatioViaD => {
                    let r0 = get(&t, "container.radius")
                        .and_then(as_f64)
                        .unwrap_or(f64::NAN);
                    ("geometry.neck_radius".to_string(), v * r0)
                }
                Target::RatioViaR0 => {
                    let d = get(&t, "geometry.neck_radius")
                        .and_then(as_f64)
                        .unwrap_or(f64::NAN);
                    ("container.radius".to_string(), d / v)
                }
            };
            set(&mut t, &key, value, a.integer).map_err(|m| bad(format!("axis[{i}].key"), m))?;
        }
        let text = toml::to_string(&t).expect("tables serialise");
        let config = RunConfig::from_toml(&text).map_err(|e| SweepError::Point {
            point: describe(),
            key: e.key,
            message: e.message,
        })?;
        let hash = config_hash(&config);
        Ok(PointSpec {
            params: self
                .axes
                .iter()
                .zip(values)
                .map(|(a, v)| (a.name.clone(), *v))
                .collect(),
            run_dir: format!("runs/{hash}"),
            hash,
            config,
        })
    }

    /// The number of points a sweep will run at most (grid) or is expected to run (boundary,
    /// bisection from the full bracket on every line).
    pub fn expected_points(&self) -> usize {
        match &self.boundary {
            None => self.axes.iter().map(|a| a.values.len()).product(),
            Some(b) => self.axes[b.outer].values.len() * crate::plan::bisection_runs(b),
        }
    }

    /// Values of the parameters of a record, in axis order (None if one is missing).
    pub fn values_of(&self, params: &BTreeMap<String, f64>) -> Option<Vec<f64>> {
        self.axes
            .iter()
            .map(|a| params.get(&a.name).copied())
            .collect()
    }
}

fn resolve_axis(
    i: usize,
    a: &AxisSpec,
    table: &toml::Table,
    mode: Mode,
) -> Result<Axis, SweepError> {
    let k = |f: &str| format!("axis[{i}].{f}");
    let ratio = matches!(a.key.as_str(), "d/R0" | "d/r0" | "ratio");
    let target = if ratio {
        match a.via.as_deref().unwrap_or("geometry.neck_radius") {
            "geometry.neck_radius" | "d" => Target::RatioViaD,
            "container.radius" | "R0" | "r0" => Target::RatioViaR0,
            other => {
                return Err(bad(
                    k("via"),
                    format!("must be `geometry.neck_radius` (d = ratio R0) or `container.radius` (R0 = d / ratio), got `{other}`"),
                ))
            }
        }
    } else {
        if a.via.is_some() {
            return Err(bad(k("via"), "only a d/R0 axis takes `via`"));
        }
        if parse_key(&a.key).is_none() {
            return Err(bad(
                k("key"),
                format!(
                    "`{}` is not a config key (table.key or table.key[i] with i in 0..=2, e.g. fluid.body_force[0]) or d/R0",
                    squeeze_limits::text::echo(&a.key)
                ),
            ));
        }
        Target::Key { key: a.key.clone() }
    };
    if let Target::Key { key } = &target {
        if key == "run.threads" {
            return Err(bad(
                k("key"),
                "run.threads does not change results; give --threads instead",
            ));
        }
        let (parts, _) = parse_key(key).expect("checked");
        if !matches!(
            parts[0].as_str(),
            "geometry" | "fluid" | "run" | "output" | "container"
        ) {
            return Err(bad(
                k("key"),
                format!("`{key}`: the tables are geometry, fluid, run, output and container"),
            ));
        }
    }
    // Integer keys: those the resolved base config holds as integers.
    let integer = match &target {
        Target::Key { key } => matches!(get(table, key), Some(toml::Value::Integer(_))),
        _ => false,
    };
    if let Target::Key { key } = &target {
        if let Some(v) = get(table, key) {
            if as_f64(v).is_none() {
                return Err(bad(
                    k("key"),
                    format!("`{key}` is not a number in the run config"),
                ));
            }
        }
    }
    let name = a
        .name
        .clone()
        .unwrap_or_else(|| if ratio { "d/R0".into() } else { a.key.clone() });
    if name.is_empty() || name.len() > 64 {
        return Err(bad(k("name"), "must have 1 to 64 characters"));
    }
    let scale_given = a.scale;
    let values = match (&a.values, a.from, a.to) {
        (Some(v), None, None) => {
            if a.steps.is_some() || a.scale.is_some() {
                return Err(bad(
                    k("values"),
                    "give either values or from/to/steps/scale",
                ));
            }
            if v.is_empty() || v.len() > 10_000 {
                return Err(bad(
                    k("values"),
                    format!("must hold 1 to 10000 values, got {}", v.len()),
                ));
            }
            v.clone()
        }
        (None, Some(from), Some(to)) => {
            for (f, x) in [("from", from), ("to", to)] {
                if !x.is_finite() {
                    return Err(bad(k(f), format!("must be finite, got {x}")));
                }
            }
            let scale = scale_given.unwrap_or(if from > 0.0 && to > 0.0 {
                Scale::Log
            } else {
                Scale::Linear
            });
            if scale == Scale::Log && !(from > 0.0 && to > 0.0) {
                return Err(bad(k("scale"), "a log range needs from > 0 and to > 0"));
            }
            match mode {
                Mode::Boundary if a.steps.is_none() => vec![from, to],
                _ => {
                    let n = a.steps.ok_or_else(|| {
                        bad(
                            k("steps"),
                            "a grid range needs steps (the number of values, in [1, 10000])",
                        )
                    })?;
                    if !(1..=10_000).contains(&n) {
                        return Err(bad(k("steps"), format!("must lie in [1, 10000], got {n}")));
                    }
                    (0..n)
                        .map(|j| {
                            let t = if n == 1 {
                                0.0
                            } else {
                                j as f64 / (n - 1) as f64
                            };
                            match scale {
                                Scale::Linear => from + t * (to - from),
                                Scale::Log => (from.ln() + t * (to.ln() - from.ln())).exp(),
                            }
                        })
                        .map(|v| if integer { v.round() } else { v })
                        .collect()
                }
            }
        }
        (None, Some(_), None) => return Err(bad(k("to"), "a range needs from and to")),
        (None, None, Some(_)) => return Err(bad(k("from"), "a range needs from and to")),
        (None, None, None) => {
            return Err(bad(
                k("values"),
                "give values = [...] or from, to (and steps)",
            ))
        }
        _ => return Err(bad(k("values"), "give either values or from/to")),
    };
    for v in &values {
        if !v.is_finite() {
            return Err(bad(k("values"), format!("must be finite, got {v}")));
        }
        if ratio && !(*v > 0.0 && *v <= 10.0) {
            return Err(bad(
                k("values"),
                format!("d/R0 must lie in (0, 10], got {}", fmt(*v)),
            ));
        }
        if integer && v.fract() != 0.0 {
            return Err(bad(
                k("values"),
                format!("`{}` takes integers, got {}", a.key, fmt(*v)),
            ));
        }
    }
    let scale = scale_given.unwrap_or_else(|| {
        if values.len() >= 2 && values.iter().all(|&v| v > 0.0) {
            let (mn, mx) = values
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
            if mx / mn >= 20.0 {
                return Scale::Log;
            }
        }
        match (a.from, a.to) {
            (Some(f), Some(t)) if f > 0.0 && t > 0.0 => Scale::Log,
            _ => Scale::Linear,
        }
    });
    Ok(Axis {
        name,
        target,
        values,
        scale,
        integer,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    pub const BASE: &str = concat!(
        "\n[geometry]\n",
        squeeze_sim::small_duct!(),
        r#"[fluid]
body_force = [2e-4, 0, 0]
[container]
radius = 4.0
faces = 320
release_distance = 6.0
"#
    );

    fn sweep(axes: &str) -> Result<Sweep, SweepError> {
        let base = BASE
            .replace("[geometry]", "[base.geometry]")
            .replace("[fluid]", "[base.fluid]")
            .replace("[container]", "[base.container]");
        let text = format!("{axes}\n{base}");
        Sweep::from_toml(&text, Path::new("."))
    }

    #[test]
    fn axes_set_keys_and_ratios() {
        let s = sweep(
            "[[axis]]\nkey = \"fluid.body_force[0]\"\nname = \"F\"\nvalues = [1e-4, 3e-4]\n\
             [[axis]]\nkey = \"d/R0\"\nvalues = [0.5, 0.75]\n\
             [[axis]]\nkey = \"geometry.neck_length\"\nvalues = [4, 8]\n",
        )
        .unwrap();
        assert_eq!(s.grid().len(), 8);
        assert!(s.axes[2].integer && !s.axes[0].integer);
        let p = s.point(&[3e-4, 0.75, 8.0]).unwrap();
        assert_eq!(p.config.fluid.body_force[0], 3e-4);
        assert_eq!(p.config.geometry.neck_radius, Some(3.0));
        assert_eq!(p.config.geometry.neck_length, Some(8));
        assert_eq!(p.params[1], ("d/R0".to_string(), 0.75));
        // Same values, same hash; another value, another hash.
        assert_eq!(p.hash, s.point(&[3e-4, 0.75, 8.0]).unwrap().hash);
        assert_ne!(p.hash, s.point(&[1e-4, 0.75, 8.0]).unwrap().hash);
        // Through R0.
        let s = sweep("[[axis]]\nkey = \"d/R0\"\nvia = \"container.radius\"\nvalues = [0.75]\n")
            .unwrap();
        assert_eq!(
            s.point(&[0.75]).unwrap().config.container.unwrap().radius,
            4.0
        );
    }

    #[test]
    fn ranges() {
        let s =
            sweep("[[axis]]\nkey = \"fluid.body_force[0]\"\nfrom = 1e-4\nto = 1e-3\nsteps = 3\n")
                .unwrap();
        let v = &s.axes[0].values;
        assert!((v[1] - 1e-4 * 10f64.sqrt()).abs() < 1e-15 && s.axes[0].scale == Scale::Log);
        let s = sweep("[[axis]]\nkey = \"geometry.neck_length\"\nfrom = 2\nto = 9\nsteps = 3\nscale = \"linear\"\n").unwrap();
        assert_eq!(s.axes[0].values, vec![2.0, 6.0, 9.0]);
    }

    fn key_of(axes: &str) -> String {
        match sweep(axes).unwrap_err() {
            SweepError::Spec { key, .. } | SweepError::Point { key, .. } => key,
            e => panic!("{e}"),
        }
    }

    #[test]
    fn bad_input_names_the_key() {
        assert_eq!(
            key_of("[[axis]]\nkey = \"fluid.nonsense[0\"\nvalues = [1]\n"),
            "axis[0].key"
        );
        assert_eq!(
            key_of("[[axis]]\nkey = \"fluid.tau\"\nfrom = 0.6\n"),
            "axis[0].to"
        );
        assert_eq!(
            key_of("[[axis]]\nkey = \"fluid.tau\"\nfrom = 0.6\nto = 1\n"),
            "axis[0].steps"
        );
        assert_eq!(
            key_of("[[axis]]\nkey = \"geometry.neck_length\"\nvalues = [2.5]\n"),
            "axis[0].values"
        );
        assert_eq!(
            key_of("[[axis]]\nkey = \"d/R0\"\nvia = \"x\"\nvalues = [0.5]\n"),
            "axis[0].via"
        );
        // A value the run config refuses: the run config's key, with the point.
        let e = sweep("[[axis]]\nkey = \"fluid.tau\"\nvalues = [0.8, 0.4]\n").unwrap_err();
        let s = e.to_string();
        assert!(s.contains("fluid.tau") && s.contains("0.4"), "{s}");
        assert_eq!(
            key_of("[[axis]]\nkey = \"d/R0\"\nvalues = [0.5, 3.0]\n"),
            "geometry.neck_radius"
        );
        assert_eq!(
            key_of("mode = \"boundary\"\n[[axis]]\nkey = \"fluid.tau\"\nvalues = [1]\n"),
            "boundary"
        );
        assert_eq!(
            key_of("mode = \"boundary\"\n[boundary]\naxis = \"F\"\nrel_tol = 2\n[[axis]]\nkey = \"fluid.tau\"\nvalues = [1]\n[[axis]]\nkey = \"fluid.body_force[0]\"\nname = \"F\"\nfrom = 1e-4\nto = 1e-3\n"),
            "boundary.rel_tol"
        );
        assert_eq!(
            key_of("mode = \"boundary\"\n[boundary]\naxis = \"G\"\n[[axis]]\nkey = \"fluid.tau\"\nvalues = [1]\n[[axis]]\nkey = \"fluid.body_force[0]\"\nname = \"F\"\nfrom = 1e-4\nto = 1e-3\n"),
            "boundary.axis"
        );
        assert_eq!(
            key_of("[[axis]]\nkey = \"fluid.tau\"\nvalues = [1]\nbogus = 1\n"),
            "sweep"
        );
    }
}
