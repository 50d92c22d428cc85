//! The energy along a passage as a table, with the free sphere before contact and after
//! release ([`energy_curve`]), and the summary of its landmarks ([`EnergyReport`]).

use crate::{Passage, Result, TheoryError};
use serde::Serialize;

/// Points of the free sphere (stage I) before contact and after release in [`energy_curve`].
pub const FREE_POINTS: usize = 10;

/// Largest number of points per stage of [`energy_curve`] that [`check_points`] allows.
pub const MAX_POINTS: usize = 1_000_000;

/// Points per stage of an energy curve (field `points`): in `[2, `[`MAX_POINTS`]`]`.
pub fn check_points(points: usize) -> Result<()> {
    if !(2..=MAX_POINTS).contains(&points) {
        return Err(TheoryError::InvalidCount {
            field: "points",
            value: points,
            allowed: format!("in [2, {MAX_POINTS}]"),
        });
    }
    Ok(())
}

/// One point of an energy curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EnergyPoint {
    /// Position of the container, the centroid of its volume (m).
    pub x: f64,
    /// Energy above that of the free sphere, `E - E_I` (J).
    pub energy: f64,
    /// `dE/dx` (N).
    pub de_dx: f64,
    /// Area (m^2).
    pub area: f64,
    /// Volume (m^3).
    pub volume: f64,
    /// Stage label: `I`, `II`, `IIIa`, `IIIb` or `IV`.
    pub stage: &'static str,
}

/// The energy along the passage: [`FREE_POINTS`] points of the free sphere over the radius `R0`
/// before contact, `points` per stage ([`Passage::sample`]), and, for a finite neck,
/// [`FREE_POINTS`] after release.
///
/// ```
/// use squeeze_theory::energy::{energy_curve, FREE_POINTS};
/// use squeeze_theory::{Material, NeckGeometry, Passage};
///
/// let p = Passage::new(NeckGeometry::new(1e-6, 0.4e-6, 1e-6), Material::capsule(1e-5)).unwrap();
/// let c = energy_curve(&p, 50);
/// assert_eq!(c.len(), 2 * FREE_POINTS + 50 * p.spans().len());
/// assert_eq!((c[0].stage, c[0].energy), ("I", 0.0));
/// assert!(c.iter().all(|pt| pt.energy >= 0.0));
/// ```
pub fn energy_curve(p: &Passage, points: usize) -> Vec<EnergyPoint> {
    let r0 = p.geom.r0;
    let (a0, v0) = (p.rest_area(), p.rest_volume());
    let free = |x: f64| EnergyPoint {
        x,
        energy: 0.0,
        de_dx: 0.0,
        area: a0,
        volume: v0,
        stage: "I",
    };
    let ef = p.energy_free();
    let xc = p.x_contact();
    let last = (FREE_POINTS - 1) as f64;
    let mut out: Vec<EnergyPoint> = (0..FREE_POINTS)
        .map(|i| free(xc - r0 + r0 * i as f64 / last))
        .collect();
    out.extend(p.sample(points).into_iter().map(|s| EnergyPoint {
        x: s.x,
        energy: s.energy - ef,
        de_dx: s.force(),
        area: s.area,
        volume: s.volume,
        stage: s.stage.label(),
    }));
    if p.geom.l.is_finite() {
        let xr = p.x_release();
        out.extend((0..FREE_POINTS).map(|i| free(xr + r0 * i as f64 / last)));
    }
    out
}

/// The landmarks of a passage's energy.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EnergyReport {
    /// `capsule` or `vesicle`.
    pub model: &'static str,
    /// Container radius (m).
    pub r0: f64,
    /// Neck radius (m).
    pub d: f64,
    /// Neck length (m); `None` for an infinite neck.
    pub l: Option<f64>,
    /// kappa_A (J/m^2) or kappa_B (J).
    pub modulus: f64,
    /// Labels of the stages between the free sphere's.
    pub stages: Vec<&'static str>,
    /// Position at contact with the entry (m).
    pub x_contact: f64,
    /// Start of the passage (m).
    pub x_start: f64,
    /// End of the passage (m).
    pub x_end: f64,
    /// Energy of the free sphere, stage I (J).
    pub energy_free: f64,
    /// Energy jump from stage I to II at contact (J).
    pub entry_jump: f64,
    /// Barrier `max E - E_I` (J).
    pub barrier: f64,
    /// Where the barrier lies (m).
    pub x_barrier: f64,
    /// Stage of the barrier.
    pub stage_barrier: &'static str,
    /// Steepest rise `max dE/dx` (N): the overdamped critical force.
    pub max_slope: f64,
    /// Where the steepest rise lies (m).
    pub x_max_slope: f64,
    /// Stage of the steepest rise.
    pub stage_max_slope: &'static str,
    /// Barrier of the spherocylinder, the infinite neck's (J).
    pub spherocylinder_barrier: f64,
}

impl EnergyReport {
    /// The landmarks of `p`.
    pub fn new(p: &Passage) -> Self {
        let b = p.barrier();
        let f = p.max_force();
        EnergyReport {
            model: p.material.name(),
            r0: p.geom.r0,
            d: p.geom.d,
            l: p.geom.l.is_finite().then_some(p.geom.l),
            modulus: p.material.modulus(),
            stages: p.spans().iter().map(|s| s.stage.label()).collect(),
            x_contact: p.x_contact(),
            x_start: p.x_start(),
            x_end: p.x_end(),
            energy_free: p.energy_free(),
            entry_jump: p.entry_jump(),
            barrier: b.value,
            x_barrier: b.x,
            stage_barrier: b.stage.label(),
            max_slope: f.value,
            x_max_slope: f.x,
            stage_max_slope: f.stage.label(),
            spherocylinder_barrier: p.spherocylinder_barrier(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Material, NeckGeometry};
    use std::f64::consts::PI;

    fn passage(l: f64, material: Material) -> Passage {
        Passage::new(NeckGeometry::new(1e-6, 0.3e-6, l), material).unwrap()
    }

    #[test]
    fn points_per_stage_are_bounded() {
        check_points(2).unwrap();
        check_points(MAX_POINTS).unwrap();
        assert_eq!(
            check_points(1).unwrap_err().to_string(),
            "invalid points = 1: must be in [2, 1000000]"
        );
        assert!(check_points(MAX_POINTS + 1).is_err());
    }

    #[test]
    fn curve_starts_and_ends_on_the_free_sphere() {
        let p = passage(1e-6, Material::vesicle(4e-19));
        let c = energy_curve(&p, 20);
        assert_eq!(c.len(), 2 * FREE_POINTS + 20 * p.spans().len());
        let a0 = 4.0 * PI * 1e-12;
        // Free stretches: one radius before contact, one after release, at zero energy.
        assert_eq!(c[0].x, p.x_contact() - 1e-6);
        assert!((c[FREE_POINTS - 1].x - p.x_contact()).abs() < 1e-20);
        assert_eq!(c.last().unwrap().x, p.x_release() + 1e-6);
        for pt in c[..FREE_POINTS].iter().chain(&c[c.len() - FREE_POINTS..]) {
            assert_eq!((pt.stage, pt.energy, pt.de_dx), ("I", 0.0, 0.0));
        }
        // The vesicle keeps its area everywhere.
        for pt in &c {
            assert!((pt.area - a0).abs() < 1e-10 * a0, "{pt:?}");
        }
        // x grows along the curve.
        for w in c.windows(2) {
            assert!(w[1].x >= w[0].x, "{:?} then {:?}", w[0], w[1]);
        }
    }

    #[test]
    fn infinite_neck_has_no_release_and_reports_the_spherocylinder() {
        let p = passage(f64::INFINITY, Material::capsule(1e-5));
        let c = energy_curve(&p, 30);
        assert_eq!(c.len(), FREE_POINTS + 30 * p.spans().len());
        let r = EnergyReport::new(&p);
        assert_eq!(r.l, None);
        assert_eq!(r.stages, ["II"]);
        assert_eq!(r.model, "capsule");
        assert_eq!(r.modulus, 1e-5);
        assert!((r.barrier - r.spherocylinder_barrier).abs() < 1e-12 * r.barrier);
    }

    #[test]
    fn report_matches_the_passage() {
        let p = passage(1e-6, Material::capsule(1e-5));
        let r = EnergyReport::new(&p);
        assert_eq!(r.l, Some(1e-6));
        assert_eq!((r.r0, r.d), (1e-6, 0.3e-6));
        assert_eq!(r.barrier, p.barrier().value);
        assert_eq!(r.max_slope, p.max_force().value);
        assert!(r.x_start <= r.x_barrier && r.x_barrier <= r.x_end);
        // The barrier is the highest point of the sampled curve, up to the sampling.
        let top = energy_curve(&p, 200)
            .iter()
            .map(|pt| pt.energy)
            .fold(0.0, f64::max);
        assert!(top <= r.barrier * (1.0 + 1e-12) && top > 0.99 * r.barrier);
    }
}
