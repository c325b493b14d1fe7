//! The BCC hydrostatic cell on the default eighth-sphere mesh (release only,
//! about 30 s): `fem_models/bcc_hydro.toml` run to ρ = 0.95 (paper §4).

use densify_fem::bcc::{self, BccSummary};
use densify_fem::output::{interpolate, read_columns};
use densify_fem::run::{run, RunOptions};
use densify_fem::unit_cell::UnitCell;
use std::path::{Path, PathBuf};

fn model(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fem_models")
        .join(name)
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "release only (cargo test --release): two full unit-cell runs"
)]
fn bcc_cell_follows_simple_compression_early_and_reports_its_contacts() {
    let tmp = tempfile::tempdir().unwrap();
    let cell = UnitCell::read(&model("bcc_hydro.toml"), None, None).unwrap();
    let dir = tmp.path().join("bcc");
    let opts = RunOptions {
        out_dir: dir.clone(),
        snapshot_every: 0,
    };
    let r = run(&cell, &opts, &mut |_| {}).unwrap();
    assert!(r.summary.completed, "{}", r.summary.stop_reason);
    assert_eq!(r.summary.cell, "bcc-hydro");
    assert!(r.summary.max_penetration_over_r < 1e-3);
    let last = r.points.last().unwrap();
    assert!((last.rho - 0.95).abs() < 1e-9, "{}", last.rho);

    // Independent reference 1: while the contacts are independent (h/R ≤ 0.05)
    // the primary contact is a simple compression (the SC simple FE run).
    let simple = UnitCell::read(&model("sc_simple.toml"), None, None).unwrap();
    let s = run(
        &simple,
        &RunOptions {
            out_dir: tmp.path().join("simple"),
            snapshot_every: 0,
        },
        &mut |_| {},
    )
    .unwrap();
    // The contact lies inside the octant, not on a symmetry edge as in the SC
    // cells, so the mesh resolves it differently: pointwise within 8 %, on
    // average within 3 % (measured 1.045, 1.072, 0.972, 0.971, 0.958).
    let xs = [0.02, 0.03, 0.05, 0.07, 0.1];
    let mut mean = 0.0;
    for x in xs {
        let fb = interpolate(&r.points, x, |p| p.force).unwrap();
        let fs = interpolate(&s.points, x, |p| p.force).unwrap();
        println!(
            "h/R = {x}: BCC primary / simple compression = {:.4}",
            fb / fs
        );
        assert!((fb / fs - 1.0).abs() < 0.08, "h/R = {x}: {fb} vs {fs}");
        mean += fb / fs / xs.len() as f64;
    }
    assert!((mean - 1.0).abs() < 0.03, "mean ratio {mean}");

    // The three axis planes carry equal forces up to the mesh (cubic symmetry
    // of the cell): within 10 % of their mean at the last step.
    let f = &last.plane_forces[1..];
    let m = f.iter().sum::<f64>() / 3.0;
    assert!(
        m > 0.0 && f.iter().all(|v| (v / m - 1.0).abs() < 0.1),
        "{f:?}"
    );

    // Paper §4: the FE secondary contact appears before criterion (7) puts it
    // (ρ = π/3 > 1), i.e. within the run.
    let summary = BccSummary::from_rows(&bcc::rows(
        &cell,
        &r.points,
        r.summary.k2 * r.summary.radius.powi(2),
        &densify_fem::run::paper_law(
            &cell,
            &densify_law::fit_power_law(&cell.material, Default::default()).unwrap(),
        ),
    ));
    let onset = summary
        .secondary_onset_fe
        .expect("secondary contact in the FE run");
    assert!(onset.rho < 0.95 && summary.secondary_onset_criterion_rho > 1.0);

    // curve.csv starts with rho and carries the columns; the summary
    // read back from the directory equals bcc.json.
    let header = std::fs::read_to_string(dir.join("curve.csv")).unwrap();
    let header = header.lines().next().unwrap();
    assert!(header.starts_with(
        "rho,lambda,h_over_R,F_primary_over_K2R2,F_secondary_over_K2R2,F_primary_law_over_K2R2"
    ));
    let from_dir = BccSummary::from_run_dir(&dir).unwrap();
    let json: BccSummary =
        serde_json::from_str(&std::fs::read_to_string(dir.join("bcc.json")).unwrap()).unwrap();
    assert_eq!(from_dir.secondary_onset_fe, json.secondary_onset_fe);
    assert_eq!(from_dir.primary.len(), 2);
    for (a, b) in from_dir.primary.iter().zip(&json.primary) {
        assert!((a.fe - b.fe).abs() < 1e-12 * a.fe && (a.law - b.law).abs() < 1e-12 * a.law);
    }

    // The face force column is (4/√3) F_p + 2 F_s of the contact columns.
    let cols = read_columns(
        &dir.join("curve.csv"),
        &[
            "F_primary_over_K2R2",
            "F_secondary_over_K2R2",
            "F_face_over_K2R2",
            "F_secondary_law_over_K2R2",
        ],
    )
    .unwrap();
    for c in &cols {
        assert!((bcc::face_force(c[0], c[1]) - c[2]).abs() < 1e-12 * c[2].max(1e-9));
        // Criterion (7): no secondary force from the law below ρ = π/3.
        assert_eq!(c[3], 0.0);
    }

    println!("{}", serde_json::to_string_pretty(&json).unwrap());
    println!(
        "wall time {:.1} s, {} steps",
        r.summary.wall_time_s, r.summary.steps
    );
}
