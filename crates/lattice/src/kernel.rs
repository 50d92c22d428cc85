//! The fused collide kernel, stated once for a register of nodes.
//!
//! Collision: two-relaxation-time (TRT) with Guo forcing; BGK is the special case
//! omega^- = omega^+. For every velocity pair (i, i') with c_i' = -c_i and weight w:
//!
//! ```text
//! f^+ = (f_i + f_i')/2,      f^- = (f_i - f_i')/2
//! feq^+ = w rho (1 + 9/2 (c.u)^2 - 3/2 u^2),   feq^- = 3 w rho c.u
//! S^+ = (1 - omega^+/2) w (9 (c.u)(c.F) - 3 u.F),   S^- = (1 - omega^-/2) 3 w c.F
//! f_i*  = f_i  - omega^+ (f^+ - feq^+) - omega^- (f^- - feq^-) + S^+ + S^-
//! f_i'* = f_i' - omega^+ (f^+ - feq^+) + omega^- (f^- - feq^-) + S^+ - S^-
//! ```
//!
//! with rho = sum f, u = (sum f c + F/2)/rho (Guo's half-force correction). Populations are held as
//! deviations f - w from the rest state; dropping w from both sides leaves the algebra unchanged
//! with rho - 1 in place of rho in feq^+'s leading term. In f32 this keeps small velocities from
//! being lost to round-off.
//!
//! For speed the two updates are regrouped (exactly, not approximately) as
//!
//! ```text
//! even = w [P + c.u (R c.u + 9 s^+ c.F)] - omega^+ f^+,   odd = w [Q c.u + 3 s^- c.F] - omega^- f^-
//! P = omega^+ (rho - 1 - 3/2 rho u^2) - 3 s^+ u.F,   R = 9/2 omega^+ rho,   Q = 3 omega^- rho
//! ```
//!
//! (s^+- = 1 - omega^+-/2) so a pair costs about a dozen vector operations; `tests::matches_reference`
//! checks the regrouping against the textbook form above.

use crate::d3q19::{opposite, PAIRS, Q, W};
use crate::real::Real;
use crate::simd::Simd;

/// Relaxation parameters, in the storage precision.
#[derive(Clone, Copy, Debug)]
pub struct Params<T> {
    pub omega_plus: T,
    pub omega_minus: T,
    /// 1 - omega^+/2.
    pub src_plus: T,
    /// 1 - omega^-/2.
    pub src_minus: T,
    /// Uniform body force density.
    pub body: [T; 3],
}

impl<T: Real> Params<T> {
    pub fn new(omega_plus: f64, omega_minus: f64, body: [f64; 3]) -> Self {
        Params {
            omega_plus: T::from_f64(omega_plus),
            omega_minus: T::from_f64(omega_minus),
            src_plus: T::from_f64(1.0 - 0.5 * omega_plus),
            src_minus: T::from_f64(1.0 - 0.5 * omega_minus),
            body: body.map(T::from_f64),
        }
    }
}

/// Per-sweep constants, splatted once.
#[derive(Clone, Copy)]
pub struct Consts<S> {
    one: S,
    half: S,
    c15: S,
    omp: S,
    one_minus_omp: S,
    homp: S,
    homm: S,
    srp3: S,
    r45: S,
    q3: S,
    w: [S; 3],
    body: [S; 3],
    /// 9 s^+ w c.F and 3 s^- w c.F of the body force, per pair (used without a force field).
    cf9w: [S; PAIRS + 1],
    cf3w: [S; PAIRS + 1],
    srp9: S,
    srm3: S,
}

impl<S: Simd> Consts<S> {
    #[inline(always)]
    pub fn new(p: &Params<S::Scalar>) -> Self {
        let s = |v: f64| S::splat(S::Scalar::from_f64(v));
        let omp = p.omega_plus.to_f64();
        let omm = p.omega_minus.to_f64();
        let srp = p.src_plus.to_f64();
        let srm = p.src_minus.to_f64();
        // c.F w of the body force per pair, in the storage precision and in the order the
        // forced path of `collide` computes it from a force field of zero, so that a node in a
        // forced row with no force of its own gets exactly the unforced result.
        let t = S::Scalar::from_f64;
        let [bx, by, bz] = p.body;
        let cf = [
            t(0.0),
            bx,
            by,
            bz,
            bx + by,
            bx - by,
            bx + bz,
            bx - bz,
            by + bz,
            by - bz,
        ];
        let (srp9, srm3) = (t(9.0 * srp), t(3.0 * srm));
        let mut cf9w = [s(0.0); PAIRS + 1];
        let mut cf3w = [s(0.0); PAIRS + 1];
        for k in 1..=PAIRS {
            let cfw = cf[k] * t(if k <= 3 { W[1] } else { W[4] });
            cf9w[k] = S::splat(srp9 * cfw);
            cf3w[k] = S::splat(srm3 * cfw);
        }
        Consts {
            one: s(1.0),
            half: s(0.5),
            c15: s(1.5),
            omp: s(omp),
            one_minus_omp: s(1.0 - omp),
            homp: s(0.5 * omp),
            homm: s(0.5 * omm),
            srp3: s(3.0 * srp),
            r45: s(4.5 * omp),
            q3: s(3.0 * omm),
            w: [s(W[0]), s(W[1]), s(W[4])],
            body: p.body.map(S::splat),
            cf9w,
            cf3w,
            srp9: s(9.0 * srp),
            srm3: s(3.0 * srm),
        }
    }
}

/// Where the collision finds a register's 19 incoming populations and puts the outgoing ones.
///
/// The collision reads every population twice: once for the moments, once for the update of
/// its pair. An array `[S; Q]` answers both from registers; a lattice register ([`Streams`])
/// loads again from memory (a hit in L1) rather than holding 19 values across the moment pass,
/// which does not fit in 16 vector registers and made the compiler spill most of them to the
/// stack and back.
pub trait Populations<S> {
    /// Incoming population `i` (as a deviation f_i - w_i).
    fn get(&self, i: usize) -> S;
    /// Outgoing population `i`. Called once per direction, after every `get` of that direction's
    /// pair (so a sink may write where the pair was read from).
    fn set(&mut self, i: usize, v: S);
}

impl<S: Copy> Populations<S> for [S; Q] {
    #[inline(always)]
    fn get(&self, i: usize) -> S {
        self[i]
    }
    #[inline(always)]
    fn set(&mut self, i: usize, v: S) {
        self[i] = v
    }
}

/// A register of `n` consecutive nodes in the lattice's arrays: population i is read from
/// `src[i] + x` and written to `dst[i] + x` (the first `n` lanes when `PARTIAL`).
///
/// The streaming pattern guarantees that the two slots a pair writes are the two it reads, so
/// storing a pair never overwrites another pair's input. In the in-place (AA) pattern they are
/// the same two slots crossed over, `dst[i] = src[opposite(i)]` (`in_place`): the store then
/// uses the address the load used (one pointer per direction, not two).
pub struct Streams<'a, S: Simd, const PARTIAL: bool> {
    pub src: &'a [*mut S::Scalar; Q],
    pub dst: &'a [*mut S::Scalar; Q],
    pub in_place: bool,
    pub x: usize,
    pub n: usize,
}

impl<S: Simd, const PARTIAL: bool> Populations<S> for Streams<'_, S, PARTIAL> {
    #[inline(always)]
    fn get(&self, i: usize) -> S {
        let p = self.src[i].wrapping_add(self.x);
        // SAFETY: the constructor's caller vouches for the slots (see `lattice::block`).
        unsafe {
            if PARTIAL {
                S::load_partial(p, self.n)
            } else {
                S::load(p)
            }
        }
    }
    #[inline(always)]
    fn set(&mut self, i: usize, v: S) {
        let to = if self.in_place {
            self.src[opposite(i)]
        } else {
            self.dst[i]
        };
        let p = to.wrapping_add(self.x);
        // SAFETY: as for `get`.
        unsafe {
            if PARTIAL {
                v.store_partial(p, self.n)
            } else {
                v.store(p)
            }
        }
    }
}

/// The density deviation `sum f`, the density, its inverse and the momentum `sum f c` (no
/// force) of a register.
#[derive(Clone, Copy)]
pub struct Moments<S> {
    pub drho: S,
    pub rho: S,
    pub inv: S,
    pub j: [S; 3],
}

/// The moments of a register of nodes, summed over the pairs' sums and differences in balanced
/// trees (a chain of 18 additions was the longest dependency of the kernel).
#[inline(always)]
pub fn moments<S: Simd>(f: &impl Populations<S>, k: &Consts<S>) -> Moments<S> {
    // Each pair written out, so that every index is a constant. (A macro, not a closure: a
    // closure is not always inlined into the instruction-set specific caller, and then runs
    // without that instruction set.)
    macro_rules! pair_moments {
        ($i:literal) => {{
            let (a, b) = (f.get($i), f.get($i + PAIRS));
            (a + b, a - b)
        }};
    }
    let (s1, d1) = pair_moments!(1);
    let (s2, d2) = pair_moments!(2);
    let (s3, d3) = pair_moments!(3);
    let (s4, d4) = pair_moments!(4);
    let (s5, d5) = pair_moments!(5);
    let (s6, d6) = pair_moments!(6);
    let (s7, d7) = pair_moments!(7);
    let (s8, d8) = pair_moments!(8);
    let (s9, d9) = pair_moments!(9);
    let drho = ((s1 + s2) + (s3 + s4)) + ((s5 + s6) + (s7 + s8)) + (s9 + f.get(0));
    let rho = k.one + drho;
    Moments {
        drho,
        rho,
        inv: k.one.div(rho),
        j: [
            (d1 + d4) + (d5 + (d6 + d7)),
            (d2 + d4) + ((d8 + d9) - d5),
            (d3 + d6) + ((d8 - d7) - d9),
        ],
    }
}

/// Collides one register of nodes: `f` gives the incoming deviations f_i - w_i and receives
/// f_i* - w_i. `extra` is the per-node force density on top of the body force, when a force
/// field is in use (`FIELD`). Returns the velocity u = (sum f c + F/2)/rho the collision used
/// (callers that do not store it pay nothing: the function is inlined).
#[inline(always)]
pub fn collide<S: Simd, const FIELD: bool>(
    f: &mut impl Populations<S>,
    extra: &[S; 3],
    k: &Consts<S>,
) -> [S; 3] {
    let m = moments(f, k);
    relax::<S, FIELD>(f, m, extra, k)
}

/// The collision given the register's moments (taken by [`moments`] from the same `f`): see
/// [`collide`]. Split so that a sweep can take the next register's moments (its loads and the
/// division) before it relaxes the current one, which gives the core independent work.
#[inline(always)]
pub fn relax<S: Simd, const FIELD: bool>(
    f: &mut impl Populations<S>,
    m: Moments<S>,
    extra: &[S; 3],
    k: &Consts<S>,
) -> [S; 3] {
    let (drho, rho, inv, [jx, jy, jz]) = (m.drho, m.rho, m.inv, m.j);
    let force = if FIELD {
        [
            k.body[0] + extra[0],
            k.body[1] + extra[1],
            k.body[2] + extra[2],
        ]
    } else {
        k.body
    };
    let u = [
        k.half.mul_add(force[0], jx) * inv,
        k.half.mul_add(force[1], jy) * inv,
        k.half.mul_add(force[2], jz) * inv,
    ];
    let usq = u[0].mul_add(u[0], u[1].mul_add(u[1], u[2] * u[2]));
    let uf = u[0].mul_add(force[0], u[1].mul_add(force[1], u[2] * force[2]));
    // P = omega+ (drho - 3/2 rho u^2) - 3 s+ u.F,  R = 9/2 omega+ rho,  Q = 3 omega- rho.
    let base = (k.c15 * rho).neg_mul_add(usq, drho);
    let p = k.srp3.neg_mul_add(uf, k.omp * base);
    let r = k.r45 * rho;
    let q = k.q3 * rho;
    let f0 = f.get(0);
    f.set(0, k.one_minus_omp.mul_add(f0, k.w[0] * p));
    let g1 = (k.w[1] * p, k.w[1] * r, k.w[1] * q);
    let g2 = (k.w[2] * p, k.w[2] * r, k.w[2] * q);
    // One velocity pair; written out nine times (by the macro) so that every index is a constant.
    // The pair is read again here (from registers, or from L1 for a lattice register).
    macro_rules! pair {
        ($i:literal, $g:ident, $wi:literal, $cu:expr, $cf:expr) => {{
            let (wp, wr, wq) = $g;
            let cu = $cu;
            let (cf9w, cf3w) = if FIELD {
                let cfw = $cf * k.w[$wi];
                (k.srp9 * cfw, k.srm3 * cfw)
            } else {
                (k.cf9w[$i], k.cf3w[$i])
            };
            let a = f.get($i);
            let b = f.get($i + PAIRS);
            let even = k
                .homp
                .neg_mul_add(a + b, cu.mul_add(wr.mul_add(cu, cf9w), wp));
            let odd = k.homm.neg_mul_add(a - b, wq.mul_add(cu, cf3w));
            f.set($i, a + even + odd);
            f.set($i + PAIRS, b + even - odd);
        }};
    }
    let (ux, uy, uz) = (u[0], u[1], u[2]);
    let (fx, fy, fz) = (force[0], force[1], force[2]);
    pair!(1, g1, 1, ux, fx);
    pair!(2, g1, 1, uy, fy);
    pair!(3, g1, 1, uz, fz);
    pair!(4, g2, 2, ux + uy, fx + fy);
    pair!(5, g2, 2, ux - uy, fx - fy);
    pair!(6, g2, 2, ux + uz, fx + fz);
    pair!(7, g2, 2, ux - uz, fx - fz);
    pair!(8, g2, 2, uy + uz, fy + fz);
    pair!(9, g2, 2, uy - uz, fy - fz);
    u
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::d3q19::{C, CS2};

    /// The textbook TRT-Guo update in f64 on full populations.
    fn reference(f: &[f64; Q], force: [f64; 3], omp: f64, omm: f64) -> [f64; Q] {
        let rho: f64 = f.iter().sum();
        let mut u = [0.0; 3];
        for i in 0..Q {
            for a in 0..3 {
                u[a] += f[i] * C[i][a] as f64;
            }
        }
        let u = [0, 1, 2].map(|a| (u[a] + 0.5 * force[a]) / rho);
        let feq = crate::d3q19::equilibrium(rho, u);
        let mut s = [0.0; Q];
        for i in 0..Q {
            let c = C[i].map(|v| v as f64);
            let cu = c[0] * u[0] + c[1] * u[1] + c[2] * u[2];
            let cf = c[0] * force[0] + c[1] * force[1] + c[2] * force[2];
            let uf = u[0] * force[0] + u[1] * force[1] + u[2] * force[2];
            s[i] = W[i] * ((cf - uf) / CS2 + cu * cf / (CS2 * CS2));
        }
        let mut out = [0.0; Q];
        for i in 0..Q {
            let o = crate::d3q19::opposite(i);
            let fp = 0.5 * (f[i] + f[o]);
            let fm = 0.5 * (f[i] - f[o]);
            let ep = 0.5 * (feq[i] + feq[o]);
            let em = 0.5 * (feq[i] - feq[o]);
            let sp = 0.5 * (s[i] + s[o]);
            let sm = 0.5 * (s[i] - s[o]);
            out[i] = f[i] - omp * (fp - ep) - omm * (fm - em)
                + (1.0 - 0.5 * omp) * sp
                + (1.0 - 0.5 * omm) * sm;
        }
        out
    }

    #[test]
    fn matches_reference() {
        let mut state = 12345u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..50 {
            let u = [0.05 * rnd(), 0.05 * rnd(), 0.05 * rnd()];
            let mut f = crate::d3q19::equilibrium(1.0 + 0.02 * rnd(), u);
            for v in f.iter_mut() {
                *v += 1e-3 * rnd();
            }
            let body = [1e-4 * rnd(), 1e-4 * rnd(), 1e-4 * rnd()];
            let extra = [1e-4 * rnd(), 1e-4 * rnd(), 1e-4 * rnd()];
            let (omp, omm) = (1.0 / (0.8 + rnd().abs()), 1.0 / (0.6 + rnd().abs()));
            let p = Params::<f64>::new(omp, omm, body);
            let total = [body[0] + extra[0], body[1] + extra[1], body[2] + extra[2]];
            let expect = reference(&f, total, omp, omm);
            let mut dev: [f64; Q] = std::array::from_fn(|i| f[i] - W[i]);
            let u = collide::<f64, true>(&mut dev, &extra, &Consts::new(&p));
            for i in 0..Q {
                assert!((dev[i] + W[i] - expect[i]).abs() < 1e-15, "direction {i}");
            }
            // The velocity it used: Guo's, with the half-force correction.
            let rho: f64 = f.iter().sum();
            for a in 0..3 {
                let j: f64 = (0..Q).map(|i| f[i] * C[i][a] as f64).sum();
                let exact = (j + 0.5 * total[a]) / rho;
                assert!(
                    (u[a] - exact).abs() < 1e-15,
                    "velocity {a}: {} vs {exact}",
                    u[a]
                );
            }
            // Without the field, the body force alone.
            let expect = reference(&f, body, omp, omm);
            let mut dev: [f64; Q] = std::array::from_fn(|i| f[i] - W[i]);
            collide::<f64, false>(&mut dev, &[0.0; 3], &Consts::new(&p));
            for i in 0..Q {
                assert!(
                    (dev[i] + W[i] - expect[i]).abs() < 1e-15,
                    "direction {i} (body only)"
                );
            }
        }
    }
}
