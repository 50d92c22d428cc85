//! Coupled runs on small lattices: resume is bit-identical, the stability guard fires, a node
//! next to a wall does not cross it.

use std::path::{Path, PathBuf};

use squeeze_sim::checkpoint::read_checkpoint;
use squeeze_sim::{run_coupled, Coupled, RunConfig, SimError, Start};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("squeeze-sim-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

const SMALL: &str = concat!(
    "\n[geometry]\n",
    squeeze_sim::small_duct!(),
    r#"[fluid]
body_force = [2e-4, 0, 0]
[run]
max_steps = 400
sample_interval = 20
checkpoint_interval = 200
check_interval = 100
stuck_time = 10.0
[container]
radius = 3.0
faces = 320
release_distance = 6.0
[output]
vtk_interval = 100
plots = false
"#
);

fn run_in(
    cfg: &RunConfig,
    dir: &Path,
    start: Start,
    threads: usize,
) -> Result<squeeze_sim::CoupledSummary, SimError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| run_coupled(cfg, dir, start, &mut |_| {}))
}

#[test]
fn a_capsule_that_loses_volume_ends_unstable() {
    let mut cfg = RunConfig::from_toml(SMALL).unwrap();
    // Far below what the volume penalty allows, so the guard fires at the first sample.
    cfg.run.max_volume_change = 1e-9;
    let d = tmp("volume-guard");
    let e = run_in(&cfg, &d, Start::Fresh, 1).unwrap_err();
    let SimError::Unstable { step, cause, .. } = &e else {
        panic!("{e}")
    };
    assert!(cause.contains("run.max_volume_change"), "{cause}");
    assert_eq!(*step, cfg.run.sample_interval);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["outcome"], "unstable");
    // The default leaves the same run alone.
    let ok = run_in(&RunConfig::from_toml(SMALL).unwrap(), &d, Start::Fresh, 1).unwrap();
    assert_ne!(ok.outcome, "unstable", "{}", ok.stop_rule);
    for bad in ["0", "1.5", "-0.1", "nan"] {
        let text = SMALL.replace("[run]\n", &format!("[run]\nmax_volume_change = {bad}\n"));
        let e = RunConfig::from_toml(&text)
            .and_then(|c| c.validate().map(|_| ()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("run.max_volume_change"), "{bad}: {e}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_undecided_run_given_more_steps_equals_one_longer_run() {
    let short = RunConfig::from_toml(SMALL).unwrap();
    let mut long = short.clone();
    long.run.max_steps = 600;
    let a = tmp("until-a");
    let s = run_in(&short, &a, Start::Fresh, 2).unwrap();
    assert_eq!((s.outcome.as_str(), s.steps), ("undecided", 400));
    // From the checkpoint of step 200, on to 600.
    let r = run_in(&short, &a, Start::ResumeUntil(600), 2).unwrap();
    assert_eq!((r.resumed_from, r.steps), (Some(200), 600));
    let b = tmp("until-b");
    let l = run_in(&long, &b, Start::Fresh, 2).unwrap();
    assert_eq!(l.steps, 600);
    let ta = std::fs::read(a.join("timeseries.csv")).unwrap();
    let tb = std::fs::read(b.join("timeseries.csv")).unwrap();
    assert!(ta == tb, "timeseries differ");
    assert_eq!(r.final_com, l.final_com);
    // A limit at or before the checkpoint is refused, naming the flag.
    let e = run_in(&short, &a, Start::ResumeUntil(400), 1)
        .unwrap_err()
        .to_string();
    assert!(e.contains("--max-steps") && e.contains("400"), "{e}");
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn resume_is_bit_identical_whatever_the_thread_count() {
    let cfg = RunConfig::from_toml(SMALL).unwrap();
    let full = tmp("full");
    let s = run_in(&cfg, &full, Start::Fresh, 2).unwrap();
    assert_eq!(s.steps, 400);
    // The checkpoint of step 200 is still there (none is written at max_steps).
    let (_, sim, state) = read_checkpoint(&full).unwrap();
    assert_eq!(sim.time(), 200);
    assert_eq!(state.samples.last().unwrap().step, 200);
    // "Interrupted" copy: only what existed at the checkpoint, with a timeseries written past it.
    let part = tmp("part");
    std::fs::create_dir_all(&part).unwrap();
    std::fs::copy(full.join("checkpoint.bin"), part.join("checkpoint.bin")).unwrap();
    std::fs::write(
        part.join("timeseries.csv"),
        "garbage that the resume must replace\n",
    )
    .unwrap();
    let r = run_in(&cfg, &part, Start::Resume, 1).unwrap();
    assert_eq!(r.resumed_from, Some(200));
    assert_eq!(r.steps, 400);
    let a = std::fs::read(full.join("timeseries.csv")).unwrap();
    let b = std::fs::read(part.join("timeseries.csv")).unwrap();
    assert!(a == b, "timeseries differ");
    assert_eq!(
        String::from_utf8(a).unwrap().lines().count(),
        1 + 400 / 20 + 1
    );
    for f in [
        "membrane_00000400.vtp",
        "fluid_00000400.vti",
        "membrane_00000300.vtp",
    ] {
        assert!(
            std::fs::read(full.join(f)).unwrap() == std::fs::read(part.join(f)).unwrap(),
            "{f} differs"
        );
    }
    assert_eq!(s.final_com, r.final_com);
    // A corrupted checkpoint is refused with a clear error, not a panic.
    let mut bytes = std::fs::read(part.join("checkpoint.bin")).unwrap();
    let n = bytes.len() / 2;
    bytes[n] ^= 1;
    std::fs::write(part.join("checkpoint.bin"), &bytes).unwrap();
    let e = run_in(&cfg, &part, Start::Resume, 1)
        .unwrap_err()
        .to_string();
    assert!(e.contains("checksum"), "{e}");
    // So are those of the earlier formats (another vertex numbering, other walls), by name.
    for magic in [b"SQZCKPT1", b"SQZCKPT2", b"SQZCKPT3"] {
        bytes[..8].copy_from_slice(magic);
        std::fs::write(part.join("checkpoint.bin"), &bytes).unwrap();
        let e = run_in(&cfg, &part, Start::Resume, 1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("cannot resume it"), "{e}");
    }
    let _ = std::fs::remove_dir_all(&full);
    let _ = std::fs::remove_dir_all(&part);
}

#[test]
fn a_run_with_volume_control_resumes_bit_identical() {
    // The control's pressure is state: a resumed run must carry it on exactly.
    let text = SMALL.replace(
        "release_distance = 6.0",
        "release_distance = 6.0\nvolume_control_time = 20.0",
    );
    let cfg = RunConfig::from_toml(&text).unwrap();
    let full = tmp("vc-full");
    let s = run_in(&cfg, &full, Start::Fresh, 2).unwrap();
    let part = tmp("vc-part");
    std::fs::create_dir_all(&part).unwrap();
    std::fs::copy(full.join("checkpoint.bin"), part.join("checkpoint.bin")).unwrap();
    let r = run_in(&cfg, &part, Start::Resume, 1).unwrap();
    assert_eq!((r.resumed_from, r.steps), (Some(200), 400));
    assert!(
        std::fs::read(full.join("timeseries.csv")).unwrap()
            == std::fs::read(part.join("timeseries.csv")).unwrap(),
        "timeseries differ"
    );
    assert_eq!(s.final_com, r.final_com);
    assert_eq!((s.volume_control_time, r.volume_control_time), (20.0, 20.0));
    assert_eq!(s.volume_control_pressure, r.volume_control_pressure);
    // The control moves the run (so the test above is not of a control that does nothing);
    // 0 turns it off; without the key it runs at AUTO_VOLUME_CONTROL times the shortest time
    // allowed (R0 = 3, tau = 1: 0.1 R0^2 / nu = 5.4 steps).
    let off_text = SMALL.replace(
        "release_distance = 6.0",
        "release_distance = 6.0\nvolume_control_time = 0",
    );
    let off = run_in(
        &RunConfig::from_toml(&off_text).unwrap(),
        &part,
        Start::Fresh,
        1,
    )
    .unwrap();
    assert_ne!(off.final_com, s.final_com);
    assert_eq!(
        (off.volume_control_time, off.volume_control_pressure),
        (0.0, 0.0)
    );
    let auto = run_in(
        &RunConfig::from_toml(SMALL).unwrap(),
        &part,
        Start::Fresh,
        1,
    )
    .unwrap();
    let t_auto = squeeze_sim::config::AUTO_VOLUME_CONTROL * 5.4;
    assert!(
        (auto.volume_control_time - t_auto).abs() < 1e-9,
        "{}",
        auto.volume_control_time
    );
    assert!(auto.volume_control_pressure != 0.0);
    // Bad values name the key and the range (R0 = 3, tau = 1: from 0.1 R0^2 / nu = 5.4 steps).
    for (bad, kappa_v) in [
        ("-1", "1"),
        ("nan", "1"),
        ("5", "1"),
        ("2e9", "1"),
        ("20", "0"),
    ] {
        let t = SMALL.replace(
            "release_distance = 6.0",
            &format!("release_distance = 6.0\nvolume_control_time = {bad}\nkappa_v = {kappa_v}"),
        );
        let e = RunConfig::from_toml(&t)
            .and_then(|c| c.validate().map(|_| ()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("container.volume_control_time"), "{bad}: {e}");
        let range = if kappa_v == "0" {
            "kappa_v > 0"
        } else {
            "[5.4, 1e9]"
        };
        assert!(e.contains(range), "{bad}: {e}");
    }
    let _ = std::fs::remove_dir_all(&full);
    let _ = std::fs::remove_dir_all(&part);
}

#[test]
fn an_f32_run_resumes_bit_identical() {
    let text = SMALL
        .replace(
            "body_force = [2e-4, 0, 0]",
            "body_force = [2e-4, 0, 0]\nprecision = \"f32\"",
        )
        .replace("max_steps = 400", "max_steps = 300");
    let cfg = RunConfig::from_toml(&text).unwrap();
    let full = tmp("f32-full");
    let s = run_in(&cfg, &full, Start::Fresh, 2).unwrap();
    let (_, sim, _) = read_checkpoint(&full).unwrap();
    assert_eq!(sim.time(), 200);
    assert!(matches!(sim, squeeze_sim::AnyCoupled::F32(_)));
    let part = tmp("f32-part");
    std::fs::create_dir_all(&part).unwrap();
    std::fs::copy(full.join("checkpoint.bin"), part.join("checkpoint.bin")).unwrap();
    let r = run_in(&cfg, &part, Start::Resume, 1).unwrap();
    assert_eq!((r.resumed_from, r.steps), (Some(200), 300));
    assert!(
        std::fs::read(full.join("timeseries.csv")).unwrap()
            == std::fs::read(part.join("timeseries.csv")).unwrap(),
        "timeseries differ"
    );
    assert_eq!(s.final_com, r.final_com);
    let _ = std::fs::remove_dir_all(&full);
    let _ = std::fs::remove_dir_all(&part);
}

#[test]
fn too_strong_a_force_ends_unstable_and_keeps_the_output() {
    let text = SMALL
        .replace("body_force = [2e-4, 0, 0]", "body_force = [9e-3, 0, 0]")
        .replace("max_steps = 400", "max_steps = 4000");
    let cfg = RunConfig::from_toml(&text).unwrap();
    let dir = tmp("unstable");
    let e = run_in(&cfg, &dir, Start::Fresh, 2).unwrap_err();
    let SimError::Unstable {
        step,
        cause,
        advice,
    } = &e
    else {
        panic!("{e}")
    };
    assert!(*step > 0 && *step < 4000);
    assert!(
        !cause.is_empty() && advice.contains("force"),
        "{cause}; {advice}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["outcome"], "unstable");
    assert_eq!(summary["unstable"]["step"], *step);
    assert!(dir.join("timeseries.csv").exists() && dir.join("membrane_00000000.vtp").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_node_pushed_against_a_wall_does_not_cross_it() {
    // A capsule pulled sideways (+z) towards the top duct wall by an external force.
    let text = r#"
[geometry]
nx = 24
ny = 20
nz = 20
[run]
max_steps = 3000
sample_interval = 100
[container]
radius = 3.0
faces = 320
position = [12.0, 9.5, 13.0]
external_force = [0.0, 0.0, 0.05]
[output]
vtk = false
plots = false
"#;
    let cfg = RunConfig::from_toml(text).unwrap();
    let geom = cfg.validate().unwrap();
    let mut sim = Coupled::<f64>::new(&geom, &cfg.fluid, cfg.container.as_ref().unwrap()).unwrap();
    // The wall is halfway between the last fluid node z = 19 and the solid plane z = 20.
    let wall = 19.5;
    let mut top = 0.0f64;
    for _ in 0..3000 {
        sim.step().unwrap();
        top = sim.capsule.x.iter().map(|p| p[2]).fold(f64::MIN, f64::max);
        assert!(top < wall, "a node crossed the wall: z = {top}");
    }
    // It did get pressed close to the wall.
    assert!(top > wall - 1.5, "top node at {top}");
}

/// A step whose collisions consume the force field (as the run loop does between samples)
/// moves the fluid and the membrane exactly as one that keeps it.
#[test]
fn consuming_the_force_field_changes_no_value() {
    let cfg = RunConfig::from_toml(SMALL).unwrap();
    let geom = cfg.validate().unwrap();
    let c = cfg.container.as_ref().unwrap();
    let (mut keep, mut eat) = (
        Coupled::<f64>::new(&geom, &cfg.fluid, c).unwrap(),
        Coupled::<f64>::new(&geom, &cfg.fluid, c).unwrap(),
    );
    for step in 0..60 {
        keep.step().unwrap();
        eat.step_unobserved().unwrap();
        assert!(eat.fluid.field_is_zero(), "step {step}: field not consumed");
        assert_eq!(
            keep.capsule.x, eat.capsule.x,
            "step {step}: positions differ"
        );
        assert!(
            keep.fluid.raw() == eat.fluid.raw(),
            "step {step}: populations differ"
        );
    }
}

/// Keeping the pool awake over a step: the work's value comes back, from inside and from
/// outside the pool, with one thread and with three; a panic inside the work reaches the caller
/// (and does not leave the waiting jobs spinning: the pool is usable afterwards).
#[test]
fn keeping_the_pool_awake_returns_the_value_and_the_panic() {
    use rayon::prelude::*;
    use squeeze_sim::coupled::with_pool_awake;
    for threads in [1, 3] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let sum = || (0..10_000u64).into_par_iter().sum::<u64>();
        assert_eq!(pool.install(|| with_pool_awake(sum)), 49_995_000);
        pool.install(|| {
            // Nested, and called from outside the pool (the global pool) as well.
            assert_eq!(with_pool_awake(|| with_pool_awake(sum)), 49_995_000);
        });
        assert_eq!(with_pool_awake(sum), 49_995_000);
        let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            pool.install(|| with_pool_awake(|| -> u64 { panic!("inside the work") }))
        }));
        assert!(caught.is_err());
        assert_eq!(pool.install(|| with_pool_awake(sum)), 49_995_000);
    }
}

/// The wall repulsion: `k (range - distance)` along the normal into the fluid within range,
/// nothing beyond it or with the staircase; in the neck's bore it points to the axis.
#[test]
fn wall_repulsion_pushes_off_the_true_surface_within_its_range() {
    use squeeze_lattice::{GeometryConfig, Walls};
    use squeeze_sim::WallRepulsion;
    let rep = WallRepulsion {
        range: 1.0,
        stiffness: 0.1,
        contact: 0.0,
    };
    let mut cfg = GeometryConfig::constriction(60, 24, 24, 5.5, 20);
    let geom = cfg.resolve().unwrap();
    let (yc, zc) = geom.axis();
    // 0.4 from the duct wall at y = -1/2; 1.2 from it; in the bore 0.3 from r = 5.5 (off axis
    // in z); far from every wall.
    let x = [
        [5.0, -0.1, zc],
        [5.0, 0.7, zc],
        [30.0, yc, zc + 5.2],
        [5.0, yc, zc],
    ];
    let mut f = vec![[0.0; 3]; 4];
    assert_eq!(rep.add(&geom, &x, &mut f), 2);
    let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12);
    assert!(close(f[0], [0.0, 0.1 * 0.6, 0.0]), "{:?}", f[0]);
    assert!(close(f[1], [0.0; 3]), "{:?}", f[1]);
    assert!(close(f[2], [0.0, 0.0, -0.1 * 0.7]), "{:?}", f[2]);
    assert!(close(f[3], [0.0; 3]));
    cfg.walls = Some(Walls::Staircase);
    let stair = cfg.resolve().unwrap();
    let mut f = vec![[0.0; 3]; 4];
    assert_eq!(rep.add(&stair, &x, &mut f), 0);
    assert!(f.iter().all(|v| *v == [0.0; 3]));
}

/// The wall contact: a node within `contact` of the true wall loses the part of its force
/// that presses into the wall and keeps the rest (the tangential part, and a force that pulls
/// it off the wall whole); a node beyond it and any node with the staircase keep their force.
#[test]
fn the_wall_carries_the_inward_load_of_a_node_on_it() {
    use squeeze_lattice::{GeometryConfig, Walls};
    use squeeze_sim::WallRepulsion;
    let rep = WallRepulsion {
        range: 1.0,
        stiffness: 0.1,
        contact: 0.05,
    };
    let mut cfg = GeometryConfig::constriction(60, 24, 24, 5.5, 20);
    let geom = cfg.resolve().unwrap();
    let (yc, zc) = geom.axis();
    // On the duct wall at y = -1/2 (0.02 from it), pressed in and sheared; the same node
    // pulled off the wall; on the bore's wall (0.01 inside r = 5.5, off axis in z) pressed
    // outward; 0.2 from the duct wall, pressed in (beyond the contact distance).
    let x = [
        [5.0, -0.48, zc],
        [5.0, -0.48, zc],
        [30.0, yc, zc + 5.49],
        [5.0, -0.3, zc],
    ];
    let f0 = vec![
        [0.03, -0.2, 0.01],
        [0.03, 0.2, 0.01],
        [0.02, 0.01, 0.3],
        [0.0, -0.2, 0.0],
    ];
    let mut f = f0.clone();
    assert_eq!(rep.hold(&geom, &x, &mut f), 2);
    let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12);
    assert!(close(f[0], [0.03, 0.0, 0.01]), "{:?}", f[0]);
    assert_eq!(f[1], f0[1]);
    assert!(close(f[2], [0.02, 0.01, 0.0]), "{:?}", f[2]);
    assert_eq!(f[3], f0[3]);
    // What the wall took points into it, and the node's force lost nothing else.
    let taken: f64 = (0..4)
        .map(|v| (0..3).map(|a| (f0[v][a] - f[v][a]).abs()).sum::<f64>())
        .sum();
    assert!((taken - 0.5).abs() < 1e-12, "{taken}");
    let off = WallRepulsion {
        contact: 0.0,
        ..rep
    };
    let mut f = f0.clone();
    assert_eq!(off.hold(&geom, &x, &mut f), 0);
    assert_eq!(f, f0);
    cfg.walls = Some(Walls::Staircase);
    let stair = cfg.resolve().unwrap();
    let mut f = f0.clone();
    assert_eq!(rep.hold(&stair, &x, &mut f), 0);
    assert_eq!(f, f0);
}

/// The immersed boundary on the compact population layout: a capsule entering the neck, one
/// straddling the seam where the rows' storage starts (the neck's exit face) and one across the
/// periodic x boundary move exactly as on the dense layout, and the populations stay the same
/// bits (interpolation from the populations and the stored step velocity, spreading into the
/// force field, the forced collision along the seam and the wrap).
#[test]
fn the_coupling_gives_the_same_bits_on_either_layout() {
    for release in [6.0, 27.0, 16.0] {
        let mut cfg = RunConfig::from_toml(SMALL).unwrap();
        cfg.container.as_mut().unwrap().release_distance = release;
        let geom = cfg.validate().unwrap();
        let c = cfg.container.as_ref().unwrap();
        let make = |layout| {
            let mut fluid = cfg.fluid.clone();
            fluid.layout = layout;
            Coupled::<f64>::new(&geom, &fluid, c).unwrap()
        };
        let (mut dense, mut compact) = (
            make(squeeze_lattice::Layout::Dense),
            make(squeeze_lattice::Layout::Compact),
        );
        assert!(compact.fluid.node_map().is_compact() && compact.fluid.node_map().shift() > 0);
        for step in 0..80 {
            if step % 2 == 0 {
                dense.step().unwrap();
                compact.step().unwrap();
            } else {
                dense.step_unobserved().unwrap();
                compact.step_unobserved().unwrap();
            }
            assert_eq!(
                dense.capsule.x, compact.capsule.x,
                "release {release}, step {step}: positions differ"
            );
        }
        assert!(
            dense.fluid.export() == compact.fluid.export(),
            "release {release}: populations differ"
        );
    }
}
