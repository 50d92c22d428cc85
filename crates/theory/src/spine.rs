//! Dendritic spine: the critical force of a recycling endosome (a vesicle) pushed through spine
//! necks of several radii, and the number of myosin motors that supply it ([`spine_table`]).

use crate::dynamics::{critical_force_with, Dynamics, SolverOptions, DEFAULT_ETA};
use crate::grid::{linspace, MAX_COUNT};
use crate::params::R0_RANGE;
use crate::params::{check_length, in_range, positive_up_to, FORCE_MAX, KAPPA_B_MAX, MIN_RATIO};
use crate::{Material, NeckGeometry, Passage, Result, TheoryError};
use serde::Serialize;

/// An endosome, the spine necks and the force of one motor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spine {
    /// Endosome radius R0 (m).
    pub r0: f64,
    /// Bending modulus kappa_B (J), half convention.
    pub kappa_b: f64,
    /// Smallest neck radius (m).
    pub neck_min: f64,
    /// Largest neck radius (m).
    pub neck_max: f64,
    /// Number of neck radii, evenly spaced from `neck_min` to `neck_max`.
    pub n: usize,
    /// Spine neck length (m; infinite allowed).
    pub l: f64,
    /// Force of one motor, low estimate (N).
    pub motor_min: f64,
    /// Force of one motor, high estimate (N).
    pub motor_max: f64,
    /// Overdamped (F* = max dE/dx) or inertial (root search, in water).
    pub dynamics: Dynamics,
}

/// The critical force through one neck.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SpineRow {
    /// Neck radius (m).
    pub neck_radius: f64,
    /// Neck radius over endosome radius.
    pub ratio: f64,
    /// Critical force F* (N).
    pub critical_force: f64,
    /// F* in pN.
    pub critical_force_pn: f64,
    /// Motors needed at the high motor force, `ceil(F* / motor_max)`.
    pub motors_at_max_force: u32,
    /// Motors needed at the low motor force, `ceil(F* / motor_min)`.
    pub motors_at_min_force: u32,
}

impl Spine {
    /// Range checks, in this order: `r0`, `kappa_b` and `l` (as [`crate::ModelParams`]),
    /// [`MIN_RATIO`]` R0 <= neck_min <= neck_max < R0`, `1 <= n <= `[`MAX_COUNT`] and
    /// `0 < motor_min <= motor_max <= `[`FORCE_MAX`].
    pub fn check(&self) -> Result<()> {
        in_range("r0", self.r0, R0_RANGE.0, R0_RANGE.1, "m")?;
        positive_up_to("kappa_b", self.kappa_b, KAPPA_B_MAX, "J")?;
        check_length("l", self.l, self.r0)?;
        let lo = MIN_RATIO * self.r0;
        if !(self.neck_min >= lo && self.neck_min <= self.neck_max && self.neck_max < self.r0) {
            return Err(TheoryError::InvalidPair {
                fields: ["neck_min", "neck_max"],
                values: (self.neck_min, self.neck_max),
                requirement: format!("{lo:e} <= neck_min <= neck_max < r0 = {:e} m", self.r0),
            });
        }
        if self.n < 1 || self.n > MAX_COUNT {
            return Err(TheoryError::InvalidCount {
                field: "n",
                value: self.n,
                allowed: format!("in [1, {MAX_COUNT}]"),
            });
        }
        if !(self.motor_min > 0.0
            && self.motor_min <= self.motor_max
            && self.motor_max <= FORCE_MAX)
        {
            return Err(TheoryError::InvalidPair {
                fields: ["motor_min", "motor_max"],
                values: (self.motor_min, self.motor_max),
                requirement: "0 < motor_min <= motor_max".into(),
            });
        }
        Ok(())
    }

    /// The neck radii: `n` evenly spaced from `neck_min` to `neck_max` (`neck_min` alone for
    /// one).
    pub fn neck_radii(&self) -> Vec<f64> {
        linspace(self.neck_min, self.neck_max, self.n)
    }

    /// The critical force through a neck of radius `d`: the steepest rise overdamped, a root
    /// search on the integrated motion (relative tolerance 1e-7, water) inertial.
    pub fn critical_force(&self, d: f64) -> Result<f64> {
        let p = Passage::new(
            NeckGeometry::new(self.r0, d, self.l),
            Material::vesicle(self.kappa_b),
        )?;
        Ok(match self.dynamics {
            Dynamics::Overdamped => p.max_force().value,
            dynamics => {
                let opts = SolverOptions {
                    rtol: 1e-7,
                    ..Default::default()
                };
                critical_force_with(&p, DEFAULT_ETA, dynamics, 1e-7, opts)?.force
            }
        })
    }

    /// The row of a neck of radius `d` whose critical force is `force`.
    pub fn row(&self, d: f64, force: f64) -> SpineRow {
        SpineRow {
            neck_radius: d,
            ratio: d / self.r0,
            critical_force: force,
            critical_force_pn: force * 1e12,
            motors_at_max_force: (force / self.motor_max).ceil() as u32,
            motors_at_min_force: (force / self.motor_min).ceil() as u32,
        }
    }
}

/// The row of every neck radius of `spine`, widest last. A critical force that is not finite
/// is [`TheoryError::NotFinite`] (named `critical force`), reported before the next neck is
/// computed.
///
/// ```
/// use squeeze_theory::spine::{spine_table, Spine};
/// use squeeze_theory::Dynamics;
///
/// let spine = Spine {
///     r0: 1e-6,
///     kappa_b: 4e-19,
///     neck_min: 0.2e-6,
///     neck_max: 0.6e-6,
///     n: 3,
///     l: 1e-6,
///     motor_min: 5e-12,
///     motor_max: 6e-12,
///     dynamics: Dynamics::Overdamped,
/// };
/// let rows = spine_table(&spine).unwrap();
/// assert_eq!(rows.len(), 3);
/// // A narrower neck needs more force.
/// assert!(rows[0].critical_force > rows[2].critical_force);
/// ```
pub fn spine_table(spine: &Spine) -> Result<Vec<SpineRow>> {
    spine
        .neck_radii()
        .into_iter()
        .map(|d| {
            let f = spine.critical_force(d)?;
            if !f.is_finite() {
                return Err(TheoryError::NotFinite {
                    name: "critical force",
                    value: f,
                });
            }
            Ok(spine.row(d, f))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::DEFAULT_MASS;

    fn spine(dynamics: Dynamics) -> Spine {
        Spine {
            r0: 1e-6,
            kappa_b: 4e-19,
            neck_min: 0.2e-6,
            neck_max: 0.6e-6,
            n: 5,
            l: 1e-6,
            motor_min: 5e-12,
            motor_max: 6e-12,
            dynamics,
        }
    }

    #[test]
    fn motors_round_the_force_up() {
        let s = spine(Dynamics::Overdamped);
        let r = s.row(0.3e-6, 12e-12);
        assert_eq!((r.motors_at_max_force, r.motors_at_min_force), (2, 3));
        let r = s.row(0.3e-6, 12.1e-12);
        assert_eq!((r.motors_at_max_force, r.motors_at_min_force), (3, 3));
        assert!((r.ratio - 0.3).abs() < 1e-15);
        assert!((r.critical_force_pn - 12.1).abs() < 1e-12);
    }

    #[test]
    fn overdamped_rows_are_the_steepest_rise() {
        let s = spine(Dynamics::Overdamped);
        s.check().unwrap();
        let rows = spine_table(&s).unwrap();
        assert_eq!(rows.len(), 5);
        assert_eq!(rows[0].neck_radius, 0.2e-6);
        assert_eq!(rows[4].neck_radius, 0.6e-6);
        for r in &rows {
            let p = Passage::new(
                NeckGeometry::new(1e-6, r.neck_radius, 1e-6),
                Material::vesicle(4e-19),
            )
            .unwrap();
            assert_eq!(r.critical_force, p.max_force().value);
        }
        for w in rows.windows(2) {
            assert!(w[0].critical_force > w[1].critical_force);
        }
        let one = Spine { n: 1, ..s };
        assert_eq!(one.neck_radii(), [0.2e-6]);
    }

    #[test]
    fn inertial_force_is_close_to_the_overdamped_one_at_the_default_mass() {
        // At the default mass the inertial F* is within a few parts per million of the
        // overdamped one (docs/theory.md, Measured numbers).
        let s = spine(Dynamics::Inertial { mass: DEFAULT_MASS });
        let od = spine(Dynamics::Overdamped);
        let d = 0.4e-6;
        let (fi, fo) = (s.critical_force(d).unwrap(), od.critical_force(d).unwrap());
        assert!(fi != fo && (fi - fo).abs() < 1e-4 * fo, "{fi} vs {fo}");
    }

    #[test]
    fn bad_endosomes_and_necks_are_named() {
        let s = spine(Dynamics::Overdamped);
        s.check().unwrap();
        Spine {
            n: 1,
            neck_max: 0.2e-6,
            ..s
        }
        .check()
        .unwrap();
        for (bad, field) in [
            (Spine { r0: 0.0, ..s }, "r0"),
            (Spine { kappa_b: 1.0, ..s }, "kappa_b"),
            (Spine { l: 1e-20, ..s }, "l"),
            (
                Spine {
                    neck_max: 2e-6,
                    ..s
                },
                "neck_min",
            ),
            (
                Spine {
                    neck_min: 0.7e-6,
                    ..s
                },
                "neck_min",
            ),
            (
                Spine {
                    neck_min: 1e-10,
                    ..s
                },
                "neck_min",
            ),
            (Spine { n: 0, ..s }, "n"),
            (Spine { n: 10_001, ..s }, "n"),
            (
                Spine {
                    motor_min: 7e-12,
                    ..s
                },
                "motor_min",
            ),
            (
                Spine {
                    motor_min: 0.0,
                    ..s
                },
                "motor_min",
            ),
        ] {
            let f = match bad.check() {
                Err(
                    TheoryError::Invalid { field, .. } | TheoryError::InvalidCount { field, .. },
                ) => field,
                Err(TheoryError::InvalidPair { fields, .. }) => fields[0],
                other => panic!("{other:?}"),
            };
            assert_eq!(f, field, "{bad:?}");
        }
        assert_eq!(
            Spine { neck_max: 2e-6, ..s }.check().unwrap_err().to_string(),
            "invalid neck_min/neck_max = 2e-7/2e-6: need 1e-9 <= neck_min <= neck_max < r0 = 1e-6 m"
        );
        assert_eq!(
            Spine { n: 0, ..s }.check().unwrap_err().to_string(),
            "invalid n = 0: must be in [1, 10000]"
        );
    }
}
