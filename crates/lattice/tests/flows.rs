//! The lattice against exact results: analytic flows, decay rates, conservation laws.

use squeeze_lattice::{
    Collision, Duct, FieldStep, GeometryConfig, Lattice, Layout, NeckKind, Pattern, Real, Walls,
};
use std::f64::consts::PI;

/// Runs `work` on a fresh pool of `threads` threads.
fn on_threads<R: Send>(threads: usize, work: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
        .install(work)
}

const TRT: Collision = Collision::Trt { lambda: 3.0 / 16.0 };

fn slit<T: Real>(nz: usize, tau: f64, coll: Collision, g: f64) -> Lattice<T> {
    let geom = GeometryConfig::plain(4, 3, nz, Duct::Slit)
        .resolve()
        .unwrap();
    Lattice::new(&geom, tau, coll, [g, 0.0, 0.0], Pattern::Aa)
}

/// Plane Poiseuille between walls at z = zc -/+ W/2: u = g/(2 nu) (W^2/4 - s^2).
fn poiseuille_error(nz: usize, tau: f64, coll: Collision) -> f64 {
    let g = 1e-6;
    let mut lat = slit::<f64>(nz, tau, coll, g);
    let nu = lat.viscosity();
    // Slowest mode decays as exp(-nu pi^2 t / W^2): run 40 e-folds.
    let steps = (40.0 * (nz * nz) as f64 / (nu * PI * PI)) as u64 / 2 * 2;
    lat.run(steps);
    let zc = (nz as f64 - 1.0) / 2.0;
    let w = nz as f64;
    let umax = g / (2.0 * nu) * w * w / 4.0;
    let mut err: f64 = 0.0;
    for k in 0..nz {
        let s = k as f64 - zc;
        let exact = g / (2.0 * nu) * (w * w / 4.0 - s * s);
        let u = lat.velocity(lat.index(1, 1, k));
        err = err.max((u[0] - exact).abs() / umax);
        assert!(u[1].abs() < 1e-14 && u[2].abs() < 1e-14);
    }
    err
}

#[test]
fn plane_poiseuille_trt_exact() {
    for tau in [0.6, 1.0, 1.7] {
        let e = poiseuille_error(12, tau, TRT);
        eprintln!("TRT plane Poiseuille W=12 tau={tau}: max error / u_max = {e:e}");
        assert!(e < 1e-10, "TRT Lambda=3/16 at tau={tau}: max error {e:e}");
    }
}

#[test]
fn plane_poiseuille_bgk_second_order() {
    let tau = 1.4;
    let errs: Vec<f64> = [8, 16, 32]
        .iter()
        .map(|&n| poiseuille_error(n, tau, Collision::Bgk))
        .collect();
    let p1 = (errs[0] / errs[1]).log2();
    let p2 = (errs[1] / errs[2]).log2();
    eprintln!("BGK plane Poiseuille tau={tau}: errors {errs:?}, orders {p1:.3} {p2:.3}");
    assert!(
        errs[0] > 1e-4,
        "BGK must show a resolution error, got {}",
        errs[0]
    );
    assert!(
        (p1 - 2.0).abs() < 0.1 && (p2 - 2.0).abs() < 0.1,
        "orders {p1} {p2}"
    );
}

/// Series solution for the square duct, walls at y, z in {0, W} (White).
fn duct_series(g: f64, mu: f64, w: f64, y: f64, z: f64) -> f64 {
    let mut u = 0.0;
    let mut n = 1;
    while n < 200 {
        let nf = n as f64;
        let term = 4.0 * g * w * w / (mu * PI.powi(3) * nf.powi(3))
            * (1.0 - (nf * PI * (z - w / 2.0) / w).cosh() / (nf * PI / 2.0).cosh())
            * (nf * PI * y / w).sin();
        u += term;
        n += 2;
    }
    u
}

fn duct<T: Real>(w: usize, g: f64) -> Lattice<T> {
    let geom = GeometryConfig::plain(4, w, w, Duct::Square)
        .resolve()
        .unwrap();
    let mut lat = Lattice::new(&geom, 1.0, TRT, [g, 0.0, 0.0], Pattern::Aa);
    lat.run(4000);
    lat
}

#[test]
fn square_duct_matches_series() {
    let w = 20;
    let g = 1e-6;
    let lat = duct::<f64>(w, g);
    let mu = lat.viscosity();
    let (mut num, mut den) = (0.0, 0.0);
    for k in 0..w {
        for j in 0..w {
            // Walls halfway outside the domain: wall coordinates y = j + 1/2.
            let exact = duct_series(g, mu, w as f64, j as f64 + 0.5, k as f64 + 0.5);
            let u = lat.velocity(lat.index(2, j, k))[0];
            num += (u - exact).powi(2);
            den += exact * exact;
        }
    }
    let l2 = (num / den).sqrt();
    eprintln!("square duct W={w}: relative L2 error {l2:e}");
    assert!(l2 < 0.01, "L2 error {l2}");
    // And the tabulated maximum: u_max = 0.0736713523 g W^2 / mu.
    let centre = duct_series(g, mu, w as f64, w as f64 / 2.0, w as f64 / 2.0);
    assert!((centre / (g * (w * w) as f64 / mu) - 0.0736713523).abs() < 1e-8);
}

#[test]
fn f32_matches_f64_on_duct() {
    let g = 1e-6;
    let a = duct::<f64>(20, g);
    let b = duct::<f32>(20, g);
    let mut umax: f64 = 0.0;
    let mut diff: f64 = 0.0;
    for node in 0..a.len() {
        let ua = a.velocity(node)[0];
        let ub = b.velocity(node)[0];
        umax = umax.max(ua.abs());
        diff = diff.max((ua - ub).abs());
    }
    eprintln!("f32 vs f64 duct: max |du| / u_max = {:e}", diff / umax);
    assert!(diff / umax < 1e-4, "relative difference {}", diff / umax);
}

#[test]
fn circular_pipe_staircase_error() {
    let d = 20.0;
    let n = 22;
    let g = 1e-6;
    let mut cfg = GeometryConfig::plain(4, n, n, Duct::Circular);
    cfg.width = Some(d);
    cfg.walls = Some(Walls::Staircase);
    let geom = cfg.resolve().unwrap();
    let mut lat = Lattice::<f64>::new(&geom, 1.0, TRT, [g, 0.0, 0.0], Pattern::Aa);
    lat.run(4000);
    let nu = lat.viscosity();
    let c = (n as f64 - 1.0) / 2.0;
    let (mut num, mut den) = (0.0, 0.0);
    for k in 0..n {
        for j in 0..n {
            let node = lat.index(1, j, k);
            if lat.is_solid(node) {
                continue;
            }
            let r2 = (j as f64 - c).powi(2) + (k as f64 - c).powi(2);
            let exact = g / (4.0 * nu) * (d * d / 4.0 - r2);
            num += (lat.velocity(node)[0] - exact).powi(2);
            den += exact * exact;
        }
    }
    let l2 = (num / den).sqrt();
    eprintln!("circular pipe D={d}: relative L2 error {l2:e} (staircase wall)");
    assert!(l2 < 0.05, "L2 error {l2}");
}

/// u_x = U sin(2 pi z / N) decays as exp(-nu k^2 t).
fn shear_wave_viscosity(tau: f64, coll: Collision, pattern: Pattern) -> f64 {
    // The decay rate carries an O(k^2) lattice correction (1.2% for TRT at tau = 1.5 with
    // N = 32): N = 64 resolves the wave well enough for 1%.
    let n = 64;
    let geom = GeometryConfig::plain(4, 4, n, Duct::Periodic)
        .resolve()
        .unwrap();
    let mut lat = Lattice::<f64>::new(&geom, tau, coll, [0.0; 3], pattern);
    let k = 2.0 * PI / n as f64;
    let u0 = 1e-4;
    lat.initialise(|_, _, z| (1.0, [u0 * (k * z as f64).sin(), 0.0, 0.0]));
    let amp = |lat: &Lattice<f64>| -> f64 {
        // Project onto the sine mode.
        let mut s = 0.0;
        for z in 0..n {
            s += lat.velocity(lat.index(0, 0, z))[0] * (k * z as f64).sin();
        }
        2.0 * s / n as f64
    };
    let t0 = 800;
    lat.run(t0);
    let a0 = amp(&lat);
    let t1 = 4800;
    lat.run(t1 - t0);
    let a1 = amp(&lat);
    (a0 / a1).ln() / (k * k * (t1 - t0) as f64)
}

#[test]
fn shear_wave_decay_gives_viscosity() {
    for tau in [0.7, 1.0, 1.5] {
        for coll in [Collision::Bgk, TRT] {
            for pattern in [Pattern::Aa, Pattern::Ab] {
                let nu = shear_wave_viscosity(tau, coll, pattern);
                let exact = (tau - 0.5) / 3.0;
                let rel = (nu - exact).abs() / exact;
                eprintln!("shear wave N=64 tau={tau} {coll:?} {pattern:?}: nu = {nu:.6} (exact {exact:.6}, rel. error {rel:.2e})");
                assert!(
                    rel < 0.01,
                    "tau={tau} {coll:?} {pattern:?}: nu={nu} vs {exact} ({rel:e})"
                );
            }
        }
    }
}

fn small_constriction(pattern: Pattern) -> Lattice<f64> {
    let mut cfg = GeometryConfig::constriction(40, 16, 16, 3.5, 14);
    cfg.neck = NeckKind::Finite;
    cfg.walls = Some(Walls::Staircase);
    let geom = cfg.resolve().unwrap();
    Lattice::new(&geom, 0.8, TRT, [2e-5, 0.0, 0.0], pattern)
}

#[test]
fn mass_conserved_over_10000_steps() {
    let mut lat = small_constriction(Pattern::Aa);
    let m0 = lat.mass();
    for _ in 0..10 {
        lat.run(1000);
        let m = lat.mass();
        assert!(
            ((m - m0) / m0).abs() < 1e-12,
            "mass drift {:e} at t={}",
            (m - m0) / m0,
            lat.time()
        );
    }
    // The flow is real: the neck carries a flux.
    let u = lat.velocity(lat.index(20, 8, 8))[0];
    assert!(u > 1e-4, "neck centre velocity {u}");
}

#[test]
fn momentum_grows_by_the_body_force() {
    // Fully periodic box: total momentum sum(rho u) - F N/2 ... grows exactly by F per node per step.
    let geom = GeometryConfig::plain(12, 6, 5, Duct::Periodic)
        .resolve()
        .unwrap();
    let g = [1e-5, -2e-6, 3e-6];
    let mut lat = Lattice::<f64>::new(&geom, 0.9, TRT, g, Pattern::Aa);
    let steps = 101;
    lat.run(steps);
    let n = lat.len() as f64;
    let mut p = [0.0; 3];
    for node in 0..lat.len() {
        let (rho, u) = lat.moments(node);
        for a in 0..3 {
            p[a] += rho * u[a];
        }
    }
    // rho u = j + F/2, and j grows by F each step from 0.
    for a in 0..3 {
        let exact = n * g[a] * (steps as f64 + 0.5);
        assert!(
            (p[a] - exact).abs() < 1e-12 * n,
            "axis {a}: {} vs {exact}",
            p[a]
        );
    }
}

#[test]
fn aa_and_ab_patterns_agree() {
    let mut a = small_constriction(Pattern::Aa);
    let mut b = small_constriction(Pattern::Ab);
    for steps in [1, 2, 37] {
        a.run(steps);
        b.run(steps);
        for node in 0..a.len() {
            let (ra, ua) = a.moments(node);
            let (rb, ub) = b.moments(node);
            assert!((ra - rb).abs() < 1e-14, "density at {node}");
            for k in 0..3 {
                assert!(
                    (ua[k] - ub[k]).abs() < 1e-15,
                    "velocity at {node}, t={}",
                    a.time()
                );
            }
        }
    }
}

#[test]
fn force_field_equals_body_force() {
    let mut a = small_constriction(Pattern::Aa);
    let mut b = small_constriction(Pattern::Aa);
    b.set_body_force([0.0; 3]);
    for node in 0..b.len() {
        b.add_force(node, [2e-5, 0.0, 0.0]);
    }
    a.run(31);
    b.run(31);
    for node in 0..a.len() {
        let (ua, ub) = (a.velocity(node), b.velocity(node));
        for k in 0..3 {
            assert!((ua[k] - ub[k]).abs() < 1e-15);
        }
    }
}

#[test]
fn couette_flow_is_linear() {
    let nz = 10;
    let mut cfg = GeometryConfig::plain(4, 3, nz, Duct::Slit);
    cfg.wall_velocity = Some([0.01, 0.0, 0.0]);
    let geom = cfg.resolve().unwrap();
    let mut lat = Lattice::<f64>::new(&geom, 0.8, TRT, [0.0; 3], Pattern::Aa);
    lat.run(6000);
    let zc = (nz as f64 - 1.0) / 2.0;
    for k in 0..nz {
        // Walls at zc +- nz/2 move at +-0.01.
        let exact = 0.01 * (k as f64 - zc) / (nz as f64 / 2.0);
        let u = lat.velocity(lat.index(1, 1, k))[0];
        assert!((u - exact).abs() < 1e-12, "z={k}: {u} vs {exact}");
    }
    let m = lat.mass();
    assert!((m - lat.n_fluid() as f64).abs() < 1e-10 * m);
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let run = |threads| {
        on_threads(threads, || {
            let mut lat = small_constriction(Pattern::Aa);
            lat.run(50);
            lat.raw().to_vec()
        })
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn curved_walls_do_not_depend_on_thread_count() {
    // The curved-link pass runs in parallel chunks (and multireflection sums its mass
    // correction in link order): a neck with several chunks of links gives the same
    // populations on one thread and on two, for both parities and every interpolated scheme.
    for walls in [Walls::Linear, Walls::Quadratic, Walls::Multireflection] {
        let run = |threads| {
            on_threads(threads, || {
                let mut cfg = GeometryConfig::constriction(64, 24, 24, 5.5, 40);
                cfg.neck = NeckKind::Finite;
                cfg.walls = Some(walls);
                let geom = cfg.resolve().unwrap();
                let mut lat: Lattice<f64> =
                    Lattice::new(&geom, 0.8, TRT, [2e-5, 0.0, 0.0], Pattern::Aa);
                assert!(
                    lat.n_curved_links() > 3 * 2048,
                    "{} links",
                    lat.n_curved_links()
                );
                lat.run(21);
                lat.raw().to_vec()
            })
        };
        assert!(run(1) == run(2), "{walls:?}: one thread and two differ");
    }
}

#[test]
fn sparse_force_field_is_cleared_and_local() {
    // A point force in one row acts, and after clearing the run continues as if it never had
    // (the flow it drove decays, nothing is left in the field).
    let mut a = small_constriction(Pattern::Aa);
    let mut b = small_constriction(Pattern::Aa);
    a.run(10);
    b.run(10);
    let node = b.index(5, 8, 8);
    b.add_force(node, [1e-3, 0.0, 0.0]);
    assert_eq!(b.force_at(node), [2e-5 + 1e-3, 0.0, 0.0]);
    b.step();
    a.step();
    assert!(b.velocity(node)[0] > a.velocity(node)[0] + 1e-4);
    b.clear_force_field();
    assert_eq!(b.force_at(node), [2e-5, 0.0, 0.0]);
    assert!(b.force_field().iter().all(|v| *v == 0.0));
    // Momentum injected: exactly the point force (plus the body force both share).
    let p = |l: &Lattice<f64>| -> f64 {
        (0..l.len())
            .filter(|&n| !l.is_solid(n))
            .map(|n| {
                let (rho, u) = l.moments(n);
                rho * u[0]
            })
            .sum()
    };
    a.step();
    b.step();
    // rho u carries F/2 of the current step's force: equal fields now, so the difference is the
    // point force minus what the walls took back in two steps (none reaches them yet).
    assert!((p(&b) - p(&a) - 1e-3).abs() < 1e-12, "{}", p(&b) - p(&a));
}

/// A shear wave along x (u_z = U sin(2 pi x / N)) must decay exactly as the same wave along z
/// (u_x = U sin(2 pi z / N)): the lattice is symmetric under exchanging the axes, so any
/// difference is a fault in the periodic x wrap, which the kernel does inside its vector
/// registers. N = 61 is odd, so the row ends fall at every lane position across steps (the
/// masked row-end path); N = 64 puts whole registers at both ends of every row (the unmasked
/// one). In f64 the two agree to round-off; in f32 the exchanged axes sum the populations in
/// another order, so they agree to f32 round-off (a lost or misplaced lane would show at the
/// wave's amplitude, 1e-2).
#[test]
fn x_wrap_matches_z_wrap() {
    fn run<T: Real>(n: usize, along_x: bool, pattern: Pattern) -> Vec<f64> {
        let (nx, nz) = if along_x { (n, 3) } else { (3, n) };
        let geom = GeometryConfig::plain(nx, 3, nz, Duct::Periodic)
            .resolve()
            .unwrap();
        let mut lat = Lattice::<T>::new(&geom, 0.8, TRT, [0.0; 3], pattern);
        let k = 2.0 * PI / n as f64;
        lat.initialise(|x, _, z| {
            if along_x {
                (
                    1.0 + 1e-3 * (k * x as f64).cos(),
                    [0.0, 0.0, 1e-2 * (k * x as f64).sin()],
                )
            } else {
                (
                    1.0 + 1e-3 * (k * z as f64).cos(),
                    [1e-2 * (k * z as f64).sin(), 0.0, 0.0],
                )
            }
        });
        lat.run(301);
        (0..n)
            .flat_map(|s| {
                let (rho, u) = if along_x {
                    lat.moments(lat.index(s, 1, 2))
                } else {
                    lat.moments(lat.index(2, 1, s))
                };
                let along = if along_x { u[2] } else { u[0] };
                [rho, along]
            })
            .collect()
    }
    fn check<T: Real>(tol: f64) {
        for n in [61, 64] {
            for pattern in [Pattern::Aa, Pattern::Ab] {
                let (a, b) = (run::<T>(n, true, pattern), run::<T>(n, false, pattern));
                let diff = a
                    .iter()
                    .zip(&b)
                    .map(|(p, q)| (p - q).abs())
                    .fold(0.0, f64::max);
                let name = std::any::type_name::<T>();
                eprintln!(
                    "x wrap vs z wrap ({name}, N = {n}, {pattern:?}): max difference {diff:.1e}"
                );
                assert!(diff < tol, "{name}, N = {n}, {pattern:?}: {diff}");
                assert!(a.iter().all(|v| v.is_finite()));
            }
        }
    }
    check::<f64>(1e-13);
    check::<f32>(1e-7);
}

/// The 61 x 16 x 16 constriction of the forced-path tests (neck radius 3.5, length 14).
fn forced_test_lattice<T: Real>(pattern: Pattern) -> Lattice<T> {
    let mut cfg = GeometryConfig::constriction(61, 16, 16, 3.5, 14);
    cfg.neck = NeckKind::Finite;
    let geom = cfg.resolve().unwrap();
    Lattice::<T>::new(&geom, 0.8, TRT, [2e-5, 0.0, 0.0], pattern)
}

/// Deterministic force components in (-5e-4, 5e-4).
fn force_source(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1e-3
    }
}

/// The kernel takes its forced path only over the registers that overlap a row's forced span.
/// Forces on short x-ranges (mid-row, at both row ends across the wrap, and next to the neck
/// walls) must give exactly what the same field gives when every row is forced whole.
#[test]
fn forced_spans_match_whole_rows() {
    fn go<T: Real>(pattern: Pattern) {
        let (mut spans, mut whole) = (
            forced_test_lattice::<T>(pattern),
            forced_test_lattice::<T>(pattern),
        );
        let mut rnd = force_source(7);
        // Mid-row, at the start (its links cross the wrap), at the end, one node, and one row
        // with forces at both ends (its span is the whole row).
        let rows = [
            ((8, 8), 17..30),
            ((7, 9), 0..3),
            ((5, 8), 58..61),
            ((8, 4), 40..41),
            ((9, 7), 0..61),
        ];
        for ((y, z), xs) in rows {
            for x in xs.filter(|&x| (y, z) != (9, 7) || !(3..58).contains(&x)) {
                let node = spans.index(x, y, z);
                if !spans.is_solid(node) {
                    let f = [rnd(), rnd(), rnd()];
                    spans.add_force(node, f);
                    whole.add_force(node, f);
                }
            }
        }
        // Marks every row forced over its whole length.
        whole.force_field_mut();
        for step in 0..6 {
            spans.step();
            whole.step();
            assert!(
                spans.raw() == whole.raw(),
                "{pattern:?} step {step}: forced spans differ from whole-row forcing"
            );
        }
    }
    for pattern in [Pattern::Aa, Pattern::Ab] {
        go::<f64>(pattern);
        go::<f32>(pattern);
    }
}

/// Forced rows `((y, z), x range)` of `forced_test_lattice`: mid-row, across the x wrap, along
/// the neck wall and at the duct wall (the scalar edge-node path).
const WALL_AND_WRAP_ROWS: [((usize, usize), std::ops::Range<usize>); 5] = [
    ((8, 8), 17..30),
    ((7, 9), 0..3),
    ((9, 7), 58..61),
    ((4, 8), 15..35),
    ((0, 8), 0..8),
];

/// Adds the same random force to both lattices at every fluid node of `WALL_AND_WRAP_ROWS`.
fn add_the_same_forces<T: Real>(
    a: &mut Lattice<T>,
    b: &mut Lattice<T>,
    rnd: &mut impl FnMut() -> f64,
) {
    for ((y, z), xs) in WALL_AND_WRAP_ROWS {
        for x in xs {
            let node = a.index(x, y, z);
            if !a.is_solid(node) {
                let f = [rnd(), rnd(), rnd()];
                a.add_force(node, f);
                b.add_force(node, f);
            }
        }
    }
}

/// A lattice that consumes its field (`FieldStep::consume`) steps exactly as one that keeps it,
/// and is left with a zero field: on mid-row spans, across the x wrap and next to the neck walls
/// (the edge-node path), in both AA phases and A-B, f64 and f32. Writing the field again marks it
/// non-zero; one that keeps its field keeps its values.
#[test]
fn consumed_field_steps_the_same_and_is_left_zero() {
    fn go<T: Real>(pattern: Pattern) {
        let (mut eat, mut keep) = (
            forced_test_lattice::<T>(pattern),
            forced_test_lattice::<T>(pattern),
        );
        let consume = FieldStep {
            consume: true,
            ..FieldStep::default()
        };
        let mut rnd = force_source(11);
        for step in 0..5 {
            keep.clear_force_field();
            eat.clear_force_field();
            assert!(eat.field_is_zero() && keep.field_is_zero());
            add_the_same_forces(&mut eat, &mut keep, &mut rnd);
            assert!(!eat.field_is_zero(), "a written field is not zero");
            eat.step_with(consume);
            keep.step();
            assert!(
                eat.raw() == keep.raw(),
                "{pattern:?} step {step}: consuming the field changed the step"
            );
            assert!(
                eat.field_is_zero(),
                "{pattern:?} step {step}: not marked zero"
            );
            assert!(
                eat.force_field().iter().all(|&v| v == T::default()),
                "{pattern:?} step {step}: a value survived the consuming step"
            );
            assert!(!keep.field_is_zero());
            assert!(keep.force_field().iter().any(|&v| v != T::default()));
            assert!(
                eat.step_velocity() == keep.step_velocity(),
                "{pattern:?} step {step}: the step velocities differ"
            );
        }
    }
    for pattern in [Pattern::Aa, Pattern::Ab] {
        go::<f64>(pattern);
        go::<f32>(pattern);
    }
}

/// Splitting the forced rows between two threads (`FieldStep::split_row`) changes no value: split
/// rows inside the forced rows (at a plane, mid-plane, next to the last forced row) and outside
/// them (ignored), in both AA phases and A-B, f64 and f32, on 1, 2 and 3 threads.
#[test]
fn a_split_sweep_steps_the_same() {
    fn go<T: Real>(pattern: Pattern) {
        // The forced rows run from 7 * 16 + 9 = 121 to 9 * 16 + 7 = 151.
        for split in [128, 136, 150, 10, 400] {
            for threads in [1, 2, 3] {
                let (mut cut, mut whole) = (
                    forced_test_lattice::<T>(pattern),
                    forced_test_lattice::<T>(pattern),
                );
                let at_split = FieldStep {
                    split_row: Some(split),
                    ..FieldStep::default()
                };
                let mut rnd = force_source(5);
                for step in 0..4 {
                    cut.clear_force_field();
                    whole.clear_force_field();
                    add_the_same_forces(&mut cut, &mut whole, &mut rnd);
                    on_threads(threads, || cut.step_with(at_split));
                    whole.step();
                    assert!(
                        cut.raw() == whole.raw() && cut.step_velocity() == whole.step_velocity(),
                        "{pattern:?}, split at row {split}, {threads} threads, step {step}"
                    );
                }
            }
        }
    }
    for pattern in [Pattern::Aa, Pattern::Ab] {
        go::<f64>(pattern);
        go::<f32>(pattern);
    }
}

/// The forced path stores the velocity its collision used: at every node of a forced span, after
/// a step, `step_velocity` equals `moments` taken just before the step (Guo's velocity with the
/// half-force correction), in both AA phases and A-B, in f64 and f32, at the periodic x wrap and
/// next to the neck walls (the scalar edge-node path).
#[test]
fn step_velocity_is_the_collision_velocity() {
    fn go<T: Real>(pattern: Pattern, tol: f64) {
        let mut lat = forced_test_lattice::<T>(pattern);
        lat.run(30);
        let mut rnd = force_source(3);
        let rows = WALL_AND_WRAP_ROWS;
        let mut edge = 0;
        for step in 0..4 {
            lat.clear_force_field();
            let mut nodes = Vec::new();
            for ((y, z), xs) in rows.clone() {
                for x in xs {
                    let node = lat.index(x, y, z);
                    if !lat.is_solid(node) {
                        lat.add_force(node, [rnd(), rnd(), rnd()]);
                        nodes.push(node);
                        edge += usize::from(!lat.inner_mask()[node]);
                    }
                }
            }
            let before: Vec<[f64; 3]> = nodes.iter().map(|&n| lat.velocity(n)).collect();
            lat.step();
            let (u, s) = (lat.step_velocity(), lat.field_stride());
            for (&n, b) in nodes.iter().zip(&before) {
                for a in 0..3 {
                    let got = u[a * s + n].to_f64();
                    assert!(
                        (got - b[a]).abs() <= tol * (1e-3 + b[a].abs()),
                        "{pattern:?} step {step} node {n} component {a}: {got:e} vs {:e}",
                        b[a]
                    );
                }
            }
        }
        assert!(edge > 0, "the wall rows must reach the edge-node path");
    }
    for pattern in [Pattern::Aa, Pattern::Ab] {
        go::<f64>(pattern, 1e-12);
        go::<f32>(pattern, 1e-5);
    }
}

/// Relative L2 error of steady circular Poiseuille flow, u = g/(4 nu) (R^2 - r^2), in a pipe of
/// radius `r0` on an n x n section (n = ceil(2 r0) + 2 + extra: the parity of n puts the axis on
/// a node or between four), with `walls`, TRT at Lambda = 3/16.
fn circular_poiseuille_error(r0: f64, extra: usize, walls: Walls, tau: f64) -> f64 {
    circular_poiseuille(r0, extra, walls, tau, TRT, 10.0).0
}

/// The same at any collision and run length (`e_folds` decay times of the slowest mode): the
/// error over all fluid nodes and over the nodes without a wall link.
fn circular_poiseuille(
    r0: f64,
    extra: usize,
    walls: Walls,
    tau: f64,
    coll: Collision,
    e_folds: f64,
) -> (f64, f64) {
    let n = (2.0 * r0).ceil() as usize + 2 + extra;
    let g = 1e-6;
    let mut cfg = GeometryConfig::plain(3, n, n, Duct::Circular);
    cfg.width = Some(2.0 * r0);
    cfg.walls = Some(walls);
    let geom = cfg.resolve().unwrap();
    let mut lat = Lattice::<f64>::new(&geom, tau, coll, [g, 0.0, 0.0], Pattern::Aa);
    let nu = lat.viscosity();
    // The slowest mode decays as exp(-5.78 nu t / R^2); the run starts at rest.
    let steps = (e_folds * r0 * r0 / (5.78 * nu)).ceil() as u64 + 200;
    lat.run(steps + steps % 2);
    let (yc, zc) = geom.axis();
    let (mut num, mut den, mut num_in, mut den_in) = (0.0, 0.0, 0.0, 0.0);
    for k in 0..n {
        for j in 0..n {
            let node = lat.index(1, j, k);
            if lat.is_solid(node) {
                continue;
            }
            let r2 = (j as f64 - yc).powi(2) + (k as f64 - zc).powi(2);
            let exact = g / (4.0 * nu) * (r0 * r0 - r2);
            let e2 = (lat.velocity(node)[0] - exact).powi(2);
            num += e2;
            den += exact * exact;
            if lat.inner_mask()[node] {
                num_in += e2;
                den_in += exact * exact;
            }
        }
    }
    ((num / den).sqrt(), (num_in / den_in).sqrt())
}

#[test]
fn circular_poiseuille_interpolated_walls() {
    // Both placements of the axis: between four nodes (+0) and on a node (+1).
    for r0 in [5.5, 10.0] {
        for extra in [0, 1] {
            let stair = circular_poiseuille_error(r0, extra, Walls::Staircase, 1.0);
            let lin = circular_poiseuille_error(r0, extra, Walls::Linear, 1.0);
            let quad = circular_poiseuille_error(r0, extra, Walls::Quadratic, 1.0);
            let mr = circular_poiseuille_error(r0, extra, Walls::Multireflection, 1.0);
            eprintln!(
                "circular Poiseuille R = {r0} (+{extra}): L2 staircase {stair:.3e}, linear {lin:.3e}, quadratic {quad:.3e}, multireflection {mr:.3e}"
            );
            // Measured: R = 5.5 6.3e-3 and 9.8e-3 (6 and 15 times below the staircase), R = 10
            // 1.7e-3 and 2.2e-3 (14 and 35 times below).
            let factor = if r0 < 10.0 { 5.0 } else { 10.0 };
            assert!(
                lin * factor < stair,
                "R = {r0}: {lin:e} vs staircase {stair:e}"
            );
            assert!(
                quad * 2.0 < stair,
                "R = {r0}: {quad:e} vs staircase {stair:e}"
            );
            // Multireflection is exact for this flow: measured 5.7e-8 and 6.0e-8 at R = 5.5, 6.1e-6
            // and 6.2e-6 at R = 10, what is left of the start from rest after ten decay times
            // (at least 7e5 and 3.9e3 times below the staircase).
            assert!(
                mr * 10.0 < stair,
                "R = {r0}: multireflection {mr:e} vs staircase {stair:e}"
            );
        }
    }
    // Second order under refinement (the same pipe, R doubled twice).
    for walls in [Walls::Linear, Walls::Quadratic] {
        let e: Vec<f64> = [5.5, 11.0, 22.0]
            .iter()
            .map(|&r| circular_poiseuille_error(r, 0, walls, 1.0))
            .collect();
        let orders: Vec<f64> = e.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        eprintln!("{walls:?} walls: errors {e:?}, orders {orders:?}");
        let last = orders[1];
        assert!(last > 1.75, "{walls:?}: order {last}");
    }
    let e = circular_poiseuille_error(5.5, 0, Walls::Linear, 1.0);
    let (e2, e4) = (
        circular_poiseuille_error(11.0, 0, Walls::Linear, 1.0),
        circular_poiseuille_error(22.0, 0, Walls::Linear, 1.0),
    );
    assert!(
        (e / e2).log2() > 1.9 && (e2 / e4).log2() > 1.9,
        "{e} {e2} {e4}"
    );
}

/// Where the interpolated walls' error comes from (run with --ignored --nocapture): the error
/// against Lambda, with and without the nodes next to the wall, and run longer. Measured at
/// R = 5.5, tau = 1 (axis between nodes / on a node): linear 5.2e-3 / 1.4e-2 at Lambda = 1/12,
/// 6.3e-3 / 9.8e-3 at 3/16, 1.2e-2 / 3.4e-3 at 3/8, 1.7e-2 / 3.1e-3 at 1/2, about as large
/// without the wall nodes (a slip of the whole profile); multireflection 5e-8 to 7e-8 for
/// Lambda 1/12 to 1/2, 1e-11 to 3e-11 after 30 decay times. The square duct with its walls at
/// q = 0.3 (side 10.6, 20.6, 40.6): linear 3.5e-2, 9.5e-3, 2.5e-3 (order 1.95, 1.98),
/// multireflection 7.0e-3, 1.0e-3, 1.4e-4 (order 2.9, 3.0).
#[test]
#[ignore]
fn circular_poiseuille_error_sources() {
    for extra in [0, 1] {
        for walls in [Walls::Linear, Walls::Multireflection] {
            for lambda in [1.0 / 12.0, 3.0 / 16.0, 0.25, 3.0 / 8.0, 0.5, 1.0] {
                let coll = Collision::Trt { lambda };
                let (all, inner) = circular_poiseuille(5.5, extra, walls, 1.0, coll, 10.0);
                let (long, _) = circular_poiseuille(5.5, extra, walls, 1.0, coll, 30.0);
                eprintln!("R = 5.5 (+{extra}) {walls:?} Lambda = {lambda:.4}: L2 {all:.3e}, without wall nodes {inner:.3e}, 30 e-folds {long:.3e}");
            }
        }
    }
    for walls in [Walls::Linear, Walls::Multireflection] {
        for tau in [0.55, 0.8, 1.5, 2.0] {
            let (e, _) = circular_poiseuille(5.5, 0, walls, tau, TRT, 10.0);
            eprintln!("R = 5.5 {walls:?} tau = {tau}: L2 {e:.3e}");
        }
        let e: Vec<f64> = [5.5, 11.0, 22.0]
            .iter()
            .map(|&r| circular_poiseuille(r, 0, walls, 1.0, TRT, 10.0).0)
            .collect();
        eprintln!("{walls:?}: R = 5.5, 11, 22 errors {e:?}");
    }
    // A flow that is not a polynomial: the square duct with its walls at the fraction 0.3 of
    // the links beyond the outermost nodes (side 2 (h + 0.3) for h = 5, 10, 20).
    for walls in [Walls::Linear, Walls::Multireflection] {
        let e: Vec<(f64, f64)> = [5, 10, 20]
            .iter()
            .map(|&h| {
                let w = 2.0 * (h as f64 + 0.3);
                (w, square_duct_off_grid_error(2 * h + 1, w, walls))
            })
            .collect();
        let orders: Vec<f64> = e
            .windows(2)
            .map(|p| (p[0].1 / p[1].1).ln() / (p[1].0 / p[0].0).ln())
            .collect();
        eprintln!("square duct, walls at q = 0.3, {walls:?}: (side, L2) {e:?}, orders {orders:?}");
    }
}

/// Relative L2 error of the square duct of side `w` on an n x n section (walls not halfway).
fn square_duct_off_grid_error(n: usize, w: f64, walls: Walls) -> f64 {
    let g = 1e-6;
    let mut cfg = GeometryConfig::plain(3, n, n, Duct::Square);
    cfg.width = Some(w);
    cfg.walls = Some(walls);
    let geom = cfg.resolve().unwrap();
    let mut lat = Lattice::<f64>::new(&geom, 1.0, TRT, [g, 0.0, 0.0], Pattern::Aa);
    let nu = lat.viscosity();
    // Slowest mode: exp(-2 pi^2 nu t / w^2); twenty decay times.
    let steps = (20.0 * w * w / (2.0 * PI * PI * nu)).ceil() as u64 + 200;
    lat.run(steps + steps % 2);
    let (yc, zc) = geom.axis();
    let (mut num, mut den) = (0.0, 0.0);
    for k in 0..n {
        for j in 0..n {
            let node = lat.index(1, j, k);
            if lat.is_solid(node) {
                continue;
            }
            let exact = duct_series(g, nu, w, j as f64 - yc + w / 2.0, k as f64 - zc + w / 2.0);
            num += (lat.velocity(node)[0] - exact).powi(2);
            den += exact * exact;
        }
    }
    (num / den).sqrt()
}

/// The cost of the curved-wall pass on the paper's constriction (208 x 52 x 52, neck radius 5.5,
/// length 100; f64, AA, tau 0.8): the rate with each wall mode, alternated in one process (run
/// with --ignored --nocapture).
#[test]
#[ignore]
fn curved_wall_pass_cost() {
    use squeeze_lattice::bench::{bench_lattice, time_lattice};
    let modes = [Walls::Staircase, Walls::Linear, Walls::Multireflection];
    let mut lats: Vec<Lattice<f64>> = modes
        .iter()
        .map(|&w| {
            let mut cfg = GeometryConfig::constriction(208, 52, 52, 5.5, 100);
            cfg.walls = Some(w);
            bench_lattice(&cfg.resolve().unwrap(), Pattern::Aa, Layout::Auto)
        })
        .collect();
    for round in 0..3 {
        for (w, lat) in modes.iter().zip(&mut lats) {
            let t = std::time::Instant::now();
            let s = time_lattice(lat, 100);
            eprintln!(
                "round {round} {w:?} ({} curved links): {:.1} MLUPS, {:.2} ms per step",
                lat.n_curved_links(),
                s.mlups,
                t.elapsed().as_secs_f64() * 1e3 / 102.0
            );
        }
    }
}

/// Interpolated walls on the constriction: stable from tau = 0.55 to 2 and the mass they lose
/// per step (interpolated bounce-back does not conserve mass exactly, halfway does;
/// multireflection puts back each step what its links lost).
#[test]
fn interpolated_walls_stable_and_mass_loss_bounded() {
    for walls in [Walls::Linear, Walls::Multireflection] {
        for tau in [0.55, 0.8, 1.0, 1.5, 2.0] {
            for pattern in [Pattern::Aa, Pattern::Ab] {
                let mut cfg = GeometryConfig::constriction(40, 16, 16, 3.3, 14);
                cfg.walls = Some(walls);
                let geom = cfg.resolve().unwrap();
                // The same Reynolds number at every tau: u ~ g d^2 / nu.
                let nu = (tau - 0.5) / 3.0;
                let g = 2e-4 * nu;
                let mut lat = Lattice::<f64>::new(&geom, tau, TRT, [g, 0.0, 0.0], pattern);
                assert!(lat.n_curved_links() > 500);
                let m0 = lat.mass();
                let steps = 6000;
                lat.run(steps);
                let m = lat.mass();
                let centre = lat.velocity(lat.index(20, 8, 8))[0];
                let umax = (0..lat.len())
                    .map(|n| lat.velocity(n)[0].abs())
                    .fold(0.0, f64::max);
                let drift = (m - m0) / m0 / steps as f64;
                eprintln!("{walls:?} tau {tau} {pattern:?}: u centre {centre:.3e}, max {umax:.3e}, mass drift per step {drift:.2e}");
                assert!(
                    umax.is_finite() && umax < 0.05 && centre > 1e-3,
                    "{walls:?} tau {tau}: {umax}"
                );
                // Linear: measured -6.2e-10 (tau 0.55) to -1.1e-10 (tau 2). Multireflection puts
                // the loss back each step: 0 to f64 resolution (without that, -2.5e-9 at tau
                // 0.55, -2.0e-10 at 0.8, +2.6e-11 to +5.6e-11 at tau 1 to 2).
                let bound = if walls == Walls::Multireflection {
                    1e-15
                } else {
                    1e-9
                };
                assert!(
                    drift.abs() < bound,
                    "{walls:?} tau {tau}: mass drift per step {drift:e}"
                );
            }
        }
    }
}

/// A noisy start (velocity and density perturbations of 1e-2 on every node) on the constriction
/// decays to the steady flow with every wall scheme from tau = 0.55 to 2: an unstable wall mode
/// would grow from the perturbation's size instead of from round-off.
#[test]
fn interpolated_walls_damp_a_noisy_start() {
    for walls in [Walls::Linear, Walls::Quadratic, Walls::Multireflection] {
        for tau in [0.55, 1.0, 2.0] {
            let mut cfg = GeometryConfig::constriction(40, 16, 16, 3.3, 14);
            cfg.walls = Some(walls);
            let geom = cfg.resolve().unwrap();
            let g = 2e-4 * (tau - 0.5) / 3.0;
            let mut lat = Lattice::<f64>::new(&geom, tau, TRT, [g, 0.0, 0.0], Pattern::Aa);
            let mut rnd = force_source(11);
            lat.initialise(|_, _, _| {
                let s = 20.0;
                (1.0 + s * rnd(), [s * rnd(), s * rnd(), s * rnd()])
            });
            let mut quiet = Lattice::<f64>::new(&geom, tau, TRT, [g, 0.0, 0.0], Pattern::Aa);
            let steps = 8000;
            lat.run(steps);
            quiet.run(steps);
            let diff = (0..lat.len())
                .map(|n| (lat.velocity(n)[0] - quiet.velocity(n)[0]).abs())
                .fold(0.0, f64::max);
            eprintln!("{walls:?} tau {tau}: noisy start, max |u - u_quiet| after {steps} steps {diff:.2e}");
            assert!(
                diff.is_finite() && diff < 1e-4,
                "{walls:?} tau {tau}: {diff:e}"
            );
        }
    }
}

/// Multireflection where its weights do not hold the wall (large Lambda, or BGK at large tau,
/// whose Lambda is (tau - 1/2)^2) falls back to linear interpolation link by link and stays
/// stable, no less accurate than linear interpolation alone.
#[test]
fn multireflection_falls_back_where_lambda_is_large() {
    for (tau, coll) in [
        (1.0, Collision::Trt { lambda: 1.0 }),
        (1.0, Collision::Trt { lambda: 2.0 }),
        (2.0, Collision::Bgk),
    ] {
        let (mr, _) = circular_poiseuille(5.5, 0, Walls::Multireflection, tau, coll, 10.0);
        let (lin, _) = circular_poiseuille(5.5, 0, Walls::Linear, tau, coll, 10.0);
        eprintln!("tau {tau} {coll:?}: L2 multireflection {mr:.3e}, linear {lin:.3e}");
        assert!(
            mr.is_finite() && mr <= lin,
            "tau {tau} {coll:?}: {mr:e} vs {lin:e}"
        );
    }
}

/// AA (both parities) and A-B give the same flow with every curved-wall scheme.
#[test]
fn aa_and_ab_agree_with_curved_walls() {
    for walls in [Walls::Linear, Walls::Quadratic, Walls::Multireflection] {
        let make = |pattern| {
            let mut cfg = GeometryConfig::constriction(40, 16, 16, 3.3, 14);
            cfg.walls = Some(walls);
            let geom = cfg.resolve().unwrap();
            Lattice::<f64>::new(&geom, 0.8, TRT, [2e-5, 0.0, 0.0], pattern)
        };
        let (mut a, mut b) = (make(Pattern::Aa), make(Pattern::Ab));
        assert!(a.n_curved_links() > 500 && a.n_curved_links() == b.n_curved_links());
        for steps in [1, 2, 37] {
            a.run(steps);
            b.run(steps);
            for node in 0..a.len() {
                let (ra, ua) = a.moments(node);
                let (rb, ub) = b.moments(node);
                assert!((ra - rb).abs() < 1e-14, "{walls:?}: density at {node}");
                for k in 0..3 {
                    assert!(
                        (ua[k] - ub[k]).abs() < 1e-15,
                        "{walls:?}: velocity at {node}, t={}",
                        a.time()
                    );
                }
            }
        }
    }
}

/// The compact layout stores only each row's fluid interval, counted from the shift that joins
/// the two pieces of the rows around a neck. Node for node it does the same arithmetic as the
/// dense layout, so after every step the populations (in the dense form of
/// [`Lattice::export`]), the step velocity and the mass must be the same bits: on the
/// constriction (interpolated and staircase walls), a square duct, a slit with moving walls and
/// the periodic box; with a sparse force field on rows across the shift and the x wrap, in both
/// AA phases and with A-B; f32 and f64.
#[test]
fn compact_layout_matches_dense_bit_for_bit() {
    fn go<T: Real>(cfg: &GeometryConfig, pattern: Pattern, name: &str) {
        let geom = cfg.resolve().unwrap();
        let make = |layout| {
            let mut l =
                Lattice::<T>::with_layout(&geom, 0.8, TRT, [2e-5, 0.0, 0.0], pattern, layout);
            l.initialise(|i, j, k| {
                let r = ((7 * i + 3 * j + k) % 11) as f64;
                (
                    1.0 + 1e-3 * r,
                    [1e-3 * (j % 5) as f64, -2e-4 * r, 1e-4 * (i % 3) as f64],
                )
            });
            l
        };
        let (mut d, mut c) = (make(Layout::Dense), make(Layout::Compact));
        assert!(c.node_map().is_compact() && !d.node_map().is_compact());
        let (nx, ny, nz) = (geom.nx, geom.ny, geom.nz);
        let shift = c.node_map().shift();
        let mut rnd = force_source(11);
        // The forced spans (row, lo, hi): the step velocity is defined inside them only.
        let mut spans: Vec<(usize, usize, usize)> = Vec::new();
        for step in 0..7 {
            if step % 3 == 0 {
                // Forces on a few rows: around the shift, across the x wrap, a whole row.
                for (j, k, xs) in [
                    (
                        ny / 2,
                        nz / 2,
                        (0..7)
                            .map(|d| (shift + nx - 3 + d) % nx)
                            .collect::<Vec<_>>(),
                    ),
                    (
                        ny / 2 + 1,
                        nz / 2 - 1,
                        (0..6).map(|d| (nx - 3 + d) % nx).collect(),
                    ),
                    (1, nz / 2, (0..nx).collect()),
                    (ny / 2 - 2, nz / 2 + 2, vec![nx / 2]),
                ] {
                    let (lo, hi) = (*xs.iter().min().unwrap(), *xs.iter().max().unwrap());
                    spans.push((j + ny * k, lo, hi + 1));
                    for x in xs {
                        let node = d.index(x, j, k);
                        if !d.is_solid(node) {
                            let f = [rnd(), rnd(), rnd()];
                            d.add_force(node, f);
                            c.add_force(node, f);
                        }
                    }
                }
            }
            d.step();
            c.step();
            assert!(
                d.export() == c.export(),
                "{name} {pattern:?} {}: populations differ after step {step}",
                std::any::type_name::<T>()
            );
            let fs = d.field_stride();
            for &(row, lo, hi) in &spans {
                for node in (row * nx + lo..row * nx + hi).filter(|&n| !d.is_solid(n)) {
                    for a in 0..3 {
                        assert!(
                            d.step_velocity()[a * fs + node] == c.step_velocity()[a * fs + node],
                            "{name} {pattern:?}: step velocity at node {node}, step {step}"
                        );
                    }
                }
            }
            assert_eq!(
                d.mass().to_bits(),
                c.mass().to_bits(),
                "{name}: mass, step {step}"
            );
        }
        // A checkpoint of one layout restores into the other.
        d.clear_force_field();
        let mut back = make(Layout::Compact);
        back.import(&d.export(), d.time()).unwrap();
        d.step();
        back.step();
        assert!(
            d.export() == back.export(),
            "{name}: restored across layouts"
        );
    }
    let mut neck = GeometryConfig::constriction(64, 18, 18, 4.5, 20);
    neck.neck = NeckKind::Finite;
    let mut stairs = neck.clone();
    stairs.walls = Some(Walls::Staircase);
    let mut slit = GeometryConfig::plain(32, 8, 12, Duct::Slit);
    slit.wall_velocity = Some([1e-3, 0.0, 0.0]);
    let cases = [
        ("constriction", neck),
        ("staircase neck", stairs),
        ("duct", GeometryConfig::plain(48, 14, 14, Duct::Square)),
        ("slit", slit),
        ("box", GeometryConfig::plain(32, 8, 8, Duct::Periodic)),
    ];
    for (name, cfg) in &cases {
        for pattern in [Pattern::Aa, Pattern::Ab] {
            go::<f64>(cfg, pattern, name);
            go::<f32>(cfg, pattern, name);
        }
    }
    // Each of the constriction's rows holds one interval of fluid: the storage is the fluid
    // nodes and at most 15 values of alignment per row, no solid gap.
    let geom = cases[0].1.resolve().unwrap();
    let c = Lattice::<f64>::with_layout(&geom, 0.8, TRT, [0.0; 3], Pattern::Aa, Layout::Compact);
    let (stored, fluid) = (c.node_map().len(), c.n_fluid());
    assert!(
        stored >= fluid && stored <= fluid + 15 * 18 * 18,
        "compact storage {stored} for {fluid} fluid nodes"
    );
}
