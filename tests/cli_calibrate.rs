//! End-to-end tests of `densify calibrate`: config errors before any
//! computation, the whole pipeline at the coarsest mesh level, and the drift
//! check against itself, a perturbed expectation and the committed one.

use serde_json::Value;
mod common;

use common::{densify, repo_root as repo, stderr};
use std::path::Path;

fn lead_material() -> String {
    repo()
        .join("calibration/materials/lead.toml")
        .canonicalize()
        .unwrap()
        .display()
        .to_string()
}

/// A config in `dir` with the given body after `name` and `material`.
fn config(dir: &Path, extra: &str) -> String {
    let p = dir.join("cal.toml");
    std::fs::write(
        &p,
        format!(
            "name = \"lead-test\"\nmaterial = \"{}\"\n{extra}",
            lead_material()
        ),
    )
    .unwrap();
    p.display().to_string()
}

/// `--check` with a file that is neither an expected file nor a summary
/// fails before any stage runs and says in one line what it expected.
#[test]
fn a_check_file_of_the_wrong_kind_is_refused_before_any_computation() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cfg = config(dir.path(), "");
    let wrong = dir.path().join("fit.json");
    std::fs::write(&wrong, r#"{"coefficients": {"alpha1": 0.8}}"#).unwrap();
    let o = densify(&[
        "calibrate",
        &cfg,
        "--out",
        out.to_str().unwrap(),
        "--check",
        wrong.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("fit.json")
            && err.contains("--write-expected")
            && err.contains("[coefficients]"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(!out.exists(), "nothing may be computed or written");
}

#[test]
fn bad_configs_fail_before_any_computation_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cases = [
        ("material = \"missing.toml\"\n", "`material`"),
        (
            "cells = [\"sc-die\", \"fcc-hydro\"]\n",
            "`cells[1]` = \"fcc-hydro\"",
        ),
        ("radius = -5.0\n", "`radius` = -5"),
    ];
    for (extra, needle) in cases {
        let cfg = if extra.starts_with("material") {
            let p = dir.path().join("cal.toml");
            std::fs::write(&p, format!("name = \"x\"\n{extra}")).unwrap();
            p.display().to_string()
        } else {
            config(dir.path(), extra)
        };
        let o = densify(&["calibrate", &cfg, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{extra}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{extra}: {}", stderr(&o));
        assert!(!out.exists(), "{extra}: nothing may be computed or written");
    }
}

/// The coarsest calibration, with one DEM seed and a small validation (an
/// MDEM of 4 spheres to ρ 0.75, computed): every output file exists, the
/// validation's DEM/MDEM − 1 is that of its curve files, `--check` passes
/// against its own summary and fails (exit 1, key named) against an
/// expectation with one perturbed coefficient. The FE cells and the MDEM of
/// the second run are reused from the first (input hash); a different build
/// of densify reruns the cells.
#[test]
#[cfg_attr(debug_assertions, ignore = "runs the FE cells: release only")]
fn coarse_lead_calibration_writes_everything_and_checks_drift() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cfg = config(
        dir.path(),
        "mesh_level = \"coarse\"\ncells = [\"sc-simple\", \"sc-die\", \"sc-hydro\"]\n[dem]\nseeds = [1]\n\
         [validation]\nspheres = 4\nseeds = [1]\nrho_max = 0.75\n",
    );
    // In a folder that does not exist yet (the command creates it).
    let expected = dir.path().join("expected/expected.json");
    let o = densify(&[
        "calibrate",
        &cfg,
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--write-expected",
        expected.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for file in [
        "law.toml",
        "summary.json",
        "report.md",
        "report.html",
        "main.png",
        "dem.png",
        "fe_simple.png",
        "fit/fit.json",
        "fit/curves.csv",
        "fe/sc-simple/curve.csv",
        "fe/sc-die/run.json",
        "fe/sc-hydro/inputs.hash",
        "dem/seed_1/fitted/curve.csv",
        "dem/seed_1/paper/curve.csv",
        "dem/seed_1/storakers/curve.csv",
        "validation/seed_1/mdem/curve.csv",
        "validation/seed_1/mdem/start_packing.csv",
        "validation/seed_1/mdem/run.json",
        "validation/seed_1/mdem/inputs.hash",
        "validation/seed_1/fitted/curve.csv",
        "validation/seed_1/paper/curve.csv",
        "validation/seed_1/storakers/curve.csv",
        "validation_rho.png",
        "validation_hav.png",
    ] {
        assert!(out.join(file).is_file(), "missing {file}");
    }
    let law = densify_law_file(&out.join("law.toml"));
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        summary["fit"]["coefficients"]["alpha1"].as_f64().unwrap(),
        law
    );
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains("data:image/png;base64,"),
        "images are embedded"
    );
    // The validation: computed here, each law's DEM/MDEM − 1 at ρ 0.7 that
    // of the two curve files, read independently.
    let v = &summary["validation"];
    assert_eq!(v["mdem"]["by_seed"]["1"]["origin"], "computed", "{v}");
    assert!(v["mdem"]["rho_reached"].as_f64().unwrap() > 0.7499, "{v}");
    let column_at = |file: &Path, rho: f64| -> f64 {
        let text = std::fs::read_to_string(file).unwrap();
        let rows: Vec<(f64, f64)> = text
            .lines()
            .skip(1)
            .map(|l| {
                let f: Vec<f64> = l.split(',').take(2).map(|x| x.parse().unwrap()).collect();
                (f[0], f[1])
            })
            .collect();
        let k = rows.iter().position(|r| r.0 >= rho).unwrap();
        let ((r0, f0), (r1, f1)) = (rows[k - 1], rows[k]);
        f0 + (f1 - f0) * (rho - r0) / (r1 - r0)
    };
    let mdem = column_at(&out.join("validation/seed_1/mdem/curve.csv"), 0.7);
    for law in ["fitted", "paper", "storakers"] {
        let dem = column_at(&out.join(format!("validation/seed_1/{law}/curve.csv")), 0.7);
        let got = v["dem"][law]["at"]["0.7"]["rel_diff"].as_f64().unwrap();
        assert!(
            (got - (dem / mdem - 1.0)).abs() < 1e-9,
            "{law}: {got} against {}",
            dem / mdem - 1.0
        );
        assert!(v["dem"][law].get("valid_to_rho").is_some(), "{law}: {v}");
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains("## Validation against MDEM") && md.contains("Valid to ρ"),
        "{md}"
    );

    // `densify calibrate CFG --out OUT` with more arguments.
    let calibrate = |more: &[&str]| {
        let mut args = vec!["calibrate", &cfg, "--out", out.to_str().unwrap()];
        args.extend_from_slice(more);
        densify(&args)
    };
    let o = calibrate(&["--check", expected.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "self-check: {}{}",
        String::from_utf8_lossy(&o.stdout),
        stderr(&o)
    );
    assert!(stderr(&o).contains("sc-simple: reused"), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("mdem seed 1: seed 1: jammed start"),
        "{}",
        stderr(&o)
    );
    assert!(stderr(&o).contains("; cached, "), "{}", stderr(&o));

    // An earlier run's summary.json is a valid --check file (default
    // tolerances); a summary copied elsewhere so this run cannot overwrite it.
    let earlier = dir.path().join("earlier_summary.json");
    std::fs::copy(out.join("summary.json"), &earlier).unwrap();
    let o = calibrate(&["--quiet", "--check", earlier.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "summary check: {}", stderr(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("keys within tolerance"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );

    // Another build of densify (here: the same binary with one byte
    // appended) reruns the cells instead of reusing the first build's curves.
    let rebuilt = dir.path().join("densify-rebuilt");
    let mut bytes = std::fs::read(env!("CARGO_BIN_EXE_densify")).unwrap();
    bytes.push(0);
    std::fs::write(&rebuilt, bytes).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&rebuilt, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    let o = std::process::Command::new(&rebuilt)
        .args([
            "calibrate",
            &cfg,
            "--out",
            out.to_str().unwrap(),
            "--no-validation",
        ])
        .current_dir(repo())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("sc-simple: ran in"), "{}", stderr(&o));

    let mut e: Value = serde_json::from_str(&std::fs::read_to_string(&expected).unwrap()).unwrap();
    let key = "fit.coefficients.gamma1";
    let v = e["keys"][key]["value"].as_f64().unwrap();
    e["keys"][key]["value"] = (v * 1.5).into();
    let perturbed = dir.path().join("perturbed.json");
    std::fs::write(&perturbed, e.to_string()).unwrap();
    let o = calibrate(&["--quiet", "--check", perturbed.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains(key), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("DRIFT"));
}

fn densify_law_file(path: &Path) -> f64 {
    let text = std::fs::read_to_string(path).unwrap();
    let v: toml::Value = toml::from_str(&text).unwrap();
    v["coefficients"]["alpha1"].as_float().unwrap()
}

/// The CI drift check: the worked lead calibration against the committed
/// expectation `data/expected/lead.json` (tolerances per key in the file).
#[test]
#[cfg_attr(debug_assertions, ignore = "runs the FE cells: release only")]
fn lead_calibration_has_not_drifted() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lead");
    let o = densify(&[
        "calibrate",
        "calibration/lead.toml",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--check",
        "data/expected/lead.json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "drift:\n{}{}",
        String::from_utf8_lossy(&o.stdout),
        stderr(&o)
    );
}
