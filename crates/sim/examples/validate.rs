//! Documented validation runs of the coupling (too long for the test suite); see docs/simulation.md.
//!
//! cargo run --release -p squeeze-sim --example validate -- bench
//! cargo run --release -p squeeze-sim --example validate -- drag [R] [L]
//! cargo run --release -p squeeze-sim --example validate -- shear [Ca] [R]

use squeeze_lattice::Duct;
use squeeze_sim::bench::coupled_overhead;
use squeeze_sim::validation;

fn arg(k: usize, default: f64) -> f64 {
    std::env::args()
        .nth(k)
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let what = std::env::args().nth(1).unwrap_or_default();
    match what.as_str() {
        "bench" => {
            let (geom, fluid, mut c) = squeeze_sim::bench::paper_case(arg(2, 8.0));
            c.faces = arg(3, 1280.0) as usize;
            let o = coupled_overhead(
                &geom,
                &fluid,
                &c,
                arg(4, 20.0) as u64,
                arg(5, 10.0) as usize,
            )
            .expect("bench");
            println!("{}", serde_json::to_string_pretty(&o).unwrap());
        }
        "profile" => {
            use squeeze_sim::ib::Window;
            use std::time::Instant;
            let (geom, fluid, c) = squeeze_sim::bench::paper_case(8.0);
            let geom = geom.resolve().unwrap();
            let mut sim = squeeze_sim::Coupled::new(&geom, &fluid, &c).unwrap();
            for _ in 0..4 {
                sim.step().unwrap();
            }
            let k = c.kernel;
            let mut w = Window::default();
            let mut t = [0.0f64; 9];
            let n = 50;
            for _ in 0..n {
                let cap = &mut sim.capsule;
                let s = Instant::now();
                cap.membrane.forces(&cap.x, &mut cap.f);
                t[0] += s.elapsed().as_secs_f64();
                let s = Instant::now();
                w.fit(k, &cap.x, sim.fluid.geometry(), sim.fluid.solid_mask());
                t[1] += s.elapsed().as_secs_f64();
                let s = Instant::now();
                w.spread(k, &cap.x, &cap.f);
                t[2] += s.elapsed().as_secs_f64();
                let s = Instant::now();
                w.add_to(&mut sim.fluid);
                w.clear_in(&mut sim.fluid);
                t[3] += s.elapsed().as_secs_f64();
                let s = Instant::now();
                sim.fluid.step();
                t[4] += s.elapsed().as_secs_f64();
                let s = Instant::now();
                w.sample_velocity(&sim.fluid);
                t[5] += s.elapsed().as_secs_f64();
                if sim.fluid.time() % 2 == 1 {
                    t[8] += s.elapsed().as_secs_f64();
                }
                let s = Instant::now();
                w.sample_velocity(&sim.fluid);
                t[7] += s.elapsed().as_secs_f64();
                let s = Instant::now();
                w.interpolate(k, &cap.x, &mut cap.u);
                t[6] += s.elapsed().as_secs_f64();
            }
            let names = [
                "forces",
                "fit",
                "spread",
                "add+clear",
                "fluid step",
                "sample velocity",
                "interpolate",
                "sample again",
                "sample (gather)",
            ];
            println!(
                "window {:?} = {} cells, {} covered",
                w.dims,
                w.len(),
                w.covered()
            );
            for (a, b) in names.iter().zip(t) {
                println!("{a:>16}: {:.3} ms", b / n as f64 * 1e3);
            }
        }
        "drag" => {
            let r = validation::stokes_drag(
                arg(2, 6.0),
                arg(3, 48.0) as usize,
                arg(4, 4000.0) as u64,
                match std::env::args().nth(5).as_deref() {
                    Some("peskin3") => squeeze_sim::ib::Kernel::Peskin3,
                    Some("linear") => squeeze_sim::ib::Kernel::Linear,
                    _ => squeeze_sim::ib::Kernel::Peskin4,
                },
            )
            .expect("drag");
            println!("{}", serde_json::to_string_pretty(&r).unwrap());
        }
        "shear" => {
            let r = validation::taylor_shear(arg(2, 0.05), arg(3, 6.0), 30000).expect("shear");
            println!("{}", serde_json::to_string_pretty(&r).unwrap());
        }
        _ => {
            let _ = Duct::Periodic;
            eprintln!("usage: validate bench [R faces] | drag [R L] | shear [Ca R]");
            std::process::exit(2);
        }
    }
}
