//! The n2 family (paper Fig. 6) and the scale-independence check (Eq. 9, Fig. 5).
//!
//! # Functional forms (Eq. 11)
//! The per-n2 coefficients are fitted, each by least squares over the family,
//! with the paper's forms:
//!
//! ```text
//! α1 = a + b n2,   β1 = c (1 + d n2),   γ1 = e/(1 + f n2) − g,   δ1 = δ,   α2 = k (1 − m n2)
//! ```
//!
//! (paper: a = 0.97, b = −0.58, c = 1.75, d = 1/2, e = 15, f = 3, g = 4,
//! δ = 8, k = 15, m = 1/2). Each form is its own small least-squares problem,
//! solved by the same Levenberg–Marquardt from the paper's constants.
//!
//! # Algorithm
//! 1. Group the FE curves: runs with the reference K2 and radius by n2 (one
//!    calibration per n2), the others kept for the scale check.
//! 2. Calibrate each n2 group ([`calibrate`], Eq. 10).
//! 3. Fit the five forms to the per-n2 values (needs as many n2 values as the
//!    form has constants); fit them again to the per-n2 fits with δ1 held at
//!    8, as the paper chose (`FitSettings::delta1_held_fit`), when every
//!    member has one: those forms compare with Eq. 11 like for like (the
//!    free δ1 is poorly determined and pulls the other coefficients along).
//! 4. The `power-decay` form at every member and its functional forms in
//!    n2 ([`crate::power_decay_family`], with its own steps).
//! 5. Scale check: every other run is compared with the reference run of the
//!    same n2 and case: its F/(K2R²) interpolated linearly at the reference
//!    h/R values inside both ranges, relative difference as in the fit
//!    (floor 2 % of the largest reference force).

use crate::calibrate::{calibrate, Calibration, FitError, FitSettings};
use crate::curves::{Case, FeCurve};
use crate::levenberg_marquardt::LevenbergMarquardt;
use crate::power_decay_family::{fit_power_decay_family, PowerDecayFamily};
use argmin::core::{Error, Executor, Jacobian, Operator, State};
use densify_law::HarthongCoefficients;
use nalgebra::{DMatrix, DVector};
use std::path::PathBuf;

/// The ten constants of the functional forms (module docs).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FunctionalForms {
    pub a: f64,
    pub b: f64,
    pub c: f64,
    pub d: f64,
    pub e: f64,
    pub f: f64,
    pub g: f64,
    pub delta1: f64,
    pub k: f64,
    pub m: f64,
}

impl FunctionalForms {
    /// The paper's constants (Eq. 11).
    pub fn paper() -> Self {
        Self {
            a: 0.97,
            b: -0.58,
            c: 1.75,
            d: 0.5,
            e: 15.0,
            f: 3.0,
            g: 4.0,
            delta1: 8.0,
            k: 15.0,
            m: 0.5,
        }
    }

    /// The coefficients at `n2`.
    pub fn at(&self, n2: f64) -> HarthongCoefficients {
        HarthongCoefficients {
            alpha1: self.a + self.b * n2,
            beta1: self.c * (1.0 + self.d * n2),
            gamma1: self.e / (1.0 + self.f * n2) - self.g,
            delta1: self.delta1,
            alpha2: self.k * (1.0 - self.m * n2),
        }
    }
}

/// The five forms, in the order of `HarthongCoefficients::NAMES`.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Form {
    Linear,
    Scaled,
    Hyperbolic,
    Constant,
    Decreasing,
}

impl Form {
    const ALL: [Form; 5] = [
        Form::Linear,
        Form::Scaled,
        Form::Hyperbolic,
        Form::Constant,
        Form::Decreasing,
    ];

    fn text(self) -> &'static str {
        [
            "a + b n2",
            "c (1 + d n2)",
            "e/(1 + f n2) - g",
            "delta",
            "k (1 - m n2)",
        ][self as usize]
    }

    /// The paper's constants of this form.
    fn paper(self) -> Vec<f64> {
        let p = FunctionalForms::paper();
        match self {
            Form::Linear => vec![p.a, p.b],
            Form::Scaled => vec![p.c, p.d],
            Form::Hyperbolic => vec![p.e, p.f, p.g],
            Form::Constant => vec![p.delta1],
            Form::Decreasing => vec![p.k, p.m],
        }
    }

    /// Value and gradient w.r.t. the constants `p` at `n`.
    fn eval(self, p: &[f64], n: f64) -> (f64, Vec<f64>) {
        match self {
            Form::Linear => (p[0] + p[1] * n, vec![1.0, n]),
            Form::Scaled => (p[0] * (1.0 + p[1] * n), vec![1.0 + p[1] * n, p[0] * n]),
            Form::Hyperbolic => {
                let q = 1.0 + p[1] * n;
                (p[0] / q - p[2], vec![1.0 / q, -p[0] * n / (q * q), -1.0])
            }
            Form::Constant => (p[0], vec![1.0]),
            Form::Decreasing => (p[0] * (1.0 - p[1] * n), vec![1.0 - p[1] * n, -p[0] * n]),
        }
    }
}

/// One form fitted to per-n2 values: residuals `form(n2_i) − value_i`.
#[derive(Debug, Clone)]
struct FormProblem {
    form: Form,
    n2: Vec<f64>,
    values: Vec<f64>,
}

impl Operator for FormProblem {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, p: &DVector<f64>) -> Result<DVector<f64>, Error> {
        let r = self
            .n2
            .iter()
            .zip(&self.values)
            .map(|(&n, v)| self.form.eval(p.as_slice(), n).0 - v);
        Ok(DVector::from_iterator(self.n2.len(), r))
    }
}

impl Jacobian for FormProblem {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, p: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
        let rows: Vec<Vec<f64>> = self
            .n2
            .iter()
            .map(|&n| self.form.eval(p.as_slice(), n).1)
            .collect();
        Ok(DMatrix::from_fn(rows.len(), p.len(), |i, j| rows[i][j]))
    }
}

/// The fitted forms and their RMS misfit per coefficient.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FormFit {
    pub constants: FunctionalForms,
    pub paper: FunctionalForms,
    /// The forms as text, per coefficient.
    pub forms: [&'static str; 5],
    /// RMS of form − per-n2 value, per coefficient.
    pub rms: [f64; 5],
}

/// Errors of the family.
#[derive(Debug, thiserror::Error)]
pub enum FamilyError {
    #[error("n2 = {n2}: {source}")]
    Fit { n2: f64, source: FitError },
    #[error("{coefficient} = {form} needs at least {needed} n2 values, the family has {got}")]
    TooFewMembers {
        coefficient: &'static str,
        form: &'static str,
        needed: usize,
        got: usize,
    },
    #[error("fitting {coefficient} = {form}: {message}")]
    Form {
        coefficient: &'static str,
        form: &'static str,
        message: String,
    },
    #[error("n2 = {n2}: power-decay: {source}")]
    PowerDecayFit { n2: f64, source: FitError },
    #[error("{form} needs at least {needed} n2 values, the family has {got}")]
    TooFewMembersFor {
        form: String,
        needed: usize,
        got: usize,
    },
    #[error("fitting {form}: {message}")]
    PowerDecayForm { form: String, message: String },
    #[error("no FE run with K2 = {k2} and radius = {radius}")]
    NoReferenceRuns { k2: f64, radius: f64 },
}

/// Step 3: fit the forms to `(n2, θ)` pairs.
pub fn fit_forms(members: &[(f64, HarthongCoefficients)]) -> Result<FormFit, FamilyError> {
    let mut constants = Vec::new();
    let mut rms = [0.0; 5];
    for (i, form) in Form::ALL.into_iter().enumerate() {
        let (coefficient, text) = (HarthongCoefficients::NAMES[i], form.text());
        let start = form.paper();
        if members.len() < start.len() {
            return Err(FamilyError::TooFewMembers {
                coefficient,
                form: text,
                needed: start.len(),
                got: members.len(),
            });
        }
        let problem = FormProblem {
            form,
            n2: members.iter().map(|m| m.0).collect(),
            values: members.iter().map(|m| m.1.to_array()[i]).collect(),
        };
        let fail = |e: Error| FamilyError::Form {
            coefficient,
            form: text,
            message: e.to_string(),
        };
        let result = Executor::new(problem.clone(), LevenbergMarquardt::new())
            .configure(|s| s.param(DVector::from_vec(start)).max_iters(200))
            .run()
            .map_err(fail)?;
        let p = result
            .state()
            .get_best_param()
            .cloned()
            .ok_or_else(|| fail(Error::msg("no parameter after the solve")))?;
        rms[i] = (problem.apply(&p).map_err(fail)?.norm_squared() / members.len() as f64).sqrt();
        constants.extend(p.iter().copied());
    }
    let c = &constants;
    Ok(FormFit {
        constants: FunctionalForms {
            a: c[0],
            b: c[1],
            c: c[2],
            d: c[3],
            e: c[4],
            f: c[5],
            g: c[6],
            delta1: c[7],
            k: c[8],
            m: c[9],
        },
        paper: FunctionalForms::paper(),
        forms: Form::ALL.map(Form::text),
        rms,
    })
}

/// The difference between a run and the reference run of the same n2 and case.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ScaleComparison {
    pub case: Case,
    pub n2: f64,
    pub reference: PathBuf,
    pub other: PathBuf,
    pub k2_reference: f64,
    pub k2: f64,
    pub radius_reference: f64,
    pub radius: f64,
    /// Reference points compared (inside both h/R ranges).
    pub points: usize,
    pub rms_rel: f64,
    pub max_rel: f64,
}

/// Step 5 for one pair; `None` when the curves do not overlap.
pub fn compare_scale(reference: &FeCurve, other: &FeCurve) -> Option<ScaleComparison> {
    let o = &other.points;
    let (lo, hi) = (o.first()?.x, o.last()?.x);
    let floor = 0.02
        * reference
            .points
            .iter()
            .fold(0.0_f64, |m, p| m.max(p.force.abs()));
    let diffs: Vec<f64> = reference
        .points
        .iter()
        .filter(|p| p.x > 0.0 && p.x >= lo && p.x <= hi)
        .map(|p| {
            let k = o.partition_point(|q| q.x < p.x).clamp(1, o.len() - 1);
            let (a, b) = (&o[k - 1], &o[k]);
            let t = if b.x > a.x {
                (p.x - a.x) / (b.x - a.x)
            } else {
                0.0
            };
            let interpolated = a.force + t * (b.force - a.force);
            (interpolated - p.force) / p.force.abs().max(floor).max(f64::MIN_POSITIVE)
        })
        .collect();
    if diffs.is_empty() || o.len() < 2 {
        return None;
    }
    Some(ScaleComparison {
        case: reference.case,
        n2: reference.meta.n2,
        reference: reference.file.clone(),
        other: other.file.clone(),
        k2_reference: reference.meta.k2,
        k2: other.meta.k2,
        radius_reference: reference.meta.radius,
        radius: other.meta.radius,
        points: diffs.len(),
        rms_rel: (diffs.iter().map(|d| d * d).sum::<f64>() / diffs.len() as f64).sqrt(),
        max_rel: diffs.iter().fold(0.0_f64, |m, d| m.max(d.abs())),
    })
}

/// One member of the family.
#[derive(Debug, Clone, PartialEq)]
pub struct Member {
    pub n2: f64,
    pub curves: Vec<FeCurve>,
    pub calibration: Calibration,
}

/// The whole family.
#[derive(Debug, Clone, PartialEq)]
pub struct Family {
    /// Members sorted by n2.
    pub members: Vec<Member>,
    pub forms: FormFit,
    /// The forms fitted to the members' δ1-held fits (step 3), `None` when
    /// a member has none.
    pub forms_delta1_held: Option<FormFit>,
    /// The `power-decay` form at every member and its forms in n2
    /// ([`crate::power_decay_family`]).
    pub power_decay: PowerDecayFamily,
    pub scale: Vec<ScaleComparison>,
}

/// Which runs are the family's (reference K2 and radius).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Reference {
    pub k2: f64,
    pub radius: f64,
}

impl Default for Reference {
    /// K2 = 20.5 MPa (lead), R = 5 mm (docs/design.md §4, §6).
    fn default() -> Self {
        Self {
            k2: 20.5,
            radius: 5.0,
        }
    }
}

impl Reference {
    /// Whether a run belongs to the reference family (K2 and R equal to
    /// 1e-6 relative: K2 comes from a power-law fit, exact only to round-off).
    pub fn matches(&self, c: &FeCurve) -> bool {
        (c.meta.k2 - self.k2).abs() <= 1e-6 * self.k2
            && (c.meta.radius - self.radius).abs() <= 1e-6 * self.radius
    }
}

/// Whether two runs' n2 are the same material exponent: n2 comes from a
/// power-law fit of each run's material, exact only to round-off.
fn same_n2(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9
}

/// Steps 1–5 (module docs).
pub fn fit_family(
    curves: Vec<FeCurve>,
    reference: Reference,
    settings: &FitSettings,
) -> Result<Family, FamilyError> {
    let (family, others): (Vec<FeCurve>, Vec<FeCurve>) =
        curves.into_iter().partition(|c| reference.matches(c));
    let mut groups: Vec<(f64, Vec<FeCurve>)> = Vec::new();
    for c in family {
        match groups.iter_mut().find(|g| same_n2(g.0, c.meta.n2)) {
            Some(g) => g.1.push(c),
            None => groups.push((c.meta.n2, vec![c])),
        }
    }
    if groups.is_empty() {
        return Err(FamilyError::NoReferenceRuns {
            k2: reference.k2,
            radius: reference.radius,
        });
    }
    groups.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut members = Vec::new();
    for (n2, curves) in groups {
        let calibration =
            calibrate(&curves, settings).map_err(|source| FamilyError::Fit { n2, source })?;
        members.push(Member {
            n2,
            curves,
            calibration,
        });
    }
    let pairs: Vec<(f64, HarthongCoefficients)> = members
        .iter()
        .map(|m| (m.n2, m.calibration.coefficients))
        .collect();
    let forms = fit_forms(&pairs)?;
    let held_pairs: Option<Vec<(f64, HarthongCoefficients)>> = members
        .iter()
        .map(|m| Some((m.n2, m.calibration.delta1_held.as_ref()?.coefficients)))
        .collect();
    let forms_delta1_held = held_pairs.map(|p| fit_forms(&p)).transpose()?;
    let groups: Vec<(f64, &[FeCurve])> = members
        .iter()
        .map(|m| (m.n2, m.curves.as_slice()))
        .collect();
    let power_decay = fit_power_decay_family(&groups, settings)?;
    let scale = others
        .iter()
        .filter_map(|o| {
            let m = members.iter().find(|m| same_n2(m.n2, o.meta.n2))?;
            compare_scale(m.curves.iter().find(|c| c.case == o.case)?, o)
        })
        .collect();
    Ok(Family {
        members,
        forms,
        forms_delta1_held,
        power_decay,
        scale,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::tests::synthetic;

    /// Curves of every case made from the paper's law at each n2.
    fn paper_family(n2s: &[f64], noise: f64) -> Vec<FeCurve> {
        n2s.iter()
            .enumerate()
            .flat_map(|(i, &n2)| {
                Case::ALL.into_iter().enumerate().map(move |(j, case)| {
                    synthetic(
                        HarthongCoefficients::paper(n2),
                        case,
                        n2,
                        noise,
                        (10 * i + j) as u64,
                    )
                })
            })
            .collect()
    }

    #[test]
    fn forms_of_the_paper_law_give_back_eq_11() {
        let n2s = [0.0, 0.1, 0.24, 0.5, 0.8, 1.0];
        let pairs: Vec<_> = n2s
            .iter()
            .map(|&n| (n, HarthongCoefficients::paper(n)))
            .collect();
        let fit = fit_forms(&pairs).unwrap();
        let (got, want) = (fit.constants, FunctionalForms::paper());
        let pairs = [
            (got.a, want.a),
            (got.b, want.b),
            (got.c, want.c),
            (got.d, want.d),
            (got.e, want.e),
            (got.f, want.f),
            (got.g, want.g),
            (got.delta1, want.delta1),
            (got.k, want.k),
            (got.m, want.m),
        ];
        for (g, w) in pairs {
            assert!((g - w).abs() < 1e-8, "{got:?}");
        }
        assert!(fit.rms.iter().all(|r| *r < 1e-9));
    }

    #[test]
    fn forms_need_enough_members() {
        let pairs = [
            (0.0, HarthongCoefficients::paper(0.0)),
            (1.0, HarthongCoefficients::paper(1.0)),
        ];
        let e = fit_forms(&pairs).unwrap_err().to_string();
        assert!(e.contains("gamma1") && e.contains("at least 3"), "{e}");
    }

    /// The whole chain on exact synthetic curves of the paper's law:
    /// per-n2 fits, then forms close to Eq. 11; a scaled run compares to 0.
    #[test]
    fn family_of_synthetic_curves_recovers_the_forms() {
        let n2s = [0.0, 0.1, 0.24, 0.5, 0.8, 1.0];
        let mut curves = paper_family(&n2s, 0.0);
        let mut other = synthetic(HarthongCoefficients::paper(0.24), Case::Hydro, 0.24, 0.0, 3);
        other.meta.k2 = 100.0;
        curves.push(other);
        let family = fit_family(curves, Reference::default(), &FitSettings::default()).unwrap();
        assert_eq!(family.members.len(), 6);
        for m in &family.members {
            let err = m
                .calibration
                .coefficients
                .to_array()
                .iter()
                .zip(HarthongCoefficients::paper(m.n2).to_array())
                .map(|(a, b)| (a - b).abs() / b.abs().max(0.25))
                .fold(0.0_f64, f64::max);
            assert!(err < 1e-6, "n2 = {}: {err}", m.n2);
        }
        let f = family.forms.constants;
        assert!(
            (f.e - 15.0).abs() < 1e-4 && (f.delta1 - 8.0).abs() < 1e-6,
            "{f:?}"
        );
        // Curves of Eq. 11 (δ1 = 8): the δ1-held fits are the free ones, and
        // so are their forms; δ1 of every held fit is 8 to the bit.
        let held = family
            .forms_delta1_held
            .as_ref()
            .expect("every member has a held fit");
        assert_eq!(held.constants.delta1, 8.0);
        for (a, b) in [
            (held.constants.a, 0.97),
            (held.constants.e, 15.0),
            (held.constants.k, 15.0),
        ] {
            assert!((a - b).abs() < 1e-4, "{:?}", held.constants);
        }
        assert_eq!(family.scale.len(), 1);
        assert!(family.scale[0].max_rel < 1e-12, "{:?}", family.scale[0]);
    }

    #[test]
    fn scale_comparison_sees_a_one_percent_offset() {
        let a = synthetic(HarthongCoefficients::paper(0.24), Case::Die, 0.24, 0.0, 1);
        let mut b = a.clone();
        b.points.iter_mut().for_each(|p| p.force *= 1.01);
        let c = compare_scale(&a, &b).unwrap();
        assert!((c.max_rel - 0.01).abs() < 1e-12 && c.points == 40, "{c:?}");
    }
}
