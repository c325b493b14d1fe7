//! # densify-fit
//!
//! Calibration of the Harthong contact law (Eq. 10) to FE unit-cell curves:
//! θ = (α1, β1, γ1, δ1, α2) fitted to the SC simple, die and hydrostatic curves
//! of one material by Levenberg–Marquardt (an argmin `Solver`) after a
//! Nelder–Mead multi-start, with standard errors and correlations, a second
//! fit with δ1 held at the paper's 8, and the errors of both fits and of the
//! paper's law (Eq. 11) per case and per h/R bin on the same points; the fit
//! of the `power-decay` form; the n2 family of the paper's Fig. 6 with its
//! functional forms (Eq. 11 for Eq. 10, and forms of `power-decay`); the
//! scale-independence check of Eq. 9.
//!
//! One file per concern: [`curves`] reads FE curves, [`model`] is the law
//! along the paths with its Jacobian, [`levenberg_marquardt`] the solver,
//! [`calibrate`] the fit and its statistics, [`power_decay`] the fit of the
//! `power-decay` form, [`family`] the n2 family and the scale check,
//! [`power_decay_family`] the `power-decay` forms in n2, [`report`] the output
//! files.

pub mod calibrate;
pub mod curves;
pub mod family;
pub mod levenberg_marquardt;
pub mod model;
pub mod power_decay;
pub mod power_decay_family;
pub mod report;

pub use calibrate::{
    calibrate, BinStats, Calibration, CaseStats, FitError, FitSettings, StartReport, BIN_WIDTH,
    PAPER_DELTA1, RMS_TARGET,
};
pub use curves::{find_curves, Case, CurveError, FeCurve, FePoint, RunMeta};
pub use family::{
    fit_family, fit_forms, Family, FamilyError, FormFit, FunctionalForms, Reference,
    ScaleComparison,
};
pub use levenberg_marquardt::{LevenbergMarquardt, LmState};
pub use model::{CaseData, FitProblem, Parametrisation};
pub use power_decay::{calibrate_power_decay, power_decay_case_stats, PowerDecayCalibration};
pub use power_decay_family::{
    fit_power_decay_family, fit_power_decay_forms, FittedForm, JointForms, PowerDecayFamily,
    PowerDecayForms, Shape, POWER_DECAY_SHAPES,
};
pub use report::{write_family_outputs, write_outputs, CurveRow, FamilyJson, FitJson, ReportError};
