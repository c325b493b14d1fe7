//! The law forms a `law.toml` can carry, and the pair density each reads.
//!
//! Eq. 10 gives the stiffness of a contact from its approach `x = h/R` and a
//! pair density ρ_ij; *which* density is part of the law. The paper forms it
//! as the mean of the two spheres' cell densities (Eq. 5). On the unit cells
//! every sphere has the same cell, so every rule below gives the same ρ_ij
//! there and a form's coefficients are fitted on the cells as Eq. 10's are;
//! the rules differ only in a random packing, where the cell densities
//! scatter (lead seed 5 at ρ = 0.95: ρ_i from 0.87 to 1.03, so two spheres sit
//! at S2's pole and its cap while the packing has 5 % of pores).
//!
//! # Pair densities
//! With `V_i` the volume of sphere `i` (constant) and `V_ci` its radical
//! Voronoi cell:
//! * [`PairDensity::Mean`]: `ρ_ij = (ρ_i + ρ_j)/2`, `ρ_i = V_i/V_ci` (Eq. 5).
//! * [`PairDensity::PairVolume`]: `ρ_ij = (V_i + V_j)/(V_ci + V_cj)`.
//! * [`PairDensity::Neighbourhood`]: `ρ_ij = (ρ̄_i + ρ̄_j)/2` with the
//!   neighbourhood density `ρ̄_i = (V_i + Σ_{k∈C(i)} V_k)/(V_ci + Σ_{k∈C(i)} V_ck)`
//!   over the spheres `C(i)` that overlap sphere `i` (`|x_i − x_k| < r_i + r_k`)
//!   in the current positions. A sphere whose cell is fuller than its
//!   neighbours' shares their pores, as the deformable sphere of the MDEM
//!   flows into the pores next to it rather than into its own cell alone.
//!
//! A wall contact reads `ρ_i` (or `ρ̄_i`), the mirror convention of
//! docs/design.md §2.
//!
//! # Forms
//! | `form` | version | stiffness | ρ_ij |
//! |---|---|---|---|
//! | `eq10` | 1 | Eq. 10 | [`PairDensity::Mean`] (Eq. 5) |
//! | `eq10-neighbourhood` | 1 | Eq. 10 | [`PairDensity::Neighbourhood`] |
//!
//! A reader refuses a form or a version it does not know
//! ([`LawForm::parse`]); a `law.toml` without `form` is `eq10` version 1 (the
//! files written before forms existed).

use std::fmt;

/// How a contact's density ρ_ij is formed from the spheres' cells (module
/// docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PairDensity {
    /// `(ρ_i + ρ_j)/2`, Eq. 5.
    Mean,
    /// `(V_i + V_j)/(V_ci + V_cj)`.
    PairVolume,
    /// `(ρ̄_i + ρ̄_j)/2` over each sphere's overlapping neighbours.
    Neighbourhood,
}

impl PairDensity {
    /// The rule's name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            PairDensity::Mean => "mean",
            PairDensity::PairVolume => "pair-volume",
            PairDensity::Neighbourhood => "neighbourhood",
        }
    }
}

/// A law form a `law.toml` can carry (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum LawForm {
    /// Eq. 10 with the pair density of Eq. 5.
    #[default]
    Eq10,
    /// Eq. 10 with the neighbourhood pair density.
    Eq10Neighbourhood,
}

/// Why a form name or version was refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FormError {
    UnknownForm(String),
    UnknownVersion { form: LawForm, version: u32 },
}

impl fmt::Display for FormError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FormError::UnknownForm(name) => write!(
                f,
                "field `form` = {name:?}: not a law form this densify knows (known: {})",
                LawForm::known()
            ),
            FormError::UnknownVersion { form, version } => write!(
                f,
                "field `form_version` = {version}: form {:?} has version {} only",
                form.name(),
                form.version()
            ),
        }
    }
}

impl LawForm {
    /// Every form, in the order of the report.
    pub const ALL: [LawForm; 2] = [LawForm::Eq10, LawForm::Eq10Neighbourhood];

    /// The form's name in `law.toml` (`form`) and in configs (`law.form`).
    pub fn name(self) -> &'static str {
        match self {
            LawForm::Eq10 => "eq10",
            LawForm::Eq10Neighbourhood => "eq10-neighbourhood",
        }
    }

    /// The version of the form this densify writes and reads.
    pub fn version(self) -> u32 {
        1
    }

    /// The pair density the form's S2 reads.
    pub fn pair_density(self) -> PairDensity {
        match self {
            LawForm::Eq10 => PairDensity::Mean,
            LawForm::Eq10Neighbourhood => PairDensity::Neighbourhood,
        }
    }

    /// The form of `name` (any version), or why not.
    pub fn from_name(name: &str) -> Result<Self, FormError> {
        Self::ALL
            .into_iter()
            .find(|f| f.name() == name)
            .ok_or_else(|| FormError::UnknownForm(name.to_string()))
    }

    /// The form of `name` at `version`, or why not.
    pub fn parse(name: &str, version: u32) -> Result<Self, FormError> {
        let form = Self::from_name(name)?;
        if version != form.version() {
            return Err(FormError::UnknownVersion { form, version });
        }
        Ok(form)
    }

    /// The known forms' names, comma separated (for messages).
    pub fn known() -> String {
        Self::ALL.map(|f| f.name()).join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_form_parses_from_its_own_name_and_version() {
        for form in LawForm::ALL {
            assert_eq!(LawForm::parse(form.name(), form.version()), Ok(form));
        }
    }

    #[test]
    fn an_unknown_form_is_refused_naming_the_field_and_value() {
        let e = LawForm::parse("eq99", 1).unwrap_err().to_string();
        assert!(
            e.contains("`form`") && e.contains("\"eq99\"") && e.contains("eq10"),
            "{e}"
        );
    }

    #[test]
    fn an_unknown_version_is_refused_naming_the_field_and_value() {
        let e = LawForm::parse("eq10", 2).unwrap_err().to_string();
        assert!(
            e.contains("`form_version` = 2") && e.contains("version 1"),
            "{e}"
        );
    }

    #[test]
    fn eq10_reads_the_mean_of_eq5_and_the_new_form_the_neighbourhood() {
        assert_eq!(LawForm::default(), LawForm::Eq10);
        assert_eq!(LawForm::Eq10.pair_density(), PairDensity::Mean);
        assert_eq!(
            LawForm::Eq10Neighbourhood.pair_density(),
            PairDensity::Neighbourhood
        );
    }
}
