//! Channel geometry and its voxelisation.
//!
//! Coordinates: node (i, j, k) sits at the point (i, j, k) in lattice units. The channel axis runs
//! along x through the centre of the cross-section, y_c = (ny - 1)/2, z_c = (nz - 1)/2. A node is
//! fluid when its centre lies inside the channel; halfway bounce-back then puts each wall halfway
//! between the last fluid and the first solid node, so an outer duct of side `width = ny` fills the
//! whole domain and its walls lie half a spacing outside it (the paper's 208 x 52 x 52 case).
//!
//! The domain is periodic along x always, and along y and z only where no wall closes it
//! (`duct = "periodic"` for both, `duct = "slit"` for y).

use serde::{Deserialize, Serialize};

use crate::ConfigError;

/// Cross-section of the outer channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Duct {
    /// Square duct of side `width`.
    Square,
    /// Circular duct of diameter `width`.
    Circular,
    /// Two plane walls normal to z, a distance `width` apart; periodic in x and y.
    Slit,
    /// No outer walls: fully periodic box.
    Periodic,
}

/// The constriction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NeckKind {
    /// No neck: a plain duct.
    None,
    /// A cylinder of radius `neck_radius` and length `neck_length` starting at `neck_entry`.
    Finite,
    /// An infinitely long neck: a plain pipe of radius `neck_radius` along the whole domain.
    Infinite,
}

/// How walls that do not lie halfway between lattice nodes are represented.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Walls {
    /// Interpolated bounce-back (Bouzidi, Firdaouss & Lallemand 2001), linear: every wall link
    /// knows where along it the true surface lies, so a curved wall sits exactly at its radius.
    /// `interpolated` names it too. Second order, but the wall it makes slips by an amount that
    /// depends on q, tau and Lambda (in circular Poiseuille flow at R = 5.5 an L2 error of 6e-3
    /// to 1e-2, tests/flows.rs).
    #[serde(alias = "interpolated")]
    Linear,
    /// The same with quadratic interpolation (two upstream nodes instead of one).
    Quadratic,
    /// Multireflection (the family of Ginzburg & d'Humieres 2003): five post-collision values
    /// along each link (two upstream nodes), with weights from q, tau and Lambda and a
    /// body-force term that make the wall exact for Poiseuille flow at any wall position, tau
    /// and Lambda; the mass the links lose in a step is put back in the same step.
    Multireflection,
    /// Halfway bounce-back everywhere: each wall lies halfway between the last fluid and the
    /// first solid node, so a cylinder becomes a staircase.
    Staircase,
}

/// Geometry parameters, as in the `[geometry]` table of a config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometryConfig {
    /// Nodes along the channel axis.
    pub nx: usize,
    /// Nodes across (y).
    pub ny: usize,
    /// Nodes across (z).
    pub nz: usize,
    /// Outer channel cross-section.
    #[serde(default = "default_duct")]
    pub duct: Duct,
    /// Side (square), diameter (circular) or wall distance (slit); defaults to ny (nz for slit).
    #[serde(default)]
    pub width: Option<f64>,
    #[serde(default = "default_neck")]
    pub neck: NeckKind,
    /// Neck radius d.
    #[serde(default)]
    pub neck_radius: Option<f64>,
    /// Neck length L in nodes (finite neck).
    #[serde(default)]
    pub neck_length: Option<usize>,
    /// x index of the first neck node (finite neck); default: neck centred in x.
    #[serde(default)]
    pub neck_entry: Option<usize>,
    /// Velocity of the upper slit wall (z = top); the lower wall moves with the opposite velocity.
    #[serde(default)]
    pub wall_velocity: Option<[f64; 3]>,
    /// Wall representation (`interpolated` = `linear`, `quadratic`, `multireflection` or
    /// `staircase`); default linear (a periodic box, which has no walls, records staircase).
    #[serde(default)]
    pub walls: Option<Walls>,
}

fn default_duct() -> Duct {
    Duct::Square
}
fn default_neck() -> NeckKind {
    NeckKind::None
}

impl GeometryConfig {
    /// A plain box of the given size with the given duct and no neck.
    pub fn plain(nx: usize, ny: usize, nz: usize, duct: Duct) -> Self {
        GeometryConfig {
            nx,
            ny,
            nz,
            duct,
            width: None,
            neck: NeckKind::None,
            neck_radius: None,
            neck_length: None,
            neck_entry: None,
            wall_velocity: None,
            walls: None,
        }
    }

    /// The paper's constriction: square duct of side ny, finite neck.
    pub fn constriction(nx: usize, ny: usize, nz: usize, radius: f64, length: usize) -> Self {
        GeometryConfig {
            neck: NeckKind::Finite,
            neck_radius: Some(radius),
            neck_length: Some(length),
            ..Self::plain(nx, ny, nz, Duct::Square)
        }
    }

    /// Checks every value and resolves the defaults.
    pub fn resolve(&self) -> Result<Geometry, ConfigError> {
        let err = |key: &str, msg: String| Err(ConfigError::new(format!("geometry.{key}"), msg));
        for (key, n) in [("nx", self.nx), ("ny", self.ny), ("nz", self.nz)] {
            if !(3..=4096).contains(&n) {
                return err(key, format!("must be between 3 and 4096 nodes, got {n}"));
            }
        }
        // Storage indices are 32-bit: 19 arrays of up to 2^27 nodes.
        if self.nx * self.ny * self.nz > 1 << 27 {
            return err(
                "nx",
                format!("nx * ny * nz must be at most 2^27 = {} nodes", 1u64 << 27),
            );
        }
        let (default_width, max_width) = match self.duct {
            Duct::Square => (self.ny.min(self.nz) as f64, self.ny.min(self.nz) as f64),
            Duct::Circular => (self.ny.min(self.nz) as f64, self.ny.min(self.nz) as f64),
            Duct::Slit => (self.nz as f64, self.nz as f64),
            Duct::Periodic => (f64::INFINITY, f64::INFINITY),
        };
        let width = match (self.duct, self.width) {
            (Duct::Periodic, Some(_)) => {
                return err("width", "a periodic box has no walls; remove width".into())
            }
            (_, Some(w)) => {
                if !(w.is_finite() && w >= 2.0 && w <= max_width) {
                    return err(
                        "width",
                        format!("must lie in [2, {max_width}] (the domain cross-section), got {w}"),
                    );
                }
                w
            }
            (_, None) => default_width,
        };
        if self.wall_velocity.is_some() && self.duct != Duct::Slit {
            return err(
                "wall_velocity",
                "moving walls are only available with duct = \"slit\"".into(),
            );
        }
        if let Some(v) = self.wall_velocity {
            let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if !(s.is_finite() && s <= 0.1) || v[2] != 0.0 {
                return err(
                    "wall_velocity",
                    format!("must be tangential (z component 0) with speed <= 0.1 lattice units, got {v:?}"),
                );
            }
        }
        let neck = match self.neck {
            NeckKind::None => {
                if self.neck_radius.is_some()
                    || self.neck_length.is_some()
                    || self.neck_entry.is_some()
                {
                    return err(
                        "neck",
                        "neck_radius/neck_length/neck_entry given but neck = \"none\"".into(),
                    );
                }
                Neck::None
            }
            kind => {
                if self.duct == Duct::Slit || self.duct == Duct::Periodic {
                    return err("neck", "a neck needs a square or circular duct".into());
                }
                let r = match self.neck_radius {
                    Some(r) => r,
                    None => {
                        return err(
                            "neck_radius",
                            "required when neck is finite or infinite".into(),
                        )
                    }
                };
                if !(r.is_finite() && r > 0.0 && r < width / 2.0) {
                    return err(
                        "neck_radius",
                        format!(
                            "must lie in (0, {}) (narrower than the duct, width/2), got {r}",
                            width / 2.0
                        ),
                    );
                }
                if kind == NeckKind::Infinite {
                    if self.neck_length.is_some() || self.neck_entry.is_some() {
                        return err(
                            "neck_length",
                            "an infinite neck takes no length or entry".into(),
                        );
                    }
                    Neck::Infinite { radius: r }
                } else {
                    let l = match self.neck_length {
                        Some(l) => l,
                        None => {
                            return err("neck_length", "required when neck = \"finite\"".into())
                        }
                    };
                    if l < 1 || l + 2 > self.nx {
                        return err(
                            "neck_length",
                            format!("must lie in [1, nx - 2 = {}] so fluid remains on both sides, got {l}", self.nx.saturating_sub(2)),
                        );
                    }
                    let entry = self.neck_entry.unwrap_or((self.nx - l) / 2);
                    if entry < 1 || entry + l >= self.nx {
                        return err(
                            "neck_entry",
                            format!(
                                "neck must end inside the domain: entry in [1, {}], got {entry}",
                                self.nx - l - 1
                            ),
                        );
                    }
                    Neck::Finite {
                        radius: r,
                        length: l,
                        entry,
                    }
                }
            }
        };
        let walls = match (self.walls, self.duct) {
            (Some(Walls::Quadratic | Walls::Linear | Walls::Multireflection), Duct::Periodic) => {
                return err(
                    "walls",
                    "a periodic box has no walls to interpolate: remove walls or use a duct".into(),
                )
            }
            (_, Duct::Periodic) => Walls::Staircase,
            (Some(w), _) => w,
            (None, _) => Walls::Linear,
        };
        let geom = Geometry {
            nx: self.nx,
            ny: self.ny,
            nz: self.nz,
            duct: self.duct,
            width,
            neck,
            wall_velocity: self.wall_velocity.unwrap_or([0.0; 3]),
            walls,
        };
        // Every section must keep fluid: the outer channel, and the neck.
        let section_fluid = |i: i64| {
            (0..self.nz as i64)
                .flat_map(|k| (0..self.ny as i64).map(move |j| (j, k)))
                .filter(|&(j, k)| !geom.is_solid(i, j, k))
                .count()
        };
        let (key, plane) = match geom.neck {
            Neck::Finite { entry, .. } => ("neck_radius", entry as i64),
            Neck::Infinite { .. } => ("neck_radius", 0),
            Neck::None => ("width", 0),
        };
        if section_fluid(plane) == 0 {
            return err(
                key,
                "leaves no fluid node in the channel's cross-section (node centres inside the \
                 wall): make it larger"
                    .into(),
            );
        }
        Ok(geom)
    }
}

/// The resolved neck.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Neck {
    None,
    Finite {
        radius: f64,
        length: usize,
        entry: usize,
    },
    Infinite {
        radius: f64,
    },
}

/// A validated geometry that answers "is this point solid?".
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Geometry {
    pub nx: usize,
    pub ny: usize,
    pub nz: usize,
    pub duct: Duct,
    pub width: f64,
    pub neck: Neck,
    /// Upper slit wall velocity (lower wall: the negative).
    pub wall_velocity: [f64; 3],
    /// Wall representation.
    pub walls: Walls,
}

impl Geometry {
    /// Centre of the cross-section (y, z).
    pub fn axis(&self) -> (f64, f64) {
        ((self.ny as f64 - 1.0) / 2.0, (self.nz as f64 - 1.0) / 2.0)
    }

    /// Whether y, resp. z, wrap around.
    pub fn periodic_yz(&self) -> (bool, bool) {
        match self.duct {
            Duct::Periodic => (true, true),
            Duct::Slit => (true, false),
            _ => (false, false),
        }
    }

    /// Whether the lattice point (i, j, k), given without wrapping (it may lie outside the domain by
    /// a node), is solid. x always wraps; y and z wrap only where periodic, and outside the domain
    /// are solid otherwise.
    pub fn is_solid(&self, i: i64, j: i64, k: i64) -> bool {
        // The continuous test at the node: the voxels sample the same surfaces (the section
        // counts are checked in `paper_constriction_solid_fraction` and
        // `staircase_neck_is_narrower_than_asked`).
        self.is_solid_at([i as f64, j as f64, k as f64])
    }

    /// Velocity of the solid at an (unwrapped) solid point: nonzero only for moving slit walls.
    pub fn wall_velocity_at(&self, k: i64) -> [f64; 3] {
        let v = self.wall_velocity;
        if self.duct != Duct::Slit {
            return [0.0; 3];
        }
        let (_, zc) = self.axis();
        if (k as f64) > zc {
            v
        } else {
            [-v[0], -v[1], -v[2]]
        }
    }

    /// Solid flag of every node, x fastest.
    pub fn voxelise(&self) -> Vec<bool> {
        let mut s = Vec::with_capacity(self.nx * self.ny * self.nz);
        for k in 0..self.nz as i64 {
            for j in 0..self.ny as i64 {
                for i in 0..self.nx as i64 {
                    s.push(self.is_solid(i, j, k));
                }
            }
        }
        s
    }
}

impl Geometry {
    /// Whether a point (continuous coordinates) lies in the solid: the same surfaces as
    /// [`Geometry::is_solid`], which is this test at the nodes. The domain's own faces in y and z
    /// (where not periodic) lie half a spacing outside the outermost nodes, and the neck's end
    /// faces half a spacing in front of its first and behind its last plane of nodes.
    pub fn is_solid_at(&self, p: [f64; 3]) -> bool {
        let (py, pz) = self.periodic_yz();
        let (ny, nz) = (self.ny as f64, self.nz as f64);
        if (!py && !(-0.5..=ny - 0.5).contains(&p[1]))
            || (!pz && !(-0.5..=nz - 0.5).contains(&p[2]))
        {
            return true;
        }
        let (yc, zc) = self.axis();
        let (dy, dz) = (p[1] - yc, p[2] - zc);
        let half = self.width / 2.0;
        let outer = match self.duct {
            Duct::Square => dy.abs() >= half || dz.abs() >= half,
            Duct::Circular => dy * dy + dz * dz >= half * half,
            Duct::Slit => dz.abs() >= half,
            Duct::Periodic => false,
        };
        if outer {
            return true;
        }
        let r2 = dy * dy + dz * dz;
        let Some((radius, span)) = self.neck_section() else {
            return false;
        };
        let x = self.fold_x(p[0]);
        span.is_none_or(|(a, b)| x >= a && x < b) && r2 >= radius * radius
    }

    /// The axial position `x` folded into the periodic domain, `[-1/2, nx - 1/2)`.
    fn fold_x(&self, x: f64) -> f64 {
        (x + 0.5).rem_euclid(self.nx as f64) - 0.5
    }

    /// The neck's radius and, for a finite neck, its span `[a, b)` along the axis (its end faces
    /// lie halfway between nodes); `None` without a neck.
    fn neck_section(&self) -> Option<(f64, Option<(f64, f64)>)> {
        match self.neck {
            Neck::None => None,
            Neck::Infinite { radius } => Some((radius, None)),
            Neck::Finite {
                radius,
                length,
                entry,
            } => Some((
                radius,
                Some((entry as f64 - 0.5, (entry + length) as f64 - 0.5)),
            )),
        }
    }

    /// Where the wall lies along the link from fluid node `x` to its solid neighbour `x + c`:
    /// the fraction q in (0, 1] of the link's length at which the segment first enters the
    /// solid. With `walls = "staircase"` every wall lies halfway (q = 1/2). Planes on the
    /// halfway positions (the square duct, the slit, the neck's end faces) give exactly 1/2 in
    /// both modes.
    pub fn wall_fraction(&self, x: [i64; 3], c: [i32; 3]) -> f64 {
        if self.walls == Walls::Staircase {
            return 0.5;
        }
        let at = |t: f64| {
            self.is_solid_at([
                x[0] as f64 + t * c[0] as f64,
                x[1] as f64 + t * c[1] as f64,
                x[2] as f64 + t * c[2] as f64,
            ])
        };
        // The first of 64 samples inside the solid brackets the entry; bisection refines it.
        const N: usize = 64;
        let k = (1..=N).find(|&k| at(k as f64 / N as f64)).unwrap_or(N);
        let (mut lo, mut hi) = ((k - 1) as f64 / N as f64, k as f64 / N as f64);
        for _ in 0..52 {
            let mid = 0.5 * (lo + hi);
            if at(mid) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let q = 0.5 * (lo + hi);
        if (q - 0.5).abs() < 1e-9 {
            0.5
        } else {
            q.max(1e-6)
        }
    }

    /// Whether a point on the wall lies on a curved surface (the circular duct or the neck's
    /// cylinder) rather than on a plane (the square duct, the slit, the neck's end faces).
    pub fn on_curved_wall(&self, p: [f64; 3]) -> bool {
        const EPS: f64 = 1e-9;
        let (yc, zc) = self.axis();
        let r = ((p[1] - yc).powi(2) + (p[2] - zc).powi(2)).sqrt();
        if self.duct == Duct::Circular && (r - self.width / 2.0).abs() < EPS {
            return true;
        }
        let Some((radius, span)) = self.neck_section() else {
            return false;
        };
        let x = self.fold_x(p[0]);
        (r - radius).abs() < EPS && span.is_none_or(|(a, b)| x > a + EPS && x < b - EPS)
    }

    /// Signed distance from a point to the true wall surface (positive in the fluid) and its
    /// gradient, the unit normal pointing into the fluid (zero where undefined, on the axis).
    /// The surfaces are those of [`Geometry::is_solid_at`]: the outer duct and the neck, a tube
    /// `r >= d` between its two end faces.
    pub fn wall_distance(&self, p: [f64; 3]) -> (f64, [f64; 3]) {
        let (yc, zc) = self.axis();
        let (dy, dz) = (p[1] - yc, p[2] - zc);
        let r = (dy * dy + dz * dz).sqrt();
        // Unit vector towards the axis.
        let inward = if r > 0.0 {
            [0.0, -dy / r, -dz / r]
        } else {
            [0.0; 3]
        };
        let half = self.width / 2.0;
        let sign = |v: f64| if v < 0.0 { -1.0 } else { 1.0 };
        let mut best = match self.duct {
            Duct::Square => {
                let (ey, ez) = (half - dy.abs(), half - dz.abs());
                if ey < ez {
                    (ey, [0.0, -sign(dy), 0.0])
                } else {
                    (ez, [0.0, 0.0, -sign(dz)])
                }
            }
            Duct::Circular => (half - r, inward),
            Duct::Slit => (half - dz.abs(), [0.0, 0.0, -sign(dz)]),
            Duct::Periodic => (f64::INFINITY, [0.0; 3]),
        };
        let neck = match self.neck {
            Neck::None => None,
            Neck::Infinite { radius } => Some((radius - r, inward)),
            Neck::Finite {
                radius,
                length,
                entry,
            } => {
                let nx = self.nx as f64;
                let centre = entry as f64 - 0.5 + length as f64 / 2.0;
                let dx = (p[0] - centre + nx / 2.0).rem_euclid(nx) - nx / 2.0;
                // Outside the tube's axial extent (ex > 0) or inside its bore (er > 0).
                let ex = dx.abs() - length as f64 / 2.0;
                let er = radius - r;
                let along = [sign(dx), 0.0, 0.0];
                if ex <= 0.0 && er <= 0.0 {
                    Some(if ex > er { (ex, along) } else { (er, inward) })
                } else {
                    let (a, b) = (ex.max(0.0), er.max(0.0));
                    let dist = (a * a + b * b).sqrt();
                    let n = [0, 1, 2].map(|k| (a * along[k] + b * inward[k]) / dist);
                    Some((dist, n))
                }
            }
        };
        if let Some(n) = neck {
            if n.0 < best.0 {
                best = n;
            }
        }
        best
    }

    /// The neck's inscribed and area-equivalent radius as the fluid sees it: the true radius
    /// with interpolated walls; with the staircase, the largest circle about the axis inside the
    /// fluid cells (unit squares about the fluid nodes of a neck section) and the radius of the
    /// circle with the section's fluid area. `None` without a neck.
    pub fn neck_radii(&self) -> Option<(f64, f64)> {
        let (radius, plane) = match self.neck {
            Neck::None => return None,
            Neck::Infinite { radius } => (radius, 0),
            Neck::Finite { radius, entry, .. } => (radius, entry as i64),
        };
        if self.walls != Walls::Staircase {
            return Some((radius, radius));
        }
        let (yc, zc) = self.axis();
        let (mut fluid, mut inscribed) = (0usize, f64::INFINITY);
        for k in 0..self.nz as i64 {
            for j in 0..self.ny as i64 {
                if self.is_solid(plane, j, k) {
                    let a = ((j as f64 - yc).abs() - 0.5).max(0.0);
                    let b = ((k as f64 - zc).abs() - 0.5).max(0.0);
                    inscribed = inscribed.min((a * a + b * b).sqrt());
                } else {
                    fluid += 1;
                }
            }
        }
        Some((inscribed, (fluid as f64 / std::f64::consts::PI).sqrt()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_constriction_solid_fraction() {
        let g = GeometryConfig::constriction(208, 52, 52, 5.5, 100)
            .resolve()
            .unwrap();
        let s = g.voxelise();
        let solid = s.iter().filter(|&&b| b).count() as f64 / s.len() as f64;
        // Neck section: 100 of 208 planes with all but the ~95 nodes inside r < 5.5 solid.
        let inside = (0..52)
            .flat_map(|j| (0..52).map(move |k| (j, k)))
            .filter(|&(j, k)| {
                let (dy, dz) = (j as f64 - 25.5, k as f64 - 25.5);
                dy * dy + dz * dz < 5.5 * 5.5
            })
            .count() as f64;
        let expect = 100.0 / 208.0 * (1.0 - inside / 2704.0);
        assert!((solid - expect).abs() < 1e-12);
        assert!((solid - 0.464).abs() < 0.01, "solid fraction {solid}");
    }

    #[test]
    fn staircase_neck_is_narrower_than_asked() {
        let mut c = GeometryConfig::constriction(208, 52, 52, 5.5, 100);
        c.walls = Some(Walls::Staircase);
        let (ins, area) = c.resolve().unwrap().neck_radii().unwrap();
        assert!((ins - 5.0).abs() < 1e-12, "inscribed {ins}");
        assert!((area - (88.0 / std::f64::consts::PI).sqrt()).abs() < 1e-12);
        c.walls = None;
        assert_eq!(c.resolve().unwrap().neck_radii(), Some((5.5, 5.5)));
    }

    #[test]
    fn wall_fractions_lie_on_the_true_surface() {
        for duct in [Duct::Square, Duct::Circular] {
            let mut c = GeometryConfig::constriction(30, 24, 24, 5.5, 10);
            c.duct = duct;
            let g = c.resolve().unwrap();
            let mut curved = 0;
            for k in -1..25i64 {
                for j in -1..25i64 {
                    for i in -1..31i64 {
                        if g.is_solid(i, j, k) {
                            continue;
                        }
                        for cv in crate::d3q19::C.iter() {
                            let c3 = *cv;
                            let (a, b, cc) = (i + c3[0] as i64, j + c3[1] as i64, k + c3[2] as i64);
                            if !g.is_solid(a, b, cc) || c3 == [0, 0, 0] {
                                continue;
                            }
                            let q = g.wall_fraction([i, j, k], c3);
                            assert!(q > 0.0 && q <= 1.0, "q {q}");
                            // The point at q is on the surface: distance zero up to bisection.
                            let pt = [0, 1, 2].map(|a| [i, j, k][a] as f64 + q * c3[a] as f64);
                            let (dist, _) = g.wall_distance(pt);
                            assert!(dist.abs() < 1e-9, "distance {dist} at q {q}");
                            if q != 0.5 {
                                curved += 1;
                            }
                        }
                    }
                }
            }
            assert!(curved > 100, "{curved} curved links");
        }
    }

    #[test]
    fn wall_distance_of_the_neck() {
        let g = GeometryConfig::constriction(208, 52, 52, 5.5, 100)
            .resolve()
            .unwrap();
        let (yc, zc) = g.axis();
        // Inside the neck, 1.5 from the axis: 4 from the wall, normal towards the axis.
        let (d, n) = g.wall_distance([100.0, yc + 1.5, zc]);
        assert!((d - 4.0).abs() < 1e-12 && (n[1] + 1.0).abs() < 1e-12);
        // In front of the entry face (x = 53.5), off the bore: distance to the face.
        let (d, n) = g.wall_distance([50.5, yc + 10.0, zc]);
        assert!(
            (d - 3.0).abs() < 1e-12 && (n[0] + 1.0).abs() < 1e-12,
            "{d} {n:?}"
        );
        // Near the entry edge: distance to the circle x = 53.5, r = 5.5.
        let (d, _) = g.wall_distance([50.5, yc + 1.5, zc]);
        assert!((d - 5.0).abs() < 1e-12, "{d}");
        // The outer square wall at y = -1/2.
        let (d, n) = g.wall_distance([10.0, 1.0, zc]);
        assert!((d - 1.5).abs() < 1e-12 && (n[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_neck_without_fluid_or_an_interpolated_box_is_refused() {
        let mut g = GeometryConfig::plain(10, 10, 10, Duct::Periodic);
        assert_eq!(g.resolve().unwrap().walls, Walls::Staircase);
        g.walls = Some(Walls::Linear);
        assert_eq!(g.resolve().unwrap_err().key, "geometry.walls");
        // An even width puts the axis between four nodes 0.71 from it: radius 0.6 keeps none.
        let g = GeometryConfig::constriction(20, 12, 12, 0.6, 5);
        let e = g.resolve().unwrap_err();
        assert_eq!(e.key, "geometry.neck_radius");
        assert!(e.to_string().contains("no fluid node"), "{e}");
        assert!(GeometryConfig::constriction(20, 12, 12, 0.8, 5)
            .resolve()
            .is_ok());
        // Axis on a node: radius 0.6 keeps the axis node.
        assert!(GeometryConfig::constriction(20, 11, 11, 0.6, 5)
            .resolve()
            .is_ok());
    }

    #[test]
    fn bad_geometry_names_the_key() {
        let mut g = GeometryConfig::constriction(208, 52, 52, 30.0, 100);
        let e = g.resolve().unwrap_err();
        assert_eq!(e.key, "geometry.neck_radius");
        g.neck_radius = Some(5.0);
        g.neck_length = Some(300);
        assert_eq!(g.resolve().unwrap_err().key, "geometry.neck_length");
        let g = GeometryConfig::plain(2, 10, 10, Duct::Square);
        assert_eq!(g.resolve().unwrap_err().key, "geometry.nx");
        let mut g = GeometryConfig::plain(10, 10, 10, Duct::Square);
        g.width = Some(-3.0);
        assert_eq!(g.resolve().unwrap_err().key, "geometry.width");
    }
}
