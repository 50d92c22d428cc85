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

/// Result of [`inflated_capsule_at_rest`]: volumes of the capsule and how they relax.
#[derive(Clone, Debug, Serialize)]
pub struct InflatedResult {
    /// The reference (unstressed) volume V0.
    pub reference: f64,
    /// The volume the capsule starts from, inflated.
    pub start: f64,
    /// The volume at the end of the run.
    pub end: f64,
    /// The share of the inflation that the compressed interior alone would hold, `(V_c - V0) /
    /// (V_start - V0)`, where `V_c` balances the membrane's `dE/dV` against the interior's
    /// compression `c_s^2 (rho_in - rho_out)` with no fluid crossing the membrane.
    pub held_by_compression: f64,
    /// (step, share of the inflation kept, `(V - V0) / (V_start - V0)`) every steps/20.
    pub history: Vec<(u64, f64)>,
    /// The rate (per step) at which the share kept decays, fitted to `ln` of its samples in
    /// the second half of the run.
    pub leak_rate: f64,
}

/// A capsule at rest in a periodic box of side `l` (fluid of uniform density 1, relaxation time
/// `tau`), its mesh inflated at the start by the linear factor `stretch` about its centroid, so
/// that its membrane is under tension and its volume above the penalty's V0. Two things follow.
/// Within a few hundred steps the interior is compressed until it balances the membrane: a
/// lattice Boltzmann fluid is weakly compressible (pressure `c_s^2 rho`), and the balance
/// `dE/dV = c_s^2 (rho_in - rho_out)`, with `E` the membrane's whole energy along a uniform
/// scaling, `rho_in = V_start / V` and `rho_out = (N - V_start) / (N - V)` (N fluid nodes), gives
/// [`InflatedResult::held_by_compression`]. Then the pressure jump drives fluid through the
/// immersed boundary, whose smoothed forces and interpolated velocities make it permeable, and
/// the capsule relaxes towards V0 at [`InflatedResult::leak_rate`].
pub fn inflated_capsule_at_rest(
    container: &ContainerConfig,
    tau: f64,
    l: usize,
    stretch: f64,
    steps: u64,
) -> Result<InflatedResult, SimError> {
    let geom = GeometryConfig::plain(l, l, l, Duct::Periodic).resolve()?;
    let fluid = FluidConfig {
        tau,
        ..FluidConfig::default()
    };
    let mut sim = Coupled::<f64>::new(&geom, &fluid, container)?;
    let membrane = &sim.capsule.membrane;
    let reference = membrane.reference_volume();
    let (_, centre, _) = volume_moments(&sim.capsule.x, membrane.faces());
    let base = sim.capsule.x.clone();
    let scaled = |s: f64| -> Vec<[f64; 3]> {
        base.iter()
            .map(|p| [0, 1, 2].map(|a| centre[a] + s * (p[a] - centre[a])))
            .collect()
    };
    // The membrane's energy and volume along the uniform scaling.
    let mut work = vec![[0.0; 3]; base.len()];
    let mut at = |s: f64| {
        let e = membrane.forces(&scaled(s), &mut work);
        (e.total, e.mesh_volume)
    };
    let start = at(stretch).1;
    let n = sim.fluid.n_fluid() as f64;
    let cs2 = 1.0 / 3.0;
    // Bisection on the scale between 1 (the reference) and `stretch` (the start): the
    // membrane's pull falls and the compressed interior's push grows as the capsule shrinks.
    let (mut lo, mut hi) = (1.0, stretch);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        let h = 1e-5;
        let ((ea, va), (eb, vb), (_, v)) = (at(mid - h), at(mid + h), at(mid));
        let pull = (eb - ea) / (vb - va);
        if pull > cs2 * (start / v - (n - start) / (n - v)) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let compressed = at(0.5 * (lo + hi)).1;
    sim.capsule.x = scaled(stretch);
    let kept = |v: f64| (v - reference) / (start - reference);
    let mut history = Vec::new();
    let mut end = start;
    for k in 0..steps {
        sim.step()?;
        if (k + 1) % (steps / 20).max(1) == 0 {
            end = sim.capsule.membrane.volume(&sim.capsule.x);
            history.push((k + 1, kept(end)));
        }
    }
    // Least-squares slope of ln(kept) against the step over the second half.
    let late: Vec<(f64, f64)> = history
        .iter()
        .filter(|&&(k, v)| k > steps / 2 && v > 0.0)
        .map(|&(k, v)| (k as f64, v.ln()))
        .collect();
    let m = late.len() as f64;
    let (sx, sy) = late
        .iter()
        .fold((0.0, 0.0), |(a, b), &(x, y)| (a + x, b + y));
    let (mx, my) = (sx / m, sy / m);
    let (sxy, sxx) = late.iter().fold((0.0, 0.0), |(a, b), &(x, y)| {
        (a + (x - mx) * (y - my), b + (x - mx) * (x - mx))
    });
    Ok(InflatedResult {
        reference,
        start,
        end,
        held_by_compression: kept(compressed),
        history,
        leak_rate: -sxy / sxx,
    })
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
