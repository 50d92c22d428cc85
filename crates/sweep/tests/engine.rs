//! The sweep engine with fake runners: resume after a stop gives the same points.jsonl as an
//! uninterrupted sweep; the bisection finds a planted threshold to the tolerance in the expected
//! number of runs; outputs are drawn from points.jsonl alone.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use squeeze_sweep::plan::{bisection_runs, lines, LineStatus, Membership};
use squeeze_sweep::{
    run_local, Outcome, PointResult, PointRunner, PointSpec, RunOptions, Sweep, SweepError,
};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("squeeze-sweep-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

const BASE: &str = concat!(
    "\n[base.geometry]\n",
    squeeze_sim::small_duct!(),
    r#"[base.fluid]
body_force = [2e-4, 0, 0]
[base.container]
radius = 4.0
faces = 320
release_distance = 6.0
"#
);

/// Critical force of the planted boundary.
fn fc(ratio: f64) -> f64 {
    1e-4 * (2.0 * (0.7 - ratio)).exp()
}

/// Passes when F > fc(d/R0); counts its runs per point. `fail_after`: every run after that many
/// successful ones fails (a sweep stopped mid-way: those points are never recorded).
struct Planted {
    runs: Mutex<HashMap<String, usize>>,
    ok: AtomicUsize,
    fail_after: Option<usize>,
}

impl Planted {
    fn new(fail_after: Option<usize>) -> Self {
        Planted {
            runs: Mutex::new(HashMap::new()),
            ok: AtomicUsize::new(0),
            fail_after,
        }
    }
    fn total(&self) -> usize {
        self.runs.lock().unwrap().values().sum()
    }
}

impl PointRunner for Planted {
    fn run(&self, p: &PointSpec, dir: &Path, threads: usize) -> Result<PointResult, SweepError> {
        assert!(threads >= 1);
        if let Some(k) = self.fail_after {
            if self.ok.fetch_add(1, Ordering::SeqCst) >= k {
                return Err(SweepError::Run {
                    point: p.hash.clone(),
                    message: "stopped".into(),
                });
            }
        }
        std::fs::create_dir_all(dir).unwrap();
        *self.runs.lock().unwrap().entry(p.hash.clone()).or_default() += 1;
        let get = |n: &str| p.params.iter().find(|(k, _)| k == n).unwrap().1;
        let (f, r) = (get("F"), get("d/R0"));
        let pass = f > fc(r);
        Ok(PointResult {
            outcome: if pass { Outcome::Pass } else { Outcome::Stuck },
            v_min: pass.then(|| (f - fc(r)) * 10.0),
            passage_time: pass.then_some((1.0 / f) as u64),
            steps: 1000,
            v_free: Some(f * 10.0),
        })
    }
}

fn grid_sweep() -> Sweep {
    let text = format!(
        "{BASE}\n[[axis]]\nkey = \"d/R0\"\nvalues = [0.5, 0.6, 0.7, 0.8]\n\
         [[axis]]\nkey = \"fluid.body_force[0]\"\nname = \"F\"\nfrom = 2e-5\nto = 5e-4\nsteps = 5\n"
    );
    Sweep::from_toml(&text, Path::new(".")).unwrap()
}

fn boundary_sweep(ratios: &str, tol: f64, seed: bool) -> Sweep {
    let text = format!(
        "mode = \"boundary\"\n{BASE}\n[boundary]\naxis = \"F\"\nrel_tol = {tol}\nseed = {seed}\n\
         [[axis]]\nkey = \"d/R0\"\nvalues = [{ratios}]\n\
         [[axis]]\nkey = \"fluid.body_force[0]\"\nname = \"F\"\nfrom = 1e-5\nto = 1e-3\n"
    );
    Sweep::from_toml(&text, Path::new(".")).unwrap()
}

fn points(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("points.jsonl")).unwrap()
}

fn quiet(_: &squeeze_sweep::SweepProgress) {}

/// Stops the sweep after k runs (plus a torn line, as a kill mid-write leaves), resumes it, and
/// compares with the uninterrupted sweep, for every k.
fn stop_and_resume(sweep: &Sweep, name: &str) {
    let opts = RunOptions::new(3, 1);
    let full = tmp(&format!("{name}-full"));
    let r = Planted::new(None);
    let rep = run_local(sweep, &full, &r, &opts, &mut quiet).unwrap();
    let reference = points(&full);
    let n = rep.runs;
    assert_eq!(r.total(), n);
    assert_eq!(reference.lines().count(), n + 1);
    // Rerunning a finished sweep runs nothing and changes nothing.
    let again = Planted::new(None);
    assert_eq!(
        run_local(sweep, &full, &again, &opts, &mut quiet)
            .unwrap()
            .runs,
        0
    );
    assert_eq!(again.total(), 0);
    assert_eq!(points(&full), reference);
    for k in [0, 1, n / 3, n / 2, n - 1] {
        let dir = tmp(&format!("{name}-{k}"));
        let first = Planted::new(Some(k));
        let e = run_local(sweep, &dir, &first, &opts, &mut quiet).unwrap_err();
        assert!(e.to_string().contains("stopped"), "{e}");
        // A torn last line (killed in the middle of an append).
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(dir.join("points.jsonl"))
            .unwrap();
        std::io::Write::write_all(&mut f, b"{\"kind\":\"point\",\"hash\":\"01").unwrap();
        drop(f);
        let second = Planted::new(None);
        run_local(sweep, &dir, &second, &opts, &mut quiet).unwrap();
        assert_eq!(points(&dir), reference, "stopped after {k} runs");
        // No point ran twice across the two attempts, none was recorded twice.
        let mut all = first.runs.lock().unwrap().clone();
        for (h, c) in second.runs.lock().unwrap().iter() {
            *all.entry(h.clone()).or_default() += c;
        }
        assert!(
            all.values().all(|&c| c == 1),
            "a point ran twice after a stop at {k}"
        );
        assert_eq!(all.len(), n);
        let _ = std::fs::remove_dir_all(&dir);
    }
    let _ = std::fs::remove_dir_all(&full);
}

#[test]
fn grid_resume_after_a_stop_gives_the_same_points() {
    stop_and_resume(&grid_sweep(), "grid");
}

#[test]
fn boundary_resume_after_a_stop_gives_the_same_points() {
    stop_and_resume(
        &boundary_sweep("0.5, 0.6, 0.7, 0.8, 0.9", 0.05, true),
        "boundary",
    );
}

#[test]
fn bisection_finds_the_planted_threshold_in_the_expected_runs() {
    let ratios = [0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8];
    let list = ratios.map(|r| r.to_string()).join(", ");
    for tol in [0.05, 0.01] {
        let mut totals = vec![];
        for seed in [false, true] {
            let sweep = boundary_sweep(&list, tol, seed);
            let b = sweep.boundary.clone().unwrap();
            // 2 ends + ceil(log2(ln(hi/lo)/ln(1+tol))) halvings: 9 at 5 %, 11 at 1 %.
            let expected = 2 + ((100f64).ln() / (1.0 + tol).ln()).log2().ceil() as usize;
            assert_eq!(bisection_runs(&b), expected);
            let dir = tmp(&format!("bisect-{tol}-{seed}"));
            let r = Planted::new(None);
            let rep = run_local(&sweep, &dir, &r, &RunOptions::new(4, 1), &mut quiet).unwrap();
            let loaded = squeeze_sweep::store::load(&dir.join("points.jsonl")).unwrap();
            let ls = lines(&sweep, &loaded.points, &mut Membership::new());
            for l in &ls {
                assert_eq!(l.status, LineStatus::Done, "{l:?}");
                let (s, p) = (l.stuck.unwrap(), l.pass.unwrap());
                let truth = fc(l.outer);
                assert!(s <= truth && truth < p, "{l:?} truth {truth}");
                assert!(p - s <= tol * s, "{l:?}");
                assert!((l.critical.unwrap() / truth - 1.0).abs() <= tol);
                if !seed {
                    assert_eq!(l.runs, expected, "{l:?}");
                }
            }
            assert_eq!(rep.runs, r.total());
            if !seed {
                assert_eq!(rep.runs, ratios.len() * expected);
            }
            totals.push(rep.runs);
            let _ = std::fs::remove_dir_all(&dir);
        }
        // Seeding from the neighbouring lines' brackets saves runs on a smooth boundary.
        assert!(
            totals[1] < totals[0],
            "tol {tol}: seeded {} vs plain {}",
            totals[1],
            totals[0]
        );
        eprintln!("tol {tol}: {} runs plain, {} seeded", totals[0], totals[1]);
    }
}

#[test]
fn boundary_reuses_finished_grid_points_and_handles_no_boundary() {
    let dir = tmp("reuse");
    let r = Planted::new(None);
    run_local(&grid_sweep(), &dir, &r, &RunOptions::new(2, 1), &mut quiet).unwrap();
    // The same ratios, bisected over a bracket whose ends are grid values.
    let text = format!(
        "mode = \"boundary\"\n{BASE}\n[boundary]\naxis = \"F\"\nrel_tol = 0.05\nseed = false\n\
         [[axis]]\nkey = \"d/R0\"\nvalues = [0.5, 0.6, 0.7, 0.8]\n\
         [[axis]]\nkey = \"fluid.body_force[0]\"\nname = \"F\"\nfrom = 2e-5\nto = 5e-4\n"
    );
    let sweep = Sweep::from_toml(&text, Path::new(".")).unwrap();
    let fresh_dir = tmp("reuse-fresh");
    let fresh = Planted::new(None);
    run_local(
        &sweep,
        &fresh_dir,
        &fresh,
        &RunOptions::new(2, 1),
        &mut quiet,
    )
    .unwrap();
    let reuse = Planted::new(None);
    run_local(&sweep, &dir, &reuse, &RunOptions::new(2, 1), &mut quiet).unwrap();
    assert!(
        reuse.total() + 8 <= fresh.total(),
        "reused {} vs fresh {}",
        reuse.total(),
        fresh.total()
    );
    let loaded = squeeze_sweep::store::load(&dir.join("points.jsonl")).unwrap();
    for l in lines(&sweep, &loaded.points, &mut Membership::new()) {
        assert_eq!(l.status, LineStatus::Done);
        assert!(l.stuck.unwrap() < fc(l.outer) && fc(l.outer) < l.pass.unwrap());
    }
    // A bracket entirely on one side: the line reports it after its two ends.
    let text = format!(
        "mode = \"boundary\"\n{BASE}\n[boundary]\naxis = \"F\"\n\
         [[axis]]\nkey = \"d/R0\"\nvalues = [0.5, 0.9]\n\
         [[axis]]\nkey = \"fluid.body_force[0]\"\nname = \"F\"\nfrom = 4e-4\nto = 8e-4\n"
    );
    let sweep = Sweep::from_toml(&text, Path::new(".")).unwrap();
    let d2 = tmp("allpass");
    let r = Planted::new(None);
    run_local(&sweep, &d2, &r, &RunOptions::new(2, 1), &mut quiet).unwrap();
    let loaded = squeeze_sweep::store::load(&d2.join("points.jsonl")).unwrap();
    let ls = lines(&sweep, &loaded.points, &mut Membership::new());
    assert!(
        ls.iter()
            .all(|l| l.status == LineStatus::AllPass && l.runs == 2),
        "{ls:?}"
    );
    for d in [dir, fresh_dir, d2] {
        let _ = std::fs::remove_dir_all(&d);
    }
}

#[test]
fn outputs_from_points_alone() {
    squeeze_plot::register_fonts();
    let text = format!(
        "mode = \"boundary\"\n{BASE}\n[boundary]\naxis = \"F\"\nrel_tol = 0.1\n\
         [overlay]\nforce = \"blocked\"\n\
         [[axis]]\nkey = \"d/R0\"\nvalues = [0.5, 0.6, 0.7]\n\
         [[axis]]\nkey = \"fluid.body_force[0]\"\nname = \"F\"\nfrom = 1e-5\nto = 1e-3\n"
    );
    let sweep = Sweep::from_toml(&text, Path::new(".")).unwrap();
    let dir = tmp("plots");
    run_local(
        &sweep,
        &dir,
        &Planted::new(None),
        &RunOptions::new(2, 1),
        &mut quiet,
    )
    .unwrap();
    let t0 = std::time::Instant::now();
    let files = squeeze_sweep::output::write_all(&dir).unwrap();
    eprintln!("outputs in {:.2} s", t0.elapsed().as_secs_f64());
    for f in ["phase.csv", "boundary.csv", "phase.png", "vmin.png"] {
        assert!(files.iter().any(|x| x == f));
        assert!(std::fs::metadata(dir.join(f)).unwrap().len() > 100, "{f}");
    }
    let b = std::fs::read_to_string(dir.join("boundary.csv")).unwrap();
    assert_eq!(b.lines().count(), 4);
    assert!(b.lines().nth(1).unwrap().contains(",done,"), "{b}");
    // SQUEEZE_KEEP=1 keeps the folder to look at the figures.
    if std::env::var_os("SQUEEZE_KEEP").is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    } else {
        eprintln!("kept {}", dir.display());
    }
}

#[test]
fn example_sweeps_are_valid() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if name.starts_with("sweep-") && name.ends_with(".toml") {
            let s = Sweep::from_file(&p).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(s.expected_points() >= 4, "{name}");
            n += 1;
        }
    }
    assert!(n >= 5, "{n} example sweeps");
}

/// A runner that panics on one point: the sweep stops with an error naming it, keeps what
/// finished, and a rerun with a working runner completes.
struct Panicky;

impl PointRunner for Panicky {
    fn run(&self, p: &PointSpec, dir: &Path, threads: usize) -> Result<PointResult, SweepError> {
        if p.params.iter().any(|(k, v)| k == "F" && *v > 4e-4) {
            panic!("planted panic");
        }
        Planted::new(None).run(p, dir, threads)
    }
}

#[test]
fn a_panicking_run_stops_the_sweep_cleanly() {
    let sweep = grid_sweep();
    let dir = tmp("panic");
    let e = run_local(&sweep, &dir, &Panicky, &RunOptions::new(2, 1), &mut quiet).unwrap_err();
    assert!(e.to_string().contains("planted panic"), "{e}");
    let r = Planted::new(None);
    run_local(&sweep, &dir, &r, &RunOptions::new(2, 1), &mut quiet).unwrap();
    assert_eq!(points(&dir).lines().count(), 21);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Passes when the neck is shorter than a planted length that grows with the force.
struct ShortPasses;

fn l_crit(f: f64) -> f64 {
    5.0 + 5e4 * f
}

impl PointRunner for ShortPasses {
    fn run(&self, p: &PointSpec, _dir: &Path, _threads: usize) -> Result<PointResult, SweepError> {
        let get = |n: &str| p.params.iter().find(|(k, _)| k == n).unwrap().1;
        let pass = get("L") < l_crit(get("F"));
        assert_eq!(p.config.geometry.neck_length, Some(get("L") as usize));
        Ok(PointResult {
            outcome: if pass { Outcome::Pass } else { Outcome::Stuck },
            v_min: pass.then_some(1e-3),
            passage_time: None,
            steps: 10,
            v_free: None,
        })
    }
}

#[test]
fn integer_axis_passing_below_is_bisected_to_one_node() {
    let text = format!(
        "mode = \"boundary\"\n{BASE}\n[boundary]\naxis = \"L\"\npass = \"below\"\nrel_tol = 0.01\n\
         [[axis]]\nkey = \"fluid.body_force[0]\"\nname = \"F\"\nvalues = [1e-4, 2e-4, 3e-4]\n\
         [[axis]]\nkey = \"geometry.neck_length\"\nname = \"L\"\nfrom = 2\nto = 30\nscale = \"linear\"\n"
    );
    let sweep = Sweep::from_toml(&text, Path::new(".")).unwrap();
    assert!(sweep.axes[1].integer);
    let dir = tmp("integer");
    run_local(
        &sweep,
        &dir,
        &ShortPasses,
        &RunOptions::new(2, 1),
        &mut quiet,
    )
    .unwrap();
    let loaded = squeeze_sweep::store::load(&dir.join("points.jsonl")).unwrap();
    for l in lines(&sweep, &loaded.points, &mut Membership::new()) {
        let lc = l_crit(l.outer);
        assert_eq!(l.status, LineStatus::Done, "{l:?}");
        assert_eq!((l.pass.unwrap(), l.stuck.unwrap()), (lc - 1.0, lc), "{l:?}");
        assert!(l.runs <= 2 + 5, "{l:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn base_config_from_a_file() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let text =
        "base = \"quick.toml\"\n[[axis]]\nkey = \"fluid.body_force[0]\"\nvalues = [1e-4, 2e-4]\n";
    let s = Sweep::from_toml(text, &dir).unwrap();
    assert_eq!(s.grid().len(), 2);
    let e = Sweep::from_toml(&text.replace("quick.toml", "missing.toml"), &dir).unwrap_err();
    assert!(
        e.to_string().contains("base") && e.to_string().contains("missing.toml"),
        "{e}"
    );
}
