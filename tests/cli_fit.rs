//! End-to-end tests of `densify fit` through the binary, on FE-like run
//! directories made from the law itself (curve.csv + run.json).

use densify_law::{
    integrate_path, CellPath, Harthong, HarthongCoefficients, PowerDecayCoefficients, StiffnessCap,
};
use std::path::{Path, PathBuf};
mod common;

use common::densify;

/// A run directory of `cell` with the paper's law at `n2`, 30 points up to
/// ρ = 0.97 (h/R = 0.6 for simple compression).
fn write_run(dir: &Path, cell: CellPath, n2: f64, k2: f64) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let x_max = cell.x_at_rho(0.97).unwrap_or(0.6);
    let xs: Vec<f64> = (0..=30).map(|i| x_max * i as f64 / 30.0).collect();
    let law = Harthong::new(HarthongCoefficients::paper(n2), StiffnessCap::None);
    let curve = integrate_path(&law, cell, &xs, 0.999).unwrap();
    let mut csv = String::from("h_over_R,rho,F_N,F_over_K2R2,newton_iterations\n");
    for p in &curve.points {
        csv.push_str(&format!(
            "{},{},{},{},4\n",
            p.x,
            p.rho,
            p.force * k2 * 25.0,
            p.force
        ));
    }
    std::fs::write(dir.join("curve.csv"), csv).unwrap();
    let run = format!(
        r#"{{"cell": "{}", "material": "power", "K2": {k2}, "n2": {n2}, "radius": 5.0, "mesh": "test", "stop_reason": "h_max"}}"#,
        cell.name()
    );
    std::fs::write(dir.join("run.json"), run).unwrap();
    dir.join("curve.csv")
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

const CELLS: [CellPath; 3] = [CellPath::Simple, CellPath::ScDie, CellPath::ScHydro];

#[test]
fn fit_recovers_the_papers_coefficients_and_writes_its_files() {
    let tmp = tempfile::tempdir().unwrap();
    let curves: Vec<String> = CELLS
        .iter()
        .map(|&c| {
            write_run(&tmp.path().join(c.name()), c, 0.24, 20.5)
                .display()
                .to_string()
        })
        .collect();
    let out = tmp.path().join("out");
    let mut args = vec!["fit"];
    args.extend(curves.iter().map(String::as_str));
    args.extend(["--out", out.to_str().unwrap()]);
    let o = densify(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fit = json(&out.join("fit.json"));
    let paper = HarthongCoefficients::paper(0.24).to_array();
    for (name, want) in HarthongCoefficients::NAMES.iter().zip(paper) {
        let got = fit["coefficients"][name].as_f64().unwrap();
        assert!(
            (got - want).abs() < 1e-6 * want.abs(),
            "{name}: {got} vs {want}"
        );
        assert!(fit["std_errors"][name].is_f64(), "{name}");
    }
    for case in ["simple", "die", "hydro"] {
        assert!(fit["rms_rel"][case].as_f64().unwrap() < 1e-6, "{case}");
        assert!(fit["max_rel"][case].as_f64().unwrap() < 1e-6, "{case}");
    }
    for file in ["law.toml", "curves.csv", "fit.png"] {
        assert!(out.join(file).exists(), "{file}");
    }
}

#[test]
fn a_nan_is_an_input_error_naming_file_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    let p = write_run(&tmp.path().join("die"), CellPath::ScDie, 0.24, 20.5);
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replacen(",4\n", ",4\n0.5,0.6,NaN,NaN,4\n", 1);
    std::fs::write(&p, text).unwrap();
    let o = densify(&[
        "fit",
        p.to_str().unwrap(),
        "--out",
        tmp.path().join("o").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("curve.csv:") && err.contains("F_over_K2R2"),
        "{err}"
    );
}

#[test]
fn family_fits_each_n2_and_the_forms_and_compares_scales() {
    let tmp = tempfile::tempdir().unwrap();
    let runs = tmp.path().join("runs");
    for n2 in [0.0, 0.5, 1.0] {
        for c in CELLS {
            write_run(&runs.join(format!("n2_{n2}/{}", c.name())), c, n2, 20.5);
        }
    }
    write_run(&runs.join("k2_100/hydro"), CellPath::ScHydro, 0.5, 100.0);
    let out = tmp.path().join("family");
    let o = densify(&[
        "fit",
        "family",
        "--runs",
        runs.to_str().unwrap(),
        "--n2",
        "0,0.5,1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fit = json(&out.join("fit.json"));
    assert_eq!(fit["table"].as_array().unwrap().len(), 3);
    let e = fit["forms"]["constants"]["e"].as_f64().unwrap();
    assert!((e - 15.0).abs() < 1e-4, "e = {e}");
    assert_eq!(fit["scale"].as_array().unwrap().len(), 1);
    assert!(out.join("family.csv").exists() && out.join("n2_0.5/law.toml").exists());
    // The power-decay form at every n2, its forms in n2 and its laws.
    let pd = &fit["power_decay"];
    assert_eq!(pd["table"].as_array().unwrap().len(), 3);
    for row in pd["table"].as_array().unwrap() {
        for name in PowerDecayCoefficients::NAMES {
            assert!(row["fitted"][name].as_f64().unwrap().is_finite(), "{name}");
            assert!(
                row["joint_forms"][name].as_f64().unwrap().is_finite(),
                "{name}"
            );
        }
        for case in ["simple", "die", "hydro"] {
            assert!(
                row["rms_rel"][case].as_f64().unwrap() < 0.1,
                "{case}: {row}"
            );
            assert!(row["joint_rms_rel"][case].is_f64() && row["eq10_rms_rel"][case].is_f64());
        }
    }
    let forms = pd["joint"]["forms"]["forms"].as_array().unwrap();
    assert_eq!(forms.len(), 6);
    assert!(forms
        .iter()
        .all(|f| f["constants"].as_array().unwrap()[0].is_f64()));
    let csv = std::fs::read_to_string(out.join("family.csv")).unwrap();
    assert_eq!(
        csv.lines().filter(|l| l.ends_with(",power-decay")).count(),
        3 * 6
    );
    assert!(out.join("coef_power-decay_c2.png").exists());
    for law in ["law_power-decay.toml", "law_power-decay_forms.toml"] {
        let file = out.join("n2_0.5").join(law);
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.contains("form = \"power-decay\""), "{text}");
        let o = densify(&[
            "law",
            "curve",
            "--path",
            "sc-die",
            "--n2",
            "0.5",
            "--coeffs",
            file.to_str().unwrap(),
        ]);
        assert!(
            o.status.success(),
            "{law}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let curve = String::from_utf8_lossy(&o.stdout);
        let last: f64 = curve
            .lines()
            .last()
            .unwrap()
            .split(',')
            .nth(2)
            .unwrap()
            .parse()
            .unwrap();
        assert!(last.is_finite() && last > 0.0, "{law}: {curve}");
    }

    let o = densify(&[
        "fit",
        "family",
        "--runs",
        runs.to_str().unwrap(),
        "--n2",
        "0.3",
    ]);
    assert_eq!(o.status.code(), Some(2));
}
