//! Barrier heights over a grid of neck radii and lengths ([`barrier_table`]).

use crate::params::{check_length, ModelParams};
use crate::Result;
use serde::Serialize;

/// The barrier of one neck.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BarrierRow {
    /// d/R0.
    pub ratio: f64,
    /// Neck length (m); `None` for an infinite neck.
    pub l: Option<f64>,
    /// Barrier `max E - E_I` (J).
    pub barrier: f64,
    /// Where the barrier lies (m).
    pub x_barrier: f64,
    /// Stage of the barrier.
    pub stage: &'static str,
    /// Steepest rise `max dE/dx` (N).
    pub max_slope: f64,
}

/// The barrier and the steepest rise of the container and material of `m` for every neck length
/// of `lengths` (outer loop) and d/R0 of `ratios` (inner loop). Every length is checked
/// ([`check_length`], field `lengths`) before the first passage is built.
///
/// ```
/// use squeeze_theory::barrier::barrier_table;
/// use squeeze_theory::params::ModelParams;
///
/// let rows = barrier_table(&ModelParams::default(), &[0.3, 0.6], &[1e-6, f64::INFINITY]).unwrap();
/// assert_eq!(rows.len(), 4);
/// // A wider neck costs less.
/// assert!(rows[0].barrier > rows[1].barrier);
/// assert_eq!(rows[2].l, None);
/// ```
pub fn barrier_table(m: &ModelParams, ratios: &[f64], lengths: &[f64]) -> Result<Vec<BarrierRow>> {
    for &l in lengths {
        check_length("lengths", l, m.r0)?;
    }
    let mut out = Vec::with_capacity(ratios.len() * lengths.len());
    for &l in lengths {
        for &r in ratios {
            let p = m.passage_at(r, l)?;
            let b = p.barrier();
            out.push(BarrierRow {
                ratio: r,
                l: l.is_finite().then_some(l),
                barrier: b.value,
                x_barrier: b.x,
                stage: b.stage.label(),
                max_slope: p.max_force().value,
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ModelKind;
    use crate::TheoryError;

    #[test]
    fn rows_follow_the_passages() {
        let m = ModelParams {
            model: ModelKind::Vesicle,
            ..Default::default()
        };
        let ratios = [0.2, 0.4, 0.8];
        let lengths = [0.0, 1e-6, f64::INFINITY];
        let rows = barrier_table(&m, &ratios, &lengths).unwrap();
        assert_eq!(rows.len(), 9);
        for (i, r) in rows.iter().enumerate() {
            let (l, ratio) = (lengths[i / 3], ratios[i % 3]);
            assert_eq!(r.ratio, ratio);
            assert_eq!(r.l, l.is_finite().then_some(l));
            let p = m.passage_at(ratio, l).unwrap();
            assert_eq!(r.barrier, p.barrier().value);
            assert_eq!(r.max_slope, p.max_force().value);
            assert!(r.barrier > 0.0);
        }
    }

    #[test]
    fn an_infinite_capsule_neck_costs_the_spherocylinder() {
        let rows = barrier_table(&ModelParams::default(), &[0.3], &[f64::INFINITY]).unwrap();
        let p = ModelParams::default()
            .passage_at(0.3, f64::INFINITY)
            .unwrap();
        let sc = p.spherocylinder_barrier();
        assert!((rows[0].barrier - sc).abs() < 1e-12 * sc);
        assert_eq!((rows[0].l, rows[0].stage), (None, "II"));
    }

    #[test]
    fn a_bad_length_is_refused_first() {
        let e = barrier_table(&ModelParams::default(), &[0.4], &[1e-6, -1.0]).unwrap_err();
        assert!(matches!(
            e,
            TheoryError::Invalid {
                field: "lengths",
                ..
            }
        ));
        assert!(barrier_table(&ModelParams::default(), &[], &[])
            .unwrap()
            .is_empty());
    }
}
