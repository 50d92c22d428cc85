//! Times even and odd AA steps separately on a periodic box (a kernel diagnostic; the benchmark
//! proper is `squeeze bench lattice`).
//!
//! `cargo run --release -p squeeze-lattice --example steps -- [f64|f32] [NXxNYxNZ]`
use squeeze_lattice::bench::bench_lattice;
use squeeze_lattice::{Duct, GeometryConfig, Lattice, Pattern, Real};
use std::time::Instant;

fn go<T: Real>(nx: usize, ny: usize, nz: usize) {
    let geom = GeometryConfig::plain(nx, ny, nz, Duct::Periodic)
        .resolve()
        .expect("a valid box");
    let mut lat: Lattice<T> = bench_lattice(&geom, Pattern::Aa);
    lat.run(4);
    let (mut even, mut odd) = (Vec::new(), Vec::new());
    for _ in 0..60 {
        for times in [&mut even, &mut odd] {
            let t = Instant::now();
            lat.step();
            times.push(t.elapsed().as_secs_f64());
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        lat.n_fluid() as f64 / v[v.len() / 2] / 1e6
    };
    let (e, o) = (median(&mut even), median(&mut odd));
    println!(
        "{nx}x{ny}x{nz} {}: even steps {e:.0} MLUPS, odd steps {o:.0} MLUPS (medians of 60), edge nodes {}",
        std::any::type_name::<T>(),
        lat.n_edge()
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let size: Vec<usize> = args
        .get(2)
        .map(|s| s.split('x').filter_map(|v| v.parse().ok()).collect())
        .unwrap_or_else(|| vec![208, 52, 52]);
    let [x, y, z] = size[..] else {
        eprintln!("size must be NXxNYxNZ");
        std::process::exit(2);
    };
    match args.get(1).map(String::as_str).unwrap_or("f64") {
        "f32" => go::<f32>(x, y, z),
        _ => go::<f64>(x, y, z),
    }
}
