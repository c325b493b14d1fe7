//! `densify law ...`: the contact laws evaluated along unit-cell paths.

use crate::plot::{LineChart, Series, Style};
use crate::CliError;
use clap::{Args, Subcommand, ValueEnum};
use densify_law::{
    integrate::storakers_path, integrate_path, CellPath, Harthong, HarthongCoefficients, LawFile,
    PathCurve, PathStop, StiffnessCap, Storakers,
};
use std::io::Write;
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum LawCmd {
    /// Write F/(K2 R²) against h/R along a unit-cell path as CSV on stdout
    /// (header `h_over_R,rho,F_over_K2R2`).
    ///
    /// Example: densify law curve --path sc-hydro --n2 0.24 > hydro.csv
    Curve(CurveArgs),
}

/// Which contact law to evaluate.
#[derive(Clone, Copy, ValueEnum)]
pub enum LawKind {
    /// Harthong et al. 2009, Eq. 10 integrated along the path (Eq. 6).
    Harthong,
    /// Storåkers et al. 1997, Eq. 14 (the same on every path).
    Storakers,
}

#[derive(Args)]
pub struct CurveArgs {
    /// Unit-cell path: simple, sc-die, sc-hydro or bcc-hydro.
    #[arg(long, value_parser = parse_path)]
    path: CellPath,
    /// Hardening exponent n2 of the power law (Eq. 2), in [0, 1]; selects the
    /// paper's coefficients (Eq. 11) unless --coeffs is given.
    #[arg(long)]
    n2: f64,
    /// A law.toml with fitted coefficients (a `[coefficients]` table).
    #[arg(long)]
    coeffs: Option<PathBuf>,
    /// Contact law.
    #[arg(long, value_enum, default_value = "harthong")]
    law: LawKind,
    /// Largest h/R of the grid.
    #[arg(long, default_value_t = 0.6)]
    h_max: f64,
    /// Number of grid points from h/R = 0 to --h-max.
    #[arg(long, default_value_t = 61)]
    points: usize,
    /// Stop where the cell density reaches this value (< 1; the law is singular at 1).
    #[arg(long, default_value_t = 0.99)]
    rho_max: f64,
    /// Also draw the curve, beside Storåkers' (Eq. 14), to this PNG file.
    #[arg(long)]
    plot: Option<PathBuf>,
}

fn parse_path(s: &str) -> Result<CellPath, String> {
    s.parse()
}

pub fn run(cmd: LawCmd) -> Result<(), CliError> {
    match cmd {
        LawCmd::Curve(args) => curve(args),
    }
}

fn curve(args: CurveArgs) -> Result<(), CliError> {
    let curve = compute_curve(&args)?;
    let mut out = std::io::stdout().lock();
    write_csv(&mut out, &curve).map_err(CliError::failed)?;
    if let Some(png) = &args.plot {
        plot_curve(&args, &curve, png)?;
    }
    if let PathStop::RhoMax { .. } = curve.stop {
        eprintln!("note: {}", curve.stop);
    }
    if curve.capped_evaluations > 0 {
        eprintln!(
            "note: the S2 cap was used in {} stiffness evaluations",
            curve.capped_evaluations
        );
    }
    Ok(())
}

fn compute_curve(args: &CurveArgs) -> Result<PathCurve, CliError> {
    if !(0.0..=1.0).contains(&args.n2) {
        return Err(CliError::Input(format!(
            "--n2 {}: must lie in [0, 1]",
            args.n2
        )));
    }
    if !(args.h_max > 0.0 && args.h_max.is_finite()) {
        return Err(CliError::Input(format!(
            "--h-max {}: must be > 0",
            args.h_max
        )));
    }
    if args.points < 2 {
        return Err(CliError::Input(format!(
            "--points {}: must be >= 2",
            args.points
        )));
    }
    // Grid values rounded to 1e-12 so that 0.1 prints as 0.1, not 0.09999999999999999.
    let xs: Vec<f64> = (0..args.points)
        .map(|i| (1e12 * args.h_max * i as f64 / (args.points - 1) as f64).round() / 1e12)
        .collect();
    let bad_rho = |e| CliError::Input(format!("--rho-max {}: {e}", args.rho_max));
    match args.law {
        LawKind::Harthong => {
            let coefficients = match &args.coeffs {
                Some(path) => LawFile::read(path).map_err(CliError::input)?.coefficients,
                None => HarthongCoefficients::paper(args.n2).into(),
            };
            let law = Harthong::new(coefficients, StiffnessCap::None);
            integrate_path(&law, args.path, &xs, args.rho_max).map_err(bad_rho)
        }
        LawKind::Storakers => {
            if args.coeffs.is_some() {
                return Err(CliError::Input(
                    "--coeffs: only the harthong law takes coefficients".into(),
                ));
            }
            // K2 cancels in the scaled force F/(K2 R²).
            let law = Storakers {
                k2: 1.0,
                n2: args.n2,
            };
            storakers_path(&law, args.path, &xs, args.rho_max).map_err(bad_rho)
        }
    }
}

fn write_csv(out: &mut impl Write, curve: &PathCurve) -> std::io::Result<()> {
    writeln!(out, "h_over_R,rho,F_over_K2R2")?;
    for p in &curve.points {
        writeln!(out, "{},{},{}", p.x, p.rho, p.force)?;
    }
    Ok(())
}

/// The curve as a PNG, with Storåkers' law on the same grid for reference.
fn plot_curve(args: &CurveArgs, curve: &PathCurve, png: &std::path::Path) -> Result<(), CliError> {
    let xs: Vec<f64> = curve.points.iter().map(|p| p.x).collect();
    let storakers = Storakers {
        k2: 1.0,
        n2: args.n2,
    };
    let reference =
        storakers_path(&storakers, args.path, &xs, args.rho_max).map_err(CliError::failed)?;
    let to_xy = |c: &PathCurve| c.points.iter().map(|p| (p.x, p.force)).collect();
    let label = match args.law {
        LawKind::Harthong => "Harthong (Eq. 10)",
        LawKind::Storakers => "Storåkers (Eq. 14)",
    };
    let chart = LineChart {
        title: format!("{} path, n2 = {}", args.path, args.n2),
        x_label: "h/R".into(),
        y_label: "F/(K2 R²)".into(),
        series: vec![
            Series::new(label, to_xy(curve), Style::Line),
            Series::new("Storåkers (Eq. 14)", to_xy(&reference), Style::Dashed),
        ],
    };
    chart.write_png(png, 800, 600).map_err(CliError::Failed)
}
