//! `densify dem export-lammps`: the start of a `densify dem compaction` run
//! as a LAMMPS case for the densify plugin (lammps/README.md).
//!
//! 1. The start packing of `--packing` (as `dem compaction`: a lattice, a
//!    jammed random packing or a packing file) and the Harthong law of
//!    `--coeffs` (default Eq. 11 at `--n2`) with K2 and the S2 cap of
//!    `--material` or `--k2`/`--cap`.
//! 2. densify sets the start up as its DEM does (radical-cell densities,
//!    initially closed contacts preloaded, [`Simulation::new`]).
//! 3. `--out DIR` receives `data.lmp` and `state.txt` (that start,
//!    [`densify_dem::lammps`]), `law.toml` (the coefficients used) and
//!    `in.lmp` (the readable input script of the same strain path to
//!    `--rho-max`, [`densify_dem::lammps::input_script`]).

use super::dem::{BoundaryArg, LawArgs, ModeArg};
use super::start::StartArgs;
use crate::CliError;
use clap::Args;
use densify_dem::lammps::{case_files, Script};
use densify_dem::{output, BoundaryKind, ContactLaw, LoadMode, Simulation, SolverOptions};
use densify_law::{LawFile, StiffnessCap};
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct ExportLammpsArgs {
    #[command(flatten)]
    start: StartArgs,
    #[command(flatten)]
    law: LawArgs,
    #[arg(long, value_enum, default_value = "hydrostatic")]
    mode: ModeArg,
    /// Walls (default) or periodic; a packing file carries its own.
    #[arg(long, value_enum)]
    boundary: Option<BoundaryArg>,
    /// Stop density, in (0, 1).
    #[arg(long, default_value_t = 0.95)]
    rho_max: f64,
    /// Time steps of the LAMMPS run (the strain rate is the total strain over them).
    #[arg(long, default_value_t = 200_000)]
    steps: u64,
    #[arg(long, default_value = "lammps_case")]
    out: PathBuf,
}

/// Steps 1–3 of the module docs.
pub fn export_lammps(args: ExportLammpsArgs) -> Result<(), CliError> {
    args.start.check()?;
    let bad = |flag: &str, v: String, why: &str| CliError::Input(format!("{flag} {v}: {why}"));
    if !(args.rho_max > 0.0 && args.rho_max < 1.0) {
        return Err(bad(
            "--rho-max",
            args.rho_max.to_string(),
            "must lie in (0, 1)",
        ));
    }
    if args.steps == 0 {
        return Err(bad("--steps", "0".into(), "must be at least 1"));
    }
    let constants = args.law.constants()?;
    let (coefficients, form) = args.law.coefficients(&constants)?;
    if let Some(why) = form.engine_refusal() {
        return Err(CliError::input(format!(
            "{}: {why}",
            args.law
                .coeffs
                .as_deref()
                .unwrap_or(Path::new(""))
                .display(),
        )));
    }
    let boundary = match args.boundary {
        Some(BoundaryArg::Periodic) => BoundaryKind::Periodic,
        _ => BoundaryKind::Walls,
    };
    let (packing, note) = args
        .start
        .packing(boundary, args.boundary.is_some(), args.start.seed)?;
    eprintln!("{note}");
    if packing.density() >= args.rho_max {
        return Err(bad(
            "--rho-max",
            args.rho_max.to_string(),
            &format!("must exceed the start density {:.4}", packing.density()),
        ));
    }
    let law = ContactLaw::harthong(&constants, coefficients);
    let sim = Simulation::new(packing, law, SolverOptions::default())?;
    let mode = match args.mode {
        ModeArg::Hydrostatic => LoadMode::Hydrostatic,
        ModeArg::Die => LoadMode::Die,
    };
    let script = Script {
        mode,
        rho_max: args.rho_max,
        k2: constants.k2,
        cap: match constants.cap {
            StiffnessCap::Scaled(c) => Some(c),
            StiffnessCap::None => None,
        },
        steps: args.steps,
        every: (args.steps / 100).max(1),
    };
    let law_file = LawFile {
        form: densify_law::LawForm::Eq10,
        form_version: 1,
        material: None,
        n2: Some(constants.n2),
        source: Some(match &args.law.coeffs {
            Some(p) => format!("densify dem export-lammps: {}", p.display()),
            None => "densify dem export-lammps: the paper's Eq. 11".into(),
        }),
        date: None,
        coefficients,
        std_errors: None,
    };
    for (name, text) in case_files(&sim, &law_file.to_toml(), &script) {
        output::write(&args.out.join(name), &text)
            .map_err(|e| CliError::failed(format!("--out {e}")))?;
    }
    let closed = sim.contacts.iter().filter(|c| c.active).count();
    println!(
        "{}: {} spheres at rho {:.4}, {closed} closed contacts; run: cd {} && lmp -in in.lmp -var plugin <densify_lammps.so>",
        args.out.display(),
        sim.packing.len(),
        sim.packing.density(),
        args.out.display()
    );
    Ok(())
}
