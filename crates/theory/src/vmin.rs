//! The smallest velocity inside the neck against a parameter ([`vmin_curve`]).

use crate::dynamics::{simulate, Drive, Dynamics, Outcome, SolverOptions, DEFAULT_MASS};
use crate::{Passage, Result};

/// `(x, v_min)` for every `x` of `xs`: the passage `passage_for(x)` driven by `force(x)` in
/// water, inertial with the default mass, integrated to a relative tolerance of 1e-6. `v_min`
/// is 0 where the container is stuck.
///
/// ```
/// use squeeze_theory::vmin::vmin_curve;
/// use squeeze_theory::{Material, NeckGeometry, Passage};
///
/// let passage = |_| Passage::new(NeckGeometry::new(1e-6, 0.4e-6, 1e-6), Material::capsule(1e-5));
/// // F* is 6.9 pN: stuck at 2 pN, passing at 30 pN.
/// let c = vmin_curve(passage, &[2e-12, 30e-12], |f| f).unwrap();
/// assert_eq!(c[0], (2e-12, 0.0));
/// assert!(c[1].1 > 0.0);
/// ```
pub fn vmin_curve(
    passage_for: impl Fn(f64) -> Result<Passage>,
    xs: &[f64],
    force: impl Fn(f64) -> f64,
) -> Result<Vec<(f64, f64)>> {
    let opts = SolverOptions {
        rtol: 1e-6,
        record: false,
        ..Default::default()
    };
    let dynamics = Dynamics::Inertial { mass: DEFAULT_MASS };
    xs.iter()
        .map(|&x| {
            let tr = simulate(&passage_for(x)?, Drive::new(force(x)), dynamics, opts)?;
            let v = if tr.outcome == Outcome::Pass {
                tr.v_min
            } else {
                0.0
            };
            Ok((x, v))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Material, NeckGeometry};

    #[test]
    fn v_min_grows_with_the_force_and_vanishes_below_critical() {
        let p = Passage::new(
            NeckGeometry::new(1e-6, 0.4e-6, 1e-6),
            Material::capsule(1e-5),
        )
        .unwrap();
        let fc = p.max_force().value;
        let forces = [0.5 * fc, 1.5 * fc, 3.0 * fc, 6.0 * fc];
        let c = vmin_curve(|_| Ok(p.clone()), &forces, |f| f).unwrap();
        assert_eq!(c.iter().map(|pt| pt.0).collect::<Vec<_>>(), forces);
        assert_eq!(c[0].1, 0.0);
        for w in c[1..].windows(2) {
            assert!(w[1].1 > w[0].1 && w[0].1 > 0.0, "{c:?}");
        }
        // v_min stays below the free velocity F_m / (6 pi eta R0).
        for &(f, v) in &c {
            let v_free = f / (6.0 * std::f64::consts::PI * 1e-3 * 1e-6);
            assert!(v < v_free, "{f}: {v} >= {v_free}");
        }
    }

    #[test]
    fn errors_of_the_passage_come_through() {
        let bad = |_| Passage::new(NeckGeometry::new(1e-6, 2e-6, 1e-6), Material::capsule(1e-5));
        assert!(vmin_curve(bad, &[1e-12], |f| f).is_err());
        assert!(vmin_curve(bad, &[], |f| f).unwrap().is_empty());
    }
}
