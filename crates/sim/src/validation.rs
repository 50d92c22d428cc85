//! Validation problems of the coupling against exact results (tests run reduced sizes; the
//! documented runs in docs/simulation.md use the `validate` example).

use serde::Serialize;
use squeeze_lattice::{Duct, FluidConfig, GeometryConfig, Lattice};
use squeeze_membrane::StrainLaw;

use crate::config::{BendingKind, ContainerConfig};
use crate::coupled::Coupled;
use crate::SimError;

/// Hasimoto / Sangani-Acrivos correction K(x), x = a/L, for a simple cubic array of spheres.
pub fn hasimoto_k(x: f64) -> f64 {
    1.0 - 2.83727 * x + 4.18879 * x.powi(3) - 27.3594 * x.powi(6) + 181.458 * x.powi(8)
        - 364.123 * x.powi(10)
}

/// Result of [`stokes_drag`].
#[derive(Clone, Debug, Serialize)]
pub struct DragResult {
    pub radius: f64,
    pub box_size: usize,
    pub steps: u64,
    /// Total external force on the capsule.
    pub force: f64,
    /// Measured steady capsule speed.
    pub speed: f64,
    /// Speed predicted by Stokes drag with the periodic correction, a = radius.
    pub predicted: f64,
    /// speed / predicted - 1.
    pub error: f64,
    /// Relative change of the speed over the last tenth of the run.
    pub last_change: f64,
    /// Hydrodynamic radius that would match exactly (same correction).
    pub effective_radius: f64,
    /// (step, capsule speed, mean fluid x velocity over the box) every steps/20.
    pub history: Vec<(u64, f64, f64)>,
}

/// A capsule of radius `r` in a periodic box of side `l`, pulled by a uniform external force on
/// its nodes; the fluid carries the opposite force uniformly, so the total momentum stays zero and
/// the capsule speed is its speed relative to the mean suspension velocity. Steady state:
/// `F (1 - phi) = 6 pi mu a U / K(a / L)` (the interior fluid's share of the counter force, `phi F`,
/// acts on the capsule too).
pub fn stokes_drag(
    r: f64,
    l: usize,
    steps: u64,
    kernel: crate::coupling::Kernel,
) -> Result<DragResult, SimError> {
    let geom = GeometryConfig::plain(l, l, l, Duct::Periodic).resolve()?;
    let mu = 1.0 / 6.0;
    let target_u = 5e-4;
    let k = hasimoto_k(r / l as f64);
    let force = 6.0 * std::f64::consts::PI * mu * r * target_u / k;
    let fluid = FluidConfig {
        body_force: [-force / (l * l * l) as f64, 0.0, 0.0],
        ..FluidConfig::default()
    };
    let mut c = ContainerConfig::with_radius(r);
    c.external_force = [force, 0.0, 0.0];
    c.kernel = kernel;
    c.kappa_s = std::env::var("SQUEEZE_DRAG_KAPPA")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.5);
    c.kappa_alpha = c.kappa_s;
    let mut sim = Coupled::<f64>::new(&geom, &fluid, &c)?;
    let v0 = sim.capsule.membrane.reference_volume();
    let mut tail = Vec::new();
    let mut history = Vec::new();
    for n in 0..steps {
        sim.step()?;
        if (n + 1) % (steps / 20).max(1) == 0 {
            let (_, u) = crate::coupling::fluid_fields(&sim.fluid);
            let mean = u.iter().map(|v| v[0]).sum::<f64>() / u.len() as f64;
            history.push((n + 1, sim.com_velocity()[0], mean));
        }
        if n >= steps - steps / 10 {
            tail.push(sim.com_velocity()[0]);
        }
    }
    let speed = *tail.last().expect("steps > 0");
    let phi = v0 / (l * l * l) as f64;
    let predicted = force * (1.0 - phi) * k / (6.0 * std::f64::consts::PI * mu * r);
    // Solve F (1 - phi) = 6 pi mu a U / K(a/L) for a by bisection.
    let drag = force * (1.0 - phi);
    let (mut lo, mut hi) = (0.5 * r, 2.0 * r);
    for _ in 0..60 {
        let a = 0.5 * (lo + hi);
        let u = drag * hasimoto_k(a / l as f64) / (6.0 * std::f64::consts::PI * mu * a);
        if u > speed {
            lo = a;
        } else {
            hi = a;
        }
    }
    Ok(DragResult {
        radius: r,
        box_size: l,
        steps,
        force,
        speed,
        predicted,
        error: speed / predicted - 1.0,
        last_change: (tail[tail.len() - 1] - tail[0]) / speed,
        effective_radius: 0.5 * (lo + hi),
        history,
    })
}

/// Second moments of the enclosed volume about its centroid: (volume, centroid, tensor).
pub fn volume_moments(x: &[[f64; 3]], faces: &[[u32; 3]]) -> (f64, [f64; 3], [[f64; 3]; 3]) {
    let mut vol = 0.0;
    let mut c = [0.0; 3];
    for f in faces {
        let [a, b, d] = f.map(|i| x[i as usize]);
        let det = a[0] * (b[1] * d[2] - b[2] * d[1]) - a[1] * (b[0] * d[2] - b[2] * d[0])
            + a[2] * (b[0] * d[1] - b[1] * d[0]);
        vol += det / 6.0;
        for k in 0..3 {
            c[k] += det / 24.0 * (a[k] + b[k] + d[k]);
        }
    }
    let c = c.map(|v| v / vol);
    let mut m = [[0.0; 3]; 3];
    for f in faces {
        let [a, b, d] = f.map(|i| {
            let p = x[i as usize];
            [p[0] - c[0], p[1] - c[1], p[2] - c[2]]
        });
        let det = a[0] * (b[1] * d[2] - b[2] * d[1]) - a[1] * (b[0] * d[2] - b[2] * d[0])
            + a[2] * (b[0] * d[1] - b[1] * d[0]);
        let s = [a[0] + b[0] + d[0], a[1] + b[1] + d[1], a[2] + b[2] + d[2]];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += det / 120.0 * (a[i] * a[j] + b[i] * b[j] + d[i] * d[j] + s[i] * s[j]);
            }
        }
    }
    (vol, c, m)
}

/// Taylor deformation `(a - b)/(a + b)` and inclination (radians, from the flow direction x) in
/// the x-z plane, from the equivalent ellipsoid (`a^2 = 5 lambda / V`) of the volume moments.
pub fn taylor_deformation(x: &[[f64; 3]], faces: &[[u32; 3]]) -> (f64, f64) {
    let (v, _, m) = volume_moments(x, faces);
    let (p, q, r) = (m[0][0], m[2][2], m[0][2]);
    let mean = 0.5 * (p + q);
    let rad = (0.25 * (p - q) * (p - q) + r * r).sqrt();
    let a = (5.0 * (mean + rad) / v).sqrt();
    let b = (5.0 * (mean - rad) / v).sqrt();
    let angle = 0.5 * (2.0 * r).atan2(p - q);
    ((a - b) / (a + b), angle)
}

/// Result of [`taylor_shear`].
#[derive(Clone, Debug, Serialize)]
pub struct ShearResult {
    /// Capillary number mu gamma R / G_s (G_s = kappa_s / 3).
    pub ca: f64,
    pub radius: f64,
    pub shear_rate: f64,
    pub reynolds: f64,
    pub c: f64,
    pub steps: u64,
    pub deformation: f64,
    /// Small-deformation theory: 5/4 (2 + 3C)/(1 + 2C) Ca.
    pub predicted: f64,
    pub error: f64,
    pub inclination_deg: f64,
    /// Relative change of D over the last fifth of the run (steady state).
    pub last_change: f64,
    /// Angle (degrees) a membrane node has turned about the y axis over the last fifth: tank-treading.
    pub node_rotation_deg: f64,
    pub volume_drift: f64,
}

/// A capsule in simple shear between moving slit walls (walls `h` apart, shear rate gamma),
/// fluid initialised with the linear profile. Skalak law, C = kappa_alpha/kappa_s = 1, negligible
/// bending.
pub fn taylor_shear(ca: f64, r: f64, steps: u64) -> Result<ShearResult, SimError> {
    let h = (6.0 * r).round() as usize;
    let nx = (5.0 * r).round() as usize;
    let gamma = 1e-3;
    let uw = 0.5 * gamma * h as f64;
    let mut g = GeometryConfig::plain(nx, nx, h, Duct::Slit);
    g.wall_velocity = Some([uw, 0.0, 0.0]);
    let geom = g.resolve()?;
    let mu = 1.0 / 6.0;
    let gs = mu * gamma * r / ca;
    let mut c = ContainerConfig::with_radius(r);
    c.kappa_s = 3.0 * gs;
    c.kappa_alpha = 3.0 * gs;
    c.kappa_b = 1e-4 * gs * r * r;
    c.law = StrainLaw::Skalak;
    c.bending = BendingKind::JulicherReference;
    let fluid = FluidConfig::default();
    let mut sim = Coupled::<f64>::new(&geom, &fluid, &c)?;
    let zc = geom.axis().1;
    init_shear(&mut sim.fluid, gamma, zc);
    let faces = sim.capsule.membrane.faces().to_vec();
    let v0 = sim.capsule.membrane.reference_volume();
    let mark = 0usize;
    let angle_of = |p: [f64; 3], c: [f64; 3]| (p[2] - c[2]).atan2(p[0] - c[0]);
    let mut d_at = 0.0;
    let mut rot = 0.0;
    let mut last_angle = 0.0;
    let tail_start = steps - steps / 5;
    for n in 0..steps {
        sim.step()?;
        if n + 1 == tail_start {
            d_at = taylor_deformation(&sim.capsule.x, &faces).0;
            last_angle = angle_of(sim.capsule.x[mark], sim.com());
        }
        if n + 1 > tail_start {
            let a = angle_of(sim.capsule.x[mark], sim.com());
            let mut d = a - last_angle;
            if d > std::f64::consts::PI {
                d -= 2.0 * std::f64::consts::PI;
            }
            if d < -std::f64::consts::PI {
                d += 2.0 * std::f64::consts::PI;
            }
            rot += d;
            last_angle = a;
        }
    }
    let (d, angle) = taylor_deformation(&sim.capsule.x, &faces);
    let cc = c.kappa_alpha / c.kappa_s;
    let predicted = 1.25 * (2.0 + 3.0 * cc) / (1.0 + 2.0 * cc) * ca;
    Ok(ShearResult {
        ca,
        radius: r,
        shear_rate: gamma,
        reynolds: gamma * r * r / mu,
        c: cc,
        steps,
        deformation: d,
        predicted,
        error: d / predicted - 1.0,
        inclination_deg: angle.to_degrees(),
        last_change: (d - d_at) / d,
        node_rotation_deg: rot.to_degrees(),
        volume_drift: sim.capsule.membrane.volume(&sim.capsule.x) / v0 - 1.0,
    })
}

fn init_shear(l: &mut Lattice<f64>, gamma: f64, zc: f64) {
    l.initialise(|_, _, k| (1.0, [gamma * (k as f64 - zc), 0.0, 0.0]));
}

#[cfg(test)]
mod tests {
    use super::*;
    use squeeze_membrane::icosphere;

    #[test]
    fn volume_moments_of_an_ellipsoid() {
        let m = icosphere(16, 1.0).map_vertices(|p| [3.0 * p[0] + 1.0, 2.0 * p[1], p[2] - 4.0]);
        let (v, c, t) = volume_moments(&m.vertices, &m.faces);
        let ve = 4.0 / 3.0 * std::f64::consts::PI * 6.0;
        assert!((v / ve - 1.0).abs() < 0.01, "{v} vs {ve}");
        assert!((c[0] - 1.0).abs() < 1e-9 && c[1].abs() < 1e-9 && (c[2] + 4.0).abs() < 1e-9);
        for (k, a) in [3.0f64, 2.0, 1.0].iter().enumerate() {
            let e = v * a * a / 5.0;
            assert!(
                (t[k][k] / e - 1.0).abs() < 0.01,
                "axis {k}: {} vs {e}",
                t[k][k]
            );
        }
        // Rotated in the x-z plane by 30 degrees: D = (3-1)/(3+1) = 0.5 and the angle.
        let (s, co) = (30f64.to_radians().sin(), 30f64.to_radians().cos());
        let r = m.map_vertices(|p| [co * p[0] - s * p[2], p[1], s * p[0] + co * p[2]]);
        let (d, ang) = taylor_deformation(&r.vertices, &r.faces);
        assert!((d - 0.5).abs() < 0.005, "{d}");
        assert!(
            (ang.to_degrees() - 30.0).abs() < 0.5,
            "{}",
            ang.to_degrees()
        );
    }

    #[test]
    fn hasimoto_limits() {
        assert_eq!(hasimoto_k(0.0), 1.0);
        assert!((hasimoto_k(0.1) - 0.7204).abs() < 1e-3);
    }
}
