//! The fluid velocity at the window's covered cells: sampled from the populations, or read from
//! the velocity the lattice's last collision stored.

use rayon::prelude::*;
use squeeze_lattice::d3q19::{C, Q, W};
use squeeze_lattice::{Lattice, Real};

use super::moments::{moments, nan_max, prefetch, wrap1, yw_of, zw_of, Layout, LANES};
use super::window::{Window, SOLID};

impl Window {
    /// Evaluates the fluid velocity at every window cell a stencil covers (the wall velocity at
    /// solid cells). Rows are processed population by population, so that each population is
    /// read as a contiguous run (memory-level parallelism), with the same summation order as
    /// `Lattice::moments`.
    pub fn sample_velocity<T: Real>(&mut self, l: &Lattice<T>) {
        self.sample(l)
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
    pub fn read_step_velocity<T: Real>(&mut self, l: &Lattice<T>) -> f64 {
        let w = self;
        let (u, stride) = (l.step_velocity(), l.field_stride());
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

    pub(super) fn sample<T: Real>(&mut self, l: &Lattice<T>) {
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
            w.fast.extend(
                w.node.iter().map(|&n| {
                    n != SOLID && inner[n as usize] && lay.seam_free(n as usize % lay.nx)
                }),
            );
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
                    *fe += field[e * lay.fstride + n].to_f64();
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
                        (lay.slots.gathered(i), src_row[i])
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
                        // (A row without fluid gives an index out of range, ignored.)
                        let xu = xw as usize;
                        let at = lay.slots.row_start(slot, base / lay.nx, xu) + xw as isize;
                        prefetch(f, at as usize);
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
                            lay.slots.at(i, n0)
                        } else {
                            let slot = lay.slots.gathered(i);
                            // Interior cells have every source row (no wall beyond them); the
                            // source x lies in the same piece of the row's storage as xa.
                            let r = src_row[i].expect("an interior cell has all neighbours");
                            let xs = (xa as i64 - C[i][0] as i64) as usize;
                            (lay.slots.row_start(slot, r / lay.nx, xs) + xs as isize) as usize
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
                        for a in 0..m {
                            if !live(a) {
                                continue;
                            }
                            let n = nodes[cells.start + a] as usize;
                            let p = if lay.local {
                                W[i] + f[lay.slots.at(i, n)].to_f64()
                            } else {
                                let mut x = x0 + start + a;
                                while x >= lay.nx {
                                    x -= lay.nx;
                                }
                                let src = src_row[i]
                                    .map(|r| r + wrap1(x as i64 - c[0] as i64, lay.nx) as usize);
                                match src {
                                    Some(sn) if !solid[sn] => {
                                        let slot = lay.slots.gathered(i);
                                        W[i] + f[lay.slots.at(slot, sn)].to_f64()
                                    }
                                    // Bounce-back, with the association of Lattice::populations.
                                    _ => {
                                        let slot = lay.slots.bounced(i);
                                        (W[i] + wall_cu[i]) + f[lay.slots.at(slot, n)].to_f64()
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
}
