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
//! | `power-decay` | 1 | [`crate::power_decay`]: `a x^m e^{bx} + c x` + Eq. 13 × `e^{−c2 x}` | [`PairDensity::Mean`] (Eq. 5) |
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
    /// The power-law S1 and the approach-decayed S2 of
    /// [`crate::power_decay`], with the pair density of Eq. 5.
    PowerDecay,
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
    pub const ALL: [LawForm; 3] = [
        LawForm::Eq10,
        LawForm::Eq10Neighbourhood,
        LawForm::PowerDecay,
    ];

    /// The form's name in `law.toml` (`form`) and in configs (`law.form`).
    pub fn name(self) -> &'static str {
        match self {
            LawForm::Eq10 => "eq10",
            LawForm::Eq10Neighbourhood => "eq10-neighbourhood",
            LawForm::PowerDecay => "power-decay",
        }
    }

    /// The names of the coefficients the form's `[coefficients]` holds.
    pub fn coefficient_names(self) -> &'static [&'static str] {
        match self {
            LawForm::Eq10 | LawForm::Eq10Neighbourhood => &crate::HarthongCoefficients::NAMES,
            LawForm::PowerDecay => &crate::power_decay::PowerDecayCoefficients::NAMES,
        }
    }

    /// Whether the stiffness is Eq. 10 (the forms differ only in ρ_ij).
    pub fn is_eq10(self) -> bool {
        self.coefficient_names() == crate::HarthongCoefficients::NAMES
    }

    /// The version of the form this densify writes and reads.
    pub fn version(self) -> u32 {
        1
    }

    /// The pair density the form's S2 reads.
    pub fn pair_density(self) -> PairDensity {
        match self {
            LawForm::Eq10 | LawForm::PowerDecay => PairDensity::Mean,
            LawForm::Eq10Neighbourhood => PairDensity::Neighbourhood,
        }
    }

    /// Why the C ABI (crates/law-capi) and the LAMMPS plugin do not take
    /// this form, naming the field and value; `None` for `eq10`, the one
    /// they carry (the plugin forms ρ_ij by Eq. 5, and its equality with
    /// densify's DEM, docs/design.md §12, is measured for Eq. 10 alone).
    pub fn engine_refusal(self) -> Option<String> {
        let why = match self {
            LawForm::Eq10 => return None,
            LawForm::Eq10Neighbourhood => "the LAMMPS plugin forms the pair density by Eq. 5 only",
            LawForm::PowerDecay => {
                "the C ABI and the LAMMPS plugin carry Eq. 10's stiffness only \
                 (this form runs in `densify dem compaction --coeffs`)"
            }
        };
        Some(format!(
            "field `form` = {:?}: {why} (form {:?})",
            self.name(),
            LawForm::Eq10.name()
        ))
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
        assert_eq!(LawForm::PowerDecay.pair_density(), PairDensity::Mean);
    }

    #[test]
    fn only_eq10_goes_to_the_c_abi_and_the_others_are_refused_by_name() {
        assert_eq!(LawForm::Eq10.engine_refusal(), None);
        for form in [LawForm::Eq10Neighbourhood, LawForm::PowerDecay] {
            let e = form.engine_refusal().unwrap();
            assert!(e.contains(&format!("`form` = {:?}", form.name())), "{e}");
        }
    }

    #[test]
    fn each_form_names_the_coefficients_of_its_stiffness() {
        assert!(LawForm::Eq10.is_eq10() && LawForm::Eq10Neighbourhood.is_eq10());
        assert!(!LawForm::PowerDecay.is_eq10());
        assert_eq!(
            LawForm::PowerDecay.coefficient_names(),
            ["a", "m", "b", "c", "alpha2", "c2"]
        );
        assert_eq!(LawForm::parse("power-decay", 1), Ok(LawForm::PowerDecay));
    }
}
