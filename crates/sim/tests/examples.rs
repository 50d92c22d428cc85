//! Every bundled run config (duct, quick, the paper's runs) parses and validates.

use squeeze_sim::RunConfig;

#[test]
fn bundled_examples_are_valid() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut files = vec![root.join("duct.toml"), root.join("quick.toml")];
    for dir in [root.join("paper")] {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                files.push(p);
            }
        }
    }
    assert!(files.len() >= 18, "{files:?}");
    for p in &files {
        let text = std::fs::read_to_string(p).unwrap();
        let cfg = RunConfig::from_toml(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        if p.starts_with(root.join("paper")) {
            let c = cfg.container.as_ref().unwrap();
            let g = cfg.validate().unwrap();
            // The paper's grid, or the one with the axis on a node (`_grid53`).
            let n = if p.to_string_lossy().contains("grid53") {
                53
            } else {
                52
            };
            assert_eq!((g.nx, g.ny, g.nz), (208, n, n));
            assert_eq!(c.faces, 1280);
            // Released 25 nodes in front of the neck entry (x = 54 - 1/2), on the axis.
            let a = (n as f64 - 1.0) / 2.0;
            assert_eq!(c.centre(&g), [28.5, a, a]);
            assert_eq!(g.neck_radii(), Some((5.5, 5.5)), "interpolated walls");
        }
    }
}
