//! Time-step convergence of lead's simple-compression curve (release only,
//! coarse mesh). The backward-Euler return is first order along a strain
//! path whose direction turns within an increment (the material under a
//! spreading contact): it biases `F/(K2R²)` low in proportion to the
//! increment. Flow continuation (the default; `return_map` docs) removes
//! the leading error.
//!
//! Reference: the step-converged curve, Richardson-extrapolated from
//! backward Euler at fixed increments `Δ(h/R) = 0.005` and `0.0025`
//! (first order: `F* = 2 F(0.0025) − F(0.005)`). Asserted at `h/R = 0.1`
//! and `0.3`: with flow continuation, increments of 0.01 are within 0.5 %
//! of `F*` and within 0.3 % of increments of 0.0025; backward Euler at 0.01
//! is off by more than 1 % at `h/R = 0.1` (the bias the continuation
//! removes, measured 1.7 %).

use densify_fem::output::interpolate;
use densify_fem::run::{run, RunOptions};
use densify_fem::unit_cell::UnitCell;
use densify_mesh::models::{committed_mesh, Level, Model};
use std::path::Path;

/// `F/(K2R²)` at `h/R = 0.1` and `0.3` with fixed increments `step`.
fn forces(step: f64, continuation: bool, dir: &Path) -> [f64; 2] {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fem_models/sc_simple.toml");
    let mesh = committed_mesh(Model::EighthSphere, Level::Coarse).expect("committed");
    let mut cell = UnitCell::read(&path, None, Some(&mesh)).unwrap();
    cell.x_end = 0.3;
    cell.solver.initial_step = step;
    cell.solver.max_step = step;
    cell.solver.flow_continuation = continuation;
    let opts = RunOptions {
        out_dir: dir.join(format!("step-{step}-{continuation}")),
        snapshot_every: 0,
    };
    let r = run(&cell, &opts, &mut |_| {}).unwrap();
    assert!(r.summary.completed, "{}", r.summary.stop_reason);
    [0.1, 0.3].map(|x| interpolate(&r.points, x, |p| p.force_scaled).unwrap())
}

#[test]
#[cfg_attr(debug_assertions, ignore = "release only (cargo test --release)")]
fn flow_continuation_removes_the_increment_bias_of_simple_compression() {
    let tmp = tempfile::tempdir().unwrap();
    let be = [0.01, 0.005, 0.0025].map(|s| forces(s, false, tmp.path()));
    let cont = [0.01, 0.0025].map(|s| forces(s, true, tmp.path()));
    for (k, x) in [0.1, 0.3].into_iter().enumerate() {
        let reference = 2.0 * be[2][k] - be[1][k];
        let rel = |f: f64| f / reference - 1.0;
        println!(
            "h/R = {x}: F/(K2R^2) backward Euler {:.4} / {:.4} / {:.4} (steps 0.01 / 0.005 / 0.0025), \
             extrapolated {reference:.4}; continued {:.4} / {:.4} (steps 0.01 / 0.0025): \
             errors at 0.01 {:+.4} (backward Euler), {:+.4} (continued)",
            be[0][k],
            be[1][k],
            be[2][k],
            cont[0][k],
            cont[1][k],
            rel(be[0][k]),
            rel(cont[0][k])
        );
        assert!(
            rel(cont[0][k]).abs() < 0.005,
            "h/R = {x}: {}",
            rel(cont[0][k])
        );
        assert!((cont[0][k] / cont[1][k] - 1.0).abs() < 0.003, "h/R = {x}");
    }
    let reference = 2.0 * be[2][0] - be[1][0];
    assert!(
        be[0][0] / reference - 1.0 < -0.01,
        "the bias is expected at h/R = 0.1"
    );
}
