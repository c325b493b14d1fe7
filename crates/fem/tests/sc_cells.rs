//! The three lead SC unit cells on the default eighth-sphere mesh over the
//! models' whole paths (simple to h/R = 1, die to ρ = 0.95, hydrostatic to
//! ρ = 0.95; release only: about a minute and a half in total): the curves
//! agree while the contacts are independent and part in the paper's order
//! (Harthong et al. 2009, §3.1); no element degenerates and the penetration
//! stays below 1e-3 R.

use densify_fem::output::{interpolate, CurvePoint};
use densify_fem::run::{run, RunOptions};
use densify_fem::unit_cell::UnitCell;
use std::path::Path;

fn curve(model: &str, dir: &Path) -> Vec<CurvePoint> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fem_models")
        .join(model);
    let cell = UnitCell::read(&path, None, None).unwrap();
    let opts = RunOptions {
        out_dir: dir.join(model),
        snapshot_every: 0,
    };
    let r = run(&cell, &opts, &mut |_| {}).unwrap();
    assert!(r.summary.completed, "{model}: {}", r.summary.stop_reason);
    assert!(
        r.summary.max_penetration_over_r < 1e-3,
        "{model}: penetration {}",
        r.summary.max_penetration_over_r
    );
    // The paths run to h/R = 1 (simple) and ρ = 0.95 (die, h/R = 0.898):
    // no element may have degenerated on the way (measured at the end:
    // 0.11 simple, 0.08 die on the coarse mesh; 0.18–0.22 undeformed).
    let end = r.points.last().expect("converged states");
    println!(
        "{model}: h/R = {:.4}, smallest scaled Jacobian {:.3} (undeformed {:.3}), volume change {:+.2e}, max penetration {:.2e} R",
        end.x,
        r.summary.min_scaled_jacobian_end,
        r.summary.min_scaled_jacobian_start,
        end.volume_change,
        r.summary.max_penetration_over_r
    );
    assert!(
        r.summary.min_scaled_jacobian_end > 0.02,
        "{model}: an element degenerated: smallest scaled Jacobian {}",
        r.summary.min_scaled_jacobian_end
    );
    r.points
}

/// First h/R ≥ 0.1 on a 0.01 grid where `a` exceeds `b` by more than 3 %
/// (the contacts start to interact and the cell stiffens).
fn parting(a: &[CurvePoint], b: &[CurvePoint]) -> Option<f64> {
    (10..=60).map(|i| f64::from(i) * 0.01).find(|&x| {
        match (
            interpolate(a, x, |p| p.force_scaled),
            interpolate(b, x, |p| p.force_scaled),
        ) {
            (Some(fa), Some(fb)) => fa / fb - 1.0 > 0.03,
            _ => false,
        }
    })
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "release only (cargo test --release): three full unit-cell runs"
)]
fn sc_curves_agree_early_and_part_in_the_paper_order() {
    let tmp = tempfile::tempdir().unwrap();
    let simple = curve("sc_simple.toml", tmp.path());
    let die = curve("sc_die.toml", tmp.path());
    let hydro = curve("sc_hydro.toml", tmp.path());
    for x in [0.05, 0.1] {
        let f = |c: &[CurvePoint]| interpolate(c, x, |p| p.force_scaled).unwrap();
        for (name, c) in [("die", &die), ("hydro", &hydro)] {
            let d = (f(c) / f(&simple) - 1.0).abs();
            println!("h/R = {x}: {name} vs simple {d:.3}");
            assert!(d < 0.03, "{name} at h/R = {x} differs by {d}");
        }
    }
    let hydro_parts =
        parting(&hydro, &simple).expect("hydrostatic curve parts from simple compression");
    let die_parts = parting(&die, &simple).expect("die curve parts from simple compression");
    println!("parting (> 3 %): hydro at h/R = {hydro_parts:.2}, die at h/R = {die_parts:.2}");
    assert!((0.1..=0.25).contains(&hydro_parts), "{hydro_parts}");
    assert!((0.25..=0.45).contains(&die_parts), "{die_parts}");
}
