//! The coupling against laws that need whole runs.

use squeeze_sim::validation::inflated_capsule_at_rest;
use squeeze_sim::ContainerConfig;

/// An inflated capsule at rest loses volume in two ways, each by its own law. Within a few
/// hundred steps its interior is compressed until the weakly compressible lattice fluid
/// balances the membrane: the capsule keeps about the share of its inflation that the balance
/// predicts (`held_by_compression`, about a quarter with the paper's kappa_V = 1), not all of
/// it (an incompressible interior) and not none. Then fluid leaks through the immersed boundary
/// driven by the pressure jump, a permeability of the smoothed coupling: the leak rate is
/// inversely proportional to the viscosity (a Darcy-like flux, Δp / mu) and the same for a
/// mesh four times finer (the permeability is the lattice's, not gaps between the nodes).
#[test]
fn an_inflated_capsule_is_compressed_then_leaks_by_its_permeability() {
    let run = |faces: usize, tau: f64| {
        let mut c = ContainerConfig::with_radius(4.0);
        c.faces = faces;
        let r = inflated_capsule_at_rest(&c, tau, 20, 1.01, 6000).unwrap();
        let mu = (tau - 0.5) / 3.0;
        println!(
            "{faces} faces, tau {tau}: held by compression {:.3}, kept {:?}, leak rate {:.3e} \
             per step, rate x mu {:.3e}",
            r.held_by_compression,
            &r.history[..4],
            r.leak_rate,
            r.leak_rate * mu
        );
        (r, mu)
    };
    let (thin, mu_thin) = run(320, 0.8);
    let (thick, mu_thick) = run(320, 1.5);
    let (fine, _) = run(1280, 0.8);
    for r in [&thin, &thick, &fine] {
        let h = r.held_by_compression;
        assert!(h > 0.15 && h < 0.35, "held by compression {h}");
        // After the fast compression (the first sample, 300 steps in) the capsule holds near
        // the balance's share, slowed by the leak that has begun.
        let first = r.history[0].1;
        assert!(first > 0.9 * h && first < 1.5 * h, "{first} against {h}");
        // Then it keeps leaking towards V0.
        assert!(r.leak_rate > 0.0 && r.end < r.start);
    }
    let darcy = (thin.leak_rate * mu_thin) / (thick.leak_rate * mu_thick);
    assert!((darcy - 1.0).abs() < 0.05, "rate x mu differs by {darcy}");
    let mesh = fine.leak_rate / thin.leak_rate;
    assert!(
        (mesh - 1.0).abs() < 0.03,
        "rate with 1280 faces / 320: {mesh}"
    );
}
