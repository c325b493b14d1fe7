//! Time-step convergence of lead's simple-compression curve (release only,
//! coarse mesh): the backward-Euler return mapping is first order along a
//! strain path whose direction turns within an increment (the material
//! under a spreading contact), so `F/(K2R²)` depends on the increment. With
//! fixed increments `Δ(h/R) = 0.01, 0.005, 0.0025` the changes at
//! `h/R = 0.1` and `0.3` must shrink, by about half per halving.

use densify_fem::output::interpolate;
use densify_fem::run::{run, RunOptions};
use densify_fem::unit_cell::UnitCell;
use densify_mesh::models::{committed_mesh, Level, Model};
use std::path::Path;

/// `F/(K2R²)` at `h/R = 0.1` and `0.3` with fixed increments `step`.
fn forces(step: f64, dir: &Path) -> [f64; 2] {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fem_models/sc_simple.toml");
    let mesh = committed_mesh(Model::EighthSphere, Level::Coarse).expect("committed");
    let mut cell = UnitCell::read(&path, None, Some(&mesh)).unwrap();
    cell.x_end = 0.3;
    cell.solver.initial_step = step;
    cell.solver.max_step = step;
    let opts = RunOptions {
        out_dir: dir.join(format!("step-{step}")),
        snapshot_every: 0,
    };
    let r = run(&cell, &opts, &mut |_| {}).unwrap();
    assert!(r.summary.completed, "{}", r.summary.stop_reason);
    [0.1, 0.3].map(|x| interpolate(&r.points, x, |p| p.force_scaled).unwrap())
}

#[test]
#[cfg_attr(debug_assertions, ignore = "release only (cargo test --release)")]
fn simple_compression_converges_with_the_increment() {
    let tmp = tempfile::tempdir().unwrap();
    let f = [0.01, 0.005, 0.0025].map(|s| forces(s, tmp.path()));
    for (k, x) in [0.1, 0.3].into_iter().enumerate() {
        let (d1, d2) = (f[1][k] - f[0][k], f[2][k] - f[1][k]);
        println!(
            "h/R = {x}: F/(K2R^2) {:.4} / {:.4} / {:.4} for steps 0.01 / 0.005 / 0.0025; changes {d1:+.4}, {d2:+.4}",
            f[0][k], f[1][k], f[2][k]
        );
        // Smaller increments stiffen the curve, by less and less.
        assert!(d1 > 0.0 && d2 > 0.0, "h/R = {x}: {d1} {d2}");
        assert!(d2 < 0.8 * d1, "h/R = {x}: {d1} then {d2}");
    }
}
