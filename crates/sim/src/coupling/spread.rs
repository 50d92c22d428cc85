//! Spreading: the nodal forces summed onto the window's cells in vertex order, in parallel over
//! slabs of z planes, and added to the lattice's force field by the thread that summed them (or
//! summed straight into an f64 field).

use rayon::prelude::*;
use squeeze_lattice::{ForcedSpan, Geometry, Lattice, Real};

#[cfg(target_arch = "x86_64")]
use super::avx;
use super::field::{DirectSink, RowSink};
use super::kernel::{Kernel, Stencil};
use super::window::{covered_range, Window, SOLID};

/// Spreading works in slabs of this many z planes of the window, one task each.
pub(super) const SLAB: usize = 2;

/// What spreading one slab of `slab` z planes needs of the window.
#[derive(Clone, Copy)]
pub(super) struct SlabCtx<'a> {
    pub(super) node: &'a [u32],
    pub(super) origin: [i64; 3],
    pub(super) d0: usize,
    pub(super) plane: usize,
    pub(super) slab: usize,
    pub(super) any_solid: bool,
    /// The points whose stencils reach slab k: `points[starts[k]..starts[k + 1]]`, in vertex
    /// order.
    pub(super) points: &'a [u32],
    pub(super) starts: &'a [usize],
}

/// The points' stencils (with wall normalisation and position) and their forces.
pub(super) type Points<'a> = (&'a [(Stencil, f64, [f64; 3])], &'a [[f64; 3]]);

impl SlabCtx<'_> {
    /// Zeroes slab `k` (`slab` planes, `chunk` its cells) and sums into it the share of every
    /// point's force that lands there, in vertex order.
    #[inline(always)]
    pub(super) fn accumulate(
        &self,
        k: usize,
        chunk: &mut [[f64; 3]],
        (stencils, forces): Points<'_>,
    ) {
        let (origin, d0, plane, slab) = (self.origin, self.d0, self.plane, self.slab);
        chunk.iter_mut().for_each(|f| *f = [0.0; 3]);
        let (z_lo, z_hi) = ((k * slab) as i64, ((k + 1) * slab) as i64);
        let first = k * slab * plane;
        for &v in &self.points[self.starts[k]..self.starts[k + 1]] {
            let ((s, norm, _), f) = (&stencils[v as usize], &forces[v as usize]);
            let z0 = s.base[2] - origin[2];
            // The x weights (renormalised) times the force, once per point: each tap of a row
            // is then wbc * fa, twelve contiguous values for a whole row of the 4-point stencil.
            let fa: [f64; 12] = std::array::from_fn(|j| (s.w[0][j / 3] * norm) * f[j % 3]);
            // (Wrapping: a point whose stencil reaches below the window has z0 < 0; its planes
            // outside the slab are skipped below, those inside come out right.)
            let base = ((s.base[0] - origin[0]) as usize + d0 * (s.base[1] - origin[1]) as usize)
                .wrapping_add(plane.wrapping_mul(z0 as usize));
            for c in 0..s.n {
                let zc = z0 + c as i64;
                if zc < z_lo || zc >= z_hi {
                    continue;
                }
                for b in 0..s.n {
                    let wbc = s.w[1][b] * s.w[2][c];
                    let row = base.wrapping_add(b * d0 + c * plane);
                    let g = &mut chunk[row - first..row - first + s.n];
                    if self.any_solid {
                        for (a, g) in g.iter_mut().enumerate() {
                            if self.node[row + a] != SOLID {
                                for k in 0..3 {
                                    g[k] += wbc * fa[3 * a + k];
                                }
                            }
                        }
                    } else if let Ok(g) = <&mut [f64; 12]>::try_from(g.as_flattened_mut()) {
                        // The 4-point kernel's row: a fixed length the compiler unrolls.
                        for (g, fa) in g.iter_mut().zip(&fa) {
                            *g += wbc * fa;
                        }
                    } else {
                        for (g, fa) in g.as_flattened_mut().iter_mut().zip(&fa) {
                            *g += wbc * fa;
                        }
                    }
                }
            }
        }
    }

    /// [`SlabCtx::accumulate`] compiled for AVX2 (no FMA: the same bits).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn accumulate_avx(
        &self,
        k: usize,
        chunk: &mut [[f64; 3]],
        points: Points<'_>,
    ) {
        let four = points.0.first().is_some_and(|(s, _, _)| s.n == 4);
        if four && !self.any_solid {
            return self.accumulate_4_avx(k, chunk, points);
        }
        self.accumulate(k, chunk, points)
    }

    /// Calls `row(cell, wbc)` for each row of the 4-point stencil `s` that lies in slab `k`:
    /// the window cell of the row's first node and the row's weight `w_y[b] w_z[c]`, with c
    /// outer and b inner (the order of every sum over the rows).
    #[inline(always)]
    pub(super) fn rows_4_in_slab(&self, k: usize, s: &Stencil, mut row: impl FnMut(usize, f64)) {
        let (origin, d0, plane, slab) = (self.origin, self.d0, self.plane, self.slab);
        let (z_lo, z_hi) = ((k * slab) as i64, ((k + 1) * slab) as i64);
        let z0 = s.base[2] - origin[2];
        // (Wrapping: a stencil reaching below the window has z0 < 0; its planes outside the
        // slab are skipped, those inside come out right.)
        let base = ((s.base[0] - origin[0]) as usize + d0 * (s.base[1] - origin[1]) as usize)
            .wrapping_add(plane.wrapping_mul(z0 as usize));
        for c in 0..4 {
            let zc = z0 + c as i64;
            if zc < z_lo || zc >= z_hi {
                continue;
            }
            for b in 0..4 {
                row(base.wrapping_add(b * d0 + c * plane), s.w[1][b] * s.w[2][c]);
            }
        }
    }

    /// [`SlabCtx::accumulate`] for 4-point stencils (all of a window's stencils are of one
    /// kernel) without solid cells, in AVX registers: a stencil row's twelve contiguous values
    /// are three registers, `g + wbc * fa` with a separate multiply and add, point after point
    /// as in the scalar loop, so the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn accumulate_4_avx(
        &self,
        k: usize,
        chunk: &mut [[f64; 3]],
        (stencils, forces): Points<'_>,
    ) {
        use squeeze_lattice::simd::{F64x4, Simd};
        chunk.iter_mut().for_each(|f| *f = [0.0; 3]);
        let first = k * self.slab * self.plane;
        for &v in &self.points[self.starts[k]..self.starts[k + 1]] {
            let ((s, norm, _), f) = (&stencils[v as usize], &forces[v as usize]);
            let fa: [f64; 12] = std::array::from_fn(|j| (s.w[0][j / 3] * norm) * f[j % 3]);
            let fa = [0, 4, 8].map(|j| F64x4::load(fa.as_ptr().add(j)));
            self.rows_4_in_slab(k, s, |cell, wbc| {
                let wbc = F64x4::splat(wbc);
                let g = chunk[cell - first..cell - first + 4].as_mut_ptr() as *mut f64;
                for (j, fa) in fa.iter().enumerate() {
                    // SAFETY: the row's four cells lie in `chunk` (sliced above).
                    let p = g.add(4 * j);
                    (F64x4::load(p) + wbc * *fa).store(p);
                }
            });
        }
    }
}

impl Window {
    /// Accumulates the nodal forces into the window's force buffer on fluid cells only (weights
    /// renormalised next to walls). Parallel over slabs of z planes: every cell is summed by one
    /// thread, in vertex order, so the result is bit-identical to a serial sweep for any thread
    /// count.
    pub fn spread(&mut self, kernel: Kernel, points: &[[f64; 3]], forces: &[[f64; 3]]) {
        self.spread_slabs::<f64>(kernel, points, forces, None);
    }

    /// [`Window::spread`] followed by [`Window::add_to`], fused: each z slab's rows are added to
    /// the lattice by the thread that summed them, while they are in its cache (same values as
    /// the two calls in turn). Where the window is wider than a periodic box (two window rows
    /// on one lattice row), or was fitted against another geometry than the lattice's, the rows
    /// are added serially after the spread.
    pub fn spread_to<T: Real>(
        &mut self,
        kernel: Kernel,
        points: &[[f64; 3]],
        forces: &[[f64; 3]],
        l: &mut Lattice<T>,
    ) {
        // The direct path is f64 only (a type test the compiler resolves per precision).
        #[cfg(target_arch = "x86_64")]
        if let Some(l) = (l as &mut dyn std::any::Any).downcast_mut::<Lattice<f64>>() {
            if self.direct_ok(kernel, l.geometry()) && !self.stale(kernel, points) {
                let (nx, stride) = (l.geometry().nx, l.field_stride());
                let (field, forced) = l.force_field_rows_mut();
                return self.spread_direct(kernel, points, forces, field, forced, nx, stride);
            }
        }
        let g = l.geometry();
        let (nx, stride) = (g.nx, l.field_stride());
        let wraps = !self.rows_are_distinct(g);
        let (field, forced) = l.force_field_rows_mut();
        if !wraps {
            let sink = RowSink::new(field, forced, nx, stride);
            self.spread_slabs(kernel, points, forces, Some(sink));
        } else {
            self.spread_slabs::<T>(kernel, points, forces, None);
            self.add_to_field(field, forced, nx, stride);
        }
    }

    /// Whether spreading may add straight into an f64 field of geometry `g`
    /// (`Window::spread_direct`): AVX2 present, 4-point stencils, no solid cell in the window,
    /// distinct lattice rows for distinct window rows, and the window inside one period
    /// along x (so each window row lies on consecutive nodes of one lattice row).
    #[cfg(target_arch = "x86_64")]
    pub(super) fn direct_ok(&self, kernel: Kernel, g: &Geometry) -> bool {
        let nx = g.nx as i64;
        let x0 = self.origin[0];
        avx()
            && kernel.support() == 4
            && !self.any_solid
            && self.rows_are_distinct(g)
            && x0.div_euclid(nx) == (x0 + self.dims[0] as i64 - 1).div_euclid(nx)
    }

    /// [`Window::spread_to`] without the window's force buffer: each slab's task sums its
    /// points' forces straight into the lattice field (zero at those cells, which
    /// `clear_in` guarantees) and grows its rows' spans over their covered ranges: the same
    /// field and spans, bit for bit, without zeroing the buffer and copying it over
    /// (the window's `force` is left as it was). Conditions: `Window::direct_ok`, and the
    /// kept stencils those of `points` (so that every cell written is a covered one, which
    /// the next `clear_in` zeroes again).
    #[cfg(target_arch = "x86_64")]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn spread_direct(
        &mut self,
        kernel: Kernel,
        points: &[[f64; 3]],
        forces: &[[f64; 3]],
        field: &mut [f64],
        forced: &mut [ForcedSpan],
        nx: usize,
        stride: usize,
    ) {
        self.slab_lists(kernel, points, false);
        assert!(
            field.len() >= 3 * stride,
            "force field shorter than three components"
        );
        let sink = DirectSink {
            field: field.as_mut_ptr(),
            len: field.len(),
            rows: forced.len(),
            forced: forced.as_mut_ptr(),
            nx,
            stride,
            _borrow: std::marker::PhantomData,
        };
        let [d0, d1, d2] = self.dims;
        let ctx = self.slab_ctx();
        let (cover, stencils) = (&self.cover, &self.stencils);
        let slab = |k: usize| {
            // The spans: each covered window row's range, on its lattice row.
            for r in k * SLAB * d1..((k + 1) * SLAB).min(d2) * d1 {
                let (lo, hi) = covered_range(cover, r);
                if lo < hi {
                    let n = ctx.node[r * d0 + lo] as usize;
                    let (row, x) = (n / nx, n % nx);
                    assert!(
                        row < sink.rows && x + hi - lo <= nx,
                        "window row off the lattice"
                    );
                    // SAFETY: the lattice rows of distinct window rows are distinct (`direct_ok`),
                    // so no other task touches this span.
                    unsafe { (*sink.forced.add(row)).include(x, x + hi - lo) };
                    // The row's field lines, asked for before the slab's stencils add to them
                    // (they are cold after the sweep): spread 40 -> 37 us per step.
                    sink.prefetch(n, hi - lo);
                }
            }
            // SAFETY: AVX2 was detected (`direct_ok`); the slab's lattice rows are its own.
            unsafe { sink.add_slab_avx(k, &ctx, (stencils, forces)) };
        };
        // The slabs below the split plane on this thread, those above on another (see
        // `Window::split_plane`).
        let (slabs, mid) = (d2.div_ceil(SLAB), self.split_plane() / SLAB);
        rayon::join(
            || (0..mid).into_par_iter().for_each(slab),
            || (mid..slabs).into_par_iter().for_each(slab),
        );
    }

    /// Whether distinct window rows map to distinct rows of a lattice of geometry `g`: the map
    /// was made for `g` and the box does not wrap onto itself across a periodic y or z.
    pub(super) fn rows_are_distinct(&self, g: &Geometry) -> bool {
        let (py, pz) = g.periodic_yz();
        let mapped_here = matches!(&self.map_key, Some((_, _, m)) if m == g);
        mapped_here && !(py && self.dims[1] > g.ny) && !(pz && self.dims[2] > g.nz)
    }

    /// What spreading one slab needs of the window (after `Window::slab_lists`).
    pub(super) fn slab_ctx(&self) -> SlabCtx<'_> {
        let [d0, d1, _] = self.dims;
        SlabCtx {
            node: &self.node,
            origin: self.origin,
            d0,
            plane: d0 * d1,
            slab: SLAB,
            any_solid: self.any_solid,
            points: &self.slab_points,
            starts: &self.slab_starts,
        }
    }

    /// Whether the stencils kept (by the last fit or spread) are not those of `points`.
    pub(super) fn stale(&self, kernel: Kernel, points: &[[f64; 3]]) -> bool {
        points.len() != self.stencils.len()
            || self.kernel != Some(kernel)
            || points
                .par_iter()
                .zip(&self.stencils)
                .any(|(p, (_, _, q))| p != q)
    }

    /// Makes the stencils of `points` if those kept are `stale` and sorts the points by the
    /// slabs of `SLAB` z planes that their stencils reach (`slab_points`, `slab_starts`).
    pub(super) fn slab_lists(&mut self, kernel: Kernel, points: &[[f64; 3]], stale: bool) {
        if !stale && self.slabs_ready {
            return;
        }
        if stale {
            let mut stencils = std::mem::take(&mut self.stencils);
            points
                .par_iter()
                .map(|p| {
                    let s = Stencil::new(kernel, *p);
                    (s, self.fluid_norm(&s), *p)
                })
                .collect_into_vec(&mut stencils);
            self.stencils = stencils;
        }
        let stencils = std::mem::take(&mut self.stencils);
        let d2 = self.dims[2];
        // Which points reach each slab (a counting sort, in vertex order): each slab then
        // visits its own points, not every point's stencil.
        let n_slabs = d2.div_ceil(SLAB);
        let (points, starts) = (&mut self.slab_points, &mut self.slab_starts);
        starts.clear();
        starts.resize(n_slabs + 2, 0);
        let reach = |s: &Stencil| -> (usize, usize) {
            let z0 = s.base[2] - self.origin[2];
            let lo = z0.clamp(0, d2 as i64) as usize;
            let hi = (z0 + s.n as i64).clamp(0, d2 as i64) as usize;
            if lo < hi {
                (lo / SLAB, (hi - 1) / SLAB + 1)
            } else {
                (0, 0)
            }
        };
        for (s, _, _) in &stencils {
            let (a, b) = reach(s);
            for k in a..b {
                starts[k + 2] += 1;
            }
        }
        for k in 2..starts.len() {
            starts[k] += starts[k - 1];
        }
        points.clear();
        points.resize(starts[n_slabs + 1], 0);
        for (v, (s, _, _)) in stencils.iter().enumerate() {
            let (a, b) = reach(s);
            for k in a..b {
                points[starts[k + 1]] = v as u32;
                starts[k + 1] += 1;
            }
        }
        starts.truncate(n_slabs + 1);
        self.stencils = stencils;
        self.slabs_ready = true;
    }

    pub(super) fn spread_slabs<T: Real>(
        &mut self,
        kernel: Kernel,
        points: &[[f64; 3]],
        forces: &[[f64; 3]],
        sink: Option<RowSink<'_, T>>,
    ) {
        self.slab_lists(kernel, points, self.stale(kernel, points));
        let stencils = std::mem::take(&mut self.stencils);
        // (Taken out for the parallel loop, which borrows the rest of the window.)
        let mut force = std::mem::take(&mut self.force);
        let [d0, d1, _] = self.dims;
        let plane = d0 * d1;
        let slabs = self.slab_ctx();
        let node = &self.node;
        let need = &self.need;
        let cover = |r: usize| covered_range(&self.cover, r);
        force
            .par_chunks_mut((SLAB * plane).max(1))
            .enumerate()
            .for_each(|(k, chunk)| {
                let first = k * SLAB * plane;
                #[cfg(target_arch = "x86_64")]
                if avx() {
                    // SAFETY: the instruction set was detected at run time.
                    unsafe { slabs.accumulate_avx(k, chunk, (&stencils, forces)) };
                } else {
                    slabs.accumulate(k, chunk, (&stencils, forces));
                }
                #[cfg(not(target_arch = "x86_64"))]
                slabs.accumulate(k, chunk, (&stencils, forces));
                if let Some(sink) = &sink {
                    let d0 = d0.max(1);
                    let rows = chunk.len() / d0;
                    for r in 0..rows {
                        // Only the covered range holds forces.
                        let (lo, hi) = cover(first / d0 + r);
                        let cells = first + r * d0 + lo..first + r * d0 + hi;
                        let local = r * d0 + lo..r * d0 + hi;
                        // SAFETY: the lattice rows of distinct window rows are distinct
                        // (`wraps` is false in `spread_to`), so no two tasks touch the same field
                        // entries or spans; the pointers outlive the parallel loop.
                        unsafe {
                            sink.add_row(&node[cells.clone()], &need[cells], &chunk[local]);
                        }
                    }
                }
            });
        self.force = force;
        self.stencils = stencils;
    }
}
