//! Icosphere construction, area and volume convergence, relaxation, red blood cell.
mod common;
use squeeze_membrane::{frequency_for_faces, icosphere, red_blood_cell, relax_on_sphere};
use std::f64::consts::PI;

#[test]
fn icosphere_counts_radius_and_validity() {
    for n in [1, 2, 3, 5, 8, 13] {
        let r = 2.5;
        let m = icosphere(n, r);
        assert_eq!(m.faces.len(), 20 * n * n);
        assert_eq!(m.vertices.len(), 10 * n * n + 2);
        for p in &m.vertices {
            let d = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            assert!((d - r).abs() < 1e-14 * r);
        }
        let t = m.validate().expect("icosphere is valid");
        assert_eq!(t.euler, 2);
        assert_eq!(t.edges.len(), 30 * n * n);
        assert_eq!(frequency_for_faces(20 * n * n), Some(n));
    }
    assert_eq!(frequency_for_faces(1000), None);
    assert_eq!(frequency_for_faces(0), None);
}

#[test]
fn area_and_volume_converge_at_second_order() {
    let r: f64 = 1.0;
    let (va, aa) = (4.0 / 3.0 * PI * r.powi(3), 4.0 * PI * r * r);
    let ns = [4usize, 8, 16, 32, 64];
    let errs: Vec<(f64, f64)> = ns
        .iter()
        .map(|&n| {
            let m = icosphere(n, r);
            ((va - m.volume()) / va, (aa - m.area()) / aa)
        })
        .collect();
    println!("n   faces   vol rel err  order   area rel err  order");
    for (k, &n) in ns.iter().enumerate() {
        let (ev, ea) = errs[k];
        assert!(ev > 0.0 && ea > 0.0, "inscribed mesh must under-estimate");
        if k == 0 {
            println!("{n:3} {:6}  {ev:.4e}   -      {ea:.4e}    -", 20 * n * n);
        } else {
            let ov = (errs[k - 1].0 / ev).log2();
            let oa = (errs[k - 1].1 / ea).log2();
            println!(
                "{n:3} {:6}  {ev:.4e}  {ov:.3}   {ea:.4e}  {oa:.3}",
                20 * n * n
            );
            assert!((ov - 2.0).abs() < 0.05, "volume order {ov}");
            assert!((oa - 2.0).abs() < 0.05, "area order {oa}");
        }
    }
}

#[test]
fn relaxation_equalises_areas() {
    let r = 8.0;
    let mut m = icosphere(8, r);
    let before = m.quality();
    relax_on_sphere(&mut m, r, 50);
    let after = m.quality();
    println!(
        "area max/min {:.4} -> {:.4}, cv {:.4} -> {:.4}, min angle {:.2} -> {:.2}",
        before.area_ratio,
        after.area_ratio,
        before.area_cv,
        after.area_cv,
        before.min_angle_deg,
        after.min_angle_deg
    );
    // Measured: cv 0.130 -> 0.074 at n = 8 after 50 sweeps.
    assert!(after.area_cv < 0.6 * before.area_cv);
    assert!(after.area_ratio < before.area_ratio);
    m.validate().unwrap();
    for p in &m.vertices {
        let d = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        assert!((d - r).abs() < 1e-12 * r);
    }
}

/// Area and volume of the Evans-Fung surface by Simpson in t with rho = sin t.
fn rbc_continuum(radius: f64) -> (f64, f64) {
    let [c0, c1, c2] = squeeze_membrane::mesh::EVANS_FUNG;
    let m = 20_000;
    let h = 0.5 * PI / m as f64;
    let z = |t: f64| {
        let s2 = t.sin().powi(2);
        0.5 * radius * t.cos() * (c0 + c1 * s2 + c2 * s2 * s2)
    };
    let dz = |t: f64| {
        let (s, c) = (t.sin(), t.cos());
        let s2 = s * s;
        0.5 * radius
            * (-s * (c0 + c1 * s2 + c2 * s2 * s2) + c * (2.0 * c1 * s * c + 4.0 * c2 * s2 * s * c))
    };
    let fa = |t: f64| {
        let r = radius * t.sin();
        let dr = radius * t.cos();
        2.0 * 2.0 * PI * r * (dr * dr + dz(t).powi(2)).sqrt()
    };
    let fv = |t: f64| 2.0 * 2.0 * PI * radius * t.sin() * z(t) * radius * t.cos();
    let simpson = |g: &dyn Fn(f64) -> f64| {
        let mut s = g(0.0) + g(0.5 * PI);
        for i in 1..m {
            s += if i % 2 == 1 { 4.0 } else { 2.0 } * g(i as f64 * h);
        }
        s * h / 3.0
    };
    (simpson(&fa), simpson(&fv))
}

#[test]
fn red_blood_cell_is_valid_and_converges() {
    let r = 3.91;
    let (ac, vc) = rbc_continuum(r);
    let reduced = 6.0 * PI.sqrt() * vc / ac.powf(1.5);
    println!("Evans-Fung R = {r}: area {ac:.4}, volume {vc:.4}, reduced volume {reduced:.4}");
    let mut prev = (f64::INFINITY, f64::INFINITY);
    for n in [4, 8, 16, 32] {
        let m = red_blood_cell(n, r);
        m.validate().expect("rbc mesh is valid");
        let q = m.quality();
        let (ea, ev) = ((q.area - ac).abs() / ac, (q.volume - vc).abs() / vc);
        println!(
            "n {n:2}: area err {ea:.3e}, volume err {ev:.3e}, min angle {:.2} deg",
            q.min_angle_deg
        );
        assert!(ea < prev.0 && ev < prev.1);
        prev = (ea, ev);
    }
    assert!(prev.0 < 2e-3 && prev.1 < 2e-3);
}

#[test]
fn sorting_the_vertices_keeps_the_surface() {
    let mesh = icosphere(8, 3.0);
    let sorted = mesh.sorted_along(2);
    assert_eq!(sorted.vertices.len(), mesh.vertices.len());
    assert_eq!(sorted.faces.len(), mesh.faces.len());
    assert!(sorted.validate().is_ok());
    assert!(sorted.vertices.windows(2).all(|w| w[0][2] <= w[1][2]));
    // Every face is the same triangle (the same corners, in the same turn).
    for (f, g) in mesh.faces.iter().zip(&sorted.faces) {
        let a = f.map(|v| mesh.vertices[v as usize]);
        let b = g.map(|v| sorted.vertices[v as usize]);
        assert_eq!(a, b);
    }
    assert_eq!(sorted.area(), mesh.area());
    assert_eq!(sorted.volume(), mesh.volume());
    // The first half of the vertices is the lower half of the sphere.
    let n = sorted.vertices.len();
    assert!(sorted.vertices[..n / 2].iter().all(|p| p[2] <= 1e-9));
}
