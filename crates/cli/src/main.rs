//! `densify`: the command-line front end of the workbench.
//!
//! Each subcommand lives in its own module under `commands/` and returns a
//! [`CliError`]; `main` prints it on one line and exits with its code
//! (2 for bad input, 1 for a failed or drifting computation).

mod calibrate;
mod commands;
mod error;
mod files;
mod plot;
mod progress;

use clap::{error::ErrorKind, Parser, Subcommand};
use std::process::ExitCode;

pub use error::CliError;

/// densify: contact laws for the high-density compaction of metal powders
/// (Harthong et al. 2009), from finite-element unit cells to DEM.
///
/// Units are mm, N, MPa and s everywhere.
#[derive(Parser)]
#[command(name = "densify", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The main job: material → FE unit cells → fitted law → DEM check → report.
    Calibrate(calibrate::CalibrateArgs),
    /// DEM compaction with the Voronoi-density contact law (paper §5).
    #[command(subcommand)]
    Dem(commands::dem::DemCmd),
    /// Evaluate the contact laws (Harthong Eq. 10, Storåkers Eq. 14) along unit-cell paths.
    #[command(subcommand)]
    Law(commands::law::LawCmd),
    /// Inspect material files and fit the power law sigma = K2 eps^n2 (Eq. 2).
    #[command(subcommand)]
    Material(commands::material::MaterialCmd),
    /// Unit-cell meshes: generate with gmsh, inspect, convert to VTU/INP.
    #[command(subcommand)]
    Mesh(commands::mesh::MeshCmd),
    /// MDEM unit cells: finite-strain J2 plasticity between rigid planes (Harthong et al. 2009, §3).
    #[command(subcommand)]
    Fem(commands::fem::FemCmd),
    /// Calibrate the Harthong law (Eq. 10) to FE unit-cell curves, per material or as the n2 family.
    Fit(commands::fit::FitCmd),
    /// MDEM of packings: many deformable spheres in frictionless contact between rigid walls (paper §5, Fig. 12).
    #[command(subcommand)]
    Mdem(commands::mdem::MdemCmd),
}

fn main() -> ExitCode {
    // The element loops of `densify fem` run in place on this thread and one
    // more, instead of waking the pool at every evaluation (crate densify-fem,
    // `assembly` docs, "Threads"); the pool cannot exist yet.
    if let Err(e) = densify_fem::assembly::join_global_pool() {
        eprintln!("warning: the main thread could not join the thread pool: {e}");
    }
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return clap_exit(e),
    };
    let result = match cli.command {
        Command::Calibrate(args) => calibrate::run(args),
        Command::Dem(cmd) => commands::dem::run(cmd),
        Command::Law(cmd) => commands::law::run(cmd),
        Command::Material(cmd) => commands::material::run(cmd),
        Command::Mesh(cmd) => commands::mesh::run(cmd),
        Command::Fem(cmd) => commands::fem::run(cmd),
        Command::Mdem(cmd) => commands::mdem::run(cmd),
        Command::Fit(cmd) => commands::fit::run(cmd),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// Help and version go to stdout as usual; a usage error is printed on one
/// line (clap's first line, which names the argument and value) with exit code 2.
fn clap_exit(e: clap::Error) -> ExitCode {
    match e.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            ExitCode::SUCCESS
        }
        _ => {
            let rendered = e.render().to_string();
            eprintln!(
                "{}",
                rendered.lines().next().unwrap_or("error: bad arguments")
            );
            ExitCode::from(2)
        }
    }
}
