//! The `squeeze run` fluid path and `squeeze bench lattice` through the binary.

use std::process::Command;

fn squeeze() -> Command {
    Command::new(env!("CARGO_BIN_EXE_squeeze"))
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("squeeze-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `squeeze ARGS`, asserts success and parses its stdout as JSON.
fn json_of(args: &[&str]) -> serde_json::Value {
    let st = squeeze().args(args).output().unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    serde_json::from_slice(&st.stdout).unwrap()
}

#[test]
fn duct_example_reaches_the_poiseuille_flow() {
    let out = tmp("duct");
    let example = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/duct.toml");
    let st = squeeze()
        .args(["run", example, "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["converged"], true);
    // White: mean = 0.0351442537 g W^2 / mu with W = 20, g = 1e-6, mu = 1/6.
    let mean = s["mean_velocity"][0].as_f64().unwrap();
    let exact = 0.0351442537 * 1e-6 * 400.0 * 6.0;
    assert!(
        (mean - exact).abs() / exact < 0.01,
        "mean {mean} vs {exact}"
    );
    assert!(s["mass_drift"].as_f64().unwrap().abs() < 1e-12);
    assert_eq!(s["config"]["fluid"]["tau"], 1.0);
    assert!(s["squeeze_version"].is_string() && s["mlups"].as_f64().unwrap() > 0.0);
    for f in ["fluid.vti", "fluid.vtk"] {
        assert!(out.join(f).metadata().unwrap().len() > 16000 * 40, "{f}");
    }
    let vti = std::fs::read_to_string(out.join("fluid.vti")).unwrap();
    assert!(vti.contains("WholeExtent=\"0 39 0 19 0 19\"") && vti.contains("Name=\"velocity\""));
}

#[test]
fn bad_config_exits_2_and_names_the_key() {
    let dir = tmp("bad");
    let cases = [
        ("[geometry]\nnx = 20\nny = 10\nnz = 10\n[fluid]\ntau = 0.4\n", "fluid.tau"),
        ("[geometry]\nnx = 20\nny = 10\nnz = 10\nneck = \"finite\"\nneck_radius = 7\nneck_length = 4\n", "geometry.neck_radius"),
        ("[geometry]\nnx = 20\nny = 10\nnz = 10\nspeed = 3\n", "speed"),
        ("[geometry]\nnx = -20\nny = 10\nnz = 10\n", "nx"),
    ];
    for (i, (text, key)) in cases.iter().enumerate() {
        let p = dir.join(format!("c{i}.toml"));
        std::fs::write(&p, text).unwrap();
        let st = squeeze()
            .arg("run")
            .arg(&p)
            .arg("--out")
            .arg(dir.join("o"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&st.stderr);
        assert_eq!(st.status.code(), Some(2), "case {i}: {err}");
        assert!(
            err.contains(key),
            "case {i}: message {err:?} should name {key}"
        );
        assert!(!err.contains("panicked"), "case {i}: {err}");
    }
}

#[test]
fn bench_reports_json() {
    let r = json_of(&[
        "bench",
        "lattice",
        "--size",
        "32x12x12",
        "--steps",
        "4",
        "--samples",
        "1",
        "--geometry",
        "constriction",
        "--json",
    ]);
    assert!(r["mlups"].as_f64().unwrap() > 0.0);
    assert_eq!(r["bytes_per_update"], 304);
    assert!(r["fluid_fraction"].as_f64().unwrap() < 1.0);
    let bad = squeeze()
        .args(["bench", "lattice", "--size", "2x2"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
}

/// `squeeze bench coupled --json` on the paper domain with R0 = 6, one AA cycle per round,
/// and `extra` arguments.
fn coupled_bench_json(extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "bench", "coupled", "--steps", "2", "--radius", "6", "--json",
    ];
    args.extend_from_slice(extra);
    json_of(&args)
}

#[test]
fn coupled_bench_trials_report_each_and_their_medians() {
    // Three trials of one AA cycle of each kind: three full reports, the medians among their
    // values, and the counts within the target consistent with them.
    let r = coupled_bench_json(&["--repeats", "1", "--trials", "3"]);
    let trials = r["trials"].as_array().expect("trials");
    assert_eq!(trials.len(), 3);
    for (key, median, within) in [
        ("overhead", "median_overhead", "within_target"),
        ("own_overhead", "median_own_overhead", "own_within_target"),
    ] {
        let mut v: Vec<f64> = trials.iter().map(|t| t[key].as_f64().unwrap()).collect();
        v.sort_by(f64::total_cmp);
        assert_eq!(r[median].as_f64().unwrap(), v[1], "{median}");
        let n = v.iter().filter(|&&x| x <= 0.10).count();
        assert_eq!(r[within].as_u64().unwrap(), n as u64, "{within}");
    }
    assert!(trials
        .iter()
        .all(|t| t["fluid_step"].as_f64().unwrap() > 0.0));
    // Each trial's core-to-core round trips (or null where they could not be measured), and
    // the split by cache state accounts for every trial.
    for t in trials {
        let rt = t["round_trip_ns"].as_array().expect("round_trip_ns");
        assert_eq!(rt.len(), 2);
        assert!(rt.iter().all(|v| v.is_null() || v.as_f64().unwrap() > 0.0));
    }
    let counted: u64 = ["shared_cache", "across_dies", "unclassified"]
        .iter()
        .map(|k| {
            r[*k]["trials"]
                .as_u64()
                .unwrap_or_else(|| panic!("{k} in {r}"))
        })
        .sum();
    assert_eq!(counted, 3);
}

#[test]
fn coupled_bench_reports_json_and_rejects_bad_input() {
    // Two rounds of one AA cycle of each kind on the paper domain: every time positive and
    // the ratios consistent with them.
    let r = coupled_bench_json(&["--repeats", "2"]);
    let get = |k: &str| {
        r[k].as_f64()
            .unwrap_or_else(|| panic!("{k} missing in {r}"))
    };
    for k in ["fluid_step", "own_fluid_step", "coupled_step", "coupling"] {
        assert!(get(k) > 0.0, "{k} = {}", get(k));
    }
    let ratio = get("coupled_step") / get("fluid_step") - 1.0;
    assert!((get("overhead") - ratio).abs() < 1e-12);
    assert_eq!(r["vertices"], 642);
    assert_eq!(r["fluid_nodes"], 300_832);
    for (args, key) in [
        (&["--radius", "40"][..], "radius"),
        (&["--faces", "1000"][..], "faces"),
        (&["--steps", "0"][..], "--steps"),
        (&["--trials", "0"][..], "--trials"),
    ] {
        let bad = squeeze()
            .args(["bench", "coupled"])
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&bad.stderr);
        assert_eq!(bad.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(key) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
}
