//! The LAMMPS engine of the DEM commands (lammps/README.md):
//! `densify dem export-lammps` writes a case, `densify dem compaction
//! --engine lammps` writes it and runs it.
//!
//! 1. The start packing of `--packing` (as `dem compaction`: a lattice, a
//!    jammed random packing or a packing file) and the Harthong law of
//!    `--coeffs` (default Eq. 11 at `--n2`) with K2 and the S2 cap of
//!    `--material` or `--k2`/`--cap`; the plugin forms ρ_ij by Eq. 5, so a
//!    law.toml of another form is refused.
//! 2. densify sets the start up as its DEM does (radical-cell densities,
//!    initially closed contacts preloaded, [`Simulation::new`]).
//! 3. The case ([`densify_dem::lammps::case_files`]): `data.lmp` and
//!    `state.txt` (that start), `law.toml` (the coefficients used) and
//!    `in.lmp` (the readable input script of the same strain path to
//!    `--rho-max` at `--strain-per-step`, [`densify_dem::lammps::input_script`]).
//! 4. `dem compaction --engine lammps` runs it in `DIR/harthong/` on
//!    `--ranks` ranks ([`densify_dem::lammps_run`]) and writes its
//!    `curve.csv` there (densify's columns and `ke_over_elastic`).

use super::dem::{LawArgs, ModeArg};
use crate::CliError;
use clap::Args;
use densify_dem::lammps::{case_files, Cells, Script, STRAIN_PER_STEP};
use densify_dem::lammps_run::{self, LammpsError, Runner};
use densify_dem::{output, BoundaryKind, ContactLaw, LoadMode, Packing, Simulation, SolverOptions};
use densify_law::{LawFile, LawForm};
use std::path::{Path, PathBuf};

/// `--cell-code`: [`densify_dem::lammps::Cells`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CellsArg {
    Densify,
    Voronoi,
}

impl From<CellsArg> for Cells {
    fn from(c: CellsArg) -> Cells {
        match c {
            CellsArg::Densify => Cells::Densify,
            CellsArg::Voronoi => Cells::Voro,
        }
    }
}

/// The options of a LAMMPS case and its run.
#[derive(Args, Clone)]
pub struct LammpsArgs {
    /// LAMMPS: nominal strain per time step on each compressed axis (the
    /// quasi-static rate; the time step is a fifth of the stiffest contact's).
    #[arg(long, default_value_t = STRAIN_PER_STEP)]
    pub strain_per_step: f64,
    /// LAMMPS: thermo rows (curve.csv rows) over the run.
    #[arg(long, default_value_t = 200)]
    pub rows: u64,
    /// LAMMPS: radical cells (and rho) recomputed every this many steps.
    #[arg(long, default_value_t = 1)]
    pub cells_every: u64,
    /// LAMMPS: which code computes the radical cells: densify's own cell
    /// per atom (the same bits on any number of ranks) or LAMMPS's compute
    /// voronoi/atom (voro++).
    #[arg(long, value_enum, default_value_t = CellsArg::Densify)]
    pub cell_code: CellsArg,
    /// LAMMPS: MPI ranks (mpiexec -n N for N > 1).
    #[arg(long, default_value_t = 1)]
    pub ranks: usize,
    /// LAMMPS: the densify plugin (lammps/build.sh); default
    /// $DENSIFY_LAMMPS_PLUGIN, else lammps/build/densify_lammps.so.
    #[arg(long)]
    pub plugin: Option<PathBuf>,
    /// LAMMPS: the lmp program (the lammps wheel's).
    #[arg(long, default_value = "lmp")]
    pub lmp: PathBuf,
}

impl LammpsArgs {
    fn check(&self) -> Result<(), CliError> {
        let bad = |flag: &str, v: String, why: &str| CliError::Input(format!("{flag} {v}: {why}"));
        if !(self.strain_per_step > 0.0 && self.strain_per_step < 1e-2) {
            return Err(bad(
                "--strain-per-step",
                self.strain_per_step.to_string(),
                "must lie in (0, 0.01)",
            ));
        }
        if self.cells_every == 0 {
            return Err(bad("--cells-every", "0".into(), "must be at least 1"));
        }
        if self.rows == 0 {
            return Err(bad("--rows", "0".into(), "must be at least 1"));
        }
        if !(1..=1024).contains(&self.ranks) {
            return Err(bad(
                "--ranks",
                self.ranks.to_string(),
                "must lie in [1, 1024]",
            ));
        }
        Ok(())
    }

    fn runner(&self) -> Runner {
        let plugin = self.plugin.clone().unwrap_or_else(|| {
            std::env::var_os("DENSIFY_LAMMPS_PLUGIN")
                .map(PathBuf::from)
                .unwrap_or_else(|| PathBuf::from("lammps/build/densify_lammps.so"))
        });
        Runner {
            lmp: self.lmp.clone(),
            mpiexec: PathBuf::from("mpiexec"),
            ranks: self.ranks,
            plugin,
        }
    }
}

/// A case ready to write: densify's start and the four files.
pub struct Case {
    pub sim: Simulation,
    pub script: Script,
    pub files: [(&'static str, String); 4],
}

/// Steps 1–3 for `packing`.
pub fn case(
    packing: Packing,
    law: &LawArgs,
    mode: ModeArg,
    rho_max: f64,
    lammps: &LammpsArgs,
) -> Result<Case, CliError> {
    lammps.check()?;
    let constants = law.constants()?;
    let (coefficients, form) = law.coefficients(&constants)?;
    if let Some(why) = form.engine_refusal() {
        return Err(CliError::input(format!(
            "{}: {why}",
            law.coeffs.as_deref().unwrap_or(Path::new("")).display(),
        )));
    }
    if packing.density() >= rho_max {
        return Err(CliError::Input(format!(
            "--rho-max {rho_max}: must exceed the start density {:.4}",
            packing.density()
        )));
    }
    let contact_law = ContactLaw::harthong(&constants, coefficients);
    let sim = Simulation::new(packing, contact_law, SolverOptions::default())?;
    let mode = match mode {
        ModeArg::Hydrostatic => LoadMode::Hydrostatic,
        ModeArg::Die => LoadMode::Die,
    };
    let script = Script {
        cells_every: lammps.cells_every,
        cells: lammps.cell_code.into(),
        ..Script::of(&sim, mode, rho_max, lammps.strain_per_step, lammps.rows)
            .expect("a Harthong law")
    };
    let law_file = LawFile {
        form: LawForm::Eq10,
        form_version: 1,
        material: None,
        n2: Some(constants.n2),
        source: Some(match &law.coeffs {
            Some(p) => format!("densify dem (LAMMPS case): {}", p.display()),
            None => "densify dem (LAMMPS case): the paper's Eq. 11".into(),
        }),
        date: None,
        coefficients,
        std_errors: None,
    };
    let files = case_files(&sim, &law_file.to_toml(), &script);
    Ok(Case { sim, script, files })
}

/// A LAMMPS error for the CLI: a missing program or plugin is input, the rest a failure.
impl From<LammpsError> for CliError {
    fn from(e: LammpsError) -> Self {
        match e {
            LammpsError::NotFound { .. } | LammpsError::Plugin { .. } => CliError::input(e),
            _ => CliError::failed(e),
        }
    }
}

/// `densify dem export-lammps`.
#[derive(Args)]
pub struct ExportLammpsArgs {
    #[command(flatten)]
    start: super::start::StartArgs,
    #[command(flatten)]
    law: LawArgs,
    #[arg(long, value_enum, default_value = "hydrostatic")]
    mode: ModeArg,
    /// Walls (default) or periodic; a packing file carries its own.
    #[arg(long, value_enum)]
    boundary: Option<super::dem::BoundaryArg>,
    /// Stop density, in (0, 1).
    #[arg(long, default_value_t = 0.95)]
    rho_max: f64,
    #[command(flatten)]
    lammps: LammpsArgs,
    #[arg(long, default_value = "lammps_case")]
    out: PathBuf,
}

/// Steps 1–3 of the module docs, into `--out`.
pub fn export_lammps(args: ExportLammpsArgs) -> Result<(), CliError> {
    args.start.check()?;
    check_rho_max(args.rho_max)?;
    let boundary = match args.boundary {
        Some(super::dem::BoundaryArg::Periodic) => BoundaryKind::Periodic,
        _ => BoundaryKind::Walls,
    };
    let (packing, note) = args
        .start
        .packing(boundary, args.boundary.is_some(), args.start.seed)?;
    eprintln!("{note}");
    let c = case(packing, &args.law, args.mode, args.rho_max, &args.lammps)?;
    lammps_run::write_case(&args.out, &c.files)?;
    let closed = c.sim.contacts.iter().filter(|c| c.active).count();
    println!(
        "{}: {} spheres at rho {:.4}, {closed} closed contacts, {} steps; run: cd {} && lmp -in in.lmp -var plugin <densify_lammps.so>",
        args.out.display(),
        c.sim.packing.len(),
        c.sim.packing.density(),
        c.script.steps(&c.sim.packing),
        args.out.display()
    );
    Ok(())
}

pub fn check_rho_max(rho_max: f64) -> Result<(), CliError> {
    if !(rho_max > 0.0 && rho_max < 1.0) {
        return Err(CliError::Input(format!(
            "--rho-max {rho_max}: must lie in (0, 1)"
        )));
    }
    Ok(())
}

/// Step 4: the case of `packing` run in `dir`; returns the curve's rows.
pub fn compaction(
    packing: Packing,
    law: &LawArgs,
    mode: ModeArg,
    rho_max: f64,
    lammps: &LammpsArgs,
    dir: &Path,
) -> Result<Vec<lammps_run::LammpsRecord>, CliError> {
    let c = case(packing, law, mode, rho_max, lammps)?;
    lammps_run::write_case(dir, &c.files)?;
    let runner = lammps.runner();
    let started = std::time::Instant::now();
    let log = lammps_run::run(dir, &runner, &[])?;
    let log_path = dir.join("log.lammps");
    let rows = lammps_run::parse_thermo(&log);
    let r_mean = c.sim.packing.mean_radius();
    let records =
        lammps_run::records(&rows, c.script.mode, r_mean, c.sim.packing.len(), &log_path)?;
    if records.is_empty() {
        return Err(CliError::Failed(format!(
            "{}: no thermo rows of the compaction",
            log_path.display()
        )));
    }
    let curve = lammps_run::curve_csv(&records, c.script.k2, r_mean);
    output::write(&dir.join("curve.csv"), &curve).map_err(CliError::failed)?;
    let last = &records[records.len() - 1];
    eprintln!(
        "  lammps ({} rank{}): {} steps in {:.1} s, {} rows to rho {:.4} (unbalanced {:.1e}, ke/elastic {:.1e}) -> {}",
        runner.ranks,
        if runner.ranks > 1 { "s" } else { "" },
        last.record.step,
        started.elapsed().as_secs_f64(),
        records.len(),
        last.record.rho,
        last.record.unbalanced,
        last.ke_over_elastic,
        dir.join("curve.csv").display()
    );
    Ok(records)
}

/// `densify dem bench --engine lammps`: particle-steps per second of the
/// plugin (densify's radical cells every 1, 10 and 100 steps, voro++'s
/// every 1 and 10) and of LAMMPS's own
/// `granular hertz/material` on densify's benchmark packings
/// ([`densify_dem::bench::packing_of_size`]), on each rank count, with the
/// shares of LAMMPS's Pair and Modify sections (the cells run in Modify).
pub fn bench(
    sizes: &[usize],
    ranks: &[usize],
    steps: u64,
    lammps: &LammpsArgs,
    out: Option<&Path>,
) -> Result<(), CliError> {
    use densify_dem::bench::{harthong, packing_of_size};
    use densify_dem::lammps_run::{hertz_script, parse_timing, BenchCase};
    let header =
        "engine,spheres,ranks,case,steps,seconds,particle_steps_per_s,pair_share,modify_share";
    println!("{header}");
    let mut table = vec![header.to_string()];
    for &n in sizes {
        let packing = packing_of_size(n)?;
        let sim = Simulation::new(packing, harthong(), SolverOptions::default())?;
        let rho_max = (sim.packing.density() + 0.05).min(0.99);
        let script = Script::of(&sim, LoadMode::Hydrostatic, rho_max, STRAIN_PER_STEP, 1)
            .expect("a Harthong law");
        let dir = std::env::temp_dir().join(format!("densify_bench_{}_{n}", std::process::id()));
        let files = case_files(
            &sim,
            &densify_law::LawFile {
                form: LawForm::Eq10,
                form_version: 1,
                material: None,
                n2: Some(0.24),
                source: Some("densify dem bench".into()),
                date: None,
                coefficients: densify_law::LawCoefficients::Eq10(
                    densify_law::HarthongCoefficients::paper(0.24),
                ),
                std_errors: None,
            }
            .to_toml(),
            &script,
        );
        lammps_run::write_case(&dir, &files)?;
        let cases = [
            BenchCase::Densify(Cells::Densify, 1),
            BenchCase::Densify(Cells::Densify, 10),
            BenchCase::Densify(Cells::Densify, 100),
            BenchCase::Densify(Cells::Voro, 1),
            BenchCase::Densify(Cells::Voro, 10),
            BenchCase::Hertz,
        ];
        for &r in ranks {
            let runner = Runner {
                ranks: r,
                ..lammps.runner()
            };
            for case in cases {
                let (name, text) = match case {
                    BenchCase::Densify(cells, cells_every) => (
                        match cells {
                            Cells::Densify => format!("densify_cells_every_{cells_every}"),
                            Cells::Voro => format!("densify_voronoi_every_{cells_every}"),
                        },
                        densify_dem::lammps::input_script(
                            &sim.packing,
                            &Script {
                                cells_every,
                                cells,
                                ..script.clone()
                            },
                        ),
                    ),
                    BenchCase::Hertz => (
                        "granular_hertz_material".into(),
                        hertz_script(&sim.packing, &script),
                    ),
                };
                output::write(&dir.join("in.lmp"), &text).map_err(CliError::failed)?;
                let log = lammps_run::run(
                    &dir,
                    &runner,
                    &[("steps", steps.to_string()), ("every", steps.to_string())],
                )?;
                let t = parse_timing(&log).ok_or_else(|| {
                    CliError::Failed(format!("{}: no timing", dir.join("log.lammps").display()))
                })?;
                let row = format!(
                    "lammps,{},{r},{name},{},{:.3},{:.4e},{:.3},{:.3}",
                    t.atoms,
                    t.steps,
                    t.seconds,
                    (t.atoms * t.steps) as f64 / t.seconds,
                    t.pair / t.seconds,
                    t.modify / t.seconds
                );
                println!("{row}");
                table.push(row);
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    if let Some(path) = out {
        output::write(path, &(table.join("\n") + "\n"))
            .map_err(|e| CliError::failed(format!("--out {e}")))?;
    }
    Ok(())
}
