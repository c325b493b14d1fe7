//! The coefficients of a law form: the five θ = (α1, β1, γ1, δ1, α2) of the
//! Harthong stiffness (Eq. 10) with the paper's values as functions of n2
//! (Eq. 11), or the six of the `power-decay` form ([`crate::power_decay`]),
//! one type for both ([`LawCoefficients`]); and the `law.toml` file that
//! carries a fitted set with its form ([`crate::form`]).

use crate::form::LawForm;
use crate::power_decay::PowerDecayCoefficients;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Coefficients of Eq. 10:
/// `S/(K2 R) = α1 e^{β1 h/R} + γ1 e^{−δ1 h/R} + α2 max(0, ρ−ρ0)²/(1−ρ)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HarthongCoefficients {
    pub alpha1: f64,
    pub beta1: f64,
    pub gamma1: f64,
    pub delta1: f64,
    pub alpha2: f64,
}

impl HarthongCoefficients {
    /// The paper's coefficients, Eq. 11:
    /// α1 = 0.97 − 0.58 n2, β1 = 1.75 (1 + n2/2), γ1 = 15/(1 + 3 n2) − 4,
    /// δ1 = 8, α2 = 15 (1 − n2/2).
    pub fn paper(n2: f64) -> Self {
        Self {
            alpha1: 0.97 - 0.58 * n2,
            beta1: 1.75 * (1.0 + n2 / 2.0),
            gamma1: 15.0 / (1.0 + 3.0 * n2) - 4.0,
            delta1: 8.0,
            alpha2: 15.0 * (1.0 - n2 / 2.0),
        }
    }

    /// The coefficients as an array in the order (α1, β1, γ1, δ1, α2).
    pub fn to_array(&self) -> [f64; 5] {
        [
            self.alpha1,
            self.beta1,
            self.gamma1,
            self.delta1,
            self.alpha2,
        ]
    }

    /// Inverse of [`to_array`](Self::to_array).
    pub fn from_array(a: [f64; 5]) -> Self {
        Self {
            alpha1: a[0],
            beta1: a[1],
            gamma1: a[2],
            delta1: a[3],
            alpha2: a[4],
        }
    }

    /// Names in the order of [`to_array`](Self::to_array), as used in files.
    pub const NAMES: [&'static str; 5] = ["alpha1", "beta1", "gamma1", "delta1", "alpha2"];

    /// Check that every coefficient is finite (the form itself accepts any sign).
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in Self::NAMES.iter().zip(self.to_array()) {
            if !v.is_finite() {
                return Err(format!("field `coefficients.{name}` = {v}: must be finite"));
            }
        }
        Ok(())
    }
}

/// The coefficients of one law form: which set a form reads is fixed by
/// [`LawForm::coefficient_names`] (`eq10`, `eq10-neighbourhood`: Eq. 10's
/// five; `power-decay`: its six).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum LawCoefficients {
    /// Eq. 10: `S1 = α1 e^{β1 x} + γ1 e^{−δ1 x}`, `S2` of Eq. 13.
    Eq10(HarthongCoefficients),
    /// `S1 = a x^m e^{bx} + c x`, `S2` of Eq. 13 × `e^{−c2 x}`.
    PowerDecay(PowerDecayCoefficients),
}

impl From<HarthongCoefficients> for LawCoefficients {
    fn from(c: HarthongCoefficients) -> Self {
        LawCoefficients::Eq10(c)
    }
}

impl From<PowerDecayCoefficients> for LawCoefficients {
    fn from(c: PowerDecayCoefficients) -> Self {
        LawCoefficients::PowerDecay(c)
    }
}

impl LawCoefficients {
    /// The names of the coefficients, in the order of [`values`](Self::values).
    pub fn names(&self) -> &'static [&'static str] {
        match self {
            LawCoefficients::Eq10(_) => &HarthongCoefficients::NAMES,
            LawCoefficients::PowerDecay(_) => &PowerDecayCoefficients::NAMES,
        }
    }

    /// The values in the order of [`names`](Self::names).
    pub fn values(&self) -> Vec<f64> {
        match self {
            LawCoefficients::Eq10(c) => c.to_array().to_vec(),
            LawCoefficients::PowerDecay(c) => c.to_array().to_vec(),
        }
    }

    /// `(name, value)` pairs.
    pub fn named(&self) -> Vec<(&'static str, f64)> {
        self.names().iter().copied().zip(self.values()).collect()
    }

    /// Eq. 10's coefficients, if these are they.
    pub fn eq10(&self) -> Option<HarthongCoefficients> {
        match self {
            LawCoefficients::Eq10(c) => Some(*c),
            LawCoefficients::PowerDecay(_) => None,
        }
    }

    /// Each coefficient valid for its form (errors name the field and value).
    pub fn validate(&self) -> Result<(), String> {
        match self {
            LawCoefficients::Eq10(c) => c.validate(),
            LawCoefficients::PowerDecay(c) => c.validate(),
        }
    }

    /// The `[coefficients]` table of a file of `form`, read by that form's
    /// names (an unknown or missing name is an error naming it).
    pub fn from_table(form: LawForm, table: toml::Table) -> Result<Self, String> {
        let value = toml::Value::Table(table);
        let named = |e: toml::de::Error| format!("table `coefficients`: {}", one_line(&e));
        Ok(match form {
            LawForm::Eq10 | LawForm::Eq10Neighbourhood => {
                LawCoefficients::Eq10(value.try_into().map_err(named)?)
            }
            LawForm::PowerDecay => LawCoefficients::PowerDecay(value.try_into().map_err(named)?),
        })
    }
}

/// A `law.toml` file: the law's form, its fitted (or paper) coefficients and
/// their provenance. A file without `form` is `eq10` version 1.
///
/// ```toml
/// form = "eq10"
/// form_version = 1
/// material = "lead"
/// n2 = 0.24
/// source = "densify fit of SC simple/die/hydro FE curves"
/// date = "2026-12-13"
///
/// [coefficients]
/// alpha1 = 0.83
/// beta1 = 1.96
/// gamma1 = 4.5
/// delta1 = 8.0
/// alpha2 = 13.2
/// ```
///
/// A `power-decay` file has `a`, `m`, `b`, `c`, `alpha2`, `c2` in
/// `[coefficients]`, and a fit writes their standard errors in
/// `[std_errors]` (the same names; optional).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawLawFile")]
pub struct LawFile {
    /// The law form ([`crate::form`]): which stiffness and which pair density.
    #[serde(default)]
    pub form: LawForm,
    /// The version of the form, checked against the one this densify knows.
    #[serde(default = "first_version")]
    pub form_version: u32,
    /// Name of the material the coefficients belong to.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<String>,
    /// Hardening exponent of the power-law fit (Eq. 2) of that material.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub n2: Option<f64>,
    /// Where the coefficients come from (fit, paper, ...).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// Date of the data the coefficients were fitted to.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub date: Option<String>,
    /// The coefficients, of the set the form reads.
    pub coefficients: LawCoefficients,
    /// Standard errors of the fitted coefficients, by name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub std_errors: Option<BTreeMap<String, f64>>,
}

/// A `law.toml` as read, before its `[coefficients]` are read by its form.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLawFile {
    #[serde(default)]
    form: LawForm,
    #[serde(default = "first_version")]
    form_version: u32,
    #[serde(default)]
    material: Option<String>,
    #[serde(default)]
    n2: Option<f64>,
    #[serde(default)]
    source: Option<String>,
    #[serde(default)]
    date: Option<String>,
    coefficients: toml::Table,
    #[serde(default)]
    std_errors: Option<BTreeMap<String, f64>>,
}

impl TryFrom<RawLawFile> for LawFile {
    type Error = String;
    fn try_from(raw: RawLawFile) -> Result<Self, String> {
        let coefficients = LawCoefficients::from_table(raw.form, raw.coefficients)?;
        if let Some(errors) = &raw.std_errors {
            for (name, v) in errors {
                if !coefficients.names().contains(&name.as_str()) {
                    return Err(format!(
                        "field `std_errors.{name}`: not a coefficient of form {:?} ({})",
                        raw.form.name(),
                        coefficients.names().join(", ")
                    ));
                }
                if !(v.is_finite() && *v >= 0.0) {
                    return Err(format!(
                        "field `std_errors.{name}` = {v}: must be finite and >= 0"
                    ));
                }
            }
        }
        Ok(LawFile {
            form: raw.form,
            form_version: raw.form_version,
            material: raw.material,
            n2: raw.n2,
            source: raw.source,
            date: raw.date,
            coefficients,
            std_errors: raw.std_errors,
        })
    }
}

/// Errors reading a `law.toml`.
#[derive(Debug, thiserror::Error)]
pub enum LawFileError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
}

impl LawFile {
    /// Read and validate a `law.toml`.
    pub fn read(path: &Path) -> Result<Self, LawFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| LawFileError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let parse = |message: String| LawFileError::Parse {
            path: path.to_path_buf(),
            message,
        };
        let file: LawFile = toml::from_str(&text).map_err(|e| parse(one_line(&e)))?;
        LawForm::parse(file.form.name(), file.form_version).map_err(|e| parse(e.to_string()))?;
        file.coefficients.validate().map_err(parse)?;
        Ok(file)
    }

    /// The file as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a LawFile always serialises")
    }
}

fn first_version() -> u32 {
    1
}

impl Serialize for LawForm {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for LawForm {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        LawForm::from_name(&name).map_err(|e| serde::de::Error::custom(e.to_string()))
    }
}

/// A TOML error on one line: message, then where.
pub(crate) fn one_line(e: &toml::de::Error) -> String {
    let msg = e.message().trim();
    match e.span() {
        Some(span) => format!("{msg} (at byte {})", span.start),
        None => msg.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn paper_coefficients_at_n2_zero() {
        let c = HarthongCoefficients::paper(0.0);
        assert!(close(c.alpha1, 0.97) && close(c.beta1, 1.75) && close(c.gamma1, 11.0));
        assert!(close(c.delta1, 8.0) && close(c.alpha2, 15.0));
    }

    #[test]
    fn paper_coefficients_for_lead() {
        // By hand: 0.97 − 0.1392; 1.75 × 1.12; 15/1.72 − 4; 15 × 0.88.
        let c = HarthongCoefficients::paper(0.24);
        assert!(close(c.alpha1, 0.8308));
        assert!(close(c.beta1, 1.96));
        assert!(close(c.gamma1, 15.0 / 1.72 - 4.0));
        assert!((c.gamma1 - 4.720_930_232_558_14).abs() < 1e-12);
        assert!(close(c.alpha2, 13.2));
    }

    #[test]
    fn paper_coefficients_at_n2_one() {
        let c = HarthongCoefficients::paper(1.0);
        assert!(close(c.alpha1, 0.39) && close(c.beta1, 2.625) && close(c.gamma1, -0.25));
        assert!(close(c.delta1, 8.0) && close(c.alpha2, 7.5));
    }

    #[test]
    fn law_file_round_trips_through_toml_and_json() {
        let f = LawFile {
            form: LawForm::Eq10Neighbourhood,
            form_version: 1,
            material: Some("lead".into()),
            n2: Some(0.24),
            source: Some("paper Eq. 11".into()),
            date: None,
            coefficients: HarthongCoefficients::paper(0.24).into(),
            std_errors: None,
        };
        let back: LawFile = toml::from_str(&f.to_toml()).unwrap();
        assert_eq!(back, f);
        let json = serde_json::to_string(&f.coefficients).unwrap();
        let c: HarthongCoefficients = serde_json::from_str(&json).unwrap();
        assert_eq!(LawCoefficients::Eq10(c), f.coefficients);
    }

    fn power_decay() -> PowerDecayCoefficients {
        PowerDecayCoefficients::from_array([4.2, 0.09, -1.1, 3.0, 11.0, 0.75])
    }

    #[test]
    fn a_power_decay_file_round_trips_with_its_errors() {
        let errors = PowerDecayCoefficients::NAMES
            .iter()
            .map(|n| (n.to_string(), 0.01))
            .collect();
        let f = LawFile {
            form: LawForm::PowerDecay,
            form_version: 1,
            material: Some("lead".into()),
            n2: Some(0.24),
            source: None,
            date: None,
            coefficients: power_decay().into(),
            std_errors: Some(errors),
        };
        let text = f.to_toml();
        assert!(
            text.contains("form = \"power-decay\"") && text.contains("c2 = 0.75"),
            "{text}"
        );
        let back: LawFile = toml::from_str(&text).unwrap();
        assert_eq!(back, f);
    }

    #[test]
    fn an_eq10_file_is_written_as_before_without_errors() {
        let f = LawFile {
            form: LawForm::Eq10,
            form_version: 1,
            material: None,
            n2: None,
            source: None,
            date: None,
            coefficients: HarthongCoefficients::paper(0.24).into(),
            std_errors: None,
        };
        let text = f.to_toml();
        assert!(
            text.starts_with("form = \"eq10\"\nform_version = 1\n"),
            "{text}"
        );
        assert!(text.contains("[coefficients]\nalpha1 = ") && !text.contains("std_errors"));
    }

    #[test]
    fn coefficients_of_another_form_are_refused_naming_file_and_field() {
        // Eq. 10's names under form = "power-decay": `a` is missing.
        let e = read_text(
            "mixed_law.toml",
            &format!("form = \"power-decay\"\n{COEFFICIENTS}"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("mixed_law.toml") && e.contains("coefficients"),
            "{e}"
        );
        assert!(e.contains("alpha1") || e.contains("`a`"), "{e}");
        let e = read_text(
            "bad_m.toml",
            "form = \"power-decay\"\n[coefficients]\na = 4\nm = -2\nb = 0\nc = 1\nalpha2 = 10\nc2 = 0.7\n",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("bad_m.toml") && e.contains("`coefficients.m` = -2"),
            "{e}"
        );
        let e = read_text(
            "bad_errors.toml",
            &format!("{COEFFICIENTS}[std_errors]\nc2 = 0.1\n"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("bad_errors.toml") && e.contains("`std_errors.c2`"),
            "{e}"
        );
    }

    #[test]
    fn law_file_names_a_missing_coefficient() {
        let dir = std::env::temp_dir().join(format!("densify-law-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("bad_law.toml");
        std::fs::write(
            &p,
            "[coefficients]\nalpha1 = 1\nbeta1 = 1\ngamma1 = 1\ndelta1 = 8\n",
        )
        .unwrap();
        let e = LawFile::read(&p).unwrap_err().to_string();
        assert!(e.contains("bad_law.toml") && e.contains("alpha2"), "{e}");
        assert!(!e.contains('\n'), "one line: {e}");
    }

    fn read_text(name: &str, text: &str) -> Result<LawFile, LawFileError> {
        let dir = std::env::temp_dir().join(format!("densify-law-form-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        LawFile::read(&p)
    }

    const COEFFICIENTS: &str =
        "[coefficients]\nalpha1 = 1\nbeta1 = 1\ngamma1 = 1\ndelta1 = 8\nalpha2 = 13\n";

    #[test]
    fn a_law_file_without_form_is_eq10_version_1() {
        let f = read_text("old_law.toml", COEFFICIENTS).unwrap();
        assert_eq!((f.form, f.form_version), (LawForm::Eq10, 1));
    }

    #[test]
    fn a_law_file_of_an_unknown_form_or_version_is_refused_naming_file_field_and_value() {
        let e = read_text(
            "future_law.toml",
            &format!("form = \"eq12\"\n{COEFFICIENTS}"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("future_law.toml") && e.contains("`form` = \"eq12\""),
            "{e}"
        );
        let e = read_text(
            "future_version.toml",
            &format!("form = \"eq10-neighbourhood\"\nform_version = 3\n{COEFFICIENTS}"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("future_version.toml") && e.contains("`form_version` = 3"),
            "{e}"
        );
    }
}
