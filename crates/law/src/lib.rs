//! # densify-law
//!
//! The analytic side of densify: the contact laws of Harthong et al. (2009) and
//! Storåkers et al. (1997), the relative-density paths of the unit cells they
//! were derived on, the integration of the incremental law along those paths,
//! and the materials (hardening curves and their power-law fit, Eq. 2).
//!
//! Conventions (docs/design.md §2): units mm, N, MPa; `h` is the approach of two
//! sphere centres, `h = 2R − d`; forces are given for one whole contact and
//! usually in the scaled form `F/(K2 R²)` against `x = h/R` (Eq. 9), stiffnesses
//! as `S/(K2 R)`. A sphere–wall contact is the mirror image of a sphere–sphere
//! contact: indentation δ gives `h = 2δ`.
//!
//! Equation numbers are those of Harthong, Jérier, Dorémus, Imbault, Donzé,
//! "Modeling of high-density compaction of granular materials by the Discrete
//! Element Method", Int. J. Solids Struct. 46 (2009) 3357–3364.

pub mod coefficients;
pub mod constants;
pub mod contact_update;
pub mod form;
pub mod harthong;
pub mod integrate;
pub mod material;
pub mod paths;
pub mod polyhedron;
pub mod power_decay;
pub mod power_fit;
pub mod radical_cell;
pub mod roots;
pub mod storakers;

pub use coefficients::{HarthongCoefficients, LawCoefficients, LawFile, LawFileError};
pub use constants::LawConstants;
pub use contact_update::{ContactState, NormalLaw, Update};
pub use form::{LawForm, PairDensity};
pub use harthong::{Harthong, Stiffness, StiffnessCap};
pub use integrate::{
    integrate_path, storakers_path, IntegrateError, PathCurve, PathPoint, PathStop,
};
pub use material::{Elastic, Hardening, Material, MaterialError};
pub use paths::CellPath;
pub use power_decay::{power_exp_integral, PowerDecayCoefficients, PowerExpIntegral};
pub use power_fit::{fit_power_law, PowerFit, PowerFitError, PowerFitRange};
pub use storakers::Storakers;
