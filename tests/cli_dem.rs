//! `densify dem compaction` end to end through the binary: `--material`
//! takes K2 and n2 from the material's power-law fit (Eq. 2) and the S2 cap
//! from its bulk modulus.

mod common;

use common::{densify, stderr};
use std::path::Path;

const COPPER: &str = "calibration/materials/copper_ofhc.toml";

/// The `F_wall_over_K2R2` column of a run's `harthong/curve.csv`.
fn wall_forces(out: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(out.join("harthong/curve.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "F_wall_over_K2R2")
        .unwrap();
    lines
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect()
}

/// A hydrostatic SC-lattice compaction to ρ = 0.9 with `extra` arguments.
fn sc_run(out: &Path, extra: &[&str]) -> (Vec<f64>, String) {
    let dir = out.to_str().unwrap();
    let mut args = vec![
        "dem",
        "compaction",
        "--packing",
        "sc",
        "--rho-max",
        "0.9",
        "--out",
        dir,
    ];
    args.extend_from_slice(extra);
    let o = densify(&args);
    let log = stderr(&o);
    assert!(o.status.success(), "{log}");
    (wall_forces(out), log)
}

#[test]
fn a_material_file_sets_the_power_law_of_the_run() {
    // K2 and n2 as `densify material fit-power` prints them (4 decimals).
    let fit = densify(&["material", "fit-power", COPPER]);
    assert!(fit.status.success());
    let text = String::from_utf8(fit.stdout).unwrap();
    let value = |key: &str| -> String {
        let line = text.lines().find(|l| l.starts_with(key)).unwrap();
        line[key.len()..]
            .split_whitespace()
            .next()
            .unwrap()
            .to_string()
    };
    let (k2, n2) = (value("K2 = "), value("n2 = "));
    let tmp = tempfile::tempdir().unwrap();
    let (material, log) = sc_run(&tmp.path().join("material"), &["--material", COPPER]);
    let (explicit, _) = sc_run(&tmp.path().join("explicit"), &["--k2", &k2, "--n2", &n2]);
    let (lead, _) = sc_run(&tmp.path().join("lead"), &[]);
    // Below the S2 cap, the curve depends on K2 and n2 alone.
    assert!(log.contains("S2 cap used 0 times"), "{log}");
    assert_eq!(material.len(), explicit.len());
    let last = |v: &[f64]| *v.last().unwrap();
    let rel = (last(&material) / last(&explicit) - 1.0).abs();
    assert!(rel < 1e-3, "--material vs --k2 {k2} --n2 {n2}: {rel}");
    // And it is not the default (lead's n2 = 0.24).
    let rel_lead = (last(&material) / last(&lead) - 1.0).abs();
    assert!(rel_lead > 0.02, "copper vs lead defaults: {rel_lead}");
}

#[test]
fn a_material_file_excludes_the_explicit_power_law() {
    for flag in ["--k2", "--n2", "--cap"] {
        let o = densify(&[
            "dem",
            "compaction",
            "--packing",
            "sc",
            "--material",
            COPPER,
            flag,
            "1",
        ]);
        assert_eq!(o.status.code(), Some(2), "{flag}");
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(
            stderr.contains("--material") && stderr.contains(flag),
            "{stderr}"
        );
    }
}
