//! `squeeze theory figures`: every figure of the limiting models, PNG + CSV, into a directory.

use crate::theory_output::{
    flag_error, fmt_len, modulus_label, result_error, write_csv, write_pairs_csv,
};
use anyhow::{bail, Context, Result};
use clap::Args;
use squeeze_plot::chart::{boundary_plot, line_plot, line_plot_within, Series};
use squeeze_theory::barrier::barrier_table;
use squeeze_theory::energy::energy_curve;
use squeeze_theory::grid::{linspace, Grid};
use squeeze_theory::params::{check_length, default_phase_force, positive_up_to, KAPPA_A_MAX};
use squeeze_theory::phase::{force_boundary, modulus_boundary};
use squeeze_theory::spine::{spine_table, Spine};
use squeeze_theory::vmin::vmin_curve;
use squeeze_theory::{fmt_num, Dynamics, Material, ModelKind, ModelParams, NeckGeometry, Passage};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args)]
pub struct FiguresArgs {
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Capsule area modulus for the v_min and phase figures (J/m^2); the paper's 1e5 gives forces
    /// ~0.1 N, 1e-5 matches its pN axes (docs/theory.md).
    #[arg(long = "kappa-a", value_parser = squeeze_theory::quantity::surface_modulus, default_value = "1e-5", allow_hyphen_values = true)]
    kappa_a: f64,
    /// Neck length for the v_min and phase figures.
    #[arg(long, value_parser = squeeze_theory::quantity::length, default_value = "1um", allow_hyphen_values = true)]
    l: f64,
}

const UM: f64 = 1e-6;

/// `L = 0.5 um`, or `L = inf`.
fn len_name(l: f64) -> String {
    if l.is_finite() {
        format!("L = {:.1} um", l / UM)
    } else {
        "L = inf".into()
    }
}

pub fn figures_cmd(a: FiguresArgs) -> Result<()> {
    let t0 = Instant::now();
    let out = &a.out;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    if !(a.kappa_a.is_finite() && a.kappa_a > 0.0) {
        bail!(
            "invalid --kappa-a = {}: must be a finite number > 0 (J/m^2)",
            fmt_num(a.kappa_a)
        );
    }
    positive_up_to("kappa_a", a.kappa_a, KAPPA_A_MAX, "J/m^2").map_err(flag_error)?;
    let r0 = UM;
    check_length("l", a.l, r0).map_err(flag_error)?;
    let lengths = [0.0, 0.5 * UM, UM, 2.0 * UM, 4.0 * UM, f64::INFINITY];
    let mut files = Vec::new();

    // 1. Energy vs x for several L.
    for (model, d, mat) in [
        ("capsule", 0.2 * UM, Material::capsule(1.0)),
        ("vesicle", 0.3 * UM, Material::vesicle(2e-19)),
    ] {
        let mut series = Vec::new();
        let mut rows = Vec::new();
        let mut labels = Vec::new();
        let scale = if model == "capsule" { 1e-15 } else { 1e-18 };
        for &l in &lengths {
            let p = Passage::new(NeckGeometry::new(r0, d, l), mat).map_err(flag_error)?;
            let c = energy_curve(&p, 150);
            series.push(Series {
                name: len_name(l),
                points: c.iter().map(|pt| (pt.x / UM, pt.energy / scale)).collect(),
            });
            for pt in c {
                rows.push(vec![l, pt.x, pt.energy, pt.de_dx]);
                labels.push(pt.stage.to_string());
            }
        }
        let f = format!("energy_{model}");
        write_csv(
            &out.join(format!("{f}.csv")),
            "L_m,x_m,energy_J,dE_dx_N,stage",
            &rows,
            Some(&labels),
        )?;
        let (ylab, sub) = if model == "capsule" {
            ("E - E_I (fJ)", "kappa_A = 1 J/m^2, d = 0.2 um")
        } else {
            ("E - E_I (aJ)", "kappa_B = 2e-19 J, d = 0.3 um")
        };
        // The infinite neck's energy keeps rising: show the window of the finite necks.
        let finite = || {
            series
                .iter()
                .filter(|s| s.name != "L = inf")
                .flat_map(|s| s.points.iter().copied())
        };
        let top = finite().map(|p| p.1).fold(0.0f64, f64::max);
        let right = finite().map(|p| p.0).fold(0.0f64, f64::max);
        let window = (-2.0, right, -0.05 * top, 1.25 * top);
        line_plot_within(
            &out.join(format!("{f}.png")),
            &format!("{model}: energy along the passage, R0 = 1 um, {sub}"),
            "x (um)",
            ylab,
            &series,
            false,
            Some(window),
        )?;
        files.push(f);
    }

    // 2. Barrier vs d/R0 for several L.
    let ratios = linspace(0.1, 0.95, 35);
    for (model, kind) in [
        ("capsule", ModelKind::Capsule),
        ("vesicle", ModelKind::Vesicle),
    ] {
        let m = model_params(kind, a.l, a.kappa_a);
        let rows = barrier_table(&m, &ratios, &lengths).map_err(flag_error)?;
        let series: Vec<Series> = lengths
            .iter()
            .map(|&l| Series {
                name: len_name(l),
                points: rows
                    .iter()
                    .filter(|r| r.l == l.is_finite().then_some(l))
                    .map(|r| (r.ratio, r.barrier))
                    .collect(),
            })
            .collect();
        let f = format!("barrier_{model}");
        let t: Vec<Vec<f64>> = rows
            .iter()
            .map(|r| {
                vec![
                    r.ratio,
                    r.l.unwrap_or(f64::INFINITY),
                    r.barrier,
                    r.x_barrier,
                ]
            })
            .collect();
        let labels: Vec<String> = rows.iter().map(|r| r.stage.to_string()).collect();
        write_csv(
            &out.join(format!("{f}.csv")),
            "d_over_R0,L_m,barrier_J,x_barrier_m,stage_barrier",
            &t,
            Some(&labels),
        )?;
        let k = if model == "capsule" {
            format!("kappa_A = {:e} J/m^2", a.kappa_a)
        } else {
            "kappa_B = 4e-19 J".into()
        };
        line_plot(
            &out.join(format!("{f}.png")),
            &format!("{model}: barrier, R0 = 1 um, {k}"),
            "d/R0",
            "Delta E (J)",
            &series,
            true,
        )?;
        files.push(f);
    }

    // 3. v_min vs d/R0 and vs F_m (inertial, default mass).
    let cap = Material::capsule(a.kappa_a);
    let l = a.l;
    let vr = linspace(0.1, 0.95, 35);
    for (model, mat_r, f_r, mat_f, ratio_f, fmax) in [
        ("capsule", cap, 2e-12, cap, 0.4, 30e-12),
        (
            "vesicle",
            Material::vesicle(4e-19),
            10e-12,
            Material::vesicle(8e-19),
            0.4,
            40e-12,
        ),
    ] {
        let c1 = vmin_curve(
            |x| Passage::new(NeckGeometry::new(r0, x * r0, l), mat_r),
            &vr,
            |_| f_r,
        )
        .map_err(flag_error)?;
        let f = format!("vmin_ratio_{model}");
        let title = format!(
            "{model}: v_min at F_m = {:.0} pN, modulus {:e}, L = {}",
            f_r * 1e12,
            mat_r.modulus(),
            fmt_len(l)
        );
        vmin_figure(out, &f, "d_over_R0,v_min_m_per_s", &title, "d/R0", &c1, 1.0)?;
        files.push(f);
        let fs = linspace(0.5e-12, fmax, 40);
        let c2 = vmin_curve(
            |_| Passage::new(NeckGeometry::new(r0, ratio_f * r0, l), mat_f),
            &fs,
            |x| x,
        )
        .map_err(flag_error)?;
        let f = format!("vmin_force_{model}");
        let title = format!(
            "{model}: v_min at d/R0 = {ratio_f}, modulus {:e}, L = {}",
            mat_f.modulus(),
            fmt_len(l)
        );
        vmin_figure(
            out,
            &f,
            "force_N,v_min_m_per_s",
            &title,
            "F_m (pN)",
            &c2,
            1e12,
        )?;
        files.push(f);
    }

    // 4. Phase diagrams (overdamped boundaries, equal to the default-mass inertial ones to the
    // precision quoted in docs/theory.md).
    let ph = Grid::new(0.1, 0.9, 33);
    for (model, kind) in [
        ("capsule", ModelKind::Capsule),
        ("vesicle", ModelKind::Vesicle),
    ] {
        let m = model_params(kind, l, a.kappa_a);
        let mat = m.material();
        let pts = force_boundary(&m, ph, Dynamics::Overdamped).map_err(flag_error)?;
        let f = format!("phase_{model}_force");
        write_pairs_csv(
            &out.join(format!("{f}.csv")),
            "d_over_R0,critical_force_N",
            &pts,
        )?;
        boundary_plot(
            &out.join(format!("{f}.png")),
            &format!(
                "{model}: F_m vs d/R0, modulus {:e}, L = {}",
                mat.modulus(),
                fmt_len(l)
            ),
            "d/R0",
            "F_m (pN)",
            &pts.iter().map(|&(x, y)| (x, y * 1e12)).collect::<Vec<_>>(),
            false,
            true,
        )?;
        files.push(f);
        let f_mod = default_phase_force(kind);
        let pts = modulus_boundary(&m, ph, f_mod, Dynamics::Overdamped).map_err(flag_error)?;
        let f = format!("phase_{model}_modulus");
        let (kn, ku) = modulus_label(mat);
        write_pairs_csv(
            &out.join(format!("{f}.csv")),
            "d_over_R0,critical_modulus",
            &pts,
        )?;
        boundary_plot(
            &out.join(format!("{f}.png")),
            &format!(
                "{model}: {kn} vs d/R0 at F_m = {:.0} pN, L = {}",
                f_mod * 1e12,
                fmt_len(l)
            ),
            "d/R0",
            &format!("{kn} ({ku})"),
            &pts,
            true,
            true,
        )?;
        files.push(f);
    }

    // 5. Spine.
    let spine = Spine {
        r0,
        kappa_b: 4e-19,
        neck_min: 0.2 * UM,
        neck_max: 0.6 * UM,
        n: 17,
        l: UM,
        motor_min: 5e-12,
        motor_max: 6e-12,
        dynamics: Dynamics::Overdamped,
    };
    spine.check().map_err(flag_error)?;
    let rows = spine_table(&spine).map_err(|e| result_error(e, super::SPINE_FLAGS))?;
    let t: Vec<Vec<f64>> = rows
        .iter()
        .map(|r| {
            vec![
                r.neck_radius,
                r.critical_force,
                r.motors_at_max_force as f64,
                r.motors_at_min_force as f64,
            ]
        })
        .collect();
    write_csv(
        &out.join("spine.csv"),
        "neck_radius_m,critical_force_N,motors_at_6pN,motors_at_5pN",
        &t,
        None,
    )?;
    line_plot(
        &out.join("spine.png"),
        "recycling endosome, R0 = 1 um, kappa_B = 4e-19 J, neck length 1 um",
        "neck radius (um)",
        "F* (pN)",
        &[Series {
            name: "F*".into(),
            points: rows
                .iter()
                .map(|r| (r.neck_radius / UM, r.critical_force_pn))
                .collect(),
        }],
        false,
    )?;
    files.push("spine".into());

    say!(
        "wrote {} figures (PNG + CSV) to {} in {:.2} s:",
        files.len(),
        out.display(),
        t0.elapsed().as_secs_f64()
    );
    for f in files {
        say!("  {f}.png  {f}.csv");
    }
    Ok(())
}

/// A v_min figure: `{file}.csv` of the curve `c` under `header`, and `{file}.png` of v_min
/// (um/s) against x times `x_scale`.
fn vmin_figure(
    out: &Path,
    file: &str,
    header: &str,
    title: &str,
    x_label: &str,
    c: &[(f64, f64)],
    x_scale: f64,
) -> Result<()> {
    write_pairs_csv(&out.join(format!("{file}.csv")), header, c)?;
    let points = c.iter().map(|&(x, y)| (x * x_scale, y * 1e6)).collect();
    let series = [Series {
        name: "v_min".into(),
        points,
    }];
    line_plot(
        &out.join(format!("{file}.png")),
        title,
        x_label,
        "v_min (um/s)",
        &series,
        false,
    )?;
    Ok(())
}

/// The model of the figures: R0 = 1 um, neck length `l`, kappa_A = `kappa_a`, kappa_B =
/// 4e-19 J, in water.
fn model_params(model: ModelKind, l: f64, kappa_a: f64) -> ModelParams {
    ModelParams {
        model,
        r0: UM,
        l,
        kappa_a,
        kappa_b: 4e-19,
        ..Default::default()
    }
}
