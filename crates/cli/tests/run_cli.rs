//! `squeeze run` with a capsule end to end: the final line, exit codes, --resume.
use std::path::PathBuf;
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("squeeze-run-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn run(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_squeeze"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

const TINY: &str = concat!(
    "\n[geometry]\n",
    squeeze_sim::small_duct!(),
    r#"[fluid]
tau = 0.7
body_force = [5e-4, 0, 0]
[run]
max_steps = 6000
sample_interval = 50
checkpoint_interval = 500
stuck_time = 10.0
[container]
radius = 2.0
faces = 320
release_distance = 5.0
[output]
vtk_interval = 0
fluid_vtk = false
"#
);

fn write(name: &str, text: &str) -> String {
    let p = tmp(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

#[test]
fn coupled_run_ends_with_the_outcome_and_v_min_and_resumes() {
    let cfg = write("tiny.toml", TINY);
    let out = tmp("tiny");
    let (rc, stdout, stderr) = run(&[
        "run",
        &cfg,
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "2",
    ]);
    assert_eq!(rc, 0, "{stderr}");
    let last = stdout.lines().last().unwrap();
    assert!(last.starts_with("pass after "), "{stdout}");
    assert!(last.contains("v_min "), "{last}");
    for f in [
        "summary.json",
        "timeseries.csv",
        "trajectory.png",
        "shape.png",
        "run.pvd",
        "checkpoint.bin",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let png = std::fs::read(out.join("shape.png")).unwrap();
    assert_eq!(&png[..4], b"\x89PNG");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["outcome"], "pass");
    assert!(summary["v_min"].as_f64().unwrap() > 0.0);
    // Resume from the last checkpoint (before the pass) on one thread: the same end.
    let steps = summary["steps"].as_u64().unwrap();
    let csv = std::fs::read(out.join("timeseries.csv")).unwrap();
    let (rc, stdout2, stderr) = run(&["run", "--resume", out.to_str().unwrap(), "--threads", "1"]);
    assert_eq!(rc, 0, "{stderr}");
    assert_eq!(
        stdout.lines().last().unwrap().split(',').next(),
        stdout2.lines().last().unwrap().split(',').next()
    );
    let summary2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary2["steps"].as_u64().unwrap(), steps);
    assert_eq!(summary2["v_min"], summary["v_min"]);
    assert!(summary2["resumed_from"].as_u64().unwrap() < steps);
    assert!(
        std::fs::read(out.join("timeseries.csv")).unwrap() == csv,
        "resumed timeseries differs"
    );
}

#[test]
fn walls_that_cannot_be_and_necks_without_fluid_name_the_key() {
    for (from, to, key, says) in [
        (
            "neck_length = 10",
            "neck_length = 10\nwalls = \"bouzidi\"",
            "geometry.walls",
            "unknown variant",
        ),
        (
            "neck_radius = 3.0",
            "neck_radius = 0.6",
            "geometry.neck_radius",
            "no fluid node",
        ),
    ] {
        let cfg = write("walls.toml", &TINY.replace(from, to));
        let (rc, _, stderr) = run(&["run", &cfg, "--out", tmp("walls").to_str().unwrap()]);
        assert_eq!(rc, 2, "{key}: {stderr}");
        assert!(
            stderr.contains(key) || stderr.contains("walls"),
            "{key}: {stderr}"
        );
        assert!(stderr.contains(says), "{key}: {stderr}");
    }
    // A periodic box has no walls to interpolate.
    let cfg = write(
        "box.toml",
        "[geometry]\nnx = 8\nny = 6\nnz = 6\nduct = \"periodic\"\nwalls = \"interpolated\"\n",
    );
    let (rc, _, stderr) = run(&["run", &cfg, "--out", tmp("box").to_str().unwrap()]);
    assert_eq!(rc, 2, "{stderr}");
    assert!(stderr.contains("geometry.walls"), "{stderr}");
}

#[test]
fn bad_container_values_exit_2_and_name_the_key() {
    for (from, to, key) in [
        ("radius = 2.0", "radius = 40.0", "container.radius"),
        ("faces = 320", "faces = 300", "container.faces"),
        (
            "radius = 2.0",
            "radius = 2.0\nkappa_s = -1",
            "container.kappa_s",
        ),
        (
            "release_distance = 5.0",
            "release_distance = 5.0\nposition = [20.0, 7.5, 7.5]",
            "container.position",
        ),
        ("stuck_time = 10.0", "stuck_time = 0.5", "run.stuck_time"),
        (
            "radius = 2.0",
            "radius = 2.0\nwall_contact = 0.7",
            "container.wall_contact",
        ),
        (
            "radius = 2.0",
            "radius = 2.0\nwall_contact = -0.01",
            "container.wall_contact",
        ),
    ] {
        let cfg = write("bad.toml", &TINY.replace(from, to));
        let (rc, _, stderr) = run(&["run", &cfg, "--out", tmp("bad").to_str().unwrap()]);
        assert_eq!(rc, 2, "{key}: {stderr}");
        assert!(stderr.contains(key), "{key}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    let (rc, _, stderr) = run(&["run", "--resume", tmp("nothing-here").to_str().unwrap()]);
    assert_eq!(rc, 2, "{stderr}");
    assert!(stderr.contains("checkpoint.bin"), "{stderr}");
}

#[test]
fn unstable_run_exits_3_with_step_cause_and_advice() {
    let cfg = write(
        "unstable.toml",
        &TINY.replace("body_force = [5e-4, 0, 0]", "body_force = [9e-3, 0, 0]"),
    );
    let out = tmp("unstable");
    let (rc, _, stderr) = run(&["run", &cfg, "--out", out.to_str().unwrap()]);
    assert_eq!(rc, 3, "{stderr}");
    assert!(
        stderr.contains("unstable at step") && stderr.contains("lower the body force"),
        "{stderr}"
    );
    assert!(out.join("summary.json").exists() && out.join("timeseries.csv").exists());
}
