//! The window: the box of lattice cells around the membrane that holds the velocity and the
//! spread force, its map to lattice nodes, and its fit to the points (the stencils and the cells
//! they cover).

use rayon::prelude::*;
use squeeze_lattice::Geometry;

use super::kernel::{Kernel, Stencil};
use super::spread::SLAB;

/// A box of lattice nodes (unwrapped coordinates `origin .. origin + dims`) that holds the
/// velocity and the spread force near the membrane.
#[derive(Clone, Debug, Default)]
pub struct Window {
    pub origin: [i64; 3],
    pub dims: [usize; 3],
    /// Lattice node of each cell, `u32::MAX` for solid cells (or outside a wall-bounded domain).
    pub(super) node: Vec<u32>,
    /// Whether some point's stencil covers the cell (only those cells are sampled).
    pub(super) need: Vec<bool>,
    /// Per window row, the x range (window cells `lo..hi`) that holds its covered cells
    /// (empty where none is).
    pub(super) cover: Vec<(u32, u32)>,
    /// Stencil, wall normalisation and position of every point of the last fit (or spread).
    pub(super) stencils: Vec<(Stencil, f64, [f64; 3])>,
    /// The kernel the stencils were made with.
    pub(super) kernel: Option<Kernel>,
    /// Velocity per cell.
    pub vel: Vec<[f64; 3]>,
    pub force: Vec<[f64; 3]>,
    /// What the node map was made for: the box and the geometry (which determines the voxel
    /// mask). The geometry does not change during a run and the box moves by one cell every
    /// few dozen steps, so most fits keep the map.
    pub(super) map_key: Option<([i64; 3], [usize; 3], Geometry)>,
    /// Whether some window cell is solid (else every stencil's wall normalisation is 1).
    pub(super) any_solid: bool,
    /// The stencils' first nodes at the last fit (what `need` and `cover` were made of), how
    /// many stencils cover each cell, and a buffer of touched rows (see `Window::refit_moved`).
    pub(super) bases: Vec<[i64; 3]>,
    pub(super) count: Vec<u16>,
    pub(super) touched: Vec<u32>,
    /// Spreading's points per slab of z planes (see `SlabCtx::points`).
    pub(super) slab_points: Vec<u32>,
    pub(super) slab_starts: Vec<usize>,
    /// Per cell: fluid, all neighbours fluid (the lattice's inner mask) and away from the x
    /// ends, so its populations are plain contiguous runs. Made by the first sampling after a
    /// new node map (`fast_valid`).
    pub(super) fast: Vec<bool>,
    pub(super) fast_valid: bool,
    /// The slab lists are those of the kept stencils (made by `fit`).
    pub(super) slabs_ready: bool,
}

pub(super) const SOLID: u32 = u32::MAX;

/// The cells `lo..hi` of window row `r` that hold its covered cells, from the rows' ranges
/// (`Window::cover`; empty if none).
#[inline]
pub(super) fn covered_range(cover: &[(u32, u32)], r: usize) -> (usize, usize) {
    match cover.get(r) {
        Some(&(lo, hi)) if lo < hi => (lo as usize, hi as usize),
        _ => (0, 0),
    }
}

impl Window {
    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The window plane (z, from the window's origin) where the second half of the work on
    /// the window starts: the spreading's slabs, the reading of the step velocity and the
    /// lattice sweep's forced rows (`Window::split_row`) are cut there, each thread taking the
    /// same half in every phase, so that the lines of the field and the velocity stay in the
    /// cache of the thread that wrote them.
    pub fn split_plane(&self) -> usize {
        (self.dims[2].div_ceil(SLAB) / 2) * SLAB
    }

    /// The lattice row (j + ny k, at j = 0) of [`Window::split_plane`], for
    /// `FieldStep::split_row`; `None` for an empty window.
    pub fn split_row(&self, geom: &Geometry) -> Option<usize> {
        if self.is_empty() {
            return None;
        }
        let z = (self.origin[2] + self.split_plane() as i64).rem_euclid(geom.nz as i64) as usize;
        Some(z * geom.ny)
    }

    /// Number of cells some stencil covers.
    pub fn covered(&self) -> usize {
        self.need.iter().filter(|&&b| b).count()
    }

    #[inline]
    pub(super) fn cell(&self, p: [i64; 3]) -> usize {
        let a = (p[0] - self.origin[0]) as usize;
        let b = (p[1] - self.origin[1]) as usize;
        let c = (p[2] - self.origin[2]) as usize;
        a + self.dims[0] * (b + self.dims[1] * c)
    }

    /// Lattice nodes of the window's fluid cells.
    pub fn fluid_nodes(&self) -> impl Iterator<Item = usize> + '_ {
        self.node
            .iter()
            .filter(|&&n| n != SOLID)
            .map(|&n| n as usize)
    }

    /// Sets the window to the bounding box of `points` grown by the kernel reach and maps every
    /// cell to its lattice node. Reuses the buffers (no allocation unless the box grows).
    pub fn fit(&mut self, kernel: Kernel, points: &[[f64; 3]], geom: &Geometry, solid: &[bool]) {
        // The stencils of the points, kept for `spread` and `interpolate` at the same points
        // (with the wall normalisation, filled in below once the cells are mapped).
        self.slabs_ready = false;
        let mut stencils = std::mem::take(&mut self.stencils);
        // (Serially: the fit runs beside the membrane forces, which keep the other threads busy.)
        stencils.clear();
        stencils.extend(points.iter().map(|p| (Stencil::new(kernel, *p), 1.0, *p)));
        let mut lo = [i64::MAX; 3];
        let mut hi = [i64::MIN; 3];
        for (s, _, _) in &stencils {
            for a in 0..3 {
                lo[a] = lo[a].min(s.base[a]);
                hi[a] = hi[a].max(s.base[a] + kernel.support() as i64 - 1);
            }
        }
        if points.is_empty() {
            lo = [0; 3];
            hi = [-1; 3];
        }
        let dims = [0, 1, 2].map(|a| (hi[a] - lo[a] + 1).max(0) as usize);
        let same_box = self.kernel == Some(kernel)
            && self.bases.len() == stencils.len()
            && matches!(&self.map_key, Some((o, d, g)) if *o == lo && *d == dims && g == geom)
            && self.count.len() == self.len();
        if same_box {
            // The covered cells depend only on the stencils' first nodes, and a step moves a
            // node by a small fraction of a spacing: update the cells of the few stencils that
            // moved to another first node, and the ranges of their rows.
            self.refit_moved(&stencils);
            if self.any_solid {
                stencils
                    .par_iter_mut()
                    .for_each(|(s, norm, _)| *norm = self.fluid_norm(s));
            }
            self.stencils = stencils;
            self.slab_lists(kernel, points, false);
            return;
        }
        self.bases.clear();
        self.bases.extend(stencils.iter().map(|(s, _, _)| s.base));
        self.origin = lo;
        self.dims = [0, 1, 2].map(|a| (hi[a] - lo[a] + 1).max(0) as usize);
        let n = self.len();
        self.need.clear();
        self.need.resize(n, false);
        self.vel.resize(n, [0.0; 3]);
        self.force.resize(n, [0.0; 3]);
        let same = matches!(&self.map_key,
            Some((o, d, g)) if *o == self.origin && *d == self.dims && g == geom);
        if !same {
            self.map(geom, solid);
            self.map_key = Some((self.origin, self.dims, geom.clone()));
        }
        let d0 = self.dims[0].max(1);
        self.cover.clear();
        self.cover.resize(n / d0, (u32::MAX, 0));
        let d1 = self.dims[1];
        self.count.clear();
        self.count.resize(n, 0);
        // (Local slices: stores through the window's own vectors made the compiler reload
        // their pointers at every row.)
        let (need, cover, count) = (&mut self.need[..], &mut self.cover[..], &mut self.count[..]);
        for (s, _, _) in &stencils {
            let x = (s.base[0] - lo[0]) as usize;
            let (y, z) = ((s.base[1] - lo[1]) as usize, (s.base[2] - lo[2]) as usize);
            let (x_lo, x_hi) = (x as u32, (x + s.n) as u32);
            for c in 0..s.n {
                for b in 0..s.n {
                    let r = y + b + d1 * (z + c);
                    let cells = &mut need[r * d0 + x..r * d0 + x + s.n];
                    // (A fixed-size copy for the 4-point kernel: one store, not a memset call.)
                    match cells.len() {
                        4 => cells.copy_from_slice(&[true; 4]),
                        _ => cells.fill(true),
                    }
                    for k in &mut count[r * d0 + x..r * d0 + x + s.n] {
                        *k += 1;
                    }
                    let span = &mut cover[r];
                    *span = (span.0.min(x_lo), span.1.max(x_hi));
                }
            }
        }
        if self.any_solid {
            stencils
                .par_iter_mut()
                .for_each(|(s, norm, _)| *norm = self.fluid_norm(s));
        }
        self.stencils = stencils;
        self.kernel = Some(kernel);
        self.slab_lists(kernel, points, false);
    }

    /// The covered cells and ranges after the points moved within the same box: each stencil
    /// whose first node changed leaves its old cells (a cell stays covered while another
    /// stencil covers it: `count`) and covers its new ones; the rows touched get their ranges
    /// anew.
    pub(super) fn refit_moved(&mut self, stencils: &[(Stencil, f64, [f64; 3])]) {
        let [d0, d1, _] = self.dims;
        let origin = self.origin;
        let mut rows = std::mem::take(&mut self.touched);
        rows.clear();
        let (need, count) = (&mut self.need[..], &mut self.count[..]);
        let mut mark = |base: [i64; 3], n: usize, up: bool, rows: &mut Vec<u32>| {
            let x = (base[0] - origin[0]) as usize;
            let (y, z) = (
                (base[1] - origin[1]) as usize,
                (base[2] - origin[2]) as usize,
            );
            for c in 0..n {
                for b in 0..n {
                    let r = y + b + d1 * (z + c);
                    rows.push(r as u32);
                    for cell in r * d0 + x..r * d0 + x + n {
                        if up {
                            count[cell] += 1;
                        } else {
                            count[cell] -= 1;
                        }
                        need[cell] = count[cell] > 0;
                    }
                }
            }
        };
        for ((s, _, _), old) in stencils.iter().zip(self.bases.iter_mut()) {
            if *old != s.base {
                mark(*old, s.n, false, &mut rows);
                mark(s.base, s.n, true, &mut rows);
                *old = s.base;
            }
        }
        rows.sort_unstable();
        rows.dedup();
        for &r in &rows {
            let r = r as usize;
            let cells = &self.need[r * d0..(r + 1) * d0];
            self.cover[r] = match (
                cells.iter().position(|&b| b),
                cells.iter().rposition(|&b| b),
            ) {
                (Some(lo), Some(hi)) => (lo as u32, hi as u32 + 1),
                _ => (u32::MAX, 0),
            };
        }
        self.touched = rows;
    }

    /// Asks for the lines of `v` (SoA, components `stride` apart) that window row `r`'s covered
    /// range spans, into L2 (one address per cache line of that range and its last cell; solid
    /// cells' lines skipped): a few cells of a row give the hardware prefetcher no stream to
    /// follow, and the lines are cold after a sweep.
    #[inline]
    pub(super) fn prefetch_row<T>(&self, v: &[T], stride: usize, r: usize) {
        self.prefetch_row_raw(v.as_ptr(), v.len(), stride, r)
    }

    #[inline]
    pub(super) fn prefetch_row_raw<T>(&self, v: *const T, len: usize, stride: usize, r: usize) {
        let Some(&(lo, hi)) = self.cover.get(r) else {
            return;
        };
        if lo >= hi {
            return;
        }
        let per_line = (64 / std::mem::size_of::<T>().max(1)).max(1);
        let cells = &self.node[r * self.dims[0]..(r + 1) * self.dims[0]];
        let touch = |x: usize| {
            let n = cells[x];
            if n != SOLID {
                for a in 0..3 {
                    let i = a * stride + n as usize;
                    #[cfg(target_arch = "x86_64")]
                    if i < len {
                        // SAFETY: prefetching never faults; the address is inside the buffer.
                        unsafe {
                            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T1};
                            _mm_prefetch::<_MM_HINT_T1>(v.add(i) as *const i8);
                        }
                    }
                    #[cfg(not(target_arch = "x86_64"))]
                    let _ = (v, i, len);
                }
            }
        };
        let (lo, hi) = (lo as usize, hi as usize);
        let mut x = lo;
        while x < hi {
            touch(x);
            x += per_line;
        }
        touch(hi - 1);
    }

    /// Maps every cell of the box to its lattice node (`SOLID` for solid cells and cells
    /// outside a wall-bounded domain).
    pub(super) fn map(&mut self, geom: &Geometry, solid: &[bool]) {
        let n = self.len();
        self.node.resize(n, SOLID);
        self.fast_valid = false;
        let (py, pz) = geom.periodic_yz();
        let (nx, ny, nz) = (geom.nx as i64, geom.ny as i64, geom.nz as i64);
        let [d0, d1, _] = self.dims;
        let x0 = self.origin[0].rem_euclid(nx) as usize;
        for (row, slots) in self.node.chunks_mut(d0.max(1)).enumerate() {
            let y = self.origin[1] + (row % d1) as i64;
            let z = self.origin[2] + (row / d1) as i64;
            let yw = if py { y.rem_euclid(ny) } else { y };
            let zw = if pz { z.rem_euclid(nz) } else { z };
            if yw < 0 || yw >= ny || zw < 0 || zw >= nz {
                slots.iter_mut().for_each(|s| *s = SOLID);
                continue;
            }
            let base = (nx * (yw + ny * zw)) as usize;
            let mut x = x0;
            for slot in slots.iter_mut() {
                let node = base + x;
                *slot = if solid[node] { SOLID } else { node as u32 };
                x += 1;
                if x == nx as usize {
                    x = 0;
                }
            }
        }
        self.any_solid = self.node.contains(&SOLID);
    }

    /// The stencil and wall normalisation of point `k` at `p`: the one `fit` computed when the
    /// point is unchanged, else computed afresh.
    #[inline]
    pub(super) fn stencil(&self, kernel: Kernel, k: usize, p: [f64; 3]) -> (Stencil, f64) {
        match self.stencils.get(k) {
            Some(&(s, norm, q)) if q == p && self.kernel == Some(kernel) => (s, norm),
            _ => {
                let s = Stencil::new(kernel, p);
                (s, self.fluid_norm(&s))
            }
        }
    }

    /// The cells `lo..hi` of window row `r` that hold its covered cells (empty if none).
    #[inline]
    pub(super) fn covered_range(&self, r: usize) -> (usize, usize) {
        covered_range(&self.cover, r)
    }

    /// The window cell with the largest velocity of the last read or sampling: its lattice
    /// point and speed (`None` for an empty window).
    pub fn fastest_cell(&self) -> Option<([i64; 3], f64)> {
        let [d0, d1, _] = self.dims;
        let (k, s) = self
            .vel
            .iter()
            .map(|u| (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt())
            .enumerate()
            .fold(None, |best: Option<(usize, f64)>, (k, s)| match best {
                Some((_, b)) if !(s > b) => best,
                _ => Some((k, s)),
            })?;
        let p = [k % d0, (k / d0) % d1, k / (d0 * d1)];
        Some(([0, 1, 2].map(|a| self.origin[a] + p[a] as i64), s))
    }
}
