//! Immersed boundary coupling: the discrete delta kernels, interpolation of the fluid velocity at
//! membrane nodes and spreading of nodal forces onto the lattice force field.
//!
//! # Walls
//! The stencil of a node close to a wall reaches solid lattice nodes. Both interpolation and
//! spreading then use only the stencil's fluid nodes, with the weights renormalised to sum to
//! one: a node next to a wall moves with the velocity of the fluid around it (which the
//! bounce-back wall already brings to the wall velocity at the wall), and its force goes entirely
//! into the fluid, so total force and torque stay conserved and interpolation and spreading stay
//! adjoint. Taking the solid nodes' zero velocity instead would make near-wall nodes lag behind
//! the fluid around them and let fluid leak through the membrane (volume loss in a tight neck);
//! dropping the solid share of the force would lose momentum. What keeps a node out of the wall
//! is a kinematic no-penetration condition in the node update (`Coupled::step`): a node that
//! would pass the halfway wall loses the velocity component along the wall normal.
//!
//! # Performance and determinism
//! All work happens on a window: the bounding box of the membrane grown by the kernel reach. Fluid
//! velocities are read once per covered window cell (not once per node-stencil pair), in the
//! coupled step from the velocities the collision stored (`Window::read_step_velocity`), the
//! force is accumulated into the window in vertex order (in parallel over z slabs, each cell
//! summed by one thread) and each slab's rows are added to the lattice's force field at the
//! covered cells by the thread that summed them, growing each row's forced span over them (so
//! clearing and the forced collision cost scale with the membrane, not the domain). The passes
//! that touch lattice lines a few cells per row at a time (reading the step velocity, clearing
//! the field) ask for them a few rows ahead: after a sweep they are cold, and such short pieces
//! of rows give the hardware prefetcher nothing to follow. The result is independent of the
//! thread count: every parallel loop computes independent per-item values.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use squeeze_lattice::d3q19::{opposite, C, Q, W};
use squeeze_lattice::{Fluid, ForcedSpan, Geometry, Lattice, Pattern, Real};

/// Discrete delta function (Peskin 2002).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Kernel {
    /// Four-point cosine-free kernel, support 4 (default).
    #[default]
    Peskin4,
    /// Three-point kernel, support 3.
    Peskin3,
    /// Two-point (trilinear) kernel, support 2.
    Linear,
}

impl Kernel {
    /// Number of lattice nodes per axis in the stencil.
    pub fn support(self) -> usize {
        match self {
            Kernel::Peskin4 => 4,
            Kernel::Peskin3 => 3,
            Kernel::Linear => 2,
        }
    }

    /// One-dimensional weight at distance `r`.
    #[inline]
    pub fn phi(self, r: f64) -> f64 {
        let a = r.abs();
        match self {
            Kernel::Peskin4 => {
                if a <= 1.0 {
                    (3.0 - 2.0 * a + (1.0 + 4.0 * a - 4.0 * a * a).sqrt()) / 8.0
                } else if a < 2.0 {
                    (5.0 - 2.0 * a - (-7.0 + 12.0 * a - 4.0 * a * a).max(0.0).sqrt()) / 8.0
                } else {
                    0.0
                }
            }
            Kernel::Peskin3 => {
                if a <= 0.5 {
                    (1.0 + (1.0 - 3.0 * a * a).sqrt()) / 3.0
                } else if a < 1.5 {
                    (5.0 - 3.0 * a - (-2.0 + 6.0 * a - 3.0 * a * a).max(0.0).sqrt()) / 6.0
                } else {
                    0.0
                }
            }
            Kernel::Linear => (1.0 - a).max(0.0),
        }
    }

    /// First lattice coordinate and weights of the one-dimensional stencil at `x` (entries past
    /// `support()` are zero).
    #[inline(always)]
    pub fn stencil_1d(self, x: f64) -> (i64, [f64; 4]) {
        if self == Kernel::Peskin4 {
            // With r = x - floor(x), the four distances 1 + r, r, 1 - r, 2 - r all give the
            // same root sqrt(1 + 4r - 4r^2) in phi: one square root instead of four.
            let fl = floor(x);
            let r = x - fl;
            let q = (1.0 + 4.0 * r - 4.0 * r * r).sqrt();
            let w = [
                (3.0 - 2.0 * r - q) / 8.0,
                (3.0 - 2.0 * r + q) / 8.0,
                (1.0 + 2.0 * r + q) / 8.0,
                ((1.0 + 2.0 * r - q) / 8.0).max(0.0),
            ];
            return (fl as i64 - 1, w);
        }
        let base = match self {
            Kernel::Peskin4 => floor(x) as i64 - 1,
            Kernel::Peskin3 => floor(x + 0.5) as i64 - 1,
            Kernel::Linear => floor(x) as i64,
        };
        let mut w = [0.0; 4];
        for (a, wa) in w.iter_mut().enumerate().take(self.support()) {
            *wa = self.phi(x - (base + a as i64) as f64);
        }
        (base, w)
    }

    /// How far (in nodes) the stencil reaches below and above a point.
    pub fn reach(self) -> (i64, i64) {
        match self {
            Kernel::Peskin4 => (1, 2),
            Kernel::Peskin3 => (1, 2),
            Kernel::Linear => (0, 1),
        }
    }
}

/// `x.floor()` without the library call that x86-64's baseline instruction set (no SSE4.1
/// `roundsd`) makes of it: the call's latency, three per stencil, dominated making the
/// stencils of a membrane. Exact: the truncation `x as i64` is exact below 2^52, where every
/// `f64` with a fraction lies, and rounds toward zero, which is the floor but for negative
/// non-integers (the sign copied back keeps `floor(-0.0) = -0.0`).
#[inline(always)]
pub(crate) fn floor(x: f64) -> f64 {
    if x.abs() < 4.0e15 {
        let t = ((x as i64) as f64).copysign(x);
        if t > x {
            t - 1.0
        } else {
            t
        }
    } else {
        x.floor()
    }
}

/// The three-dimensional stencil of one point: weights `w[0][a] w[1][b] w[2][c]` on the node
/// `base + (a, b, c)` (unwrapped coordinates).
#[derive(Clone, Copy, Debug)]
pub struct Stencil {
    pub base: [i64; 3],
    pub w: [[f64; 4]; 3],
    pub n: usize,
}

impl Stencil {
    #[inline(always)]
    pub fn new(kernel: Kernel, p: [f64; 3]) -> Self {
        let (b0, w0) = kernel.stencil_1d(p[0]);
        let (b1, w1) = kernel.stencil_1d(p[1]);
        let (b2, w2) = kernel.stencil_1d(p[2]);
        Stencil {
            base: [b0, b1, b2],
            w: [w0, w1, w2],
            n: kernel.support(),
        }
    }
}

/// How the lattice's storage is read at the current time (see `Lattice::populations`).
#[derive(Clone, Copy)]
struct Layout {
    nx: usize,
    ny: usize,
    nz: usize,
    /// Distance between direction arrays in the raw storage (the node count, or more where the
    /// lattice pads its arrays); the force field uses the same stride.
    stride: usize,
    py: bool,
    pz: bool,
    /// Populations sit in the node's own slots (AA after an odd step).
    local: bool,
    /// Slot to read for a gathered (resp. bounced) population: AA uses the opposite slot of the
    /// neighbour (resp. slot i of the node), A-B slot i of the neighbour (resp. the opposite).
    aa: bool,
}

impl Layout {
    fn of<T: Real>(l: &Lattice<T>) -> Self {
        let g = l.geometry();
        let (py, pz) = g.periodic_yz();
        Layout {
            nx: g.nx,
            ny: g.ny,
            nz: g.nz,
            stride: l.raw().len() / Q,
            py,
            pz,
            local: l.pattern() == Pattern::Aa && l.time().is_multiple_of(2),
            aa: l.pattern() == Pattern::Aa,
        }
    }
}

fn yw_of(y: i64, lay: &Layout) -> usize {
    (if lay.py {
        y.rem_euclid(lay.ny as i64)
    } else {
        y
    }) as usize
}
fn zw_of(z: i64, lay: &Layout) -> usize {
    (if lay.pz {
        z.rem_euclid(lay.nz as i64)
    } else {
        z
    }) as usize
}

/// Hint that `v[i]` will be read soon (no effect on results; out-of-range indices are ignored).
/// Into L2 (T1), not L1: far more misses can be in flight, which is what the sampling after a
/// sweep needs (measured: 0.71 -> 0.5 ms per sampling on one thread).
#[inline(always)]
fn prefetch<T>(v: &[T], i: usize) {
    #[cfg(target_arch = "x86_64")]
    if i < v.len() {
        // SAFETY: prefetching never faults; the address is inside the slice anyway.
        #[allow(unused_unsafe)]
        unsafe {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T1};
            _mm_prefetch::<_MM_HINT_T1>(v.as_ptr().add(i) as *const i8);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (v, i);
}

/// Wraps a coordinate that is at most one period outside `0..n` (a compare, not a division).
#[inline(always)]
fn wrap1(v: i64, n: usize) -> i64 {
    if v < 0 {
        v + n as i64
    } else if v >= n as i64 {
        v - n as i64
    } else {
        v
    }
}

/// Cells summed together by [`moments`].
const LANES: usize = 8;

/// `[rho, jx, jy, jz]` of `n <= LANES` consecutive cells whose population `i` sits at
/// `f[starts[i] + k .. + n]`: per cell the sums of `Lattice::moments`, in its order (so the same
/// values), with the cells side by side in vector registers. Compiled for the instruction set
/// the lattice kernels use.
#[inline]
fn moments<T: Real>(f: &[T], starts: &[usize; Q], k: usize, n: usize) -> [[f64; LANES]; 4] {
    #[inline(always)]
    fn body<T: Real>(f: &[T], starts: &[usize; Q], k: usize, n: usize) -> [[f64; LANES]; 4] {
        let mut acc = [[0.0f64; LANES]; 4];
        for i in 0..Q {
            let s = starts[i] + k;
            let mut p = [0.0f64; LANES];
            if n == LANES {
                let src: &[T; LANES] = f[s..s + LANES].try_into().expect("a full register");
                for l in 0..LANES {
                    p[l] = W[i] + src[l].to_f64();
                }
            } else {
                for (l, v) in f[s..s + n].iter().enumerate() {
                    p[l] = W[i] + v.to_f64();
                }
            }
            let (cx, cy, cz) = (C[i][0] as f64, C[i][1] as f64, C[i][2] as f64);
            for l in 0..LANES {
                acc[0][l] += p[l];
                acc[1][l] += p[l] * cx;
                acc[2][l] += p[l] * cy;
                acc[3][l] += p[l] * cz;
            }
        }
        acc
    }
    #[cfg(target_arch = "x86_64")]
    {
        // `body` compiled once per instruction set.
        macro_rules! compiled_for {
            ($name:ident, $features:literal) => {
                #[target_feature(enable = $features)]
                unsafe fn $name<T: Real>(
                    f: &[T],
                    starts: &[usize; Q],
                    k: usize,
                    n: usize,
                ) -> [[f64; LANES]; 4] {
                    body(f, starts, k, n)
                }
            };
        }
        compiled_for!(wide, "avx512f");
        compiled_for!(mid, "avx2");
        // The lattice kernels' choice of instruction set.
        // SAFETY: the instruction set was detected at run time.
        match squeeze_lattice::isa() {
            squeeze_lattice::Isa::Avx512 => unsafe { wide(f, starts, k, n) },
            squeeze_lattice::Isa::Avx2 => unsafe { mid(f, starts, k, n) },
            squeeze_lattice::Isa::Generic => body(f, starts, k, n),
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    body(f, starts, k, n)
}

/// Density and velocity `(sum f c + F/2)/rho` of a fluid node at `(x, y, z)`, the same values as
/// `Lattice::moments` but using the voxel mask instead of the geometry's point test.
#[inline]
fn node_moments<T: Real>(
    l: &Lattice<T>,
    lay: &Layout,
    node: usize,
    xyz: [usize; 3],
) -> (f64, [f64; 3]) {
    let f = l.raw();
    let solid = l.solid_mask();
    let len = lay.stride;
    let mut pop = W;
    if lay.local {
        for (i, p) in pop.iter_mut().enumerate() {
            *p += f[i * len + node].to_f64();
        }
    } else {
        let geom = l.geometry();
        let [x, y, z] = xyz.map(|v| v as i64);
        for i in 0..Q {
            let o = opposite(i);
            let c = C[i];
            let (a, b, cc) = (x - c[0] as i64, y - c[1] as i64, z - c[2] as i64);
            let b_w = if lay.py { wrap1(b, lay.ny) } else { b };
            let c_w = if lay.pz { wrap1(cc, lay.nz) } else { cc };
            let outside = b_w < 0 || b_w >= lay.ny as i64 || c_w < 0 || c_w >= lay.nz as i64;
            let src = if outside {
                None
            } else {
                let a_w = wrap1(a, lay.nx) as usize;
                let n = a_w + lay.nx * (b_w as usize + lay.ny * c_w as usize);
                if solid[n] {
                    None
                } else {
                    Some(n)
                }
            };
            match src {
                None => {
                    let uw = geom.wall_velocity_at(cc);
                    let cu = c[0] as f64 * uw[0] + c[1] as f64 * uw[1] + c[2] as f64 * uw[2];
                    pop[i] += 6.0 * W[i] * cu;
                    let slot = if lay.aa { i } else { o };
                    pop[i] += f[slot * len + node].to_f64();
                }
                Some(n) => {
                    let slot = if lay.aa { o } else { i };
                    pop[i] += f[slot * len + n].to_f64();
                }
            }
        }
    }
    let rho: f64 = pop.iter().sum();
    let mut j = [0.0; 3];
    for i in 0..Q {
        for a in 0..3 {
            j[a] += pop[i] * C[i][a] as f64;
        }
    }
    let body = l.body_force();
    let field = l.force_field();
    let mut force = body;
    if !field.is_empty() {
        for (a, fa) in force.iter_mut().enumerate() {
            *fa += field[a * len + node].to_f64();
        }
    }
    (rho, [0, 1, 2].map(|a| (j[a] + 0.5 * force[a]) / rho))
}

/// The larger of two values, NaN if either is NaN (`f64::max` would drop a NaN).
#[inline]
fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// Largest fluid speed over the whole lattice (NaN if any velocity is NaN).
pub fn max_fluid_speed(fluid: &Fluid) -> f64 {
    fn go<T: Real>(l: &Lattice<T>) -> f64 {
        let lay = Layout::of(l);
        let solid = l.solid_mask();
        (0..lay.ny * lay.nz)
            .into_par_iter()
            .map(|row| {
                let (y, z) = (row % lay.ny, row / lay.ny);
                let mut m = 0.0f64;
                for x in 0..lay.nx {
                    let node = x + lay.nx * row;
                    if solid[node] {
                        continue;
                    }
                    let u = node_moments(l, &lay, node, [x, y, z]).1;
                    let s = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
                    if s.is_nan() {
                        return f64::NAN;
                    }
                    m = m.max(s);
                }
                m
            })
            .reduce(|| 0.0, nan_max)
    }
    match fluid {
        Fluid::F64(l) => go(l),
        Fluid::F32(l) => go(l),
    }
}

/// Density and velocity of every node (rest state at solid nodes), x fastest.
pub fn fluid_fields(fluid: &Fluid) -> (Vec<f64>, Vec<[f64; 3]>) {
    fn go<T: Real>(l: &Lattice<T>) -> (Vec<f64>, Vec<[f64; 3]>) {
        let lay = Layout::of(l);
        let solid = l.solid_mask();
        let m: Vec<(f64, [f64; 3])> = (0..l.len())
            .into_par_iter()
            .map(|n| {
                if solid[n] {
                    (1.0, [0.0; 3])
                } else {
                    node_moments(
                        l,
                        &lay,
                        n,
                        [n % lay.nx, (n / lay.nx) % lay.ny, n / (lay.nx * lay.ny)],
                    )
                }
            })
            .collect();
        m.into_iter().unzip()
    }
    match fluid {
        Fluid::F64(l) => go(l),
        Fluid::F32(l) => go(l),
    }
}

/// Velocity of a node computed the fast way (tests compare it with `Fluid::velocity`).
pub fn fast_velocity(fluid: &Fluid, node: usize) -> [f64; 3] {
    fn go<T: Real>(l: &Lattice<T>, node: usize) -> [f64; 3] {
        if l.is_solid(node) {
            return [0.0; 3];
        }
        let lay = Layout::of(l);
        node_moments(l, &lay, node, l.coords(node)).1
    }
    match fluid {
        Fluid::F64(l) => go(l, node),
        Fluid::F32(l) => go(l, node),
    }
}

/// A box of lattice nodes (unwrapped coordinates `origin .. origin + dims`) that holds the
/// velocity and the spread force near the membrane.
#[derive(Clone, Debug, Default)]
pub struct Window {
    pub origin: [i64; 3],
    pub dims: [usize; 3],
    /// Lattice node of each cell, `u32::MAX` for solid cells (or outside a wall-bounded domain).
    node: Vec<u32>,
    /// Whether some point's stencil covers the cell (only those cells are sampled).
    need: Vec<bool>,
    /// Per window row, the x range (window cells `lo..hi`) that holds its covered cells
    /// (empty where none is).
    cover: Vec<(u32, u32)>,
    /// Stencil, wall normalisation and position of every point of the last fit (or spread).
    stencils: Vec<(Stencil, f64, [f64; 3])>,
    /// The kernel the stencils were made with.
    kernel: Option<Kernel>,
    /// Velocity per cell.
    pub vel: Vec<[f64; 3]>,
    pub force: Vec<[f64; 3]>,
    /// What the node map was made for: the box and the geometry (which determines the voxel
    /// mask). The geometry does not change during a run and the box moves by one cell every
    /// few dozen steps, so most fits keep the map.
    map_key: Option<([i64; 3], [usize; 3], Geometry)>,
    /// Whether some window cell is solid (else every stencil's wall normalisation is 1).
    any_solid: bool,
    /// The stencils' first nodes at the last fit (what `need` and `cover` were made of), how
    /// many stencils cover each cell, and a buffer of touched rows (see `Window::refit_moved`).
    bases: Vec<[i64; 3]>,
    count: Vec<u16>,
    touched: Vec<u32>,
    /// Spreading's points per slab of z planes (see `SlabCtx::points`).
    slab_points: Vec<u32>,
    slab_starts: Vec<usize>,
    /// Per cell: fluid, all neighbours fluid (the lattice's inner mask) and away from the x
    /// ends, so its populations are plain contiguous runs. Made by the first sampling after a
    /// new node map (`fast_valid`).
    fast: Vec<bool>,
    fast_valid: bool,
    /// The slab lists are those of the kept stencils (made by `fit`).
    slabs_ready: bool,
}

const SOLID: u32 = u32::MAX;

/// Spreading works in slabs of this many z planes of the window, one task each.
const SLAB: usize = 2;

/// What spreading one slab of `slab` z planes needs of the window.
#[derive(Clone, Copy)]
struct SlabCtx<'a> {
    node: &'a [u32],
    origin: [i64; 3],
    d0: usize,
    plane: usize,
    slab: usize,
    any_solid: bool,
    /// The points whose stencils reach slab k: `points[starts[k]..starts[k + 1]]`, in vertex
    /// order.
    points: &'a [u32],
    starts: &'a [usize],
}

/// The points' stencils (with wall normalisation and position) and their forces.
type Points<'a> = (&'a [(Stencil, f64, [f64; 3])], &'a [[f64; 3]]);

impl SlabCtx<'_> {
    /// Zeroes slab `k` (`slab` planes, `chunk` its cells) and sums into it the share of every
    /// point's force that lands there, in vertex order.
    #[inline(always)]
    fn accumulate(&self, k: usize, chunk: &mut [[f64; 3]], (stencils, forces): Points<'_>) {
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

    /// [`SlabCtx::accumulate`] compiled for AVX (no FMA: the same bits).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn accumulate_avx(&self, k: usize, chunk: &mut [[f64; 3]], points: Points<'_>) {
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
    fn rows_4_in_slab(&self, k: usize, s: &Stencil, mut row: impl FnMut(usize, f64)) {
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
    #[target_feature(enable = "avx")]
    unsafe fn accumulate_4_avx(
        &self,
        k: usize,
        chunk: &mut [[f64; 3]],
        (stencils, forces): Points<'_>,
    ) {
        use std::arch::x86_64::{
            _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_storeu_pd,
        };
        chunk.iter_mut().for_each(|f| *f = [0.0; 3]);
        let first = k * self.slab * self.plane;
        for &v in &self.points[self.starts[k]..self.starts[k + 1]] {
            let ((s, norm, _), f) = (&stencils[v as usize], &forces[v as usize]);
            let fa: [f64; 12] = std::array::from_fn(|j| (s.w[0][j / 3] * norm) * f[j % 3]);
            let fa = [0, 4, 8].map(|j| _mm256_loadu_pd(fa.as_ptr().add(j)));
            self.rows_4_in_slab(k, s, |cell, wbc| {
                let wbc = _mm256_set1_pd(wbc);
                let g = chunk[cell - first..cell - first + 4].as_mut_ptr() as *mut f64;
                for (j, fa) in fa.iter().enumerate() {
                    // SAFETY: the row's four cells lie in `chunk` (sliced above).
                    let p = g.add(4 * j);
                    _mm256_storeu_pd(
                        p,
                        _mm256_add_pd(_mm256_loadu_pd(p), _mm256_mul_pd(wbc, *fa)),
                    );
                }
            });
        }
    }
}

/// Whether the CPU has AVX (detected once by the standard library, then a load).
#[cfg(target_arch = "x86_64")]
#[inline]
fn avx() -> bool {
    std::arch::is_x86_feature_detected!("avx")
}

/// The cells `lo..hi` of window row `r` that hold its covered cells, from the rows' ranges
/// (`Window::cover`; empty if none).
#[inline]
fn covered_range(cover: &[(u32, u32)], r: usize) -> (usize, usize) {
    match cover.get(r) {
        Some(&(lo, hi)) if lo < hi => (lo as usize, hi as usize),
        _ => (0, 0),
    }
}

/// Where window rows go in the lattice: its force field and per-row forced spans (borrowed
/// exclusively for `'a`).
struct RowSink<'a, T> {
    field: *mut T,
    forced: *mut ForcedSpan,
    rows: usize,
    nx: usize,
    stride: usize,
    _borrow: std::marker::PhantomData<(&'a mut [T], &'a mut [ForcedSpan])>,
}

// SAFETY: a sink is shared by tasks that write disjoint rows (see `Window::spread_to`).
unsafe impl<T: Send> Send for RowSink<'_, T> {}
unsafe impl<T: Send> Sync for RowSink<'_, T> {}

impl<'a, T: Real> RowSink<'a, T> {
    fn new(field: &'a mut [T], forced: &'a mut [ForcedSpan], nx: usize, stride: usize) -> Self {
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
    unsafe fn add_row(&self, nodes: &[u32], need: &[bool], force: &[[f64; 3]]) {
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
struct DirectSink<'a> {
    field: *mut f64,
    len: usize,
    forced: *mut ForcedSpan,
    rows: usize,
    nx: usize,
    stride: usize,
    _borrow: std::marker::PhantomData<(&'a mut [f64], &'a mut [ForcedSpan])>,
}

// SAFETY: a sink is shared by tasks that write disjoint lattice rows (see
// `Window::spread_direct`).
#[cfg(target_arch = "x86_64")]
unsafe impl Send for DirectSink<'_> {}
#[cfg(target_arch = "x86_64")]
unsafe impl Sync for DirectSink<'_> {}

#[cfg(target_arch = "x86_64")]
impl DirectSink<'_> {
    /// Asks for the lines of the three components of `cells` field nodes from `n` (prefetching
    /// never faults, so no bound is needed).
    #[inline]
    fn prefetch(&self, n: usize, cells: usize) {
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
    /// AVX must be present; no other thread may write the lattice rows of slab `k`
    /// meanwhile; every covered window row lies on consecutive nodes of one lattice row.
    #[target_feature(enable = "avx")]
    unsafe fn add_slab_avx(&self, k: usize, ctx: &SlabCtx<'_>, (stencils, forces): Points<'_>) {
        use std::arch::x86_64::{
            _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_storeu_pd,
        };
        for &v in &ctx.points[ctx.starts[k]..ctx.starts[k + 1]] {
            let ((s, norm, _), f) = (&stencils[v as usize], &forces[v as usize]);
            // Per component, the x weights (renormalised) times the force: (w * norm) * f.
            let w0 = _mm256_mul_pd(_mm256_loadu_pd(s.w[0].as_ptr()), _mm256_set1_pd(*norm));
            let fa = [0, 1, 2].map(|a| _mm256_mul_pd(w0, _mm256_set1_pd(f[a])));
            ctx.rows_4_in_slab(k, s, |cell, wbc| {
                let wbc = _mm256_set1_pd(wbc);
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
                    _mm256_storeu_pd(
                        p,
                        _mm256_add_pd(_mm256_loadu_pd(p), _mm256_mul_pd(wbc, *fa)),
                    );
                }
            });
        }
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
    /// `Lattice::set_sweep_split`; `None` for an empty window.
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
    fn cell(&self, p: [i64; 3]) -> usize {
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
    fn refit_moved(&mut self, stencils: &[(Stencil, f64, [f64; 3])]) {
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
    fn prefetch_row<T>(&self, v: &[T], stride: usize, r: usize) {
        self.prefetch_row_raw(v.as_ptr(), v.len(), stride, r)
    }

    #[inline]
    fn prefetch_row_raw<T>(&self, v: *const T, len: usize, stride: usize, r: usize) {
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
    fn map(&mut self, geom: &Geometry, solid: &[bool]) {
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
    fn stencil(&self, kernel: Kernel, k: usize, p: [f64; 3]) -> (Stencil, f64) {
        match self.stencils.get(k) {
            Some(&(s, norm, q)) if q == p && self.kernel == Some(kernel) => (s, norm),
            _ => {
                let s = Stencil::new(kernel, p);
                (s, self.fluid_norm(&s))
            }
        }
    }

    /// Evaluates the fluid velocity at every window cell a stencil covers (the wall velocity at
    /// solid cells). Rows are processed population by population, so that each population is
    /// read as a contiguous run (memory-level parallelism), with the same summation order as
    /// `Lattice::moments`.
    pub fn sample_velocity(&mut self, fluid: &Fluid) {
        fn go<T: Real>(w: &mut Window, l: &Lattice<T>) {
            w.sample(l)
        }
        match fluid {
            Fluid::F64(l) => go(self, l),
            Fluid::F32(l) => go(self, l),
        }
    }

    /// Fills the window's velocities from the velocity the lattice's last collision used
    /// ([`Lattice::step_velocity`]): Guo's velocity, with the half-force correction of the field
    /// that [`Window::spread_to`] (or [`Window::add_to`]) put there, at the time before the
    /// step. Valid when every covered fluid cell lay in the last step's forced spans, which
    /// those guarantee (they grow the span over every covered fluid cell). Solid cells get the wall velocity,
    /// uncovered cells zero, as in [`Window::sample_velocity`]. Returns the largest speed over
    /// the cells (NaN if any velocity is NaN).
    ///
    /// Three loads per cell instead of the nineteen scattered population loads of sampling.
    pub fn read_step_velocity(&mut self, fluid: &Fluid) -> f64 {
        fn go<T: Real>(w: &mut Window, l: &Lattice<T>) -> f64 {
            let (u, stride) = (l.step_velocity(), l.stride());
            let geom = l.geometry();
            let [d0, d1, _] = w.dims;
            let d0 = d0.max(1);
            let mut vel = std::mem::take(&mut w.vel);
            let (origin, nodes, need) = (w.origin, &w.node, &w.need);
            const ROWS: usize = 16;
            // Rows whose lines are asked for ahead of the one being read.
            const AHEAD: usize = 3;
            let wr = &*w;
            // Rows of nodes read in turn from `first_row` into `out`: the largest square speed.
            let read = |first_row: usize, out: &mut [[f64; 3]]| -> f64 {
                for r in first_row..first_row + AHEAD {
                    wr.prefetch_row(u, stride, r);
                }
                // Largest square speed, and a sum of them that is NaN if any is (squares
                // are never negative, so the sum cannot cancel to NaN): no branch per cell.
                let (mut m, mut sum) = (0.0f64, 0.0f64);
                for (i, out) in out.chunks_mut(d0).enumerate() {
                    let r = first_row + i;
                    wr.prefetch_row(u, stride, r + AHEAD);
                    // Outside the covered range no cell is covered.
                    let (lo, hi) = wr.covered_range(r);
                    out[..lo].fill([0.0; 3]);
                    out[hi..].fill([0.0; 3]);
                    for (k, v) in out.iter_mut().enumerate().take(hi).skip(lo) {
                        let cell = r * d0 + k;
                        let n = nodes[cell];
                        *v = if !need[cell] {
                            [0.0; 3]
                        } else if n == SOLID {
                            let z = origin[2] + (cell / d0 / d1) as i64;
                            geom.wall_velocity_at(z)
                        } else {
                            let n = n as usize;
                            [0, 1, 2].map(|a| u[a * stride + n].to_f64())
                        };
                        let s2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                        m = if s2 > m { s2 } else { m };
                        sum += s2;
                    }
                }
                if sum.is_nan() {
                    f64::NAN
                } else {
                    m
                }
            };
            // The halves below and above the split plane side by side, the lower on this
            // thread: the threads that collided (and so wrote) those rows' velocities, when the
            // lattice sweep was split at the same plane (`Window::split_row`).
            let half = |first_row: usize, v: &mut [[f64; 3]]| {
                v.par_chunks_mut(d0 * ROWS)
                    .enumerate()
                    .map(|(task, out)| read(first_row + task * ROWS, out))
                    .reduce(|| 0.0, nan_max)
            };
            let split = (wr.split_plane() * d1 * d0).min(vel.len());
            let (lower, upper) = vel.split_at_mut(split);
            let (a, b) = rayon::join(|| half(0, lower), || half(split / d0, upper));
            let max2 = nan_max(a, b);
            w.vel = vel;
            max2.sqrt()
        }
        match fluid {
            Fluid::F64(l) => go(self, l),
            Fluid::F32(l) => go(self, l),
        }
    }

    fn sample<T: Real>(&mut self, l: &Lattice<T>) {
        let w = self;
        let lay = Layout::of(l);
        let geom = l.geometry();
        let f = l.raw();
        let solid = l.solid_mask();
        let field = l.force_field();
        let body = l.body_force();
        if !w.fast_valid {
            let inner = l.inner_mask();
            w.fast.clear();
            w.fast.extend(w.node.iter().map(|&n| {
                let x = n as usize % lay.nx;
                n != SOLID && inner[n as usize] && x >= 1 && x + 1 < lay.nx
            }));
            w.fast_valid = true;
        }
        let [d0, d1, _] = w.dims;
        let origin = w.origin;
        let nodes = &w.node;
        let need = &w.need;
        let fast_cell = &w.fast;
        // The force at a fluid node: the body force plus the field.
        let force_at = |n: usize| -> [f64; 3] {
            let mut force = body;
            if !field.is_empty() {
                for (e, fe) in force.iter_mut().enumerate() {
                    *fe += field[e * lay.stride + n].to_f64();
                }
            }
            force
        };
        const CH: usize = 64;
        // Source row (x = 0 node index) of every direction for the gather, or None where it
        // lies outside a wall-bounded domain, and the moving-wall term per direction.
        let sources = |row: usize| -> ([Option<usize>; Q], [f64; Q]) {
            let z = origin[2] + (row / d1) as i64;
            let y = origin[1] + (row % d1) as i64;
            let mut src_row = [None; Q];
            let mut wall_cu = [0.0; Q];
            for i in 0..Q {
                let (ys, zs) = (y - C[i][1] as i64, z - C[i][2] as i64);
                let ys = if lay.py {
                    ys.rem_euclid(lay.ny as i64)
                } else {
                    ys
                };
                let zs = if lay.pz {
                    zs.rem_euclid(lay.nz as i64)
                } else {
                    zs
                };
                if ys >= 0 && ys < lay.ny as i64 && zs >= 0 && zs < lay.nz as i64 {
                    src_row[i] = Some(lay.nx * (ys as usize + lay.ny * zs as usize));
                }
                let uw = geom.wall_velocity_at(zs);
                let c = C[i];
                wall_cu[i] =
                    6.0 * W[i] * (c[0] as f64 * uw[0] + c[1] as f64 * uw[1] + c[2] as f64 * uw[2]);
            }
            (src_row, wall_cu)
        };
        // The data are cold after the fluid step: ask for a row's lines (memory-level
        // parallelism) one row ahead of its sums.
        let prefetch_row = |row: usize, src_row: &[Option<usize>; Q]| {
            let z = origin[2] + (row / d1) as i64;
            let y = origin[1] + (row % d1) as i64;
            let x0 = origin[0].rem_euclid(lay.nx as i64) as usize;
            let mut covered =
                (0..d0).filter(|&a| need[row * d0 + a] && nodes[row * d0 + a] != SOLID);
            if let (Some(lo), Some(hi)) = (covered.clone().next(), covered.next_back()) {
                let per_line = 64 / std::mem::size_of::<T>();
                for i in 0..Q {
                    let (slot, base) = if lay.local {
                        (i, Some(lay.nx * (yw_of(y, &lay) + lay.ny * zw_of(z, &lay))))
                    } else {
                        (if lay.aa { opposite(i) } else { i }, src_row[i])
                    };
                    let Some(base) = base else { continue };
                    let shift = if lay.local { 0 } else { -(C[i][0] as i64) };
                    let (xa, xb) = (x0 as i64 + lo as i64 + shift, x0 as i64 + hi as i64 + shift);
                    // (Wrapped by compares: a division per line costs more than
                    // the prefetch saves.)
                    let nx = lay.nx as i64;
                    let mut xw = xa.rem_euclid(nx);
                    let mut x = xa;
                    while x <= xb + per_line as i64 {
                        prefetch(f, slot * lay.stride + base + xw as usize);
                        x += per_line as i64;
                        xw += per_line as i64;
                        while xw >= nx {
                            xw -= nx;
                        }
                    }
                }
            }
        };
        let sample_row =
            |row: usize, out: &mut [[f64; 3]], src_row: [Option<usize>; Q], wall_cu: [f64; Q]| {
                let z = origin[2] + (row / d1) as i64;
                let x0 = origin[0].rem_euclid(lay.nx as i64) as usize;
                let cells_of_row = row * d0..row * d0 + d0;
                let need_r = &need[cells_of_row.clone()];
                let fast_r = &fast_cell[cells_of_row];
                let (Some(lo), Some(hi)) = (
                    need_r.iter().position(|&b| b),
                    need_r.iter().rposition(|&b| b),
                ) else {
                    out.iter_mut().for_each(|v| *v = [0.0; 3]);
                    return;
                };
                // Cells whose node and all its neighbours are fluid, away from the x ends:
                // every population is a contiguous run over such cells, so they take a
                // vectorised path (same sums in the same order, so the same values). Where
                // the whole covered span of the row is such cells (away from walls, the usual
                // case), it is one run, uncovered cells inside included (zeroed below).
                let span = fast_r[lo..=hi].iter().all(|&b| b);
                let fast = |a: usize| {
                    if span {
                        a >= lo && a <= hi
                    } else {
                        need_r[a] && fast_r[a]
                    }
                };
                let xw_of = |a: usize| {
                    let mut x = x0 + a;
                    while x >= lay.nx {
                        x -= lay.nx;
                    }
                    x
                };
                let mut a = 0;
                while a < d0 {
                    if !fast(a) {
                        a += 1;
                        continue;
                    }
                    let mut b = a + 1;
                    while b < d0 && fast(b) {
                        b += 1;
                    }
                    let n0 = nodes[row * d0 + a] as usize;
                    let xa = xw_of(a);
                    let starts: [usize; Q] = std::array::from_fn(|i| {
                        if lay.local {
                            i * lay.stride + n0
                        } else {
                            let slot = if lay.aa { opposite(i) } else { i };
                            // Interior cells have every source row (no wall beyond them).
                            let r = src_row[i].expect("an interior cell has all neighbours");
                            slot * lay.stride + r + (xa as i64 - C[i][0] as i64) as usize
                        }
                    });
                    for k0 in (a..b).step_by(LANES) {
                        let n = LANES.min(b - k0);
                        let [rho, jx, jy, jz] = moments(f, &starts, k0 - a, n);
                        for k in 0..n {
                            let cell = k0 + k;
                            if !need_r[cell] {
                                out[cell] = [0.0; 3];
                                continue;
                            }
                            let force = force_at(n0 + cell - a);
                            let j = [jx[k], jy[k], jz[k]];
                            out[cell] = [0, 1, 2].map(|e| (j[e] + 0.5 * force[e]) / rho[k]);
                        }
                    }
                    a = b;
                }
                if span {
                    // Nothing is left for the general path: only the uncovered ends.
                    out[..lo].iter_mut().for_each(|v| *v = [0.0; 3]);
                    out[hi + 1..].iter_mut().for_each(|v| *v = [0.0; 3]);
                    return;
                }
                for start in (0..d0).step_by(CH) {
                    let m = CH.min(d0 - start);
                    let mut rho = [0.0f64; CH];
                    let mut j = [[0.0f64; 3]; CH];
                    let cells = row * d0 + start..row * d0 + start + m;
                    // Cells of this chunk done above, and those left to the general path.
                    let mut done = [false; CH];
                    let mut live = [false; CH];
                    for a in 0..m {
                        done[a] = fast(start + a);
                        live[a] =
                            !done[a] && need[cells.start + a] && nodes[cells.start + a] != SOLID;
                    }
                    let live = |a: usize| live[a];
                    let any_live = (0..m).any(live);
                    for i in 0..if any_live { Q } else { 0 } {
                        let c = C[i];
                        let o = opposite(i);
                        for a in 0..m {
                            if !live(a) {
                                continue;
                            }
                            let n = nodes[cells.start + a] as usize;
                            let p = if lay.local {
                                W[i] + f[i * lay.stride + n].to_f64()
                            } else {
                                let mut x = x0 + start + a;
                                while x >= lay.nx {
                                    x -= lay.nx;
                                }
                                let src = src_row[i]
                                    .map(|r| r + wrap1(x as i64 - c[0] as i64, lay.nx) as usize);
                                match src {
                                    Some(sn) if !solid[sn] => {
                                        let slot = if lay.aa { o } else { i };
                                        W[i] + f[slot * lay.stride + sn].to_f64()
                                    }
                                    // Bounce-back, with the association of Lattice::populations.
                                    _ => {
                                        let slot = if lay.aa { i } else { o };
                                        (W[i] + wall_cu[i]) + f[slot * lay.stride + n].to_f64()
                                    }
                                }
                            };
                            rho[a] += p;
                            j[a][0] += p * c[0] as f64;
                            j[a][1] += p * c[1] as f64;
                            j[a][2] += p * c[2] as f64;
                        }
                    }
                    for a in 0..m {
                        let cell = cells.start + a;
                        if done[a] {
                            continue;
                        }
                        out[start + a] = if !need[cell] {
                            [0.0; 3]
                        } else if nodes[cell] == SOLID {
                            geom.wall_velocity_at(z)
                        } else {
                            let force = force_at(nodes[cell] as usize);
                            [0, 1, 2].map(|b| (j[a][b] + 0.5 * force[b]) / rho[a])
                        };
                    }
                }
            };
        const ROWS: usize = 16;
        w.vel
            .par_chunks_mut(d0.max(1) * ROWS)
            .enumerate()
            .for_each(|(task, outs)| {
                let first = task * ROWS;
                let rows = outs.len() / d0.max(1);
                // Requests run AHEAD rows in front of the sums (measured: 3 rows of
                // lead beat 1 by about 10 %).
                const AHEAD: usize = 3;
                let mut queue = [sources(first); AHEAD + 1];
                prefetch_row(first, &queue[0].0);
                for (r, q) in queue.iter_mut().enumerate().take(AHEAD.min(rows)).skip(1) {
                    *q = sources(first + r);
                    prefetch_row(first + r, &q.0);
                }
                for (r, out) in outs.chunks_mut(d0.max(1)).enumerate() {
                    let (src_row, wall_cu) = queue[r % (AHEAD + 1)];
                    if r + AHEAD < rows {
                        let q = sources(first + r + AHEAD);
                        prefetch_row(first + r + AHEAD, &q.0);
                        queue[(r + AHEAD) % (AHEAD + 1)] = q;
                    }
                    sample_row(first + r, out, src_row, wall_cu);
                }
            });
    }

    /// Interpolates the window's velocity at each point (points must lie in the fitted window).
    pub fn interpolate(&self, kernel: Kernel, points: &[[f64; 3]], out: &mut [[f64; 3]]) {
        points
            .par_iter()
            .zip(out.par_iter_mut())
            .enumerate()
            .for_each(|(k, (p, o))| *o = self.interpolate_one(kernel, k, *p));
    }

    /// The window's velocity interpolated at point `k` of the last fit, at `p`.
    #[inline]
    pub fn interpolate_one(&self, kernel: Kernel, k: usize, p: [f64; 3]) -> [f64; 3] {
        #[cfg(target_arch = "x86_64")]
        if avx() {
            // SAFETY: the instruction set was detected at run time.
            return unsafe { self.interpolate_one_avx(kernel, k, p) };
        }
        self.interpolate_body(kernel, k, p)
    }

    /// [`Window::interpolate_one`] compiled for AVX (four-wide multiplies and adds; no FMA, so
    /// the same roundings and the same bits as the baseline build).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn interpolate_one_avx(&self, kernel: Kernel, k: usize, p: [f64; 3]) -> [f64; 3] {
        // The fit's stencil, by reference (the common case: no copy of it).
        if let Some((s, norm, q)) = self.stencils.get(k) {
            if *q == p && self.kernel == Some(kernel) && s.n == 4 && !self.any_solid {
                return self.interpolate_4_avx(s, *norm);
            }
        }
        self.interpolate_body(kernel, k, p)
    }

    /// [`Window::interpolate_body`] for a 4-point stencil without solid cells, in AVX
    /// registers: each stencil row's twelve contiguous values (four cells, three components)
    /// are three registers, multiplied by the row's weight and added (no FMA), in the same
    /// order as the scalar sums, so the same bits. (Left to itself the compiler interleaved
    /// the rows in scalar operations.)
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn interpolate_4_avx(&self, s: &Stencil, norm: f64) -> [f64; 3] {
        use std::arch::x86_64::{
            _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_setzero_pd,
            _mm256_storeu_pd,
        };
        let (d0, plane) = (self.dims[0], self.dims[0] * self.dims[1]);
        let first = self.cell(s.base);
        // One bounds check for the whole stencil.
        let vel = &self.vel[first..first + 3 * plane + 3 * d0 + 4];
        let ptr = vel.as_ptr() as *const f64;
        let mut acc = [_mm256_setzero_pd(); 3];
        for c in 0..4 {
            for b in 0..4 {
                let wbc = _mm256_set1_pd(s.w[1][b] * s.w[2][c]);
                // SAFETY: the row's four cells lie in `vel` (checked above).
                let p = ptr.add(3 * (b * d0 + c * plane));
                for (j, acc) in acc.iter_mut().enumerate() {
                    *acc = _mm256_add_pd(*acc, _mm256_mul_pd(wbc, _mm256_loadu_pd(p.add(4 * j))));
                }
            }
        }
        let mut sums = [0.0f64; 12];
        for (j, acc) in acc.iter().enumerate() {
            _mm256_storeu_pd(sums.as_mut_ptr().add(4 * j), *acc);
        }
        let mut u = [0.0; 3];
        for a in 0..4 {
            let wa = s.w[0][a] * norm;
            for e in 0..3 {
                u[e] += wa * sums[3 * a + e];
            }
        }
        u
    }

    #[inline(always)]
    fn interpolate_body(&self, kernel: Kernel, k: usize, p: [f64; 3]) -> [f64; 3] {
        let (s, norm) = self.stencil(kernel, k, p);
        let (d0, plane) = (self.dims[0], self.dims[0] * self.dims[1]);
        let first = self.cell(s.base);
        // Per x offset a and component: sum over (b, c) of wbc * v, twelve contiguous values per
        // stencil row; the x weights are applied once at the end.
        let mut acc = [0.0f64; 12];
        for c in 0..s.n {
            for b in 0..s.n {
                let wbc = s.w[1][b] * s.w[2][c];
                let row = first + b * d0 + c * plane;
                let v = &self.vel[row..row + s.n];
                if self.any_solid {
                    for (a, v) in v.iter().enumerate() {
                        if self.node[row + a] != SOLID {
                            for e in 0..3 {
                                acc[3 * a + e] += wbc * v[e];
                            }
                        }
                    }
                } else if let Ok(v) = <&[f64; 12]>::try_from(v.as_flattened()) {
                    // The 4-point kernel's row: a fixed length the compiler unrolls.
                    for (acc, v) in acc.iter_mut().zip(v) {
                        *acc += wbc * v;
                    }
                } else {
                    for (acc, v) in acc.iter_mut().zip(v.as_flattened()) {
                        *acc += wbc * v;
                    }
                }
            }
        }
        let mut u = [0.0; 3];
        for a in 0..s.n {
            let wa = s.w[0][a] * norm;
            for e in 0..3 {
                u[e] += wa * acc[3 * a + e];
            }
        }
        u
    }

    /// 1 / (sum of the stencil weights on fluid cells) where the stencil reaches solid cells
    /// (0 if it lies entirely in the solid), exactly 1 elsewhere.
    #[inline]
    fn fluid_norm(&self, s: &Stencil) -> f64 {
        if !self.any_solid {
            return 1.0;
        }
        let mut wf = 0.0;
        let mut any_solid = false;
        for c in 0..s.n {
            for b in 0..s.n {
                let wbc = s.w[1][b] * s.w[2][c];
                let row = self.cell([s.base[0], s.base[1] + b as i64, s.base[2] + c as i64]);
                for a in 0..s.n {
                    if self.node[row + a] == SOLID {
                        any_solid = true;
                    } else {
                        wf += s.w[0][a] * wbc;
                    }
                }
            }
        }
        match (any_solid, wf > 0.0) {
            (false, _) => 1.0,
            (true, true) => 1.0 / wf,
            (true, false) => 0.0,
        }
    }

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
    pub fn spread_to(
        &mut self,
        kernel: Kernel,
        points: &[[f64; 3]],
        forces: &[[f64; 3]],
        fluid: &mut Fluid,
    ) {
        fn go<T: Real>(
            w: &mut Window,
            kernel: Kernel,
            points: &[[f64; 3]],
            forces: &[[f64; 3]],
            l: &mut Lattice<T>,
        ) {
            let g = l.geometry();
            let (nx, stride) = (g.nx, l.stride());
            let wraps = !w.rows_are_distinct(g);
            let (field, forced) = l.force_field_rows_mut();
            if !wraps {
                let sink = RowSink::new(field, forced, nx, stride);
                w.spread_slabs(kernel, points, forces, Some(sink));
            } else {
                w.spread_slabs::<T>(kernel, points, forces, None);
                w.add_to_field(field, forced, nx, stride);
            }
        }
        match fluid {
            Fluid::F64(l) => {
                #[cfg(target_arch = "x86_64")]
                if self.direct_ok(kernel, l.geometry()) && !self.stale(kernel, points) {
                    let (nx, stride) = (l.geometry().nx, l.stride());
                    let (field, forced) = l.force_field_rows_mut();
                    return self.spread_direct(kernel, points, forces, field, forced, nx, stride);
                }
                go(self, kernel, points, forces, l)
            }
            Fluid::F32(l) => go(self, kernel, points, forces, l),
        }
    }

    /// Whether spreading may add straight into an f64 field of geometry `g`
    /// (`Window::spread_direct`): AVX present, 4-point stencils, no solid cell in the window,
    /// distinct lattice rows for distinct window rows, and the window inside one period
    /// along x (so each window row lies on consecutive nodes of one lattice row).
    #[cfg(target_arch = "x86_64")]
    fn direct_ok(&self, kernel: Kernel, g: &Geometry) -> bool {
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
    fn spread_direct(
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
            // SAFETY: AVX was detected (`direct_ok`); the slab's lattice rows are its own.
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
    fn rows_are_distinct(&self, g: &Geometry) -> bool {
        let (py, pz) = g.periodic_yz();
        let mapped_here = matches!(&self.map_key, Some((_, _, m)) if m == g);
        mapped_here && !(py && self.dims[1] > g.ny) && !(pz && self.dims[2] > g.nz)
    }

    /// What spreading one slab needs of the window (after `Window::slab_lists`).
    fn slab_ctx(&self) -> SlabCtx<'_> {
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
    fn stale(&self, kernel: Kernel, points: &[[f64; 3]]) -> bool {
        points.len() != self.stencils.len()
            || self.kernel != Some(kernel)
            || points
                .par_iter()
                .zip(&self.stencils)
                .any(|(p, (_, _, q))| p != q)
    }

    /// Makes the stencils of `points` if those kept are `stale` and sorts the points by the
    /// slabs of `SLAB` z planes that their stencils reach (`slab_points`, `slab_starts`).
    fn slab_lists(&mut self, kernel: Kernel, points: &[[f64; 3]], stale: bool) {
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

    fn spread_slabs<T: Real>(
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

    /// Zeroes the lattice force field where [`Window::spread_to`] or [`Window::add_to`] put this
    /// window's forces (the
    /// field is zero everywhere else), and empties those rows' forced spans.
    pub fn clear_in(&self, fluid: &mut Fluid) {
        fn go<T: Real>(w: &Window, l: &mut Lattice<T>) {
            let (nx, stride) = (l.geometry().nx, l.stride());
            let zero = l.field_is_zero();
            let (field, forced) = l.force_field_rows_mut();
            if zero {
                // The last step consumed the field (`Lattice::set_consume_field`): only the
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
        match fluid {
            Fluid::F64(l) => go(self, l),
            Fluid::F32(l) => go(self, l),
        }
    }

    /// Adds the window's force buffer to the lattice force field on fluid nodes (the share on
    /// solid cells is dropped: the wall carries it) and grows the forced span of the rows it
    /// touches over the nodes written (the whole row where the window wraps around x).
    pub fn add_to(&self, fluid: &mut Fluid) {
        fn go<T: Real>(w: &Window, l: &mut Lattice<T>) {
            let (nx, stride) = (l.geometry().nx, l.stride());
            let (field, forced) = l.force_field_rows_mut();
            w.add_to_field(field, forced, nx, stride);
        }
        match fluid {
            Fluid::F64(l) => go(self, l),
            Fluid::F32(l) => go(self, l),
        }
    }

    fn add_to_field<T: Real>(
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
    fn for_each_row<'s>(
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

    /// The cells `lo..hi` of window row `r` that hold its covered cells (empty if none).
    #[inline]
    fn covered_range(&self, r: usize) -> (usize, usize) {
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

    /// The sum of the kernel's weights on the fluid cells of a point's stencil (1 away from
    /// walls): how much of the kernel the wall leaves to the fluid.
    pub fn fluid_weight(&self, kernel: Kernel, p: [f64; 3]) -> f64 {
        let s = Stencil::new(kernel, p);
        let mut wf = 0.0;
        for c in 0..s.n {
            for b in 0..s.n {
                for a in 0..s.n {
                    let q = [
                        s.base[0] + a as i64,
                        s.base[1] + b as i64,
                        s.base[2] + c as i64,
                    ];
                    let inside = (0..3).all(|e| {
                        q[e] >= self.origin[e] && q[e] < self.origin[e] + self.dims[e] as i64
                    });
                    if inside && self.node[self.cell(q)] != SOLID {
                        wf += s.w[0][a] * s.w[1][b] * s.w[2][c];
                    }
                }
            }
        }
        wf
    }

    /// Whether a window cell is solid.
    pub fn is_solid_cell(&self, p: [i64; 3]) -> bool {
        self.node[self.cell(p)] == SOLID
    }

    /// Whether the eight lattice points around `p` (floor(p) + {0, 1}^3) all lie in the window
    /// and are fluid: then `p` is clear of every wall (its solid fraction is exactly zero).
    pub fn all_fluid_around(&self, p: [f64; 3]) -> bool {
        let b = p.map(floor);
        if !b.iter().all(|c| c.is_finite()) {
            return false;
        }
        let b = b.map(|c| c as i64);
        for a in 0..3 {
            let lo = b[a] - self.origin[a];
            if lo < 0 || lo + 1 >= self.dims[a] as i64 {
                return false;
            }
        }
        if !self.any_solid {
            return true;
        }
        let row = self.cell(b);
        let (d0, plane) = (self.dims[0], self.dims[0] * self.dims[1]);
        [0, d0, plane, plane + d0]
            .iter()
            .all(|&o| self.node[row + o] != SOLID && self.node[row + o + 1] != SOLID)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use squeeze_lattice::{Duct, FluidConfig, GeometryConfig, Precision};

    const KERNELS: [Kernel; 3] = [Kernel::Peskin4, Kernel::Peskin3, Kernel::Linear];

    /// Deterministic pseudo-random numbers in [0, 1).
    fn rng(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn floor_is_the_library_floor() {
        let mut s = 3;
        let special = [
            0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 1e-300, -1e-300, 4.0e15, -4.0e15,
        ];
        let big = [
            4.5e15,
            -4.5e15,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let random = (0..100_000).map(|k| {
            let r = rng(&mut s) - 0.5;
            r * [1.0, 64.0, 1e6, 1e15][k % 4]
        });
        for x in special.into_iter().chain(big).chain(random) {
            assert_eq!(floor(x).to_bits(), x.floor().to_bits(), "floor({x:e})");
            let i = (x * 8.0).round() / 8.0;
            assert_eq!(floor(i).to_bits(), i.floor().to_bits(), "floor({i:e})");
        }
        assert!(floor(f64::NAN).is_nan());
    }

    #[test]
    fn weights_sum_to_one_and_first_moment_vanishes() {
        let mut s = 7;
        for k in KERNELS {
            let xs: Vec<f64> = (0..1000).map(|_| 3.0 + 10.0 * rng(&mut s)).collect();
            for x in xs.into_iter().chain([4.0, 7.5]) {
                let (base, w) = k.stencil_1d(x);
                let sum: f64 = w.iter().sum();
                let m1: f64 = w
                    .iter()
                    .enumerate()
                    .map(|(a, w)| w * ((base + a as i64) as f64 - x))
                    .sum();
                assert!((sum - 1.0).abs() < 1e-14, "{k:?} sum {sum} at {x}");
                assert!(m1.abs() < 1e-14, "{k:?} first moment {m1} at {x}");
                assert!(w.iter().all(|&w| w >= 0.0));
                // The same weights as phi at each node's distance (Peskin4 has its own form).
                for (a, w) in w.iter().enumerate().take(k.support()) {
                    let p = k.phi(x - (base + a as i64) as f64);
                    assert!((w - p).abs() < 1e-15, "{k:?} weight {a} at {x}: {w} vs {p}");
                }
                // The nodes outside the stencil would get zero weight.
                assert_eq!(k.phi(x - (base - 1) as f64), 0.0);
                assert_eq!(k.phi(x - (base + k.support() as i64) as f64), 0.0);
            }
            // Continuity at the piece boundaries and the edge of the support.
            for r in [0.5, 1.0, 1.5, 2.0] {
                let d = (k.phi(r - 1e-12) - k.phi(r + 1e-12)).abs();
                assert!(d < 1e-5, "{k:?} jumps by {d} at {r}");
            }
        }
        // Peskin's 4-point kernel: sum of squares 3/8 at any position.
        let (_, w) = Kernel::Peskin4.stencil_1d(4.3);
        assert!((w.iter().map(|w| w * w).sum::<f64>() - 0.375).abs() < 1e-14);
    }

    fn periodic_fluid(n: usize) -> Fluid {
        let geom = GeometryConfig::plain(n, n, n, Duct::Periodic)
            .resolve()
            .unwrap();
        let mut f = Fluid::from_config(&geom, &FluidConfig::default()).unwrap();
        f.enable_force_field();
        f
    }

    /// Window over a random cloud of points in a periodic box with a given velocity field.
    fn window_with(
        kernel: Kernel,
        fluid: &Fluid,
        pts: &[[f64; 3]],
        u: impl Fn([i64; 3]) -> [f64; 3],
    ) -> Window {
        let mut w = Window::default();
        w.fit(kernel, pts, fluid.geometry(), fluid.solid_mask());
        let [d0, d1, _] = w.dims;
        for cell in 0..w.len() {
            let p = [
                w.origin[0] + (cell % d0) as i64,
                w.origin[1] + ((cell / d0) % d1) as i64,
                w.origin[2] + (cell / (d0 * d1)) as i64,
            ];
            w.vel[cell] = u(p);
        }
        w
    }

    /// A 24 x 20 x 20 fluid: the square duct with a short neck (walls inside a window), or a
    /// periodic box.
    fn small_fluid(duct: Duct) -> Fluid {
        let mut g = GeometryConfig::plain(24, 20, 20, duct);
        if duct == Duct::Square {
            g.neck = squeeze_lattice::NeckKind::Finite;
            g.neck_radius = Some(5.5);
            g.neck_length = Some(8);
        }
        Fluid::from_config(&g.resolve().unwrap(), &FluidConfig::default()).unwrap()
    }

    #[test]
    fn refitting_after_small_moves_equals_a_fresh_fit() {
        // A window refitted as its points creep (within the same box the covered cells are
        // updated for the few stencils whose first node changed; now and then the box changes
        // and they are rebuilt) must hold what a fresh window fitted at the same points holds:
        // box, covered cells and ranges, stencils and their wall normalisation. Next to the
        // neck walls (normalisation below one) and in a periodic box.
        for duct in [Duct::Square, Duct::Periodic] {
            let fluid = small_fluid(duct);
            let mut s = 31;
            let mut pts = cloud(&mut s, 120, 4.0, 12.0);
            let drift = cloud(&mut s, 120, -0.03, 0.06);
            let mut w = Window::default();
            let (mut kept, mut rebuilt) = (0, 0);
            for step in 0..40 {
                let (before, moved) = (
                    (w.origin, w.dims),
                    w.bases
                        .iter()
                        .zip(&pts)
                        .any(|(b, p)| Stencil::new(Kernel::Peskin4, *p).base != *b),
                );
                w.fit(Kernel::Peskin4, &pts, fluid.geometry(), fluid.solid_mask());
                if step > 0 && moved {
                    if (w.origin, w.dims) == before {
                        kept += 1;
                    } else {
                        rebuilt += 1;
                    }
                }
                let mut fresh = Window::default();
                fresh.fit(Kernel::Peskin4, &pts, fluid.geometry(), fluid.solid_mask());
                assert_eq!(
                    (w.origin, w.dims),
                    (fresh.origin, fresh.dims),
                    "step {step}: box"
                );
                assert_eq!(w.need, fresh.need, "step {step}: covered cells");
                assert_eq!(w.cover, fresh.cover, "step {step}: covered ranges");
                for ((a, na, pa), (b, nb, pb)) in w.stencils.iter().zip(&fresh.stencils) {
                    assert_eq!((a.base, a.w, pa), (b.base, b.w, pb), "step {step}: stencil");
                    assert_eq!(na.to_bits(), nb.to_bits(), "step {step}: normalisation");
                }
                for (p, d) in pts.iter_mut().zip(&drift) {
                    for a in 0..3 {
                        p[a] += d[a];
                    }
                }
            }
            assert!(
                kept > 0 && rebuilt > 0,
                "{duct:?}: kept {kept}, rebuilt {rebuilt}"
            );
        }
    }

    fn cloud(seed: &mut u64, n: usize, lo: f64, span: f64) -> Vec<[f64; 3]> {
        (0..n)
            .map(|_| [0; 3].map(|_| lo + span * rng(seed)))
            .collect()
    }

    /// The fluid of the coupled-sequence tests: 20 x 14 x 14, a short neck in the square duct
    /// (walls inside the window), body-force driven, force field on.
    fn sequence_fluid(precision: Precision, duct: Duct) -> Fluid {
        let mut g = GeometryConfig::plain(20, 14, 14, duct);
        if duct == Duct::Square {
            g.neck = squeeze_lattice::NeckKind::Finite;
            g.neck_radius = Some(3.5);
            g.neck_length = Some(6);
        }
        let geom = g.resolve().unwrap();
        let cfg = FluidConfig {
            body_force: [1e-4, 0.0, 0.0],
            precision,
            ..FluidConfig::default()
        };
        let mut fluid = Fluid::from_config(&geom, &cfg).unwrap();
        fluid.enable_force_field();
        fluid
    }

    #[test]
    fn read_step_velocity_reports_a_nan() {
        // One NaN force at one point makes the collision's velocity NaN at the cells its
        // stencil covers: the largest speed the read returns is NaN (the stability guard's
        // cue), for either precision; finite forces give a finite speed.
        for precision in [Precision::F64, Precision::F32] {
            let mut fluid = sequence_fluid(precision, Duct::Periodic);
            let mut s = 5;
            let pts = cloud(&mut s, 30, 3.0, 8.0);
            let mut w = Window::default();
            for poison in [false, true] {
                let mut f = cloud(&mut s, pts.len(), -1e-3, 2e-3);
                if poison {
                    f[17][1] = f64::NAN;
                }
                w.clear_in(&mut fluid);
                w.fit(Kernel::Peskin4, &pts, fluid.geometry(), fluid.solid_mask());
                w.spread_to(Kernel::Peskin4, &pts, &f, &mut fluid);
                fluid.step();
                let vmax = w.read_step_velocity(&fluid);
                assert_eq!(vmax.is_nan(), poison, "{precision:?}: {vmax}");
            }
        }
    }

    #[test]
    fn step_velocity_is_the_sampled_velocity_before_the_step() {
        // The coupled step's sequence (clear, fit, spread, add, fluid step, read) with points
        // that move, in a duct with a neck (walls in the window) and a periodic box, f64 and
        // f32: the velocity the collision used equals the velocity sampled from the
        // populations just before the step, with the same field.
        for precision in [Precision::F64, Precision::F32] {
            for duct in [Duct::Square, Duct::Periodic] {
                let mut fluid = sequence_fluid(precision, duct);
                fluid.run(7);
                let mut s = 11;
                let mut pts = cloud(&mut s, 40, 3.0, 8.0);
                let mut w = Window::default();
                let tol = if precision == Precision::F64 {
                    1e-15
                } else {
                    1e-8
                };
                for step in 0..5 {
                    if step > 0 {
                        w.clear_in(&mut fluid);
                    }
                    for p in pts.iter_mut() {
                        p[0] += 0.3;
                    }
                    let f = cloud(&mut s, pts.len(), -1e-3, 2e-3);
                    w.fit(Kernel::Peskin4, &pts, fluid.geometry(), fluid.solid_mask());
                    w.spread(Kernel::Peskin4, &pts, &f);
                    w.add_to(&mut fluid);
                    w.sample_velocity(&fluid);
                    let before = w.vel.clone();
                    fluid.step();
                    let vmax = w.read_step_velocity(&fluid);
                    let mut largest: f64 = 0.0;
                    for (cell, (a, b)) in before.iter().zip(&w.vel).enumerate() {
                        for e in 0..3 {
                            assert!(
                                (a[e] - b[e]).abs() <= tol,
                                "{precision:?} {duct:?} step {step} cell {cell}: {a:?} vs {b:?}"
                            );
                        }
                        largest = largest.max((b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt());
                    }
                    assert!(before.iter().any(|v| v[0] != 0.0));
                    assert_eq!(vmax, largest);
                }
            }
        }
    }

    #[test]
    fn linear_field_is_interpolated_exactly() {
        let fluid = periodic_fluid(16);
        let mut s = 11;
        for k in KERNELS {
            let pts = cloud(&mut s, 50, 4.0, 8.0);
            let lin = |p: [i64; 3]| {
                let p = p.map(|v| v as f64);
                [
                    0.1 + 0.01 * p[0] - 0.02 * p[1],
                    -0.03 * p[2] + 0.004 * p[0],
                    0.5 + 0.007 * p[1],
                ]
            };
            let w = window_with(k, &fluid, &pts, lin);
            let mut out = vec![[0.0; 3]; pts.len()];
            w.interpolate(k, &pts, &mut out);
            for (p, u) in pts.iter().zip(&out) {
                let e = [
                    0.1 + 0.01 * p[0] - 0.02 * p[1],
                    -0.03 * p[2] + 0.004 * p[0],
                    0.5 + 0.007 * p[1],
                ];
                for a in 0..3 {
                    assert!((u[a] - e[a]).abs() < 1e-13, "{k:?}: {u:?} vs {e:?}");
                }
            }
        }
    }

    #[test]
    fn spreading_conserves_force_and_torque_and_is_adjoint_to_interpolation() {
        let fluid = periodic_fluid(20);
        let mut s = 5;
        for k in KERNELS {
            let pts = cloud(&mut s, 40, 5.0, 9.0);
            let forces = cloud(&mut s, 40, -1.0, 2.0);
            let mut w = window_with(k, &fluid, &pts, |_| [0.0; 3]);
            w.spread(k, &pts, &forces);
            let [d0, d1, _] = w.dims;
            let pos = |cell: usize| {
                [
                    (w.origin[0] + (cell % d0) as i64) as f64,
                    (w.origin[1] + ((cell / d0) % d1) as i64) as f64,
                    (w.origin[2] + (cell / (d0 * d1)) as i64) as f64,
                ]
            };
            let cross = |r: [f64; 3], f: [f64; 3]| {
                [
                    r[1] * f[2] - r[2] * f[1],
                    r[2] * f[0] - r[0] * f[2],
                    r[0] * f[1] - r[1] * f[0],
                ]
            };
            let (mut f_grid, mut t_grid, mut f_pts, mut t_pts) =
                ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
            for (cell, f) in w.force.iter().enumerate() {
                let t = cross(pos(cell), *f);
                for a in 0..3 {
                    f_grid[a] += f[a];
                    t_grid[a] += t[a];
                }
            }
            for (p, f) in pts.iter().zip(&forces) {
                let t = cross(*p, *f);
                for a in 0..3 {
                    f_pts[a] += f[a];
                    t_pts[a] += t[a];
                }
            }
            for a in 0..3 {
                assert!(
                    (f_grid[a] - f_pts[a]).abs() < 1e-12,
                    "{k:?} force {f_grid:?} vs {f_pts:?}"
                );
                assert!(
                    (t_grid[a] - t_pts[a]).abs() < 1e-11,
                    "{k:?} torque {t_grid:?} vs {t_pts:?}"
                );
            }
            // Adjoint: <u, S F> on the grid equals <I u, F> at the points for any u.
            let mut w2 = window_with(k, &fluid, &pts, |p| {
                let h = ((p[0] * 73856093) ^ (p[1] * 19349663) ^ (p[2] * 83492791)) as u64;
                let mut s = h;
                [rng(&mut s) - 0.5, rng(&mut s) - 0.5, rng(&mut s) - 0.5]
            });
            w2.spread(k, &pts, &forces);
            let lhs: f64 = w2
                .vel
                .iter()
                .zip(&w2.force)
                .map(|(u, f)| u[0] * f[0] + u[1] * f[1] + u[2] * f[2])
                .sum();
            let mut iu = vec![[0.0; 3]; pts.len()];
            w2.interpolate(k, &pts, &mut iu);
            let rhs: f64 = iu
                .iter()
                .zip(&forces)
                .map(|(u, f)| u[0] * f[0] + u[1] * f[1] + u[2] * f[2])
                .sum();
            assert!(
                (lhs - rhs).abs() < 1e-12 * lhs.abs().max(1.0),
                "{k:?}: {lhs} vs {rhs}"
            );
        }
    }

    #[test]
    fn parallel_spreading_is_bit_identical_to_a_serial_sweep() {
        // In a duct (cells next to the walls: the masked path) and a periodic box (no solid
        // cell in the window: the path without masks).
        for duct in [Duct::Square, Duct::Periodic] {
            spreading_matches_serial(duct);
        }
    }

    fn spreading_matches_serial(duct: Duct) {
        let geom = GeometryConfig::plain(24, 20, 20, duct).resolve().unwrap();
        let fluid = Fluid::from_config(&geom, &FluidConfig::default()).unwrap();
        let mut s = 17;
        let pts = cloud(&mut s, 300, 0.3, 18.0);
        let forces = cloud(&mut s, 300, -1.0, 2.0);
        let mut results = vec![];
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut w = Window::default();
            w.fit(Kernel::Peskin4, &pts, fluid.geometry(), fluid.solid_mask());
            pool.install(|| w.spread(Kernel::Peskin4, &pts, &forces));
            assert_eq!(w.any_solid, duct != Duct::Periodic);
            results.push(w);
        }
        // Serial reference in vertex order.
        let w = &results[0];
        let mut reference = vec![[0.0; 3]; w.len()];
        for (p, f) in pts.iter().zip(&forces) {
            let st = Stencil::new(Kernel::Peskin4, *p);
            let norm = w.fluid_norm(&st);
            for c in 0..st.n {
                for b in 0..st.n {
                    let row = w.cell([st.base[0], st.base[1] + b as i64, st.base[2] + c as i64]);
                    for a in 0..st.n {
                        if w.node[row + a] != SOLID {
                            let wbc = st.w[1][b] * st.w[2][c];
                            for k in 0..3 {
                                reference[row + a][k] += wbc * ((st.w[0][a] * norm) * f[k]);
                            }
                        }
                    }
                }
            }
        }
        for r in &results {
            for (x, y) in r.force.iter().zip(&reference) {
                assert_eq!(x.map(f64::to_bits), y.map(f64::to_bits));
            }
        }
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx_paths_give_the_baseline_bits() {
        if !avx() {
            return;
        }
        // A duct with a neck (masked rows) and a periodic box (whole rows).
        for duct in [Duct::Square, Duct::Periodic] {
            let fluid = small_fluid(duct);
            let mut s = 23;
            let pts = cloud(&mut s, 200, 1.3, 16.0);
            let forces = cloud(&mut s, 200, -1.0, 2.0);
            let mut w = window_with(Kernel::Peskin4, &fluid, &pts, |p| {
                [0, 1, 2].map(|a| ((p[a] * 7 + p[(a + 1) % 3] * 3) % 11) as f64 * 0.01 - 0.05)
            });
            assert_eq!(w.any_solid, duct == Duct::Square);
            for (k, p) in pts.iter().enumerate() {
                let plain = w.interpolate_body(Kernel::Peskin4, k, *p);
                // SAFETY: AVX was detected above.
                let wide = unsafe { w.interpolate_one_avx(Kernel::Peskin4, k, *p) };
                assert_eq!(plain.map(f64::to_bits), wide.map(f64::to_bits), "point {k}");
            }
            w.spread(Kernel::Peskin4, &pts, &forces);
            let [d0, d1, d2] = w.dims;
            let ctx = w.slab_ctx();
            let (mut a, mut b) = (vec![[1.0; 3]; 2 * d0 * d1], vec![[2.0; 3]; 2 * d0 * d1]);
            let mut any = false;
            for k in 0..d2 / 2 {
                ctx.accumulate(k, &mut a, (&w.stencils, &forces));
                // SAFETY: AVX was detected above.
                unsafe { ctx.accumulate_avx(k, &mut b, (&w.stencils, &forces)) };
                for (x, y) in a.iter().zip(&b) {
                    assert_eq!(x.map(f64::to_bits), y.map(f64::to_bits), "slab {k}");
                    any |= x != &[0.0; 3];
                }
            }
            assert!(any, "no force spread");
        }
    }

    /// The lattice's force field (as f64 bits) and forced spans.
    fn field_state(fluid: &mut Fluid) -> (Vec<u64>, Vec<(u32, u32)>) {
        fn go<T: Real>(l: &mut Lattice<T>) -> (Vec<u64>, Vec<(u32, u32)>) {
            let (field, spans) = l.force_field_rows_mut();
            (
                field.iter().map(|v| v.to_f64().to_bits()).collect(),
                spans.iter().map(|s| (s.lo, s.hi)).collect(),
            )
        }
        match fluid {
            Fluid::F64(l) => go(l),
            Fluid::F32(l) => go(l),
        }
    }

    #[test]
    fn fused_spreading_equals_spread_then_add() {
        // A duct with a neck (walls in the window), a periodic box the window fits in (rows
        // added in parallel) and one it does not (the window wraps onto itself in y and z:
        // rows added serially); f64 and f32; two rounds, the second after a clear and a move.
        let cases = [
            (Duct::Square, 0.3, 17.0),
            (Duct::Periodic, 2.3, 9.0),
            (Duct::Periodic, 0.3, 18.0),
        ];
        for (duct, lo, span) in cases {
            for precision in [Precision::F64, Precision::F32] {
                let mut s = 5;
                let pts = cloud(&mut s, 200, lo, span);
                let forces = cloud(&mut s, 200, -1.0, 2.0);
                let moved: Vec<[f64; 3]> = pts.iter().map(|p| p.map(|c| c + 0.7)).collect();
                let fresh = || {
                    let mut g = GeometryConfig::plain(24, 20, 20, duct);
                    if duct == Duct::Square {
                        g.neck = squeeze_lattice::NeckKind::Finite;
                        g.neck_radius = Some(5.5);
                        g.neck_length = Some(8);
                    }
                    let cfg = FluidConfig {
                        precision,
                        ..FluidConfig::default()
                    };
                    let mut f = Fluid::from_config(&g.resolve().unwrap(), &cfg).unwrap();
                    f.enable_force_field();
                    f
                };
                let (mut a, mut b) = (fresh(), fresh());
                let (mut wa, mut wb) = (Window::default(), Window::default());
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(3)
                    .build()
                    .unwrap();
                for (round, p) in [&pts, &moved].into_iter().enumerate() {
                    if round > 0 {
                        wa.clear_in(&mut a);
                        wb.clear_in(&mut b);
                    }
                    wa.fit(Kernel::Peskin4, p, a.geometry(), a.solid_mask());
                    wb.fit(Kernel::Peskin4, p, b.geometry(), b.solid_mask());
                    wa.spread(Kernel::Peskin4, p, &forces);
                    wa.add_to(&mut a);
                    pool.install(|| wb.spread_to(Kernel::Peskin4, p, &forces, &mut b));
                    let (sa, sb) = (field_state(&mut a), field_state(&mut b));
                    let case = format!("{duct:?} {lo} {precision:?} round {round}");
                    assert!(sa.0.iter().any(|&v| v != 0), "{case}: no force");
                    assert!(sa.1.iter().any(|s| s.0 < s.1), "{case}: no span");
                    assert_eq!(sa.0, sb.0, "{case}: field");
                    assert_eq!(sa.1, sb.1, "{case}: spans");
                }
            }
        }
    }

    #[test]
    fn fused_spreading_of_a_window_fitted_elsewhere_is_serial() {
        // A window mapped on a small periodic box (planes z and z + 4 hold the same nodes),
        // spread onto a lattice of another size: the fused call must not add in parallel, and
        // gives what spread + add_to give.
        let small = GeometryConfig::plain(12, 12, 4, Duct::Periodic)
            .resolve()
            .unwrap();
        let big = GeometryConfig::plain(12, 12, 8, Duct::Periodic)
            .resolve()
            .unwrap();
        let small = Fluid::from_config(&small, &FluidConfig::default()).unwrap();
        let fresh = || {
            let mut f = Fluid::from_config(&big, &FluidConfig::default()).unwrap();
            f.enable_force_field();
            f
        };
        let mut s = 9;
        let pts = cloud(&mut s, 60, 3.0, 5.0);
        let forces = cloud(&mut s, 60, -1.0, 2.0);
        let (mut a, mut b) = (fresh(), fresh());
        let mut w = Window::default();
        w.fit(Kernel::Peskin4, &pts, small.geometry(), small.solid_mask());
        assert!(
            w.dims[2] > 4,
            "the window must wrap onto itself in the small box"
        );
        w.spread(Kernel::Peskin4, &pts, &forces);
        w.add_to(&mut a);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        pool.install(|| w.spread_to(Kernel::Peskin4, &pts, &forces, &mut b));
        assert_eq!(field_state(&mut a), field_state(&mut b));
    }

    #[test]
    fn spreading_wraps_periodically_and_renormalises_at_walls() {
        // A point next to the x wrap of a periodic box: the force lands on both ends.
        let mut fluid = periodic_fluid(12);
        let pts = [[0.3, 6.0, 6.0]];
        let f = [[1.0, -2.0, 0.5]];
        let mut w = Window::default();
        w.fit(Kernel::Peskin4, &pts, fluid.geometry(), fluid.solid_mask());
        w.spread(Kernel::Peskin4, &pts, &f);
        w.add_to(&mut fluid);
        let Fluid::F64(l) = &fluid else {
            unreachable!()
        };
        let len = l.force_field().len() / 3;
        let total: [f64; 3] =
            [0, 1, 2].map(|a| l.force_field()[a * len..(a + 1) * len].iter().sum());
        for a in 0..3 {
            assert!((total[a] - f[0][a]).abs() < 1e-14);
        }
        assert!(
            l.force_at(l.index(11, 6, 6))[0] > 0.0,
            "wrapped node x = -1 -> 11 gets force"
        );
        // Next to a duct wall: the stencil reaches solid nodes; the force goes to the fluid nodes
        // only, all of it.
        let geom = GeometryConfig::plain(12, 10, 10, Duct::Square)
            .resolve()
            .unwrap();
        let mut fl = Fluid::from_config(&geom, &FluidConfig::default()).unwrap();
        fl.enable_force_field();
        let pts = [[5.0, 0.2, 4.5]];
        w.fit(Kernel::Peskin4, &pts, fl.geometry(), fl.solid_mask());
        w.spread(Kernel::Peskin4, &pts, &f);
        w.add_to(&mut fl);
        let Fluid::F64(l) = &fl else { unreachable!() };
        let stride = l.force_field().len() / 3;
        for a in 0..3 {
            let sa: f64 = l.force_field()[a * stride..(a + 1) * stride].iter().sum();
            assert!((sa - f[0][a]).abs() < 1e-14, "{sa} vs {}", f[0][a]);
        }
        for n in 0..l.len() {
            if l.is_solid(n) {
                assert_eq!(l.force_at(n), [0.0; 3]);
            }
        }
        // Interpolation uses the same fluid nodes: a uniform fluid velocity is reproduced
        // exactly next to the wall (zero-velocity solid nodes would lower it).
        for v in w.vel.iter_mut() {
            *v = [0.01, 0.0, 0.0];
        }
        let mut u = [[0.0; 3]];
        w.interpolate(Kernel::Peskin4, &pts, &mut u);
        assert!((u[0][0] - 0.01).abs() < 1e-16, "{:?}", u[0]);
        w.clear_in(&mut fl);
        let Fluid::F64(l) = &fl else { unreachable!() };
        assert!(l.force_field().iter().all(|&v| v == 0.0));
    }

    #[test]
    fn all_fluid_around_implies_no_solid_fraction() {
        // A square duct with a neck: points in the open, near walls and inside them.
        let mut g = GeometryConfig::plain(16, 12, 12, Duct::Square);
        g.neck = squeeze_lattice::NeckKind::Finite;
        g.neck_radius = Some(3.0);
        g.neck_length = Some(5);
        let geom = g.resolve().unwrap();
        let fluid = Fluid::from_config(&geom, &FluidConfig::default()).unwrap();
        let mut s = 11;
        let pts = cloud(&mut s, 400, 0.5, 10.5);
        let mut w = Window::default();
        w.fit(Kernel::Peskin4, &pts, fluid.geometry(), fluid.solid_mask());
        let (mut clear, mut near) = (0, 0);
        for p in &pts {
            let (sf, g) = crate::coupled::solid_fraction_grad(fluid.geometry(), *p);
            if w.all_fluid_around(*p) {
                clear += 1;
                assert!(sf == 0.0 && g == [0.0; 3], "{p:?}: {sf} {g:?}");
            } else {
                near += 1;
            }
        }
        assert!(clear > 50 && near > 50, "{clear} clear, {near} near a wall");
        // Outside the window: never claimed clear.
        assert!(!w.all_fluid_around([w.origin[0] as f64 - 3.0, 6.0, 6.0]));
    }

    #[test]
    fn fast_velocity_matches_lattice_moments() {
        // A slit with moving walls, a body force and a force field: every phase and pattern.
        for (pattern, precision) in [
            (Pattern::Aa, Precision::F64),
            (Pattern::Aa, Precision::F32),
            (Pattern::Ab, Precision::F64),
        ] {
            for duct in [Duct::Slit, Duct::Square] {
                let mut g = GeometryConfig::plain(9, 7, 8, duct);
                if duct == Duct::Slit {
                    g.wall_velocity = Some([0.01, 0.002, 0.0]);
                } else {
                    g.neck = squeeze_lattice::NeckKind::Finite;
                    g.neck_radius = Some(2.5);
                    g.neck_length = Some(3);
                }
                let geom = g.resolve().unwrap();
                let cfg = FluidConfig {
                    body_force: [1e-4, 0.0, 2e-5],
                    pattern,
                    precision,
                    ..FluidConfig::default()
                };
                let mut fluid = Fluid::from_config(&geom, &cfg).unwrap();
                fluid.enable_force_field();
                let mut s = 3;
                for n in 0..fluid.len() {
                    fluid.add_force(
                        n,
                        [1e-4 * (rng(&mut s) - 0.5), 1e-4 * (rng(&mut s) - 0.5), 0.0],
                    );
                }
                let pts = cloud(&mut s, 6, 1.0, 5.0);
                let mut win = Window::default();
                for step in 0..4 {
                    win.fit(Kernel::Peskin4, &pts, fluid.geometry(), fluid.solid_mask());
                    win.sample_velocity(&fluid);
                    let (mut checked, mut interior) = (0, 0);
                    for (cell, v) in win.vel.iter().enumerate() {
                        if !win.need[cell] {
                            continue;
                        }
                        let e = match win.node[cell] {
                            SOLID => continue,
                            n => fluid.velocity(n as usize),
                        };
                        checked += 1;
                        // Cells of the vectorised path (interior, away from the x ends).
                        let n = win.node[cell] as usize;
                        let x = n % fluid.geometry().nx;
                        if fluid.inner_mask()[n] && x >= 1 && x + 1 < fluid.geometry().nx {
                            interior += 1;
                        }
                        for c in 0..3 {
                            assert!(
                                (v[c] - e[c]).abs() < 1e-15,
                                "window {pattern:?} {duct:?} step {step}: {v:?} vs {e:?}"
                            );
                        }
                    }
                    assert!(checked > 50);
                    if duct == Duct::Slit {
                        assert!(
                            interior > 20 && interior < checked,
                            "{interior} of {checked}"
                        );
                    }
                    for n in 0..fluid.len() {
                        let a = fluid.velocity(n);
                        let b = fast_velocity(&fluid, n);
                        for c in 0..3 {
                            assert!(
                                (a[c] - b[c]).abs() < 1e-15,
                                "{pattern:?} {duct:?} step {step} node {n}: {a:?} vs {b:?}"
                            );
                        }
                    }
                    fluid.step();
                }
                let m = max_fluid_speed(&fluid);
                let m2 = (0..fluid.len())
                    .filter(|&n| !fluid.is_solid(n))
                    .map(|n| {
                        let u = fluid.velocity(n);
                        (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt()
                    })
                    .fold(0.0, f64::max);
                assert!((m - m2).abs() < 1e-15);
            }
        }
    }
}
