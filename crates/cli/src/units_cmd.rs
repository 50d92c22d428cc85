//! `squeeze units`: lattice-to-SI unit conversion ([`squeeze_theory::Units`]).

use crate::num::Sig;
use crate::theory_output::{finite, flag_error, print_json};
use anyhow::Result;
use clap::Args;
use squeeze_theory::quantity::{density, kinematic_viscosity, speed};
use squeeze_theory::Units;

#[derive(Args)]
pub struct UnitsArgs {
    /// Kinematic viscosity (m^2/s).
    #[arg(long, value_parser = kinematic_viscosity, allow_hyphen_values = true)]
    nu: f64,
    /// Speed of sound (m/s).
    #[arg(long, value_parser = speed, allow_hyphen_values = true)]
    cs: f64,
    /// Density (kg/m^3).
    #[arg(long, value_parser = density, default_value = "1000", allow_hyphen_values = true)]
    rho: f64,
    /// Relaxation time (lattice units, > 0.5).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    tau: f64,
    #[arg(long)]
    json: bool,
}

pub fn units(a: UnitsArgs) -> Result<()> {
    let u = Units::from_fluid_checked(a.nu, a.cs, a.rho, a.tau).map_err(flag_error)?;
    let r = u.report();
    finite(
        &[
            ("nu_lattice", r.nu_lattice),
            ("dx", r.dx_m),
            ("dt", r.dt_s),
            ("velocity", r.velocity_m_per_s),
            ("mass", r.mass_kg),
            ("force", r.force_n),
            ("force density", r.force_density_n_per_m3),
            ("pressure", r.pressure_pa),
            ("surface modulus", r.surface_modulus_n_per_m),
            ("bending modulus", r.bending_modulus_j),
            ("energy", r.energy_j),
        ],
        "--nu, --cs, --rho and --tau",
    )?;
    if a.json {
        return print_json(&r);
    }
    outln!(
        "fluid: nu = {} m^2/s, c_s = {} m/s, rho = {} kg/m^3, tau = {} (nu_lattice = {})",
        Sig(r.nu_si),
        Sig(r.cs_si),
        Sig(r.rho_si),
        Sig(r.tau),
        Sig(r.nu_lattice)
    );
    outln!("one lattice unit of ... is, in SI:");
    outln!("  length (dx)        {} m", Sig(r.dx_m));
    outln!("  time (dt)          {} s", Sig(r.dt_s));
    outln!("  velocity           {} m/s", Sig(r.velocity_m_per_s));
    outln!("  mass               {} kg", Sig(r.mass_kg));
    outln!("  force              {} N", Sig(r.force_n));
    outln!(
        "  force density      {} N/m^3",
        Sig(r.force_density_n_per_m3)
    );
    outln!("  pressure           {} Pa", Sig(r.pressure_pa));
    outln!(
        "  surface modulus    {} N/m",
        Sig(r.surface_modulus_n_per_m)
    );
    outln!("  bending modulus    {} J", Sig(r.bending_modulus_j));
    outln!("  energy             {} J", Sig(r.energy_j));
    Ok(())
}
