//! `squeeze theory ...`: the flags of the limiting models and the printing of their results.
//! The models, their tables and the checks of their inputs live in the `squeeze_theory` crate;
//! `squeeze theory figures` is in `theory_figures.rs`; the plots are drawn by `squeeze_plot::chart`.
//!
//! Quantities accept SI numbers or a number with a unit and an optional SI prefix, e.g.
//! `--r0 1um`, `--force 2pN`, `--kappa-b 4e-19J`, `--kappa-a 1e-5J/m2`, `--l inf`
//! ([`squeeze_theory::quantity`]).

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use serde::Serialize;
use squeeze_theory::barrier::barrier_table;
use squeeze_theory::critical::{CriticalForceReport, CriticalRatioReport};
use squeeze_theory::dynamics::{critical_force, critical_ratio, simulate, Drive, SolverOptions};
use squeeze_theory::dynamics::{Dynamics, Outcome, DEFAULT_MASS};
use squeeze_theory::energy::{check_points, energy_curve, EnergyReport};
use squeeze_theory::grid::Grid;
use squeeze_theory::params::{check_force, check_ratios, default_phase_force};
use squeeze_theory::phase::{force_boundary, modulus_boundary};
use squeeze_theory::quantity::{energy, force, length, mass, surface_modulus, viscosity};
use squeeze_theory::spine::{spine_table, Spine};
use squeeze_theory::trajectory::TrajectoryReport;
use squeeze_theory::{fmt_num, Convention, ModelKind, ModelParams};
use std::path::PathBuf;
use std::time::Instant;

use crate::num::Sig;
use crate::theory_output::{
    dynamics_text, finite, flag_error, fmt_len, modulus_label, print_json, result_error, write_csv,
    write_pairs_csv,
};

/// A line of output (`outln!`: a closed stdout is no error).
macro_rules! say {
    ($($t:tt)*) => {
        outln!($($t)*)
    };
}

use squeeze_plot::chart::boundary_plot;

#[path = "theory_figures.rs"]
mod theory_figures;

// ---------------------------------------------------------------------------------------------
// Arguments.

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    Capsule,
    Vesicle,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ConventionArg {
    /// kappa_B/2 int H^2 dA, H = (c1+c2)/2 (sphere = 2 pi kappa_B; the seed paper's).
    Half,
    /// kappa_B/2 int (c1+c2)^2 dA (sphere = 8 pi kappa_B; the membrane crate's).
    Standard,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum DynamicsArg {
    /// m x'' = -dE/dx - 6 pi eta R0 x' + F_m.
    Inertial,
    /// 6 pi eta R0 x' = F_m - dE/dx.
    Overdamped,
}

/// Container, neck and material.
#[derive(Args, Clone, Debug)]
pub struct ModelArgs {
    /// capsule (volume kept, stretching) or vesicle (area kept, bending).
    #[arg(long, value_enum, default_value = "capsule")]
    model: ModelArg,
    /// Container radius R0 (m; e.g. 1um).
    #[arg(long, value_parser = length, default_value = "1um", allow_hyphen_values = true)]
    r0: f64,
    /// Neck radius d (m; e.g. 0.4um). Overrides --ratio.
    #[arg(long, value_parser = length, allow_hyphen_values = true)]
    d: Option<f64>,
    /// Neck radius as d/R0 (used when --d is not given).
    #[arg(long, default_value_t = 0.4, allow_hyphen_values = true)]
    ratio: f64,
    /// Neck length L (m; `inf` for an infinite neck).
    #[arg(long, value_parser = length, default_value = "1um", allow_hyphen_values = true)]
    l: f64,
    /// Capsule area modulus kappa_A (J/m^2). The seed paper quotes 1e5; 1e-5 matches its pN force axes.
    #[arg(long = "kappa-a", value_parser = surface_modulus, default_value = "1e-5", allow_hyphen_values = true)]
    kappa_a: f64,
    /// Vesicle bending modulus kappa_B (J).
    #[arg(long = "kappa-b", value_parser = energy, default_value = "4e-19", allow_hyphen_values = true)]
    kappa_b: f64,
    /// Curvature convention of the vesicle energy.
    #[arg(long, value_enum, default_value = "half")]
    convention: ConventionArg,
    /// Fluid viscosity (Pa s).
    #[arg(long, value_parser = viscosity, default_value = "1e-3", allow_hyphen_values = true)]
    eta: f64,
    /// Container mass for inertial dynamics (kg).
    #[arg(long, value_parser = mass, allow_hyphen_values = true)]
    mass: Option<f64>,
}

impl ModelArgs {
    /// The model's inputs, unchecked ([`ModelParams::check`] checks them).
    fn params(&self) -> ModelParams {
        ModelParams {
            model: match self.model {
                ModelArg::Capsule => ModelKind::Capsule,
                ModelArg::Vesicle => ModelKind::Vesicle,
            },
            r0: self.r0,
            d: self.d,
            ratio: self.ratio,
            l: self.l,
            kappa_a: self.kappa_a,
            kappa_b: self.kappa_b,
            convention: match self.convention {
                ConventionArg::Half => Convention::Half,
                ConventionArg::Standard => Convention::Standard,
            },
            eta: self.eta,
            mass: self.mass,
        }
    }
}

/// The equations of motion of a `--dynamics` flag for the model `m`.
fn dynamics(m: &ModelParams, d: DynamicsArg) -> Result<Dynamics> {
    match d {
        DynamicsArg::Overdamped => Ok(Dynamics::Overdamped),
        DynamicsArg::Inertial => m.inertial().map_err(flag_error),
    }
}

/// The flags of the model, for [`finite`]'s message.
const MODEL_FLAGS: &str = "--r0, --d/--ratio, --l, --kappa-a/--kappa-b, --eta and --mass";

#[derive(Args)]
pub struct TheoryArgs {
    /// Give up (exit 2) when the command has not finished after this many seconds.
    #[arg(
        long,
        global = true,
        default_value_t = 600.0,
        allow_hyphen_values = true
    )]
    max_seconds: f64,
    #[command(subcommand)]
    cmd: TheoryCommand,
}

/// Ends the process with exit code 2 and a message once `seconds` have passed: a root search
/// that cannot converge must not run on without a word.
fn time_cap(seconds: f64) {
    std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_secs_f64(seconds));
        use std::io::Write as _;
        let _ = writeln!(
            std::io::stderr(),
            "error: --max-seconds = {seconds}: the command did not finish in time; its inputs \
             are likely far from the model's typical range (or raise --max-seconds)"
        );
        std::process::exit(2);
    });
}

#[derive(Subcommand)]
enum TheoryCommand {
    /// E(x) and dE/dx along the passage.
    Energy(EnergyArgs),
    /// Barrier Delta E = max E - E(stage I) against d/R0 for several neck lengths.
    Barrier(BarrierArgs),
    /// x(t), v(t) for a driving force: outcome, v_min, passage time.
    Trajectory(TrajectoryArgs),
    /// Critical force F* for a geometry, or critical d/R0 for a force (--force).
    Critical(CriticalArgs),
    /// Pass/stuck phase diagram: F_m vs d/R0 or modulus vs d/R0 (CSV + PNG).
    Phase(PhaseArgs),
    /// Dendritic spine: critical force of a recycling endosome vs neck radius, and motor counts.
    Spine(SpineArgs),
    /// Regenerate every model figure (PNG + CSV) into a directory.
    Figures(theory_figures::FiguresArgs),
}

#[derive(Args)]
struct Output {
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
    /// Also write the table as CSV to this file.
    #[arg(long)]
    csv: Option<PathBuf>,
}

#[derive(Args)]
struct EnergyArgs {
    #[command(flatten)]
    m: ModelArgs,
    /// Points per stage.
    #[arg(long, default_value_t = 100)]
    points: usize,
    #[command(flatten)]
    out: Output,
}

#[derive(Args)]
struct BarrierArgs {
    #[command(flatten)]
    m: ModelArgs,
    /// d/R0 values: from:to:n.
    #[arg(long, value_parser = Grid::parse, default_value = "0.1:0.95:35", allow_hyphen_values = true)]
    ratios: Grid,
    /// Neck lengths, comma separated (m; `inf` allowed).
    #[arg(long, value_delimiter = ',', value_parser = length, default_value = "0,0.5um,1um,2um,inf", allow_hyphen_values = true)]
    lengths: Vec<f64>,
    #[command(flatten)]
    out: Output,
}

#[derive(Args)]
struct TrajectoryArgs {
    #[command(flatten)]
    m: ModelArgs,
    /// Driving force F_m (N; e.g. 8pN).
    #[arg(long, value_parser = force, allow_hyphen_values = true)]
    force: f64,
    #[arg(long, value_enum, default_value = "inertial")]
    dynamics: DynamicsArg,
    /// Relative tolerance of the integrator.
    #[arg(long, default_value_t = 1e-8, allow_hyphen_values = true)]
    rtol: f64,
    #[command(flatten)]
    out: Output,
}

#[derive(Args)]
struct CriticalArgs {
    #[command(flatten)]
    m: ModelArgs,
    /// With a force: the critical d/R0 at that force instead of F*.
    #[arg(long, value_parser = force, allow_hyphen_values = true)]
    force: Option<f64>,
    /// Dynamics of the root search (default: inertial for F*, overdamped for d/R0).
    #[arg(long, value_enum)]
    dynamics: Option<DynamicsArg>,
    /// Search range of d/R0 for the critical ratio.
    #[arg(long, value_parser = Grid::parse, default_value = "0.02:0.98:2", allow_hyphen_values = true)]
    ratios: Grid,
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum PhaseKind {
    /// F_m vs d/R0 at the given modulus.
    Force,
    /// Modulus vs d/R0 at the given force.
    Modulus,
}

#[derive(Args)]
struct PhaseArgs {
    #[command(flatten)]
    m: ModelArgs,
    #[arg(long, value_enum, default_value = "force")]
    kind: PhaseKind,
    /// Driving force for the modulus diagram (N; default 4pN capsule, 10pN vesicle).
    #[arg(long, value_parser = force, allow_hyphen_values = true)]
    force: Option<f64>,
    /// d/R0 values: from:to:n.
    #[arg(long, value_parser = Grid::parse, default_value = "0.1:0.9:33", allow_hyphen_values = true)]
    ratios: Grid,
    #[arg(long, value_enum, default_value = "overdamped")]
    dynamics: DynamicsArg,
    /// Output directory for CSV and PNG.
    #[arg(long, default_value = ".")]
    out: PathBuf,
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct SpineArgs {
    /// Endosome radius.
    #[arg(long, value_parser = length, default_value = "1um", allow_hyphen_values = true)]
    r0: f64,
    #[arg(long = "kappa-b", value_parser = energy, default_value = "4e-19", allow_hyphen_values = true)]
    kappa_b: f64,
    /// Smallest neck radius.
    #[arg(long = "neck-min", value_parser = length, default_value = "0.2um", allow_hyphen_values = true)]
    neck_min: f64,
    /// Largest neck radius.
    #[arg(long = "neck-max", value_parser = length, default_value = "0.6um", allow_hyphen_values = true)]
    neck_max: f64,
    /// Number of neck radii.
    #[arg(long, default_value_t = 9)]
    n: usize,
    /// Spine neck length (m; `inf` allowed).
    #[arg(long, value_parser = length, default_value = "1um", allow_hyphen_values = true)]
    l: f64,
    /// Force of one myosin motor, low and high estimate.
    #[arg(long = "motor-min", value_parser = force, default_value = "5pN", allow_hyphen_values = true)]
    motor_min: f64,
    #[arg(long = "motor-max", value_parser = force, default_value = "6pN", allow_hyphen_values = true)]
    motor_max: f64,
    #[arg(long, value_enum, default_value = "inertial")]
    dynamics: DynamicsArg,
    #[command(flatten)]
    out: Output,
}

// ---------------------------------------------------------------------------------------------
// Commands.

pub fn run(a: TheoryArgs) -> Result<()> {
    if !(a.max_seconds.is_finite() && a.max_seconds > 0.0 && a.max_seconds <= 1e6) {
        bail!(
            "invalid --max-seconds = {}: must be in (0, 1e6]",
            fmt_num(a.max_seconds)
        );
    }
    time_cap(a.max_seconds);
    match a.cmd {
        TheoryCommand::Energy(a) => energy_cmd(a),
        TheoryCommand::Barrier(a) => barrier_cmd(a),
        TheoryCommand::Trajectory(a) => trajectory_cmd(a),
        TheoryCommand::Critical(a) => critical_cmd(a),
        TheoryCommand::Phase(a) => phase_cmd(a),
        TheoryCommand::Spine(a) => spine_cmd(a),
        TheoryCommand::Figures(a) => theory_figures::figures_cmd(a),
    }
}

fn energy_cmd(a: EnergyArgs) -> Result<()> {
    check_points(a.points).map_err(flag_error)?;
    let m = a.m.params();
    m.check().map_err(flag_error)?;
    let p = m.passage().map_err(flag_error)?;
    let r = EnergyReport::new(&p);
    let curve = energy_curve(&p, a.points);
    finite(
        &[
            ("energy of the free sphere", r.energy_free),
            ("entry jump", r.entry_jump),
            ("barrier", r.barrier),
            ("max dE/dx", r.max_slope),
            ("spherocylinder barrier", r.spherocylinder_barrier),
        ],
        MODEL_FLAGS,
    )?;
    for pt in &curve {
        finite(
            &[("E(x)", pt.energy), ("dE/dx", pt.de_dx), ("x", pt.x)],
            MODEL_FLAGS,
        )?;
    }
    if let Some(path) = &a.out.csv {
        let rows: Vec<Vec<f64>> = curve
            .iter()
            .map(|pt| vec![pt.x, pt.energy, pt.de_dx, pt.area, pt.volume])
            .collect();
        let labels: Vec<String> = curve.iter().map(|pt| pt.stage.to_string()).collect();
        write_csv(
            path,
            "x_m,energy_J,dE_dx_N,area_m2,volume_m3,stage",
            &rows,
            Some(&labels),
        )?;
    }
    if a.out.json {
        #[derive(Serialize)]
        struct J<'a> {
            summary: &'a EnergyReport,
            x: Vec<f64>,
            energy: Vec<f64>,
            de_dx: Vec<f64>,
            stage: Vec<&'static str>,
        }
        return print_json(&J {
            summary: &r,
            x: curve.iter().map(|pt| pt.x).collect(),
            energy: curve.iter().map(|pt| pt.energy).collect(),
            de_dx: curve.iter().map(|pt| pt.de_dx).collect(),
            stage: curve.iter().map(|pt| pt.stage).collect(),
        });
    }
    say!(
        "{} R0 = {} m, d = {} m (d/R0 = {:.4}), L = {}",
        r.model,
        Sig(r.r0),
        Sig(r.d),
        r.d / r.r0,
        fmt_len(p.geom.l)
    );
    say!("stages: I, {}, I", r.stages.join(", "));
    say!(
        "energy of the free sphere (stage I): {} J",
        Sig(r.energy_free)
    );
    say!(
        "entry jump (stage I -> II at contact): {} J",
        Sig(r.entry_jump)
    );
    say!(
        "barrier Delta E = {} J at x = {} m (stage {})",
        Sig(r.barrier),
        Sig(r.x_barrier),
        r.stage_barrier
    );
    say!(
        "steepest rise max dE/dx = {} N at x = {} m (stage {})",
        Sig(r.max_slope),
        Sig(r.x_max_slope),
        r.stage_max_slope
    );
    say!(
        "spherocylinder (infinite neck) Delta E = {} J",
        Sig(r.spherocylinder_barrier)
    );
    if a.out.csv.is_none() {
        say!("(use --csv FILE for the curve)");
    }
    Ok(())
}

fn barrier_cmd(a: BarrierArgs) -> Result<()> {
    let m = a.m.params();
    m.check().map_err(flag_error)?;
    check_ratios(a.ratios).map_err(flag_error)?;
    let rows = barrier_table(&m, &a.ratios.values(), &a.lengths).map_err(flag_error)?;
    for r in &rows {
        finite(
            &[("barrier", r.barrier), ("max dE/dx", r.max_slope)],
            MODEL_FLAGS,
        )?;
    }
    if let Some(path) = &a.out.csv {
        let t: Vec<Vec<f64>> = rows
            .iter()
            .map(|r| {
                let l = r.l.unwrap_or(f64::INFINITY);
                vec![r.ratio, l, r.barrier, r.x_barrier, r.max_slope]
            })
            .collect();
        let labels: Vec<String> = rows.iter().map(|r| r.stage.to_string()).collect();
        write_csv(
            path,
            "d_over_R0,L_m,barrier_J,x_barrier_m,max_dE_dx_N,stage_barrier",
            &t,
            Some(&labels),
        )?;
    }
    if a.out.json {
        return print_json(&rows);
    }
    say!(
        "{:>8} {:>12} {:>14} {:>14} {:>6} {:>14}",
        "d/R0",
        "L (m)",
        "Delta E (J)",
        "x_max (m)",
        "stage",
        "max dE/dx (N)"
    );
    for r in &rows {
        say!(
            "{:>8.4} {:>12} {:>14.6e} {:>14.6e} {:>6} {:>14.6e}",
            r.ratio,
            r.l.map(|l| format!("{l:.3e}")).unwrap_or("inf".into()),
            r.barrier,
            r.x_barrier,
            r.stage,
            r.max_slope
        );
    }
    Ok(())
}

fn trajectory_cmd(a: TrajectoryArgs) -> Result<()> {
    let m = a.m.params();
    m.check_eta().map_err(flag_error)?;
    m.check().map_err(flag_error)?;
    check_force(a.force).map_err(flag_error)?;
    if !(a.rtol > 1e-14 && a.rtol < 1e-2) {
        bail!("invalid --rtol = {}: must be in (1e-14, 1e-2)", a.rtol);
    }
    let p = m.passage().map_err(flag_error)?;
    let dynm = dynamics(&m, a.dynamics)?;
    let drive = Drive {
        force: a.force,
        eta: m.eta,
    };
    let opts = SolverOptions {
        rtol: a.rtol,
        ..Default::default()
    };
    let tr = simulate(&p, drive, dynm, opts).map_err(flag_error)?;
    if let Some(path) = &a.out.csv {
        let rows: Vec<Vec<f64>> = (0..tr.t.len())
            .map(|i| vec![tr.t[i], tr.x[i], tr.v[i]])
            .collect();
        write_csv(path, "t_s,x_m,v_m_per_s", &rows, None)?;
    }
    let r = TrajectoryReport::new(&p, a.force, dynm, &tr);
    finite(
        &[
            ("v_min", r.v_min),
            ("x at v_min", r.x_at_v_min),
            ("passage time", r.passage_time.unwrap_or(0.0)),
            ("stuck position", r.x_stop.unwrap_or(0.0)),
            ("free velocity", r.v_free),
            ("overdamped F*", r.overdamped_critical_force),
        ],
        &format!("--force, {MODEL_FLAGS}"),
    )?;
    if a.out.json {
        return print_json(&r);
    }
    say!(
        "{} F_m = {} N, {}",
        r.model,
        Sig(r.force),
        dynamics_text(r.dynamics)
    );
    match r.outcome {
        Outcome::Pass => say!(
            "outcome: pass; passage time {} s; v_min {} m/s at x = {} m",
            Sig(r.passage_time.unwrap_or(f64::NAN)),
            Sig(r.v_min),
            Sig(r.x_at_v_min)
        ),
        Outcome::Stuck => say!(
            "outcome: stuck at x = {} m",
            Sig(r.x_stop.unwrap_or(f64::NAN))
        ),
    }
    say!(
        "free velocity F_m/zeta = {} m/s; overdamped F* = {} N; {} steps",
        Sig(r.v_free),
        Sig(r.overdamped_critical_force),
        r.steps
    );
    Ok(())
}

fn critical_cmd(a: CriticalArgs) -> Result<()> {
    let m = a.m.params();
    m.check_eta().map_err(flag_error)?;
    m.check().map_err(flag_error)?;
    let Some(f) = a.force else {
        return critical_force_cmd(&m, a.dynamics.unwrap_or(DynamicsArg::Inertial), a.json);
    };
    check_force(f).map_err(flag_error)?;
    check_ratios(a.ratios).map_err(flag_error)?;
    let d = dynamics(&m, a.dynamics.unwrap_or(DynamicsArg::Overdamped))?;
    let drive = Drive {
        force: f,
        eta: m.eta,
    };
    let (lo, hi) = (a.ratios.from, a.ratios.to);
    let r = critical_ratio(m.r0, m.l, m.material(), drive, d, lo, hi).map_err(flag_error)?;
    let rep = CriticalRatioReport::new(m.material(), f, d, r);
    if a.json {
        return print_json(&rep);
    }
    match r {
        Some(r) => say!(
            "{} F_m = {} N: stuck for d/R0 < {:.9} (passes above)",
            rep.model,
            Sig(f),
            r
        ),
        None => say!(
            "{} F_m = {} N: no critical d/R0 in [{lo}, {hi}] (all pass or all stuck)",
            rep.model,
            Sig(f)
        ),
    }
    Ok(())
}

/// `theory critical` without `--force`: F* by root search.
fn critical_force_cmd(m: &ModelParams, d: DynamicsArg, json: bool) -> Result<()> {
    let p = m.passage().map_err(flag_error)?;
    let d = dynamics(m, d)?;
    let t = Instant::now();
    let c = critical_force(&p, m.eta, d, 1e-9).map_err(flag_error)?;
    finite(&[("F*", c.force), ("max dE/dx", c.max_slope)], MODEL_FLAGS)?;
    let r = CriticalForceReport::new(&p, d, &c, t.elapsed().as_secs_f64());
    if json {
        return print_json(&r);
    }
    say!(
        "{} R0 = {} m, d/R0 = {:.4}, L = {}: F* = {:.9e} N ({}, root search)",
        r.model,
        Sig(r.r0),
        r.d / r.r0,
        fmt_len(p.geom.l),
        r.critical_force,
        dynamics_text(d)
    );
    say!(
        "steepest rise max dE/dx = {:.9e} N at x = {} m (the overdamped F*)",
        r.max_slope,
        Sig(r.x_max_slope)
    );
    Ok(())
}

fn phase_cmd(a: PhaseArgs) -> Result<()> {
    let m = a.m.params();
    m.check().map_err(flag_error)?;
    if let Some(f) = a.force {
        check_force(f).map_err(flag_error)?;
    }
    m.check_eta().map_err(flag_error)?;
    check_ratios(a.ratios).map_err(flag_error)?;
    let material = m.material();
    m.passage().map_err(flag_error)?; // validates the modulus and lengths
    let dynm = dynamics(&m, a.dynamics)?;
    let name = material.name();
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let (pts, file, ylab) = match a.kind {
        PhaseKind::Force => (
            force_boundary(&m, a.ratios, dynm).map_err(flag_error)?,
            format!("phase_{name}_force"),
            "F_m (pN)".to_string(),
        ),
        PhaseKind::Modulus => {
            let f = a.force.unwrap_or(default_phase_force(m.model));
            let (k, u) = modulus_label(material);
            (
                modulus_boundary(&m, a.ratios, f, dynm).map_err(flag_error)?,
                format!("phase_{name}_modulus"),
                format!("{k} ({u})"),
            )
        }
    };
    for (r, y) in &pts {
        finite(&[("d/R0", *r), ("boundary", *y)], MODEL_FLAGS)?;
    }
    let csv = a.out.join(format!("{file}.csv"));
    let png = a.out.join(format!("{file}.png"));
    let (header, plot_pts, stuck_above) = match a.kind {
        PhaseKind::Force => (
            "d_over_R0,critical_force_N",
            pts.iter().map(|&(x, y)| (x, y * 1e12)).collect::<Vec<_>>(),
            false,
        ),
        PhaseKind::Modulus => ("d_over_R0,critical_modulus", pts.clone(), true),
    };
    write_pairs_csv(&csv, header, &pts)?;
    boundary_plot(
        &png,
        &format!("{name}: pass/stuck, L = {}", fmt_len(m.l)),
        "d/R0",
        &ylab,
        &plot_pts,
        stuck_above,
        true,
    )?;
    if a.json {
        return print_json(&pts);
    }
    say!(
        "{} boundary points -> {} and {}",
        pts.len(),
        csv.display(),
        png.display()
    );
    for (x, y) in &pts {
        say!("{x:.6} {y:.6e}");
    }
    Ok(())
}

/// The flags of `theory spine`, for a result that is not finite.
const SPINE_FLAGS: &str = "--r0, --kappa-b, --neck-min, --neck-max and --l";

/// The endosome and necks of `theory spine`, checked.
fn spine(a: &SpineArgs) -> Result<Spine> {
    let s = Spine {
        r0: a.r0,
        kappa_b: a.kappa_b,
        neck_min: a.neck_min,
        neck_max: a.neck_max,
        n: a.n,
        l: a.l,
        motor_min: a.motor_min,
        motor_max: a.motor_max,
        dynamics: match a.dynamics {
            DynamicsArg::Overdamped => Dynamics::Overdamped,
            DynamicsArg::Inertial => Dynamics::Inertial { mass: DEFAULT_MASS },
        },
    };
    s.check().map_err(flag_error)?;
    Ok(s)
}

fn spine_cmd(a: SpineArgs) -> Result<()> {
    let rows = spine_table(&spine(&a)?).map_err(|e| result_error(e, SPINE_FLAGS))?;
    if let Some(path) = &a.out.csv {
        let t: Vec<Vec<f64>> = rows
            .iter()
            .map(|r| {
                vec![
                    r.neck_radius,
                    r.ratio,
                    r.critical_force,
                    r.motors_at_max_force as f64,
                    r.motors_at_min_force as f64,
                ]
            })
            .collect();
        write_csv(
            path,
            "neck_radius_m,d_over_R0,critical_force_N,motors_at_motor_max,motors_at_motor_min",
            &t,
            None,
        )?;
    }
    if a.out.json {
        return print_json(&rows);
    }
    say!(
        "recycling endosome R0 = {} m, kappa_B = {} J, spine neck length {}",
        Sig(a.r0),
        Sig(a.kappa_b),
        fmt_len(a.l)
    );
    say!(
        "{:>12} {:>7} {:>10} {:>14}",
        "neck (um)",
        "d/R0",
        "F* (pN)",
        "motors"
    );
    for r in &rows {
        let m = if r.motors_at_max_force == r.motors_at_min_force {
            format!("{}", r.motors_at_max_force)
        } else {
            format!("{}-{}", r.motors_at_max_force, r.motors_at_min_force)
        };
        say!(
            "{:>12.3} {:>7.3} {:>10.3} {:>14}",
            r.neck_radius * 1e6,
            r.ratio,
            r.critical_force_pn,
            m
        );
    }
    say!(
        "(motors: F*/{:.1} pN to F*/{:.1} pN, rounded up)",
        a.motor_max * 1e12,
        a.motor_min * 1e12
    );
    Ok(())
}
