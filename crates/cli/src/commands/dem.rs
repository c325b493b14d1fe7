//! `densify dem compaction`: DEM compaction of a lattice or a jammed random
//! packing with the Harthong (Eq. 10) and/or Storåkers (Eq. 14) law.
//!
//! The start is a touching lattice (`--packing sc|bcc|fcc`), a jammed random
//! packing (`--packing random`), or any other value of `--packing`: the path
//! of a packing file ([`densify_dem::packing_file`]), e.g. the
//! `start_packing.csv` of an earlier run, which then repeats bit for bit.
//!
//! Output layout under `--out DIR` (folders created as needed):
//! `DIR/start_packing.csv` (the start, as a packing file), `DIR/<law>/curve.csv`,
//! `contacts.csv` and, with `--vtk`, `vtk/state_NNNN.vtp` (spheres),
//! `vtk/walls_NNNN.vtp` (walls, or the periodic cell's outline) and
//! `vtk/states.pvd` (the series for ParaView; [`densify_dem::output`]); with
//! `--seeds K > 1` one `DIR/seed_S/` per seed holding its `start_packing.csv`
//! and `<law>/` folders, and `DIR/summary.csv` with the overlaps at
//! `--report-rho`; `DIR/force.png` plots the wall force against density for
//! the laws run (first seed).

use super::start::{PackingArg, StartArgs};
use crate::plot::{LineChart, Series, Style};
use crate::CliError;
use clap::{Args, Subcommand, ValueEnum};
use densify_dem::output::{self, at_density};
use densify_dem::{
    packing_file, BoundaryKind, Compaction, ContactLaw, DemError, LoadMode, Packing, PairDensity,
    Record, Simulation, SolverOptions, Stop,
};
use densify_law::{
    fit_power_law, HarthongCoefficients, LawCoefficients, LawConstants, LawFile, LawForm, Material,
    PowerFitRange, StiffnessCap,
};
use std::path::{Path, PathBuf};

#[derive(Subcommand)]
pub enum DemCmd {
    /// Strain-controlled quasi-static compaction; writes curve.csv per law.
    ///
    /// Example: densify dem compaction --packing random --n 15 --radius 0.19 --law both --seeds 10
    Compaction(CompactionArgs),
    /// The start of a compaction as a LAMMPS case for the densify plugin:
    /// data.lmp, state.txt, law.toml and a readable in.lmp.
    ///
    /// Example: densify dem export-lammps --packing random --n 1000 --coeffs law.toml --k2 20.26 --out case
    ExportLammps(super::dem_lammps::ExportLammpsArgs),
    /// Throughput: radical cells/s, Hertz and Harthong steps/s and particle-steps/s.
    ///
    /// Example: densify dem bench --sizes 15,1000,10000 --threads 1,2
    Bench(BenchArgs),
}

#[derive(Args)]
pub struct BenchArgs {
    /// Sphere counts: 15 is the jammed 15-sphere box (walls), larger counts the
    /// dense periodic FCC-based packing of 4c³ spheres with c nearest.
    #[arg(long, value_delimiter = ',', default_value = "15,1000,10000")]
    sizes: Vec<usize>,
    /// Thread counts to measure.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    threads: Vec<usize>,
    /// Timed repetitions per figure (the best is kept).
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Tolerance of the incremental cell update measured beside the exact
    /// Harthong rate (fraction of R; 0 to skip).
    #[arg(long, default_value_t = 1e-3)]
    cell_tol: f64,
    /// Also write the table to this CSV file (its folder is created).
    #[arg(long)]
    out: Option<PathBuf>,
    /// densify's DEM, or LAMMPS with the plugin (and its own granular
    /// hertz/material as the ceiling), on --ranks ranks.
    #[arg(long, value_enum, default_value = "densify")]
    engine: EngineArg,
    /// LAMMPS: the rank counts to measure.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    ranks_list: Vec<usize>,
    /// LAMMPS: time steps per timed run.
    #[arg(long, default_value_t = 200)]
    bench_steps: u64,
    #[command(flatten)]
    lammps: super::dem_lammps::LammpsArgs,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
pub enum LawChoice {
    Harthong,
    Storakers,
    Both,
}

/// The DEM engine of `dem compaction`.
#[derive(Clone, Copy, PartialEq, ValueEnum)]
pub enum EngineArg {
    /// densify's quasi-static DEM (relaxed load steps).
    Densify,
    /// LAMMPS with the densify plugin: damped dynamics at a constant strain
    /// rate (lammps/README.md); the Harthong law of Eq. 5's pair density only.
    Lammps,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
pub enum ModeArg {
    Hydrostatic,
    Die,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
pub enum BoundaryArg {
    Walls,
    Periodic,
}

#[derive(Args)]
pub struct CompactionArgs {
    #[command(flatten)]
    start: StartArgs,
    /// Number of consecutive seeds to run (random packings).
    #[arg(long, default_value_t = 1)]
    seeds: u64,
    #[arg(long, value_enum, default_value = "harthong")]
    law: LawChoice,
    #[command(flatten)]
    coefficients: LawArgs,
    #[arg(long, value_enum, default_value = "hydrostatic")]
    mode: ModeArg,
    /// Walls (default) or periodic; a packing file carries its own, which
    /// this must match if given.
    #[arg(long, value_enum)]
    boundary: Option<BoundaryArg>,
    /// The pair density ρ_ij of the Harthong law: mean (Eq. 5), pair-volume
    /// or neighbourhood (docs/design.md §3). Default: the one of the
    /// --coeffs file's form, else mean; given, it replaces the form's.
    #[arg(long, value_parser = super::parse_pair_density)]
    pair_density: Option<PairDensity>,
    /// Stop density, in (0, 1).
    #[arg(long, default_value_t = 0.95)]
    rho_max: f64,
    /// Unbalanced-force ratio below which a state is recorded.
    #[arg(long, default_value_t = 1e-3)]
    tol: f64,
    /// Nominal strain increment per load step.
    #[arg(long, default_value_t = 1e-3)]
    strain_step: f64,
    /// Density at which the overlaps are summarised.
    #[arg(long, default_value_t = 0.85)]
    report_rho: f64,
    /// Incremental cell update: recompute only cells whose sphere or cutting
    /// neighbours moved more than this fraction of R (0: every cell, every step).
    #[arg(long, default_value_t = 0.0)]
    cell_tol: f64,
    /// Write the VTK files of every recorded state (spheres and walls) and
    /// the ParaView collection vtk/states.pvd.
    #[arg(long)]
    vtk: bool,
    /// The engine: densify's DEM or LAMMPS with the densify plugin (the
    /// case and its run in DIR/harthong/, on --ranks ranks).
    #[arg(long, value_enum, default_value = "densify")]
    engine: EngineArg,
    #[command(flatten)]
    lammps: super::dem_lammps::LammpsArgs,
    #[arg(long, default_value = "dem_out")]
    out: PathBuf,
}

pub fn run(cmd: DemCmd) -> Result<(), CliError> {
    match cmd {
        DemCmd::Compaction(args) => compaction(args),
        DemCmd::Bench(args) => bench(args),
        DemCmd::ExportLammps(args) => super::dem_lammps::export_lammps(args),
    }
}

/// `densify dem bench`: the benchmark table of [`densify_dem::bench`].
fn bench(args: BenchArgs) -> Result<(), CliError> {
    use densify_dem::bench::{measure, packing_of_size, Plan, Row};
    if let Some(&n) = args.sizes.iter().find(|&&n| n == 0 || n > 2_000_000) {
        return Err(input("--sizes", n, "each size must lie in [1, 2000000]"));
    }
    if let Some(&t) = args.threads.iter().find(|&&t| t == 0 || t > 256) {
        return Err(input(
            "--threads",
            t,
            "each thread count must lie in [1, 256]",
        ));
    }
    if args.repeats == 0 {
        return Err(input("--repeats", 0, "must be at least 1"));
    }
    if args.engine == EngineArg::Lammps {
        if let Some(&r) = args.ranks_list.iter().find(|&&r| r == 0 || r > 1024) {
            return Err(input(
                "--ranks-list",
                r,
                "each rank count must lie in [1, 1024]",
            ));
        }
        if args.bench_steps == 0 {
            return Err(input("--bench-steps", 0, "must be at least 1"));
        }
        return super::dem_lammps::bench(
            &args.sizes,
            &args.ranks_list,
            args.bench_steps,
            &args.lammps,
            args.out.as_deref(),
        );
    }
    if !(args.cell_tol >= 0.0 && args.cell_tol <= 0.1) {
        return Err(input("--cell-tol", args.cell_tol, "must lie in [0, 0.1]"));
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "# load average before: {}",
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    let packings = args
        .sizes
        .iter()
        .map(|&n| packing_of_size(n))
        .collect::<Result<Vec<_>, _>>()?;
    let plan = Plan {
        repeats: args.repeats,
        incremental: (args.cell_tol > 0.0).then_some(args.cell_tol),
        ..Plan::default()
    };
    let mut table = vec![Row::HEADER.to_string()];
    println!("{}", Row::HEADER);
    for &threads in &args.threads {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(CliError::failed)?;
        for p in &packings {
            let row = pool.install(|| measure(p, threads, plan))?;
            println!("{}", row.csv());
            table.push(row.csv());
        }
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "# load average after: {}",
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    if let Some(path) = &args.out {
        output::write(path, &(table.join("\n") + "\n"))
            .map_err(|e| CliError::failed(format!("--out {e}")))?;
    }
    Ok(())
}

/// A DEM error met during a run: a bad option is input, anything else a failure.
impl From<DemError> for CliError {
    fn from(e: DemError) -> Self {
        match e {
            DemError::BadOption { .. } => CliError::input(e),
            _ => CliError::failed(e),
        }
    }
}

fn input(flag: &str, value: impl std::fmt::Display, why: &str) -> CliError {
    CliError::Input(format!("{flag} {value}: {why}"))
}

fn check(args: &CompactionArgs) -> Result<(), CliError> {
    args.start.check()?;
    if !(args.rho_max > 0.0 && args.rho_max < 1.0) {
        return Err(input("--rho-max", args.rho_max, "must lie in (0, 1)"));
    }
    args.coefficients.constants()?;
    if args.seeds == 0 {
        return Err(input("--seeds", args.seeds, "must be >= 1"));
    }
    if !(args.cell_tol >= 0.0 && args.cell_tol <= 0.1) {
        return Err(input("--cell-tol", args.cell_tol, "must lie in [0, 0.1]"));
    }
    Ok(())
}

/// K2 and n2 of a material file's power-law fit (Eq. 2) and the S2 cap of
/// its bulk modulus.
pub fn material_file_constants(path: &Path) -> Result<LawConstants, CliError> {
    let m = Material::read(path).map_err(CliError::input)?;
    let fit = fit_power_law(&m, PowerFitRange::default()).map_err(CliError::input)?;
    Ok(LawConstants::of(&m, &fit))
}

/// The law options of the DEM commands (`dem compaction`, `dem
/// export-lammps`): the Harthong coefficients and the material constants.
#[derive(Args)]
pub struct LawArgs {
    /// A law.toml with fitted Harthong coefficients (default: the paper's Eq. 11 at --n2).
    #[arg(long)]
    pub coeffs: Option<PathBuf>,
    /// K2 of the power law (MPa).
    #[arg(long, default_value_t = 20.5)]
    pub k2: f64,
    /// n2 of the power law.
    #[arg(long, default_value_t = 0.24)]
    pub n2: f64,
    /// Cap on S2/(K2 R); default the bulk modulus of lead, E/(3(1−2ν))/K2 with E = 10000, ν = 0.435.
    #[arg(long)]
    pub cap: Option<f64>,
    /// Material file: K2 and n2 from its power-law fit (Eq. 2) and the S2
    /// cap from its bulk modulus, instead of --k2, --n2 and --cap.
    #[arg(long, conflicts_with_all = ["k2", "n2", "cap"])]
    pub material: Option<PathBuf>,
}

impl LawArgs {
    /// K2, n2 and the S2 cap of `--material`, else of `--k2`, `--n2` and
    /// `--cap` (default: lead's bulk modulus).
    pub fn constants(&self) -> Result<LawConstants, CliError> {
        if let Some(path) = &self.material {
            return material_file_constants(path);
        }
        let (k2, n2) = (self.k2, self.n2);
        if !(k2 > 0.0 && k2.is_finite()) {
            return Err(input("--k2", k2, "must be > 0"));
        }
        if !(0.0..=1.0).contains(&n2) {
            return Err(input("--n2", n2, "must lie in [0, 1]"));
        }
        let cap = match self.cap {
            Some(c) if c.is_nan() || c <= 0.0 => return Err(input("--cap", c, "must be > 0")),
            Some(c) => StiffnessCap::Scaled(c),
            None => StiffnessCap::bulk_modulus(10_000.0, 0.435, k2),
        };
        Ok(LawConstants { k2, n2, cap })
    }

    /// The `--coeffs` file, if any.
    pub fn law_file(&self) -> Result<Option<LawFile>, CliError> {
        self.coeffs
            .as_deref()
            .map(|p| LawFile::read(p).map_err(CliError::input))
            .transpose()
    }

    /// The coefficients and form of `--coeffs` (any form), else the paper's
    /// (Eq. 11 at n2 of `constants`) in Eq. 10's form.
    pub fn coefficients(
        &self,
        constants: &LawConstants,
    ) -> Result<(LawCoefficients, LawForm), CliError> {
        Ok(match self.law_file()? {
            Some(f) => (f.coefficients, f.form),
            None => (
                HarthongCoefficients::paper(constants.n2).into(),
                LawForm::Eq10,
            ),
        })
    }
}

fn laws(args: &CompactionArgs) -> Result<Vec<ContactLaw>, CliError> {
    let constants = args.coefficients.constants()?;
    let harthong = ContactLaw::harthong(&constants, args.coefficients.coefficients(&constants)?.0);
    let storakers = ContactLaw::storakers(&constants);
    Ok(match args.law {
        LawChoice::Harthong => vec![harthong],
        LawChoice::Storakers => vec![storakers],
        LawChoice::Both => vec![harthong, storakers],
    })
}

/// `--pair-density`, else that of the form of the `--coeffs` file, else
/// Eq. 5's mean.
fn pair_density(args: &CompactionArgs) -> Result<PairDensity, CliError> {
    Ok(match args.pair_density {
        Some(rule) => rule,
        None => args
            .coefficients
            .law_file()?
            .map_or(PairDensity::Mean, |f| f.form.pair_density()),
    })
}

/// `--boundary`, walls by default.
fn boundary(args: &CompactionArgs) -> BoundaryKind {
    match args.boundary {
        Some(BoundaryArg::Periodic) => BoundaryKind::Periodic,
        Some(BoundaryArg::Walls) | None => BoundaryKind::Walls,
    }
}

/// The start packing of `--packing` with the run's boundary.
fn start_packing(args: &CompactionArgs, seed: u64) -> Result<(Packing, String), CliError> {
    args.start
        .packing(boundary(args), args.boundary.is_some(), seed)
}

/// One compaction run, writing its files into `dir`.
fn run_one(
    args: &CompactionArgs,
    packing: Packing,
    law: ContactLaw,
    dir: &Path,
) -> Result<(Vec<Record>, Stop, usize), CliError> {
    let options = SolverOptions {
        tolerance: args.tol,
        strain_step: args.strain_step,
        pair_density: pair_density(args)?,
        cell_update_tolerance: args.cell_tol,
        ..SolverOptions::default()
    };
    let r_mean = packing.mean_radius();
    let mut sim = Simulation::new(packing, law, options)?;
    let vtk_dir = dir.join("vtk");
    let mode = match args.mode {
        ModeArg::Hydrostatic => LoadMode::Hydrostatic,
        ModeArg::Die => LoadMode::Die,
    };
    let spec = Compaction {
        mode,
        rho_max: args.rho_max,
    };
    let mut records = Vec::new();
    let stop = sim.compact::<CliError>(&spec, |sim, rec| {
        if args.vtk {
            let [spheres, walls] = output::state_files(records.len());
            output::write(&vtk_dir.join(spheres), &output::vtp_spheres(sim))
                .map_err(CliError::failed)?;
            output::write(&vtk_dir.join(walls), &output::vtp_walls(sim))
                .map_err(CliError::failed)?;
            // Refreshed every state, so an interrupted run opens too.
            output::write(&vtk_dir.join("states.pvd"), &output::pvd(records.len() + 1))
                .map_err(CliError::failed)?;
        }
        records.push(rec.clone());
        Ok(())
    })?;
    let curve = output::curve_csv(&records, law.stress_scale(), r_mean);
    output::write(&dir.join("curve.csv"), &curve).map_err(CliError::failed)?;
    let contacts = output::appearances_csv(&sim.appearances);
    output::write(&dir.join("contacts.csv"), &contacts).map_err(CliError::failed)?;
    let capped = records.iter().map(|r| r.capped).sum();
    Ok((records, stop, capped))
}

fn compaction(args: CompactionArgs) -> Result<(), CliError> {
    check(&args)?;
    let laws = laws(&args)?;
    let seeds = if args.start.packing == PackingArg::Random {
        args.seeds
    } else {
        1
    };
    let mut summary = String::from(
        "seed,law,start_rho,end_rho,h_max_over_R,h_av_over_R,h_max_pair_over_R,h_av_pair_over_R\n",
    );
    let mut table: Vec<(usize, [f64; 4])> = Vec::new();
    let mut plotted: Vec<Series> = Vec::new();
    let mut kind = None;
    if args.engine == EngineArg::Lammps {
        return compaction_lammps(&args, seeds);
    }
    for seed in args.start.seed..args.start.seed + seeds {
        let (packing, note) = start_packing(&args, seed)?;
        eprintln!("{note}");
        let seed_dir = if seeds > 1 {
            args.out.join(format!("seed_{seed}"))
        } else {
            args.out.clone()
        };
        packing_file::write(&seed_dir.join("start_packing.csv"), &packing)
            .map_err(CliError::failed)?;
        kind = Some(packing.domain.kind);
        let start_rho = packing.density();
        for (k, &law) in laws.iter().enumerate() {
            let dir = seed_dir.join(law.name());
            let (records, stop, capped) = run_one(&args, packing.clone(), law, &dir)?;
            let last = records.last().map_or(start_rho, |r| r.rho);
            let stop_note = match stop {
                Stop::Reached => "reached --rho-max".to_string(),
                Stop::NotQuasiStatic { rho } => {
                    format!("stopped at rho = {rho:.4}: no quasi-static state (furthest recorded {last:.4})")
                }
            };
            eprintln!(
                "  {}: {} states, {stop_note}; S2 cap used {capped} times -> {}",
                law.name(),
                records.len(),
                dir.join("curve.csv").display()
            );
            if let Some(r) = at_density(&records, args.report_rho) {
                let v = [r.h_max, r.h_av, r.h_max_pair, r.h_av_pair];
                summary.push_str(&format!(
                    "{seed},{},{start_rho},{last},{},{},{},{}\n",
                    law.name(),
                    v[0],
                    v[1],
                    v[2],
                    v[3]
                ));
                table.push((k, v));
            }
            if seed == args.start.seed {
                let scale = law.stress_scale() * packing.mean_radius().powi(2);
                let pts = records
                    .iter()
                    .map(|r| (r.rho, r.wall_force / scale))
                    .collect();
                plotted.push(Series::new(law.name(), pts, Style::Line));
            }
        }
    }
    if seeds > 1 {
        output::write(&args.out.join("summary.csv"), &summary).map_err(CliError::failed)?;
    }
    print_table(&args, &laws, &table);
    let chart = LineChart {
        title: format!(
            "DEM {} compaction",
            args.boundary_name(kind.unwrap_or(boundary(&args)))
        ),
        x_label: "relative density".into(),
        y_label: "F_wall/(K2 R²)".into(),
        series: plotted,
    };
    chart
        .write_png(&args.out.join("force.png"), 800, 600)
        .map_err(CliError::Failed)
}

/// `dem compaction --engine lammps`: per seed the start as densify's DEM
/// would start, run in LAMMPS (crates/cli/src/commands/dem_lammps.rs).
fn compaction_lammps(args: &CompactionArgs, seeds: u64) -> Result<(), CliError> {
    if args.law != LawChoice::Harthong {
        return Err(CliError::Input(
            "--engine lammps: runs --law harthong only".into(),
        ));
    }
    if args.pair_density.is_some_and(|p| p != PairDensity::Mean) {
        return Err(CliError::Input(
            "--engine lammps: the plugin forms the pair density by Eq. 5 (--pair-density mean)"
                .into(),
        ));
    }
    let mut plotted = Vec::new();
    for seed in args.start.seed..args.start.seed + seeds {
        let (packing, note) = start_packing(args, seed)?;
        eprintln!("{note}");
        let seed_dir = if seeds > 1 {
            args.out.join(format!("seed_{seed}"))
        } else {
            args.out.clone()
        };
        packing_file::write(&seed_dir.join("start_packing.csv"), &packing)
            .map_err(CliError::failed)?;
        let k2 = args.coefficients.constants()?.k2;
        let scale = k2 * packing.mean_radius().powi(2);
        let records = super::dem_lammps::compaction(
            packing,
            &args.coefficients,
            args.mode,
            args.rho_max,
            &args.lammps,
            &seed_dir.join("harthong"),
        )?;
        if seed == args.start.seed {
            let pts = records
                .iter()
                .map(|r| (r.record.rho, r.record.wall_force / scale))
                .collect();
            plotted.push(Series::new("harthong (LAMMPS)", pts, Style::Line));
        }
    }
    let chart = LineChart {
        title: format!("LAMMPS {} compaction", args.boundary_name(boundary(args))),
        x_label: "relative density".into(),
        y_label: "F_wall/(K2 R²)".into(),
        series: plotted,
    };
    chart
        .write_png(&args.out.join("force.png"), 800, 600)
        .map_err(CliError::Failed)
}

impl CompactionArgs {
    fn boundary_name(&self, kind: BoundaryKind) -> String {
        let mode = match self.mode {
            ModeArg::Hydrostatic => "hydrostatic",
            ModeArg::Die => "die",
        };
        format!("{mode}, {kind}")
    }
}

/// Mean and sample standard deviation of the overlaps at --report-rho, per law.
fn print_table(args: &CompactionArgs, laws: &[ContactLaw], table: &[(usize, [f64; 4])]) {
    println!(
        "law,runs,h_max_over_R_mean,h_max_over_R_sd,h_av_over_R_mean,h_av_over_R_sd,\
         h_max_pair_mean,h_max_pair_sd,h_av_pair_mean,h_av_pair_sd  (at rho = {})",
        args.report_rho
    );
    for (k, law) in laws.iter().enumerate() {
        let rows: Vec<[f64; 4]> = table.iter().filter(|t| t.0 == k).map(|t| t.1).collect();
        let mut line = format!("{},{}", law.name(), rows.len());
        for c in 0..4 {
            let (m, sd) = mean_sd(rows.iter().map(|r| r[c]));
            line.push_str(&format!(",{m:.4},{sd:.4}"));
        }
        println!("{line}");
    }
}

fn mean_sd(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = values.clone().count() as f64;
    if n == 0.0 {
        return (f64::NAN, f64::NAN);
    }
    let m = values.clone().sum::<f64>() / n;
    let var = if n > 1.0 {
        values.map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (m, var.sqrt())
}
