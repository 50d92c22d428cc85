//! Output of `squeeze theory ...` and `squeeze units`: CSV tables, JSON, numbers and labels in
//! words, and the library's errors said with the flags' names.

use crate::num::Sig;
use anyhow::{anyhow, bail, Context, Result};
use serde::Serialize;
use squeeze_theory::{fmt_num, Dynamics, Material, TheoryError};
use std::fmt::Write as _;
use std::path::Path;

/// Every number of a result must be finite: one that is not means the inputs lie where the
/// model's arithmetic fails, and it is reported instead of printed.
pub(crate) fn finite(values: &[(&str, f64)], flags: &str) -> Result<()> {
    if let Some((name, v)) = values.iter().find(|(_, v)| !v.is_finite()) {
        bail!(
            "the result is not finite ({name} = {v}): the model's arithmetic fails for these \
             inputs; bring {flags} nearer to typical values"
        );
    }
    Ok(())
}

/// The flag of a library field: `kappa_a` is `--kappa-a` (the `--` aside).
fn flag(field: &str) -> String {
    field.replace('_', "-")
}

/// Library errors name the field; say it as the flag.
pub(crate) fn flag_error(e: TheoryError) -> anyhow::Error {
    match e {
        TheoryError::Invalid {
            field,
            value,
            allowed,
        } => anyhow!(
            "invalid --{} = {}: must be {allowed}",
            flag(field),
            fmt_num(value)
        ),
        TheoryError::InvalidGrid {
            field,
            grid,
            requirement,
        } => anyhow!("invalid --{} = {grid}: {requirement}", flag(field)),
        TheoryError::InvalidCount {
            field,
            value,
            allowed,
        } => anyhow!("invalid --{} = {value}: must be {allowed}", flag(field)),
        // The requirement names the fields too.
        TheoryError::InvalidPair {
            fields: [a, b],
            values: (u, v),
            requirement,
        } => anyhow!(
            "invalid --{}/--{} = {u:e}/{v:e}: need {}",
            flag(a),
            flag(b),
            flag(&requirement)
        ),
        other => anyhow!("{other}"),
    }
}

/// [`flag_error`], and a result that is not finite with the `flags` to change.
pub(crate) fn result_error(e: TheoryError, flags: &str) -> anyhow::Error {
    match e {
        TheoryError::NotFinite { .. } => anyhow!("{e}; bring {flags} nearer to typical values"),
        e => flag_error(e),
    }
}

pub(crate) fn write_csv(
    path: &Path,
    header: &str,
    rows: &[Vec<f64>],
    labels: Option<&[String]>,
) -> Result<()> {
    let mut s = String::new();
    writeln!(s, "{header}")?;
    for (i, r) in rows.iter().enumerate() {
        let mut cells: Vec<String> = r.iter().map(|v| format!("{v:e}")).collect();
        if let Some(l) = labels {
            cells.push(l[i].clone());
        }
        writeln!(s, "{}", cells.join(","))?;
    }
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
    }
    squeeze_limits::fsx::write_atomic(path, s.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

/// [`write_csv`] of (x, y) pairs.
pub(crate) fn write_pairs_csv(path: &Path, header: &str, pts: &[(f64, f64)]) -> Result<()> {
    let rows: Vec<Vec<f64>> = pts.iter().map(|&(x, y)| vec![x, y]).collect();
    write_csv(path, header, &rows, None)
}

pub(crate) fn print_json<T: Serialize>(v: &T) -> Result<()> {
    outln!("{}", serde_json::to_string_pretty(v)?);
    Ok(())
}

/// The equations of motion in words: `overdamped`, or `inertial, mass 1.25664e-17 kg`.
pub(crate) fn dynamics_text(d: Dynamics) -> String {
    match d {
        Dynamics::Overdamped => "overdamped".into(),
        Dynamics::Inertial { mass } => format!("inertial, mass {} kg", Sig(mass)),
    }
}

pub(crate) fn fmt_len(l: f64) -> String {
    if l.is_finite() {
        format!("{} m", Sig(l))
    } else {
        "inf".into()
    }
}

/// The symbol and unit of a material's modulus, for labels.
pub(crate) fn modulus_label(m: Material) -> (&'static str, &'static str) {
    match m {
        Material::Capsule { .. } => ("kappa_A", "J/m^2"),
        Material::Vesicle { .. } => ("kappa_B", "J"),
    }
}
