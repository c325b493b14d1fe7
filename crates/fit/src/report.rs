//! The outputs of a calibration: `fit.json` (numbers), `law.toml` (the fitted
//! coefficients with their provenance, via [`LawFile`]) and `curves.csv`
//! (FE, fitted law, paper law Eq. 11, Storåkers Eq. 14 at every FE point).
//!
//! `fit.json` keys: `material`, `n2`, `coefficients` {alpha1, beta1, gamma1,
//! delta1, alpha2}, `std_errors` (same keys, `null` when held or singular),
//! `correlation` {`names`, `matrix`}, `gamma1_delta1_correlation`, `rms_rel`
//! and `max_rel` {simple, die, hydro} (present cases), `paper_law` {`rms_rel`,
//! `max_rel`: the same errors of Eq. 10 with Eq. 11 at n2, on the same
//! points}, `rms_rel_by_bin` {case: {`0-0.2`, `0.2-0.4`, …: fitted RMS in
//! that h/R bin}}, `cases` (per-case details, with `bins`: both laws' errors
//! per bin), `paper_coefficients`, `iterations`, `residual_evaluations`,
//! `jacobian_evaluations`, `cost`, `residual_variance`, `condition_number`,
//! `termination`, `points`, `starts`, `warnings`, `settings`, `method`, and
//! `delta1_held`: the same document for the fit with δ1 held at 8 (absent
//! when δ1 was held in the main fit).
//!
//! `curves.csv` header: `h_over_R,case,rho,fe,fitted,paper,storakers`, one row
//! per FE point; the law columns are empty where ρ > rho_max.

use crate::calibrate::{Calibration, CaseStats, FitSettings, StartReport};
use crate::curves::FeCurve;
use crate::family::{Family, FormFit, Reference, ScaleComparison};
use crate::model::{s2_integral, scaled_force};
use crate::power_decay_family::{FittedForm, JointForms};
use densify_law::{HarthongCoefficients, LawFile, LawForm, PowerDecayCoefficients, Storakers};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// How the fit works, recorded in `fit.json`.
const METHOD: &str = "residual r = w_c (F - F_FE)/max(|F_FE|, floor_fraction * max_case |F_FE|), \
w_c = 1/sqrt(n_c); parameters (alpha1, ln beta1, gamma1, ln delta1, alpha2); analytic Jacobian \
(closed-form path integrals of dS/dtheta, S2 integral by adaptive Simpson); Nelder-Mead \
multi-start then Levenberg-Marquardt (argmin); std errors from s^2 (J^T J)^-1";

/// Coefficient-keyed numbers (or `null`s) in `fit.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Keyed<T> {
    pub alpha1: T,
    pub beta1: T,
    pub gamma1: T,
    pub delta1: T,
    pub alpha2: T,
}

impl<T: Copy> Keyed<T> {
    fn from_array(a: [T; 5]) -> Self {
        Self {
            alpha1: a[0],
            beta1: a[1],
            gamma1: a[2],
            delta1: a[3],
            alpha2: a[4],
        }
    }
}

/// The correlation matrix with its row/column names.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Correlation {
    pub names: [&'static str; 5],
    pub matrix: [[Option<f64>; 5]; 5],
}

/// Per-case errors of the paper's law in `fit.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PaperLawJson {
    pub rms_rel: BTreeMap<&'static str, f64>,
    pub max_rel: BTreeMap<&'static str, f64>,
}

/// The content of `fit.json` (module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitJson<'a> {
    pub material: Option<String>,
    pub n2: f64,
    pub coefficients: HarthongCoefficients,
    pub std_errors: Keyed<Option<f64>>,
    pub correlation: Correlation,
    pub gamma1_delta1_correlation: Option<f64>,
    pub rms_rel: BTreeMap<&'static str, f64>,
    pub max_rel: BTreeMap<&'static str, f64>,
    pub paper_law: PaperLawJson,
    pub rms_rel_by_bin: BTreeMap<&'static str, BTreeMap<String, f64>>,
    pub paper_coefficients: HarthongCoefficients,
    /// Which coefficients were fitted (false = held at the start value).
    pub free: Keyed<bool>,
    pub cases: &'a [CaseStats],
    pub iterations: u64,
    pub residual_evaluations: u64,
    pub jacobian_evaluations: u64,
    pub cost: f64,
    pub residual_variance: f64,
    pub condition_number: Option<f64>,
    pub termination: &'a str,
    pub points: usize,
    pub starts: &'a [StartReport],
    pub warnings: &'a [String],
    pub settings: &'a FitSettings,
    pub method: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub delta1_held: Option<Box<FitJson<'a>>>,
}

impl<'a> FitJson<'a> {
    /// The JSON content for `cal`, with the material name of the curves.
    pub fn new(cal: &'a Calibration, material: Option<String>) -> Self {
        let per_case =
            |f: fn(&CaseStats) -> f64| cal.cases.iter().map(|c| (c.case.name(), f(c))).collect();
        Self {
            n2: cal.n2,
            coefficients: cal.coefficients,
            std_errors: Keyed::from_array(cal.std_errors),
            correlation: Correlation {
                names: HarthongCoefficients::NAMES,
                matrix: cal.correlation,
            },
            gamma1_delta1_correlation: cal.gamma1_delta1_correlation(),
            rms_rel: per_case(|c| c.rms_rel),
            max_rel: per_case(|c| c.max_rel),
            paper_law: PaperLawJson {
                rms_rel: per_case(|c| c.paper_rms_rel),
                max_rel: per_case(|c| c.paper_max_rel),
            },
            rms_rel_by_bin: cal
                .cases
                .iter()
                .map(|c| {
                    let bins = c.bins.iter().map(|b| (b.label(), b.rms_rel)).collect();
                    (c.case.name(), bins)
                })
                .collect(),
            paper_coefficients: HarthongCoefficients::paper(cal.n2),
            free: Keyed::from_array(cal.free),
            cases: &cal.cases,
            iterations: cal.iterations,
            residual_evaluations: cal.residual_evaluations,
            jacobian_evaluations: cal.jacobian_evaluations,
            cost: cal.cost,
            residual_variance: cal.residual_variance,
            condition_number: cal.condition_number,
            termination: &cal.termination,
            points: cal.points,
            starts: &cal.starts,
            warnings: &cal.warnings,
            settings: &cal.settings,
            method: METHOD,
            delta1_held: cal
                .delta1_held
                .as_deref()
                .map(|h| Box::new(FitJson::new(h, material.clone()))),
            material,
        }
    }
}

/// One row of `curves.csv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurveRow {
    pub x: f64,
    pub case: crate::Case,
    pub rho: f64,
    pub fe: f64,
    /// Fitted and paper laws; `None` where ρ > rho_max.
    pub fitted: Option<f64>,
    pub paper: Option<f64>,
    pub storakers: f64,
}

/// The rows of `curves.csv` for `curves` fitted by `cal`.
pub fn curve_rows(cal: &Calibration, curves: &[FeCurve]) -> Result<Vec<CurveRow>, ReportError> {
    let fitted = cal.coefficients.to_array();
    let paper = HarthongCoefficients::paper(cal.n2).to_array();
    let storakers = Storakers {
        k2: 1.0,
        n2: cal.n2,
    };
    let mut sorted: Vec<&FeCurve> = curves.iter().collect();
    sorted.sort_by_key(|c| c.case);
    let mut rows = Vec::new();
    for curve in sorted {
        let path = curve.case.path();
        let inside: Vec<f64> = curve
            .points
            .iter()
            .map(|p| p.x)
            .filter(|&x| path.rho(x) <= cal.settings.rho_max)
            .collect();
        let g =
            s2_integral(path, &inside, cal.settings.rho_max).map_err(|e| ReportError::Model {
                file: curve.file.clone(),
                message: e.to_string(),
            })?;
        for (i, p) in curve.points.iter().enumerate() {
            let law = |theta: &[f64; 5]| g.get(i).map(|&g| scaled_force(theta, p.x, g));
            rows.push(CurveRow {
                x: p.x,
                case: curve.case,
                rho: p.rho,
                fe: p.force,
                fitted: law(&fitted),
                paper: law(&paper),
                storakers: storakers.scaled_force_equal_spheres(p.x),
            });
        }
    }
    Ok(rows)
}

/// `curves.csv` text.
pub fn curves_csv(rows: &[CurveRow]) -> String {
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    let mut out = String::from("h_over_R,case,rho,fe,fitted,paper,storakers\n");
    for r in rows {
        out.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            r.x,
            r.case,
            r.rho,
            r.fe,
            opt(r.fitted),
            opt(r.paper),
            r.storakers
        ));
    }
    out
}

/// The `law.toml` of an Eq. 10 calibration as `form`, one of Eq. 10's forms
/// (`eq10`, `eq10-neighbourhood`: the coefficients are the same, the forms
/// differ only in the pair density, which is the same on every unit cell,
/// `densify_law::form`); `power-decay` has its own fit and
/// [`power_decay_law_file`]. `date` is that of the FE data.
pub fn law_file(
    cal: &Calibration,
    form: LawForm,
    material: Option<String>,
    date: Option<String>,
) -> LawFile {
    LawFile {
        form,
        form_version: form.version(),
        material,
        n2: Some(cal.n2),
        source: Some(fit_source(&cal.cases)),
        date,
        coefficients: cal.coefficients.into(),
        std_errors: None,
    }
}

/// The `source` of a fitted `law.toml`: the cases and the largest error.
fn fit_source(cases: &[crate::CaseStats]) -> String {
    let names: Vec<&str> = cases.iter().map(|c| c.case.name()).collect();
    format!(
        "densify fit of FE unit-cell curves ({}); max relative error {:.2} %",
        names.join(", "),
        100.0 * cases.iter().fold(0.0_f64, |m, c| m.max(c.max_rel))
    )
}

/// The `law.toml` of a `power-decay` fit, with the standard errors of its
/// coefficients; `date` is that of the FE data.
pub fn power_decay_law_file(
    cal: &crate::PowerDecayCalibration,
    material: Option<String>,
    date: Option<String>,
) -> LawFile {
    let names = densify_law::PowerDecayCoefficients::NAMES;
    let std_errors = names
        .iter()
        .zip(cal.std_errors)
        .filter_map(|(n, se)| Some((n.to_string(), se?)))
        .collect();
    LawFile {
        form: LawForm::PowerDecay,
        form_version: LawForm::PowerDecay.version(),
        material,
        n2: Some(cal.n2),
        source: Some(fit_source(&cal.cases)),
        date,
        coefficients: cal.coefficients.into(),
        std_errors: Some(std_errors),
    }
}

/// Errors writing the outputs.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{path}: cannot write: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Model { file: PathBuf, message: String },
}

/// Write `text` to `dir/name`, creating `dir`.
pub fn write_text(dir: &Path, name: &str, text: &str) -> Result<PathBuf, ReportError> {
    let path = dir.join(name);
    let io = |source| ReportError::Io {
        path: path.clone(),
        source,
    };
    std::fs::create_dir_all(dir).map_err(io)?;
    std::fs::write(&path, text).map_err(io)?;
    Ok(path)
}

/// The latest modification date (UTC, `YYYY-MM-DD`) of the curve files.
pub fn data_date(curves: &[FeCurve]) -> Option<String> {
    let latest = curves
        .iter()
        .filter_map(|c| std::fs::metadata(&c.file).ok()?.modified().ok())
        .max()?;
    let secs = latest.duration_since(std::time::UNIX_EPOCH).ok()?.as_secs();
    let (y, m, d) = civil_from_days((secs / 86_400) as i64);
    Some(format!("{y:04}-{m:02}-{d:02}"))
}

/// Gregorian date of a day count since 1970-01-01 (H. Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

/// Write `fit.json`, `law.toml` (of `form`) and `curves.csv` into `dir`;
/// returns the rows (for plotting) and the paths written.
pub fn write_outputs(
    dir: &Path,
    cal: &Calibration,
    curves: &[FeCurve],
    material: Option<String>,
    form: LawForm,
) -> Result<(Vec<CurveRow>, Vec<PathBuf>), ReportError> {
    let rows = curve_rows(cal, curves)?;
    let json = serde_json::to_string_pretty(&FitJson::new(cal, material.clone()))
        .expect("fit.json content always serialises");
    let law = law_file(cal, form, material, data_date(curves));
    let written = vec![
        write_text(dir, "fit.json", &(json + "\n"))?,
        write_text(dir, "law.toml", &law.to_toml())?,
        write_text(dir, "curves.csv", &curves_csv(&rows))?,
    ];
    Ok((rows, written))
}

/// One row of the family table in the family's `fit.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FamilyRow<'a> {
    pub n2: f64,
    pub fitted: HarthongCoefficients,
    pub std_errors: Keyed<Option<f64>>,
    /// The fitted functional forms at this n2.
    pub forms: HarthongCoefficients,
    /// Eq. 11 at this n2.
    pub paper: HarthongCoefficients,
    pub rms_rel: BTreeMap<&'static str, f64>,
    pub max_rel: BTreeMap<&'static str, f64>,
    pub gamma1_delta1_correlation: Option<f64>,
    pub iterations: u64,
    pub warnings: &'a [String],
}

/// The family's `fit.json`: the member nearest lead's n2 = 0.24 as the
/// headline `coefficients` (with `reference_n2`), the table, the forms and the
/// scale comparisons.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FamilyJson<'a> {
    pub reference_n2: f64,
    pub coefficients: HarthongCoefficients,
    pub std_errors: Keyed<Option<f64>>,
    pub rms_rel: BTreeMap<&'static str, f64>,
    pub max_rel: BTreeMap<&'static str, f64>,
    pub table: Vec<FamilyRow<'a>>,
    pub forms: &'a FormFit,
    /// The forms of the δ1 = 8 held fits (`Family::forms_delta1_held`).
    pub forms_delta1_held: Option<&'a FormFit>,
    /// The `power-decay` form's table and forms ([`PowerDecayFamilyJson`]).
    pub power_decay: PowerDecayFamilyJson<'a>,
    pub scale: &'a [ScaleComparison],
    pub reference: Reference,
    pub wall_time_s: f64,
    pub method: &'static str,
}

impl<'a> FamilyJson<'a> {
    /// The JSON content of `family`, which took `wall_time_s` to compute.
    pub fn new(family: &'a Family, reference: Reference, wall_time_s: f64) -> Self {
        let table: Vec<FamilyRow> = family
            .members
            .iter()
            .map(|m| {
                let one = FitJson::new(&m.calibration, None);
                FamilyRow {
                    n2: m.n2,
                    fitted: m.calibration.coefficients,
                    std_errors: one.std_errors,
                    forms: family.forms.constants.at(m.n2),
                    paper: HarthongCoefficients::paper(m.n2),
                    rms_rel: one.rms_rel,
                    max_rel: one.max_rel,
                    gamma1_delta1_correlation: one.gamma1_delta1_correlation,
                    iterations: m.calibration.iterations,
                    warnings: &m.calibration.warnings,
                }
            })
            .collect();
        let lead = table
            .iter()
            .min_by(|a, b| (a.n2 - 0.24).abs().total_cmp(&(b.n2 - 0.24).abs()))
            .expect("a family has at least one member");
        Self {
            reference_n2: lead.n2,
            coefficients: lead.fitted,
            std_errors: lead.std_errors.clone(),
            rms_rel: lead.rms_rel.clone(),
            max_rel: lead.max_rel.clone(),
            table,
            forms: &family.forms,
            forms_delta1_held: family.forms_delta1_held.as_ref(),
            power_decay: PowerDecayFamilyJson::new(family),
            scale: &family.scale,
            reference,
            wall_time_s,
            method: METHOD,
        }
    }
}

/// One row of the `power-decay` table in the family's `fit.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PowerDecayRow<'a> {
    pub n2: f64,
    pub fitted: PowerDecayCoefficients,
    /// By coefficient name; `null` when J^T J is singular.
    pub std_errors: BTreeMap<&'static str, Option<f64>>,
    /// Names of the coefficients whose standard error exceeds half the value.
    pub not_determined: Vec<&'static str>,
    /// The family's functional forms at this n2.
    pub forms: PowerDecayCoefficients,
    /// This member's own fit, per case.
    pub rms_rel: BTreeMap<&'static str, f64>,
    pub max_rel: BTreeMap<&'static str, f64>,
    /// The forms' coefficients at this n2 on the same points.
    pub forms_rms_rel: BTreeMap<&'static str, f64>,
    pub forms_max_rel: BTreeMap<&'static str, f64>,
    /// The family's joint forms at this n2 (`power_decay_family` step 6),
    /// and their errors on the same points.
    pub joint_forms: PowerDecayCoefficients,
    pub joint_rms_rel: BTreeMap<&'static str, f64>,
    pub joint_max_rel: BTreeMap<&'static str, f64>,
    /// The member's Eq. 10 fit on its points, for comparison.
    pub eq10_rms_rel: BTreeMap<&'static str, f64>,
    pub condition_number: Option<f64>,
    pub iterations: u64,
    pub termination: &'a str,
    pub warnings: &'a [String],
}

/// The `power_decay` part of the family's `fit.json`: per-n2 table; the
/// family's forms (`joint`: constants, standard errors, which are
/// determined, cost); the same shapes fitted to the per-n2 coefficients
/// (`forms`); every candidate shape on every coefficient; the constants not
/// determined.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PowerDecayFamilyJson<'a> {
    pub table: Vec<PowerDecayRow<'a>>,
    pub joint: &'a JointForms,
    pub joint_not_determined: Vec<String>,
    pub forms: &'a [FittedForm],
    pub not_determined: Vec<String>,
    pub candidates: &'a [FittedForm],
    pub candidates_skipped: &'a [String],
}

fn per_case(cases: &[CaseStats], f: fn(&CaseStats) -> f64) -> BTreeMap<&'static str, f64> {
    cases.iter().map(|c| (c.case.name(), f(c))).collect()
}

impl<'a> PowerDecayFamilyJson<'a> {
    fn new(family: &'a Family) -> Self {
        let pd = &family.power_decay;
        let names = PowerDecayCoefficients::NAMES;
        let table = pd
            .members
            .iter()
            .zip(&family.members)
            .map(|(m, eq10)| {
                let cal = &m.calibration;
                PowerDecayRow {
                    n2: m.n2,
                    fitted: cal.coefficients,
                    std_errors: names.iter().copied().zip(cal.std_errors).collect(),
                    not_determined: (0..6)
                        .filter(|&i| !cal.determined(i))
                        .map(|i| names[i])
                        .collect(),
                    forms: pd.forms.at(m.n2),
                    rms_rel: per_case(&cal.cases, |c| c.rms_rel),
                    max_rel: per_case(&cal.cases, |c| c.max_rel),
                    forms_rms_rel: per_case(&m.forms_cases, |c| c.rms_rel),
                    forms_max_rel: per_case(&m.forms_cases, |c| c.max_rel),
                    joint_forms: pd.joint.forms.at(m.n2),
                    joint_rms_rel: per_case(&m.joint_cases, |c| c.rms_rel),
                    joint_max_rel: per_case(&m.joint_cases, |c| c.max_rel),
                    eq10_rms_rel: per_case(&eq10.calibration.cases, |c| c.rms_rel),
                    condition_number: cal.condition_number,
                    iterations: cal.iterations,
                    termination: &cal.termination,
                    warnings: &cal.warnings,
                }
            })
            .collect();
        Self {
            table,
            joint: &pd.joint,
            joint_not_determined: pd.joint.forms.undetermined(),
            forms: &pd.forms.forms,
            not_determined: pd.forms.undetermined(),
            candidates: &pd.candidates,
            candidates_skipped: &pd.candidates_skipped,
        }
    }
}

/// `family.csv`: `n2,coefficient,fitted,std_error,form,paper,law`, the plot
/// data of fitted coefficients against the fitted forms and Eq. 11 (`law`
/// `eq10`), then those of the `power-decay` form against its joint forms
/// (`law` `power-decay`, `paper` empty: the paper has no such form).
pub fn family_csv(family: &Family) -> String {
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    let mut out = String::from("n2,coefficient,fitted,std_error,form,paper,law\n");
    for m in &family.members {
        let fitted = m.calibration.coefficients.to_array();
        let form = family.forms.constants.at(m.n2).to_array();
        let paper = HarthongCoefficients::paper(m.n2).to_array();
        for (i, name) in HarthongCoefficients::NAMES.iter().enumerate() {
            let se = opt(m.calibration.std_errors[i]);
            out.push_str(&format!(
                "{},{name},{},{se},{},{},eq10\n",
                m.n2, fitted[i], form[i], paper[i]
            ));
        }
    }
    let pd = &family.power_decay;
    for m in &pd.members {
        let fitted = m.calibration.coefficients.to_array();
        let form = pd.joint.forms.at(m.n2).to_array();
        for (i, name) in PowerDecayCoefficients::NAMES.iter().enumerate() {
            let se = opt(m.calibration.std_errors[i]);
            out.push_str(&format!(
                "{},{name},{},{se},{},,power-decay\n",
                m.n2, fitted[i], form[i]
            ));
        }
    }
    out
}

/// File name of a member's `power-decay` law in its `n2_<value>/` folder (the
/// name `densify calibrate` gives its own, `fit/law_power-decay.toml`).
pub const POWER_DECAY_LAW: &str = "law_power-decay.toml";

/// File name of the family's `power-decay` joint forms at a member's n2, in
/// its `n2_<value>/` folder.
pub const POWER_DECAY_FORMS_LAW: &str = "law_power-decay_forms.toml";

/// Write the family: `DIR/fit.json`, `DIR/family.csv`, `DIR/curves.csv` (the
/// members' rows with a leading `n2` column) and each member's outputs in
/// `DIR/n2_<value>/` (Eq. 10's `fit.json`, `law.toml`, `curves.csv`,
/// [`POWER_DECAY_LAW`] and [`POWER_DECAY_FORMS_LAW`]). Returns each member's
/// n2 and curve rows.
pub fn write_family_outputs(
    dir: &Path,
    family: &Family,
    reference: Reference,
    wall_time_s: f64,
) -> Result<Vec<(f64, Vec<CurveRow>)>, ReportError> {
    let mut all = Vec::new();
    let mut csv = String::from("n2,h_over_R,case,rho,fe,fitted,paper,storakers\n");
    for m in &family.members {
        let material = m.curves.iter().find_map(|c| c.meta.material.clone());
        // n2 of a member comes from a power-law fit (0.24000000000000007,
        // -3e-31): its directory is named after it to 1e-3, without -0.
        let nominal = (m.n2 * 1000.0).round() / 1000.0 + 0.0;
        let sub = dir.join(format!("n2_{nominal}"));
        let (rows, _) = write_outputs(
            &sub,
            &m.calibration,
            &m.curves,
            material.clone(),
            LawForm::Eq10,
        )?;
        if let Some(pd) = family.power_decay.members.iter().find(|p| p.n2 == m.n2) {
            let date = data_date(&m.curves);
            let law = power_decay_law_file(&pd.calibration, material.clone(), date.clone());
            write_text(&sub, POWER_DECAY_LAW, &law.to_toml())?;
            let forms = family.power_decay.joint.forms.at(m.n2);
            let law = LawFile {
                form: LawForm::PowerDecay,
                form_version: LawForm::PowerDecay.version(),
                material,
                n2: Some(m.n2),
                source: Some(format!(
                    "densify fit family: the power-decay joint forms in n2 at n2 = {}; \
                     max relative error {:.2} % on this member's curves",
                    m.n2,
                    100.0 * pd.joint_cases.iter().fold(0.0_f64, |a, c| a.max(c.max_rel))
                )),
                date,
                coefficients: forms.into(),
                std_errors: None,
            };
            write_text(&sub, POWER_DECAY_FORMS_LAW, &law.to_toml())?;
        }
        for line in curves_csv(&rows).lines().skip(1) {
            csv.push_str(&format!("{},{line}\n", m.n2));
        }
        all.push((m.n2, rows));
    }
    let json = serde_json::to_string_pretty(&FamilyJson::new(family, reference, wall_time_s))
        .expect("the family's fit.json content always serialises");
    write_text(dir, "fit.json", &(json + "\n"))?;
    write_text(dir, "family.csv", &family_csv(family))?;
    write_text(dir, "curves.csv", &csv)?;
    Ok(all)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::tests::{all_cases, truth};
    use crate::calibrate::{calibrate, FitSettings};

    #[test]
    fn writes_fit_json_law_toml_and_curves_csv() {
        let curves = all_cases(truth(), 0.01);
        let cal = calibrate(&curves, &FitSettings::default()).unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let (rows, written) = write_outputs(
            tmp.path(),
            &cal,
            &curves,
            Some("lead".into()),
            LawForm::Eq10,
        )
        .unwrap();
        assert_eq!(written.len(), 3);
        assert_eq!(rows.len(), 120);

        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(tmp.path().join("fit.json")).unwrap())
                .unwrap();
        for name in HarthongCoefficients::NAMES {
            assert!(json["coefficients"][name].is_f64(), "{name}");
            assert!(json["std_errors"][name].is_f64(), "{name}");
        }
        for case in ["simple", "die", "hydro"] {
            assert!(json["rms_rel"][case].as_f64().unwrap() < 0.01, "{case}");
            assert!(json["max_rel"][case].is_f64(), "{case}");
        }
        assert!(json["iterations"].as_u64().unwrap() > 0);
        // The paper law and the bins beside the fitted law; the δ1-held fit.
        for case in ["simple", "die", "hydro"] {
            let stats = cal.cases.iter().find(|c| c.case.name() == case).unwrap();
            assert_eq!(json["paper_law"]["rms_rel"][case], stats.paper_rms_rel);
            assert_eq!(json["paper_law"]["max_rel"][case], stats.paper_max_rel);
            let bins = json["rms_rel_by_bin"][case].as_object().unwrap();
            assert_eq!(bins.len(), stats.bins.len());
            assert_eq!(bins["0-0.2"], stats.bins[0].rms_rel);
        }
        let held = &json["delta1_held"];
        assert_eq!(held["coefficients"]["delta1"], 8.0);
        assert!(held["std_errors"]["delta1"].is_null() && held["std_errors"]["beta1"].is_f64());
        assert!(held["correlation"]["matrix"][0][1].is_f64());
        assert!(held["rms_rel"]["die"].is_f64() && held["max_rel"]["hydro"].is_f64());
        assert!(held.get("delta1_held").is_none());

        let law = LawFile::read(&tmp.path().join("law.toml")).unwrap();
        assert_eq!(law.coefficients, cal.coefficients.into());
        assert_eq!(law.material.as_deref(), Some("lead"));

        let csv = std::fs::read_to_string(tmp.path().join("curves.csv")).unwrap();
        assert!(csv.starts_with("h_over_R,case,rho,fe,fitted,paper,storakers\n"));
        assert_eq!(csv.lines().count(), 121);
    }

    #[test]
    fn family_outputs_have_the_table_and_the_forms() {
        let curves: Vec<FeCurve> = [0.0, 0.5, 1.0]
            .iter()
            .flat_map(|&n2| {
                crate::Case::ALL.map(|case| {
                    crate::calibrate::tests::synthetic(
                        HarthongCoefficients::paper(n2),
                        case,
                        n2,
                        0.0,
                        1,
                    )
                })
            })
            .collect();
        let family =
            crate::fit_family(curves, Reference::default(), &FitSettings::default()).unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let rows = write_family_outputs(tmp.path(), &family, Reference::default(), 1.5).unwrap();
        assert_eq!(rows.len(), 3);
        let text = std::fs::read_to_string(tmp.path().join("fit.json")).unwrap();
        let json: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(json["reference_n2"], 0.0); // |0 − 0.24| < |0.5 − 0.24|
        assert_eq!(json["table"].as_array().unwrap().len(), 3);
        assert!(json["forms"]["constants"]["e"].is_f64());
        assert!(json["coefficients"]["alpha1"].is_f64() && json["rms_rel"]["hydro"].is_f64());
        let csv = std::fs::read_to_string(tmp.path().join("family.csv")).unwrap();
        assert_eq!(csv.lines().count(), 1 + 3 * 5 + 3 * 6);
        assert!(csv.starts_with("n2,coefficient,fitted,std_error,form,paper,law\n"));
        assert_eq!(
            csv.lines().filter(|l| l.ends_with(",,power-decay")).count(),
            18
        );
        assert!(tmp.path().join("n2_0.5/law.toml").exists());
        // The power-decay table, forms and per-n2 laws.
        let pd = &json["power_decay"];
        assert_eq!(pd["table"].as_array().unwrap().len(), 3);
        let row = &pd["table"][1];
        assert_eq!(row["n2"], 0.5);
        for name in PowerDecayCoefficients::NAMES {
            assert!(row["fitted"][name].is_f64() && row["joint_forms"][name].is_f64());
            assert!(row["std_errors"][name].is_f64(), "{name}");
        }
        for key in ["rms_rel", "forms_rms_rel", "joint_rms_rel", "eq10_rms_rel"] {
            assert!(row[key]["hydro"].is_f64(), "{key}");
        }
        assert_eq!(pd["joint"]["forms"]["forms"].as_array().unwrap().len(), 6);
        assert_eq!(pd["forms"].as_array().unwrap().len(), 6);
        assert_eq!(
            pd["forms"][4]["form"],
            "alpha2 = alpha20 + alpha21 n2 + alpha22 n2^2"
        );
        assert_eq!(pd["candidates"].as_array().unwrap().len(), 24);
        let member = &family.power_decay.members[1];
        let law = LawFile::read(&tmp.path().join("n2_0.5").join(POWER_DECAY_LAW)).unwrap();
        assert_eq!(law.form, LawForm::PowerDecay);
        assert_eq!(law.coefficients, member.calibration.coefficients.into());
        assert_eq!(law.std_errors.unwrap().len(), 6);
        let law = LawFile::read(&tmp.path().join("n2_0.5").join(POWER_DECAY_FORMS_LAW)).unwrap();
        assert_eq!(
            law.coefficients,
            family.power_decay.joint.forms.at(0.5).into()
        );
    }

    #[test]
    fn civil_dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(19_723), (2024, 1, 1));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
    }
}
