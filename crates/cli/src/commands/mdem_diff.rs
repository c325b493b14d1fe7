//! `densify mdem diff`: two MDEM runs of one packing against each other, for
//! a mesh-sensitivity or settings study (docs/notes/packing_history.md, "Mesh
//! sensitivity"): per density, a `curve.csv` column of each run and
//! `B/A − 1` ([`densify_dem::validation::relative_difference`], linear
//! interpolation between states; empty outside either run).
//!
//! Output on stdout: CSV `rho,A,B,rel_diff` (A = `--run`, B = `--against`).

use crate::CliError;
use clap::Args;
use densify_dem::validation::{relative_difference, Curve};
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct DiffArgs {
    /// The reference run's folder (its curve.csv), A.
    #[arg(long)]
    run: PathBuf,
    /// The other run's folder, B.
    #[arg(long)]
    against: PathBuf,
    /// The curve.csv column compared.
    #[arg(long, default_value = "F_wall_over_K2R2")]
    column: String,
    /// Densities of the table.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.5,0.6,0.7,0.8,0.9,0.95"
    )]
    at: Vec<f64>,
}

fn curve(dir: &Path, column: &str) -> Result<Curve, CliError> {
    let path = dir.join("curve.csv");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| CliError::Input(format!("{}: {e}", path.display())))?;
    Curve::from_csv(&text, column, &path.display().to_string()).map_err(CliError::input)
}

pub fn diff(args: DiffArgs) -> Result<(), CliError> {
    if let Some(&rho) = args.at.iter().find(|r| !(**r > 0.0 && **r < 1.0)) {
        return Err(CliError::Input(format!(
            "--at {rho}: densities must lie in (0, 1)"
        )));
    }
    let a = curve(&args.run, &args.column)?;
    let b = curve(&args.against, &args.column)?;
    let cell = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.6}"));
    println!("rho,A,B,rel_diff");
    for &rho in &args.at {
        println!(
            "{rho},{},{},{}",
            cell(a.at(rho)),
            cell(b.at(rho)),
            cell(relative_difference(&a, &b, rho))
        );
    }
    Ok(())
}
