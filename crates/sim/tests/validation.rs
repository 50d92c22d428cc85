//! The coupling against laws that need whole runs.

use squeeze_sim::config::min_volume_control_time;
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
        // The penalty alone (the control off): the compression and the leak it measures.
        c.volume_control_time = Some(0.0);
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

/// The volume control (`container.volume_control_time` T) against its law. In the balance
/// above, the control's pressure `p` adds to the interior's push: the share kept is
/// `h (1 + p / (c_s^2 delta_start))` with h the compression's share, and `p` falls by
/// `kappa_V delta / T` a step, so the inflation decays at the rate `kappa_V h / (c_s^2 T)`
/// besides the leak's (measured without the control on the same run). Stable from the shortest
/// T allowed (`min_volume_control_time`) at tau 0.6 to 2.
#[test]
fn the_volume_control_returns_an_inflated_capsule_to_v0_at_its_rate() {
    let at = |t: f64, tau: f64, steps: u64| {
        let mut c = ContainerConfig::with_radius(4.0);
        c.faces = 320;
        c.volume_control_time = Some(t);
        inflated_capsule_at_rest(&c, tau, 20, 1.01, steps).unwrap()
    };
    let t = 200.0;
    let (with, without) = (at(t, 1.0, 1200), at(0.0, 1.0, 1200));
    let predicted = with.held_by_compression / (t / 3.0) + without.leak_rate;
    // The control's decay, from the first sample (the compression done) to the eighth (kept
    // about a fifth of that): later the interior's excess mass, which leaks out at the leak's
    // slower rate, holds the volume a little below V0 for a while (about 2 % of the
    // inflation).
    let ((k0, a), (k1, b)) = (with.history[0], with.history[7]);
    let rate = (a / b).ln() / (k1 - k0) as f64;
    println!(
        "T {t}: rate {rate:.4e} per step, predicted {predicted:.4e} (leak alone {:.4e}); kept {:?}",
        without.leak_rate, &with.history
    );
    assert!(
        (rate / predicted - 1.0).abs() < 0.05,
        "rate {rate:.4e} against {predicted:.4e}"
    );
    let undershoot = with.history.iter().fold(0.0f64, |m, &(_, k)| m.min(k));
    assert!(undershoot > -0.05, "{undershoot}");
    for tau in [0.6, 1.0, 2.0] {
        let t_min = min_volume_control_time(4.0, tau);
        let r = at(t_min, tau, 1500);
        let worst = r.history.iter().fold(0.0f64, |a, &(_, k)| a.max(k.abs()));
        let last = r.history.last().unwrap().1;
        println!("T {t_min:.2}, tau {tau}: largest share kept {worst:.3e}, at the end {last:.3e}");
        assert!(
            worst < 0.5 && last.abs() < 0.05,
            "tau {tau}: {:?}",
            r.history
        );
    }
}
