//! The passage at reduced resolution (the paper's geometry scaled down: 64 x 26 x 26 duct, neck
//! d = 2.75, L = 20): at the same force a small capsule passes and a large one gets stuck.

use squeeze_sim::{run_coupled, RunConfig, Start};

fn config(radius: f64, faces: usize, max_steps: u64) -> RunConfig {
    let text = format!(
        r#"
[geometry]
nx = 64
ny = 26
nz = 26
neck = "finite"
neck_radius = 2.75
neck_length = 20
[fluid]
tau = 0.7
body_force = [2e-4, 0, 0]
[run]
max_steps = {max_steps}
sample_interval = 50
check_interval = 1000
stuck_time = 10.0
checkpoint_interval = 0
[container]
radius = {radius}
faces = {faces}
release_distance = 7.0
[output]
vtk = false
plots = false
"#
    );
    RunConfig::from_toml(&text).unwrap()
}

#[test]
fn same_force_small_capsule_passes_large_capsule_gets_stuck() {
    let dir = std::env::temp_dir().join(format!("squeeze-passage-{}", std::process::id()));
    let small = run_coupled(
        &config(2.0, 320, 20_000),
        &dir.join("small"),
        Start::Fresh,
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(small.outcome, "pass", "{}", small.stop_rule);
    let v_min = small.v_min.unwrap();
    assert!(
        v_min > 0.1 * small.v_free,
        "v_min {v_min} vs free {}",
        small.v_free
    );
    assert!(small.passage_time.unwrap() > 0);
    // The rear left the neck: every node is past the exit face x = 22 + 20 - 0.5.
    let last = std::fs::read_to_string(dir.join("small/timeseries.csv")).unwrap();
    let rear: f64 = last
        .lines()
        .last()
        .unwrap()
        .split(',')
        .nth(18)
        .unwrap()
        .parse()
        .unwrap();
    assert!(rear > 41.5, "rear {rear}");

    let large = run_coupled(
        &config(4.5, 720, 20_000),
        &dir.join("large"),
        Start::Fresh,
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(large.outcome, "stuck", "{}", large.stop_rule);
    assert!(large.exit_step.is_none());
    // Stuck at the entry: the front reached the neck, the centre stayed in front of it.
    assert!(large.entry_step.is_some());
    assert!(large.final_com[0] < 21.5, "centre {:?}", large.final_com);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The README's bundled example: a capsule larger than the neck (d/R0 = 0.8, the paper's neck
/// radius and moduli) squeezes into the bore and passes, and gets its volume back after the exit.
#[test]
fn bundled_quick_example_squeezes_and_passes() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let text = std::fs::read_to_string(root.join("quick.toml")).unwrap();
    let mut cfg = RunConfig::from_toml(&text).unwrap();
    cfg.output.vtk = false;
    cfg.output.plots = false;
    cfg.run.checkpoint_interval = 0;
    let c = cfg.container.as_ref().unwrap();
    let d_over_r0 = cfg.geometry.neck_radius.unwrap() / c.radius;
    assert!(d_over_r0 <= 0.8 + 1e-12, "d/R0 = {d_over_r0}");
    let dir = std::env::temp_dir().join(format!("squeeze-quick-{}", std::process::id()));
    let s = run_coupled(&cfg, &dir, Start::Fresh, &mut |_| {}).unwrap();
    assert_eq!(s.outcome, "pass", "{}", s.stop_rule);
    // Measured: v_min = 0.46 v_free, area up by 9.2 % in the bore, volume back to +0.06 %.
    let v_min = s.v_min.unwrap();
    assert!(v_min > 0.2 * s.v_free, "v_min {v_min} vs free {}", s.v_free);
    let series = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let areas: Vec<f64> = series
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(7).unwrap().parse().unwrap())
        .collect();
    let stretch = areas.iter().cloned().fold(0.0, f64::max) / areas[0] - 1.0;
    assert!(stretch > 0.05, "largest area strain {stretch}");
    assert!(
        s.volume_drift.abs() < 5e-3,
        "volume drift {}",
        s.volume_drift
    );
    let _ = std::fs::remove_dir_all(&dir);
}
