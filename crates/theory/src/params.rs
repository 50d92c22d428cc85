//! The inputs of the limiting models, their allowed ranges, and [`ModelParams`]: container,
//! neck, material and fluid, checked against those ranges before a model is built.
//!
//! The ranges are wide enough for any cell or vesicle and narrow enough that the models'
//! arithmetic stays finite and their root searches short. A value outside its range is a
//! [`TheoryError::Invalid`] naming the field and the range.

use crate::dynamics::{Dynamics, DEFAULT_ETA, DEFAULT_MASS};
use crate::grid::Grid;
use crate::{Convention, Material, NeckGeometry, Passage, Result, TheoryError};
use serde::Serialize;

/// Container radius R0 (m): smallest and largest.
pub const R0_RANGE: (f64, f64) = (1e-9, 1.0);
/// Smallest d/R0 (the neck's stages grow without bound as d/R0 goes to 0).
pub const MIN_RATIO: f64 = 1e-3;
/// Shortest finite neck besides 0, in units of R0 (a length of a few rounding units of the
/// positions leaves the root searches nothing to resolve).
pub const MIN_LENGTH_R0: f64 = 1e-6;
/// Longest finite neck, in units of R0.
pub const MAX_LENGTH_R0: f64 = 1e3;
/// Largest capsule area modulus kappa_A (J/m^2).
pub const KAPPA_A_MAX: f64 = 1e10;
/// Largest vesicle bending modulus kappa_B (J).
pub const KAPPA_B_MAX: f64 = 1e-10;
/// Fluid viscosity (Pa s): smallest and largest.
pub const ETA_RANGE: (f64, f64) = (1e-9, 1e6);
/// Largest driving force (N).
pub const FORCE_MAX: f64 = 1e3;
/// Largest container mass (kg).
pub const MASS_MAX: f64 = 1e3;

fn invalid(field: &'static str, value: f64, allowed: String) -> TheoryError {
    TheoryError::Invalid {
        field,
        value,
        allowed,
    }
}

/// `v` finite and in `[lo, hi]` (unit `unit`, for the message).
///
/// ```
/// use squeeze_theory::params::in_range;
///
/// assert!(in_range("r0", 1e-6, 1e-9, 1.0, "m").is_ok());
/// let e = in_range("r0", 2.0, 1e-9, 1.0, "m").unwrap_err();
/// assert_eq!(e.to_string(), "invalid r0 = 2: must be in [1e-9, 1e0] m");
/// ```
pub fn in_range(field: &'static str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<()> {
    if !(v.is_finite() && v >= lo && v <= hi) {
        return Err(invalid(field, v, format!("in [{lo:e}, {hi:e}] {unit}")));
    }
    Ok(())
}

/// `v` finite and in `(0, hi]` (unit `unit`, for the message).
pub fn positive_up_to(field: &'static str, v: f64, hi: f64, unit: &str) -> Result<()> {
    if !(v.is_finite() && v > 0.0 && v <= hi) {
        return Err(invalid(field, v, format!("in (0, {hi:e}] {unit}")));
    }
    Ok(())
}

/// A neck length: 0, between [`MIN_LENGTH_R0`] R0 and [`MAX_LENGTH_R0`] R0, or infinite.
pub fn check_length(field: &'static str, l: f64, r0: f64) -> Result<()> {
    let (min, max) = (MIN_LENGTH_R0 * r0, MAX_LENGTH_R0 * r0);
    if !(l == 0.0 || l == f64::INFINITY || (l >= min && l <= max)) {
        return Err(invalid(
            field,
            l,
            format!("0, in [{min:e}, {max:e}] m ({MIN_LENGTH_R0:e} to {MAX_LENGTH_R0} R0), or inf"),
        ));
    }
    Ok(())
}

/// A driving force (field `force`): in `(0,` [`FORCE_MAX`]`]` N.
pub fn check_force(f: f64) -> Result<()> {
    positive_up_to("force", f, FORCE_MAX, "N")
}

/// A grid of d/R0 values (field `ratios`) within `[`[`MIN_RATIO`]`, 1)`.
pub fn check_ratios(ratios: Grid) -> Result<()> {
    if !(ratios.from >= MIN_RATIO && ratios.to < 1.0) {
        return Err(TheoryError::InvalidGrid {
            field: "ratios",
            grid: ratios,
            requirement: format!("d/R0 must lie in [{MIN_RATIO}, 1)"),
        });
    }
    Ok(())
}

/// A value that must be a finite number > 0 (unit `unit`, for the message).
fn finite_positive(field: &'static str, v: f64, unit: &str) -> Result<f64> {
    if !(v.is_finite() && v > 0.0) {
        return Err(invalid(field, v, format!("a finite number > 0 ({unit})")));
    }
    Ok(v)
}

/// The driving force of a phase diagram of the modulus when none is given: 4 pN for a capsule,
/// 10 pN for a vesicle.
pub fn default_phase_force(model: ModelKind) -> f64 {
    match model {
        ModelKind::Capsule => 4e-12,
        ModelKind::Vesicle => 10e-12,
    }
}

/// The kind of container.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// Volume kept, area-stretching energy (modulus kappa_A).
    Capsule,
    /// Area kept, Helfrich bending energy (modulus kappa_B).
    Vesicle,
}

/// Container, neck, material and fluid of a limiting model, in SI units.
///
/// [`ModelParams::check`] tests every value against its range; [`ModelParams::passage`] builds
/// the model.
///
/// ```
/// use squeeze_theory::params::{ModelKind, ModelParams};
///
/// let m = ModelParams { model: ModelKind::Vesicle, ratio: 0.3, ..Default::default() };
/// m.check().unwrap();
/// let p = m.passage().unwrap();
/// assert_eq!(p.geom.d, 0.3 * 1e-6);
/// assert!(p.barrier().value > 0.0);
///
/// let bad = ModelParams { r0: -1e-6, ..Default::default() };
/// assert!(bad.check().unwrap_err().to_string().starts_with("invalid r0 = -1e-6"));
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelParams {
    /// Capsule or vesicle.
    pub model: ModelKind,
    /// Container radius R0 (m).
    pub r0: f64,
    /// Neck radius d (m); `None`: `ratio * r0`.
    pub d: Option<f64>,
    /// Neck radius as d/R0, used when `d` is `None`.
    pub ratio: f64,
    /// Neck length L (m; infinite for an infinite neck).
    pub l: f64,
    /// Capsule area modulus kappa_A (J/m^2).
    pub kappa_a: f64,
    /// Vesicle bending modulus kappa_B (J).
    pub kappa_b: f64,
    /// Curvature convention of the vesicle energy.
    pub convention: Convention,
    /// Fluid viscosity (Pa s).
    pub eta: f64,
    /// Container mass for inertial dynamics (kg); `None`: [`DEFAULT_MASS`].
    pub mass: Option<f64>,
}

impl Default for ModelParams {
    /// A capsule of radius 1 um, d/R0 = 0.4, L = 1 um, kappa_A = 1e-5 J/m^2 (kappa_B = 4e-19 J
    /// for a vesicle, half convention), in water.
    fn default() -> Self {
        ModelParams {
            model: ModelKind::Capsule,
            r0: 1e-6,
            d: None,
            ratio: 0.4,
            l: 1e-6,
            kappa_a: 1e-5,
            kappa_b: 4e-19,
            convention: Convention::Half,
            eta: DEFAULT_ETA,
            mass: None,
        }
    }
}

impl ModelParams {
    /// Range checks of every input: `r0`, `d` (or `ratio`), `l`, `kappa_a`, `kappa_b`, `eta`
    /// and `mass`, in that order.
    pub fn check(&self) -> Result<()> {
        in_range("r0", self.r0, R0_RANGE.0, R0_RANGE.1, "m")?;
        match self.d {
            Some(d) => {
                let lo = MIN_RATIO * self.r0;
                if !(d.is_finite() && d >= lo && d < self.r0) {
                    return Err(invalid(
                        "d",
                        d,
                        format!("in [{lo:e}, {:e}) m (d/R0 in [{MIN_RATIO}, 1))", self.r0),
                    ));
                }
            }
            None => {
                if !(self.ratio.is_finite() && self.ratio >= MIN_RATIO && self.ratio < 1.0) {
                    return Err(invalid("ratio", self.ratio, format!("in [{MIN_RATIO}, 1)")));
                }
            }
        }
        check_length("l", self.l, self.r0)?;
        positive_up_to("kappa_a", self.kappa_a, KAPPA_A_MAX, "J/m^2")?;
        positive_up_to("kappa_b", self.kappa_b, KAPPA_B_MAX, "J")?;
        in_range("eta", self.eta, ETA_RANGE.0, ETA_RANGE.1, "Pa s")?;
        if let Some(m) = self.mass {
            positive_up_to("mass", m, MASS_MAX, "kg")?;
        }
        Ok(())
    }

    /// The viscosity alone: a finite number > 0.
    pub fn check_eta(&self) -> Result<()> {
        finite_positive("eta", self.eta, "Pa s").map(|_| ())
    }

    /// The material: a capsule with `kappa_a` or a vesicle with `kappa_b` and `convention`.
    pub fn material(&self) -> Material {
        match self.model {
            ModelKind::Capsule => Material::capsule(self.kappa_a),
            ModelKind::Vesicle => Material::Vesicle {
                kappa_b: self.kappa_b,
                convention: self.convention,
            },
        }
    }

    /// The neck radius: `d`, or `ratio * r0` with `ratio` in (0, 1).
    pub fn neck_radius(&self) -> Result<f64> {
        match self.d {
            Some(d) => Ok(d),
            None => {
                if !(self.ratio.is_finite() && self.ratio > 0.0 && self.ratio < 1.0) {
                    return Err(invalid("ratio", self.ratio, "in (0, 1)".into()));
                }
                Ok(self.ratio * self.r0)
            }
        }
    }

    /// The geometry, validated ([`NeckGeometry::validate`]).
    pub fn geometry(&self) -> Result<NeckGeometry> {
        let g = NeckGeometry::new(self.r0, self.neck_radius()?, self.l);
        g.validate()?;
        Ok(g)
    }

    /// The model of the passage.
    pub fn passage(&self) -> Result<Passage> {
        Passage::new(self.geometry()?, self.material())
    }

    /// The same container and material with neck radius `ratio * r0` and length `l`.
    pub fn passage_at(&self, ratio: f64, l: f64) -> Result<Passage> {
        Passage::new(
            NeckGeometry::new(self.r0, ratio * self.r0, l),
            self.material(),
        )
    }

    /// Inertial dynamics with `mass`, or [`DEFAULT_MASS`] when none is given.
    pub fn inertial(&self) -> Result<Dynamics> {
        let mass = finite_positive("mass", self.mass.unwrap_or(DEFAULT_MASS), "kg")?;
        Ok(Dynamics::Inertial { mass })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(e: TheoryError) -> &'static str {
        match e {
            TheoryError::Invalid { field, .. } | TheoryError::InvalidGrid { field, .. } => field,
            other => panic!("{other}"),
        }
    }

    #[test]
    fn defaults_are_in_range_and_build_a_capsule() {
        let m = ModelParams::default();
        m.check().unwrap();
        m.check_eta().unwrap();
        assert_eq!(m.neck_radius().unwrap(), 0.4e-6);
        assert_eq!(m.material(), Material::capsule(1e-5));
        assert_eq!(
            m.inertial().unwrap(),
            Dynamics::Inertial { mass: DEFAULT_MASS }
        );
        let p = m.passage().unwrap();
        assert_eq!((p.geom.r0, p.geom.l), (1e-6, 1e-6));
        let q = m.passage_at(0.4, 1e-6).unwrap();
        assert_eq!(q.barrier().value, p.barrier().value);
    }

    #[test]
    fn each_value_out_of_range_is_named() {
        let m = ModelParams::default();
        let cases = [
            (ModelParams { r0: 2.0, ..m }, "r0"),
            (ModelParams { r0: f64::NAN, ..m }, "r0"),
            (
                ModelParams {
                    d: Some(1.2e-6),
                    ..m
                },
                "d",
            ),
            (
                ModelParams {
                    d: Some(1e-10),
                    ..m
                },
                "d",
            ),
            (ModelParams { ratio: 1.0, ..m }, "ratio"),
            (ModelParams { ratio: 1e-4, ..m }, "ratio"),
            (ModelParams { l: -1e-6, ..m }, "l"),
            (ModelParams { l: 1e-13, ..m }, "l"),
            (ModelParams { l: 2e-3, ..m }, "l"),
            (ModelParams { kappa_a: 0.0, ..m }, "kappa_a"),
            (ModelParams { kappa_b: 1e-9, ..m }, "kappa_b"),
            (ModelParams { eta: 1e-10, ..m }, "eta"),
            (
                ModelParams {
                    mass: Some(1e4),
                    ..m
                },
                "mass",
            ),
        ];
        for (p, want) in cases {
            assert_eq!(field(p.check().unwrap_err()), want, "{p:?}");
        }
        // The ends of the ranges are allowed; 0 and infinite lengths too.
        for l in [0.0, f64::INFINITY, 1e-12, 1e-3] {
            ModelParams { l, ..m }.check().unwrap();
        }
        ModelParams {
            ratio: MIN_RATIO,
            ..m
        }
        .check()
        .unwrap();
        ModelParams {
            r0: 1.0,
            l: 1.0,
            ..m
        }
        .check()
        .unwrap();
        assert_eq!(
            ModelParams {
                d: Some(1.2e-6),
                ..m
            }
            .check()
            .unwrap_err()
            .to_string(),
            "invalid d = 1.2e-6: must be in [1e-9, 1e-6) m (d/R0 in [0.001, 1))"
        );
        assert_eq!(
            field(ModelParams { eta: 0.0, ..m }.check_eta().unwrap_err()),
            "eta"
        );
        assert_eq!(
            field(
                ModelParams {
                    mass: Some(0.0),
                    ..m
                }
                .inertial()
                .unwrap_err()
            ),
            "mass"
        );
    }

    #[test]
    fn forces_lengths_and_ratio_grids() {
        check_force(2e-12).unwrap();
        check_force(FORCE_MAX).unwrap();
        assert_eq!(
            check_force(0.0).unwrap_err().to_string(),
            "invalid force = 0: must be in (0, 1e3] N"
        );
        assert!(check_force(f64::INFINITY).is_err());
        assert_eq!(
            check_length("lengths", 1e300, 1e-6)
                .unwrap_err()
                .to_string(),
            "invalid lengths = 1e300: must be 0, in [1e-12, 1e-3] m (1e-6 to 1000 R0), or inf"
        );
        check_ratios(Grid::new(0.1, 0.9, 3)).unwrap();
        assert_eq!(
            check_ratios(Grid::new(1e-4, 0.5, 3))
                .unwrap_err()
                .to_string(),
            "invalid ratios = 0.0001:0.5:3: d/R0 must lie in [0.001, 1)"
        );
        assert!(check_ratios(Grid::new(0.1, 1.0, 3)).is_err());
    }
}
