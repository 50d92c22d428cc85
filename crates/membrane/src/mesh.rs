//! Triangle meshes: icosphere, red-blood-cell shape, validation and quality report.

use crate::vec3::{add, cross, dot, norm, norm2, normalize, scale, sub, Vec3};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// A closed triangle mesh. Faces are counter-clockwise seen from outside (outward normals).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Mesh {
    pub vertices: Vec<[f64; 3]>,
    pub faces: Vec<[u32; 3]>,
}

/// Why a mesh was rejected. Every message names the offending element.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    #[error("mesh has {vertices} vertices and {faces} faces; a closed surface needs at least 4 vertices and 4 faces")]
    TooSmall { vertices: usize, faces: usize },
    #[error("vertex {vertex} has a non-finite coordinate {coords:?}")]
    NonFinite { vertex: usize, coords: [f64; 3] },
    #[error("face {face} refers to vertex {index}, but the mesh has only {vertices} vertices (allowed 0..{vertices})")]
    IndexOutOfRange {
        face: usize,
        index: u32,
        vertices: usize,
    },
    #[error("face {face} {indices:?} uses the same vertex twice (degenerate triangle)")]
    RepeatedIndex { face: usize, indices: [u32; 3] },
    #[error("face {face} {indices:?} is degenerate: area {area:e} is zero relative to its longest edge squared {edge2:e}")]
    Degenerate {
        face: usize,
        indices: [u32; 3],
        area: f64,
        edge2: f64,
    },
    #[error("vertex {vertex} is not used by any face")]
    IsolatedVertex { vertex: usize },
    #[error("vertices {a} and {b} are duplicates (same position {position:?}); merge them")]
    DuplicateVertex {
        a: usize,
        b: usize,
        position: [f64; 3],
    },
    #[error("mesh is open: edge ({a}, {b}) of face {face} has no neighbouring face")]
    Open { a: u32, b: u32, face: usize },
    #[error("mesh is non-manifold: edge ({a}, {b}) is shared by {count} faces (faces {faces:?})")]
    NonManifoldEdge {
        a: u32,
        b: u32,
        count: usize,
        faces: Vec<usize>,
    },
    #[error("mesh is non-manifold at vertex {vertex}: its {degree} faces do not form one fan (only {reached} are connected around it)")]
    NonManifoldVertex {
        vertex: usize,
        degree: usize,
        reached: usize,
    },
    #[error("face {face} is flipped relative to its neighbour face {neighbour}: both traverse edge ({a}, {b}) in the same direction")]
    Flipped {
        face: usize,
        neighbour: usize,
        a: u32,
        b: u32,
    },
    #[error("mesh is oriented inward: signed volume {volume:e} <= 0 (faces must be counter-clockwise seen from outside)")]
    Inward { volume: f64 },
}

/// An interior edge with its two adjacent faces: the face `(i, j, k)` traverses `i -> j`
/// and the face `(j, i, l)` traverses `j -> i`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Edge {
    pub i: u32,
    pub j: u32,
    pub k: u32,
    pub l: u32,
}

/// Connectivity derived from a validated mesh.
#[derive(Clone, Debug)]
pub struct Topology {
    pub edges: Vec<Edge>,
    /// Euler characteristic V - E + F (2 for a sphere).
    pub euler: i64,
}

/// Geometric quality summary.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Quality {
    pub vertices: usize,
    pub faces: usize,
    pub edges: usize,
    pub min_angle_deg: f64,
    pub max_angle_deg: f64,
    pub min_edge: f64,
    pub max_edge: f64,
    pub min_area: f64,
    pub max_area: f64,
    pub mean_area: f64,
    /// max face area / min face area.
    pub area_ratio: f64,
    /// Standard deviation of face areas over their mean.
    pub area_cv: f64,
    pub area: f64,
    pub volume: f64,
}

impl Mesh {
    /// Signed enclosed volume (positive for outward orientation).
    pub fn volume(&self) -> f64 {
        volume_of(&self.vertices, &self.faces)
    }

    /// Surface area.
    pub fn area(&self) -> f64 {
        self.faces
            .iter()
            .map(|f| face_area(&self.vertices, f))
            .sum()
    }

    /// Checks that the mesh is a closed, consistently outward-oriented 2-manifold without
    /// duplicated vertices or degenerate triangles, and returns its edge structure.
    pub fn validate(&self) -> Result<Topology, MeshError> {
        let nv = self.vertices.len();
        let nf = self.faces.len();
        if nv < 4 || nf < 4 {
            return Err(MeshError::TooSmall {
                vertices: nv,
                faces: nf,
            });
        }
        for (v, p) in self.vertices.iter().enumerate() {
            if !p.iter().all(|c| c.is_finite()) {
                return Err(MeshError::NonFinite {
                    vertex: v,
                    coords: *p,
                });
            }
        }
        let mut used = vec![false; nv];
        for (fi, f) in self.faces.iter().enumerate() {
            for &ix in f {
                if ix as usize >= nv {
                    return Err(MeshError::IndexOutOfRange {
                        face: fi,
                        index: ix,
                        vertices: nv,
                    });
                }
                used[ix as usize] = true;
            }
            if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
                return Err(MeshError::RepeatedIndex {
                    face: fi,
                    indices: *f,
                });
            }
        }
        if let Some(v) = used.iter().position(|u| !u) {
            return Err(MeshError::IsolatedVertex { vertex: v });
        }
        self.check_duplicates()?;
        for (fi, f) in self.faces.iter().enumerate() {
            let [a, b, c] = f.map(|i| self.vertices[i as usize]);
            let area = 0.5 * norm(cross(sub(b, a), sub(c, a)));
            let edge2 = norm2(sub(b, a)).max(norm2(sub(c, b))).max(norm2(sub(a, c)));
            if !(area > 1e-10 * edge2) {
                return Err(MeshError::Degenerate {
                    face: fi,
                    indices: *f,
                    area,
                    edge2,
                });
            }
        }
        // Half-edges sorted by undirected key.
        let mut half: Vec<(u32, u32, u32, u32)> = Vec::with_capacity(3 * nf); // (min, max, face, dir)
        for (fi, f) in self.faces.iter().enumerate() {
            for e in 0..3 {
                let (a, b) = (f[e], f[(e + 1) % 3]);
                let dir = u32::from(a > b);
                half.push((a.min(b), a.max(b), fi as u32, dir));
            }
        }
        half.sort_unstable();
        let mut edges = Vec::with_capacity(half.len() / 2);
        let mut s = 0;
        while s < half.len() {
            let mut e = s + 1;
            while e < half.len() && half[e].0 == half[s].0 && half[e].1 == half[s].1 {
                e += 1;
            }
            let (a, b) = (half[s].0, half[s].1);
            match e - s {
                1 => {
                    let fi = half[s].2 as usize;
                    let (x, y) = if half[s].3 == 0 { (a, b) } else { (b, a) };
                    return Err(MeshError::Open {
                        a: x,
                        b: y,
                        face: fi,
                    });
                }
                2 => {
                    let (f1, d1) = (half[s].2 as usize, half[s].3);
                    let (f2, d2) = (half[s + 1].2 as usize, half[s + 1].3);
                    if d1 == d2 {
                        let (x, y) = if d1 == 0 { (a, b) } else { (b, a) };
                        return Err(MeshError::Flipped {
                            face: f2.max(f1),
                            neighbour: f1.min(f2),
                            a: x,
                            b: y,
                        });
                    }
                    // face traversing a -> b (dir 0) gives (i, j, k) = (a, b, k).
                    let (fab, fba) = if d1 == 0 { (f1, f2) } else { (f2, f1) };
                    let k = third(&self.faces[fab], a, b);
                    let l = third(&self.faces[fba], a, b);
                    edges.push(Edge { i: a, j: b, k, l });
                }
                n => {
                    return Err(MeshError::NonManifoldEdge {
                        a,
                        b,
                        count: n,
                        faces: half[s..e].iter().map(|h| h.2 as usize).collect(),
                    });
                }
            }
            s = e;
        }
        self.check_vertex_fans()?;
        let volume = self.volume();
        if !(volume > 0.0) {
            return Err(MeshError::Inward { volume });
        }
        let euler = nv as i64 - edges.len() as i64 + nf as i64;
        Ok(Topology { edges, euler })
    }

    fn check_duplicates(&self) -> Result<(), MeshError> {
        let mut lo = self.vertices[0];
        let mut hi = self.vertices[0];
        for p in &self.vertices {
            for d in 0..3 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
        let tol = 1e-9 * norm(sub(hi, lo)).max(f64::MIN_POSITIVE);
        let mut order: Vec<usize> = (0..self.vertices.len()).collect();
        order.sort_unstable_by(|&a, &b| self.vertices[a][0].total_cmp(&self.vertices[b][0]));
        for (s, &a) in order.iter().enumerate() {
            let pa = self.vertices[a];
            for &b in &order[s + 1..] {
                let pb = self.vertices[b];
                if pb[0] - pa[0] > tol {
                    break;
                }
                if norm(sub(pa, pb)) <= tol {
                    return Err(MeshError::DuplicateVertex {
                        a: a.min(b),
                        b: a.max(b),
                        position: pa,
                    });
                }
            }
        }
        Ok(())
    }

    /// Each vertex's faces must form one closed fan (called after edge checks passed).
    fn check_vertex_fans(&self) -> Result<(), MeshError> {
        let nv = self.vertices.len();
        // next[(v, a)] = b for each face (v, a, b) in rotated order: walking around v.
        let mut map: HashMap<(u32, u32), u32> = HashMap::with_capacity(3 * self.faces.len());
        let mut degree = vec![0usize; nv];
        for f in &self.faces {
            for r in 0..3 {
                let (v, a, b) = (f[r], f[(r + 1) % 3], f[(r + 2) % 3]);
                map.insert((v, a), b);
                degree[v as usize] += 1;
            }
        }
        let mut start = vec![u32::MAX; nv];
        for f in &self.faces {
            for r in 0..3 {
                if start[f[r] as usize] == u32::MAX {
                    start[f[r] as usize] = f[(r + 1) % 3];
                }
            }
        }
        for v in 0..nv {
            let a0 = start[v];
            let mut a = a0;
            let mut count = 0;
            loop {
                a = map[&(v as u32, a)];
                count += 1;
                if a == a0 || count > degree[v] {
                    break;
                }
            }
            if count != degree[v] {
                return Err(MeshError::NonManifoldVertex {
                    vertex: v,
                    degree: degree[v],
                    reached: count,
                });
            }
        }
        Ok(())
    }

    /// Geometric quality report (angles, edge lengths, area spread).
    pub fn quality(&self) -> Quality {
        let mut min_angle = f64::INFINITY;
        let mut max_angle: f64 = 0.0;
        let mut min_edge = f64::INFINITY;
        let mut max_edge: f64 = 0.0;
        let mut areas = Vec::with_capacity(self.faces.len());
        for f in &self.faces {
            let p = f.map(|i| self.vertices[i as usize]);
            for r in 0..3 {
                let u = sub(p[(r + 1) % 3], p[r]);
                let w = sub(p[(r + 2) % 3], p[r]);
                let ang = norm(cross(u, w)).atan2(dot(u, w)).to_degrees();
                min_angle = min_angle.min(ang);
                max_angle = max_angle.max(ang);
                let l = norm(u);
                min_edge = min_edge.min(l);
                max_edge = max_edge.max(l);
            }
            areas.push(face_area(&self.vertices, f));
        }
        let n = areas.len().max(1) as f64;
        let total: f64 = areas.iter().sum();
        let mean = total / n;
        let var = areas.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / n;
        let min_area = areas.iter().cloned().fold(f64::INFINITY, f64::min);
        let max_area = areas.iter().cloned().fold(0.0, f64::max);
        let nedges = {
            let mut e: Vec<(u32, u32)> = self
                .faces
                .iter()
                .flat_map(|f| {
                    (0..3).map(move |r| (f[r].min(f[(r + 1) % 3]), f[r].max(f[(r + 1) % 3])))
                })
                .collect();
            e.sort_unstable();
            e.dedup();
            e.len()
        };
        Quality {
            vertices: self.vertices.len(),
            faces: self.faces.len(),
            edges: nedges,
            min_angle_deg: min_angle,
            max_angle_deg: max_angle,
            min_edge,
            max_edge,
            min_area,
            max_area,
            mean_area: mean,
            area_ratio: max_area / min_area,
            area_cv: var.sqrt() / mean,
            area: total,
            volume: self.volume(),
        }
    }

    /// The same surface with its vertices numbered in increasing coordinate `axis` (0, 1 or 2;
    /// ties kept in their old order) and the faces renumbered to match. Consecutive vertex
    /// numbers then lie close along that axis, so that splitting the vertices into the first
    /// and the second half splits the surface into its lower and upper part: work done per
    /// vertex in two halves (the coupling's interpolation and the spreading's slabs, cut
    /// at one plane) touches mostly the same part of space on each thread.
    pub fn sorted_along(&self, axis: usize) -> Mesh {
        assert!(axis < 3, "axis must be 0, 1 or 2");
        let mut order: Vec<usize> = (0..self.vertices.len()).collect();
        order.sort_by(|&a, &b| self.vertices[a][axis].total_cmp(&self.vertices[b][axis]));
        let mut new_index = vec![0u32; order.len()];
        for (new, &old) in order.iter().enumerate() {
            new_index[old] = new as u32;
        }
        Mesh {
            vertices: order.iter().map(|&old| self.vertices[old]).collect(),
            faces: self
                .faces
                .iter()
                .map(|f| f.map(|v| new_index[v as usize]))
                .collect(),
        }
    }

    /// Applies `f` to every vertex.
    pub fn map_vertices(&self, f: impl Fn([f64; 3]) -> [f64; 3]) -> Mesh {
        Mesh {
            vertices: self.vertices.iter().map(|&p| f(p)).collect(),
            faces: self.faces.clone(),
        }
    }
}

fn third(f: &[u32; 3], a: u32, b: u32) -> u32 {
    *f.iter()
        .find(|&&x| x != a && x != b)
        .expect("face contains the edge")
}

pub(crate) fn face_area(x: &[[f64; 3]], f: &[u32; 3]) -> f64 {
    let [a, b, c] = f.map(|i| x[i as usize]);
    0.5 * norm(cross(sub(b, a), sub(c, a)))
}

pub(crate) fn volume_of(x: &[[f64; 3]], faces: &[[u32; 3]]) -> f64 {
    faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|i| x[i as usize]);
            dot(a, cross(b, c))
        })
        .sum::<f64>()
        / 6.0
}

/// The 12 vertices and 20 outward faces of the regular icosahedron on the unit sphere.
fn icosahedron() -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v = Vec::with_capacity(12);
    for &s1 in &[-1.0, 1.0] {
        for &s2 in &[-1.0, 1.0] {
            v.push([0.0, s1, s2 * phi]);
            v.push([s1, s2 * phi, 0.0]);
            v.push([s2 * phi, 0.0, s1]);
        }
    }
    // Faces: triples of mutually adjacent vertices (edge length 2), oriented outward.
    let mut faces = Vec::with_capacity(20);
    let adj = |a: usize, b: usize| (norm2(sub(v[a], v[b])) - 4.0).abs() < 1e-9;
    for a in 0..12 {
        for b in a + 1..12 {
            for c in b + 1..12 {
                if adj(a, b) && adj(b, c) && adj(a, c) {
                    let n = cross(sub(v[b], v[a]), sub(v[c], v[a]));
                    if dot(n, v[a]) > 0.0 {
                        faces.push([a as u32, b as u32, c as u32]);
                    } else {
                        faces.push([a as u32, c as u32, b as u32]);
                    }
                }
            }
        }
    }
    debug_assert_eq!(faces.len(), 20);
    (v.into_iter().map(normalize).collect(), faces)
}

/// Icosahedron frequency `n` for a face count `20 n^2`, or `None`.
pub fn frequency_for_faces(faces: usize) -> Option<usize> {
    let n = ((faces as f64 / 20.0).sqrt()).round() as usize;
    (n >= 1 && 20 * n * n == faces).then_some(n)
}

/// Geodesic icosphere of frequency `n >= 1`: each icosahedron face is split into `n^2`
/// triangles on a flat barycentric grid, and every vertex is projected radially onto the sphere
/// of the given radius. `20 n^2` faces, `10 n^2 + 2` vertices, outward orientation.
///
/// # Panics
/// If `frequency == 0` or the radius is not positive and finite.
pub fn icosphere(frequency: usize, radius: f64) -> Mesh {
    assert!(frequency >= 1, "icosphere frequency must be >= 1");
    assert!(
        radius.is_finite() && radius > 0.0,
        "icosphere radius must be positive"
    );
    let n = frequency as u32;
    let (base, base_faces) = icosahedron();
    let mut vertices: Vec<Vec3> = Vec::with_capacity(10 * frequency * frequency + 2);
    let mut faces = Vec::with_capacity(20 * frequency * frequency);
    // Key: the exact barycentric combination, as sorted (vertex, weight) pairs.
    let mut index: HashMap<[(u32, u32); 3], u32> = HashMap::new();
    let mut grid = vec![0u32; ((n + 1) * (n + 1)) as usize];
    for f in &base_faces {
        for i in 0..=n {
            for j in 0..=n - i {
                let w = [(f[0], n - i - j), (f[1], i), (f[2], j)];
                let mut key = w.map(|(v, wt)| if wt == 0 { (u32::MAX, 0) } else { (v, wt) });
                key.sort_unstable();
                let id = *index.entry(key).or_insert_with(|| {
                    let mut p = [0.0; 3];
                    for (v, wt) in w {
                        p = add(p, scale(base[v as usize], wt as f64 / n as f64));
                    }
                    vertices.push(scale(normalize(p), radius));
                    (vertices.len() - 1) as u32
                });
                grid[(i * (n + 1) + j) as usize] = id;
            }
        }
        let g = |i: u32, j: u32| grid[(i * (n + 1) + j) as usize];
        for i in 0..n {
            for j in 0..n - i {
                faces.push([g(i, j), g(i + 1, j), g(i, j + 1)]);
                if i + j + 1 < n {
                    faces.push([g(i + 1, j), g(i + 1, j + 1), g(i, j + 1)]);
                }
            }
        }
    }
    Mesh { vertices, faces }
}

/// Area-equalising relaxation of a spherical mesh: each vertex moves to the area-weighted mean
/// of the centroids of its faces, then back onto the sphere of the given radius. Repeated
/// `iterations` times; connectivity is unchanged.
pub fn relax_on_sphere(mesh: &mut Mesh, radius: f64, iterations: usize) {
    let nv = mesh.vertices.len();
    let mut acc = vec![[0.0; 3]; nv];
    let mut wsum = vec![0.0; nv];
    for _ in 0..iterations {
        acc.iter_mut().for_each(|a| *a = [0.0; 3]);
        wsum.iter_mut().for_each(|w| *w = 0.0);
        for f in &mesh.faces {
            let [a, b, c] = f.map(|i| mesh.vertices[i as usize]);
            let area = 0.5 * norm(cross(sub(b, a), sub(c, a)));
            let cen = scale(add(add(a, b), c), 1.0 / 3.0);
            for &v in f {
                acc[v as usize] = add(acc[v as usize], scale(cen, area));
                wsum[v as usize] += area;
            }
        }
        for v in 0..nv {
            let p = scale(acc[v], 1.0 / wsum[v]);
            mesh.vertices[v] = scale(normalize(p), radius);
        }
    }
}

/// Evans-Fung biconcave red-blood-cell profile coefficients (Evans & Fung 1972):
/// `z(r) = ± R/2 sqrt(1 - rho^2) (C0 + C1 rho^2 + C2 rho^4)`, `rho = r / R`.
pub const EVANS_FUNG: [f64; 3] = [0.2072, 2.0026, -1.1228];

/// Biconcave red-blood-cell mesh of large radius `radius` (the human cell has R = 3.91 um):
/// the icosphere of frequency `n` on the unit sphere mapped by `(x, y, z) -> (R x, R y,
/// z R/2 (C0 + C1 rho^2 + C2 rho^4))` with `rho^2 = x^2 + y^2`, which puts every vertex on the
/// Evans-Fung surface and keeps the outward orientation.
pub fn red_blood_cell(frequency: usize, radius: f64) -> Mesh {
    rbc_from_unit_sphere(&icosphere(frequency, 1.0), radius)
}

/// The Evans-Fung mapping of [`red_blood_cell`] applied to any mesh of the unit sphere (e.g. a
/// relaxed icosphere).
pub fn rbc_from_unit_sphere(unit_sphere: &Mesh, radius: f64) -> Mesh {
    let [c0, c1, c2] = EVANS_FUNG;
    unit_sphere.map_vertices(|[x, y, z]| {
        let r2 = (x * x + y * y).min(1.0);
        [
            radius * x,
            radius * y,
            z * 0.5 * radius * (c0 + c1 * r2 + c2 * r2 * r2),
        ]
    })
}
