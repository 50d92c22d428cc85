//! Forces are the exact negative gradient of the discrete energies; invariances.
#![allow(clippy::needless_range_loop)]
mod common;
use common::*;
use squeeze_membrane::{red_blood_cell, BendingModel, Membrane, StrainLaw, Term, KN_SPHERE_FACTOR};

const MODELS: [BendingModel; 5] = [
    BendingModel::Julicher { c0: 0.0 },
    BendingModel::Julicher { c0: 1.3 },
    BendingModel::JulicherReference,
    BendingModel::KantorNelson {
        factor: KN_SPHERE_FACTOR,
    },
    BendingModel::KantorNelsonReference {
        factor: KN_SPHERE_FACTOR,
    },
];

/// Largest |f + dE/dx (central FD)| over all components, relative to the largest nodal force.
fn fd_error(m: &Membrane, term: Term, x: &[[f64; 3]], h: f64) -> (f64, f64) {
    let n = x.len();
    let mut f = vec![[0.0; 3]; n];
    let e = m.term_forces(term, x, &mut f);
    let e2 = m.term_energy(term, x);
    assert!(
        (e - e2).abs() <= 1e-13 * e.abs().max(1e-300),
        "{term:?}: energy with forces {e} != energy alone {e2}"
    );
    let mut xp = x.to_vec();
    let mut err: f64 = 0.0;
    for v in 0..n {
        for d in 0..3 {
            let x0 = xp[v][d];
            xp[v][d] = x0 + h;
            let ep = m.term_energy(term, &xp);
            xp[v][d] = x0 - h;
            let em = m.term_energy(term, &xp);
            xp[v][d] = x0;
            let g = (ep - em) / (2.0 * h);
            err = err.max((f[v][d] + g).abs());
        }
    }
    let fmax = max_norm(&f);
    (err / fmax, fmax)
}

#[test]
fn every_term_is_minus_fd_gradient() {
    for law in [StrainLaw::Skalak, StrainLaw::NeoHookean] {
        for (mi, bending) in MODELS.iter().enumerate() {
            let (mesh, m) = sphere_membrane(3, all_moduli(law, *bending));
            for seed in 1..=2u64 {
                let x = perturbed(&mesh, 0.15, seed * 7 + mi as u64);
                for term in Term::ALL {
                    if law == StrainLaw::NeoHookean && term != Term::Strain {
                        continue; // other terms do not depend on the law
                    }
                    if mi > 0 && term != Term::Bending {
                        continue;
                    }
                    let (rel, fmax) = fd_error(&m, term, &x, 1e-5);
                    println!("{law:?} {bending:?} {term:?} seed {seed}: rel err {rel:.2e} (max |f| {fmax:.3e})");
                    assert!(fmax > 1e-3, "{term:?}: force too small to test ({fmax})");
                    assert!(
                        rel < 1e-6,
                        "{law:?} {bending:?} {term:?}: FD relative error {rel:e}"
                    );
                }
            }
        }
    }
}

/// The total force (for the Jülicher models one fused evaluation, with the penalties taken
/// from the bending's face normals) equals the sum of the terms evaluated one by one, for
/// every bending model and strain law, with all moduli on and with some switched off.
#[test]
fn total_force_is_sum_of_terms() {
    for law in [StrainLaw::Skalak, StrainLaw::NeoHookean] {
        for bending in MODELS {
            for off in [None, Some(0), Some(1), Some(2)] {
                let mut moduli = all_moduli(law, bending);
                match off {
                    Some(0) => (moduli.kappa_s, moduli.kappa_alpha) = (0.0, 0.0),
                    Some(1) => (moduli.kappa_a, moduli.kappa_a_local) = (0.0, 0.0),
                    Some(2) => moduli.kappa_v = 0.0,
                    _ => {}
                }
                let what = format!("{law:?} {bending:?} off {off:?}");
                let (mesh, m) = sphere_membrane(3, moduli);
                let x = perturbed(&mesh, 0.1, 99);
                total_equals_terms(&m, &x, &what);
            }
        }
    }
}

fn total_equals_terms(m: &Membrane, x: &[[f64; 3]], what: &str) {
    let n = x.len();
    let mut total = vec![[0.0; 3]; n];
    let e = m.forces(x, &mut total);
    let mut sum = vec![[0.0; 3]; n];
    let mut esum = 0.0;
    let mut f = vec![[0.0; 3]; n];
    for term in Term::ALL {
        let et = m.term_forces(term, x, &mut f);
        let ef = match term {
            Term::Strain => e.strain,
            Term::Bending => e.bending,
            Term::Volume => e.volume,
            Term::Area => e.area,
            Term::AreaLocal => e.area_local,
        };
        assert!(
            (ef - et).abs() <= 1e-12 * et.abs(),
            "{what} {term:?}: energy {ef} in the total, {et} alone"
        );
        esum += et;
        for v in 0..n {
            for d in 0..3 {
                sum[v][d] += f[v][d];
            }
        }
    }
    assert!((e.total - esum).abs() <= 1e-12 * esum, "{what}");
    // add_forces accumulates on top of what is in the buffer.
    let mut acc = vec![[1.0, -2.0, 0.5]; n];
    let e2 = m.add_forces(x, &mut acc);
    assert_eq!(e2, e);
    for v in 0..n {
        let want = [total[v][0] + 1.0, total[v][1] - 2.0, total[v][2] + 0.5];
        for d in 0..3 {
            assert!((acc[v][d] - want[d]).abs() <= 1e-14 * (1.0 + want[d].abs()));
        }
    }
    let fmax = max_norm(&total);
    for v in 0..n {
        for d in 0..3 {
            assert!(
                (total[v][d] - sum[v][d]).abs() <= 1e-12 * fmax,
                "{what}: vertex {v} component {d}: {} in the total, {} summed",
                total[v][d],
                sum[v][d]
            );
        }
    }
    assert!((e.mesh_area - m.area(x)).abs() < 1e-12 * e.mesh_area);
    assert!((e.mesh_volume - m.volume(x)).abs() < 1e-12 * e.mesh_volume);
    let all = m.energies(x);
    assert!((all.total - e.total).abs() <= 1e-12 * e.total, "{what}");
}

/// The total force is minus the finite-difference gradient of the total energy (the fused
/// evaluation checked on its own, not only against the terms).
#[test]
fn total_force_is_minus_fd_gradient_of_total_energy() {
    for bending in [MODELS[0], MODELS[1], MODELS[2]] {
        let (mesh, m) = sphere_membrane(3, all_moduli(StrainLaw::Skalak, bending));
        let x = perturbed(&mesh, 0.15, 3);
        let mut f = vec![[0.0; 3]; x.len()];
        let e = m.forces(&x, &mut f);
        assert!(e.strain > 0.0 && e.bending > 0.0 && e.volume > 0.0 && e.area > 0.0);
        assert!(e.area_local > 0.0);
        let h = 1e-5;
        let mut xp = x.clone();
        let mut err: f64 = 0.0;
        for v in 0..x.len() {
            for d in 0..3 {
                let x0 = xp[v][d];
                xp[v][d] = x0 + h;
                let ep = m.energies(&xp).total;
                xp[v][d] = x0 - h;
                let em = m.energies(&xp).total;
                xp[v][d] = x0;
                err = err.max((f[v][d] + (ep - em) / (2.0 * h)).abs());
            }
        }
        let rel = err / max_norm(&f);
        assert!(rel < 1e-6, "{bending:?}: FD relative error {rel:e}");
    }
}

#[test]
fn forces_vanish_in_reference_state() {
    for law in [StrainLaw::Skalak, StrainLaw::NeoHookean] {
        for bending in [MODELS[2], MODELS[4]] {
            let (mesh, m) = sphere_membrane(4, all_moduli(law, bending));
            let x = mesh.vertices.clone();
            let mut f = vec![[0.0; 3]; x.len()];
            let e = m.forces(&x, &mut f);
            let fmax = max_norm(&f);
            // Force scale of a unit deformation: kappa * edge length ~ 0.2.
            assert!(
                fmax < 1e-12,
                "{law:?} {bending:?}: reference force {fmax:e}"
            );
            assert!(
                e.total.abs() < 1e-12,
                "{law:?} {bending:?}: reference energy {}",
                e.total
            );
        }
    }
}

#[test]
fn total_force_and_torque_vanish_for_every_term() {
    for bending in MODELS {
        let (mesh, m) = sphere_membrane(4, all_moduli(StrainLaw::Skalak, bending));
        let x = perturbed(&mesh, 0.15, 5);
        let mut f = vec![[0.0; 3]; x.len()];
        for term in Term::ALL {
            m.term_forces(term, &x, &mut f);
            let (mut fs, mut ts) = ([0.0; 3], [0.0; 3]);
            let mut scale_f = 0.0;
            let mut scale_t = 0.0;
            for (p, g) in x.iter().zip(&f) {
                let t = [
                    p[1] * g[2] - p[2] * g[1],
                    p[2] * g[0] - p[0] * g[2],
                    p[0] * g[1] - p[1] * g[0],
                ];
                for d in 0..3 {
                    fs[d] += g[d];
                    ts[d] += t[d];
                }
                let gn = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
                scale_f += gn;
                scale_t += gn * (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            }
            let rf = fs.iter().map(|v| v.abs()).fold(0.0, f64::max) / scale_f;
            let rt = ts.iter().map(|v| v.abs()).fold(0.0, f64::max) / scale_t;
            assert!(scale_f > 1e-6, "{term:?} has no force");
            assert!(rf < 1e-13, "{bending:?} {term:?}: net force {rf:e}");
            assert!(rt < 1e-13, "{bending:?} {term:?}: net torque {rt:e}");
        }
    }
}

#[test]
fn energy_invariant_under_rigid_motion() {
    let (mesh, m) = sphere_membrane(3, all_moduli(StrainLaw::Skalak, MODELS[1]));
    let x = perturbed(&mesh, 0.1, 3);
    let (c, s) = (0.6f64.cos(), 0.6f64.sin());
    let y: Vec<[f64; 3]> = x
        .iter()
        .map(|p| {
            [
                c * p[0] - s * p[1] + 3.0,
                s * p[0] + c * p[1] - 1.0,
                p[2] + 0.5,
            ]
        })
        .collect();
    let (a, b) = (m.energies(&x), m.energies(&y));
    for (u, v) in [
        (a.strain, b.strain),
        (a.bending, b.bending),
        (a.volume, b.volume),
        (a.area, b.area),
        (a.area_local, b.area_local),
    ] {
        assert!((u - v).abs() <= 1e-11 * u.abs(), "{u} vs {v}");
    }
}

#[test]
fn membrane_is_send_sync_and_threads_agree() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<Membrane>();
    let (mesh, m) = sphere_membrane(8, all_moduli(StrainLaw::Skalak, MODELS[0]));
    let x = perturbed(&mesh, 0.1, 11);
    let mut f0 = vec![[0.0; 3]; x.len()];
    let e0 = m.forces(&x, &mut f0);
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| {
                let mut f = vec![[0.0; 3]; x.len()];
                let e = m.forces(&x, &mut f);
                assert_eq!(e, e0);
                assert_eq!(f, f0);
            });
        }
    });
}

#[test]
fn fd_gradient_on_the_biconcave_cell() {
    // Non-convex reference (negative dihedral angles in the dimple), strongly non-uniform faces.
    let mesh = red_blood_cell(3, 3.91);
    for bending in MODELS {
        let m = Membrane::new(&mesh, all_moduli(StrainLaw::Skalak, bending)).unwrap();
        let x = perturbed(&mesh, 0.1, 21);
        for term in Term::ALL {
            let (rel, fmax) = fd_error(&m, term, &x, 1e-6);
            assert!(fmax > 1e-4, "{term:?}: force too small to test ({fmax})");
            assert!(
                rel < 1e-6,
                "RBC {bending:?} {term:?}: FD relative error {rel:e}"
            );
        }
        // Reference state of the reference variants is force free.
        if matches!(
            bending,
            BendingModel::JulicherReference | BendingModel::KantorNelsonReference { .. }
        ) {
            let mut f = vec![[0.0; 3]; mesh.vertices.len()];
            m.forces(&mesh.vertices, &mut f);
            assert!(max_norm(&f) < 1e-12, "{bending:?}: {}", max_norm(&f));
        }
    }
}

/// Force evaluations nested on one thread (a pool thread that waits inside one evaluation's
/// `rayon::join` picks up another caller's evaluation, as when two runs share the pool) give the
/// same forces as an evaluation alone, and do not trip over the thread's scratch workspace.
#[test]
fn nested_evaluations_on_a_shared_pool_agree() {
    let (mesh, m) = sphere_membrane(8, all_moduli(StrainLaw::Skalak, MODELS[0]));
    let x = perturbed(&mesh, 0.05, 5);
    let mut alone = vec![[0.0; 3]; x.len()];
    m.forces(&x, &mut alone);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    // Three callers outside the pool, each handing it evaluations one after another.
    std::thread::scope(|s| {
        for _ in 0..3 {
            s.spawn(|| {
                let mut f = vec![[0.0; 3]; x.len()];
                for _ in 0..200 {
                    pool.install(|| m.forces(&x, &mut f));
                    assert!(f == alone, "an evaluation on the shared pool differs");
                }
            });
        }
    });
}
