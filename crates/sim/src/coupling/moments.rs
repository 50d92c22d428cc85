//! Density and velocity of lattice nodes read straight from the raw populations (the layout of
//! `Lattice::populations` at the current time), for whole-lattice reports and the window's
//! sampling.

use rayon::prelude::*;
use squeeze_lattice::d3q19::{C, Q, W};
use squeeze_lattice::{Lattice, Real, Slots};

/// How the lattice's storage is read at the current time (see `Lattice::populations`).
#[derive(Clone, Copy)]
pub(super) struct Layout<'a> {
    pub(super) nx: usize,
    pub(super) ny: usize,
    pub(super) nz: usize,
    /// Distance between the components of the force field and the step velocity, which keep
    /// the box numbering (`Lattice::field_stride`).
    pub(super) fstride: usize,
    pub(super) py: bool,
    pub(super) pz: bool,
    /// Populations sit in the node's own slots (`Slots::local`).
    pub(super) local: bool,
    /// Where a node's populations are stored, and the slots to read for a gathered or
    /// bounced population.
    pub(super) slots: Slots<'a>,
    /// Where the storage of every row starts in x (`NodeMap::shift`).
    shift: usize,
}

impl<'a> Layout<'a> {
    pub(super) fn of<T: Real>(l: &'a Lattice<T>) -> Self {
        let g = l.geometry();
        let (py, pz) = g.periodic_yz();
        let slots = l.slots();
        Layout {
            nx: g.nx,
            ny: g.ny,
            nz: g.nz,
            fstride: l.field_stride(),
            py,
            pz,
            local: slots.local,
            slots,
            shift: slots.map().shift(),
        }
    }
    /// Whether node x and its neighbours x - 1 and x + 1 lie, in this order, at consecutive
    /// storage indices and consecutive box indices: away from the x ends and from the seam where
    /// the storage of a row starts.
    #[inline]
    pub(super) fn seam_free(&self, x: usize) -> bool {
        x >= 1 && x + 1 < self.nx && x != self.shift && x + 1 != self.shift
    }
}

pub(super) fn yw_of(y: i64, lay: &Layout) -> usize {
    (if lay.py {
        y.rem_euclid(lay.ny as i64)
    } else {
        y
    }) as usize
}
pub(super) fn zw_of(z: i64, lay: &Layout) -> usize {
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
pub(super) fn prefetch<T>(v: &[T], i: usize) {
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
pub(super) fn wrap1(v: i64, n: usize) -> i64 {
    if v < 0 {
        v + n as i64
    } else if v >= n as i64 {
        v - n as i64
    } else {
        v
    }
}

/// Cells summed together by [`moments`].
pub(super) const LANES: usize = 8;

/// `[rho, jx, jy, jz]` of `n <= LANES` consecutive cells whose population `i` sits at
/// `f[starts[i] + k .. + n]`: per cell the sums of `Lattice::moments`, in its order (so the same
/// values), with the cells side by side in vector registers. Compiled for the instruction set
/// the lattice kernels use.
#[inline]
pub(super) fn moments<T: Real>(
    f: &[T],
    starts: &[usize; Q],
    k: usize,
    n: usize,
) -> [[f64; LANES]; 4] {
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
pub(super) fn node_moments<T: Real>(
    l: &Lattice<T>,
    lay: &Layout,
    node: usize,
    xyz: [usize; 3],
) -> (f64, [f64; 3]) {
    let f = l.raw();
    let solid = l.solid_mask();
    let mut pop = W;
    if lay.local {
        for (i, p) in pop.iter_mut().enumerate() {
            *p += f[lay.slots.at(i, node)].to_f64();
        }
    } else {
        let geom = l.geometry();
        let [x, y, z] = xyz.map(|v| v as i64);
        for i in 0..Q {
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
                    let slot = lay.slots.bounced(i);
                    pop[i] += f[lay.slots.at(slot, node)].to_f64();
                }
                Some(n) => {
                    let slot = lay.slots.gathered(i);
                    pop[i] += f[lay.slots.at(slot, n)].to_f64();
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
            *fa += field[a * lay.fstride + node].to_f64();
        }
    }
    (rho, [0, 1, 2].map(|a| (j[a] + 0.5 * force[a]) / rho))
}

/// The larger of two values, NaN if either is NaN (`f64::max` would drop a NaN).
#[inline]
pub(super) fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// Largest fluid speed over the whole lattice (NaN if any velocity is NaN).
pub fn max_fluid_speed<T: Real>(l: &Lattice<T>) -> f64 {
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

/// Density and velocity of every node (rest state at solid nodes), x fastest.
pub fn fluid_fields<T: Real>(l: &Lattice<T>) -> (Vec<f64>, Vec<[f64; 3]>) {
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

/// Velocity of a node computed the fast way (tests compare it with `Lattice::velocity`).
pub fn fast_velocity<T: Real>(l: &Lattice<T>, node: usize) -> [f64; 3] {
    if l.is_solid(node) {
        return [0.0; 3];
    }
    let lay = Layout::of(l);
    node_moments(l, &lay, node, l.coords(node)).1
}
