//! The output-folder policy of `squeeze run`.
//!
//! A fresh run goes into a folder that is missing, empty, or holds no file of a run (files of
//! other programs are left alone). A folder with another run's files (summary.json,
//! checkpoint.bin, snapshots, plots, ...) is refused unless `--force` is given, which removes
//! exactly those files first, so that old snapshots never sit beside new ones and an old
//! checkpoint is never resumed by mistake. `--resume DIR` continues the run in DIR itself.
//! While a run or a sweep writes into a folder it holds the folder's lock (`.squeeze.lock`).

use std::path::Path;

use anyhow::{Context, Result};

/// Whether `name` is a file that `squeeze run` writes into its folder.
pub fn is_run_file(name: &str) -> bool {
    matches!(
        name,
        "summary.json"
            | "timeseries.csv"
            | "checkpoint.bin"
            | "run.pvd"
            | "fluid.vti"
            | "fluid.vtk"
            | "trajectory.png"
            | "shape.png"
    ) || (name.starts_with("membrane_") && name.ends_with(".vtp"))
        || (name.starts_with("fluid_") && name.ends_with(".vti"))
        || squeeze_limits::fsx::temp_owner(name).is_some()
}

/// The run files in `dir` (plain files only), sorted.
pub fn run_files(dir: &Path) -> Result<Vec<String>> {
    let mut names = Vec::new();
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(names),
        Err(e) => return Err(e).with_context(|| format!("reading {}", dir.display())),
    };
    for e in entries {
        let e = e.with_context(|| format!("reading {}", dir.display()))?;
        let Some(name) = e.file_name().to_str().map(str::to_string) else {
            continue;
        };
        if is_run_file(&name) && e.file_type().map(|t| t.is_file()).unwrap_or(false) {
            names.push(name);
        }
    }
    names.sort();
    Ok(names)
}

/// Readies `dir` for a fresh run: refuses another run's files there, or with `force` removes
/// them (and nothing else). Returns how many files were removed.
pub fn prepare_fresh(dir: &Path, force: bool) -> Result<usize> {
    let files = run_files(dir)?;
    if files.is_empty() {
        return Ok(0);
    }
    if !force {
        let shown: Vec<&str> = files.iter().take(4).map(String::as_str).collect();
        let more = if files.len() > 4 {
            format!(" and {} more", files.len() - 4)
        } else {
            String::new()
        };
        anyhow::bail!(
            "--out {}: the folder holds the files of another run ({}{more}); give --force to \
             remove them and start afresh, `--resume {}` to continue that run, or another --out",
            dir.display(),
            shown.join(", "),
            dir.display()
        );
    }
    for f in &files {
        let p = dir.join(f);
        std::fs::remove_file(&p).with_context(|| format!("--force: removing {}", p.display()))?;
    }
    Ok(files.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_files_are_recognised() {
        for n in [
            "summary.json",
            "checkpoint.bin",
            "membrane_00001000.vtp",
            "fluid_00000000.vti",
            ".checkpoint.bin.tmp123",
            ".summary.tmp5-0.json",
        ] {
            assert!(is_run_file(n), "{n}");
        }
        for n in ["notes.txt", "config.toml", "membrane.vtp", ".squeeze.lock"] {
            assert!(!is_run_file(n), "{n}");
        }
    }
}
