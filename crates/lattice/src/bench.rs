//! Speed measurement: fluid-node updates per second and a STREAM-style triad in the same process.
//!
//! Not a test: numbers depend on the machine and its load. Compare ratios measured alternately
//! in one process (`squeeze bench lattice`).

use std::time::Instant;

use rayon::prelude::*;

use crate::geometry::Geometry;
use crate::lattice::{Collision, Lattice, Pattern};
use crate::layout::Layout;
use crate::real::Real;

/// One timed run of the lattice.
#[derive(Clone, Debug, serde::Serialize)]
pub struct KernelSample {
    /// Million fluid-node updates per second.
    pub mlups: f64,
    /// Bytes moved per fluid-node update for the pattern and precision.
    pub bytes_per_update: usize,
    /// Implied memory traffic, GB/s.
    pub gbs: f64,
}

/// Times `steps` steps (an even number, so AA runs whole cycles) after a warm-up pair.
pub fn time_lattice<T: Real>(lat: &mut Lattice<T>, steps: u64) -> KernelSample {
    let steps = steps.max(2) / 2 * 2;
    lat.run(2);
    let t = Instant::now();
    lat.run(steps);
    let s = t.elapsed().as_secs_f64();
    let updates = lat.n_fluid() as f64 * steps as f64;
    let bytes = lat.pattern().values_per_update() * T::BYTES;
    KernelSample {
        mlups: updates / s / 1e6,
        bytes_per_update: bytes,
        gbs: updates * bytes as f64 / s / 1e9,
    }
}

/// A lattice for benchmarking (TRT, tau = 0.8, small body force).
pub fn bench_lattice<T: Real>(geom: &Geometry, pattern: Pattern, layout: Layout) -> Lattice<T> {
    Lattice::with_layout(
        geom,
        0.8,
        Collision::Trt { lambda: 3.0 / 16.0 },
        [1e-6, 0.0, 0.0],
        pattern,
        layout,
    )
}

/// STREAM triad a = b + s c on f64 arrays far larger than the caches, parallel over the current
/// rayon pool. Returns GB/s counted the STREAM way (24 bytes per element: no write-allocate).
pub struct Triad {
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
}

impl Triad {
    pub fn new(elements: usize) -> Self {
        let mut t = Triad {
            a: vec![0.0; elements],
            b: vec![1.0; elements],
            c: vec![2.0; elements],
        };
        t.run();
        t
    }

    pub fn run(&mut self) -> f64 {
        let s = 0.5;
        let chunk = 1 << 16;
        let t = Instant::now();
        self.a
            .par_chunks_mut(chunk)
            .zip(self.b.par_chunks(chunk))
            .zip(self.c.par_chunks(chunk))
            .for_each(|((a, b), c)| {
                for i in 0..a.len() {
                    a[i] = b[i] + s * c[i];
                }
            });
        let secs = t.elapsed().as_secs_f64();
        std::hint::black_box(&self.a);
        24.0 * self.a.len() as f64 / secs / 1e9
    }
}
