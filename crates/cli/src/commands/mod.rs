//! One module per `densify` subcommand.

pub mod dem;
pub mod dem_lammps;
pub mod fem;
pub mod fem_cells;
pub mod fit;
pub mod law;
pub mod material;
pub mod mdem;
pub mod mdem_compare;
pub mod mdem_diff;
pub mod mesh;
pub mod start;

/// `--form NAME`: a law form of `densify_law::form` by its name.
pub(crate) fn parse_form(s: &str) -> Result<densify_law::LawForm, String> {
    use densify_law::LawForm;
    LawForm::from_name(s)
        .map_err(|_| format!("{s:?} is not a law form (known: {})", LawForm::known()))
}

/// `--pair-density NAME`: a pair-density rule of `densify_law::form`.
pub(crate) fn parse_pair_density(s: &str) -> Result<densify_law::PairDensity, String> {
    use densify_law::PairDensity;
    let all = [
        PairDensity::Mean,
        PairDensity::PairVolume,
        PairDensity::Neighbourhood,
    ];
    all.into_iter().find(|p| p.name() == s).ok_or_else(|| {
        format!(
            "{s:?} is not a pair density (known: {})",
            all.map(PairDensity::name).join(", ")
        )
    })
}
