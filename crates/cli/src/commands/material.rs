//! `densify material ...`: material files and their power-law fit (Eq. 2).

use crate::CliError;
use clap::Subcommand;
use densify_law::{fit_power_law, Material, PowerFitRange};
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum MaterialCmd {
    /// Fit sigma = K2 eps^n2 (Eq. 2) to a material's uniaxial curve by least
    /// squares in log-log over a range of total strain, and print K2 and n2.
    ///
    /// Example: densify material fit-power calibration/materials/lead.toml --json
    FitPower {
        /// Material TOML file.
        material: PathBuf,
        /// Print JSON (keys `K2`, `n2`, `rms_log_residual`, `range`).
        #[arg(long)]
        json: bool,
        /// Smallest total strain of the fit range.
        #[arg(long, default_value_t = PowerFitRange::default().eps_min)]
        eps_min: f64,
        /// Largest total strain of the fit range.
        #[arg(long, default_value_t = PowerFitRange::default().eps_max)]
        eps_max: f64,
    },
}

pub fn run(cmd: MaterialCmd) -> Result<(), CliError> {
    match cmd {
        MaterialCmd::FitPower {
            material,
            json,
            eps_min,
            eps_max,
        } => {
            let m = Material::read(&material).map_err(CliError::input)?;
            let range = PowerFitRange {
                eps_min,
                eps_max,
                ..PowerFitRange::default()
            };
            let fit = fit_power_law(&m, range).map_err(CliError::input)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&fit).map_err(CliError::failed)?
                );
            } else {
                println!("material: {}", m.name);
                println!("K2 = {:.4} MPa", fit.k2);
                println!("n2 = {:.4}", fit.n2);
                println!(
                    "fit: ln sigma vs ln eps, {} log-spaced total strains in [{}, {}], rms residual {:.2e}",
                    range.samples, range.eps_min, range.eps_max, fit.rms_log_residual
                );
            }
            Ok(())
        }
    }
}
