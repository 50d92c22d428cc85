//! The lattice's force field as the window writes it: rows added with their forced spans
//! grown, and cleared again before the next spread.

use squeeze_lattice::{ForcedSpan, Lattice, Real};

use super::spread::{Points, SlabCtx};
use super::window::{Window, SOLID};

/// Where window rows go in the lattice: its force field and per-row forced spans (borrowed
/// exclusively for `'a`).
pub(super) struct RowSink<'a, T> {
    pub(super) field: *mut T,
    pub(super) forced: *mut ForcedSpan,
    pub(super) rows: usize,
    pub(super) nx: usize,
    pub(super) stride: usize,
    pub(super) _borrow: std::marker::PhantomData<(&'a mut [T], &'a mut [ForcedSpan])>,
}

// SAFETY: a sink is shared by tasks that write disjoint rows (see `Window::spread_to`).
unsafe impl<T: Send> Send for RowSink<'_, T> {}
// SAFETY: as for `Send`.
unsafe impl<T: Send> Sync for RowSink<'_, T> {}

impl<'a, T: Real> RowSink<'a, T> {
    pub(super) fn new(
        field: &'a mut [T],
        forced: &'a mut [ForcedSpan],
        nx: usize,
        stride: usize,
    ) -> Self {
        assert!(
            field.len() >= 3 * stride,
            "force field shorter than three components"
        );
        RowSink {
            field: field.as_mut_ptr(),
            rows: forced.len(),
            forced: forced.as_mut_ptr(),
            nx,
            stride,
            _borrow: std::marker::PhantomData,
        }
    }

    /// Adds one window row (`nodes`: its cells' lattice nodes, `need`: whether a stencil covers
    /// them) to the field on covered fluid cells (the share on solid cells is dropped: the wall
    /// carries it) and grows the lattice row's span over the nodes written.
    ///
    /// # Safety
    /// No other thread may write the same lattice row meanwhile (its field entries or its
    /// span). That the nodes lie in the lattice the pointers belong to is checked.
    #[inline]
    pub(super) unsafe fn add_row(&self, nodes: &[u32], need: &[bool], force: &[[f64; 3]]) {
        let Some(row) = nodes
            .iter()
            .find(|&&n| n != SOLID)
            .map(|&n| n as usize / self.nx)
        else {
            return;
        };
        assert!(row < self.rows, "window row outside the lattice");
        let start = row * self.nx;
        let (mut lo, mut hi) = (usize::MAX, 0);
        for ((&n, &need), f) in nodes.iter().zip(need).zip(force) {
            if need && n != SOLID {
                let n = n as usize;
                assert!(
                    n < self.stride && n - start < self.nx,
                    "window node off its row"
                );
                for (a, &fa) in f.iter().enumerate() {
                    let p = self.field.add(a * self.stride + n);
                    *p += T::from_f64(fa);
                }
                let x = n - start;
                lo = lo.min(x);
                hi = hi.max(x + 1);
            }
        }
        if lo < hi {
            (*self.forced.add(row)).include(lo, hi);
        }
    }
}

/// An f64 force field and its per-row spans written straight from the spreading slabs (see
/// `Window::spread_direct`), borrowed exclusively for `'a`.
#[cfg(target_arch = "x86_64")]
pub(super) struct DirectSink<'a> {
    pub(super) field: *mut f64,
    pub(super) len: usize,
    pub(super) forced: *mut ForcedSpan,
    pub(super) rows: usize,
    pub(super) nx: usize,
    pub(super) stride: usize,
    pub(super) _borrow: std::marker::PhantomData<(&'a mut [f64], &'a mut [ForcedSpan])>,
}

// SAFETY: a sink is shared by tasks that write disjoint lattice rows (see
// `Window::spread_direct`).
#[cfg(target_arch = "x86_64")]
unsafe impl Send for DirectSink<'_> {}
// SAFETY: as for `Send`.
#[cfg(target_arch = "x86_64")]
unsafe impl Sync for DirectSink<'_> {}

#[cfg(target_arch = "x86_64")]
impl DirectSink<'_> {
    /// Asks for the lines of the three components of `cells` field nodes from `n` (prefetching
    /// never faults, so no bound is needed).
    #[inline]
    pub(super) fn prefetch(&self, n: usize, cells: usize) {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        for a in 0..3 {
            let first = a * self.stride + n;
            let last = first + cells - 1;
            // One address per line (eight f64), and the last node's.
            for i in (first..last).step_by(8).chain([last]) {
                // SAFETY: a prefetch never faults, whatever the address.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(self.field.wrapping_add(i) as *const i8) };
            }
        }
    }

    /// Sums into the field the share of every point's force that lands in slab `k`, point
    /// after point in vertex order, as [`SlabCtx::accumulate_4_avx`] sums it into the window
    /// (the same products and the same order: the field, zero there before, ends with the
    /// same bits as the window buffer added to it).
    ///
    /// # Safety
    /// AVX2 and FMA must be present; no other thread may write the lattice rows of slab `k`
    /// meanwhile; every covered window row lies on consecutive nodes of one lattice row.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn add_slab_avx(
        &self,
        k: usize,
        ctx: &SlabCtx<'_>,
        (stencils, forces): Points<'_>,
    ) {
        use squeeze_lattice::simd::{F64x4, Simd};
        for &v in &ctx.points[ctx.starts[k]..ctx.starts[k + 1]] {
            let ((s, norm, _), f) = (&stencils[v as usize], &forces[v as usize]);
            // Per component, the x weights (renormalised) times the force: (w * norm) * f.
            let w0 = F64x4::load(s.w[0].as_ptr()) * F64x4::splat(*norm);
            let fa = [0, 1, 2].map(|a| w0 * F64x4::splat(f[a]));
            ctx.rows_4_in_slab(k, s, |cell, wbc| {
                let wbc = F64x4::splat(wbc);
                let n0 = ctx.node[cell] as usize;
                // (The row's four nodes are consecutive on one lattice row: the window holds
                // no solid cell and lies within one x period, `Window::direct_ok`.)
                debug_assert!(
                    n0 % self.nx + 4 <= self.nx,
                    "stencil row off its lattice row"
                );
                assert!(
                    2 * self.stride + n0 + 4 <= self.len,
                    "stencil row off the field"
                );
                for (a, fa) in fa.iter().enumerate() {
                    // SAFETY: in the field (checked above), on this task's rows.
                    let p = self.field.add(a * self.stride + n0);
                    (F64x4::load(p) + wbc * *fa).store(p);
                }
            });
        }
    }
}

impl Window {
    /// Zeroes the lattice force field where [`Window::spread_to`] or [`Window::add_to`] put this
    /// window's forces (the
    /// field is zero everywhere else), and empties those rows' forced spans.
    pub fn clear_in<T: Real>(&self, l: &mut Lattice<T>) {
        let w = self;
        let (nx, stride) = (l.geometry().nx, l.field_stride());
        let zero = l.field_is_zero();
        let (field, forced) = l.force_field_rows_mut();
        if zero {
            // The last step consumed the field (`FieldStep::consume`): only the
            // spans are left to reset. The rows' field lines are asked for all the same
            // (the spreading, next, writes there, and after the sweep they are cold):
            // without it spreading took 45-53 us instead of 39-41.
            let (ptr, len) = (field.as_ptr(), field.len());
            let mut r = 0;
            let from = w.split_plane() * w.dims[1];
            w.for_each_row(nx, |row, _| {
                if r >= from {
                    w.prefetch_row_raw(ptr, len, stride, r);
                }
                r += 1;
                if let Some(row) = row {
                    forced[row] = ForcedSpan::NONE;
                }
            });
            return;
        }
        const AHEAD: usize = 4;
        let (ptr, len) = (field.as_ptr(), field.len());
        for r in 0..AHEAD {
            w.prefetch_row_raw(ptr, len, stride, r);
        }
        let mut r = 0;
        w.for_each_row(nx, |row, cells| {
            w.prefetch_row_raw(ptr, len, stride, r + AHEAD);
            r += 1;
            let Some(row) = row else { return };
            forced[row] = ForcedSpan::NONE;
            for (&n, _) in cells.filter(|(&n, &need)| need && n != SOLID) {
                for a in 0..3 {
                    field[a * stride + n as usize] = T::default();
                }
            }
        });
    }

    /// Adds the window's force buffer to the lattice force field on fluid nodes (the share on
    /// solid cells is dropped: the wall carries it) and grows the forced span of the rows it
    /// touches over the nodes written (the whole row where the window wraps around x).
    pub fn add_to<T: Real>(&self, l: &mut Lattice<T>) {
        let (nx, stride) = (l.geometry().nx, l.field_stride());
        let (field, forced) = l.force_field_rows_mut();
        self.add_to_field(field, forced, nx, stride);
    }

    pub(super) fn add_to_field<T: Real>(
        &self,
        field: &mut [T],
        forced: &mut [ForcedSpan],
        nx: usize,
        stride: usize,
    ) {
        let sink = RowSink::new(field, forced, nx, stride);
        let d0 = self.dims[0].max(1);
        for ((nodes, need), force) in self
            .node
            .chunks(d0)
            .zip(self.need.chunks(d0))
            .zip(self.force.chunks(d0))
        {
            // SAFETY: exclusive borrows of the field and spans are held for the loop.
            unsafe { sink.add_row(nodes, need, force) };
        }
    }

    /// Calls `f(lattice row, cells)` for every window row that lies on the lattice (every
    /// window row maps to one lattice row, j + ny k), in window order; `cells` yields the
    /// node of each cell in the row's covered range (`cover`) and whether a stencil covers it.
    /// The row is `None` where that range is empty or all solid.
    pub(super) fn for_each_row<'s>(
        &'s self,
        nx: usize,
        mut f: impl FnMut(
            Option<usize>,
            std::iter::Zip<std::slice::Iter<'s, u32>, std::slice::Iter<'s, bool>>,
        ),
    ) {
        let d0 = self.dims[0].max(1);
        for (r, (nodes, need)) in self.node.chunks(d0).zip(self.need.chunks(d0)).enumerate() {
            let (lo, hi) = self.covered_range(r);
            let (nodes, need) = (&nodes[lo..hi], &need[lo..hi]);
            let row = nodes
                .iter()
                .find(|&&n| n != SOLID)
                .map(|&n| n as usize / nx);
            f(row, nodes.iter().zip(need.iter()));
        }
    }
}
