//! Storage, topology and the time step.
//!
//! # Memory layout and streaming pattern
//! Structure of arrays: population `i` of node `n` is `f[i * len + s(n)]`, where the storage index
//! s(n) is the node's box index x + nx (j + ny k) in the dense layout, or its place among only the
//! rows' fluid intervals in the compact layout ([`crate::layout`]); either way consecutive x are
//! consecutive in storage, so the innermost loop of every sweep walks contiguous memory in all 19
//! streams. The force field and the velocity the collision stores keep the box numbering.
//!
//! The step uses the in-place **AA pattern** (Bailey et al. 2009). Measured here against the
//! two-lattice A-B pull pattern (`Pattern::Ab`, kept for that comparison: `squeeze bench lattice
//! --pattern ab`), it wins because it moves 2 x 19 values per node update instead of 3 x 19 (an A-B
//! store first reads the line it overwrites) and needs half the memory:
//! - even steps read the 19 populations of a node from its own slots and write the post-collision
//!   values back into the slots of the opposite directions, touching no neighbour;
//! - odd steps gather the incoming populations from the neighbours' slots and scatter the
//!   post-collision values to the neighbours, leaving the ordinary layout behind.
//!
//! Each node reads and writes the same 19 slots within a step, so nodes update in parallel
//! without races. Solid nodes are never visited: sweeps run over precomputed runs of fluid nodes.
//! Even steps need no boundary treatment at all. Odd steps split the fluid into *inner runs*
//! (every neighbour fluid: vectorised, branch-free), *wall runs* (at least `MIN_WALL_RUN`
//! consecutive nodes with the same wall links, as along a straight duct wall or the neck's bore:
//! the same vector path, each wall link's slot fixed for the run) and *edge nodes* (the rest: a
//! scalar path with precomputed slot indices). The periodic wrap along x stays in the vector
//! path: the register holding the first (or last) node of a row's storage masks the lane whose
//! link crosses the boundary out of the plain access and reads (writes) it at the other end of
//! the row, so a periodic box has no edge nodes at all. Halfway bounce-back on a wall link is a redirection inside the node's
//! own slots, with the moving-wall term -6 w_i rho_0 (c_i . u_wall), rho_0 = 1. Wall links
//! whose wall is not halfway (curved walls; with multireflection every link to a curved
//! surface) are corrected after the sweep, in one serial pass over them (`CurvedLink`).

use rayon::prelude::*;

use crate::d3q19::{opposite, C, Q, W};
use crate::geometry::{Geometry, Walls};
use crate::kernel::{collide, moments, relax, Consts, Moments, Params, Streams};
use crate::layout::{Layout, NodeMap};
use crate::real::Real;
use crate::simd::Simd;

/// Streaming pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Pattern {
    /// In-place AA pattern (default, faster).
    Aa,
    /// Two lattices, pull streaming (for comparison).
    Ab,
}

impl Pattern {
    /// Values moved per fluid-node update: AA reads and writes 19 each, A-B reads 19, writes 19
    /// and the write-allocate reads another 19.
    pub fn values_per_update(self) -> usize {
        match self {
            Pattern::Aa => 2 * Q,
            Pattern::Ab => 3 * Q,
        }
    }
}

/// Collision operator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Collision {
    Bgk,
    /// Two-relaxation-time with magic parameter Lambda.
    Trt {
        lambda: f64,
    },
}

/// A run of fluid nodes `x0..x1` in row `row` (row = j + ny k), inside one piece of the row's
/// storage (see [`NodeMap`]): node x's populations sit at storage index `base + x`. On odd
/// (and pull) steps every node of a run has the same wall links, bit i of `wall` set where
/// x + c_i is solid (0 for inner runs): the bounce-back of those links is a fixed choice of
/// slot for the whole run, so a run along a straight wall takes the vector path.
#[derive(Clone, Copy, Debug)]
struct Run {
    row: u32,
    x0: u32,
    x1: u32,
    base: isize,
    wall: u32,
}

/// The shortest run of wall nodes with one wall pattern that takes the vector path; shorter
/// ones (the nodes on the neck's end faces, one per row) take the scalar edge path.
const MIN_WALL_RUN: usize = 4;

/// An edge node found while a row is walked, before the row's wall runs are formed.
struct Pending<T> {
    /// Position in the row's storage order.
    t: usize,
    x: usize,
    wall: u32,
    edge: EdgeNode,
    term: ([T; Q], [T; Q]),
}

/// Where in a row the force field may be non-zero: nodes `lo .. hi` (empty when `lo >= hi`).
/// The kernel takes its forced path only for the registers that overlap the span, so a membrane
/// costs the forced collision over its own width, not over whole rows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ForcedSpan {
    pub lo: u32,
    pub hi: u32,
}

impl ForcedSpan {
    pub const NONE: ForcedSpan = ForcedSpan { lo: 0, hi: 0 };
    /// Every node of a row of `nx`.
    pub fn full(nx: usize) -> Self {
        ForcedSpan {
            lo: 0,
            hi: nx as u32,
        }
    }
    pub fn is_empty(self) -> bool {
        self.lo >= self.hi
    }
    /// Grows the span to hold `lo .. hi`.
    #[inline]
    pub fn include(&mut self, lo: usize, hi: usize) {
        if self.is_empty() {
            *self = ForcedSpan {
                lo: lo as u32,
                hi: hi as u32,
            };
        } else {
            self.lo = self.lo.min(lo as u32);
            self.hi = self.hi.max(hi as u32);
        }
    }
}

/// What one step does with the per-node force field: the contract between the lattice and
/// whoever writes the field (the immersed-boundary coupling), stated per step in
/// [`Lattice::step_with`]. The default keeps the field and sweeps the forced rows from one
/// thread, which is what [`Lattice::step`] does. No choice here changes a population.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FieldStep {
    /// Zero the field where the forced path reads it (the forced spans, which by their contract
    /// hold every non-zero value): the field is then zero after the step
    /// ([`Lattice::field_is_zero`]) and the writer need not clear it, only reset the spans. The
    /// zeros are stored to lines the collision has just loaded, so they cost far less than
    /// clearing the field apart (after the sweep its lines are cold, and on a machine whose two
    /// cores sit on different dies they belong to the other core's cache). Only for a step
    /// whose field and step velocity nobody reads afterwards.
    pub consume: bool,
    /// Split the forced rows between two threads at row `j + ny k`: the calling thread sweeps
    /// the forced rows below it first and a second thread those from it on, each then going on
    /// with unforced rows (and either taking over the other's remaining work at the end). A
    /// writer that fills one half of the forced region from the same thread (as `rayon::join`
    /// of the two halves does, the caller taking the first) then finds it in that thread's
    /// cache, and a reader of the step velocity ([`Lattice::step_velocity`]) the same way: on
    /// cores that share no cache, no line crosses between them. `None`, or a row outside the
    /// forced rows, sweeps them all on the calling thread first.
    pub split_row: Option<usize>,
}

/// The odd-step work of one row.
#[derive(Clone, Copy, Debug)]
struct RowWork {
    row: u32,
    runs: (u32, u32),
    edges: (u32, u32),
}

/// A fluid node that needs the scalar odd-step path, with its bounce-back and periodic wrap
/// resolved in advance into storage indices, so that the path has no branches.
#[derive(Clone, Copy, Debug)]
struct EdgeNode {
    node: u32,
    /// Where incoming population i is read from (AA odd step, or A-B pull).
    src: [u32; Q],
    /// Where outgoing population i is written to (AA odd step; A-B writes to its own slots).
    dst: [u32; Q],
}

/// A wall link whose wall does not lie halfway along it: after each step the population that
/// comes back from the wall, which halfway bounce-back has put in place, is replaced by a
/// combination of post-collision values along the link's line. For the link from fluid node x
/// along c_i with the wall at the fraction q of the link, f~ the post-collision values and i'
/// the opposite direction, the five values are
///
/// A0 = f~_i(x) (the halfway value), A1 = f~_i(x - c_i), A2 = f~_i(x - 2c_i),
/// B0 = f~_i'(x), B1 = f~_i'(x - c_i),
///
/// and f_i'(x, t+1) = sum_k w_k v_k + `add`. The schemes ([`Stencil`]):
///
/// - linear interpolated bounce-back (Bouzidi, Firdaouss & Lallemand 2001),
///   q < 1/2: 2q A0 + (1 - 2q) A1; q >= 1/2: A0 / (2q) + (2q - 1)/(2q) B0;
/// - quadratic, q < 1/2: q(1 + 2q) A0 + (1 - 4q^2) A1 - q(1 - 2q) A2;
///   q >= 1/2: A0 / (q(2q + 1)) + (2q - 1)/q B0 - (2q - 1)/(2q + 1) B1
///   (Lagrange interpolation from the point where the bounced population lands and the
///   upstream nodes);
/// - multireflection (the family of Ginzburg & d'Humieres 2003): all five values, weights that
///   make the closure exact for every steady Stokes flow whose velocity is a polynomial of
///   degree two (Poiseuille flow in any straight channel or pipe, whatever the wall's position
///   along the link) at the lattice's tau and Lambda, and the body-force term `add` (see
///   [`multireflection_weights`]).
///
/// After streaming, each value other than A0 is a population that arrived at x, x - c_i or
/// x - 2c_i: all of them sit in slots that no other link writes (given the upstream nodes are
/// fluid), so the links are corrected in place in any order. A link whose node x - 2c_i is solid
/// uses the linear scheme (as does a multireflection link whose weights would not hold the wall,
/// [`MIN_WALL_COUPLING`]), one whose x - c_i is solid (a gap one node wide) halfway bounce-back.
/// The weights sum to one, so the stored deviations f - w_i combine the same way.
#[derive(Clone, Copy, Debug)]
struct CurvedLink {
    /// The slot of the returning population f_i'(x, t+1), which holds the halfway value A0.
    back: u32,
    /// The slots of A1, A2, B0, B1 after an even AA step (`[0]`) and after an odd AA step
    /// (`[1]`); A-B: both the same. A value the scheme does not use points at `back`, weight 0.
    other: [[u32; 4]; 2],
    /// Weights of A0, A1, A2, B0, B1.
    w: [f64; 5],
    /// Constant term (the body force's share in multireflection, else 0).
    add: f64,
}

/// The combination a curved link uses (see [`CurvedLink`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stencil {
    Linear,
    Quadratic,
    Multireflection,
}

/// What a curved link's weights derive from, kept to recompute them when tau, Lambda or the
/// body force change.
#[derive(Clone, Copy, Debug)]
struct LinkShape {
    /// Direction c_i of the link.
    dir: u8,
    /// Wall fraction.
    q: f64,
    stencil: Stencil,
}

/// Positions along the link (in units of c_i, x at 0) and parities (+1 for direction i, -1 for
/// i') of A0, A1, A2, B0, B1.
const LINK_POINTS: [(f64, f64); 5] = [
    (0.0, 1.0),
    (-1.0, 1.0),
    (-2.0, 1.0),
    (0.0, -1.0),
    (-1.0, -1.0),
];

/// Weights of the linear and quadratic interpolated bounce-back (A0, A1, A2, B0, B1).
fn interpolation_weights(q: f64, quadratic: bool) -> [f64; 5] {
    match (q < 0.5, quadratic) {
        (true, false) => [2.0 * q, 1.0 - 2.0 * q, 0.0, 0.0, 0.0],
        (false, false) => [0.5 / q, 0.0, 0.0, (2.0 * q - 1.0) / (2.0 * q), 0.0],
        (true, true) => [
            q * (1.0 + 2.0 * q),
            1.0 - 4.0 * q * q,
            -q * (1.0 - 2.0 * q),
            0.0,
            0.0,
        ],
        (false, true) => [
            1.0 / (q * (2.0 * q + 1.0)),
            0.0,
            0.0,
            (2.0 * q - 1.0) / q,
            -(2.0 * q - 1.0) / (2.0 * q + 1.0),
        ],
    }
}

/// Multireflection weights of A0, A1, A2, B0, B1 and the factor gamma of the body-force term
/// (`add` = gamma 3 w_i c_i . g), for wall fraction q and TRT's Lambda^+ = tau - 1/2 and
/// Lambda^- (BGK: Lambda^- = Lambda^+).
///
/// In a steady Stokes flow whose velocity is a polynomial of degree two, with uniform density
/// and body force g, the TRT populations are exactly (Chapman-Enskog terminates): with
/// E(s) = 3 w_i c_i . u at x + s c_i, its derivatives E', E'' along the link, F = 3 w_i c_i . g,
/// P = Lambda^+ - 1/2 and K = Lambda - Lambda^+/2 (Lambda = Lambda^+ Lambda^-),
///
/// f~_i(s)  = w_i rho + E(s) - P E'(s) + K E'' + Lambda^- F,
/// f~_i'(s) = w_i rho - E(s) - P E'(s) - K E'' - Lambda^- F.
///
/// The population that must come back is the bulk's f~_i'(1). Writing E about the wall,
/// E(s) = E_w + (s - q) E'_w + (s - q)^2 E''/2, a combination sum_k w_k v_k + gamma F reproduces
/// it for E_w = 0 when the coefficients of w_i rho, E'_w and E'' agree (three linear conditions
/// on the weights) and gamma = -Lambda^- (1 + sum_k sigma_k w_k) (sigma: +1 for f~_i, -1 for
/// f~_i'). The coefficient of E_w then differs by 1 + sum_k sigma_k w_k, which is what imposes
/// u = 0 at the wall. Of the weights that satisfy the conditions these are the nearest to the
/// linear scheme's (least squares): for tau in [0.55, 2] at Lambda = 3/16 and every q,
/// sum |w_k| <= 3.83 and 1 + sum sigma_k w_k >= 0.78.
///
/// Linear interpolation cannot do this: its three conditions hold only for particular
/// (q, Lambda); the error it leaves is a wall slip of order E''.
fn multireflection_weights(q: f64, lambda_plus: f64, lambda_minus: f64) -> ([f64; 5], f64) {
    let p = lambda_plus - 0.5;
    let k = lambda_plus * lambda_minus - 0.5 * lambda_plus;
    // Rows: the coefficient of w_i rho, of E'_w and of E'' contributed by each value.
    let mut m = [[0.0; 5]; 3];
    for (j, &(s, sg)) in LINK_POINTS.iter().enumerate() {
        let d = s - q;
        m[0][j] = 1.0;
        m[1][j] = sg * d - p;
        m[2][j] = sg * 0.5 * d * d - p * d + sg * k;
    }
    let r = [
        1.0,
        -(1.0 - q) - p,
        -0.5 * (1.0 - q) * (1.0 - q) - p * (1.0 - q) - k,
    ];
    // w = w0 + M^T y with (M M^T) y = r - M w0.
    let w0 = interpolation_weights(q, false);
    let mut g = [[0.0; 4]; 3];
    for a in 0..3 {
        for b in 0..3 {
            g[a][b] = (0..5).map(|j| m[a][j] * m[b][j]).sum();
        }
        g[a][3] = r[a] - (0..5).map(|j| m[a][j] * w0[j]).sum::<f64>();
    }
    let y = solve3(g);
    let mut w = w0;
    for (j, wj) in w.iter_mut().enumerate() {
        *wj += (0..3).map(|a| m[a][j] * y[a]).sum::<f64>();
    }
    let sigma: f64 = LINK_POINTS
        .iter()
        .zip(&w)
        .map(|(&(_, sg), wj)| sg * wj)
        .sum();
    (w, -lambda_minus * (1.0 + sigma))
}

/// The least coefficient 1 + sum_k sigma_k w_k of the wall value E_w for which a link uses the
/// multireflection weights, else the linear ones. The coefficient is what imposes u = 0 at the
/// wall (linear interpolation: 2 for q < 1/2, 1/q above); multireflection's falls with Lambda
/// and turns negative at large Lambda (tau = 1: Lambda = 3/4 and above, for some q), where the
/// scheme is unstable (circular Poiseuille at tau = 1, Lambda = 1: NaN). At Lambda = 3/16 it is
/// at least 0.78 for tau in [0.55, 2]; at tau = 1, Lambda = 1/2 (stable) at least 0.645.
const MIN_WALL_COUPLING: f64 = 0.6;

/// Solves a 3 x 3 system given as its augmented matrix (Gaussian elimination, partial pivoting).
fn solve3(mut a: [[f64; 4]; 3]) -> [f64; 3] {
    for c in 0..3 {
        let p = (c..3)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap();
        a.swap(c, p);
        for i in 0..3 {
            if i != c {
                let f = a[i][c] / a[c][c];
                for j in c..4 {
                    a[i][j] -= f * a[c][j];
                }
            }
        }
    }
    [0, 1, 2].map(|i| a[i][3] / a[i][i])
}

/// The wall links of the geometry that are not halfway (see [`CurvedLink`]), in node order, with
/// their shapes; the weights are set by `Lattice::reweight_curved`. Multireflection also takes
/// the links of the curved surfaces whose wall happens to lie halfway (where halfway bounce-back
/// is not exact for it); planes on the halfway positions keep halfway bounce-back.
fn curved_links(
    geom: &Geometry,
    solid: &[bool],
    pattern: Pattern,
    map: &NodeMap,
    stride: usize,
) -> (Vec<CurvedLink>, Vec<LinkShape>) {
    let (nx, ny, nz) = (geom.nx, geom.ny, geom.nz);
    let (py, pz) = geom.periodic_yz();
    let mut links = Vec::new();
    let mut shapes = Vec::new();
    let stencil = match geom.walls {
        Walls::Staircase => return (links, shapes),
        Walls::Linear => Stencil::Linear,
        Walls::Quadratic => Stencil::Quadratic,
        Walls::Multireflection => Stencil::Multireflection,
    };
    let wrap = |v: i64, n: usize, periodic: bool| if periodic { v.rem_euclid(n as i64) } else { v };
    // The node at x - m c (fluid), if any.
    let upstream = |x: [i64; 3], c: [i32; 3], m: i64| {
        let p = [0, 1, 2].map(|a| x[a] - m * c[a] as i64);
        if (m > 1
            && [0, 1, 2].iter().any(|&a| {
                let n = [nx, ny, nz][a] as i64;
                let periodic = [true, py, pz][a];
                !periodic && !(-1..=n).contains(&p[a])
            }))
            || solid_near(geom, solid, p[0], p[1], p[2])
        {
            return None;
        }
        Some(
            p[0].rem_euclid(nx as i64) as usize
                + nx * (wrap(p[1], ny, py) as usize + ny * wrap(p[2], nz, pz) as usize),
        )
    };
    let slot = |q: usize, n: usize| (q * stride + map.storage(n)) as u32;
    for node in 0..nx * ny * nz {
        if solid[node] {
            continue;
        }
        let x = [
            (node % nx) as i64,
            ((node / nx) % ny) as i64,
            (node / (nx * ny)) as i64,
        ];
        for (i, c) in C.iter().enumerate().skip(1) {
            if !solid_near(
                geom,
                solid,
                x[0] + c[0] as i64,
                x[1] + c[1] as i64,
                x[2] + c[2] as i64,
            ) {
                continue;
            }
            let q = geom.wall_fraction(x, *c);
            let curved = q != 0.5
                || (stencil == Stencil::Multireflection
                    && geom.on_curved_wall([0, 1, 2].map(|a| x[a] as f64 + 0.5 * c[a] as f64)));
            let Some(u1) = upstream(x, *c, 1).filter(|_| curved) else {
                continue;
            };
            let u2 = if stencil == Stencil::Linear {
                None
            } else {
                upstream(x, *c, 2)
            };
            let o = opposite(i);
            let back = match pattern {
                Pattern::Aa => slot(o, node),
                Pattern::Ab => slot(i, node),
            };
            // A1, A2, B0, B1 after an even and after an odd AA step (A-B: the same twice).
            let mut other = match pattern {
                Pattern::Aa => [
                    [slot(o, u1), back, slot(i, node), back],
                    [slot(i, node), back, slot(o, u1), back],
                ],
                Pattern::Ab => [[slot(i, u1), back, slot(o, node), back]; 2],
            };
            if let Some(u2) = u2 {
                match pattern {
                    Pattern::Aa => {
                        other[0][1] = slot(o, u2);
                        other[0][3] = slot(i, u1);
                        other[1][1] = slot(i, u1);
                        other[1][3] = slot(o, u2);
                    }
                    Pattern::Ab => {
                        for o2 in &mut other {
                            o2[1] = slot(i, u2);
                            o2[3] = slot(o, u1);
                        }
                    }
                }
            }
            links.push(CurvedLink {
                back,
                other,
                w: [1.0, 0.0, 0.0, 0.0, 0.0],
                add: 0.0,
            });
            shapes.push(LinkShape {
                dir: i as u8,
                q,
                stencil: if u2.is_some() {
                    stencil
                } else {
                    Stencil::Linear
                },
            });
        }
    }
    // By direction, each direction's links in node order (a stable sort of the node-ordered
    // list): the pass then walks each direction's array forwards instead of jumping between
    // the 18 arrays from link to link. The order is the same in either layout, and only
    // multireflection's mass sum depends on it.
    let mut order: Vec<usize> = (0..links.len()).collect();
    order.sort_by_key(|&l| shapes[l].dir);
    (
        order.iter().map(|&l| links[l]).collect(),
        order.iter().map(|&l| shapes[l]).collect(),
    )
}

/// The D3Q19 lattice: populations, topology and forcing.
pub struct Lattice<T: Real> {
    geom: Geometry,
    pattern: Pattern,
    /// Number of nodes.
    len: usize,
    /// Where each node's populations are stored.
    map: NodeMap,
    /// Distance between the population arrays of two directions: the storage length rounded
    /// up to a whole number of 128-byte blocks, so every array starts on a cache line (as does
    /// every row when nx is a multiple of the vector width).
    stride: usize,
    /// The same for the force field and the step velocity, which keep the box numbering.
    fstride: usize,
    f: AlignedVec<T>,
    /// Second buffer for the A-B pattern (empty for AA).
    g: AlignedVec<T>,
    solid: Vec<bool>,
    /// Per-node force density, SoA (x block, y block, z block, `fstride` apart); empty until enabled.
    force: AlignedVec<T>,
    /// The velocity each forced node's last collision used, SoA like `force` (allocated with it):
    /// written by the forced path only, so valid inside the last step's forced spans.
    vel: AlignedVec<T>,
    /// Rows (j + ny k) whose force field may be nonzero.
    forced: Vec<ForcedSpan>,
    /// The field is known to be zero everywhere: no write since the last consuming step.
    field_zero: bool,
    params: Params<T>,
    tau: f64,
    collision: Collision,
    body: [f64; 3],
    /// Number of steps done; its parity selects the AA sweep.
    time: u64,
    runs: Vec<Run>,
    inner: Vec<Run>,
    edges: Vec<EdgeNode>,
    /// Per row with fluid: its inner and wall runs and edge nodes (ranges into `inner` and `edges`), so an
    /// odd step finishes a row's edge nodes while the row is still in cache.
    rows: Vec<RowWork>,
    /// Moving-wall term per edge node and link (empty without moving walls).
    /// (added on reading incoming i, added on writing outgoing i) per edge node.
    wall_term: Vec<([T; Q], [T; Q])>,
    /// Node offset of x + c_i for every row, including the x shift: valid for inner nodes.
    row_off: Vec<[isize; Q]>,
    n_fluid: usize,
    /// Fluid nodes all of whose neighbours are fluid (no wall link).
    inner_mask: Vec<bool>,
    /// Wall links with interpolated bounce-back (empty with the staircase).
    curved: Vec<CurvedLink>,
    /// What each curved link's weights derive from.
    curved_shape: Vec<LinkShape>,
    /// Each curved link's mass change in the last step (multireflection's correction).
    curved_gain: Vec<f64>,
}

/// The population array, shared by the tasks of the curved-link pass.
#[derive(Clone, Copy)]
struct Shared<T>(*mut T);
impl<T> Shared<T> {
    /// The pointer (a method, so that closures capture the `Sync` wrapper, not the field).
    fn ptr(self) -> *mut T {
        self.0
    }
}
// SAFETY: the tasks that share it write disjoint slots (see `Lattice::interpolate_walls`), and
// the lattice that owns the array outlives the pass.
unsafe impl<T> Send for Shared<T> {}
// SAFETY: as for `Send`.
unsafe impl<T> Sync for Shared<T> {}

/// Raw pointers shared across threads. Safe because each node's update touches only the slots
/// that belong to it in the current step (see the module docs).
#[derive(Clone, Copy)]
struct Ptrs<T> {
    f: *mut T,
    g: *mut T,
    force: *mut T,
    vel: *mut T,
}
// SAFETY: the pointers are shared by the sweep's tasks, which write disjoint slots (see the
// module docs: in a step every slot is read and written by one node only, and each node belongs
// to one task); the lattice that owns the buffers outlives every sweep.
unsafe impl<T> Send for Ptrs<T> {}
// SAFETY: as for `Send`.
unsafe impl<T> Sync for Ptrs<T> {}

impl<T: Real> Lattice<T> {
    /// A lattice at rest (rho = 1, u = 0) on the voxelised geometry, in the layout
    /// [`Layout::Auto`] picks.
    pub fn new(
        geom: &Geometry,
        tau: f64,
        collision: Collision,
        body: [f64; 3],
        pattern: Pattern,
    ) -> Self {
        Self::with_layout(geom, tau, collision, body, pattern, Layout::Auto)
    }

    /// A lattice at rest in the population layout `layout` (no choice changes a value).
    pub fn with_layout(
        geom: &Geometry,
        tau: f64,
        collision: Collision,
        body: [f64; 3],
        pattern: Pattern,
        layout: Layout,
    ) -> Self {
        let (nx, ny, nz) = (geom.nx, geom.ny, geom.nz);
        let len = nx * ny * nz;
        // Arrays 16 values (one or two cache lines) aligned, and an odd number of such units
        // apart: then the 19 arrays start at 19 different offsets within a 4 KiB page, so the
        // same node's 19 slots fall in different L1 sets. With an even number (208 x 52 x 52
        // gives one) ten f64 arrays shared a set of 8 ways and evicted each other within a
        // step: f64 even steps 75 -> 117 MLUPS on one thread, 144-148 -> 172-182 on two (Zen 3).
        let stride_of = |len: usize| {
            let units = len.div_ceil(16);
            (units + 1 - units % 2) * 16
        };
        let solid = geom.voxelise();
        let map = NodeMap::choose(layout, nx, ny * nz, &solid);
        // The compact layout's shift: wall runs break at it (and at x = 0) in either layout, so
        // that the same nodes take the vector and the scalar path whichever layout runs.
        let seam = map.seam();
        let seam_end = (seam + nx - 1) % nx;
        let stride = stride_of(map.len());
        let fstride = stride_of(len);
        let shift = map.shift();
        let mut runs = Vec::new();
        let mut inner = Vec::new();
        let mut edges = Vec::new();
        let mut rows = Vec::new();
        let mut wall_term = Vec::new();
        let moving = geom.wall_velocity != [0.0; 3];
        let (py, pz) = geom.periodic_yz();
        let wrap = |v: i64, n: usize, periodic: bool| -> i64 {
            if periodic {
                v.rem_euclid(n as i64)
            } else {
                v.clamp(0, n as i64 - 1)
            }
        };
        let solid_at = |a: i64, b: i64, c: i64| solid_near(geom, &solid, a, b, c);
        let mut row_off = Vec::with_capacity(ny * nz);
        let mut inner_mask = vec![false; len];
        // A row's edge nodes, gathered before its wall runs are formed (reused row to row).
        let mut pending: Vec<Pending<T>> = Vec::new();
        for k in 0..nz {
            for j in 0..ny {
                let row = j + ny * k;
                let mut off = [0isize; Q];
                for (i, c) in C.iter().enumerate() {
                    let jj = wrap(j as i64 + c[1] as i64, ny, py) as usize;
                    let kk = wrap(k as i64 + c[2] as i64, nz, pz) as usize;
                    // (Meaningful where the neighbour row holds fluid, as it does for every
                    // node that uses the offset.)
                    off[i] = map.row_base(jj + ny * kk) - map.row_base(row) + c[0] as isize;
                }
                row_off.push(off);
                let push_run = |list: &mut Vec<Run>, x0: usize, x1: usize| {
                    if x1 > x0 {
                        list.push(Run {
                            row: row as u32,
                            x0: x0 as u32,
                            x1: x1 as u32,
                            base: map.row_start(row, x0),
                            wall: 0,
                        });
                    }
                };
                let (run_start, edge_start) = (inner.len() as u32, edges.len() as u32);
                let (mut r0, mut i0) = (None::<usize>, None::<usize>);
                pending.clear();
                // The row in storage order, from x = shift; t = nx closes the last runs.
                for t in 0..=nx {
                    let x = (t + shift) % nx;
                    // A run keeps to one piece of the row (the force field it reads keeps the
                    // box numbering): one that reaches x = nx ends there.
                    if t == nx || (x == 0 && t > 0) {
                        let end = if t < nx || shift == 0 { nx } else { shift };
                        if let Some(s) = r0.take() {
                            push_run(&mut runs, s, end);
                        }
                        if let Some(s) = i0.take() {
                            push_run(&mut inner, s, end);
                        }
                        if t == nx {
                            break;
                        }
                    }
                    let node = x + nx * row;
                    let fluid = !solid[node];
                    // All fluid runs.
                    match (fluid, r0) {
                        (true, None) => r0 = Some(x),
                        (false, Some(s)) => {
                            push_run(&mut runs, s, x);
                            r0 = None;
                        }
                        _ => {}
                    }
                    let mut is_inner = false;
                    if fluid {
                        let (xi, ji, ki) = (x as i64, j as i64, k as i64);
                        let mut wall = 0u32;
                        let mut nbr = [0u32; Q];
                        let mut term = [T::default(); Q];
                        for (i, c) in C.iter().enumerate() {
                            let (a, b, cc) = (xi + c[0] as i64, ji + c[1] as i64, ki + c[2] as i64);
                            if solid_at(a, b, cc) {
                                wall |= 1 << i;
                                if moving {
                                    let uw = geom.wall_velocity_at(cc);
                                    let cu = c[0] as f64 * uw[0]
                                        + c[1] as f64 * uw[1]
                                        + c[2] as f64 * uw[2];
                                    term[i] = T::from_f64(-6.0 * W[i] * cu);
                                }
                            } else {
                                let a = a.rem_euclid(nx as i64) as usize;
                                let b = wrap(b, ny, py) as usize;
                                let cc = wrap(cc, nz, pz) as usize;
                                nbr[i] = (a + nx * (b + ny * cc)) as u32;
                            }
                        }
                        // The periodic x wrap of the row ends is done inside the vector path
                        // (`block_wrap`), so only walls make an edge node.
                        is_inner = wall == 0;
                        inner_mask[node] = is_inner;
                        if !is_inner {
                            let mut e = EdgeNode {
                                node: node as u32,
                                src: [0; Q],
                                dst: [0; Q],
                            };
                            let mut t_in = [T::default(); Q];
                            let slot = |q: usize, n: usize| (q * stride + map.storage(n)) as u32;
                            for i in 0..Q {
                                let o = opposite(i);
                                // Incoming i comes from x - c_i = x + c_o: at a wall it is the
                                // population that left towards it, from this node's own slots.
                                let from_wall = wall & (1 << o) != 0;
                                e.src[i] = match (pattern, from_wall) {
                                    (Pattern::Aa, true) => slot(i, node),
                                    (Pattern::Aa, false) => slot(o, nbr[o] as usize),
                                    (Pattern::Ab, true) => slot(o, node),
                                    (Pattern::Ab, false) => slot(i, nbr[o] as usize),
                                };
                                if from_wall {
                                    t_in[i] = term[o];
                                }
                                e.dst[i] = match (pattern, wall & (1 << i) != 0) {
                                    (Pattern::Aa, true) => slot(o, node),
                                    (Pattern::Aa, false) => slot(i, nbr[i] as usize),
                                    (Pattern::Ab, _) => slot(i, node),
                                };
                            }
                            if pattern == Pattern::Ab {
                                term = [T::default(); Q];
                            }
                            pending.push(Pending {
                                t,
                                x,
                                wall,
                                edge: e,
                                term: (t_in, term),
                            });
                        }
                    }
                    match (is_inner, i0) {
                        (true, None) => i0 = Some(x),
                        (false, Some(s)) => {
                            push_run(&mut inner, s, x);
                            i0 = None;
                        }
                        _ => {}
                    }
                }
                // Consecutive edge nodes of one piece with one wall pattern form a wall run,
                // unless a moving wall adds its terms (the scalar path's) or the run is short.
                // A node at an end of the row's storage in either layout (x = 0, nx - 1, the
                // seam or the node before it: links there may cross the periodic x boundary of
                // the storage) stays on the scalar path. The vector and scalar paths round
                // differently (fused multiply-adds), so the rule depends on the layout in
                // nothing.
                let end = |x: usize| x == 0 || x == nx - 1 || x == seam || x == seam_end;
                let mut a = 0;
                while a < pending.len() {
                    let mut b = a + 1;
                    while b < pending.len()
                        && pending[b].t == pending[b - 1].t + 1
                        && !end(pending[b].x)
                        && !end(pending[b - 1].x)
                        && pending[b].wall == pending[a].wall
                    {
                        b += 1;
                    }
                    let g = &pending[a..b];
                    if !moving && g.len() >= MIN_WALL_RUN {
                        inner.push(Run {
                            row: row as u32,
                            x0: g[0].x as u32,
                            x1: (g[g.len() - 1].x + 1) as u32,
                            base: map.row_start(row, g[0].x),
                            wall: g[0].wall,
                        });
                    } else {
                        for p in g {
                            edges.push(p.edge);
                            if moving {
                                wall_term.push(p.term);
                            }
                        }
                    }
                    a = b;
                }
                let (run_end, edge_end) = (inner.len() as u32, edges.len() as u32);
                if run_end > run_start || edge_end > edge_start {
                    rows.push(RowWork {
                        row: row as u32,
                        runs: (run_start, run_end),
                        edges: (edge_start, edge_end),
                    });
                }
            }
        }
        let n_fluid = solid.iter().filter(|s| !**s).count();
        let (curved, curved_shape) = curved_links(geom, &solid, pattern, &map, stride);
        let mut lat = Lattice {
            geom: geom.clone(),
            pattern,
            len,
            map,
            stride,
            fstride,
            f: AlignedVec::zeroed(Q * stride),
            g: AlignedVec::zeroed(if pattern == Pattern::Ab {
                Q * stride
            } else {
                0
            }),
            solid,
            force: AlignedVec::zeroed(0),
            vel: AlignedVec::zeroed(0),
            forced: Vec::new(),
            field_zero: true,
            params: Params::new(1.0, 1.0, [0.0; 3]),
            tau,
            collision,
            body,
            time: 0,
            runs,
            inner,
            edges,
            rows,
            wall_term,
            row_off,
            n_fluid,
            inner_mask,
            curved,
            curved_shape,
            curved_gain: Vec::new(),
        };
        lat.set_relaxation(tau, collision);
        lat.set_body_force(body);
        lat
    }

    /// Sets tau and the collision operator. BGK: omega^- = omega^+ = 1/tau. TRT: omega^+ = 1/tau and
    /// omega^- from Lambda = (1/omega^+ - 1/2)(1/omega^- - 1/2).
    pub fn set_relaxation(&mut self, tau: f64, collision: Collision) {
        let wp = 1.0 / tau;
        let wm = match collision {
            Collision::Bgk => wp,
            Collision::Trt { lambda } => 1.0 / (lambda / (tau - 0.5) + 0.5),
        };
        self.tau = tau;
        self.collision = collision;
        self.params = Params::new(wp, wm, self.body);
        self.reweight_curved();
    }

    /// Sets the uniform body force density on every fluid node.
    pub fn set_body_force(&mut self, body: [f64; 3]) {
        self.body = body;
        self.params.body = body.map(T::from_f64);
        self.reweight_curved();
    }

    /// The curved links' weights and constant terms for the current tau, Lambda and body force.
    fn reweight_curved(&mut self) {
        let lp = self.tau - 0.5;
        let lm = match self.collision {
            Collision::Bgk => lp,
            Collision::Trt { lambda } => lambda / lp,
        };
        for (l, s) in self.curved.iter_mut().zip(&self.curved_shape) {
            let i = s.dir as usize;
            (l.w, l.add) = match s.stencil {
                Stencil::Linear => (interpolation_weights(s.q, false), 0.0),
                Stencil::Quadratic => (interpolation_weights(s.q, true), 0.0),
                Stencil::Multireflection => match multireflection_weights(s.q, lp, lm) {
                    (w, gamma) if -gamma / lm >= MIN_WALL_COUPLING => {
                        let cg: f64 = (0..3).map(|a| C[i][a] as f64 * self.body[a]).sum();
                        (w, gamma * 3.0 * W[i] * cg)
                    }
                    _ => (interpolation_weights(s.q, false), 0.0),
                },
            };
        }
    }

    pub fn geometry(&self) -> &Geometry {
        &self.geom
    }
    pub fn pattern(&self) -> Pattern {
        self.pattern
    }
    pub fn tau(&self) -> f64 {
        self.tau
    }
    pub fn collision(&self) -> Collision {
        self.collision
    }
    pub fn body_force(&self) -> [f64; 3] {
        self.body
    }
    /// Kinematic viscosity nu = (tau - 1/2)/3.
    pub fn viscosity(&self) -> f64 {
        (self.tau - 0.5) / 3.0
    }
    pub fn dims(&self) -> [usize; 3] {
        [self.geom.nx, self.geom.ny, self.geom.nz]
    }
    pub fn len(&self) -> usize {
        self.len
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    pub fn n_fluid(&self) -> usize {
        self.n_fluid
    }
    pub fn time(&self) -> u64 {
        self.time
    }
    /// Number of fluid nodes on the scalar (wall or x-wrap) path.
    pub fn n_edge(&self) -> usize {
        self.edges.len()
    }
    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.geom.nx * (j + self.geom.ny * k)
    }
    #[inline]
    pub fn coords(&self, node: usize) -> [usize; 3] {
        let nx = self.geom.nx;
        let ny = self.geom.ny;
        [node % nx, (node / nx) % ny, node / (nx * ny)]
    }
    #[inline]
    pub fn is_solid(&self, node: usize) -> bool {
        self.solid[node]
    }
    /// Per node: fluid with every neighbour fluid (no wall link; the periodic wraps count as
    /// fluid). Such a node's incoming population i sits, unmodified by any wall, at x - c_i.
    pub fn inner_mask(&self) -> &[bool] {
        &self.inner_mask
    }
    pub fn solid_mask(&self) -> &[bool] {
        &self.solid
    }

    /// Allocates the per-node force field (zero). Idempotent.
    pub fn enable_force_field(&mut self) {
        if self.force.is_empty() {
            self.force = AlignedVec::zeroed(3 * self.fstride);
            self.vel = AlignedVec::zeroed(3 * self.fstride);
            self.forced = vec![ForcedSpan::NONE; self.geom.ny * self.geom.nz];
        }
    }
    pub fn has_force_field(&self) -> bool {
        !self.force.is_empty()
    }
    /// Whether the force field is known to be zero everywhere: enabled and not written since,
    /// or consumed by the last step ([`FieldStep::consume`]) and not written since. Any mutable
    /// access to the field counts as a write.
    pub fn field_is_zero(&self) -> bool {
        self.field_zero
    }
    /// Zeroes the per-node force field. Only rows that received a force are touched, so the
    /// cost scales with the forced region (a membrane), not the domain.
    pub fn clear_force_field(&mut self) {
        let nx = self.geom.nx;
        for row in 0..self.forced.len() {
            let span = self.forced[row];
            if !span.is_empty() {
                for a in 0..3 {
                    let s = a * self.fstride + row * nx;
                    self.force[s + span.lo as usize..s + span.hi as usize]
                        .iter_mut()
                        .for_each(|v| *v = T::default());
                }
                self.forced[row] = ForcedSpan::NONE;
            }
        }
        self.field_zero = true;
    }
    /// Adds to the force density at a node (enables the field if needed). The kernel reads the
    /// field only in rows that received a force since the last `clear_force_field`.
    #[inline]
    pub fn add_force(&mut self, node: usize, f: [f64; 3]) {
        if self.force.is_empty() {
            self.enable_force_field();
        }
        self.field_zero = false;
        let nx = self.geom.nx;
        let x = node % nx;
        self.forced[node / nx].include(x, x + 1);
        for (a, fa) in f.iter().enumerate() {
            let v = &mut self.force[a * self.fstride + node];
            *v += T::from_f64(*fa);
        }
    }
    /// Total force density at a node: body force plus the per-node field.
    #[inline]
    pub fn force_at(&self, node: usize) -> [f64; 3] {
        let mut f = self.body;
        if !self.force.is_empty() {
            for (a, fa) in f.iter_mut().enumerate() {
                *fa += self.force[a * self.fstride + node].to_f64();
            }
        }
        f
    }

    /// The populations f_i (not deviations) of a node at the current time, whatever the phase of
    /// the AA cycle. Solid nodes return the rest state.
    pub fn populations(&self, node: usize) -> [f64; Q] {
        let mut out = W;
        if self.solid[node] {
            return out;
        }
        let slots = self.slots();
        let len = slots.stride;
        if slots.local {
            let at = self.map.storage(node);
            for (i, o) in out.iter_mut().enumerate() {
                *o += self.f[i * len + at].to_f64();
            }
            return out;
        }
        // AA after an even step, or A-B: node x must gather f_i from the post-collision value of
        // x - c_i (slot i' there for AA, slot i for A-B), bouncing back at walls.
        let [x, y, z] = self.coords(node).map(|v| v as i64);
        let (py, pz) = self.geom.periodic_yz();
        for i in 0..Q {
            let c = C[i];
            let (a, b, cc) = (x - c[0] as i64, y - c[1] as i64, z - c[2] as i64);
            let (src, slot) = if self.geom.is_solid(a, b, cc) {
                let uw = self.geom.wall_velocity_at(cc);
                let cu = c[0] as f64 * uw[0] + c[1] as f64 * uw[1] + c[2] as f64 * uw[2];
                out[i] += 6.0 * W[i] * cu;
                (node, slots.bounced(i))
            } else {
                let a = a.rem_euclid(self.geom.nx as i64) as usize;
                let b = if py {
                    b.rem_euclid(self.geom.ny as i64)
                } else {
                    b
                } as usize;
                let cc = if pz {
                    cc.rem_euclid(self.geom.nz as i64)
                } else {
                    cc
                } as usize;
                (self.index(a, b, cc), slots.gathered(i))
            };
            out[i] += self.f[slot * len + self.map.storage(src)].to_f64();
        }
        out
    }

    /// Density and velocity u = (sum f c + F/2)/rho of a node (rest state for solid nodes).
    pub fn moments(&self, node: usize) -> (f64, [f64; 3]) {
        if self.solid[node] {
            return (1.0, [0.0; 3]);
        }
        let f = self.populations(node);
        let rho: f64 = f.iter().sum();
        let mut j = [0.0; 3];
        for i in 0..Q {
            for a in 0..3 {
                j[a] += f[i] * C[i][a] as f64;
            }
        }
        let force = self.force_at(node);
        (rho, [0, 1, 2].map(|a| (j[a] + 0.5 * force[a]) / rho))
    }

    /// Velocity of a node.
    pub fn velocity(&self, node: usize) -> [f64; 3] {
        self.moments(node).1
    }

    /// Total mass of the fluid, summed in f64 in node order (so the same in either layout).
    pub fn mass(&self) -> f64 {
        let (nx, stride) = (self.geom.nx, self.stride);
        let sums: Vec<f64> = (0..Q)
            .into_par_iter()
            .map(|i| {
                let f = &self.f[i * stride..(i + 1) * stride];
                let mut sum = 0.0;
                for (row, solid) in self.solid.chunks(nx).enumerate() {
                    for (x, _) in solid.iter().enumerate().filter(|(_, s)| !**s) {
                        sum += f[(self.map.row_start(row, x) + x as isize) as usize].to_f64();
                    }
                }
                sum
            })
            .collect();
        self.n_fluid as f64 + sums.iter().sum::<f64>()
    }

    /// Sets the populations of every fluid node to equilibrium at the given density and velocity.
    /// Only allowed at time 0.
    pub fn initialise(&mut self, mut field: impl FnMut(usize, usize, usize) -> (f64, [f64; 3])) {
        assert_eq!(
            self.time, 0,
            "initialise is only allowed before the first step"
        );
        let stride = self.stride;
        for node in 0..self.len {
            if self.solid[node] {
                continue;
            }
            let [i, j, k] = self.coords(node);
            let (rho, u) = field(i, j, k);
            let feq = crate::d3q19::equilibrium(rho, u);
            for q in 0..Q {
                // In the A-B pattern the buffer holds post-collision values that the next step
                // pulls: the equilibrium is a fixed point of the force-free collision.
                self.f[q * stride + self.map.storage(node)] = T::from_f64(feq[q] - W[q]);
            }
        }
    }

    /// Advances one time step, keeping the force field ([`FieldStep::default`]).
    pub fn step(&mut self) {
        self.step_with(FieldStep::default());
    }

    /// Advances one time step, doing with the force field what `field_use` says (no choice
    /// changes a population).
    pub fn step_with(&mut self, field_use: FieldStep) {
        let ptrs = Ptrs {
            f: self.f.as_mut_ptr(),
            g: self.g.as_mut_ptr(),
            force: self.force.as_mut_ptr(),
            vel: self.vel.as_mut_ptr(),
        };
        let field = !self.force.is_empty();
        let ctx = Sweep {
            ptrs,
            len: self.stride,
            flen: self.fstride,
            nx: self.geom.nx,
            wrap_lo: self.map.shift(),
            wrap_hi: match self.map.shift() {
                0 => self.geom.nx,
                s => s,
            },
            params: self.params,
            row_off: &self.row_off,
            inner: &self.inner,
            edges: &self.edges,
            forced: &self.forced,
            wall_term: &self.wall_term,
            consume: field_use.consume,
        };
        // With a forced region the sweep starts at its first row (and wraps around to row 0
        // at the end): the first thread then collides the forced rows while the force lines
        // just spread, and the velocity lines read after the last step, are still in cache.
        // The order of the rows changes no value (each node's update is independent within a
        // step). In-process A/B on the paper domain (coupled steps alternating with and without
        // this start, ten runs): the fluid step inside a coupled step 0.12 ms faster on average
        // (-0.29 to +0.06 ms); the same start on an unforced lattice changes nothing.
        // Splitting the forced rows between the two threads' starts gains nothing more on its
        // own; aligned with the threads that spread the field and read the velocity
        // ([`FieldStep::split_row`]) it keeps those lines in the cache of one thread, which counts
        // where the two cores share no cache (docs/simulation.md, Parallel work).
        let n_rows = self.geom.ny * self.geom.nz;
        let (first, end) = if field {
            (
                self.forced.iter().position(|s| !s.is_empty()).unwrap_or(0),
                self.forced
                    .iter()
                    .rposition(|s| !s.is_empty())
                    .map_or(0, |r| r + 1),
            )
        } else {
            (0, 0)
        };
        // The rows each half sweeps, in order: [first, end) the forced rows; with a split row m
        // inside them the first half takes [first, m) and then unforced rows [end, c) up to half
        // the lattice, the second [m, end), then [c, n) and [0, first).
        let plan = match field_use.split_row {
            Some(m) if field && first < m && m < end => {
                let c = (end + (n_rows / 2).saturating_sub(m - first)).min(n_rows);
                [first, m, end, c]
            }
            // One sequence from the first forced row, wrapping around.
            _ => [first, n_rows, n_rows, n_rows],
        };
        match self.pattern {
            Pattern::Aa => {
                if self.time.is_multiple_of(2) {
                    let cut = plan.map(|r| self.runs.partition_point(|x| (x.row as usize) < r));
                    ctx.dispatch(Work::Runs(&self.runs), cut, Phase::Even, field);
                } else {
                    let cut = plan.map(|r| self.rows.partition_point(|x| (x.row as usize) < r));
                    ctx.dispatch(Work::Rows(&self.rows), cut, Phase::Odd, field);
                }
            }
            Pattern::Ab => {
                let cut = plan.map(|r| self.rows.partition_point(|x| (x.row as usize) < r));
                ctx.dispatch(Work::Rows(&self.rows), cut, Phase::Pull, field);
                std::mem::swap(&mut self.f, &mut self.g);
            }
        }
        if !self.curved.is_empty() {
            let after_odd = self.pattern == Pattern::Ab || !self.time.is_multiple_of(2);
            self.interpolate_walls(after_odd as usize);
        }
        if field && field_use.consume {
            self.field_zero = true;
        }
        self.time += 1;
    }

    /// Interpolated bounce-back on the curved wall links (see [`CurvedLink`]), once the sweep
    /// has put the halfway values in place, in parallel chunks: each link writes its own slot
    /// and reads only slots no link writes, so the order of the links changes no value.
    /// Multireflection then takes the mass the links gained or lost in this step back out of
    /// them in equal shares, so the step conserves mass to round-off (the share is zero where
    /// the scheme is exact: a steady state conserves mass); the gains are summed in link order,
    /// so the result does not depend on the number of threads.
    fn interpolate_walls(&mut self, after: usize) {
        /// Links per task: enough to amortise scheduling, few enough to share out.
        const CHUNK: usize = 2048;
        let f = Shared(self.f.as_mut_ptr());
        let multi = self.geom.walls == Walls::Multireflection;
        let link = |l: &CurvedLink| -> f64 {
            let f = f.ptr();
            // SAFETY: every slot index of a link is inside the population array (built from
            // the lattice's own nodes); a link writes only its `back` slot, which no other link
            // reads or writes (see `CurvedLink`), so concurrent links touch disjoint memory.
            unsafe {
                let [a1, a2, b0, b1] = l.other[after].map(|s| (*f.add(s as usize)).to_f64());
                let p = f.add(l.back as usize);
                let a0 = (*p).to_f64();
                let w = &l.w;
                let v =
                    T::from_f64(w[0] * a0 + w[1] * a1 + w[2] * a2 + w[3] * b0 + w[4] * b1 + l.add);
                *p = v;
                v.to_f64() - a0
            }
        };
        if !multi {
            self.curved.par_chunks(CHUNK).for_each(|c| {
                for l in c {
                    link(l);
                }
            });
            return;
        }
        // The mass the links add (halfway bounce-back would add none).
        self.curved_gain.resize(self.curved.len(), 0.0);
        self.curved
            .par_chunks(CHUNK)
            .zip(self.curved_gain.par_chunks_mut(CHUNK))
            .for_each(|(c, g)| {
                for (l, g) in c.iter().zip(g) {
                    *g = link(l);
                }
            });
        let gain: f64 = self.curved_gain.iter().sum();
        if gain != 0.0 {
            let d = gain / self.curved.len() as f64;
            let f = &mut self.f[..];
            for l in &self.curved {
                let p = &mut f[l.back as usize];
                *p = T::from_f64(p.to_f64() - d);
            }
        }
    }

    /// Number of wall links with interpolated bounce-back.
    pub fn n_curved_links(&self) -> usize {
        self.curved.len()
    }

    /// Advances `n` steps.
    pub fn run(&mut self, n: u64) {
        for _ in 0..n {
            self.step();
        }
    }

    /// Raw population storage (deviations from w_i) in the lattice's own layout
    /// ([`Lattice::slots`] says where a node's populations are).
    pub fn raw(&self) -> &[T] {
        &self.f
    }
    /// The population storage in the dense layout, whatever the lattice's own (solid nodes
    /// zero): slot q of node n at `q * dense_stride + n`, the form checkpoints keep, so a
    /// checkpoint reads back into either layout. Every slot belongs to one node in either
    /// layout, at any time of the AA cycle, so moving slots with their nodes is exact.
    pub fn export(&self) -> Vec<T> {
        if !self.map.is_compact() {
            return self.f.to_vec();
        }
        let (fs, s) = (self.fstride, self.stride);
        let mut out = vec![T::default(); Q * fs];
        for node in (0..self.len).filter(|&n| !self.solid[n]) {
            let at = self.map.storage(node);
            for q in 0..Q {
                out[q * fs + node] = self.f[q * s + at];
            }
        }
        out
    }
    /// Restores populations saved by [`Lattice::export`] and the time. Errors when the length
    /// does not fit this lattice.
    pub fn import(&mut self, dense: &[T], time: u64) -> Result<(), String> {
        let fs = self.fstride;
        if dense.len() != Q * fs {
            return Err(format!(
                "{} stored populations, this lattice has {}",
                dense.len(),
                Q * fs
            ));
        }
        if self.map.is_compact() {
            let s = self.stride;
            for node in (0..self.len).filter(|&n| !self.solid[n]) {
                let at = self.map.storage(node);
                for q in 0..Q {
                    self.f[q * s + at] = dense[q * fs + node];
                }
            }
        } else {
            self.f.copy_from_slice(dense);
        }
        self.time = time;
        Ok(())
    }
    /// Where each node's populations are stored.
    pub fn node_map(&self) -> &NodeMap {
        &self.map
    }
    /// The per-node force field, SoA (empty unless enabled).
    pub fn force_field(&self) -> &[T] {
        &self.force
    }
    /// The force field for direct writing, SoA with `field_stride()` between components. Marks every
    /// row as forced (the kernel then reads, and `clear_force_field` zeroes, the whole field);
    /// spreaders that know which rows they touch should use `force_field_rows_mut`.
    pub fn force_field_mut(&mut self) -> &mut [T] {
        self.enable_force_field();
        let full = ForcedSpan::full(self.geom.nx);
        self.forced.iter_mut().for_each(|r| *r = full);
        self.field_zero = false;
        &mut self.force
    }
    /// The force field and the per-row spans (row = j + ny k = node / nx, x = node % nx):
    /// whoever writes into a row must grow its span over the nodes written, or the kernel
    /// ignores their forces; outside its span a row's field must be zero.
    pub fn force_field_rows_mut(&mut self) -> (&mut [T], &mut [ForcedSpan]) {
        self.enable_force_field();
        self.field_zero = false;
        (&mut self.force, &mut self.forced)
    }
    /// The velocity u = (sum f c + F/2)/rho that the last step's collision used at each node of
    /// that step's forced spans (Guo's velocity at the time before the step, with the
    /// half-force correction of the field), SoA with `field_stride()` between components, node
    /// `x + nx (j + ny k)`; empty until the force field is enabled. Outside the forced spans the
    /// values are stale. Costs three stores per forced register, where reading the velocity back
    /// from the populations after the step costs nineteen scattered loads per node.
    pub fn step_velocity(&self) -> &[T] {
        &self.vel
    }
    /// Distance between consecutive components of the force field and the step velocity
    /// (which keep the box numbering, in either layout).
    pub fn field_stride(&self) -> usize {
        self.fstride
    }
    /// Where the populations of a node sit in [`Lattice::raw`] at the current time.
    pub fn slots(&self) -> Slots<'_> {
        Slots {
            stride: self.stride,
            local: self.pattern == Pattern::Aa && self.time.is_multiple_of(2),
            aa: self.pattern == Pattern::Aa,
            map: &self.map,
        }
    }
}

/// The layout of [`Lattice::raw`] at one time: population i of node n is stored at
/// [`Slots::at`]`(slot, n')` for a slot and a node n' that these facts give (what
/// [`Lattice::populations`] reads, for code that reads the storage itself).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Slots<'a> {
    /// Distance between consecutive direction arrays of the population storage.
    pub stride: usize,
    /// The populations sit in the node's own slots, f_i in slot i of n (AA after an even number
    /// of steps). Otherwise node x gathers f_i from the post-collision value of its neighbour
    /// x - c_i ([`Slots::gathered`]), or from its own slot [`Slots::bounced`] where that
    /// neighbour is solid (plus the moving-wall term).
    pub local: bool,
    aa: bool,
    map: &'a NodeMap,
}

impl Slots<'_> {
    /// The storage index of slot `slot` of fluid node `node` (box numbering).
    #[inline(always)]
    pub fn at(&self, slot: usize, node: usize) -> usize {
        slot * self.stride + self.map.storage(node)
    }
    /// The storage index of slot `slot` of node x of `row`, minus x: constant over the piece
    /// of the row that holds x ([`NodeMap::row_start`]).
    #[inline(always)]
    pub fn row_start(&self, slot: usize, row: usize, x: usize) -> isize {
        (slot * self.stride) as isize + self.map.row_start(row, x)
    }
    /// The lattice's node map.
    pub fn map(&self) -> &NodeMap {
        self.map
    }
    /// The slot of the neighbour x - c_i that holds f_i of node x (when not `local`): the
    /// opposite slot for AA, slot i for A-B.
    #[inline(always)]
    pub fn gathered(&self, i: usize) -> usize {
        if self.aa {
            opposite(i)
        } else {
            i
        }
    }
    /// The node's own slot that holds f_i bounced back from a solid neighbour x - c_i (when not
    /// `local`): slot i for AA, the opposite slot for A-B.
    #[inline(always)]
    pub fn bounced(&self, i: usize) -> usize {
        if self.aa {
            i
        } else {
            opposite(i)
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Phase {
    Even,
    Odd,
    Pull,
}

const EVEN: u8 = 0;
const ODD: u8 = 1;
const PULL: u8 = 2;

struct Sweep<'a, T> {
    ptrs: Ptrs<T>,
    /// Population array stride (the lattice's `stride`).
    len: usize,
    /// Force field and step velocity stride (`fstride`).
    flen: usize,
    nx: usize,
    /// Where a row's storage begins and ends in x: an odd-step run that starts at `wrap_lo` or
    /// ends at `wrap_hi` reaches across the periodic x boundary of the storage.
    wrap_lo: usize,
    wrap_hi: usize,
    params: Params<T>,
    row_off: &'a [[isize; Q]],
    inner: &'a [Run],
    edges: &'a [EdgeNode],
    /// Per row, the nodes that read the force field (empty without one).
    forced: &'a [ForcedSpan],
    wall_term: &'a [([T; Q], [T; Q])],
    /// Whether the forced path zeroes the field where it read it ([`FieldStep::consume`]).
    consume: bool,
}

/// What a sweep walks: plain runs (even steps) or rows of inner and wall runs and edge nodes.
#[derive(Clone, Copy)]
enum Work<'a> {
    Runs(&'a [Run]),
    Rows(&'a [RowWork]),
}

/// Instruction sets the kernels are compiled for; the best one present is picked at run time
/// (once; `SQUEEZE_NO_AVX512` set in the environment skips AVX-512). Other crates' vector code
/// follows the same choice through [`isa`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    #[cfg(target_arch = "x86_64")]
    Avx512,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    Generic,
}

/// The instruction set the kernels use on this machine.
#[inline]
pub fn isa() -> Isa {
    static ISA: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
    *ISA.get_or_init(detect_isa)
}

fn detect_isa() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        if std::env::var_os("SQUEEZE_NO_AVX512").is_none()
            && is_x86_feature_detected!("avx512f")
            && is_x86_feature_detected!("fma")
        {
            return Isa::Avx512;
        }
        if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
            return Isa::Avx2;
        }
    }
    Isa::Generic
}

/// Name of the instruction set the kernels use on this machine.
pub fn isa_name() -> &'static str {
    match isa() {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => "avx512",
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => "avx2",
        Isa::Generic => "generic",
    }
}

// The run sweep compiled for each instruction set: the generic body is inlined into each.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn work_avx512<S: Simd, const P: u8, const FIELD: bool>(
    s: &Sweep<'_, S::Scalar>,
    w: Work<'_>,
) where
    S::Scalar: Real,
{
    s.work_generic::<S, P, FIELD>(w)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn work_avx2<S: Simd, const P: u8, const FIELD: bool>(s: &Sweep<'_, S::Scalar>, w: Work<'_>)
where
    S::Scalar: Real,
{
    s.work_generic::<S, P, FIELD>(w)
}

impl<T: Real> Sweep<'_, T> {
    /// Sweeps `work` cut at items `[a, m, b, c]`: from `a` to the end and then from the start
    /// to `a` when `m` is the end; otherwise in two halves side by side (`rayon::join`), the
    /// calling thread's `a..m` then `b..c`, the other's `m..b`, `c..` then `..a`.
    fn dispatch(&self, work: Work<'_>, cut: [usize; 4], phase: Phase, field: bool) {
        // Chunks small enough for load balance, large enough to amortise scheduling.
        const CHUNK: usize = 16;
        let isa = isa();
        let one = |w: Work<'_>| {
            macro_rules! go {
                ($p:expr, $fld:expr) => {
                    match isa {
                        // SAFETY: the instruction set was detected at run time.
                        #[cfg(target_arch = "x86_64")]
                        Isa::Avx512 => unsafe {
                            work_avx512::<T::Avx512, { $p }, { $fld }>(self, w)
                        },
                        // SAFETY: as above.
                        #[cfg(target_arch = "x86_64")]
                        Isa::Avx2 => unsafe { work_avx2::<T::Avx2, { $p }, { $fld }>(self, w) },
                        Isa::Generic => self.work_generic::<T, { $p }, { $fld }>(w),
                    }
                };
            }
            match (phase, field) {
                (Phase::Even, false) => go!(EVEN, false),
                (Phase::Even, true) => go!(EVEN, true),
                (Phase::Odd, false) => go!(ODD, false),
                (Phase::Odd, true) => go!(ODD, true),
                (Phase::Pull, false) => go!(PULL, false),
                (Phase::Pull, true) => go!(PULL, true),
            }
        };
        // Both halves: [a, m) then [b, c); [m, b), [c, ..) then [.., a).
        let [a, m, b, c] = cut;
        macro_rules! sweep {
            ($r:expr, $w:path) => {{
                let r = $r;
                if m == r.len() {
                    r[a..]
                        .par_chunks(CHUNK)
                        .chain(r[..a].par_chunks(CHUNK))
                        .for_each(|c| one($w(c)))
                } else {
                    rayon::join(
                        || {
                            r[a..m]
                                .par_chunks(CHUNK)
                                .chain(r[b..c].par_chunks(CHUNK))
                                .for_each(|c| one($w(c)))
                        },
                        || {
                            r[m..b]
                                .par_chunks(CHUNK)
                                .chain(r[c..].par_chunks(CHUNK))
                                .chain(r[..a].par_chunks(CHUNK))
                                .for_each(|c| one($w(c)))
                        },
                    );
                }
            }};
        }
        match work {
            Work::Runs(r) => sweep!(r, Work::Runs),
            Work::Rows(r) => sweep!(r, Work::Rows),
        }
    }
}

impl<T: Real> Sweep<'_, T> {
    /// A chunk of work: runs, or rows (their inner and wall runs, then their edge nodes).
    #[inline(always)]
    fn work_generic<S: Simd<Scalar = T>, const P: u8, const FIELD: bool>(&self, w: Work<'_>) {
        match w {
            Work::Runs(runs) => self.runs_generic::<S, P, FIELD>(runs),
            Work::Rows(rows) => {
                let k = Consts::<T>::new(&self.params);
                let phase = if P == ODD { Phase::Odd } else { Phase::Pull };
                let moving = !self.wall_term.is_empty();
                for row in rows {
                    let span = if FIELD {
                        self.forced[row.row as usize]
                    } else {
                        ForcedSpan::NONE
                    };
                    self.runs_generic::<S, P, FIELD>(
                        &self.inner[row.runs.0 as usize..row.runs.1 as usize],
                    );
                    // Edge nodes read the field only inside the span (elsewhere it is zero, and
                    // its lines, next to the walls far from a membrane, are never in cache).
                    let start = row.row as usize * self.nx;
                    for e in row.edges.0 as usize..row.edges.1 as usize {
                        let term = if moving {
                            Some(&self.wall_term[e])
                        } else {
                            None
                        };
                        let edge = &self.edges[e];
                        let x = edge.node as usize - start;
                        let field = x >= span.lo as usize && x < span.hi as usize;
                        // SAFETY: edge nodes are fluid, their neighbour indices precomputed in range.
                        unsafe { self.edge_node(edge, term, phase, field, &k) };
                    }
                }
            }
        }
    }

    /// Every run in `runs`, in registers of nodes (masked at the ends).
    #[inline(always)]
    fn runs_generic<S: Simd<Scalar = T>, const P: u8, const FIELD: bool>(&self, runs: &[Run]) {
        let wide = Consts::<S>::new(&self.params);
        for r in runs {
            let span = if FIELD {
                self.forced[r.row as usize]
            } else {
                ForcedSpan::NONE
            };
            if span.is_empty() || span.hi <= r.x0 || span.lo >= r.x1 {
                self.run_one::<S, P, false>(r, &wide, span);
            } else {
                self.run_one::<S, P, true>(r, &wide, span);
            }
        }
    }

    #[inline(always)]
    /// With `FIELD`, the registers that overlap `span` take the forced path, the others the
    /// plain one (one walk along the run: splitting it into separate runs restarted the
    /// prefetch streams and cost more than the forced path over whole rows).
    fn run_one<S: Simd<Scalar = T>, const P: u8, const FIELD: bool>(
        &self,
        r: &Run,
        wide: &Consts<S>,
        span: ForcedSpan,
    ) {
        // Populations at storage `pbase + x`, the force field and step velocity at `fbase + x`.
        let (pbase, fbase) = (r.base, r.row as usize * self.nx);
        let off = &self.row_off[r.row as usize];
        let len = self.len;
        let (f, g) = (self.ptrs.f, self.ptrs.g);
        // Where population i of the row's node x = 0 is read from and written to; node x adds x.
        // Array q is read and written at the same place (x + c_q) on odd steps, so each step
        // touches one slot per node and direction. (Pointers are formed with wrapping
        // arithmetic: x = 0 of the first row, shifted by c_x = -1, lies before the array.)
        let at = |p: *mut T, q: usize, shift: isize| {
            p.wrapping_offset((q * len) as isize + pbase + shift)
        };
        // Along a wall link (bit set in `r.wall`) incoming i is the population that left
        // towards the wall, from the node's own slot, and outgoing i goes back into it: the
        // scalar edge path's choices, fixed for the run.
        let wall = |i: usize| r.wall & (1 << i) != 0;
        let src: [*mut T; Q] = std::array::from_fn(|i| {
            let o = opposite(i);
            match P {
                EVEN => at(f, i, 0),
                ODD if wall(o) => at(f, i, 0),
                ODD => at(f, o, off[o]),
                _ if wall(o) => at(f, o, 0),
                _ => at(f, i, off[o]),
            }
        });
        let dst: [*mut T; Q] = std::array::from_fn(|i| match P {
            EVEN => at(f, opposite(i), 0),
            ODD if wall(i) => at(f, opposite(i), 0),
            ODD => at(f, i, off[i]),
            _ => at(g, i, 0),
        });
        let force = self.ptrs.force.wrapping_add(fbase);
        let vel = self.ptrs.vel.wrapping_add(fbase);
        let flen = self.flen;
        // Whether the register of `n` nodes from x overlaps the forced span.
        let forced = |x: usize, n: usize| FIELD && x + n > span.lo as usize && x < span.hi as usize;
        // The span's force lines, asked for before the sweep reaches them (a few registers of a
        // row give the hardware prefetcher no stream to follow).
        #[cfg(target_arch = "x86_64")]
        if FIELD {
            let per_line = 64 / std::mem::size_of::<T>();
            for a in 0..3 {
                let mut x = span.lo as usize;
                while x < (span.hi as usize).next_multiple_of(per_line) {
                    // SAFETY: a prefetch never faults.
                    unsafe {
                        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                            force.wrapping_add(a * flen + x) as *const i8,
                        )
                    };
                    x += per_line;
                }
            }
        }
        let mut x = r.x0 as usize;
        let end = r.x1 as usize;
        // A partial register up to the next register boundary (so the vector accesses of the
        // directions with c_x = 0, and all even-step accesses, are aligned), whole registers,
        // then a partial register for the rest: masked loads and stores, never a scalar loop.
        // On odd (and pull) steps a run that starts at x = 0 or ends at x = nx reaches across
        // the periodic x boundary: its first or last register goes through `block_wrap`.
        let wrap_lo = P != EVEN && x == self.wrap_lo;
        let wrap_hi = P != EVEN && end == self.wrap_hi;
        // SAFETY: runs hold fluid nodes whose fluid neighbours (odd and pull phases) are in
        // range and whose wall links read their own slots; see the module docs for why threads
        // never share a slot.
        let storage = |x: usize| (pbase + x as isize) as usize;
        let aligned_end = |x: usize| x + (storage(x).next_multiple_of(S::LANES) - storage(x));
        // The incoming populations that cross the periodic boundary, read (one scalar each)
        // before this row stores anything: measured faster than reading them inside the row-end
        // registers, where a scalar load waits behind the row's vector stores (probably false
        // 4 KiB address aliasing with them).
        let mut wrap_in = [T::default(); Q];
        if wrap_lo || wrap_hi {
            let nx = self.nx as isize;
            for (i, w) in wrap_in.iter_mut().enumerate() {
                let cx = C[opposite(i)][0];
                if wrap_lo && cx < 0 {
                    let far = src[i].wrapping_add(x).wrapping_offset(nx);
                    #[cfg(target_arch = "x86_64")]
                    // SAFETY: a prefetch never faults.
                    unsafe {
                        std::arch::x86_64::_mm_prefetch::<{ HINT }>(
                            far.wrapping_offset(WRAP_AHEAD * nx) as *const i8,
                        )
                    };
                    // SAFETY: x = 0 of a run that wraps: `far` is node nx - 1 of the source
                    // row, inside the array (the run's rows are in range, see below).
                    *w = unsafe { *far };
                }
                if wrap_hi && cx > 0 {
                    // SAFETY: end = nx: node 0 of the source row, inside the array.
                    *w = unsafe { *src[i].wrapping_add(end - 1).wrapping_offset(-nx) };
                }
            }
        }
        if wrap_lo {
            let n = ((storage(x) / S::LANES + 1) * S::LANES - storage(x)).min(end - x);
            let hi = wrap_hi && x + n == end;
            // SAFETY: the run's nodes and their neighbours are in range (above); the CPU has
            // `S`'s instruction set (the caller's dispatch).
            unsafe {
                if forced(x, n) {
                    self.block_wrap::<S, P, true>(
                        &src, &dst, &wrap_in, force, vel, x, n, wide, true, hi,
                    )
                } else {
                    self.block_wrap::<S, P, false>(
                        &src, &dst, &wrap_in, force, vel, x, n, wide, true, hi,
                    )
                }
            };
            x += n;
            if x == end {
                return;
            }
        }
        // Start of the register that holds x = nx - 1, when it needs the wrap.
        let stop = if wrap_hi {
            x + ((storage(end - 1) / S::LANES * S::LANES).max(storage(x)) - storage(x))
        } else {
            end
        };
        // A partial register of `n` nodes from x, forced or not.
        macro_rules! block_at {
            ($x:expr, $n:expr) => {{
                macro_rules! go {
                    ($fld:literal) => {
                        block::<S, $fld>(
                            &src,
                            &dst,
                            P != PULL,
                            force,
                            vel,
                            flen,
                            $x,
                            $n,
                            wide,
                            self.consume,
                        )
                    };
                }
                if forced($x, $n) {
                    go!(true)
                } else {
                    go!(false)
                }
            }};
        }
        let head = aligned_end(x).min(stop) - x;
        if head > 0 {
            // SAFETY: nodes x..x + head of the run (in range, above).
            unsafe { block_at!(x, head) };
            x += head;
        }
        // Whole registers, software-pipelined: the next register's moments (its loads, sums
        // and the division) are taken before the current one is relaxed and stored, so the
        // core has the next register's independent work while it finishes the current one.
        // (Loading the next register before storing this one is safe: every slot is read and
        // written by one node only in a step, and the two registers hold different nodes.)
        if x + S::LANES <= stop {
            let at = |x: usize| Streams::<S, false> {
                src: &src,
                dst: &dst,
                in_place: P != PULL,
                x,
                n: S::LANES,
            };
            // SAFETY: whole registers of the run's nodes (x + LANES <= stop, in range above).
            let mut m = unsafe { whole_moments(&at(x), wide) };
            loop {
                let next = x + S::LANES;
                let more = next + S::LANES <= stop;
                let m_next = if more {
                    // SAFETY: next + LANES <= stop, as above.
                    unsafe { whole_moments(&at(next), wide) }
                } else {
                    m
                };
                // SAFETY: the register at x, as above; it is stored after the next one's loads,
                // which touch other nodes' slots only.
                unsafe {
                    if forced(x, S::LANES) {
                        whole_relax::<S, true>(&mut at(x), m, force, vel, flen, wide, self.consume)
                    } else {
                        whole_relax::<S, false>(&mut at(x), m, force, vel, flen, wide, self.consume)
                    }
                };
                x = next;
                m = m_next;
                if !more {
                    break;
                }
            }
        }
        if x < stop {
            // SAFETY: nodes x..stop of the run, as above.
            unsafe { block_at!(x, stop - x) };
            x = stop;
        }
        if wrap_hi {
            let n = end - x;
            // SAFETY: the run's last nodes x..end, as above.
            unsafe {
                if forced(x, n) {
                    self.block_wrap::<S, P, true>(
                        &src, &dst, &wrap_in, force, vel, x, n, wide, false, true,
                    )
                } else {
                    self.block_wrap::<S, P, false>(
                        &src, &dst, &wrap_in, force, vel, x, n, wide, false, true,
                    )
                }
            };
        }
    }

    /// A register of `n` nodes from x whose first lane sits at x = 0 (`lo`) and/or whose last
    /// lane sits at x = nx - 1 (`hi`), on an odd (or pull) step: the links that cross the
    /// periodic x boundary are read from (and, on odd steps, written to) the other end of the
    /// row, one lane each, and masked out of the plain vector access.
    ///
    /// With the same look-ahead prefetch as an ordinary register and the crossing lanes stored
    /// to the other end as scalar stores (they were single-lane masked stores), these two
    /// registers no longer cost about five ordinary ones: odd steps f32 322-331 -> 365-418
    /// MLUPS, f64 182 -> 202 (periodic 208 x 52 x 52). The directions that do not cross take
    /// plain accesses when the register is whole: equal on Zen 1, but on Zen 3 a masked store
    /// is slow, and the odd step went 143-145 -> 156 MLUPS (f32, one thread).
    #[inline(always)]
    unsafe fn block_wrap<S: Simd<Scalar = T>, const P: u8, const FIELD: bool>(
        &self,
        src: &[*mut T; Q],
        dst: &[*mut T; Q],
        wrap_in: &[T; Q],
        force: *mut T,
        vel: *mut T,
        x: usize,
        n: usize,
        k: &Consts<S>,
        lo: bool,
        hi: bool,
    ) {
        if P == ODD && n == S::LANES && !(lo && hi) {
            return self.block_ends::<S, FIELD>(src, wrap_in, force, vel, x, k, lo);
        }
        let len = self.flen;
        let nx = self.nx as isize;
        let all = crate::simd::lanes_mask(n);
        // A whole register whose lanes all stay in the row takes plain vector accesses: masked
        // stores are slow on AMD cores (on Zen 3 they were a tenth of the odd step's time).
        let full = crate::simd::lanes_mask(S::LANES);
        // Which end lanes of a register cross the boundary along a link with x-component cx,
        // and the mask of the lanes that do not.
        let masks = |cx: i32| -> (bool, bool, u32) {
            let l = lo && cx < 0;
            let h = hi && cx > 0;
            let mut m = all;
            if l {
                m &= !1;
            }
            if h {
                m &= !(1 << (n - 1));
            }
            (l, h, m)
        };
        let zero = S::splat(T::default());
        let mut v = [zero; Q];
        for (i, vi) in v.iter_mut().enumerate() {
            // Incoming i comes from x - c_i = x + c_o.
            let (l, h, m) = masks(C[opposite(i)][0]);
            let p = src[i].wrapping_add(x);
            #[cfg(target_arch = "x86_64")]
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                p.wrapping_add(PF * S::LANES) as *const i8,
            );
            let mut r = if m == full {
                S::load(p)
            } else {
                S::load_masked(p, m)
            };
            if l {
                r = r.insert(0, wrap_in[i]);
            }
            if h {
                r = r.insert(n - 1, wrap_in[i]);
            }
            *vi = r;
        }
        let mut extra = [zero; 3];
        if FIELD {
            for (a, e) in extra.iter_mut().enumerate() {
                let p = force.wrapping_add(a * len + x);
                *e = S::load_partial(p, n);
                if self.consume {
                    zero.store_partial(p, n);
                }
            }
        }
        let u = collide::<S, FIELD>(&mut v, &extra, k);
        if FIELD {
            for (a, ua) in u.iter().enumerate() {
                ua.store_partial(vel.wrapping_add(a * len + x), n);
            }
        }
        for (i, vi) in v.iter().enumerate() {
            let p = dst[i].wrapping_add(x);
            if P == ODD {
                let (l, h, m) = masks(C[i][0]);
                if m == full {
                    vi.store(p);
                } else {
                    vi.store_masked(p, m);
                }
                if l {
                    *p.wrapping_offset(nx) = vi.lane(0);
                }
                if h {
                    // Lane n - 1 to p + n - 1 - nx.
                    *p.wrapping_offset(n as isize - 1 - nx) = vi.lane(n - 1);
                }
            } else if n == S::LANES {
                vi.store(p);
            } else {
                vi.store_partial(p, n);
            }
        }
    }

    /// A whole row-end register on an odd step (`lo`: the first of the row, else the last; not
    /// both), without masked accesses. A direction whose end lane crosses the periodic boundary
    /// gets that lane from `wrap_in` (read from the far end) and sends it there as a scalar;
    /// its other lanes are read and written with plain half-register accesses that touch only
    /// their own slots (the first register's incoming lanes with a whole load one lane over,
    /// which reads only this row's slots not yet written). Loads or stores reaching one lane
    /// over into a neighbouring register's slots were slower than the masks (a load that
    /// overlaps an earlier store in part waits for it). Against the masked path: odd steps
    /// 152-155 -> 161-164 MLUPS (f32, one thread), 307-312 -> 337-341 (two threads).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    unsafe fn block_ends<S: Simd<Scalar = T>, const FIELD: bool>(
        &self,
        src: &[*mut T; Q],
        wrap_in: &[T; Q],
        force: *mut T,
        vel: *mut T,
        x: usize,
        k: &Consts<S>,
        lo: bool,
    ) {
        struct Ends<'a, T> {
            src: &'a [*mut T; Q],
            wrap_in: &'a [T; Q],
            x: usize,
            nx: isize,
            lo: bool,
        }
        impl<T: Real, S: Simd<Scalar = T>> crate::kernel::Populations<S> for Ends<'_, T> {
            #[inline(always)]
            fn get(&self, i: usize) -> S {
                // Incoming i comes from x - c_i = x + c_o.
                let cx = C[opposite(i)][0];
                let p = self.src[i].wrapping_add(self.x);
                // SAFETY: the slots one lane over are this row's (see `block_ends`).
                unsafe {
                    if self.lo && cx < 0 {
                        S::load(p.wrapping_add(1)).shift_up(self.wrap_in[i])
                    } else if !self.lo && cx > 0 {
                        S::load_but_last(p, self.wrap_in[i])
                    } else {
                        S::load(p)
                    }
                }
            }
            #[inline(always)]
            fn set(&mut self, i: usize, v: S) {
                // Outgoing i goes to x + c_i, where the pair's partner was read from.
                let cx = C[i][0];
                let p = self.src[opposite(i)].wrapping_add(self.x);
                let lanes = S::LANES as isize;
                // SAFETY: as for `get`; the far-end slot is the one `wrap_in` was read from.
                unsafe {
                    if self.lo && cx < 0 {
                        v.store_but_first(p);
                        *p.wrapping_offset(self.nx) = v.lane(0);
                    } else if !self.lo && cx > 0 {
                        v.store_but_last(p);
                        *p.wrapping_offset(lanes - 1 - self.nx) = v.lane(S::LANES - 1);
                    } else {
                        v.store(p)
                    }
                }
            }
        }
        let len = self.flen;
        #[cfg(target_arch = "x86_64")]
        for p in src {
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                p.wrapping_add(x + PF * S::LANES) as *const i8,
            );
        }
        let zero = S::splat(T::default());
        let mut extra = [zero; 3];
        if FIELD {
            for (a, e) in extra.iter_mut().enumerate() {
                let p = force.wrapping_add(a * len + x);
                *e = S::load(p);
                if self.consume {
                    zero.store(p);
                }
            }
        }
        let mut pops = Ends {
            src,
            wrap_in,
            x,
            nx: self.nx as isize,
            lo,
        };
        let u = collide::<S, FIELD>(&mut pops, &extra, k);
        if FIELD {
            for (a, ua) in u.iter().enumerate() {
                ua.store(vel.wrapping_add(a * len + x));
            }
        }
    }

    /// The scalar path for nodes next to a wall (odd or pull phase).
    #[inline(always)]
    unsafe fn edge_node(
        &self,
        e: &EdgeNode,
        term: Option<&([T; Q], [T; Q])>,
        phase: Phase,
        field: bool,
        k: &Consts<T>,
    ) {
        let len = self.flen;
        let f = self.ptrs.f;
        let node = e.node as usize;
        let mut v = [T::default(); Q];
        for i in 0..Q {
            v[i] = *f.add(e.src[i] as usize);
        }
        if let Some((t_in, _)) = term {
            for i in 0..Q {
                v[i] += t_in[i];
            }
        }
        let mut extra = [T::default(); 3];
        if field {
            for (a, x) in extra.iter_mut().enumerate() {
                let p = self.ptrs.force.add(a * len + node);
                *x = *p;
                if self.consume {
                    *p = T::default();
                }
            }
            let u = collide::<T, true>(&mut v, &extra, k);
            for (a, ua) in u.iter().enumerate() {
                *self.ptrs.vel.add(a * len + node) = *ua;
            }
        } else {
            collide::<T, false>(&mut v, &extra, k);
        }
        if let Some((_, t_out)) = term {
            for i in 0..Q {
                v[i] += t_out[i];
            }
        }
        let out = if phase == Phase::Pull { self.ptrs.g } else { f };
        for i in 0..Q {
            *out.add(e.dst[i] as usize) = v[i];
        }
    }
}

/// Software prefetch distance of the kernel, in registers: every load of a register also asks
/// for the same stream `PF` registers (256 bytes) ahead. Aligned streams get no help from the
/// split lines of misaligned ones, and the hardware prefetcher alone left the even step at about
/// 0.8 of its rate with this (measured on the periodic 208 x 52 x 52 box, alternating, f64:
/// 0 -> 162-166 MLUPS, 2 -> 153-180, 3 -> 194-196, 4 -> 198-209, 5 -> 203-205, 6 -> 187-196,
/// 8 -> 171-172; f32 gains 5-10 %).
const PF: usize = 4;
/// How many rows ahead the far end of a periodic row (where the row-end registers read and
/// write the crossing lanes) is prefetched, for writing: odd steps 3-6 % faster than without,
/// measured in one process; 2 and 5 rows, or a prefetch into L2, the same.
#[cfg(target_arch = "x86_64")]
const WRAP_AHEAD: isize = 2;
#[cfg(target_arch = "x86_64")]
const HINT: i32 = std::arch::x86_64::_MM_HINT_ET0;
/// Loads, collides and stores the `n` (1 <= n <= `S::LANES`) consecutive nodes from x with
/// masked accesses (a register at the start or end of a run; whole registers go through
/// `whole_moments` and `whole_relax`): population i comes from `src[i] + x` and goes to
/// `dst[i] + x` (to `src[opposite(i)] + x`, the same slot, when `in_place`).
///
/// # Safety
/// The pointers plus x must address the run's slots (see `run_one`).
#[inline(always)]
unsafe fn block<S: Simd, const FIELD: bool>(
    src: &[*mut S::Scalar; Q],
    dst: &[*mut S::Scalar; Q],
    in_place: bool,
    force: *mut S::Scalar,
    vel: *mut S::Scalar,
    len: usize,
    x: usize,
    n: usize,
    k: &Consts<S>,
    consume: bool,
) {
    let zero = S::splat(Default::default());
    // A prefetch never faults, wherever it points.
    #[cfg(target_arch = "x86_64")]
    for p in src {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
            p.wrapping_add(x + PF * S::LANES) as *const i8,
        );
    }
    let mut extra = [zero; 3];
    if FIELD {
        for (a, e) in extra.iter_mut().enumerate() {
            let p = force.wrapping_add(a * len + x);
            *e = S::load_partial(p, n);
            if consume {
                zero.store_partial(p, n);
            }
        }
    }
    let mut pops = Streams::<S, true> {
        src,
        dst,
        in_place,
        x,
        n,
    };
    let u = collide::<S, FIELD>(&mut pops, &extra, k);
    if FIELD {
        // The velocity the collision used, for the immersed boundary (forced registers only).
        for (a, ua) in u.iter().enumerate() {
            let p = vel.wrapping_add(a * len + x);
            ua.store_partial(p, n);
        }
    }
}

/// The moments of a whole register for the pipelined sweep (see `run_one`), with its prefetch.
///
/// # Safety
/// As for `block`.
#[inline(always)]
unsafe fn whole_moments<S: Simd>(r: &Streams<'_, S, false>, k: &Consts<S>) -> Moments<S> {
    #[cfg(target_arch = "x86_64")]
    for p in r.src {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
            p.wrapping_add(r.x + PF * S::LANES) as *const i8,
        );
    }
    moments(r, k)
}

/// Relaxes and stores a whole register whose moments `m` were taken before (see `run_one`).
///
/// # Safety
/// As for `block`.
#[inline(always)]
unsafe fn whole_relax<S: Simd, const FIELD: bool>(
    r: &mut Streams<'_, S, false>,
    m: Moments<S>,
    force: *mut S::Scalar,
    vel: *mut S::Scalar,
    len: usize,
    k: &Consts<S>,
    consume: bool,
) {
    let x = r.x;
    let zero = S::splat(Default::default());
    let mut extra = [zero; 3];
    if FIELD {
        for (a, e) in extra.iter_mut().enumerate() {
            let p = force.wrapping_add(a * len + x);
            *e = S::load(p);
            if consume {
                zero.store(p);
            }
        }
    }
    let u = relax::<S, FIELD>(r, m, &extra, k);
    if FIELD {
        for (a, ua) in u.iter().enumerate() {
            ua.store(vel.wrapping_add(a * len + x));
        }
    }
}

/// `Geometry::is_solid` at a point at most one node outside the domain, read from the voxel mask:
/// the same answer (the mask is that test at the nodes; the wraps and the outside-is-solid rule
/// are repeated here) without the geometry's arithmetic, which made lattice construction slow.
fn solid_near(geom: &Geometry, mask: &[bool], a: i64, b: i64, c: i64) -> bool {
    let (py, pz) = geom.periodic_yz();
    let step = |v: i64, n: usize, periodic: bool| -> Option<usize> {
        let n = n as i64;
        match (v < 0, v >= n) {
            (true, _) if periodic => Some((v + n) as usize),
            (_, true) if periodic => Some((v - n) as usize),
            (false, false) => Some(v as usize),
            _ => None,
        }
    };
    match (
        step(a, geom.nx, true),
        step(b, geom.ny, py),
        step(c, geom.nz, pz),
    ) {
        (Some(a), Some(b), Some(c)) => mask[a + geom.nx * (b + geom.ny * c)],
        _ => true,
    }
}

/// A zero-initialised buffer whose first element sits on a 128-byte boundary.
pub struct AlignedVec<T> {
    buf: Vec<T>,
    start: usize,
    len: usize,
}

impl<T: Real> AlignedVec<T> {
    fn zeroed(len: usize) -> Self {
        let pad = 128 / std::mem::size_of::<T>();
        // Zeroed allocation: large buffers come straight from mmap, untouched, so the advice
        // below takes effect before the first write.
        let buf = vec![T::default(); len + pad];
        let addr = buf.as_ptr() as usize;
        advise_huge_pages(addr, (len + pad) * std::mem::size_of::<T>());
        let start = (addr.next_multiple_of(128) - addr) / std::mem::size_of::<T>();
        AlignedVec { buf, start, len }
    }
}

/// Asks the kernel to back the 2 MiB-aligned interior of a buffer with transparent huge pages: an
/// odd AA step touches 19 arrays in three z-planes at once, too many 4 KiB pages for the TLB.
/// Advice only; ignored where unsupported.
fn advise_huge_pages(addr: usize, bytes: usize) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let start = addr.next_multiple_of(HUGE);
        let end = (addr + bytes) / HUGE * HUGE;
        if std::env::var_os("SQUEEZE_NO_THP").is_none() && end > start {
            // SAFETY: the range lies inside a live allocation; madvise changes no contents.
            unsafe {
                libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (addr, bytes);
}

impl<T> std::ops::Deref for AlignedVec<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        &self.buf[self.start..self.start + self.len]
    }
}

impl<T> std::ops::DerefMut for AlignedVec<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        &mut self.buf[self.start..self.start + self.len]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Duct, GeometryConfig, NeckKind};

    #[test]
    fn masked_solid_test_equals_the_geometry() {
        let mut cases = Vec::new();
        for duct in [Duct::Square, Duct::Circular, Duct::Slit, Duct::Periodic] {
            cases.push(GeometryConfig::plain(9, 8, 7, duct));
        }
        cases.push(GeometryConfig::constriction(20, 12, 12, 2.5, 6));
        let mut pipe = GeometryConfig::plain(6, 12, 12, Duct::Square);
        pipe.neck = NeckKind::Infinite;
        pipe.neck_radius = Some(3.5);
        cases.push(pipe);
        for cfg in cases {
            let geom = cfg.resolve().unwrap();
            let mask = geom.voxelise();
            let (mut checked, mut solid) = (0, 0);
            for k in -1..=geom.nz as i64 {
                for j in -1..=geom.ny as i64 {
                    for i in -1..=geom.nx as i64 {
                        let expect = geom.is_solid(i, j, k);
                        assert_eq!(solid_near(&geom, &mask, i, j, k), expect, "{i} {j} {k}");
                        checked += 1;
                        solid += expect as usize;
                    }
                }
            }
            assert!(solid > 0 && solid < checked || geom.duct == Duct::Periodic);
        }
    }
}
