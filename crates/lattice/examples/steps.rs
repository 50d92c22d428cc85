//! Times even and odd AA steps separately (a kernel diagnostic; the benchmark proper is
//! `squeeze bench lattice`).
//!
//! `cargo run --release -p squeeze-lattice --example steps -- [f64|f32] [NXxNYxNZ] [GEOMETRY]
//! [LAYOUT]` with GEOMETRY `periodic` (default), `duct`, `constriction` (the paper's neck,
//! interpolated walls) or `staircase` (the same neck with halfway bounce-back), LAYOUT `auto`
//! (default), `dense` or `compact`.
use squeeze_lattice::bench::bench_lattice;
use squeeze_lattice::{Duct, GeometryConfig, Lattice, Layout, Pattern, Real, Walls};
use std::time::Instant;

fn go<T: Real>(nx: usize, ny: usize, nz: usize, geometry: &str, layout: Layout) {
    let mut cfg = match geometry {
        "duct" => GeometryConfig::plain(nx, ny, nz, Duct::Square),
        "constriction" | "staircase" => {
            let l = ((100.0 * nx as f64 / 208.0).round() as usize).max(1);
            GeometryConfig::constriction(nx, ny, nz, 5.5 * ny.min(nz) as f64 / 52.0, l)
        }
        _ => GeometryConfig::plain(nx, ny, nz, Duct::Periodic),
    };
    if geometry == "staircase" {
        cfg.walls = Some(Walls::Staircase);
    }
    let geom = cfg.resolve().expect("a valid geometry");
    let mut lat: Lattice<T> = bench_lattice(&geom, Pattern::Aa, layout);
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
        v[v.len() / 2]
    };
    let (e, o) = (median(&mut even), median(&mut odd));
    let n = lat.n_fluid() as f64;
    println!(
        "{nx}x{ny}x{nz} {geometry} ({} layout) {}: even steps {:.0} MLUPS ({:.2} ms), odd steps {:.0} MLUPS ({:.2} ms) (medians of 60), fluid nodes {}, edge nodes {}, curved links {}",
        if lat.node_map().is_compact() {
            "compact"
        } else {
            "dense"
        },
        std::any::type_name::<T>(),
        n / e / 1e6,
        e * 1e3,
        n / o / 1e6,
        o * 1e3,
        lat.n_fluid(),
        lat.n_edge(),
        lat.n_curved_links()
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
    let geometry = args.get(3).map(String::as_str).unwrap_or("periodic");
    let layout = match args.get(4).map(String::as_str).unwrap_or("auto") {
        "dense" => Layout::Dense,
        "compact" => Layout::Compact,
        _ => Layout::Auto,
    };
    match args.get(1).map(String::as_str).unwrap_or("f64") {
        "f32" => go::<f32>(x, y, z, geometry, layout),
        _ => go::<f64>(x, y, z, geometry, layout),
    }
}
