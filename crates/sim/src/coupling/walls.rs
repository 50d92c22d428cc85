//! The walls as the coupling sees them: the kernel renormalised over a stencil's fluid cells,
//! the queries of the node update (is a point clear of every wall), the membrane's short-range
//! repulsion from the walls, and the contact of a node with the wall (no penetration).

use squeeze_lattice::{Geometry, Walls};

use super::kernel::{floor, Kernel, Stencil};
use super::window::{Window, SOLID};

impl Window {
    /// 1 / (sum of the stencil weights on fluid cells) where the stencil reaches solid cells
    /// (0 if it lies entirely in the solid), exactly 1 elsewhere.
    #[inline]
    pub(super) fn fluid_norm(&self, s: &Stencil) -> f64 {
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

/// The membrane's short-range repulsion from the walls: a node closer than `range` to the true
/// wall surface feels `stiffness (range - distance)` along the wall normal, the force of the
/// potential `stiffness/2 (range - distance)^2`. It is what keeps the membrane off the wall, as
/// the lubrication film does: the surface of equal distance `range` rounds the neck's sharp
/// entry and exit edges to a radius `range`, so a membrane that slides over them is not folded
/// over a corner sharper than its own mesh. Without it (range 0) nodes reach the wall itself
/// and only the kinematic no-penetration condition (`move_node`) holds them; a node that
/// wraps the sharp entry edge then carries forces of order 0.6, against 0.03 elsewhere, most of
/// its kernel lies in the solid, and the fluid there runs away within a few hundred steps
/// (R0 = 6.5, F_m = 1.5e-4 on the paper's geometry, docs/simulation.md).
///
/// `contact` is the distance (nodes) within which a node lies on the wall: there the wall
/// carries the part of the node's total force that presses into it (the contact's normal
/// reaction), which is therefore not spread into the fluid (see [`WallRepulsion::hold`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallRepulsion {
    pub range: f64,
    pub stiffness: f64,
    pub contact: f64,
}

impl WallRepulsion {
    /// Adds the repulsion to the nodal forces; returns the number of nodes within range.
    pub fn add(&self, geom: &Geometry, x: &[[f64; 3]], f: &mut [[f64; 3]]) -> usize {
        if self.range <= 0.0 || geom.walls == Walls::Staircase {
            return 0;
        }
        let mut n = 0;
        for (p, f) in x.iter().zip(f.iter_mut()) {
            let (d, normal) = geom.wall_distance(*p);
            if d < self.range {
                n += 1;
                let m = self.stiffness * (self.range - d.max(0.0));
                for a in 0..3 {
                    f[a] += m * normal[a];
                }
            }
        }
        n
    }

    /// The wall's reaction on the nodes that lie on it: a node closer than `contact` to the
    /// true wall surface loses the component of its force `f` (membrane, repulsion and
    /// external, all added before) along the wall normal that points into the wall; a force
    /// that pulls it off the wall is kept whole. Returns the number of nodes whose force the
    /// wall took a part of.
    ///
    /// A membrane pressed onto the wall puts its load on the wall, not into the fluid. Spread
    /// into the fluid instead, the load of a node on the wall lands on the few fluid cells its
    /// renormalised kernel keeps there (a quarter of the kernel at the bore's wall), where it
    /// drives the fluid against the no-slip wall, and the node, which cannot move into the
    /// wall, passes it on the next step again: on the paper's geometry a capsule of R0 = 8
    /// held at the entry at F_m = 2e-4 with its volume held grew a fold there and became
    /// unstable (docs/simulation.md, "The wall contact").
    pub fn hold(&self, geom: &Geometry, x: &[[f64; 3]], f: &mut [[f64; 3]]) -> usize {
        if self.contact <= 0.0 || geom.walls == Walls::Staircase {
            return 0;
        }
        let mut n = 0;
        for (p, f) in x.iter().zip(f.iter_mut()) {
            let (d, normal) = geom.wall_distance(*p);
            if d < self.contact {
                // `normal` points from the wall into the fluid: fn < 0 presses into the wall.
                let fnormal = f[0] * normal[0] + f[1] * normal[1] + f[2] * normal[2];
                if fnormal < 0.0 {
                    n += 1;
                    for a in 0..3 {
                        f[a] -= fnormal * normal[a];
                    }
                }
            }
        }
        n
    }
}

/// Euclidean length.
#[inline]
pub(crate) fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Moves one membrane node by its interpolated velocity, `x += u`, held out of the walls (see
/// `Coupled::step`); `u` becomes the displacement actually made. Returns 1 if the node touched
/// a wall, or the node and the cause of an instability.
///
/// The wall is the one the fluid sees: with interpolated walls the true surface (the signed
/// distance of [`Geometry::wall_distance`], smooth along a cylinder), with the staircase the
/// halfway surfaces of the voxels (the solid fraction 1/2 of [`solid_fraction`]).
pub(crate) fn move_node(
    geom: &Geometry,
    window: &Window,
    v: usize,
    x: &mut [f64; 3],
    u: &mut [f64; 3],
) -> Result<usize, (usize, String)> {
    let next = [x[0] + u[0], x[1] + u[1], x[2] + u[2]];
    if !next.iter().all(|c| c.is_finite()) {
        return Err((v, format!("membrane node {v} has a non-finite position")));
    }
    // Far from walls (the usual case) the window answers without the geometry: a lattice cell
    // whose eight corners are fluid lies wholly in the fluid for either wall surface.
    if window.all_fluid_around(next) {
        *x = next;
        return Ok(0);
    }
    let surface = if geom.walls == Walls::Staircase {
        Surface::Voxels
    } else {
        Surface::True
    };
    // Depth past the wall (> 0 inside) and the normal pointing into the wall.
    let depth = |p: [f64; 3]| -> (f64, [f64; 3]) {
        match surface {
            Surface::True => {
                let (d, n) = geom.wall_distance(p);
                (-d, n.map(|c| -c))
            }
            Surface::Voxels => {
                let (sf, g) = solid_fraction_grad(geom, p);
                (sf - 0.5, g)
            }
        }
    };
    let (d0, grad) = depth(next);
    if d0 <= 0.0 {
        *x = next;
        return Ok(0);
    }
    // No penetration: the wall is impermeable to the membrane. Remove the velocity component
    // along the wall normal.
    let g = norm(grad);
    if g > 0.0 {
        let n = grad.map(|c| c / g);
        let un = u[0] * n[0] + u[1] * n[1] + u[2] * n[2];
        if un > 0.0 {
            for a in 0..3 {
                u[a] -= un * n[a];
            }
        }
    }
    // Then project the position back onto the wall surface along the normal, so the node
    // slides along the wall instead of stopping (one step on a plane or a cylinder; Newton
    // steps on the trilinear solid fraction).
    let mut next = [x[0] + u[0], x[1] + u[1], x[2] + u[2]];
    for _ in 0..8 {
        let (d, g) = depth(next);
        let g2 = g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
        if d <= 0.0 || g2 == 0.0 {
            break;
        }
        let step_back = (d + 1e-9) / g2;
        for a in 0..3 {
            next[a] -= step_back * g[a];
        }
    }
    if depth(next).0 > 0.0 {
        next = *x;
    }
    for a in 0..3 {
        u[a] = next[a] - x[a];
    }
    if depth(next).0 > 0.0 {
        return Err((
            v,
            format!(
                "membrane node {v} entered the wall at ({:.2}, {:.2}, {:.2})",
                next[0], next[1], next[2]
            ),
        ));
    }
    *x = next;
    Ok(1)
}

/// The wall surface that holds the membrane nodes.
#[derive(Clone, Copy)]
enum Surface {
    True,
    Voxels,
}

/// Trilinear interpolation of the solid indicator of the lattice nodes at a point. Past a plane
/// halfway bounce-back wall (halfway between the last fluid and the first solid node) it exceeds
/// 1/2; on the fluid side, and at the openings of a voxelised neck, it stays at or below 1/2 (the
/// nearest node alone would flag points inside a staircase cylinder).
pub fn solid_fraction(geom: &Geometry, p: [f64; 3]) -> f64 {
    solid_fraction_grad(geom, p).0
}

/// [`solid_fraction`] and its gradient (pointing into the wall).
pub fn solid_fraction_grad(geom: &Geometry, p: [f64; 3]) -> (f64, [f64; 3]) {
    let b = p.map(floor);
    let t = [p[0] - b[0], p[1] - b[1], p[2] - b[2]];
    let b = b.map(|c| c as i64);
    let mut s = 0.0;
    let mut g = [0.0; 3];
    for corner in 0..8 {
        let d = [corner & 1, (corner >> 1) & 1, corner >> 2];
        if geom.is_solid(b[0] + d[0] as i64, b[1] + d[1] as i64, b[2] + d[2] as i64) {
            let f = [0, 1, 2].map(|a| if d[a] == 1 { t[a] } else { 1.0 - t[a] });
            let sign = [0, 1, 2].map(|a| if d[a] == 1 { 1.0 } else { -1.0 });
            s += f[0] * f[1] * f[2];
            g[0] += sign[0] * f[1] * f[2];
            g[1] += sign[1] * f[0] * f[2];
            g[2] += sign[2] * f[0] * f[1];
        }
    }
    (s, g)
}
