//! The summary of one integrated passage ([`TrajectoryReport`]).

use crate::dynamics::{Dynamics, Outcome, Trajectory};
use crate::Passage;
use serde::Serialize;

/// Outcome, speeds and times of one passage under a constant driving force.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TrajectoryReport {
    /// `capsule` or `vesicle`.
    pub model: &'static str,
    /// Driving force (N).
    pub force: f64,
    /// The equations of motion.
    pub dynamics: Dynamics,
    /// Pass or stuck.
    pub outcome: Outcome,
    /// Smallest velocity inside the constriction (m/s); 0 when stuck.
    pub v_min: f64,
    /// Where the smallest velocity occurs (m).
    pub x_at_v_min: f64,
    /// Passage time (s), when it passes.
    pub passage_time: Option<f64>,
    /// Position where it stopped (m), when stuck.
    pub x_stop: Option<f64>,
    /// Free terminal velocity (m/s).
    pub v_free: f64,
    /// The overdamped critical force, the steepest rise `max dE/dx` (N).
    pub overdamped_critical_force: f64,
    /// Accepted integration steps.
    pub steps: usize,
}

impl TrajectoryReport {
    /// The summary of `tr`, the passage `p` driven by `force` under `dynamics`.
    ///
    /// ```
    /// use squeeze_theory::dynamics::{simulate, Drive, SolverOptions};
    /// use squeeze_theory::trajectory::TrajectoryReport;
    /// use squeeze_theory::{Dynamics, Material, NeckGeometry, Outcome, Passage};
    ///
    /// let p = Passage::new(NeckGeometry::new(1e-6, 0.4e-6, 1e-6), Material::capsule(1e-5)).unwrap();
    /// let opts = SolverOptions { record: false, ..Default::default() };
    /// let tr = simulate(&p, Drive::new(8e-12), Dynamics::Overdamped, opts).unwrap();
    /// let r = TrajectoryReport::new(&p, 8e-12, Dynamics::Overdamped, &tr);
    /// // 8 pN is above the critical 6.9 pN.
    /// assert_eq!(r.outcome, Outcome::Pass);
    /// assert!(r.overdamped_critical_force < 8e-12 && r.passage_time.is_some());
    /// ```
    pub fn new(p: &Passage, force: f64, dynamics: Dynamics, tr: &Trajectory) -> Self {
        TrajectoryReport {
            model: p.material.name(),
            force,
            dynamics,
            outcome: tr.outcome,
            v_min: tr.v_min,
            x_at_v_min: tr.x_at_v_min,
            passage_time: tr.passage_time,
            x_stop: tr.x_stop,
            v_free: tr.v_free,
            overdamped_critical_force: p.max_force().value,
            steps: tr.steps,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{simulate, Drive, SolverOptions};
    use crate::{Material, NeckGeometry};

    #[test]
    fn stuck_below_the_steepest_rise() {
        let p = Passage::new(
            NeckGeometry::new(1e-6, 0.4e-6, 1e-6),
            Material::capsule(1e-5),
        )
        .unwrap();
        let f = 0.9 * p.max_force().value;
        let opts = SolverOptions {
            record: false,
            ..Default::default()
        };
        let tr = simulate(&p, Drive::new(f), Dynamics::Overdamped, opts).unwrap();
        let r = TrajectoryReport::new(&p, f, Dynamics::Overdamped, &tr);
        assert_eq!(
            (r.model, r.force, r.outcome),
            ("capsule", f, Outcome::Stuck)
        );
        assert_eq!((r.passage_time, r.v_min), (None, 0.0));
        let x = r.x_stop.unwrap();
        assert!(x > p.x_start() && x < p.x_end(), "{x}");
        assert_eq!(r.steps, tr.steps);
        // F_m / (6 pi eta R0).
        let v_free = f / (6.0 * std::f64::consts::PI * 1e-3 * 1e-6);
        assert!((r.v_free - v_free).abs() < 1e-12 * v_free);
    }
}
