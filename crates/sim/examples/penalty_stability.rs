//! Whether the volume penalty of a capsule at rest is stable: the capsule of radius R0 in a
//! periodic box of side 4 R0 + 4, its mesh inflated by 0.05 % at the start, is run for 2000
//! steps with the given kappa_V and tau (default 1).
//!
//! `cargo run --release -p squeeze-sim --example penalty_stability -- R0 FACES KAPPA_V [TAU]`

use squeeze_sim::validation::inflated_capsule_at_rest;
use squeeze_sim::ContainerConfig;

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("R0 FACES KAPPA_V, numbers"))
        .collect();
    let (r0, faces, kappa_v, tau) = match args[..] {
        [r, f, k] => (r, f, k, 1.0),
        [r, f, k, t] => (r, f, k, t),
        _ => {
            eprintln!("usage: penalty_stability R0 FACES KAPPA_V [TAU]");
            std::process::exit(2);
        }
    };
    let mut c = ContainerConfig::with_radius(r0);
    c.faces = faces as usize;
    c.kappa_v = kappa_v;
    // The penalty's own stability: the volume control off.
    c.volume_control_time = Some(0.0);
    let l = (4.0 * r0).ceil() as usize + 4;
    match inflated_capsule_at_rest(&c, tau, l, 1.0005, 2000) {
        Ok(r) => println!(
            "R0 {r0}, {faces} faces, kappa_V {kappa_v}, tau {tau}: stable for 2000 steps (volume {:.4} of the start)",
            r.end / r.start
        ),
        Err(e) => println!("R0 {r0}, {faces} faces, kappa_V {kappa_v}, tau {tau}: {e}"),
    }
}
