//! End-to-end tests of `densify law` and `densify material` through the binary.

mod common;

use common::{densify, stderr};
use std::process::Output;

fn parse_csv(o: &Output) -> (String, Vec<Vec<f64>>) {
    let text = String::from_utf8(o.stdout.clone()).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_string();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn simple_curve_is_the_closed_form_of_the_papers_law() {
    let o = densify(&[
        "law", "curve", "--path", "simple", "--n2", "0.24", "--points", "11", "--h-max", "0.5",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (header, rows) = parse_csv(&o);
    assert_eq!(header, "h_over_R,rho,F_over_K2R2");
    assert_eq!(rows.len(), 11);
    // α1/β1 (e^{β1 x} − 1) + γ1/δ1 (1 − e^{−δ1 x}) with Eq. 11 at n2 = 0.24.
    let (a1, b1, g1, d1) = (0.8308, 1.96, 15.0 / 1.72 - 4.0, 8.0);
    for r in &rows {
        let exact = a1 / b1 * ((b1 * r[0]).exp() - 1.0) + g1 / d1 * (1.0 - (-d1 * r[0]).exp());
        assert!(
            (r[2] - exact).abs() <= 1e-8 * exact.max(1e-6),
            "{r:?} vs {exact}"
        );
        assert_eq!(r[1], 0.0);
    }
}

#[test]
fn hydro_curve_stops_at_rho_max_and_says_so() {
    let o = densify(&[
        "law",
        "curve",
        "--path",
        "sc-hydro",
        "--n2",
        "0.24",
        "--rho-max",
        "0.95",
    ]);
    assert!(o.status.success());
    let (_, rows) = parse_csv(&o);
    assert!(rows.iter().all(|r| r[1] <= 0.95));
    assert!(stderr(&o).contains("rho_max = 0.95"), "{}", stderr(&o));
}

#[test]
fn storakers_curve_uses_eq_14() {
    let o = densify(&[
        "law",
        "curve",
        "--path",
        "sc-die",
        "--n2",
        "0.24",
        "--law",
        "storakers",
        "--points",
        "3",
        "--h-max",
        "0.2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, rows) = parse_csv(&o);
    // F/(K2R²) = 2^{1−3n/2} 3^{1−n} π c^{2+n} (1/2)^{1−n/2} x^{1+n/2}
    let n: f64 = 0.24;
    let c2 = 1.43 * (-0.97 * n).exp();
    let pre = 2f64.powf(1.0 - 1.5 * n)
        * 3f64.powf(1.0 - n)
        * std::f64::consts::PI
        * c2.powf(1.0 + n / 2.0);
    let expect = pre * 0.5f64.powf(1.0 - n / 2.0) * 0.2f64.powf(1.0 + n / 2.0);
    assert!((rows[2][2] - expect).abs() < 1e-12 * expect);
}

#[test]
fn fitted_coefficients_file_is_used() {
    let dir = tempfile::tempdir().unwrap();
    let law = dir.path().join("law.toml");
    std::fs::write(
        &law,
        "[coefficients]\nalpha1 = 1.0\nbeta1 = 0.0\ngamma1 = 0.0\ndelta1 = 1.0\nalpha2 = 0.0\n",
    )
    .unwrap();
    let o = densify(&[
        "law",
        "curve",
        "--path",
        "sc-die",
        "--n2",
        "0.5",
        "--coeffs",
        law.to_str().unwrap(),
        "--points",
        "5",
        "--h-max",
        "0.4",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, rows) = parse_csv(&o);
    // S/(K2R) = 1 everywhere ⇒ F/(K2R²) = h/R.
    for r in &rows {
        assert!((r[2] - r[0]).abs() < 1e-12, "{r:?}");
    }
}

#[test]
fn bad_inputs_exit_2_with_one_line_naming_the_value() {
    for (args, needle) in [
        (vec!["law", "curve", "--path", "fcc", "--n2", "0.24"], "fcc"),
        (
            vec!["law", "curve", "--path", "sc-die", "--n2", "1.5"],
            "--n2 1.5",
        ),
        (
            vec![
                "law",
                "curve",
                "--path",
                "sc-die",
                "--n2",
                "0.2",
                "--rho-max",
                "1.2",
            ],
            "--rho-max 1.2",
        ),
        (
            vec!["material", "fit-power", "no/such/file.toml"],
            "no/such/file.toml",
        ),
    ] {
        let o = densify(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let err = stderr(&o);
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn malformed_material_field_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path().join("broken.toml");
    std::fs::write(&m, "name = 'x'\n[elastic]\nE = 1e4\nnu = 0.3\n[hardening]\nform = 'ludwik'\nsigma_y = 5.0\nk = 15.5\n").unwrap();
    let o = densify(&["material", "fit-power", m.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("broken.toml") && err.contains("`n`"), "{err}");
}

#[test]
fn lead_power_fit_in_json() {
    let o = densify(&[
        "material",
        "fit-power",
        "calibration/materials/lead.toml",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (k2, n2) = (v["K2"].as_f64().unwrap(), v["n2"].as_f64().unwrap());
    assert!(
        (k2 - 20.5).abs() <= 0.5 && (n2 - 0.24).abs() <= 0.015,
        "{k2} {n2}"
    );
}

/// `--plot` into a folder that does not exist: the folder is made and a PNG
/// written (every command that writes a file creates its folder).
#[test]
fn plot_goes_into_a_new_folder() {
    let d = tempfile::tempdir().unwrap();
    let png = d.path().join("plots/new/simple.png");
    let o = densify(&[
        "law",
        "curve",
        "--path",
        "simple",
        "--n2",
        "0.24",
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..4], &[0x89, b'P', b'N', b'G']);
}
