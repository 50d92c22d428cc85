//! Micro-timings of the coupling phases on the paper domain, 1 and 2 threads; `validate -- bench`
//! times whole steps.
//!
//! cargo run --release -p squeeze-sim --example phases          # warm caches
//! cargo run --release -p squeeze-sim --example phases -- cold  # a fluid step before the sampling,
//!                                                               # as in a coupled step
//! cargo run --release -p squeeze-sim --example phases -- inside
//! cargo run --release -p squeeze-sim --example phases -- steps 500  # coupled steps only (for perf)

use squeeze_sim::coupling::Window;

use std::time::Instant;
fn main() {
    let mode = std::env::args().nth(1).unwrap_or_default();
    if mode == "inside" {
        return fluid_inside();
    }
    if mode == "steps" {
        let n = std::env::args()
            .nth(2)
            .and_then(|s| s.parse().ok())
            .unwrap_or(500);
        let (geom, fluid, c) = squeeze_sim::bench::paper_case(8.0);
        let geom = geom.resolve().unwrap();
        let mut sim = squeeze_sim::Coupled::<f64>::new(&geom, &fluid, &c).unwrap();
        let s = Instant::now();
        rayon::scope(|_| {
            for _ in 0..n {
                sim.step_unobserved().unwrap();
            }
        });
        let per = s.elapsed().as_secs_f64() / n as f64;
        println!("{n} coupled steps: {:.3} ms per step", per * 1e3);
        println!("{:?}", sim.times.per_step());
        return;
    }
    let cold = mode == "cold";
    let (geom, fluid, c) = squeeze_sim::bench::paper_case(8.0);
    let geom = geom.resolve().unwrap();
    let mut sim = squeeze_sim::Coupled::<f64>::new(&geom, &fluid, &c).unwrap();
    for _ in 0..3 {
        sim.step().unwrap();
    }
    let k = c.kernel;
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut w = Window::default();
            let mut t = [0.0f64; 8];
            let n = 200;
            let cap = &mut sim.capsule;
            for _ in 0..n {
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
                t[3] += s.elapsed().as_secs_f64();
                let s = Instant::now();
                w.clear_in(&mut sim.fluid);
                t[4] += s.elapsed().as_secs_f64();
                if cold {
                    let s = Instant::now();
                    sim.fluid.step();
                    t[7] += s.elapsed().as_secs_f64();
                }
                let s = Instant::now();
                w.sample_velocity(&sim.fluid);
                t[5] += s.elapsed().as_secs_f64();
                let s = Instant::now();
                w.interpolate(k, &cap.x, &mut cap.u);
                t[6] += s.elapsed().as_secs_f64();
            }
            let names = [
                "forces", "fit", "spread", "add", "clear", "sample", "interp", "fluid",
            ];
            let line: Vec<String> = names
                .iter()
                .zip(t)
                .map(|(a, b)| format!("{a} {:.3}", b / n as f64 * 1e3))
                .collect();
            println!("{threads} threads (ms): {}", line.join(", "));
        });
    }
}

/// Bare fluid steps against the coupled run's own fluid steps (its force field in place) and
/// whole coupled steps, interleaved by AA cycle; medians.
fn fluid_inside() {
    use squeeze_lattice::Fluid;
    let (geom, fluid, c) = squeeze_sim::bench::paper_case(8.0);
    let geom = geom.resolve().unwrap();
    let mut sim = squeeze_sim::Coupled::<f64>::new(&geom, &fluid, &c).unwrap();
    let mut bare = Fluid::from_config(&geom, &fluid).unwrap();
    for _ in 0..4 {
        sim.step().unwrap();
    }
    bare.run(4);
    let mut t = [Vec::new(), Vec::new(), Vec::new()];
    for _ in 0..60 {
        let s = Instant::now();
        bare.run(2);
        t[0].push(s.elapsed().as_secs_f64() / 2.0);
        let s = Instant::now();
        sim.fluid.run(2);
        t[1].push(s.elapsed().as_secs_f64() / 2.0);
        let s = Instant::now();
        sim.step().unwrap();
        sim.step().unwrap();
        t[2].push(s.elapsed().as_secs_f64() / 2.0);
    }
    for v in t.iter_mut() {
        v.sort_by(f64::total_cmp);
    }
    println!(
        "medians: bare {:.3} ms, coupled run's fluid alone {:.3} ms, coupled step {:.3} ms",
        t[0][30] * 1e3,
        t[1][30] * 1e3,
        t[2][30] * 1e3
    );
}
