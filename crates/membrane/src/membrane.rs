//! Membrane energies and their exact nodal forces.

use crate::mesh::{Edge, Mesh, MeshError};
use crate::vec3::{axpy, cross, dot, norm, norm2, sub, Vec3};
use serde::{Deserialize, Serialize};
use std::cell::RefCell;

/// In-plane constitutive law of each linear triangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StrainLaw {
    /// `eps = kappa_s (I1^2 + 2 I1 - 2 I2)/12 + kappa_alpha I2^2/12` (Krüger, Varnik & Raabe 2011).
    /// Common form `G_s/4 (I1^2 + 2 I1 - 2 I2 + C I2^2)`: `kappa_s = 3 G_s`, `C = kappa_alpha/kappa_s`.
    #[default]
    Skalak,
    /// `eps = G_s/2 (I1 + 1/(I2 + 1) - 1)` with `G_s = kappa_s/3` (same small-strain shear modulus
    /// as Skalak; area-dilation modulus `3 G_s`). `kappa_alpha` is not used.
    NeoHookean,
}

/// Bending discretisation. `kappa_b` is always the Helfrich modulus of
/// `kappa_b/2 ∫ (2H - c0)^2 dA`, `H = (c1 + c2)/2`, `H > 0` on a sphere with outward normals.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BendingModel {
    /// Jülicher: `H_i = sum_{edges ij} l_ij theta_ij / (4 A_i)` with signed dihedral angles and
    /// barycentric areas `A_i`; `E = sum_i kappa_b/2 (2 H_i - c0)^2 A_i`. Converges to Helfrich.
    Julicher { c0: f64 },
    /// Jülicher with the reference mesh's own discrete `2 H_i` as per-vertex spontaneous
    /// curvature: zero energy and zero force in the reference state.
    JulicherReference,
    /// Kantor-Nelson dihedral model `k sum_edges (1 - cos theta)` with `k = factor * kappa_b`
    /// (flat preferred angle). `factor = KN_SPHERE_FACTOR` reproduces the Helfrich sphere
    /// energy `8 pi kappa_b` in the fine-mesh limit; see `kantor_nelson_sphere_factor`.
    KantorNelson { factor: f64 },
    /// Kantor-Nelson `k sum (1 - cos(theta - theta0))` with the reference dihedral angles.
    KantorNelsonReference { factor: f64 },
}

impl Default for BendingModel {
    fn default() -> Self {
        BendingModel::Julicher { c0: 0.0 }
    }
}

/// Mapping `k_KN = factor * kappa_b` that makes the Kantor-Nelson energy of a finely meshed,
/// equilateral-like sphere equal `8 pi kappa_b`: `sum (1 - cos theta) -> 4 pi / sqrt(3)`,
/// so `factor = 2 sqrt(3)`.
pub const KN_SPHERE_FACTOR: f64 = 3.464_101_615_137_754_6;

/// Kantor-Nelson calibration against a sphere: `8 pi / sum_edges (1 - cos theta)` on the given
/// closed mesh (intended: an icosphere with the connectivity that will be simulated). With
/// `k_KN = factor * kappa_b` the KN energy of that sphere equals the Helfrich `8 pi kappa_b`.
pub fn kantor_nelson_sphere_factor(sphere: &Mesh) -> Result<f64, MembraneError> {
    let m = Membrane::new(
        sphere,
        Moduli {
            kappa_b: 1.0,
            bending: BendingModel::KantorNelson { factor: 1.0 },
            ..Moduli::default()
        },
    )?;
    let s = m.term_energy(Term::Bending, &sphere.vertices);
    Ok(8.0 * std::f64::consts::PI / s)
}

/// Elastic moduli, all in energy / area units for `kappa_s, kappa_alpha`, energy for
/// `kappa_b`, energy / volume for `kappa_v`, energy / area for `kappa_a, kappa_a_local`.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Moduli {
    pub kappa_s: f64,
    pub kappa_alpha: f64,
    pub kappa_b: f64,
    /// `E_V = kappa_v/2 (V - V0)^2 / V0`.
    pub kappa_v: f64,
    /// `E_A = kappa_a/2 (A - A0)^2 / A0`.
    pub kappa_a: f64,
    /// `E_a = sum_faces kappa_a_local/2 (A_f - A_f0)^2 / A_f0`.
    pub kappa_a_local: f64,
    #[serde(default)]
    pub law: StrainLaw,
    #[serde(default)]
    pub bending: BendingModel,
}

impl Moduli {
    /// Checks every field: moduli finite and `>= 0`, `c0` finite, Kantor-Nelson factor `> 0`.
    pub fn validate(&self) -> Result<(), MembraneError> {
        let fields = [
            ("kappa_s", self.kappa_s),
            ("kappa_alpha", self.kappa_alpha),
            ("kappa_b", self.kappa_b),
            ("kappa_v", self.kappa_v),
            ("kappa_a", self.kappa_a),
            ("kappa_a_local", self.kappa_a_local),
        ];
        for (name, v) in fields {
            if !(v.is_finite() && v >= 0.0) {
                return Err(MembraneError::Modulus {
                    name,
                    value: v,
                    allowed: "finite and >= 0",
                });
            }
        }
        match self.bending {
            BendingModel::Julicher { c0 } if !c0.is_finite() => Err(MembraneError::Modulus {
                name: "c0",
                value: c0,
                allowed: "finite (any sign)",
            }),
            BendingModel::KantorNelson { factor }
            | BendingModel::KantorNelsonReference { factor }
                if !(factor.is_finite() && factor > 0.0) =>
            {
                Err(MembraneError::Modulus {
                    name: "kantor-nelson factor",
                    value: factor,
                    allowed: "finite and > 0",
                })
            }
            _ => Ok(()),
        }
    }
}

/// Errors from building a [`Membrane`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MembraneError {
    #[error("invalid reference mesh: {0}")]
    Mesh(MeshError),
    #[error("invalid modulus {name} = {value}: allowed {allowed}")]
    Modulus {
        name: &'static str,
        value: f64,
        allowed: &'static str,
    },
    #[error("reference mesh is not a closed sphere-like surface: Euler characteristic {euler} (a sphere has 2)")]
    NotSphere { euler: i64 },
    #[error("positions have {got} vertices but the reference mesh has {expected}")]
    VertexCount { got: usize, expected: usize },
    #[error("deformed mesh has {got} faces but the reference has {expected}")]
    FaceCount { got: usize, expected: usize },
    #[error("deformed mesh has different connectivity from the reference: face {face} is {got:?}, reference {expected:?}")]
    Connectivity {
        face: usize,
        got: [u32; 3],
        expected: [u32; 3],
    },
    #[error("vertex {vertex} has a non-finite position {position:?}")]
    NonFinite { vertex: usize, position: [f64; 3] },
}

impl From<MeshError> for MembraneError {
    fn from(e: MeshError) -> Self {
        MembraneError::Mesh(e)
    }
}

/// Energy terms of one evaluation, plus the current area and volume.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Energies {
    pub strain: f64,
    pub bending: f64,
    pub volume: f64,
    pub area: f64,
    pub area_local: f64,
    pub total: f64,
    /// Current surface area.
    pub mesh_area: f64,
    /// Current enclosed volume.
    pub mesh_volume: f64,
}

impl Energies {
    /// True when every term is finite (a collapsed triangle or a non-finite position makes
    /// the strain or bending energy infinite or NaN).
    pub fn is_finite(&self) -> bool {
        [
            self.strain,
            self.bending,
            self.volume,
            self.area,
            self.area_local,
            self.total,
            self.mesh_area,
            self.mesh_volume,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

/// One energy term, for term-by-term evaluation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Term {
    Strain,
    Bending,
    Volume,
    Area,
    AreaLocal,
}

impl Term {
    pub const ALL: [Term; 5] = [
        Term::Strain,
        Term::Bending,
        Term::Volume,
        Term::Area,
        Term::AreaLocal,
    ];
}

/// Per-face reference data: inverse reference metric `G^-1 = [[a, b], [b, c]]` in the edge
/// basis `(X1 - X0, X2 - X0)`, `1/det G`, and the reference area.
#[derive(Clone, Copy, Debug)]
struct RefFace {
    a: f64,
    b: f64,
    c: f64,
    inv_det: f64,
    area0: f64,
}

/// The strain law's constants for one evaluation (the divisions done once: a division per
/// face and term was a fifth of the term's time).
#[derive(Clone, Copy)]
struct StrainConsts {
    law: StrainLaw,
    ks12: f64,
    ka12: f64,
    ks6: f64,
    ka6: f64,
}

impl StrainConsts {
    fn new(m: &Moduli) -> Self {
        let (ks, ka) = (m.kappa_s, m.kappa_alpha);
        StrainConsts {
            law: m.law,
            ks12: ks / 12.0,
            ka12: ka / 12.0,
            ks6: ks / 6.0,
            ka6: ka / 6.0,
        }
    }

    /// A face's strain energy `A0 w` and `d1 = dE/de1`, `d2 = dE/de2` for its edge vectors
    /// `e1 = x1 - x0`, `e2 = x2 - x0` (so the force is `-d1` at x1, `-d2` at x2, `d1 + d2` at x0).
    #[inline(always)]
    fn face(&self, r: &RefFace, e1: Vec3, e2: Vec3) -> (f64, Vec3, Vec3) {
        let (g11, g12, g22) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
        // I1 + 2 = tr(G^-1 g), I2 + 1 = det g / det G.
        let tr = r.a * g11 + 2.0 * r.b * g12 + r.c * g22;
        let j2 = (g11 * g22 - g12 * g12) * r.inv_det;
        let inv1 = tr - 2.0;
        let inv2 = j2 - 1.0;
        let (w, w1, w2) = match self.law {
            StrainLaw::Skalak => (
                self.ks12 * (inv1 * inv1 + 2.0 * inv1 - 2.0 * inv2) + self.ka12 * inv2 * inv2,
                self.ks6 * (inv1 + 1.0),
                self.ka6 * inv2 - self.ks6,
            ),
            StrainLaw::NeoHookean => {
                let inv_j2 = 1.0 / j2;
                (
                    self.ks6 * (inv1 - 1.0 + inv_j2),
                    self.ks6,
                    -self.ks6 * inv_j2 * inv_j2,
                )
            }
        };
        // d tr / d e1 = 2 a e1 + 2 b e2, d tr / d e2 = 2 b e1 + 2 c e2;
        // d det g / d e1 = 2 g22 e1 - 2 g12 e2, d det g / d e2 = 2 g11 e2 - 2 g12 e1.
        let s1 = 2.0 * r.area0 * w1;
        let s2 = 2.0 * r.area0 * w2 * r.inv_det;
        let c11 = s1 * r.a + s2 * g22;
        let c12 = s1 * r.b - s2 * g12;
        let c22 = s1 * r.c + s2 * g11;
        let d1 = std::array::from_fn(|d| c11 * e1[d] + c12 * e2[d]);
        let d2 = std::array::from_fn(|d| c12 * e1[d] + c22 * e2[d]);
        (r.area0 * w, d1, d2)
    }
}

/// What [`Membrane::julicher_prepare`] sums over the faces and vertices.
#[derive(Clone, Copy, Default)]
struct FaceSums {
    bending: f64,
    area: f64,
    volume: f64,
    area_local: f64,
}

/// The penalties' per-face coefficients for [`Membrane::face_forces`]: `pv = dE_V/dV`,
/// `pa = dE_A/dA`, `kl = kappa_a_local`.
#[derive(Clone, Copy, Default)]
struct FaceCoefs {
    pv: f64,
    pa: f64,
    kl: f64,
}

/// Defines `$name`, which runs the method `$body` compiled for AVX where the machine has it
/// (three-operand instructions; no FMA, so the same roundings and the same bits as the
/// baseline build), else as built.
macro_rules! avx_twin {
    ($name:ident, $avx:ident, $body:ident, ($($arg:ident: $ty:ty),*) -> $ret:ty) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx")]
        unsafe fn $avx(&self, $($arg: $ty),*) -> $ret {
            self.$body($($arg),*)
        }

        fn $name(&self, $($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx") {
                // SAFETY: the instruction set was detected at run time.
                return unsafe { self.$avx($($arg),*) };
            }
            self.$body($($arg),*)
        }
    };
}

/// Scratch buffers for one force evaluation; reused so the hot path does not allocate.
#[derive(Default, Debug, Clone)]
pub struct Workspace {
    vm: Vec<f64>,
    va: Vec<f64>,
    theta: Vec<f64>,
    len: Vec<f64>,
    /// Per face: the unnormalised outward normal and the inverse of its length.
    normal: Vec<[f64; 4]>,
    /// Bending forces, summed apart from the other terms (see `Membrane::eval`).
    bend: Vec<[f64; 3]>,
}

impl Workspace {
    fn ensure(&mut self, nv: usize, ne: usize) {
        self.vm.resize(nv, 0.0);
        self.va.resize(nv, 0.0);
        self.theta.resize(ne, 0.0);
        self.len.resize(ne, 0.0);
    }
    fn ensure_faces(&mut self, nf: usize) {
        self.normal.resize(nf, [0.0; 4]);
    }
}

thread_local! {
    static WORKSPACE: RefCell<Workspace> = RefCell::new(Workspace::default());
}

/// Runs `f` with this thread's workspace, taken out of the thread-local for the call: `eval`
/// waits inside `rayon::join`, where the thread may pick up another membrane's evaluation
/// (two runs sharing the pool), which then finds the slot empty and works in a fresh workspace
/// instead of finding it borrowed (a panic). Each put back leaves a usable workspace.
fn with_workspace<R>(f: impl FnOnce(&mut Workspace) -> R) -> R {
    let mut ws = WORKSPACE.with(|w| std::mem::take(&mut *w.borrow_mut()));
    let r = f(&mut ws);
    WORKSPACE.with(|w| *w.borrow_mut() = ws);
    r
}

/// A membrane: reference geometry and moduli. Immutable after construction, `Send + Sync`;
/// evaluations take positions and write forces into caller-owned buffers.
#[derive(Clone, Debug)]
pub struct Membrane {
    moduli: Moduli,
    reference: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
    edges: Vec<Edge>,
    /// Per edge, the faces `(i, j, k)` and `(j, i, l)` (indices into `faces`).
    edge_faces: Vec<[u32; 2]>,
    ref_faces: Vec<RefFace>,
    v0: f64,
    a0: f64,
    /// Per-vertex spontaneous curvature `c0_i` (Jülicher models).
    spont: Vec<f64>,
    /// Per-edge `(cos, sin)` of the preferred dihedral angle (Kantor-Nelson models).
    trig0: Vec<(f64, f64)>,
}

impl Membrane {
    /// Validates the reference mesh (closed, oriented, manifold, genus 0) and the moduli and
    /// precomputes the reference data.
    pub fn new(reference: &Mesh, moduli: Moduli) -> Result<Self, MembraneError> {
        moduli.validate()?;
        let topo = reference.validate()?;
        if topo.euler != 2 {
            return Err(MembraneError::NotSphere { euler: topo.euler });
        }
        let x = &reference.vertices;
        let ref_faces = reference
            .faces
            .iter()
            .map(|f| {
                let [p0, p1, p2] = f.map(|i| x[i as usize]);
                let e1 = sub(p1, p0);
                let e2 = sub(p2, p0);
                let (g11, g12, g22) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
                let det = g11 * g22 - g12 * g12;
                RefFace {
                    a: g22 / det,
                    b: -g12 / det,
                    c: g11 / det,
                    inv_det: 1.0 / det,
                    area0: 0.5 * det.sqrt(),
                }
            })
            .collect();
        let edge_faces = edge_faces(&reference.faces, &topo.edges);
        let mut m = Membrane {
            moduli,
            reference: x.clone(),
            faces: reference.faces.clone(),
            edges: topo.edges,
            edge_faces,
            ref_faces,
            v0: reference.volume(),
            a0: reference.area(),
            spont: vec![0.0; x.len()],
            trig0: Vec::new(),
        };
        m.trig0 = vec![(1.0, 0.0); m.edges.len()];
        m.set_bending_reference();
        Ok(m)
    }

    fn set_bending_reference(&mut self) {
        let x = self.reference.clone();
        match self.moduli.bending {
            BendingModel::Julicher { c0 } => self.spont.iter_mut().for_each(|s| *s = c0),
            BendingModel::JulicherReference => {
                let mut h = vec![0.0; x.len()];
                self.mean_curvature(&x, &mut h);
                for (s, h) in self.spont.iter_mut().zip(h) {
                    *s = 2.0 * h;
                }
            }
            BendingModel::KantorNelson { .. } => {
                self.trig0.iter_mut().for_each(|t| *t = (1.0, 0.0))
            }
            BendingModel::KantorNelsonReference { .. } => {
                for (t, e) in self.trig0.iter_mut().zip(&self.edges) {
                    *t = hinge(&x, e).cos_sin();
                }
            }
        }
    }

    /// Replaces the moduli (validated); reference curvatures are recomputed.
    pub fn set_moduli(&mut self, moduli: Moduli) -> Result<(), MembraneError> {
        moduli.validate()?;
        self.moduli = moduli;
        self.set_bending_reference();
        Ok(())
    }

    pub fn moduli(&self) -> &Moduli {
        &self.moduli
    }
    pub fn n_vertices(&self) -> usize {
        self.reference.len()
    }
    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }
    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }
    /// Reference vertex positions.
    pub fn reference(&self) -> &[[f64; 3]] {
        &self.reference
    }
    pub fn reference_volume(&self) -> f64 {
        self.v0
    }
    pub fn reference_area(&self) -> f64 {
        self.a0
    }
    /// Reference area of each face.
    pub fn reference_face_area(&self, face: usize) -> f64 {
        self.ref_faces[face].area0
    }

    /// Checks a positions array against this membrane: vertex count and finiteness.
    pub fn check_positions(&self, positions: &[[f64; 3]]) -> Result<(), MembraneError> {
        if positions.len() != self.reference.len() {
            return Err(MembraneError::VertexCount {
                got: positions.len(),
                expected: self.reference.len(),
            });
        }
        if let Some(v) = positions
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Err(MembraneError::NonFinite {
                vertex: v,
                position: positions[v],
            });
        }
        Ok(())
    }

    /// Checks that a deformed mesh has this membrane's connectivity and valid positions.
    pub fn check_deformed(&self, mesh: &Mesh) -> Result<(), MembraneError> {
        self.check_positions(&mesh.vertices)?;
        if mesh.faces.len() != self.faces.len() {
            return Err(MembraneError::FaceCount {
                got: mesh.faces.len(),
                expected: self.faces.len(),
            });
        }
        for (i, (g, e)) in mesh.faces.iter().zip(&self.faces).enumerate() {
            if g != e {
                return Err(MembraneError::Connectivity {
                    face: i,
                    got: *g,
                    expected: *e,
                });
            }
        }
        Ok(())
    }

    /// Enclosed volume of the given positions.
    pub fn volume(&self, positions: &[[f64; 3]]) -> f64 {
        crate::mesh::volume_of(positions, &self.faces)
    }

    /// Surface area of the given positions.
    pub fn area(&self, positions: &[[f64; 3]]) -> f64 {
        self.faces
            .iter()
            .map(|f| crate::mesh::face_area(positions, f))
            .sum()
    }

    /// Overwrites `forces` (one per vertex) with `-dE/dx` of the total energy and returns the
    /// energy terms. Does not allocate after the first call on a thread.
    ///
    /// # Panics
    /// If `positions` or `forces` do not have one entry per vertex.
    pub fn forces(&self, positions: &[[f64; 3]], forces: &mut [[f64; 3]]) -> Energies {
        with_workspace(|ws| self.forces_with(positions, forces, ws))
    }

    /// [`Membrane::forces`] with an explicit workspace.
    pub fn forces_with(
        &self,
        positions: &[[f64; 3]],
        forces: &mut [[f64; 3]],
        ws: &mut Workspace,
    ) -> Energies {
        self.assert_len(positions);
        assert_eq!(forces.len(), self.reference.len(), "forces length");
        forces.iter_mut().for_each(|f| *f = [0.0; 3]);
        self.eval(positions, Some(forces), ws, [true; 5])
    }

    /// Like [`Membrane::forces`] but adds `-dE/dx` to the existing contents of `forces`
    /// (for summing several force sources into one buffer).
    pub fn add_forces(&self, positions: &[[f64; 3]], forces: &mut [[f64; 3]]) -> Energies {
        self.assert_len(positions);
        assert_eq!(forces.len(), self.reference.len(), "forces length");
        with_workspace(|ws| self.eval(positions, Some(forces), ws, [true; 5]))
    }

    /// Adds the forces of a uniform pressure `p` inside the membrane, `p dV/dx` (outward for
    /// `p > 0`; `dV/dx_v = sum_{faces at v} n/6` with n the face's unnormalised normal): the
    /// load of an extra pressure the enclosed fluid does not carry itself. A coupled run's
    /// volume control applies it ([`Moduli::kappa_v`]'s integral part).
    ///
    /// # Panics
    /// If `positions` or `forces` do not have one entry per vertex.
    pub fn add_pressure(&self, positions: &[[f64; 3]], p: f64, forces: &mut [[f64; 3]]) {
        self.assert_len(positions);
        assert_eq!(forces.len(), self.reference.len(), "forces length");
        for face in &self.faces {
            add_volume_gradient(positions, face, p, forces);
        }
    }

    /// All energy terms without forces.
    pub fn energies(&self, positions: &[[f64; 3]]) -> Energies {
        self.assert_len(positions);
        with_workspace(|ws| self.eval(positions, None, ws, [true; 5]))
    }

    /// Energy of a single term.
    pub fn term_energy(&self, term: Term, positions: &[[f64; 3]]) -> f64 {
        self.assert_len(positions);
        let e = with_workspace(|ws| self.eval(positions, None, ws, mask(term)));
        pick(&e, term)
    }

    /// Overwrites `forces` with `-dE/dx` of a single term and returns that term's energy.
    pub fn term_forces(&self, term: Term, positions: &[[f64; 3]], forces: &mut [[f64; 3]]) -> f64 {
        self.assert_len(positions);
        assert_eq!(forces.len(), self.reference.len(), "forces length");
        forces.iter_mut().for_each(|f| *f = [0.0; 3]);
        let e = with_workspace(|ws| self.eval(positions, Some(forces), ws, mask(term)));
        pick(&e, term)
    }

    fn assert_len(&self, positions: &[[f64; 3]]) {
        assert_eq!(
            positions.len(),
            self.reference.len(),
            "positions length must equal the reference vertex count"
        );
    }

    fn eval(
        &self,
        x: &[[f64; 3]],
        mut f: Option<&mut [[f64; 3]]>,
        ws: &mut Workspace,
        on: [bool; 5],
    ) -> Energies {
        let m = &self.moduli;
        let mut e = Energies::default();
        let strain_on = on[0] && (m.kappa_s != 0.0 || m.kappa_alpha != 0.0);
        let bending_on = on[1] && m.kappa_b != 0.0;
        if let (Some(f), true, true) = (
            f.as_deref_mut(),
            on == [true; 5] && bending_on,
            matches!(
                m.bending,
                BendingModel::Julicher { .. } | BendingModel::JulicherReference
            ),
        ) {
            return self.fused(x, f, ws);
        }
        let (strain, bending, penalties) = if let (Some(f), true) = (f.as_deref_mut(), bending_on) {
            // Bending (the costliest term) into its own buffer, side by side with the strain
            // and penalty terms, then added: the same sums in the same order whatever the
            // number of threads.
            let mut bend = std::mem::take(&mut ws.bend);
            bend.clear();
            bend.resize(x.len(), [0.0; 3]);
            // (Bending first: the calling thread starts on it at once, the shorter rest waits
            // for a free thread.)
            let (bending, (strain, penalties)) = rayon::join(
                || self.bending_term(x, Some(&mut bend), ws),
                || {
                    let strain = if strain_on {
                        self.strain_term(x, Some(&mut *f))
                    } else {
                        0.0
                    };
                    (
                        strain,
                        self.penalty_terms(x, Some(&mut *f), [on[2], on[3], on[4]]),
                    )
                },
            );
            for (f, b) in f.iter_mut().zip(&bend) {
                for d in 0..3 {
                    f[d] += b[d];
                }
            }
            ws.bend = bend;
            (strain, bending, penalties)
        } else {
            let strain = if strain_on {
                self.strain_term(x, f.as_deref_mut())
            } else {
                0.0
            };
            let bending = if bending_on {
                self.bending_term(x, f.as_deref_mut(), ws)
            } else {
                0.0
            };
            (
                strain,
                bending,
                self.penalty_terms(x, f, [on[2], on[3], on[4]]),
            )
        };
        let (ev, ea, el, area, vol) = penalties;
        e.strain = strain;
        e.bending = bending;
        e.volume = ev;
        e.area = ea;
        e.area_local = el;
        e.mesh_area = area;
        e.mesh_volume = vol;
        e.total = e.strain + e.bending + e.volume + e.area + e.area_local;
        e
    }

    /// Strain invariants `(I1, I2)` of every face against its reference.
    pub fn strain_invariants(&self, positions: &[[f64; 3]], out: &mut [[f64; 2]]) {
        self.assert_len(positions);
        assert_eq!(out.len(), self.faces.len(), "one output per face");
        for ((face, r), o) in self.faces.iter().zip(&self.ref_faces).zip(out.iter_mut()) {
            let [x0, x1, x2] = face.map(|i| positions[i as usize]);
            let e1 = sub(x1, x0);
            let e2 = sub(x2, x0);
            let (g11, g12, g22) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
            let tr = r.a * g11 + 2.0 * r.b * g12 + r.c * g22;
            let j2 = (g11 * g22 - g12 * g12) * r.inv_det;
            *o = [tr - 2.0, j2 - 1.0];
        }
    }

    fn strain_term(&self, x: &[[f64; 3]], mut f: Option<&mut [[f64; 3]]>) -> f64 {
        let law = StrainConsts::new(&self.moduli);
        let mut energy = 0.0;
        for (face, r) in self.faces.iter().zip(&self.ref_faces) {
            let [i0, i1, i2] = face.map(|i| i as usize);
            let (x0, x1, x2) = (x[i0], x[i1], x[i2]);
            let e1 = sub(x1, x0);
            let e2 = sub(x2, x0);
            let (w, d1, d2) = law.face(r, e1, e2);
            energy += w;
            if let Some(f) = f.as_deref_mut() {
                for d in 0..3 {
                    f[i1][d] -= d1[d];
                    f[i2][d] -= d2[d];
                    f[i0][d] += d1[d] + d2[d];
                }
            }
        }
        energy
    }

    /// Signed dihedral angle of every edge (positive where the surface is convex with the
    /// outward orientation, e.g. everywhere on a sphere), in [`Membrane::edges`] order.
    pub fn dihedral_angles(&self, positions: &[[f64; 3]], out: &mut [f64]) {
        assert_eq!(out.len(), self.edges.len(), "one output per edge");
        for (e, o) in self.edges.iter().zip(out.iter_mut()) {
            *o = hinge(positions, e).theta();
        }
    }

    /// Discrete (Jülicher) mean curvature `H_i = sum l theta / (4 A_i)` at every vertex.
    pub fn mean_curvature(&self, positions: &[[f64; 3]], out: &mut [f64]) {
        assert_eq!(out.len(), self.reference.len(), "one output per vertex");
        let mut va = vec![0.0; out.len()];
        out.iter_mut().for_each(|o| *o = 0.0);
        for e in &self.edges {
            let h = hinge(positions, e);
            let m = 0.25 * h.len * h.theta();
            out[e.i as usize] += m;
            out[e.j as usize] += m;
        }
        for f in &self.faces {
            let a = crate::mesh::face_area(positions, f) / 3.0;
            for &v in f {
                va[v as usize] += a;
            }
        }
        for (o, a) in out.iter_mut().zip(va) {
            *o /= a;
        }
    }

    fn bending_term(&self, x: &[[f64; 3]], f: Option<&mut [[f64; 3]]>, ws: &mut Workspace) -> f64 {
        let kb = self.moduli.kappa_b;
        ws.ensure(x.len(), self.edges.len());
        match self.moduli.bending {
            BendingModel::KantorNelson { factor }
            | BendingModel::KantorNelsonReference { factor } => {
                // 1 - cos(theta - theta0) and sin(theta - theta0) from cos/sin of theta and
                // theta0: no trigonometric calls on the hot path.
                let k = factor * kb;
                let mut energy = 0.0;
                let mut f = f;
                for (e, &(c0, s0)) in self.edges.iter().zip(&self.trig0) {
                    let h = hinge(x, e);
                    let (c, s) = h.cos_sin();
                    energy += k * (1.0 - (c * c0 + s * s0));
                    if let Some(f) = f.as_deref_mut() {
                        // dE/dtheta = k sin(theta - theta0)
                        h.add_theta_gradient(x, e, -k * (s * c0 - c * s0), f);
                    }
                }
                energy
            }
            BendingModel::Julicher { .. } | BendingModel::JulicherReference => {
                #[cfg(target_arch = "x86_64")]
                if std::arch::is_x86_feature_detected!("avx") {
                    // SAFETY: the instruction set was detected at run time.
                    return unsafe { self.julicher_avx(x, f, ws) };
                }
                self.julicher(x, f, ws)
            }
        }
    }

    /// The Jülicher term `E = kappa_b/2 sum_v (2 M_v/A_v - c0_v)^2 A_v`, with
    /// `M_v = sum_{e at v} l_e theta_e / 4` and `A_v` a third of the area of the faces at `v`,
    /// and its exact gradient.
    ///
    /// Each face's normal `n = (b - a) x (c - a)` and `1/|n|` are computed once and shared by
    /// the three hinges that use the face and by the area gradient: the hinge's
    /// `n1 = (x_j - x_i) x (x_k - x_i)` is the normal of its face `(i, j, k)`, and
    /// `n2 = (x_l - x_i) x (x_j - x_i)` that of `(j, i, l)`. Per hinge then
    /// `theta = atan2((n1 x n2) . e, l n1 . n2)` (`e = x_j - x_i`, `l = |e|`) and
    /// `dtheta/dx_k = -l n1/|n1|^2`, `dtheta/dx_l = -l n2/|n2|^2`,
    /// `dtheta/dx_i = -((1 - a1) dtheta/dx_k + (1 - a2) dtheta/dx_l)`,
    /// `dtheta/dx_j = -(a1 dtheta/dx_k + a2 dtheta/dx_l)` with `a1 = (x_k - x_i).e/l^2`,
    /// `a2 = (x_l - x_i).e/l^2`; `dl/dx_j = e/l = -dl/dx_i`; `dA_face/dx_a = n x (x_c - x_b)/(2|n|)`.
    /// [`Membrane::julicher`] compiled for AVX (three-operand instructions; no FMA, so the
    /// same roundings and the same bits as the baseline build).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn julicher_avx(
        &self,
        x: &[[f64; 3]],
        f: Option<&mut [[f64; 3]]>,
        ws: &mut Workspace,
    ) -> f64 {
        self.julicher(x, f, ws)
    }

    #[inline(always)]
    fn julicher(&self, x: &[[f64; 3]], f: Option<&mut [[f64; 3]]>, ws: &mut Workspace) -> f64 {
        let sums = self.julicher_prepare(x, ws);
        let Some(f) = f else {
            return sums.bending;
        };
        self.hinge_forces(x, ws, f);
        self.face_forces(x, ws, FaceCoefs::default(), false, f);
        sums.bending
    }

    /// The Jülicher term's passes before its gradient: each face's normal, `1/|n|` and vertex
    /// areas, each hinge's angle and length, then per vertex the energy, with `dE/dM_v` left in
    /// `ws.vm` and `dE/dA_v` in `ws.va`. Also sums what the penalties need from the same
    /// normals: the area `sum |n|/2`, the volume `sum a.n/6` (`a.((b - a) x (c - a)) =
    /// a.(b x c)`) and, with `kappa_a_local`, the local-area energy.
    #[inline(always)]
    fn julicher_prepare(&self, x: &[[f64; 3]], ws: &mut Workspace) -> FaceSums {
        let kb = self.moduli.kappa_b;
        let kl = self.moduli.kappa_a_local;
        ws.ensure(x.len(), self.edges.len());
        ws.ensure_faces(self.faces.len());
        let Workspace {
            vm,
            va,
            theta,
            len,
            normal,
            ..
        } = ws;
        va.iter_mut().for_each(|v| *v = 0.0);
        let (mut area2, mut vol6, mut local) = (0.0, 0.0, 0.0);
        for ((face, r), out) in self
            .faces
            .iter()
            .zip(&self.ref_faces)
            .zip(normal.iter_mut())
        {
            let [a, b, c] = face.map(|i| x[i as usize]);
            let n = cross(sub(b, a), sub(c, a));
            let len = norm(n);
            *out = [n[0], n[1], n[2], 1.0 / len];
            area2 += len;
            vol6 += dot(a, n);
            if kl != 0.0 {
                let d = 0.5 * len - r.area0;
                local += d * d / r.area0;
            }
            let third = len / 6.0;
            for &v in face {
                va[v as usize] += third;
            }
        }
        vm.iter_mut().for_each(|v| *v = 0.0);
        for (((e, ef), t), ln) in self
            .edges
            .iter()
            .zip(&self.edge_faces)
            .zip(theta.iter_mut())
            .zip(len.iter_mut())
        {
            let u = sub(x[e.j as usize], x[e.i as usize]);
            let l = norm(u);
            let [p, q] = ef.map(|k| normal[k as usize]);
            let (n1, n2) = ([p[0], p[1], p[2]], [q[0], q[1], q[2]]);
            let th = atan2(dot(cross(n1, n2), u), l * dot(n1, n2));
            *t = th;
            *ln = l;
            let m = 0.25 * l * th;
            vm[e.i as usize] += m;
            vm[e.j as usize] += m;
        }
        let mut energy = 0.0;
        for ((m, a), c0) in vm.iter_mut().zip(va.iter_mut()).zip(&self.spont) {
            let two_h = 2.0 * *m / *a;
            let d = two_h - c0;
            energy += 0.5 * kb * d * d * *a;
            // Replace by dE/dM_i and dE/dA_i for the gradient pass.
            *m = 2.0 * kb * d;
            *a = 0.5 * kb * (c0 * c0 - two_h * two_h);
        }
        FaceSums {
            bending: energy,
            area: 0.5 * area2,
            volume: vol6 / 6.0,
            area_local: 0.5 * kl * local,
        }
    }

    /// `f += -dE/dx` of the Jülicher term through the hinges' angles and lengths (after
    /// [`Membrane::julicher_prepare`]).
    #[inline(always)]
    fn hinge_forces(&self, x: &[[f64; 3]], ws: &Workspace, f: &mut [[f64; 3]]) {
        let Workspace {
            vm,
            theta,
            len,
            normal,
            ..
        } = ws;
        for (((e, ef), &th), &l) in self
            .edges
            .iter()
            .zip(&self.edge_faces)
            .zip(theta.iter())
            .zip(len.iter())
        {
            let (i, j, k, ll) = (e.i as usize, e.j as usize, e.k as usize, e.l as usize);
            // dE/d(l theta) = (dE/dM_i + dE/dM_j)/4.
            let s = 0.25 * (vm[i] + vm[j]);
            let xi = x[i];
            let u = sub(x[j], xi);
            let inv_l = 1.0 / l;
            let inv_l2 = inv_l * inv_l;
            let a1 = dot(sub(x[k], xi), u) * inv_l2;
            let a2 = dot(sub(x[ll], xi), u) * inv_l2;
            let [p, q] = ef.map(|k| normal[k as usize]);
            // -s l dtheta/dx_k = s l^2 n1/|n1|^2, and the same at l.
            let (g1, g2) = (s * l * l * p[3] * p[3], s * l * l * q[3] * q[3]);
            let fk = [g1 * p[0], g1 * p[1], g1 * p[2]];
            let fl = [g2 * q[0], g2 * q[1], g2 * q[2]];
            // -s theta dl/dx_j.
            let c = s * th * inv_l;
            for d in 0..3 {
                let (gk, gl) = (fk[d], fl[d]);
                f[i][d] += -((1.0 - a1) * gk + (1.0 - a2) * gl) + c * u[d];
                f[j][d] += -(a1 * gk + a2 * gl) - c * u[d];
                f[k][d] += gk;
                f[ll][d] += gl;
            }
        }
    }

    /// `f += -dE/dx` of everything that a face's area and normal carry, one pass over the
    /// faces (after [`Membrane::julicher_prepare`]): the Jülicher term through the vertex
    /// areas, `-(t + pa + kl (A_f - A0_f)/A0_f) dA_f/dx` with `t` the mean of the face's
    /// `dE/dA_v`; the volume penalty, `-pv dV/dx`, where `dV/dx_v = sum_{faces at v} n/6`
    /// (the triple-product form `sum (b x c)/6` differs from it by `x_v x sum (c - b) = 0`
    /// over the closed fan around v); and with `strain` the strain term. Returns the strain
    /// energy.
    #[inline(always)]
    fn face_forces(
        &self,
        x: &[[f64; 3]],
        ws: &Workspace,
        k: FaceCoefs,
        strain: bool,
        f: &mut [[f64; 3]],
    ) -> f64 {
        let law = StrainConsts::new(&self.moduli);
        let sv = -k.pv / 6.0;
        let mut energy = 0.0;
        for ((face, r), nr) in self.faces.iter().zip(&self.ref_faces).zip(&ws.normal) {
            let [ia, ib, ic] = face.map(|i| i as usize);
            let (a, b, c) = (x[ia], x[ib], x[ic]);
            let (e1, e2) = (sub(b, a), sub(c, a));
            let n = [nr[0], nr[1], nr[2]];
            let mut t = (ws.va[ia] + ws.va[ib] + ws.va[ic]) / 3.0 + k.pa;
            if k.kl != 0.0 {
                t += k.kl * (0.5 / nr[3] - r.area0) / r.area0;
            }
            // dA/dx_a = n x (c - b)/(2|n|), dA/dx_b = n x (a - c)/(2|n|), dA/dx_c = n x (b - a)/(2|n|).
            let s = -0.5 * t * nr[3];
            let (m1, m2) = (cross(n, e1), cross(n, e2));
            let (mut fa, mut fb, mut fc) = ([0.0; 3], [0.0; 3], [0.0; 3]);
            for d in 0..3 {
                fa[d] = s * (m2[d] - m1[d]) + sv * n[d];
                fb[d] = -s * m2[d] + sv * n[d];
                fc[d] = s * m1[d] + sv * n[d];
            }
            if strain {
                let (w, d1, d2) = law.face(r, e1, e2);
                energy += w;
                for d in 0..3 {
                    fa[d] += d1[d] + d2[d];
                    fb[d] -= d1[d];
                    fc[d] -= d2[d];
                }
            }
            for d in 0..3 {
                f[ia][d] += fa[d];
                f[ib][d] += fb[d];
                f[ic][d] += fc[d];
            }
        }
        energy
    }

    avx_twin!(prepare_dispatch, prepare_avx, julicher_prepare, (x: &[[f64; 3]], ws: &mut Workspace) -> FaceSums);
    avx_twin!(hinges_dispatch, hinges_avx, hinge_forces, (x: &[[f64; 3]], ws: &Workspace, f: &mut [[f64; 3]]) -> ());
    avx_twin!(faces_dispatch, faces_avx, face_forces, (x: &[[f64; 3]], ws: &Workspace, k: FaceCoefs, strain: bool, f: &mut [[f64; 3]]) -> f64);

    /// Every term and its forces in one evaluation, for the Jülicher bending models: the
    /// Jülicher passes give the face normals, the area and the volume, from which the
    /// penalties follow without passes of their own; then the hinges' forces (into the
    /// workspace's buffer) and the faces' forces (strain, area, volume, into `f`) side by side,
    /// summed in a fixed order. The same energies and forces as the terms evaluated one by one
    /// (to rounding; `total_force_is_sum_of_terms`).
    fn fused(&self, x: &[[f64; 3]], f: &mut [[f64; 3]], ws: &mut Workspace) -> Energies {
        let m = &self.moduli;
        let sums = self.prepare_dispatch(x, ws);
        let pv = m.kappa_v * (sums.volume - self.v0) / self.v0;
        let pa = m.kappa_a * (sums.area - self.a0) / self.a0;
        let coefs = FaceCoefs {
            pv,
            pa,
            kl: m.kappa_a_local,
        };
        let mut bend = std::mem::take(&mut ws.bend);
        bend.clear();
        bend.resize(x.len(), [0.0; 3]);
        let strain_on = m.kappa_s != 0.0 || m.kappa_alpha != 0.0;
        // The hinges on the calling thread; the faces are left for a free thread to take
        // (in a coupled step, the one that has fitted the window by then).
        let wsr: &Workspace = ws;
        let ((), strain) = rayon::join(
            || self.hinges_dispatch(x, wsr, &mut bend),
            || self.faces_dispatch(x, wsr, coefs, strain_on, f),
        );
        for (f, b) in f.iter_mut().zip(&bend) {
            for d in 0..3 {
                f[d] += b[d];
            }
        }
        ws.bend = bend;
        let mut e = Energies {
            strain,
            bending: sums.bending,
            volume: 0.5 * m.kappa_v * (sums.volume - self.v0).powi(2) / self.v0,
            area: 0.5 * m.kappa_a * (sums.area - self.a0).powi(2) / self.a0,
            area_local: sums.area_local,
            mesh_area: sums.area,
            mesh_volume: sums.volume,
            total: 0.0,
        };
        e.total = e.strain + e.bending + e.volume + e.area + e.area_local;
        e
    }

    /// Volume, global-area and local-area penalties; returns `(E_V, E_A, E_a, A, V)`.
    fn penalty_terms(
        &self,
        x: &[[f64; 3]],
        f: Option<&mut [[f64; 3]]>,
        on: [bool; 3],
    ) -> (f64, f64, f64, f64, f64) {
        let m = &self.moduli;
        let mut area = 0.0;
        let mut vol6 = 0.0;
        let mut e_local = 0.0;
        let kl = if on[2] { m.kappa_a_local } else { 0.0 };
        for (face, r) in self.faces.iter().zip(&self.ref_faces) {
            let [a, b, c] = face.map(|i| x[i as usize]);
            let af = 0.5 * norm(cross(sub(b, a), sub(c, a)));
            area += af;
            vol6 += dot(a, cross(b, c));
            if kl != 0.0 {
                let d = af - r.area0;
                e_local += 0.5 * kl * d * d / r.area0;
            }
        }
        let vol = vol6 / 6.0;
        let kv = if on[0] { m.kappa_v } else { 0.0 };
        let ka = if on[1] { m.kappa_a } else { 0.0 };
        let e_vol = 0.5 * kv * (vol - self.v0).powi(2) / self.v0;
        let e_area = 0.5 * ka * (area - self.a0).powi(2) / self.a0;
        if let Some(f) = f {
            let pv = kv * (vol - self.v0) / self.v0; // dE/dV
            let pa = ka * (area - self.a0) / self.a0; // dE/dA
            if pv != 0.0 || pa != 0.0 || kl != 0.0 {
                for (face, r) in self.faces.iter().zip(&self.ref_faces) {
                    if pv != 0.0 {
                        add_volume_gradient(x, face, -pv, f);
                    }
                    let mut t = pa;
                    if kl != 0.0 {
                        let [a, b, c] = face.map(|i| x[i as usize]);
                        let af = 0.5 * norm(cross(sub(b, a), sub(c, a)));
                        t += kl * (af - r.area0) / r.area0;
                    }
                    if t != 0.0 {
                        add_area_gradient(x, face, -t, f);
                    }
                }
            }
        }
        (e_vol, e_area, e_local, area, vol)
    }
}

/// For each edge, the faces `(i, j, k)` and `(j, i, l)`: those that traverse `i -> j` and
/// `j -> i`.
fn edge_faces(faces: &[[u32; 3]], edges: &[Edge]) -> Vec<[u32; 2]> {
    let mut by_half_edge = std::collections::HashMap::with_capacity(3 * faces.len());
    for (n, f) in faces.iter().enumerate() {
        for c in 0..3 {
            by_half_edge.insert((f[c], f[(c + 1) % 3]), n as u32);
        }
    }
    edges
        .iter()
        .map(|e| [by_half_edge[&(e.i, e.j)], by_half_edge[&(e.j, e.i)]])
        .collect()
}

fn mask(term: Term) -> [bool; 5] {
    let mut m = [false; 5];
    m[term as usize] = true;
    m
}

fn pick(e: &Energies, term: Term) -> f64 {
    match term {
        Term::Strain => e.strain,
        Term::Bending => e.bending,
        Term::Volume => e.volume,
        Term::Area => e.area,
        Term::AreaLocal => e.area_local,
    }
}

/// `f += s * dV_face/dx` for the face's three vertices (`dV/dx_a = (b x c)/6`, cyclically).
#[inline]
fn add_volume_gradient(x: &[[f64; 3]], face: &[u32; 3], s: f64, f: &mut [[f64; 3]]) {
    let [ia, ib, ic] = face.map(|i| i as usize);
    let (a, b, c) = (x[ia], x[ib], x[ic]);
    let s = s / 6.0;
    axpy(&mut f[ia], s, cross(b, c));
    axpy(&mut f[ib], s, cross(c, a));
    axpy(&mut f[ic], s, cross(a, b));
}

/// `f += s * dA_face/dx` with `dA/dx_a = n̂ × (x_c - x_b) / 2` (and cyclic).
#[inline]
fn add_area_gradient(x: &[[f64; 3]], face: &[u32; 3], s: f64, f: &mut [[f64; 3]]) {
    let [ia, ib, ic] = face.map(|i| i as usize);
    let (a, b, c) = (x[ia], x[ib], x[ic]);
    let n = cross(sub(b, a), sub(c, a));
    let k = 0.5 * s / norm(n);
    axpy(&mut f[ia], k, cross(n, sub(c, b)));
    axpy(&mut f[ib], k, cross(n, sub(a, c)));
    axpy(&mut f[ic], k, cross(n, sub(b, a)));
}

/// Geometry of one hinge (edge with its two faces).
struct Hinge {
    len: f64,
    /// Unnormalised normals of the faces `(i, j, k)` and `(j, i, l)`.
    n1: Vec3,
    n2: Vec3,
    /// Edge vector `x_j - x_i`.
    e: Vec3,
}

/// `y.atan2(x)`, with the angles of at most pi/8 (where a membrane's dihedral angles lie,
/// about 0.15 rad on a 1280-face sphere) from a polynomial instead of the library's routine,
/// which costs about a third of the Jülicher bending term (27 ns a call here).
///
/// atan(t) = t P(t^2) for |t| <= tan(pi/8), P of degree 10: a Chebyshev fit of
/// atan(sqrt(u))/sqrt(u) on 0 <= u <= tan^2(pi/8) (mpmath `chebyfit`, 50 digits; interpolation
/// error 3.5e-17), whose Horner evaluation in f64 is within 2.3e-16 (relative) of atan on a
/// grid of 20 001 points. Evaluated by Estrin's scheme (short dependency chains: the angles of
/// consecutive edges overlap) with
/// separate multiplies and adds (`f64::mul_add` without the `fma` target feature is a library
/// call). Measured on 1920 angles: 36 -> 12 us. Test: `atan2_matches_the_library`.
#[inline]
pub(crate) fn atan2(y: f64, x: f64) -> f64 {
    const TAN_PI_8: f64 = 0.414_213_562_373_095_03;
    const P: [f64; 11] = [
        1.0,
        -0.333_333_333_333_284_4,
        0.199_999_999_988_551_1,
        -0.142_857_141_809_764_67,
        0.111_111_061_804_559_46,
        -0.090_907_730_748_084_14,
        0.076_899_534_963_068_57,
        -0.066_402_339_304_294_08,
        0.056_883_492_268_090_106,
        -0.043_480_522_157_164_62,
        0.021_135_373_157_693_246,
    ];
    if x > 0.0 && x < f64::INFINITY && y.abs() <= TAN_PI_8 * x {
        let t = y / x;
        let u = t * t;
        // Estrin's scheme: a dependency chain of about seven operations instead of Horner's
        // twenty.
        let (u2, pair) = (u * u, |k: usize| P[k] + P[k + 1] * u);
        let u4 = u2 * u2;
        let low = pair(0) + u2 * pair(2);
        let mid = pair(4) + u2 * pair(6);
        let high = pair(8) + u2 * P[10];
        t * (low + u4 * (mid + u4 * high))
    } else {
        y.atan2(x)
    }
}

#[inline]
fn hinge(x: &[[f64; 3]], e: &Edge) -> Hinge {
    let xi = x[e.i as usize];
    let xj = x[e.j as usize];
    let xk = x[e.k as usize];
    let xl = x[e.l as usize];
    let u = sub(xj, xi);
    Hinge {
        len: norm(u),
        n1: cross(u, sub(xk, xi)),
        n2: cross(sub(xl, xi), u),
        e: u,
    }
}

impl Hinge {
    /// Signed dihedral angle in (-pi, pi], positive where convex (outward orientation).
    #[inline]
    fn theta(&self) -> f64 {
        atan2(
            dot(cross(self.n1, self.n2), self.e) / self.len,
            dot(self.n1, self.n2),
        )
    }

    /// `(cos theta, sin theta)`.
    #[inline]
    fn cos_sin(&self) -> (f64, f64) {
        let inv = 1.0 / (norm2(self.n1) * norm2(self.n2)).sqrt();
        (
            dot(self.n1, self.n2) * inv,
            dot(cross(self.n1, self.n2), self.e) / self.len * inv,
        )
    }

    /// `dtheta/dx` at the hinge's vertices i, j, k, l.
    #[inline]
    fn theta_gradient(&self, x: &[[f64; 3]], e: &Edge) -> [Vec3; 4] {
        let xi = x[e.i as usize];
        let inv_l2 = 1.0 / (self.len * self.len);
        // dtheta/dx_k = -l n1/|n1|^2, dtheta/dx_l = -l n2/|n2|^2 (one division for both).
        let (m1, m2) = (norm2(self.n1), norm2(self.n2));
        let r = -self.len / (m1 * m2);
        let (gk, gl) = (r * m2, r * m1);
        let a1 = dot(sub(x[e.k as usize], xi), self.e) * inv_l2;
        let a2 = dot(sub(x[e.l as usize], xi), self.e) * inv_l2;
        let dk = self.n1.map(|c| gk * c);
        let dl = self.n2.map(|c| gl * c);
        let di = std::array::from_fn(|d| -((1.0 - a1) * dk[d] + (1.0 - a2) * dl[d]));
        let dj = std::array::from_fn(|d| -(a1 * dk[d] + a2 * dl[d]));
        [di, dj, dk, dl]
    }

    /// `f += s * dtheta/dx` for the four hinge vertices.
    #[inline]
    fn add_theta_gradient(&self, x: &[[f64; 3]], e: &Edge, s: f64, f: &mut [[f64; 3]]) {
        let g = self.theta_gradient(x, e);
        for (v, g) in [e.i, e.j, e.k, e.l].into_iter().zip(g) {
            axpy(&mut f[v as usize], s, g);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{atan2, hinge, BendingModel, Membrane, Moduli};
    use crate::mesh::icosphere;

    /// A sphere of radius 5 stretched into an uneven ellipsoid and twisted a little.
    fn deformed_sphere() -> (Membrane, Vec<[f64; 3]>) {
        let mesh = icosphere(6, 5.0);
        let x = mesh
            .vertices
            .iter()
            .map(|&[a, b, c]| [1.3 * a + 0.1 * c, 0.8 * b + 0.05 * a * c / 5.0, 0.9 * c])
            .collect();
        let moduli = Moduli {
            kappa_b: 0.7,
            bending: BendingModel::Julicher { c0: 0.3 },
            ..Moduli::default()
        };
        (Membrane::new(&mesh, moduli).unwrap(), x)
    }

    #[test]
    fn pressure_forces_are_the_gradient_of_p_times_volume() {
        // p dV/dx against central differences of p V, node by node, on a deformed mesh.
        let (m, x) = deformed_sphere();
        let p = 0.37;
        let mut f = vec![[0.0; 3]; x.len()];
        m.add_pressure(&x, p, &mut f);
        let h = 1e-5;
        let mut worst = 0.0f64;
        for v in (0..x.len()).step_by(7) {
            for d in 0..3 {
                let mut xp = x.clone();
                xp[v][d] += h;
                let mut xm = x.clone();
                xm[v][d] -= h;
                let fd = p * (m.volume(&xp) - m.volume(&xm)) / (2.0 * h);
                worst = worst.max((fd - f[v][d]).abs());
            }
        }
        let scale = f.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(
            worst < 1e-8 * scale,
            "p dV/dx off by {worst:e} (scale {scale:e})"
        );
        // The net force of a uniform pressure on a closed surface vanishes.
        let net: [f64; 3] = std::array::from_fn(|d| f.iter().map(|v| v[d]).sum());
        assert!(
            net.iter().all(|c| c.abs() < 1e-12 * scale * x.len() as f64),
            "{net:?}"
        );
    }

    #[test]
    fn edge_faces_are_the_hinge_faces() {
        // Face (i, j, k) traverses i -> j and holds k; face (j, i, l) traverses j -> i and
        // holds l; and its normal is the hinge's n1 (n2), the same vector up to round-off.
        let (m, x) = deformed_sphere();
        for (e, [f1, f2]) in m.edges.iter().zip(&m.edge_faces) {
            for (f, (a, b, c)) in [(*f1, (e.i, e.j, e.k)), (*f2, (e.j, e.i, e.l))] {
                let face = m.faces[f as usize];
                let r = face.iter().position(|&v| v == a).unwrap();
                assert_eq!([face[(r + 1) % 3], face[(r + 2) % 3]], [b, c], "edge {e:?}");
            }
            let h = hinge(&x, e);
            for (f, n) in [(*f1, h.n1), (*f2, h.n2)] {
                let [p, q, r] = m.faces[f as usize].map(|v| x[v as usize]);
                let nf = super::cross(super::sub(q, p), super::sub(r, p));
                let err = super::norm(super::sub(nf, n)) / super::norm(n);
                assert!(err < 1e-13, "edge {e:?}: normal off by {err:e}");
            }
        }
    }

    #[test]
    fn julicher_energy_matches_the_hinge_curvatures() {
        // The energy from the face-normal passes against the one assembled from
        // `mean_curvature` (angles from each hinge's own cross products) and vertex areas.
        let (m, x) = deformed_sphere();
        let mut h = vec![0.0; x.len()];
        m.mean_curvature(&x, &mut h);
        let mut va = vec![0.0; x.len()];
        for f in &m.faces {
            for &v in f {
                va[v as usize] += crate::mesh::face_area(&x, f) / 3.0;
            }
        }
        let expected: f64 = h
            .iter()
            .zip(&va)
            .map(|(h, a)| 0.5 * 0.7 * (2.0 * h - 0.3).powi(2) * a)
            .sum();
        let got = m.energies(&x).bending;
        assert!(
            ((got - expected) / expected).abs() < 1e-12,
            "{got} vs {expected}"
        );
    }

    #[test]
    fn atan2_matches_the_library() {
        // Angles inside and outside the polynomial's range (|theta| <= pi/8), with magnitudes
        // from 1 to 1024: within three units of round-off of the library's atan2 (itself
        // within one), and the special values the library's way.
        let mut s = 99u64;
        let mut worst = [0.0f64; 2];
        for _ in 0..200_000 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let r = (s >> 11) as f64 / (1u64 << 53) as f64;
            let theta = (r - 0.5) * if s & 4 == 0 { 0.8 } else { 6.3 };
            let m = 1.0 + (s >> 3 & 1023) as f64;
            let (y, x) = (m * theta.sin(), m * theta.cos());
            let (exact, fast) = (y.atan2(x), atan2(y, x));
            let err = (fast - exact).abs() / (exact.abs() * f64::EPSILON);
            let k = usize::from(theta.abs() > std::f64::consts::FRAC_PI_8);
            worst[k] = worst[k].max(err);
            assert!(err <= 3.0, "atan2({y}, {x}): {fast} against {exact}");
        }
        assert!(worst[0] > 0.0, "the polynomial path was not taken");
        assert_eq!(worst[1], 0.0, "outside pi/8 the library's value");
        let inf = f64::INFINITY;
        for (y, x) in [
            (0.0, 1.0),
            (-0.0, 1.0),
            (1.0, inf),
            (0.0, -1.0),
            (inf, inf),
            (-inf, inf),
        ] {
            assert_eq!(
                atan2(y, x).to_bits(),
                y.atan2(x).to_bits(),
                "atan2({y}, {x})"
            );
        }
        assert!(atan2(f64::NAN, 1.0).is_nan() && atan2(0.1, f64::NAN).is_nan());
    }
}
