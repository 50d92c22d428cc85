//! What a coupled run's `trajectory.png` and `shape.png` show, handed to `squeeze_plot::run` to
//! draw: the centre of mass's track with the neck span, and the side view's walls and membrane
//! sections.

use std::io;
use std::path::Path;

use squeeze_lattice::{Duct, Geometry, Neck};
use squeeze_plot::run::{Outline, SideView, TrackPoint};
use squeeze_plot::style::padded_range;

use crate::outputs::{Sample, Shape};
use crate::rules::NeckSpan;

/// x(t) and v(t) of the centre of mass, with the neck entry and exit marked.
/// Written atomically: a failure leaves no partial file.
pub fn trajectory(path: &Path, samples: &[Sample], neck: Option<NeckSpan>) -> io::Result<()> {
    let track: Vec<TrackPoint> = samples
        .iter()
        .map(|s| TrackPoint {
            step: s.step as f64,
            x: s.com[0],
            v: s.vel[0],
        })
        .collect();
    squeeze_plot::run::trajectory(path, &track, neck.map(|n| (n.x_in, n.x_out)))
}

/// Segments of the membrane's cross-section with the plane y = y0, as (x, z) pairs.
pub fn section(x: &[[f64; 3]], faces: &[[u32; 3]], y0: f64) -> Vec<[(f64, f64); 2]> {
    let mut out = Vec::new();
    for f in faces {
        let p = f.map(|i| x[i as usize]);
        let mut pts = Vec::with_capacity(2);
        for (a, b) in [(0, 1), (1, 2), (2, 0)] {
            let (da, db) = (p[a][1] - y0, p[b][1] - y0);
            if (da < 0.0) != (db < 0.0) {
                let t = da / (da - db);
                pts.push((
                    p[a][0] + t * (p[b][0] - p[a][0]),
                    p[a][2] + t * (p[b][2] - p[a][2]),
                ));
            }
        }
        if pts.len() == 2 {
            out.push([pts[0], pts[1]]);
        }
    }
    out
}

/// Side view (x-z plane through the axis): channel walls and the membrane outline at the
/// recorded instants. Written atomically: a failure leaves no partial file.
pub fn shape(path: &Path, geom: &Geometry, faces: &[[u32; 3]], shapes: &[Shape]) -> io::Result<()> {
    squeeze_plot::run::side_view(path, &side_view(geom, faces, shapes))
}

/// Periodic images of the neck drawn at most (a capsule that has travelled far along the
/// periodic channel is shown with the images around it).
const MAX_IMAGES: i64 = 64;

fn side_view(geom: &Geometry, faces: &[[u32; 3]], shapes: &[Shape]) -> SideView {
    let (yc, zc) = geom.axis();
    let half = match geom.duct {
        Duct::Periodic => geom.nz as f64 / 2.0,
        _ => geom.width / 2.0,
    };
    let (xa, xb) = padded_range(
        shapes
            .iter()
            .flat_map(|s| s.x.iter().map(|p| p[0]))
            .chain([0.0, geom.nx as f64]),
    );
    let (za, zb) = (zc - half - 1.0, zc + half + 1.0);
    let mut solid = Vec::new();
    if geom.duct != Duct::Periodic {
        // The outer walls.
        solid.push([(xa, zc + half), (xb, zb)]);
        solid.push([(xa, za), (xb, zc - half)]);
    }
    if let Neck::Finite {
        radius,
        length,
        entry,
    } = geom.neck
    {
        // The neck, repeated for every periodic image in view.
        let nx = geom.nx as f64;
        let k0 = (xa / nx).floor() as i64;
        let k1 = ((xb / nx).ceil() as i64).min(k0.saturating_add(MAX_IMAGES));
        for k in k0..=k1 {
            let x0 = entry as f64 - 0.5 + k as f64 * nx;
            let x1 = x0 + length as f64;
            solid.push([(x0, zc + radius), (x1, zc + half)]);
            solid.push([(x0, zc - half), (x1, zc - radius)]);
        }
    }
    let outlines = shapes
        .iter()
        .map(|s| Outline {
            label: format!("{} (step {})", s.label, s.step),
            segments: section(&s.x, faces, yc),
        })
        .collect();
    SideView {
        x: (xa, xb),
        z: (za, zb),
        solid,
        outlines,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use squeeze_membrane::icosphere;

    #[test]
    fn section_of_a_sphere_is_a_circle() {
        let m = icosphere(8, 5.0).map_vertices(|p| [p[0] + 10.0, p[1] + 7.0, p[2] + 7.0]);
        let segs = section(&m.vertices, &m.faces, 7.3);
        assert!(segs.len() > 20);
        let r = (25.0f64 - 0.09).sqrt();
        for s in &segs {
            for (x, z) in s {
                let d = ((x - 10.0).powi(2) + (z - 7.0).powi(2)).sqrt();
                assert!((d - r).abs() < 0.1, "{d} vs {r}");
            }
        }
    }
}
