//! Outputs drawn from points.jsonl alone: phase.csv, boundary.csv, phase.png, vmin.png, and the
//! limiting model's boundary as an overlay.

use std::path::Path;

use squeeze_plot::phase_map::{phase_map, vmin_chart, Axes, Bracket, MapPoint, Marker, PhaseMap};
use squeeze_theory::dynamics::{critical_force_fast, Dynamics, DEFAULT_ETA};
use squeeze_theory::{Material, NeckGeometry, Passage, Units};

use crate::plan::{lines, Line, LineStatus, Membership};
use crate::spec::{ForceModel, OverlaySpec, Sweep};
use crate::store::{load, sort_canonical, Outcome, PointRecord, POINTS};
use crate::SweepError;

/// A point of this sweep with its values in axis order.
pub struct Row {
    pub values: Vec<f64>,
    pub rec: PointRecord,
}

/// The sweep and its points from DIR/points.jsonl.
pub fn read(dir: &Path) -> Result<(Sweep, Vec<Row>, Vec<Line>), SweepError> {
    let path = dir.join(POINTS);
    let loaded = load(&path)?;
    let sweep = loaded.sweep.ok_or_else(|| SweepError::Store {
        path: path.clone(),
        message: "no sweep header (is this a sweep folder?)".into(),
    })?;
    let mut pts = loaded.points;
    sort_canonical(&sweep, &mut pts);
    let mut m = Membership::new();
    let rows: Vec<Row> = pts
        .into_iter()
        .filter_map(|r| m.values(&sweep, &r).map(|values| Row { values, rec: r }))
        .collect();
    let recs: Vec<PointRecord> = rows.iter().map(|r| r.rec.clone()).collect();
    let ls = if sweep.boundary.is_some() {
        lines(&sweep, &recs, &mut m)
    } else {
        vec![]
    };
    Ok((sweep, rows, ls))
}

fn opt<T: ToString>(v: Option<T>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Writes phase.csv (and boundary.csv in boundary mode), phase.png and vmin.png into `dir`.
pub fn write_all(dir: &Path) -> Result<Vec<String>, SweepError> {
    let (sweep, rows, ls) = read(dir)?;
    let mut written = vec![];
    let mut csv = String::new();
    for a in &sweep.axes {
        csv.push_str(&csv_field(&a.name));
        csv.push(',');
    }
    csv.push_str("outcome,v_min,passage_time,steps,v_free,hash,run_dir\n");
    for r in &rows {
        for v in &r.values {
            csv.push_str(&format!("{v:e},"));
        }
        csv.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            r.rec.outcome.name(),
            opt(r.rec.v_min.map(|v| format!("{v:e}"))),
            opt(r.rec.passage_time),
            r.rec.steps,
            opt(r.rec.v_free.map(|v| format!("{v:e}"))),
            r.rec.hash,
            csv_field(&r.rec.run_dir)
        ));
    }
    crate::store::write_atomic(&dir.join("phase.csv"), csv.as_bytes())?;
    written.push("phase.csv".to_string());
    if let Some(b) = &sweep.boundary {
        let mut t = format!(
            "{},status,stuck,pass,critical,runs,non_monotone\n",
            csv_field(&sweep.axes[b.outer].name)
        );
        for l in &ls {
            t.push_str(&format!(
                "{:e},{},{},{},{},{},{}\n",
                l.outer,
                status_name(&l.status),
                opt(l.stuck.map(|v| format!("{v:e}"))),
                opt(l.pass.map(|v| format!("{v:e}"))),
                opt(l.critical.map(|v| format!("{v:e}"))),
                l.runs,
                l.non_monotone
            ));
        }
        crate::store::write_atomic(&dir.join("boundary.csv"), t.as_bytes())?;
        written.push("boundary.csv".to_string());
    }
    let overlay = sweep
        .overlay
        .as_ref()
        .map(|o| overlay_curve(&sweep, o, &rows, &ls));
    // Each plot is drawn into a temporary file and renamed: a failure leaves no partial image.
    fn plot_error(name: &'static str) -> impl Fn(std::io::Error) -> SweepError {
        move |m| SweepError::Plot(format!("{name}: {m}"))
    }
    phase_png(
        &dir.join("phase.png"),
        &sweep,
        &rows,
        &ls,
        overlay.as_deref(),
    )
    .map_err(plot_error("phase.png"))?;
    written.push("phase.png".to_string());
    vmin_png(&dir.join("vmin.png"), &sweep, &rows).map_err(plot_error("vmin.png"))?;
    written.push("vmin.png".to_string());
    Ok(written)
}

pub fn status_name(s: &LineStatus) -> &'static str {
    match s {
        LineStatus::Waiting => "waiting",
        LineStatus::Open => "open",
        LineStatus::Done => "done",
        LineStatus::AllPass => "all-pass",
        LineStatus::AllStuck => "all-stuck",
        LineStatus::Stopped => "stopped",
    }
}

/// Whether the limiting model passes at this config: `Some(F - F*)` (lattice force units).
pub fn theory_margin(cfg: &squeeze_sim::RunConfig, o: &OverlaySpec) -> Option<f64> {
    let c = cfg.container.as_ref()?;
    let g = &cfg.geometry;
    let d = g.neck_radius?;
    let r0 = c.radius;
    let l = match g.neck {
        squeeze_lattice::NeckKind::Finite => g.neck_length? as f64,
        squeeze_lattice::NeckKind::Infinite => f64::INFINITY,
        _ => return None,
    };
    let f = cfg.fluid.body_force[0];
    let pi = std::f64::consts::PI;
    let force_lat = match o.force {
        ForceModel::Blocked => f * g.nx as f64 * pi * d * d + c.external_force[0],
        ForceModel::Volume => f * 4.0 / 3.0 * pi * r0.powi(3) + c.external_force[0],
        ForceModel::Direct => c.external_force[0],
    };
    if d >= r0 {
        return Some(force_lat);
    }
    let u = Units::from_fluid(o.nu, o.cs, o.rho, cfg.fluid.tau).ok()?;
    let kappa_lat = o.kappa_a.unwrap_or((c.kappa_s + 2.0 * c.kappa_alpha) / 3.0);
    let geom = NeckGeometry::new(u.length_to_si(r0), u.length_to_si(d), u.length_to_si(l));
    let p = Passage::new(geom, Material::capsule(u.surface_modulus_to_si(kappa_lat))).ok()?;
    let fc = critical_force_fast(&p, DEFAULT_ETA, Dynamics::Overdamped).ok()?;
    Some(force_lat - u.force_to_lattice(fc))
}

/// Plot coordinate of a value.
fn tr(v: f64, log: bool) -> f64 {
    if log {
        v.log10()
    } else {
        v
    }
}
fn untr(v: f64, log: bool) -> f64 {
    if log {
        10f64.powf(v)
    } else {
        v
    }
}

struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

fn frame(sweep: &Sweep, rows: &[Row]) -> Frame {
    let p = &sweep.plot;
    let xs: Vec<f64> = sweep.axes[p.x]
        .values
        .iter()
        .copied()
        .chain(rows.iter().map(|r| r.values[p.x]))
        .map(|v| tr(v, p.x_log))
        .collect();
    let ys: Vec<f64> = match p.y {
        Some(y) => sweep.axes[y]
            .values
            .iter()
            .copied()
            .chain(rows.iter().map(|r| r.values[y]))
            .map(|v| tr(v, p.y_log))
            .collect(),
        None => vec![0.0],
    };
    let span = |v: &[f64]| {
        let (a, b) = v
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        let pad = if b > a {
            0.06 * (b - a)
        } else {
            0.5f64.max(a.abs() * 0.1)
        };
        (a - pad, b + pad)
    };
    let (x0, x1) = span(&xs);
    let (y0, y1) = span(&ys);
    // A free band above the highest point for the legend (upper left), so it hides no point.
    let y1 = y1 + 0.2 * (y1 - y0);
    Frame { x0, x1, y0, y1 }
}

/// The model's boundary across the plotted x range: for each of 40 x values, the first change of
/// the model's outcome along y (40 samples, then bisection).
pub fn overlay_curve(
    sweep: &Sweep,
    o: &OverlaySpec,
    rows: &[Row],
    _ls: &[Line],
) -> Vec<(f64, f64)> {
    let p = &sweep.plot;
    let Some(yi) = p.y else { return vec![] };
    let f = frame(sweep, rows);
    let base: Vec<f64> = sweep.axes.iter().map(|a| a.values[0]).collect();
    let margin = |x: f64, y: f64| -> Option<f64> {
        let mut v = base.clone();
        v[p.x] = untr(x, p.x_log);
        v[yi] = untr(y, p.y_log);
        if sweep.axes[p.x].integer {
            v[p.x] = v[p.x].round();
        }
        if sweep.axes[yi].integer {
            v[yi] = v[yi].round();
        }
        let pt = sweep.point(&v).ok()?;
        theory_margin(&pt.config, o)
    };
    let mut out = vec![];
    let (nx, ny) = (40, 40);
    for i in 0..=nx {
        let x = f.x0 + (f.x1 - f.x0) * i as f64 / nx as f64;
        let mut prev: Option<(f64, f64)> = None;
        for j in 0..=ny {
            let y = f.y0 + (f.y1 - f.y0) * j as f64 / ny as f64;
            let Some(m) = margin(x, y) else {
                prev = None;
                continue;
            };
            if let Some((yp, mp)) = prev {
                if (mp > 0.0) != (m > 0.0) {
                    let (mut a, mut b, mut ma) = (yp, y, mp);
                    for _ in 0..30 {
                        let c = 0.5 * (a + b);
                        match margin(x, c) {
                            Some(mc) if (mc > 0.0) == (ma > 0.0) => {
                                a = c;
                                ma = mc;
                            }
                            Some(_) => b = c,
                            None => break,
                        }
                    }
                    out.push((x, 0.5 * (a + b)));
                    break;
                }
            }
            prev = Some((y, m));
        }
    }
    out
}

/// The plotted axes of the sweep (names, log flags, frame).
fn plot_axes(sweep: &Sweep, rows: &[Row]) -> Axes {
    let p = &sweep.plot;
    let f = frame(sweep, rows);
    Axes {
        x_name: sweep.axes[p.x].name.clone(),
        x_log: p.x_log,
        y_name: p.y.map(|y| sweep.axes[y].name.clone()),
        y_log: p.y_log,
        frame: (f.x0, f.x1, f.y0, f.y1),
    }
}

fn marker(o: Outcome) -> Marker {
    match o {
        Outcome::Pass => Marker::Pass,
        Outcome::Stuck => Marker::Stuck,
        Outcome::Unstable => Marker::Unstable,
        Outcome::Undecided => Marker::Undecided,
    }
}

fn phase_png(
    path: &Path,
    sweep: &Sweep,
    rows: &[Row],
    ls: &[Line],
    overlay: Option<&[(f64, f64)]>,
) -> std::io::Result<()> {
    let p = &sweep.plot;
    let (xl, yl) = (p.x_log, p.y_log);
    let points = rows
        .iter()
        .map(|r| MapPoint {
            x: tr(r.values[p.x], xl),
            y: p.y.map_or(0.0, |y| tr(r.values[y], yl)),
            marker: marker(r.rec.outcome),
            outcome: r.rec.outcome.name(),
            v_min: r.rec.v_min,
        })
        .collect();
    let boundary = match (&sweep.boundary, p.y) {
        (Some(b), Some(_)) => {
            let pt = |outer: f64, v: f64| {
                if p.x == b.bisect {
                    (tr(v, xl), tr(outer, yl))
                } else {
                    (tr(outer, xl), tr(v, yl))
                }
            };
            let mut done: Vec<&Line> = ls.iter().filter(|l| l.status == LineStatus::Done).collect();
            done.sort_by(|a, c| a.outer.total_cmp(&c.outer));
            Some(
                done.iter()
                    .map(|l| Bracket {
                        critical: pt(l.outer, l.critical.expect("done")),
                        stuck: pt(l.outer, l.stuck.expect("done")),
                        pass: pt(l.outer, l.pass.expect("done")),
                    })
                    .collect(),
            )
        }
        _ => None,
    };
    let map = PhaseMap {
        caption: match &sweep.boundary {
            Some(_) => "pass/stuck and the bisected boundary (colour: v_min)",
            None => "pass/stuck (colour: v_min)",
        },
        axes: plot_axes(sweep, rows),
        points,
        boundary,
        model: overlay.map(|o| ("limiting model (overdamped F*)", o)),
    };
    phase_map(path, &map)
}

fn vmin_png(path: &Path, sweep: &Sweep, rows: &[Row]) -> std::io::Result<()> {
    let p = &sweep.plot;
    let xl = p.x_log;
    // Curves: one per value of the y axis (or one).
    let mut keys: Vec<f64> = rows
        .iter()
        .map(|r| p.y.map_or(0.0, |y| r.values[y]))
        .collect();
    keys.sort_by(|a, b| a.total_cmp(b));
    keys.dedup();
    let curves: Vec<(String, Vec<(f64, f64)>)> = keys
        .iter()
        .map(|&k| {
            let mut pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| p.y.map_or(0.0, |y| r.values[y]) == k && r.rec.outcome == Outcome::Pass)
                .filter_map(|r| {
                    r.rec
                        .v_min
                        .filter(|v| v.is_finite())
                        .map(|v| (tr(r.values[p.x], xl), v))
                })
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let name = match p.y {
                Some(y) => format!("{} = {}", sweep.axes[y].name, squeeze_theory::fmt_num(k)),
                None => "v_min".to_string(),
            };
            (name, pts)
        })
        .filter(|(_, pts)| !pts.is_empty())
        .collect();
    vmin_chart(path, &plot_axes(sweep, rows), &curves)
}
