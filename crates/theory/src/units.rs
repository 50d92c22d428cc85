//! Lattice <-> SI unit conversion.
//!
//! Lattice units: spacing, time step and density 1, `nu_lat = (tau - 1/2)/3`, `c_s,lat = 1/sqrt(3)`.
//! Given the kinematic viscosity `nu_SI`, the speed of sound `c_s,SI` and the density `rho_SI`:
//! `dx/dt = c_s,SI / c_s,lat` and `dx^2/dt = nu_SI / nu_lat`, hence
//! `dx = (nu_SI/nu_lat) / (dx/dt)` and `dt = dx / (dx/dt)`. Every other factor is a product of
//! `rho`, `dx` and `dt` by dimensional analysis:
//!
//! | quantity | SI unit | factor |
//! |---|---|---|
//! | velocity | m/s | dx/dt |
//! | mass | kg | rho dx^3 |
//! | force | N | rho dx^4/dt^2 |
//! | force density | N/m^3 | rho dx/dt^2 |
//! | pressure, stress | Pa | rho dx^2/dt^2 |
//! | surface modulus, tension | N/m | rho dx^3/dt^2 |
//! | bending modulus, energy | J | rho dx^5/dt^2 |
//! | kinematic viscosity | m^2/s | dx^2/dt |
//! | dynamic viscosity | Pa s | rho dx^2/dt |
//!
//! A lattice value times the factor is the SI value: `f_SI = units.force_to_si(f_lat)`.

use crate::params::in_range;
use crate::{positive, Result, TheoryError};
use serde::Serialize;

/// Kinematic viscosity (m^2/s) allowed by [`Units::from_fluid_checked`]: smallest and largest.
pub const NU_RANGE: (f64, f64) = (1e-12, 1e3);
/// Speed of sound (m/s) allowed by [`Units::from_fluid_checked`]: smallest and largest.
pub const CS_RANGE: (f64, f64) = (1e-6, 1e8);
/// Density (kg/m^3) allowed by [`Units::from_fluid_checked`]: smallest and largest.
pub const RHO_RANGE: (f64, f64) = (1e-6, 1e6);
/// Largest relaxation time allowed by [`Units::from_fluid_checked`] (the smallest is 1/2,
/// excluded), as for `fluid.tau` of a run config.
pub const TAU_MAX: f64 = 20.0;

/// Conversion between lattice and SI units for one fluid and relaxation time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Units {
    /// Kinematic viscosity (m^2/s).
    pub nu_si: f64,
    /// Speed of sound (m/s).
    pub cs_si: f64,
    /// Density (kg/m^3).
    pub rho_si: f64,
    /// BGK/TRT relaxation time (lattice units).
    pub tau: f64,
    /// Lattice spacing (m).
    pub dx: f64,
    /// Time step (s).
    pub dt: f64,
}

/// Lattice speed of sound.
pub const CS_LATTICE: f64 = 0.577_350_269_189_625_8; // 1/sqrt(3)

impl Units {
    /// Units from the fluid's kinematic viscosity, sound speed and density at relaxation time
    /// `tau` (> 1/2).
    pub fn from_fluid(nu_si: f64, cs_si: f64, rho_si: f64, tau: f64) -> Result<Self> {
        positive("nu", nu_si)?;
        positive("cs", cs_si)?;
        positive("rho", rho_si)?;
        if !(tau.is_finite() && tau > 0.5) {
            return Err(TheoryError::Invalid {
                field: "tau",
                value: tau,
                allowed: "a finite number > 0.5".into(),
            });
        }
        let nu_lat = (tau - 0.5) / 3.0;
        let u = cs_si / CS_LATTICE;
        let dx = nu_si / nu_lat / u;
        let dt = dx / u;
        Ok(Units {
            nu_si,
            cs_si,
            rho_si,
            tau,
            dx,
            dt,
        })
    }
    /// [`Units::from_fluid`] with each input in its range first: [`NU_RANGE`], [`CS_RANGE`],
    /// [`RHO_RANGE`] and `tau` in (1/2, [`TAU_MAX`]], checked in that order.
    ///
    /// ```
    /// use squeeze_theory::Units;
    ///
    /// let water = Units::from_fluid_checked(1e-6, 27.8, 1000.0, 1.0).unwrap();
    /// assert!((water.dx - 1.246e-7).abs() < 1e-10);
    /// assert!(Units::from_fluid_checked(1e-6, 27.8, 1000.0, 21.0).is_err());
    /// ```
    pub fn from_fluid_checked(nu_si: f64, cs_si: f64, rho_si: f64, tau: f64) -> Result<Self> {
        in_range("nu", nu_si, NU_RANGE.0, NU_RANGE.1, "m^2/s")?;
        in_range("cs", cs_si, CS_RANGE.0, CS_RANGE.1, "m/s")?;
        in_range("rho", rho_si, RHO_RANGE.0, RHO_RANGE.1, "kg/m^3")?;
        if !(tau.is_finite() && tau > 0.5 && tau <= TAU_MAX) {
            return Err(TheoryError::Invalid {
                field: "tau",
                value: tau,
                allowed: format!("in (0.5, {TAU_MAX}] (as fluid.tau of a run config)"),
            });
        }
        Self::from_fluid(nu_si, cs_si, rho_si, tau)
    }
    /// The fluid and the SI value of one lattice unit of each quantity.
    pub fn report(&self) -> UnitsReport {
        UnitsReport {
            nu_si: self.nu_si,
            cs_si: self.cs_si,
            rho_si: self.rho_si,
            tau: self.tau,
            nu_lattice: self.nu_lattice(),
            dx_m: self.dx,
            dt_s: self.dt,
            velocity_m_per_s: self.velocity(),
            mass_kg: self.mass(),
            force_n: self.force(),
            force_density_n_per_m3: self.force_density(),
            pressure_pa: self.pressure(),
            surface_modulus_n_per_m: self.surface_modulus(),
            bending_modulus_j: self.bending_modulus(),
            energy_j: self.energy(),
        }
    }
    /// Units from an explicit spacing and time step (m, s) and density.
    pub fn from_spacing(dx: f64, dt: f64, rho_si: f64, tau: f64) -> Result<Self> {
        positive("dx", dx)?;
        positive("dt", dt)?;
        positive("rho", rho_si)?;
        if !(tau.is_finite() && tau > 0.5) {
            return Err(TheoryError::Invalid {
                field: "tau",
                value: tau,
                allowed: "a finite number > 0.5".into(),
            });
        }
        let nu_si = (tau - 0.5) / 3.0 * dx * dx / dt;
        Ok(Units {
            nu_si,
            cs_si: CS_LATTICE * dx / dt,
            rho_si,
            tau,
            dx,
            dt,
        })
    }
    /// Lattice kinematic viscosity `(tau - 1/2)/3`.
    pub fn nu_lattice(&self) -> f64 {
        (self.tau - 0.5) / 3.0
    }
    pub fn length(&self) -> f64 {
        self.dx
    }
    pub fn time(&self) -> f64 {
        self.dt
    }
    pub fn velocity(&self) -> f64 {
        self.dx / self.dt
    }
    pub fn mass(&self) -> f64 {
        self.rho_si * self.dx.powi(3)
    }
    pub fn force(&self) -> f64 {
        self.rho_si * self.dx.powi(4) / (self.dt * self.dt)
    }
    pub fn force_density(&self) -> f64 {
        self.rho_si * self.dx / (self.dt * self.dt)
    }
    pub fn pressure(&self) -> f64 {
        self.rho_si * self.dx * self.dx / (self.dt * self.dt)
    }
    pub fn surface_modulus(&self) -> f64 {
        self.rho_si * self.dx.powi(3) / (self.dt * self.dt)
    }
    pub fn bending_modulus(&self) -> f64 {
        self.energy()
    }
    pub fn energy(&self) -> f64 {
        self.rho_si * self.dx.powi(5) / (self.dt * self.dt)
    }
    pub fn kinematic_viscosity(&self) -> f64 {
        self.dx * self.dx / self.dt
    }
    pub fn dynamic_viscosity(&self) -> f64 {
        self.rho_si * self.dx * self.dx / self.dt
    }

    pub fn length_to_si(&self, v: f64) -> f64 {
        v * self.length()
    }
    pub fn time_to_si(&self, v: f64) -> f64 {
        v * self.time()
    }
    pub fn velocity_to_si(&self, v: f64) -> f64 {
        v * self.velocity()
    }
    pub fn force_to_si(&self, v: f64) -> f64 {
        v * self.force()
    }
    pub fn force_density_to_si(&self, v: f64) -> f64 {
        v * self.force_density()
    }
    pub fn pressure_to_si(&self, v: f64) -> f64 {
        v * self.pressure()
    }
    pub fn surface_modulus_to_si(&self, v: f64) -> f64 {
        v * self.surface_modulus()
    }
    pub fn bending_modulus_to_si(&self, v: f64) -> f64 {
        v * self.bending_modulus()
    }
    pub fn energy_to_si(&self, v: f64) -> f64 {
        v * self.energy()
    }

    pub fn length_to_lattice(&self, v: f64) -> f64 {
        v / self.length()
    }
    pub fn time_to_lattice(&self, v: f64) -> f64 {
        v / self.time()
    }
    pub fn velocity_to_lattice(&self, v: f64) -> f64 {
        v / self.velocity()
    }
    pub fn force_to_lattice(&self, v: f64) -> f64 {
        v / self.force()
    }
    pub fn force_density_to_lattice(&self, v: f64) -> f64 {
        v / self.force_density()
    }
    pub fn pressure_to_lattice(&self, v: f64) -> f64 {
        v / self.pressure()
    }
    pub fn surface_modulus_to_lattice(&self, v: f64) -> f64 {
        v / self.surface_modulus()
    }
    pub fn bending_modulus_to_lattice(&self, v: f64) -> f64 {
        v / self.bending_modulus()
    }
    pub fn energy_to_lattice(&self, v: f64) -> f64 {
        v / self.energy()
    }
}

/// The fluid and the SI value of one lattice unit of each quantity ([`Units::report`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct UnitsReport {
    /// Kinematic viscosity (m^2/s).
    pub nu_si: f64,
    /// Speed of sound (m/s).
    pub cs_si: f64,
    /// Density (kg/m^3).
    pub rho_si: f64,
    /// Relaxation time (lattice units).
    pub tau: f64,
    /// Lattice kinematic viscosity.
    pub nu_lattice: f64,
    /// Lattice spacing (m).
    pub dx_m: f64,
    /// Time step (s).
    pub dt_s: f64,
    /// Velocity (m/s).
    pub velocity_m_per_s: f64,
    /// Mass (kg).
    pub mass_kg: f64,
    /// Force (N).
    pub force_n: f64,
    /// Force density (N/m^3).
    pub force_density_n_per_m3: f64,
    /// Pressure (Pa).
    pub pressure_pa: f64,
    /// Surface modulus (N/m).
    pub surface_modulus_n_per_m: f64,
    /// Bending modulus (J).
    pub bending_modulus_j: f64,
    /// Energy (J).
    pub energy_j: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn water_at_tau_one() {
        let u = Units::from_fluid(1e-6, 27.8, 1000.0, 1.0).unwrap();
        // dx = 6 nu / (sqrt(3) c_s), dt = dx / (sqrt(3) c_s).
        let s3c = 3f64.sqrt() * 27.8;
        assert!((u.dx - 6e-6 / s3c).abs() < 1e-20);
        assert!((u.dt - 6e-6 / (s3c * s3c)).abs() < 1e-24);
        assert!((u.dx - 1.2461e-7).abs() < 1e-10, "dx = {}", u.dx);
        assert!((u.dt - 2.588e-9).abs() < 1e-11, "dt = {}", u.dt);
    }

    #[test]
    fn factors_reproduce_the_defining_relations() {
        let u = Units::from_fluid(1.3e-6, 15.0, 1050.0, 0.8).unwrap();
        // Sound speed and viscosity come back from the lattice values.
        assert!((u.velocity_to_si(CS_LATTICE) - 15.0).abs() < 1e-12);
        assert!((u.kinematic_viscosity() * u.nu_lattice() - 1.3e-6).abs() < 1e-20);
        assert!((u.dynamic_viscosity() * u.nu_lattice() - 1050.0 * 1.3e-6).abs() < 1e-15);
        // Dimensional consistency: force = pressure * area = force density * volume,
        // energy = force * length, surface modulus = force / length.
        let f = u.force();
        assert!((u.pressure() * u.dx * u.dx - f).abs() < 1e-12 * f);
        assert!((u.force_density() * u.dx.powi(3) - f).abs() < 1e-12 * f);
        assert!((u.energy() - f * u.dx).abs() < 1e-12 * u.energy());
        assert!((u.surface_modulus() - f / u.dx).abs() < 1e-12 * u.surface_modulus());
        assert!((u.mass() * u.velocity() / u.dt - f).abs() < 1e-12 * f);
        // Round trips.
        for v in [0.0, 1e-5, -3.2] {
            assert!((u.force_to_lattice(u.force_to_si(v)) - v).abs() < 1e-15);
            assert!((u.energy_to_lattice(u.energy_to_si(v)) - v).abs() < 1e-15);
        }
        let w = Units::from_spacing(u.dx, u.dt, 1050.0, 0.8).unwrap();
        assert!((w.nu_si - 1.3e-6).abs() < 1e-18 && (w.cs_si - 15.0).abs() < 1e-12);
    }

    #[test]
    fn checked_ranges_and_report() {
        let u = Units::from_fluid_checked(1e-6, 27.8, 1000.0, 1.0).unwrap();
        assert_eq!(u, Units::from_fluid(1e-6, 27.8, 1000.0, 1.0).unwrap());
        let r = u.report();
        assert_eq!((r.dx_m, r.dt_s, r.tau), (u.dx, u.dt, 1.0));
        assert_eq!(r.force_n, u.force());
        assert_eq!(r.energy_j, r.bending_modulus_j);
        assert!((r.nu_lattice - 1.0 / 6.0).abs() < 1e-16);
        for (nu, cs, rho, tau, field) in [
            (1e-13, 27.8, 1000.0, 1.0, "nu"),
            (1e-6, 1e9, 1000.0, 1.0, "cs"),
            (1e-6, 27.8, 1e7, 1.0, "rho"),
            (1e-6, 27.8, 1000.0, 0.5, "tau"),
            (1e-6, 27.8, 1000.0, 20.5, "tau"),
        ] {
            match Units::from_fluid_checked(nu, cs, rho, tau) {
                Err(TheoryError::Invalid { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{other:?}"),
            }
        }
        assert_eq!(
            Units::from_fluid_checked(1e-6, 27.8, 1000.0, 1e300)
                .unwrap_err()
                .to_string(),
            "invalid tau = 1e300: must be in (0.5, 20] (as fluid.tau of a run config)"
        );
        assert!(Units::from_fluid_checked(1e-6, 27.8, 1000.0, 20.0).is_ok());
    }

    #[test]
    fn bad_inputs_are_named() {
        assert!(matches!(
            Units::from_fluid(1e-6, 27.8, 1000.0, 0.5),
            Err(TheoryError::Invalid { field: "tau", .. })
        ));
        assert!(matches!(
            Units::from_fluid(-1e-6, 27.8, 1000.0, 1.0),
            Err(TheoryError::Invalid { field: "nu", .. })
        ));
        assert!(matches!(
            Units::from_fluid(1e-6, 0.0, 1000.0, 1.0),
            Err(TheoryError::Invalid { field: "cs", .. })
        ));
        assert!(matches!(
            Units::from_fluid(1e-6, 27.8, f64::NAN, 1.0),
            Err(TheoryError::Invalid { field: "rho", .. })
        ));
    }
}
