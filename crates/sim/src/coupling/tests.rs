//! The coupling's exactness and equivalence tests: kernels, fits, interpolation, spreading,
//! the fast paths against the plain ones.

use super::kernel::floor;
use super::window::SOLID;
use super::*;
use crate::coupled::precision_of;
use squeeze_lattice::{Duct, FluidConfig, Geometry, GeometryConfig, Lattice, Pattern, Real};

const KERNELS: [Kernel; 3] = [Kernel::Peskin4, Kernel::Peskin3, Kernel::Linear];

/// Deterministic pseudo-random numbers in [0, 1).
fn rng(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

#[test]
fn floor_is_the_library_floor() {
    let mut s = 3;
    let special = [
        0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 1e-300, -1e-300, 4.0e15, -4.0e15,
    ];
    let big = [
        4.5e15,
        -4.5e15,
        1e300,
        -1e300,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    let random = (0..100_000).map(|k| {
        let r = rng(&mut s) - 0.5;
        r * [1.0, 64.0, 1e6, 1e15][k % 4]
    });
    for x in special.into_iter().chain(big).chain(random) {
        assert_eq!(floor(x).to_bits(), x.floor().to_bits(), "floor({x:e})");
        let i = (x * 8.0).round() / 8.0;
        assert_eq!(floor(i).to_bits(), i.floor().to_bits(), "floor({i:e})");
    }
    assert!(floor(f64::NAN).is_nan());
}

#[test]
fn weights_sum_to_one_and_first_moment_vanishes() {
    let mut s = 7;
    for k in KERNELS {
        let xs: Vec<f64> = (0..1000).map(|_| 3.0 + 10.0 * rng(&mut s)).collect();
        for x in xs.into_iter().chain([4.0, 7.5]) {
            let (base, w) = k.stencil_1d(x);
            let sum: f64 = w.iter().sum();
            let m1: f64 = w
                .iter()
                .enumerate()
                .map(|(a, w)| w * ((base + a as i64) as f64 - x))
                .sum();
            assert!((sum - 1.0).abs() < 1e-14, "{k:?} sum {sum} at {x}");
            assert!(m1.abs() < 1e-14, "{k:?} first moment {m1} at {x}");
            assert!(w.iter().all(|&w| w >= 0.0));
            // The same weights as phi at each node's distance (Peskin4 has its own form).
            for (a, w) in w.iter().enumerate().take(k.support()) {
                let p = k.phi(x - (base + a as i64) as f64);
                assert!((w - p).abs() < 1e-15, "{k:?} weight {a} at {x}: {w} vs {p}");
            }
            // The nodes outside the stencil would get zero weight.
            assert_eq!(k.phi(x - (base - 1) as f64), 0.0);
            assert_eq!(k.phi(x - (base + k.support() as i64) as f64), 0.0);
        }
        // Continuity at the piece boundaries and the edge of the support.
        for r in [0.5, 1.0, 1.5, 2.0] {
            let d = (k.phi(r - 1e-12) - k.phi(r + 1e-12)).abs();
            assert!(d < 1e-5, "{k:?} jumps by {d} at {r}");
        }
    }
    // Peskin's 4-point kernel: sum of squares 3/8 at any position.
    let (_, w) = Kernel::Peskin4.stencil_1d(4.3);
    assert!((w.iter().map(|w| w * w).sum::<f64>() - 0.375).abs() < 1e-14);
}

/// A lattice at rest for `cfg` storing `T` (`cfg.precision` is not read).
fn lattice<T: Real>(geom: &Geometry, cfg: &FluidConfig) -> Lattice<T> {
    let coll = cfg.validate().unwrap();
    Lattice::with_layout(geom, cfg.tau, coll, cfg.body_force, cfg.pattern, cfg.layout)
}

fn periodic_fluid(n: usize) -> Lattice<f64> {
    let geom = GeometryConfig::plain(n, n, n, Duct::Periodic)
        .resolve()
        .unwrap();
    let mut f = lattice(&geom, &FluidConfig::default());
    f.enable_force_field();
    f
}

/// Window over a random cloud of points in a periodic box with a given velocity field.
fn window_with(
    kernel: Kernel,
    fluid: &Lattice<f64>,
    pts: &[[f64; 3]],
    u: impl Fn([i64; 3]) -> [f64; 3],
) -> Window {
    let mut w = Window::default();
    w.fit(kernel, pts, fluid.geometry(), fluid.solid_mask());
    let [d0, d1, _] = w.dims;
    for cell in 0..w.len() {
        let p = [
            w.origin[0] + (cell % d0) as i64,
            w.origin[1] + ((cell / d0) % d1) as i64,
            w.origin[2] + (cell / (d0 * d1)) as i64,
        ];
        w.vel[cell] = u(p);
    }
    w
}

/// A 24 x 20 x 20 fluid: the square duct with a short neck (walls inside a window), or a
/// periodic box.
fn small_fluid(duct: Duct) -> Lattice<f64> {
    let mut g = GeometryConfig::plain(24, 20, 20, duct);
    if duct == Duct::Square {
        g.neck = squeeze_lattice::NeckKind::Finite;
        g.neck_radius = Some(5.5);
        g.neck_length = Some(8);
    }
    lattice(&g.resolve().unwrap(), &FluidConfig::default())
}

#[test]
fn refitting_after_small_moves_equals_a_fresh_fit() {
    // A window refitted as its points creep (within the same box the covered cells are
    // updated for the few stencils whose first node changed; now and then the box changes
    // and they are rebuilt) must hold what a fresh window fitted at the same points holds:
    // box, covered cells and ranges, stencils and their wall normalisation. Next to the
    // neck walls (normalisation below one) and in a periodic box.
    for duct in [Duct::Square, Duct::Periodic] {
        let fluid = small_fluid(duct);
        let mut s = 31;
        let mut pts = cloud(&mut s, 120, 4.0, 12.0);
        let drift = cloud(&mut s, 120, -0.03, 0.06);
        let mut w = Window::default();
        let (mut kept, mut rebuilt) = (0, 0);
        for step in 0..40 {
            let (before, moved) = (
                (w.origin, w.dims),
                w.bases
                    .iter()
                    .zip(&pts)
                    .any(|(b, p)| Stencil::new(Kernel::Peskin4, *p).base != *b),
            );
            w.fit(Kernel::Peskin4, &pts, fluid.geometry(), fluid.solid_mask());
            if step > 0 && moved {
                if (w.origin, w.dims) == before {
                    kept += 1;
                } else {
                    rebuilt += 1;
                }
            }
            let mut fresh = Window::default();
            fresh.fit(Kernel::Peskin4, &pts, fluid.geometry(), fluid.solid_mask());
            assert_eq!(
                (w.origin, w.dims),
                (fresh.origin, fresh.dims),
                "step {step}: box"
            );
            assert_eq!(w.need, fresh.need, "step {step}: covered cells");
            assert_eq!(w.cover, fresh.cover, "step {step}: covered ranges");
            for ((a, na, pa), (b, nb, pb)) in w.stencils.iter().zip(&fresh.stencils) {
                assert_eq!((a.base, a.w, pa), (b.base, b.w, pb), "step {step}: stencil");
                assert_eq!(na.to_bits(), nb.to_bits(), "step {step}: normalisation");
            }
            for (p, d) in pts.iter_mut().zip(&drift) {
                for a in 0..3 {
                    p[a] += d[a];
                }
            }
        }
        assert!(
            kept > 0 && rebuilt > 0,
            "{duct:?}: kept {kept}, rebuilt {rebuilt}"
        );
    }
}

fn cloud(seed: &mut u64, n: usize, lo: f64, span: f64) -> Vec<[f64; 3]> {
    (0..n)
        .map(|_| [0; 3].map(|_| lo + span * rng(seed)))
        .collect()
}

/// The fluid of the coupled-sequence tests: 20 x 14 x 14, a short neck in the square duct
/// (walls inside the window), body-force driven, force field on.
fn sequence_fluid<T: Real>(duct: Duct) -> Lattice<T> {
    let mut g = GeometryConfig::plain(20, 14, 14, duct);
    if duct == Duct::Square {
        g.neck = squeeze_lattice::NeckKind::Finite;
        g.neck_radius = Some(3.5);
        g.neck_length = Some(6);
    }
    let geom = g.resolve().unwrap();
    let cfg = FluidConfig {
        body_force: [1e-4, 0.0, 0.0],
        ..FluidConfig::default()
    };
    let mut fluid = lattice(&geom, &cfg);
    fluid.enable_force_field();
    fluid
}

#[test]
fn read_step_velocity_reports_a_nan() {
    // One NaN force at one point makes the collision's velocity NaN at the cells its
    // stencil covers: the largest speed the read returns is NaN (the stability guard's
    // cue), for either precision; finite forces give a finite speed.
    fn check<T: Real>() {
        let precision = precision_of::<T>();
        let mut fluid = sequence_fluid::<T>(Duct::Periodic);
        let mut s = 5;
        let pts = cloud(&mut s, 30, 3.0, 8.0);
        let mut w = Window::default();
        for poison in [false, true] {
            let mut f = cloud(&mut s, pts.len(), -1e-3, 2e-3);
            if poison {
                f[17][1] = f64::NAN;
            }
            w.clear_in(&mut fluid);
            w.fit(Kernel::Peskin4, &pts, fluid.geometry(), fluid.solid_mask());
            w.spread_to(Kernel::Peskin4, &pts, &f, &mut fluid);
            fluid.step();
            let vmax = w.read_step_velocity(&fluid);
            assert_eq!(vmax.is_nan(), poison, "{precision:?}: {vmax}");
        }
    }
    check::<f64>();
    check::<f32>();
}

#[test]
fn step_velocity_is_the_sampled_velocity_before_the_step() {
    // The coupled step's sequence (clear, fit, spread, add, fluid step, read) with points
    // that move, in a duct with a neck (walls in the window) and a periodic box, f64 and
    // f32: the velocity the collision used equals the velocity sampled from the
    // populations just before the step, with the same field.
    fn check<T: Real>() {
        let precision = precision_of::<T>();
        for duct in [Duct::Square, Duct::Periodic] {
            let mut fluid = sequence_fluid::<T>(duct);
            fluid.run(7);
            let mut s = 11;
            let mut pts = cloud(&mut s, 40, 3.0, 8.0);
            let mut w = Window::default();
            let tol = if precision == squeeze_lattice::Precision::F64 {
                1e-15
            } else {
                1e-8
            };
            for step in 0..5 {
                if step > 0 {
                    w.clear_in(&mut fluid);
                }
                for p in pts.iter_mut() {
                    p[0] += 0.3;
                }
                let f = cloud(&mut s, pts.len(), -1e-3, 2e-3);
                w.fit(Kernel::Peskin4, &pts, fluid.geometry(), fluid.solid_mask());
                w.spread(Kernel::Peskin4, &pts, &f);
                w.add_to(&mut fluid);
                w.sample_velocity(&fluid);
                let before = w.vel.clone();
                fluid.step();
                let vmax = w.read_step_velocity(&fluid);
                let mut largest: f64 = 0.0;
                for (cell, (a, b)) in before.iter().zip(&w.vel).enumerate() {
                    for e in 0..3 {
                        assert!(
                            (a[e] - b[e]).abs() <= tol,
                            "{precision:?} {duct:?} step {step} cell {cell}: {a:?} vs {b:?}"
                        );
                    }
                    largest = largest.max((b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt());
                }
                assert!(before.iter().any(|v| v[0] != 0.0));
                assert_eq!(vmax, largest);
            }
        }
    }
    check::<f64>();
    check::<f32>();
}

#[test]
fn linear_field_is_interpolated_exactly() {
    let fluid = periodic_fluid(16);
    let mut s = 11;
    for k in KERNELS {
        let pts = cloud(&mut s, 50, 4.0, 8.0);
        let lin = |p: [i64; 3]| {
            let p = p.map(|v| v as f64);
            [
                0.1 + 0.01 * p[0] - 0.02 * p[1],
                -0.03 * p[2] + 0.004 * p[0],
                0.5 + 0.007 * p[1],
            ]
        };
        let w = window_with(k, &fluid, &pts, lin);
        let mut out = vec![[0.0; 3]; pts.len()];
        w.interpolate(k, &pts, &mut out);
        for (p, u) in pts.iter().zip(&out) {
            let e = [
                0.1 + 0.01 * p[0] - 0.02 * p[1],
                -0.03 * p[2] + 0.004 * p[0],
                0.5 + 0.007 * p[1],
            ];
            for a in 0..3 {
                assert!((u[a] - e[a]).abs() < 1e-13, "{k:?}: {u:?} vs {e:?}");
            }
        }
    }
}

#[test]
fn spreading_conserves_force_and_torque_and_is_adjoint_to_interpolation() {
    let fluid = periodic_fluid(20);
    let mut s = 5;
    for k in KERNELS {
        let pts = cloud(&mut s, 40, 5.0, 9.0);
        let forces = cloud(&mut s, 40, -1.0, 2.0);
        let mut w = window_with(k, &fluid, &pts, |_| [0.0; 3]);
        w.spread(k, &pts, &forces);
        let [d0, d1, _] = w.dims;
        let pos = |cell: usize| {
            [
                (w.origin[0] + (cell % d0) as i64) as f64,
                (w.origin[1] + ((cell / d0) % d1) as i64) as f64,
                (w.origin[2] + (cell / (d0 * d1)) as i64) as f64,
            ]
        };
        let cross = |r: [f64; 3], f: [f64; 3]| {
            [
                r[1] * f[2] - r[2] * f[1],
                r[2] * f[0] - r[0] * f[2],
                r[0] * f[1] - r[1] * f[0],
            ]
        };
        let (mut f_grid, mut t_grid, mut f_pts, mut t_pts) =
            ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
        for (cell, f) in w.force.iter().enumerate() {
            let t = cross(pos(cell), *f);
            for a in 0..3 {
                f_grid[a] += f[a];
                t_grid[a] += t[a];
            }
        }
        for (p, f) in pts.iter().zip(&forces) {
            let t = cross(*p, *f);
            for a in 0..3 {
                f_pts[a] += f[a];
                t_pts[a] += t[a];
            }
        }
        for a in 0..3 {
            assert!(
                (f_grid[a] - f_pts[a]).abs() < 1e-12,
                "{k:?} force {f_grid:?} vs {f_pts:?}"
            );
            assert!(
                (t_grid[a] - t_pts[a]).abs() < 1e-11,
                "{k:?} torque {t_grid:?} vs {t_pts:?}"
            );
        }
        // Adjoint: <u, S F> on the grid equals <I u, F> at the points for any u.
        let mut w2 = window_with(k, &fluid, &pts, |p| {
            let h = ((p[0] * 73856093) ^ (p[1] * 19349663) ^ (p[2] * 83492791)) as u64;
            let mut s = h;
            [rng(&mut s) - 0.5, rng(&mut s) - 0.5, rng(&mut s) - 0.5]
        });
        w2.spread(k, &pts, &forces);
        let lhs: f64 = w2
            .vel
            .iter()
            .zip(&w2.force)
            .map(|(u, f)| u[0] * f[0] + u[1] * f[1] + u[2] * f[2])
            .sum();
        let mut iu = vec![[0.0; 3]; pts.len()];
        w2.interpolate(k, &pts, &mut iu);
        let rhs: f64 = iu
            .iter()
            .zip(&forces)
            .map(|(u, f)| u[0] * f[0] + u[1] * f[1] + u[2] * f[2])
            .sum();
        assert!(
            (lhs - rhs).abs() < 1e-12 * lhs.abs().max(1.0),
            "{k:?}: {lhs} vs {rhs}"
        );
    }
}

#[test]
fn parallel_spreading_is_bit_identical_to_a_serial_sweep() {
    // In a duct (cells next to the walls: the masked path) and a periodic box (no solid
    // cell in the window: the path without masks).
    for duct in [Duct::Square, Duct::Periodic] {
        spreading_matches_serial(duct);
    }
}

fn spreading_matches_serial(duct: Duct) {
    let geom = GeometryConfig::plain(24, 20, 20, duct).resolve().unwrap();
    let fluid = lattice::<f64>(&geom, &FluidConfig::default());
    let mut s = 17;
    let pts = cloud(&mut s, 300, 0.3, 18.0);
    let forces = cloud(&mut s, 300, -1.0, 2.0);
    let mut results = vec![];
    for threads in [1, 3] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut w = Window::default();
        w.fit(Kernel::Peskin4, &pts, fluid.geometry(), fluid.solid_mask());
        pool.install(|| w.spread(Kernel::Peskin4, &pts, &forces));
        assert_eq!(w.any_solid, duct != Duct::Periodic);
        results.push(w);
    }
    // Serial reference in vertex order.
    let w = &results[0];
    let mut reference = vec![[0.0; 3]; w.len()];
    for (p, f) in pts.iter().zip(&forces) {
        let st = Stencil::new(Kernel::Peskin4, *p);
        let norm = w.fluid_norm(&st);
        for c in 0..st.n {
            for b in 0..st.n {
                let row = w.cell([st.base[0], st.base[1] + b as i64, st.base[2] + c as i64]);
                for a in 0..st.n {
                    if w.node[row + a] != SOLID {
                        let wbc = st.w[1][b] * st.w[2][c];
                        for k in 0..3 {
                            reference[row + a][k] += wbc * ((st.w[0][a] * norm) * f[k]);
                        }
                    }
                }
            }
        }
    }
    for r in &results {
        for (x, y) in r.force.iter().zip(&reference) {
            assert_eq!(x.map(f64::to_bits), y.map(f64::to_bits));
        }
    }
}

#[test]
#[cfg(target_arch = "x86_64")]
fn avx_paths_give_the_baseline_bits() {
    if !avx() {
        return;
    }
    // A duct with a neck (masked rows) and a periodic box (whole rows).
    for duct in [Duct::Square, Duct::Periodic] {
        let fluid = small_fluid(duct);
        let mut s = 23;
        let pts = cloud(&mut s, 200, 1.3, 16.0);
        let forces = cloud(&mut s, 200, -1.0, 2.0);
        let mut w = window_with(Kernel::Peskin4, &fluid, &pts, |p| {
            [0, 1, 2].map(|a| ((p[a] * 7 + p[(a + 1) % 3] * 3) % 11) as f64 * 0.01 - 0.05)
        });
        assert_eq!(w.any_solid, duct == Duct::Square);
        for (k, p) in pts.iter().enumerate() {
            let plain = w.interpolate_body(Kernel::Peskin4, k, *p);
            // SAFETY: AVX was detected above.
            let wide = unsafe { w.interpolate_one_avx(Kernel::Peskin4, k, *p) };
            assert_eq!(plain.map(f64::to_bits), wide.map(f64::to_bits), "point {k}");
        }
        w.spread(Kernel::Peskin4, &pts, &forces);
        let [d0, d1, d2] = w.dims;
        let ctx = w.slab_ctx();
        let (mut a, mut b) = (vec![[1.0; 3]; 2 * d0 * d1], vec![[2.0; 3]; 2 * d0 * d1]);
        let mut any = false;
        for k in 0..d2 / 2 {
            ctx.accumulate(k, &mut a, (&w.stencils, &forces));
            // SAFETY: AVX was detected above.
            unsafe { ctx.accumulate_avx(k, &mut b, (&w.stencils, &forces)) };
            for (x, y) in a.iter().zip(&b) {
                assert_eq!(x.map(f64::to_bits), y.map(f64::to_bits), "slab {k}");
                any |= x != &[0.0; 3];
            }
        }
        assert!(any, "no force spread");
    }
}

/// The lattice's force field (as f64 bits) and forced spans.
fn field_state<T: Real>(l: &mut Lattice<T>) -> (Vec<u64>, Vec<(u32, u32)>) {
    let (field, spans) = l.force_field_rows_mut();
    (
        field.iter().map(|v| v.to_f64().to_bits()).collect(),
        spans.iter().map(|s| (s.lo, s.hi)).collect(),
    )
}

#[test]
fn fused_spreading_equals_spread_then_add() {
    // A duct with a neck (walls in the window), a periodic box the window fits in (rows
    // added in parallel) and one it does not (the window wraps onto itself in y and z:
    // rows added serially); f64 and f32; two rounds, the second after a clear and a move.
    let cases = [
        (Duct::Square, 0.3, 17.0),
        (Duct::Periodic, 2.3, 9.0),
        (Duct::Periodic, 0.3, 18.0),
    ];
    fn check<T: Real>(duct: Duct, lo: f64, span: f64) {
        let precision = precision_of::<T>();
        let mut s = 5;
        let pts = cloud(&mut s, 200, lo, span);
        let forces = cloud(&mut s, 200, -1.0, 2.0);
        let moved: Vec<[f64; 3]> = pts.iter().map(|p| p.map(|c| c + 0.7)).collect();
        let fresh = || {
            let mut g = GeometryConfig::plain(24, 20, 20, duct);
            if duct == Duct::Square {
                g.neck = squeeze_lattice::NeckKind::Finite;
                g.neck_radius = Some(5.5);
                g.neck_length = Some(8);
            }
            let mut f = lattice::<T>(&g.resolve().unwrap(), &FluidConfig::default());
            f.enable_force_field();
            f
        };
        let (mut a, mut b) = (fresh(), fresh());
        let (mut wa, mut wb) = (Window::default(), Window::default());
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        for (round, p) in [&pts, &moved].into_iter().enumerate() {
            if round > 0 {
                wa.clear_in(&mut a);
                wb.clear_in(&mut b);
            }
            wa.fit(Kernel::Peskin4, p, a.geometry(), a.solid_mask());
            wb.fit(Kernel::Peskin4, p, b.geometry(), b.solid_mask());
            wa.spread(Kernel::Peskin4, p, &forces);
            wa.add_to(&mut a);
            pool.install(|| wb.spread_to(Kernel::Peskin4, p, &forces, &mut b));
            let (sa, sb) = (field_state(&mut a), field_state(&mut b));
            let case = format!("{duct:?} {lo} {precision:?} round {round}");
            assert!(sa.0.iter().any(|&v| v != 0), "{case}: no force");
            assert!(sa.1.iter().any(|s| s.0 < s.1), "{case}: no span");
            assert_eq!(sa.0, sb.0, "{case}: field");
            assert_eq!(sa.1, sb.1, "{case}: spans");
        }
    }
    for (duct, lo, span) in cases {
        check::<f64>(duct, lo, span);
        check::<f32>(duct, lo, span);
    }
}

#[test]
fn fused_spreading_of_a_window_fitted_elsewhere_is_serial() {
    // A window mapped on a small periodic box (planes z and z + 4 hold the same nodes),
    // spread onto a lattice of another size: the fused call must not add in parallel, and
    // gives what spread + add_to give.
    let small = GeometryConfig::plain(12, 12, 4, Duct::Periodic)
        .resolve()
        .unwrap();
    let big = GeometryConfig::plain(12, 12, 8, Duct::Periodic)
        .resolve()
        .unwrap();
    let small = lattice::<f64>(&small, &FluidConfig::default());
    let fresh = || {
        let mut f = lattice::<f64>(&big, &FluidConfig::default());
        f.enable_force_field();
        f
    };
    let mut s = 9;
    let pts = cloud(&mut s, 60, 3.0, 5.0);
    let forces = cloud(&mut s, 60, -1.0, 2.0);
    let (mut a, mut b) = (fresh(), fresh());
    let mut w = Window::default();
    w.fit(Kernel::Peskin4, &pts, small.geometry(), small.solid_mask());
    assert!(
        w.dims[2] > 4,
        "the window must wrap onto itself in the small box"
    );
    w.spread(Kernel::Peskin4, &pts, &forces);
    w.add_to(&mut a);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    pool.install(|| w.spread_to(Kernel::Peskin4, &pts, &forces, &mut b));
    assert_eq!(field_state(&mut a), field_state(&mut b));
}

#[test]
fn spreading_wraps_periodically_and_renormalises_at_walls() {
    // A point next to the x wrap of a periodic box: the force lands on both ends.
    let mut fluid = periodic_fluid(12);
    let pts = [[0.3, 6.0, 6.0]];
    let f = [[1.0, -2.0, 0.5]];
    let mut w = Window::default();
    w.fit(Kernel::Peskin4, &pts, fluid.geometry(), fluid.solid_mask());
    w.spread(Kernel::Peskin4, &pts, &f);
    w.add_to(&mut fluid);
    let l = &fluid;
    let len = l.force_field().len() / 3;
    let total: [f64; 3] = [0, 1, 2].map(|a| l.force_field()[a * len..(a + 1) * len].iter().sum());
    for a in 0..3 {
        assert!((total[a] - f[0][a]).abs() < 1e-14);
    }
    assert!(
        l.force_at(l.index(11, 6, 6))[0] > 0.0,
        "wrapped node x = -1 -> 11 gets force"
    );
    // Next to a duct wall: the stencil reaches solid nodes; the force goes to the fluid nodes
    // only, all of it.
    let geom = GeometryConfig::plain(12, 10, 10, Duct::Square)
        .resolve()
        .unwrap();
    let mut fl = lattice::<f64>(&geom, &FluidConfig::default());
    fl.enable_force_field();
    let pts = [[5.0, 0.2, 4.5]];
    w.fit(Kernel::Peskin4, &pts, fl.geometry(), fl.solid_mask());
    w.spread(Kernel::Peskin4, &pts, &f);
    w.add_to(&mut fl);
    let l = &fl;
    let stride = l.force_field().len() / 3;
    for a in 0..3 {
        let sa: f64 = l.force_field()[a * stride..(a + 1) * stride].iter().sum();
        assert!((sa - f[0][a]).abs() < 1e-14, "{sa} vs {}", f[0][a]);
    }
    for n in 0..l.len() {
        if l.is_solid(n) {
            assert_eq!(l.force_at(n), [0.0; 3]);
        }
    }
    // Interpolation uses the same fluid nodes: a uniform fluid velocity is reproduced
    // exactly next to the wall (zero-velocity solid nodes would lower it).
    for v in w.vel.iter_mut() {
        *v = [0.01, 0.0, 0.0];
    }
    let mut u = [[0.0; 3]];
    w.interpolate(Kernel::Peskin4, &pts, &mut u);
    assert!((u[0][0] - 0.01).abs() < 1e-16, "{:?}", u[0]);
    w.clear_in(&mut fl);
    let l = &fl;
    assert!(l.force_field().iter().all(|&v| v == 0.0));
}

#[test]
fn all_fluid_around_implies_no_solid_fraction() {
    // A square duct with a neck: points in the open, near walls and inside them.
    let mut g = GeometryConfig::plain(16, 12, 12, Duct::Square);
    g.neck = squeeze_lattice::NeckKind::Finite;
    g.neck_radius = Some(3.0);
    g.neck_length = Some(5);
    let geom = g.resolve().unwrap();
    let fluid = lattice::<f64>(&geom, &FluidConfig::default());
    let mut s = 11;
    let pts = cloud(&mut s, 400, 0.5, 10.5);
    let mut w = Window::default();
    w.fit(Kernel::Peskin4, &pts, fluid.geometry(), fluid.solid_mask());
    let (mut clear, mut near) = (0, 0);
    for p in &pts {
        let (sf, g) = super::solid_fraction_grad(fluid.geometry(), *p);
        if w.all_fluid_around(*p) {
            clear += 1;
            assert!(sf == 0.0 && g == [0.0; 3], "{p:?}: {sf} {g:?}");
        } else {
            near += 1;
        }
    }
    assert!(clear > 50 && near > 50, "{clear} clear, {near} near a wall");
    // Outside the window: never claimed clear.
    assert!(!w.all_fluid_around([w.origin[0] as f64 - 3.0, 6.0, 6.0]));
}

#[test]
fn fast_velocity_matches_lattice_moments() {
    // A slit with moving walls, a body force and a force field: every phase and pattern.
    fn check<T: Real>(pattern: Pattern) {
        for duct in [Duct::Slit, Duct::Square] {
            let mut g = GeometryConfig::plain(9, 7, 8, duct);
            if duct == Duct::Slit {
                g.wall_velocity = Some([0.01, 0.002, 0.0]);
            } else {
                g.neck = squeeze_lattice::NeckKind::Finite;
                g.neck_radius = Some(2.5);
                g.neck_length = Some(3);
            }
            let geom = g.resolve().unwrap();
            let cfg = FluidConfig {
                body_force: [1e-4, 0.0, 2e-5],
                pattern,
                ..FluidConfig::default()
            };
            let mut fluid = lattice::<T>(&geom, &cfg);
            fluid.enable_force_field();
            let mut s = 3;
            for n in 0..fluid.len() {
                fluid.add_force(
                    n,
                    [1e-4 * (rng(&mut s) - 0.5), 1e-4 * (rng(&mut s) - 0.5), 0.0],
                );
            }
            let pts = cloud(&mut s, 6, 1.0, 5.0);
            let mut win = Window::default();
            for step in 0..4 {
                win.fit(Kernel::Peskin4, &pts, fluid.geometry(), fluid.solid_mask());
                win.sample_velocity(&fluid);
                let (mut checked, mut interior) = (0, 0);
                for (cell, v) in win.vel.iter().enumerate() {
                    if !win.need[cell] {
                        continue;
                    }
                    let e = match win.node[cell] {
                        SOLID => continue,
                        n => fluid.velocity(n as usize),
                    };
                    checked += 1;
                    // Cells of the vectorised path (interior, away from the x ends).
                    let n = win.node[cell] as usize;
                    let x = n % fluid.geometry().nx;
                    if fluid.inner_mask()[n] && x >= 1 && x + 1 < fluid.geometry().nx {
                        interior += 1;
                    }
                    for c in 0..3 {
                        assert!(
                            (v[c] - e[c]).abs() < 1e-15,
                            "window {pattern:?} {duct:?} step {step}: {v:?} vs {e:?}"
                        );
                    }
                }
                assert!(checked > 50);
                if duct == Duct::Slit {
                    assert!(
                        interior > 20 && interior < checked,
                        "{interior} of {checked}"
                    );
                }
                for n in 0..fluid.len() {
                    let a = fluid.velocity(n);
                    let b = fast_velocity(&fluid, n);
                    for c in 0..3 {
                        assert!(
                            (a[c] - b[c]).abs() < 1e-15,
                            "{pattern:?} {duct:?} step {step} node {n}: {a:?} vs {b:?}"
                        );
                    }
                }
                fluid.step();
            }
            let m = max_fluid_speed(&fluid);
            let m2 = (0..fluid.len())
                .filter(|&n| !fluid.is_solid(n))
                .map(|n| {
                    let u = fluid.velocity(n);
                    (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt()
                })
                .fold(0.0, f64::max);
            assert!((m - m2).abs() < 1e-15);
        }
    }
    check::<f64>(Pattern::Aa);
    check::<f32>(Pattern::Aa);
    check::<f64>(Pattern::Ab);
}
