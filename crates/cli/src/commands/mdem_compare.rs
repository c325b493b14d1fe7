//! `densify mdem compare`: the paper's Fig. 12 check for MDEM runs. The
//! DEM with the paper's law (Eq. 11 at the material's n2), a fitted law
//! (`--coeffs`, a `law.toml` of `densify calibrate`) and Storåkers' law
//! (Eq. 14) starts from the run's `start_packing.csv` under the run's wall
//! motion (`run.json`'s `mode`, or `checkpoint.json`'s while the run
//! goes on), and each law's `F_wall_over_K2R2` is
//! compared with the run's ([`densify_dem::validation`]).
//!
//! Output under `--out` (default `RUN/compare`, created):
//! * `<law>/curve.csv`: the DEM curve of each law (`paper`, `fitted`,
//!   `storakers`), the columns of `densify dem compaction`;
//! * `compare.csv`: per `--at` density, MDEM's `F_wall_over_K2R2`, then
//!   per law its value and `rel_diff` (DEM/MDEM − 1), empty where a curve
//!   does not reach the density;
//! * `valid_to.csv`: per law the first density interval from `--from` on
//!   which `|DEM/MDEM − 1| ≤ --within` (`valid_from_rho`, where the scan
//!   found it within first; `valid_to_rho`, where it leaves; empty: never
//!   within; [`densify_dem::validation::valid_range`]);
//! * `overlaps.csv`: h_max/R and h_av/R at `--report-rho` (0.85) of MDEM
//!   and each law, walls by the mirror convention;
//! * `compare.md`: the three tables in Markdown (also printed);
//! * `force.png`: F_wall/(K2R²) against ρ, MDEM and the laws.
//!
//! With several `--run`s each writes its files into `RUN/compare`, and a
//! summary over the runs (per density and law: the runs that reach it,
//! the mean, smallest and largest DEM/MDEM − 1; per run the valid-to
//! densities) is printed and, with `--out`, written as `summary.csv` and
//! `summary.md`.

use super::dem::material_file_constants;
use crate::plot::{LineChart, Series, Style};
use crate::CliError;
use clap::Args;
use densify_dem::output::{self, curve_csv};
use densify_dem::validation::{
    agreement, mean_min_max, relative_difference, Curve, CurveSet, FORCE_COLUMN,
};
use densify_dem::{
    packing_file, Compaction, ContactLaw, LoadMode, Simulation, SolverOptions, Stop,
};
use densify_law::LawFile;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The column both curves are compared on.
const FORCE: &str = FORCE_COLUMN;

#[derive(Args)]
pub struct CompareArgs {
    /// The MDEM run's folder (`densify mdem compaction --out`): its
    /// curve.csv, start_packing.csv and run.json. Several (comma-separated
    /// or repeated): each is compared in turn, then summarised over runs.
    #[arg(long, value_delimiter = ',', required = true)]
    run: Vec<PathBuf>,
    /// The run's material file: K2, n2 and the S2 cap of the DEM laws (as
    /// `densify dem compaction --material`); its K2 must be the run's.
    #[arg(long)]
    material: PathBuf,
    /// A law.toml of fitted Harthong coefficients (`densify calibrate`),
    /// compared as `fitted`.
    #[arg(long)]
    coeffs: Option<PathBuf>,
    /// Densities of the comparison table.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.6,0.7,0.8,0.85,0.9,0.95"
    )]
    at: Vec<f64>,
    /// Density from which `valid_to.csv` scans up.
    #[arg(long, default_value_t = 0.6)]
    from: f64,
    /// The relative difference a law is valid within.
    #[arg(long, default_value_t = 0.1)]
    within: f64,
    /// Density of the overlap table (the paper quotes h_max/R and h_av/R
    /// at 0.85).
    #[arg(long, default_value_t = 0.85)]
    report_rho: f64,
    /// Output folder of one run's files (default: RUN/compare); with
    /// several runs each writes RUN/compare, and this folder (if given)
    /// gets summary.csv and summary.md.
    #[arg(long)]
    out: Option<PathBuf>,
}

fn input(flag: &str, value: impl std::fmt::Display, why: &str) -> CliError {
    CliError::Input(format!("{flag} {value}: {why}"))
}

fn read(path: &Path) -> Result<String, CliError> {
    std::fs::read_to_string(path).map_err(|e| CliError::Input(format!("{}: {e}", path.display())))
}

/// The run's wall motion from `run.json` (written when the run stops) or,
/// while it still runs, from `checkpoint.json`'s `model.mode`; and the
/// run's K2 where `run.json` gives it.
fn run_mode_and_k2(run: &Path) -> Result<(LoadMode, Option<f64>), CliError> {
    let (path, done) = match run.join("run.json") {
        p if p.exists() => (p, true),
        _ => (run.join("checkpoint.json"), false),
    };
    let json: serde_json::Value = serde_json::from_str(&read(&path)?)
        .map_err(|e| CliError::Input(format!("{}: {e}", path.display())))?;
    let mode = if done {
        json.get("mode")
    } else {
        json.pointer("/model/mode")
    };
    let mode = match mode.and_then(|m| m.as_str()) {
        Some("hydrostatic") => LoadMode::Hydrostatic,
        Some("die") => LoadMode::Die,
        other => {
            return Err(CliError::Input(format!(
                "{}: field {} is {other:?}, expected \"hydrostatic\" or \"die\" (not an MDEM run)",
                path.display(),
                if done { "mode" } else { "model.mode" }
            )))
        }
    };
    let k2 = match json.get("K2") {
        Some(v) if done => Some(v.as_f64().ok_or_else(|| {
            CliError::Input(format!("{}: field K2 is {v}, not a number", path.display()))
        })?),
        _ => None,
    };
    Ok((mode, k2))
}

fn check(args: &CompareArgs) -> Result<(), CliError> {
    if let Some(&rho) = args.at.iter().find(|r| !(**r > 0.0 && **r < 1.0)) {
        return Err(input("--at", rho, "densities must lie in (0, 1)"));
    }
    if !(args.from > 0.0 && args.from < 1.0) {
        return Err(input("--from", args.from, "must lie in (0, 1)"));
    }
    if !(args.report_rho > 0.0 && args.report_rho < 1.0) {
        return Err(input("--report-rho", args.report_rho, "must lie in (0, 1)"));
    }
    if !(args.within > 0.0 && args.within.is_finite()) {
        return Err(input("--within", args.within, "must be > 0"));
    }
    Ok(())
}

/// `[h_max/R, h_av/R]` at `rho`, `None` outside the curves.
fn overlaps_at(curves: &CurveSet, rho: f64) -> Option<[f64; 2]> {
    curves.at(rho).map(|[_, h_max, h_av]| [h_max, h_av])
}

/// An empty field for a missing value.
fn cell(v: Option<f64>, digits: usize) -> String {
    v.map_or(String::new(), |v| format!("{v:.digits$}"))
}

fn percent(v: Option<f64>) -> String {
    v.map_or("–".into(), |v| format!("{:+.1} %", 100.0 * v))
}

/// The laws compared, from the material as `densify dem compaction
/// --material`: the paper's (Eq. 11 at the material's n2), the fitted one
/// of `--coeffs` and Storåkers'.
struct Laws {
    k2: f64,
    laws: Vec<(&'static str, ContactLaw)>,
}

impl Laws {
    fn of(args: &CompareArgs) -> Result<Self, CliError> {
        let constants = material_file_constants(&args.material)?;
        let mut laws = vec![("paper", ContactLaw::paper(&constants))];
        if let Some(p) = &args.coeffs {
            let coefficients = LawFile::read(p).map_err(CliError::input)?.coefficients;
            laws.push(("fitted", ContactLaw::harthong(&constants, coefficients)));
        }
        laws.push(("storakers", ContactLaw::storakers(&constants)));
        Ok(Self {
            k2: constants.k2,
            laws,
        })
    }
}

/// One law's comparison with one run: DEM/MDEM − 1 at each `--at`
/// density and the valid-to density.
struct LawResult {
    name: &'static str,
    rel: Vec<Option<f64>>,
    valid: Option<(f64, f64)>,
    /// The law stayed within to the end of both curves.
    to_the_end: bool,
}

/// A valid range as the tables show it: the valid-to density (≥ when the
/// law stayed within to the end of both curves), and where the law came
/// within when that was above `from`.
pub(crate) fn valid_cell(v: Option<(f64, f64)>, to_the_end: bool, from: f64) -> String {
    let Some((a, b)) = v else {
        return format!("never within from {from}");
    };
    if a > b {
        // Over several seeds: the latest entry lies above the earliest exit.
        return format!("no range common to the seeds (within from {a:.4}; one leaves at {b:.4})");
    }
    let to = if to_the_end {
        format!("≥ {b:.4}")
    } else {
        format!("{b:.4}")
    };
    if a > from {
        format!("{to} (within from {a:.4})")
    } else {
        to
    }
}

pub fn compare(args: CompareArgs) -> Result<(), CliError> {
    check(&args)?;
    let laws = Laws::of(&args)?;
    let mut results = Vec::new();
    for run in &args.run {
        let out = match (&args.out, args.run.len()) {
            (Some(out), 1) => out.clone(),
            _ => run.join("compare"),
        };
        results.push(compare_run(&args, &laws, run, &out)?);
    }
    if results.len() < 2 {
        return Ok(());
    }
    // Over runs: the mean, smallest and largest DEM/MDEM − 1 per law and
    // density, over the runs that reach it.
    let names: Vec<&str> = results[0].iter().map(|l| l.name).collect();
    let mut csv = String::from("rho,law,runs,rel_diff_mean,rel_diff_min,rel_diff_max\n");
    let mut md = format!(
        "DEM/MDEM − 1 over {} runs: mean (smallest, largest)\n\n| ρ |",
        results.len()
    );
    for name in &names {
        let _ = write!(md, " {name} |");
    }
    md.push_str("\n|---|");
    md.push_str(&"---|".repeat(names.len()));
    md.push('\n');
    for (k, &rho) in args.at.iter().enumerate() {
        let _ = write!(md, "| {rho} |");
        for (l, name) in names.iter().enumerate() {
            let values: Vec<f64> = results.iter().filter_map(|r| r[l].rel[k]).collect();
            if values.is_empty() {
                let _ = writeln!(csv, "{rho},{name},0,,,");
                md.push_str(" – |");
                continue;
            }
            let (mean, lo, hi) = mean_min_max(&values);
            let _ = writeln!(
                csv,
                "{rho},{name},{},{mean:.6},{lo:.6},{hi:.6}",
                values.len()
            );
            let _ = write!(
                md,
                " {} ({}, {}) [{}] |",
                percent(Some(mean)),
                percent(Some(lo)),
                percent(Some(hi)),
                values.len()
            );
        }
        md.push('\n');
    }
    md.push_str("\nValid to ρ per run:\n\n| run |");
    for name in &names {
        let _ = write!(md, " {name} |");
    }
    md.push_str("\n|---|");
    md.push_str(&"---|".repeat(names.len()));
    md.push('\n');
    for (run, r) in args.run.iter().zip(&results) {
        let _ = write!(md, "| {} |", run.display());
        for l in r {
            let _ = write!(md, " {} |", valid_cell(l.valid, l.to_the_end, args.from));
        }
        md.push('\n');
    }
    if let Some(out) = &args.out {
        output::write(&out.join("summary.csv"), &csv).map_err(CliError::failed)?;
        output::write(&out.join("summary.md"), &md).map_err(CliError::failed)?;
    }
    print!("\n{md}");
    Ok(())
}

/// The DEM of `law` with `options` from `packing` under the wall motion
/// `mode` to `rho_max`: its state count, its `curve.csv` text (the columns
/// of `densify dem compaction`) and, when it stopped short of `rho_max`, why.
pub(crate) fn dem_curve(
    packing: &densify_dem::Packing,
    law: ContactLaw,
    options: SolverOptions,
    mode: LoadMode,
    rho_max: f64,
) -> Result<(usize, String, Option<String>), CliError> {
    let mut sim = Simulation::new(packing.clone(), law, options).map_err(CliError::failed)?;
    let mut records = Vec::new();
    let stop = sim.compact::<CliError>(&Compaction { mode, rho_max }, |_, r| {
        records.push(r.clone());
        Ok(())
    })?;
    let text = curve_csv(&records, law.stress_scale(), packing.mean_radius());
    let short = match stop {
        Stop::Reached => None,
        Stop::NotQuasiStatic { rho } => Some(format!(
            "the DEM stopped at rho {rho:.4}, short of {rho_max:.4}: not quasi-static beyond"
        )),
    };
    Ok((records.len(), text, short))
}

/// Steps 1–5 for one run, its files written into `out`.
fn compare_run(
    args: &CompareArgs,
    laws: &Laws,
    run: &Path,
    out: &Path,
) -> Result<Vec<LawResult>, CliError> {
    // 1. The run: its curve, start packing, wall motion and K2.
    let curve_path = run.join("curve.csv");
    let mdem_text = read(&curve_path)?;
    let mdem_name = curve_path.display().to_string();
    let mdem = CurveSet::from_csv(&mdem_text, &mdem_name).map_err(CliError::input)?;
    let mut overlaps = vec![("MDEM", overlaps_at(&mdem, args.report_rho))];
    let mdem = mdem.force;
    let packing_path = run.join("start_packing.csv");
    let packing = packing_file::read(&packing_path).map_err(CliError::input)?;
    let (mode, run_k2) = run_mode_and_k2(run)?;
    // 2. The laws (built once for all runs), for the run's K2.
    if let Some(run_k2) = run_k2.filter(|r| (laws.k2 - r).abs() > 1e-9 * r.abs()) {
        return Err(CliError::Input(format!(
            "--material {}: K2 = {} MPa, but {} has K2 = {run_k2} (not the run's material)",
            args.material.display(),
            laws.k2,
            run.join("run.json").display()
        )));
    }
    // 3. Each law's DEM from the same start, a little past the run's end.
    let rho_max = (mdem.range().1 + 0.005).min(0.99);
    let mut dem = Vec::new();
    for (name, law) in &laws.laws {
        eprintln!("DEM with the {name} law to rho = {rho_max:.4} ...");
        let (states, text, short) =
            dem_curve(&packing, *law, SolverOptions::default(), mode, rho_max)?;
        if let Some(why) = short {
            eprintln!("warning: {name} law: {why}; compared up to there");
        }
        let path = out.join(name).join("curve.csv");
        output::write(&path, &text).map_err(CliError::failed)?;
        let curves =
            CurveSet::from_csv(&text, &path.display().to_string()).map_err(CliError::failed)?;
        overlaps.push((name, overlaps_at(&curves, args.report_rho)));
        let curve = curves.force;
        eprintln!(
            "  {} states to rho = {:.4} -> {}",
            states,
            curve.range().1,
            path.display()
        );
        dem.push((*name, curve));
    }
    // 4. The tables.
    let mut csv = format!("rho,MDEM_{FORCE}");
    let mut md = format!(
        "DEM against MDEM ({}), F_wall/(K2R²) and DEM/MDEM − 1\n\n| ρ | MDEM |",
        run.display()
    );
    for (name, _) in &dem {
        let _ = write!(csv, ",{name}_{FORCE},{name}_rel_diff");
        let _ = write!(md, " {name} |");
    }
    csv.push('\n');
    md.push_str("\n|---|---|");
    md.push_str(&"---|".repeat(dem.len()));
    md.push('\n');
    let mut results: Vec<LawResult> = dem
        .iter()
        .map(|(name, _)| LawResult {
            name,
            rel: Vec::new(),
            valid: None,
            to_the_end: false,
        })
        .collect();
    for &rho in &args.at {
        let _ = write!(csv, "{rho},{}", cell(mdem.at(rho), 6));
        let _ = write!(
            md,
            "| {rho} | {} |",
            mdem.at(rho).map_or("–".into(), |v| format!("{v:.3}"))
        );
        for ((_, curve), result) in dem.iter().zip(&mut results) {
            let d = relative_difference(&mdem, curve, rho);
            result.rel.push(d);
            let _ = write!(csv, ",{},{}", cell(curve.at(rho), 6), cell(d, 6));
            let _ = write!(md, " {} |", percent(d));
        }
        csv.push('\n');
        md.push('\n');
    }
    let mut valid = String::from("law,from,within,valid_from_rho,valid_to_rho,to_the_end\n");
    let _ = write!(
        md,
        "\nValid to ρ (|DEM/MDEM − 1| ≤ {}, scanning up from ρ {}; MDEM to ρ {:.4}; ≥: within to the end of both curves):\n\n| law | valid to ρ |\n|---|---|\n",
        args.within,
        args.from,
        mdem.range().1
    );
    for ((name, curve), result) in dem.iter().zip(&mut results) {
        let a = agreement(&mdem, curve, &[], args.from, args.within).map_err(|e| {
            CliError::Input(format!(
                "--from {}: {name} law against {mdem_name}: {e}",
                args.from
            ))
        })?;
        result.valid = a.valid;
        result.to_the_end = a.to_the_end;
        let _ = writeln!(
            valid,
            "{name},{},{},{},{},{}",
            args.from,
            args.within,
            cell(a.valid_from(), 4),
            cell(a.valid_to(), 4),
            a.to_the_end
        );
        let _ = writeln!(
            md,
            "| {name} | {} |",
            valid_cell(a.valid, a.to_the_end, args.from)
        );
    }
    let mut h = String::from("source,rho,h_max_over_R,h_av_over_R\n");
    let _ = write!(
        md,
        "\nOverlaps at ρ {} (walls by the mirror convention h = 2δ):\n\n| | h_max/R | h_av/R |\n|---|---|---|\n",
        args.report_rho
    );
    for (name, hv) in &overlaps {
        let (hmax, hav) = (hv.map(|v| v[0]), hv.map(|v| v[1]));
        let _ = writeln!(
            h,
            "{name},{},{},{}",
            args.report_rho,
            cell(hmax, 4),
            cell(hav, 4)
        );
        let show = |v: Option<f64>| v.map_or("–".into(), |v| format!("{v:.3}"));
        let _ = writeln!(md, "| {name} | {} | {} |", show(hmax), show(hav));
    }
    for (file, text) in [
        ("compare.csv", &csv),
        ("valid_to.csv", &valid),
        ("overlaps.csv", &h),
        ("compare.md", &md),
    ] {
        output::write(&out.join(file), text).map_err(CliError::failed)?;
    }
    print!("{md}");
    // 5. The plot.
    let points = |c: &Curve| {
        c.densities()
            .iter()
            .map(|&r| (r, c.at(r).expect("a sample of the curve")))
            .collect::<Vec<_>>()
    };
    let mut series = vec![Series::new("MDEM", points(&mdem), Style::Markers)];
    for (name, curve) in &dem {
        series.push(Series::new(*name, points(curve), Style::Line));
    }
    LineChart {
        title: "DEM against MDEM of the same packing".into(),
        x_label: "relative density".into(),
        y_label: "F_wall/(K2 R²)".into(),
        series,
    }
    .write_png(&out.join("force.png"), 800, 600)
    .map_err(CliError::Failed)?;
    Ok(results)
}

#[cfg(test)]
mod tests {
    use super::valid_cell;

    /// The valid-to cell: to the end (≥), from a later entry, never, and
    /// the seeds' latest entry above their earliest exit.
    #[test]
    fn a_valid_range_reads_as_its_table_cell() {
        assert_eq!(valid_cell(Some((0.6, 0.95)), true, 0.6), "≥ 0.9500");
        assert_eq!(
            valid_cell(Some((0.65, 0.8)), false, 0.6),
            "0.8000 (within from 0.6500)"
        );
        assert_eq!(valid_cell(None, false, 0.6), "never within from 0.6");
        assert!(valid_cell(Some((0.85, 0.7)), false, 0.6).starts_with("no range common"));
    }
}
