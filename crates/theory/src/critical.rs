//! The summaries of a critical force and of a critical d/R0 ([`CriticalForceReport`],
//! [`CriticalRatioReport`]); the root searches are [`crate::dynamics::critical_force`] and
//! [`crate::dynamics::critical_ratio`].

use crate::dynamics::{Critical, Dynamics};
use crate::{Material, Passage};
use serde::Serialize;

/// The critical force of one passage.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CriticalForceReport {
    /// `capsule` or `vesicle`.
    pub model: &'static str,
    /// Container radius (m).
    pub r0: f64,
    /// Neck radius (m).
    pub d: f64,
    /// Neck length (m); `None` for an infinite neck.
    pub l: Option<f64>,
    /// The equations of motion of the root search.
    pub dynamics: Dynamics,
    /// The smallest driving force that passes (N).
    pub critical_force: f64,
    /// The steepest rise `max dE/dx` (N), the overdamped critical force.
    pub max_slope: f64,
    /// Where the steepest rise lies (m).
    pub x_max_slope: f64,
    /// Time the root search took (s).
    pub seconds: f64,
}

impl CriticalForceReport {
    /// The summary of `c`, the critical force of `p` under `dynamics`, found in `seconds`.
    ///
    /// ```
    /// use squeeze_theory::critical::CriticalForceReport;
    /// use squeeze_theory::dynamics::{critical_force, DEFAULT_ETA};
    /// use squeeze_theory::{Dynamics, Material, NeckGeometry, Passage};
    ///
    /// let p = Passage::new(NeckGeometry::new(1e-6, 0.4e-6, f64::INFINITY), Material::vesicle(4e-19))
    ///     .unwrap();
    /// let c = critical_force(&p, DEFAULT_ETA, Dynamics::Overdamped, 1e-9).unwrap();
    /// let r = CriticalForceReport::new(&p, Dynamics::Overdamped, &c, 0.0);
    /// assert_eq!(r.l, None);
    /// // docs/theory.md: 2.97e-12 N.
    /// assert!((r.critical_force - 2.97e-12).abs() < 0.01e-12);
    /// ```
    pub fn new(p: &Passage, dynamics: Dynamics, c: &Critical, seconds: f64) -> Self {
        CriticalForceReport {
            model: p.material.name(),
            r0: p.geom.r0,
            d: p.geom.d,
            l: p.geom.l.is_finite().then_some(p.geom.l),
            dynamics,
            critical_force: c.force,
            max_slope: c.max_slope,
            x_max_slope: c.x_max_slope,
            seconds,
        }
    }
}

/// The critical d/R0 at one driving force.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CriticalRatioReport {
    /// `capsule` or `vesicle`.
    pub model: &'static str,
    /// Driving force (N).
    pub force: f64,
    /// The equations of motion of the root search.
    pub dynamics: Dynamics,
    /// d/R0 below which the container is stuck; `None` when the whole range passes or none of
    /// it does.
    pub critical_ratio: Option<f64>,
}

impl CriticalRatioReport {
    /// The summary of `critical_ratio`, found for `material` at `force` under `dynamics`.
    pub fn new(
        material: Material,
        force: f64,
        dynamics: Dynamics,
        critical_ratio: Option<f64>,
    ) -> Self {
        CriticalRatioReport {
            model: material.name(),
            force,
            dynamics,
            critical_ratio,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{critical_force, critical_ratio, Drive, DEFAULT_ETA};
    use crate::NeckGeometry;

    #[test]
    fn overdamped_critical_force_is_the_steepest_rise() {
        let p = Passage::new(
            NeckGeometry::new(1e-6, 0.4e-6, 1e-6),
            Material::capsule(1e-5),
        )
        .unwrap();
        let c = critical_force(&p, DEFAULT_ETA, Dynamics::Overdamped, 1e-9).unwrap();
        let r = CriticalForceReport::new(&p, Dynamics::Overdamped, &c, 1.5);
        assert_eq!(
            (r.model, r.r0, r.d, r.l),
            ("capsule", 1e-6, 0.4e-6, Some(1e-6))
        );
        assert_eq!((r.max_slope, r.seconds), (p.max_force().value, 1.5));
        assert!((r.critical_force - r.max_slope).abs() < 1e-8 * r.max_slope);
    }

    #[test]
    fn critical_ratio_of_a_capsule_at_2_pn() {
        // docs/theory.md: 0.619.
        let m = Material::capsule(1e-5);
        let r = critical_ratio(
            1e-6,
            1e-6,
            m,
            Drive::new(2e-12),
            Dynamics::Overdamped,
            0.02,
            0.98,
        )
        .unwrap();
        let rep = CriticalRatioReport::new(m, 2e-12, Dynamics::Overdamped, r);
        assert_eq!(rep.model, "capsule");
        let r = rep.critical_ratio.unwrap();
        assert!((r - 0.619).abs() < 0.001, "{r}");
    }
}
