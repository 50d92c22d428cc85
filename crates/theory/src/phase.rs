//! Pass/stuck phase boundaries over d/R0: the critical force ([`force_boundary`]) and the
//! critical modulus ([`modulus_boundary`]).

use crate::dynamics::{critical_force_fast, critical_modulus, critical_ratio, Drive, Dynamics};
use crate::grid::Grid;
use crate::params::ModelParams;
use crate::Result;

/// The boundary in the (d/R0, F_m) plane: points (d/R0, F* in N), sorted by d/R0, for the
/// container, neck length, material and viscosity of `m`.
///
/// Root searches for the critical d/R0 at `ratios.n` forces in geometric sequence between
/// F*(`ratios.to`) and F*(`ratios.from`) (a force whose critical d/R0 lies outside the range is
/// skipped), plus F* at every d/R0 of `ratios`: F*(d/R0) need not be monotone (the stage that
/// sets the steepest rise changes).
///
/// ```
/// use squeeze_theory::grid::Grid;
/// use squeeze_theory::params::ModelParams;
/// use squeeze_theory::phase::force_boundary;
/// use squeeze_theory::Dynamics;
///
/// let pts = force_boundary(&ModelParams::default(), Grid::new(0.3, 0.7, 3), Dynamics::Overdamped)
///     .unwrap();
/// assert!(pts.len() >= 3 && pts.len() <= 6);
/// assert!(pts.windows(2).all(|w| w[0].0 <= w[1].0));
/// ```
pub fn force_boundary(
    m: &ModelParams,
    ratios: Grid,
    dynamics: Dynamics,
) -> Result<Vec<(f64, f64)>> {
    let material = m.material();
    let fc =
        |r: f64| -> Result<f64> { critical_force_fast(&m.passage_at(r, m.l)?, m.eta, dynamics) };
    let (f_hi, f_lo) = (fc(ratios.from)?, fc(ratios.to)?);
    let n = ratios.n;
    let mut pts = Vec::new();
    for i in 0..n {
        let f = f_lo * (f_hi / f_lo).powf(i as f64 / (n - 1) as f64);
        // Nudge the ends inside so the bracket holds.
        let f = f.clamp(f_lo * (1.0 + 1e-9), f_hi * (1.0 - 1e-9));
        let drive = Drive {
            force: f,
            eta: m.eta,
        };
        if let Some(r) =
            critical_ratio(m.r0, m.l, material, drive, dynamics, ratios.from, ratios.to)?
        {
            pts.push((r, f));
        }
    }
    for r in ratios.values() {
        pts.push((r, fc(r)?));
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(pts)
}

/// The boundary in the (d/R0, modulus) plane at driving force `force` (N): points (d/R0,
/// critical kappa_A in J/m^2 or kappa_B in J), one root search at each d/R0 of `ratios`. Above
/// the critical modulus the container is stuck.
pub fn modulus_boundary(
    m: &ModelParams,
    ratios: Grid,
    force: f64,
    dynamics: Dynamics,
) -> Result<Vec<(f64, f64)>> {
    let material = m.material();
    let drive = Drive { force, eta: m.eta };
    ratios
        .values()
        .into_iter()
        .map(|r| {
            let geom = crate::NeckGeometry::new(m.r0, r * m.r0, m.l);
            Ok((r, critical_modulus(geom, material, drive, dynamics)?))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ModelKind;

    #[test]
    fn force_boundary_contains_the_critical_force_at_each_ratio() {
        let m = ModelParams::default();
        let g = Grid::new(0.3, 0.7, 5);
        let pts = force_boundary(&m, g, Dynamics::Overdamped).unwrap();
        for r in g.values() {
            let f = m.passage_at(r, m.l).unwrap().max_force().value;
            assert!(pts.contains(&(r, f)), "({r}, {f}) missing from {pts:?}");
        }
        // Every point found by a root search lies on the curve F*(d/R0) = F_m.
        for &(r, f) in &pts {
            let fc = m.passage_at(r, m.l).unwrap().max_force().value;
            assert!((fc - f).abs() < 1e-6 * f, "({r}, {f}): F* = {fc}");
        }
        // Narrower necks need more force: the ends of the range bound the forces.
        let f_hi = m.passage_at(0.3, m.l).unwrap().max_force().value;
        let f_lo = m.passage_at(0.7, m.l).unwrap().max_force().value;
        assert!(pts.iter().all(|&(_, f)| f >= f_lo && f <= f_hi));
    }

    #[test]
    fn modulus_boundary_scales_the_modulus_to_the_force() {
        // Overdamped, F* is proportional to the modulus: the critical modulus at d/R0 is
        // modulus * F_m / F*(d/R0).
        let m = ModelParams {
            model: ModelKind::Vesicle,
            ..Default::default()
        };
        let f = 10e-12;
        let pts = modulus_boundary(&m, Grid::new(0.3, 0.7, 3), f, Dynamics::Overdamped).unwrap();
        assert_eq!(pts.len(), 3);
        for (r, k) in pts {
            let fc = m.passage_at(r, m.l).unwrap().max_force().value;
            let want = m.kappa_b * f / fc;
            assert!((k - want).abs() < 1e-9 * want, "d/R0 = {r}: {k} vs {want}");
        }
    }
}
