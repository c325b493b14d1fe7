//! `densify fit ...`: calibrate the Harthong law (Eq. 10) to FE unit-cell
//! curves, for one material or as the n2 family (paper Fig. 6).

use crate::plot::{
    group_colour, law_series, law_style_keys, round_label, LineChart, Series, Style, GREY,
};
use crate::progress::Progress;
use crate::CliError;
use clap::{Args, Subcommand};
use densify_fem::runs::cell_batch::{run_batch, FeJob};
use densify_fit::{
    calibrate, find_curves, fit_family, write_family_outputs, write_outputs, Calibration, Case,
    CurveRow, FeCurve, FitError, FitSettings, Reference,
};
use densify_law::{Hardening, HarthongCoefficients, Material};
use std::path::{Path, PathBuf};

/// Fit θ = (alpha1, beta1, gamma1, delta1, alpha2) of Eq. 10 to FE curves.
///
/// Example: densify fit runs/simple/curve.csv runs/die/curve.csv runs/hydro/curve.csv --out fit
#[derive(Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct FitCmd {
    #[command(subcommand)]
    family: Option<FitSub>,
    #[command(flatten)]
    curves: CurvesArgs,
}

#[derive(Subcommand)]
enum FitSub {
    /// Fit every n2 of the family (FE runs of the power law sigma = K2 eps^n2
    /// found under --runs) with Eq. 10 and with power-decay, then functional
    /// forms in n2: the paper's Eq. 11 for Eq. 10, and power-decay's forms
    /// (fitted to the per-n2 coefficients and jointly on every member's
    /// curves); runs with another K2 or radius are compared for scale
    /// independence (Eq. 9).
    ///
    /// Example: densify fit family --runs runs/family --out fit/family
    Family(FamilyArgs),
}

#[derive(Args)]
struct CurvesArgs {
    /// FE `curve.csv` files (each with its run.json beside it; one per cell).
    #[arg(required = true)]
    curves: Vec<PathBuf>,
    /// Material TOML whose name goes into law.toml (default: run.json's `material`).
    #[arg(long)]
    material: Option<PathBuf>,
    /// Output directory (fit.json, law.toml, curves.csv, fit.png).
    #[arg(long, default_value = "fit")]
    out: PathBuf,
    /// Hold coefficients instead of fitting them, e.g. `--hold delta1=8`
    /// (δ1 is a constant in the paper's Eq. 11); repeatable or comma separated.
    #[arg(long, value_delimiter = ',', value_parser = parse_hold)]
    hold: Vec<(usize, f64)>,
    /// The law form law.toml carries: eq10 (Eq. 5's pair density) or
    /// eq10-neighbourhood (docs/design.md §3); the coefficients are the same.
    #[arg(long, default_value = "eq10", value_parser = super::parse_form)]
    form: densify_law::LawForm,
}

#[derive(Args)]
struct FamilyArgs {
    /// Directory searched recursively for FE runs (curve.csv + run.json), as
    /// written by `densify fem run`. Without it the family's FE runs are done
    /// here, under `<out>/runs` (reused when their inputs are unchanged).
    #[arg(long)]
    runs: Option<PathBuf>,
    /// Threads for the FE runs.
    #[arg(long, default_value_t = 2)]
    jobs: usize,
    /// Rerun FE cells even when their inputs are unchanged.
    #[arg(long)]
    force: bool,
    /// The n2 values of the family, comma separated; each must have runs.
    #[arg(long, value_delimiter = ',', default_value = "0,0.1,0.24,0.5,0.8,1")]
    n2: Vec<f64>,
    /// K2 (MPa) of the family's runs; runs with another K2 go to the scale check.
    #[arg(long, default_value_t = Reference::default().k2)]
    k2: f64,
    /// Sphere radius (mm) of the family's runs; others go to the scale check.
    #[arg(long, default_value_t = Reference::default().radius)]
    radius: f64,
    /// Output directory (fit.json, family.csv, curves.csv, n2_*/ with the
    /// per-n2 law.toml, law_power-decay.toml and law_power-decay_forms.toml,
    /// PNG plots).
    #[arg(long, default_value = "fit/family")]
    out: PathBuf,
    /// Hold Eq. 10 coefficients at every n2 instead of fitting them, e.g.
    /// `--hold delta1=8` (the power-decay fits are not affected).
    #[arg(long, value_delimiter = ',', value_parser = parse_hold)]
    hold: Vec<(usize, f64)>,
}

/// `name=value` with a coefficient name of Eq. 10.
fn parse_hold(s: &str) -> Result<(usize, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}`: expected name=value, e.g. delta1=8"))?;
    let index = HarthongCoefficients::NAMES
        .iter()
        .position(|n| *n == name.trim())
        .ok_or_else(|| {
            format!("`{name}`: not a coefficient (alpha1, beta1, gamma1, delta1, alpha2)")
        })?;
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("`{value}`: not a number"))?;
    Ok((index, v))
}

/// Fit settings with the held coefficients of `--hold`.
fn settings_holding(hold: &[(usize, f64)]) -> FitSettings {
    let mut s = FitSettings::default();
    for &(i, v) in hold {
        s.hold[i] = Some(v);
    }
    s
}

pub fn run(cmd: FitCmd) -> Result<(), CliError> {
    match cmd.family {
        Some(FitSub::Family(args)) => family(args),
        None => single(cmd.curves),
    }
}

fn fit_error(e: FitError) -> CliError {
    match e {
        FitError::Solver { .. } => CliError::failed(e),
        _ => CliError::input(e),
    }
}

fn single(args: CurvesArgs) -> Result<(), CliError> {
    let curves = args
        .curves
        .iter()
        .map(|p| FeCurve::read(p))
        .collect::<Result<Vec<_>, _>>()
        .map_err(CliError::input)?;
    let cal = calibrate(&curves, &settings_holding(&args.hold)).map_err(fit_error)?;
    let material = material_name(args.material.as_deref(), &curves, cal.n2)?;
    let eq10_form = if args.form.is_eq10() {
        args.form
    } else {
        densify_law::LawForm::Eq10
    };
    let (rows, mut written) = write_outputs(&args.out, &cal, &curves, material.clone(), eq10_form)
        .map_err(CliError::failed)?;
    if args.form == densify_law::LawForm::PowerDecay {
        // law.toml of the form asked for: its own fit on the same curves.
        let pd = densify_fit::calibrate_power_decay(&curves, &settings_holding(&args.hold))
            .map_err(fit_error)?;
        let law = densify_fit::report::power_decay_law_file(
            &pd,
            material,
            densify_fit::report::data_date(&curves),
        );
        densify_fit::report::write_text(&args.out, "law.toml", &law.to_toml())
            .map_err(CliError::failed)?;
        for (name, (v, se)) in densify_law::PowerDecayCoefficients::NAMES
            .iter()
            .zip(pd.coefficients.to_array().iter().zip(pd.std_errors))
        {
            println!(
                "power-decay {name:>7} {v:>10.5} ± {}",
                se.map_or("–".into(), |s| format!("{s:.4}"))
            );
        }
        for c in &pd.cases {
            println!(
                "power-decay {:>7} RMS {:.2} %",
                c.case.name(),
                100.0 * c.rms_rel
            );
        }
    }
    let png = args.out.join("fit.png");
    fit_chart(&rows, cal.n2)
        .write_png(&png, 900, 650)
        .map_err(CliError::Failed)?;
    written.push(png);
    print_summary(&cal);
    print_written(&written);
    Ok(())
}

/// The material name for law.toml: the --material file's, else run.json's.
fn material_name(
    file: Option<&Path>,
    curves: &[FeCurve],
    n2: f64,
) -> Result<Option<String>, CliError> {
    let Some(path) = file else {
        return Ok(curves.iter().find_map(|c| c.meta.material.clone()));
    };
    let m = Material::read(path).map_err(CliError::input)?;
    if let Hardening::Power { n, .. } = m.hardening {
        if (n - n2).abs() > 1e-9 {
            eprintln!(
                "warning: {}: hardening n = {n} but the FE runs have n2 = {n2}",
                path.display()
            );
        }
    }
    Ok(Some(m.name))
}

fn print_summary(cal: &Calibration) {
    let paper = HarthongCoefficients::paper(cal.n2).to_array();
    println!(
        "fit of {} case(s), n2 = {}: {} LM iterations, cost {:.4e}, {}",
        cal.cases.len(),
        cal.n2,
        cal.iterations,
        cal.cost,
        cal.termination
    );
    let held = cal.delta1_held.as_deref();
    if let Some(h) = held {
        println!(
            "  {:<7}   {:<31} {:<31} Eq. 11   (delta1 = {} held: cost {:.4e})",
            "", "fitted", "delta1 held", h.coefficients.delta1, h.cost
        );
    }
    let cell = |c: &Calibration, i: usize| {
        let v = c.coefficients.to_array()[i];
        let se = match (c.std_errors[i], c.determined(i)) {
            (_, None) => "held".to_string(),
            (Some(s), Some(true)) => format!("± {s:.4}"),
            (Some(s), Some(false)) => format!("± {s:.4} (not det.)"),
            (None, Some(_)) => "(not det.)".to_string(),
        };
        format!("{v:>10.5} {se:<20}")
    };
    for (i, name) in HarthongCoefficients::NAMES.iter().enumerate() {
        let h = held.map_or(String::new(), |h| cell(h, i));
        println!("  {name:<7} = {} {h} {:.5}", cell(cal, i), paper[i]);
    }
    let pct = |v: f64| format!("{:.2} %", 100.0 * v);
    for c in &cal.cases {
        let h = held
            .and_then(|h| h.cases.iter().find(|d| d.case == c.case))
            .map_or(String::new(), |d| {
                format!(
                    "  delta1 held rms {} max {}",
                    pct(d.rms_rel),
                    pct(d.max_rel)
                )
            });
        println!(
            "  {:<7} {:>4} points  fitted rms {} max {}{h}  Eq. 11 rms {} max {}",
            c.case.name(),
            c.points,
            pct(c.rms_rel),
            pct(c.max_rel),
            pct(c.paper_rms_rel),
            pct(c.paper_max_rel)
        );
        let bins: Vec<String> = c
            .bins
            .iter()
            .map(|b| format!("{} {}", b.label(), pct(b.rms_rel)))
            .collect();
        println!("          fitted rms by h/R bin: {}", bins.join(", "));
    }
    if let Some(r) = cal.gamma1_delta1_correlation() {
        println!("  gamma1-delta1 correlation {r:.4}");
    }
    for w in &cal.warnings {
        eprintln!("warning: {w}");
    }
    for w in held.map_or(&[][..], |h| &h.warnings[..]) {
        eprintln!("warning (delta1 held): {w}");
    }
}

fn print_written(paths: &[PathBuf]) {
    for p in paths {
        println!("wrote {}", p.display());
    }
}

/// Fig. 7: FE points, fitted law, paper law per case, and Storåkers. One
/// colour per case, shared by its points and curves; grey style keys.
fn fit_chart(rows: &[CurveRow], n2: f64) -> LineChart {
    let mut series = Vec::new();
    for (k, case) in Case::ALL.into_iter().enumerate() {
        let of_case: Vec<&CurveRow> = rows.iter().filter(|r| r.case == case).collect();
        if of_case.is_empty() {
            continue;
        }
        series.extend(law_series(&of_case, case.name(), group_colour(k)));
    }
    if let Some(first) = rows.first() {
        let storakers = rows
            .iter()
            .filter(|r| r.case == first.case)
            .map(|r| (r.x, r.storakers))
            .collect();
        series.push(Series::new("Storåkers (Eq. 14)", storakers, Style::Dashed).colour(GREY));
    }
    series.extend(law_style_keys());
    LineChart {
        title: format!("SC unit cell, n2 = {}", round_label(n2)),
        x_label: "h/R".into(),
        y_label: "F/(K2 R²)".into(),
        series,
    }
}

fn family(args: FamilyArgs) -> Result<(), CliError> {
    let start = std::time::Instant::now();
    if let Some(bad) = args.n2.iter().find(|n| !(0.0..=1.0).contains(*n)) {
        return Err(CliError::Input(format!("--n2 {bad}: must lie in [0, 1]")));
    }
    let runs = match &args.runs {
        Some(dir) => dir.clone(),
        None => family_runs(&args)?,
    };
    let files = find_curves(&runs).map_err(CliError::input)?;
    let curves: Vec<FeCurve> = files
        .iter()
        .map(|p| FeCurve::read(p))
        .collect::<Result<Vec<_>, _>>()
        .map_err(CliError::input)?
        .into_iter()
        .filter(|c| args.n2.iter().any(|n| (n - c.meta.n2).abs() < 1e-9))
        .collect();
    let reference = Reference {
        k2: args.k2,
        radius: args.radius,
    };
    for n2 in &args.n2 {
        let has = curves
            .iter()
            .any(|c| (c.meta.n2 - n2).abs() < 1e-9 && reference.matches(c));
        if !has {
            return Err(CliError::Input(format!(
                "--n2 {n2}: no FE run with K2 = {} and radius = {} under {} (run `densify fem run` first)",
                args.k2,
                args.radius,
                runs.display()
            )));
        }
    }
    let family =
        fit_family(curves, reference, &settings_holding(&args.hold)).map_err(CliError::input)?;
    let wall = start.elapsed().as_secs_f64();
    let rows =
        write_family_outputs(&args.out, &family, reference, wall).map_err(CliError::failed)?;
    let mut written = vec![
        args.out.join("fit.json"),
        args.out.join("family.csv"),
        args.out.join("curves.csv"),
    ];
    for (case, name) in [
        (Case::Simple, "fig6_simple.png"),
        (Case::Hydro, "fig6_hydro.png"),
    ] {
        let png = args.out.join(name);
        fig6_chart(&rows, case)
            .write_png(&png, 900, 650)
            .map_err(CliError::Failed)?;
        written.push(png);
    }
    for (i, name) in HarthongCoefficients::NAMES.iter().enumerate() {
        let png = args.out.join(format!("coef_{name}.png"));
        coefficient_chart(&family, i)
            .write_png(&png, 700, 500)
            .map_err(CliError::Failed)?;
        written.push(png);
    }
    for (i, name) in densify_law::PowerDecayCoefficients::NAMES
        .iter()
        .enumerate()
    {
        let png = args.out.join(format!("coef_power-decay_{name}.png"));
        power_decay_coefficient_chart(&family.power_decay, i)
            .write_png(&png, 700, 500)
            .map_err(CliError::Failed)?;
        written.push(png);
    }
    print_family(&family, wall);
    print_written(&written);
    Ok(())
}

/// The family's FE runs (paper Fig. 5, 6): for every n2 the three SC cells of
/// the total-strain power law σ = K2 ε^n2 with lead's elasticity, plus the
/// scale-independence runs at n2 = 0.24 (R = 0.19 mm; K2 = 100 MPa). The
/// generated materials are written to `<out>/materials`, the runs to
/// `<out>/runs`; returns the runs folder.
fn family_runs(args: &FamilyArgs) -> Result<PathBuf, CliError> {
    if args.jobs == 0 {
        return Err(CliError::Input(
            "--jobs 0: needs at least one thread".into(),
        ));
    }
    let (materials, runs) = (args.out.join("materials"), args.out.join("runs"));
    std::fs::create_dir_all(&materials)
        .map_err(|e| CliError::Failed(format!("{}: {e}", materials.display())))?;
    let mut variants: Vec<(String, f64, f64, f64)> = args
        .n2
        .iter()
        .map(|&n2| (format!("n2_{n2}"), n2, args.k2, args.radius))
        .collect();
    variants.push(("scale_R0.19".into(), 0.24, args.k2, 0.19));
    variants.push(("scale_K100".into(), 0.24, 100.0, args.radius));
    let mut jobs = Vec::new();
    for (name, n2, k2, radius) in variants {
        let material = materials.join(format!("power_K{k2}_n{n2}.toml"));
        let text = power_material(k2, n2).to_toml();
        std::fs::write(&material, text)
            .map_err(|e| CliError::Failed(format!("{}: {e}", material.display())))?;
        for cell in ["sc_simple", "sc_die", "sc_hydro"] {
            jobs.push(FeJob {
                label: format!("{name} {cell}"),
                model: densify_mesh::models::fem_models_dir().join(format!("{cell}.toml")),
                material: material.clone(),
                mesh: None,
                radius: Some(radius),
                dir: runs.join(&name).join(cell),
            });
        }
    }
    let progress = Progress::new(false);
    progress.stage("fe (family)");
    faer::set_global_parallelism(faer::Par::Seq);
    let done = run_batch(&jobs, args.jobs, args.force, &|job, e| {
        progress.fe_cell(job, e)
    })
    .map_err(|e| CliError::Failed(e.to_string()))?;
    let ran: f64 = done
        .iter()
        .filter(|d| !d.reused)
        .map(|d| d.wall_time_s)
        .sum();
    progress.done(&format!(
        "{} FE runs ({} reused), {ran:.1} s of run time",
        done.len(),
        done.iter().filter(|d| d.reused).count()
    ));
    Ok(runs)
}

/// The total-strain power law σ = K2 ε^n2 (Eq. 2) with lead's elasticity.
fn power_material(k2: f64, n2: f64) -> Material {
    Material {
        name: format!("power K2 = {k2} MPa, n2 = {n2}"),
        source: Some(
            "densify fit family: Eq. 2 with the elasticity of lead (Harthong et al. 2009, §2)"
                .into(),
        ),
        density: None,
        elastic: densify_law::Elastic {
            young: 10_000.0,
            poisson: 0.435,
        },
        hardening: Hardening::Power { k: k2, n: n2 },
    }
}

/// Fig. 6: FE, fitted and paper curves of one case for every n2, one colour
/// per n2.
fn fig6_chart(rows: &[(f64, Vec<CurveRow>)], case: Case) -> LineChart {
    let mut series = Vec::new();
    for (k, (n2, rows)) in rows.iter().enumerate() {
        let of_case: Vec<&CurveRow> = rows.iter().filter(|r| r.case == case).collect();
        let label = format!("n2 = {}", round_label(*n2));
        series.extend(law_series(&of_case, &label, group_colour(k)));
    }
    series.extend(law_style_keys());
    LineChart {
        title: format!("{case}: FE, fitted Eq. 10 and paper Eq. 11 for each n2"),
        x_label: "h/R".into(),
        y_label: "F/(K2 R²)".into(),
        series,
    }
}

/// One coefficient against n2: per-n2 fits, fitted form, Eq. 11.
fn coefficient_chart(family: &densify_fit::Family, i: usize) -> LineChart {
    let grid: Vec<f64> = (0..=50).map(|k| k as f64 / 50.0).collect();
    let form = |f: &densify_fit::FunctionalForms| -> Vec<(f64, f64)> {
        grid.iter().map(|&n| (n, f.at(n).to_array()[i])).collect()
    };
    let fitted = family
        .members
        .iter()
        .map(|m| (m.n2, m.calibration.coefficients.to_array()[i]))
        .collect();
    let name = HarthongCoefficients::NAMES[i];
    LineChart {
        title: format!("{name} against n2"),
        x_label: "n2".into(),
        y_label: name.into(),
        series: vec![
            Series::new("per-n2 fit", fitted, Style::Markers).colour(0),
            Series::new("fitted form", form(&family.forms.constants), Style::Line).colour(0),
            Series::new("Eq. 11", form(&family.forms.paper), Style::Dashed).colour(0),
        ],
    }
}

/// One power-decay coefficient against n2: per-n2 fits, the joint forms and
/// the forms fitted to the per-n2 values.
fn power_decay_coefficient_chart(pd: &densify_fit::PowerDecayFamily, i: usize) -> LineChart {
    let grid: Vec<f64> = (0..=50).map(|k| k as f64 / 50.0).collect();
    let form = |f: &densify_fit::PowerDecayForms| -> Vec<(f64, f64)> {
        grid.iter().map(|&n| (n, f.at(n).to_array()[i])).collect()
    };
    let fitted = pd
        .members
        .iter()
        .map(|m| (m.n2, m.calibration.coefficients.to_array()[i]))
        .collect();
    let name = densify_law::PowerDecayCoefficients::NAMES[i];
    LineChart {
        title: format!(
            "power-decay {name} against n2: {}",
            pd.joint.forms.forms[i].form
        ),
        x_label: "n2".into(),
        y_label: name.into(),
        series: vec![
            Series::new("per-n2 fit", fitted, Style::Markers).colour(0),
            Series::new("joint forms", form(&pd.joint.forms), Style::Line).colour(0),
            Series::new(
                "forms fitted to the per-n2 values",
                form(&pd.forms),
                Style::Dashed,
            )
            .colour(0),
        ],
    }
}

fn print_family(family: &densify_fit::Family, wall: f64) {
    println!("n2 family: {} members, {wall:.1} s", family.members.len());
    println!(
        "  {:>5} {:>9} {:>9} {:>9} {:>9} {:>9}   (Eq. 11 in brackets)",
        "n2", "alpha1", "beta1", "gamma1", "delta1", "alpha2"
    );
    for m in &family.members {
        let fitted = m.calibration.coefficients.to_array();
        let paper = HarthongCoefficients::paper(m.n2).to_array();
        let cells: Vec<String> = fitted
            .iter()
            .zip(paper)
            .map(|(f, p)| format!("{f:>9.4} [{p:.3}]"))
            .collect();
        println!("  {:>5} {}", round_label(m.n2), cells.join(" "));
        for w in &m.calibration.warnings {
            eprintln!("warning: n2 = {}: {w}", round_label(m.n2));
        }
    }
    let print_forms = |what: &str, f: &densify_fit::FunctionalForms| {
        println!(
            "  {what}: alpha1 = {:.4} + {:.4} n2; beta1 = {:.4} (1 + {:.4} n2); gamma1 = {:.4}/(1 + {:.4} n2) - {:.4}; delta1 = {:.4}; alpha2 = {:.4} (1 - {:.4} n2)",
            f.a, f.b, f.c, f.d, f.e, f.f, f.g, f.delta1, f.k, f.m
        );
    };
    print_forms("forms", &family.forms.constants);
    if let Some(held) = &family.forms_delta1_held {
        print_forms("forms (delta1 = 8 held)", &held.constants);
    }
    print_forms("Eq. 11", &family.forms.paper);
    print_power_decay(&family.power_decay);
    for s in &family.scale {
        println!(
            "  scale {} n2 = {:.3}: K2 {:.2} vs {:.2} MPa, R {} vs {} mm: rms {:.3} %, max {:.3} %",
            s.case,
            s.n2,
            s.k2,
            s.k2_reference,
            s.radius,
            s.radius_reference,
            100.0 * s.rms_rel,
            100.0 * s.max_rel
        );
    }
}

/// The `power-decay` side of the family: per n2 the coefficients ± SE and
/// the RMS per case of the member's fit, of Eq. 10's and of the forms; then
/// the forms with their constants ± SE.
fn print_power_decay(pd: &densify_fit::PowerDecayFamily) {
    let names = densify_law::PowerDecayCoefficients::NAMES;
    println!("power-decay at every n2 (coefficient ± standard error; * = not determined):");
    for m in &pd.members {
        let cal = &m.calibration;
        let cells: Vec<String> = names
            .iter()
            .enumerate()
            .map(|(i, name)| {
                let v = cal.coefficients.to_array()[i];
                let se = cal.std_errors[i].map_or("–".into(), |s| format!("{s:.3}"));
                let flag = if cal.determined(i) { "" } else { "*" };
                format!("{name} {v:.4} ± {se}{flag}")
            })
            .collect();
        println!("  n2 {:>5}: {}", round_label(m.n2), cells.join(", "));
        let rms = |cases: &[densify_fit::CaseStats]| -> String {
            cases
                .iter()
                .map(|c| format!("{} {:.2} %", c.case.name(), 100.0 * c.rms_rel))
                .collect::<Vec<_>>()
                .join(", ")
        };
        println!("           RMS power-decay {}", rms(&cal.cases));
        println!("           RMS of the forms {}", rms(&m.forms_cases));
        println!("           RMS of the joint forms {}", rms(&m.joint_cases));
        for w in &cal.warnings {
            eprintln!("warning: n2 = {}: {w}", round_label(m.n2));
        }
    }
    let forms = [
        ("forms fitted to the per-n2 coefficients", &pd.forms),
        (
            "joint forms (the same refined on every member's curves)",
            &pd.joint.forms,
        ),
    ];
    for (what, forms) in forms {
        println!("  power-decay {what} (constant ± standard error; * = not determined):");
        for f in &forms.forms {
            let constants: Vec<String> = f
                .names
                .iter()
                .zip(f.constants.iter().zip(&f.std_errors))
                .zip(&f.determined)
                .map(|((n, (v, se)), d)| {
                    let se = se.map_or("–".into(), |s| format!("{s:.4}"));
                    format!("{n} = {v:.5} ± {se}{}", if *d { "" } else { "*" })
                })
                .collect();
            println!(
                "    {:<34} {}   (RMS against the per-n2 fits {:.4}, {:.2} %)",
                f.form,
                constants.join(", "),
                f.rms,
                100.0 * f.rms_rel
            );
        }
        for n in forms.undetermined() {
            eprintln!("note: power-decay form {n}");
        }
    }
    println!(
        "  joint fit: cost {:.4e} from {:.4e}, {} LM iterations, {}",
        pd.joint.cost, pd.joint.start_cost, pd.joint.iterations, pd.joint.termination
    );
    for w in &pd.joint.warnings {
        eprintln!("warning: power-decay joint forms: {w}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::series_colour;

    /// Two rows of `case`: FE, fitted and paper values.
    fn rows(case: Case) -> Vec<CurveRow> {
        [0.1, 0.2]
            .iter()
            .map(|&x| CurveRow {
                x,
                case,
                rho: 0.6,
                fe: x,
                fitted: Some(1.1 * x),
                paper: Some(0.9 * x),
                storakers: 2.0 * x,
            })
            .collect()
    }

    /// Six n2 values as the family's power-law fits give them: six distinct
    /// colours, each shared by that n2's FE points, fitted and paper curves;
    /// legend values rounded.
    #[test]
    fn fig6_has_one_distinct_colour_per_n2_and_rounded_labels() {
        let n2s = [
            -3.181850910153754e-32,
            0.1000000000000005,
            0.24000000000000007,
            0.5,
            0.7999999999999999,
            1.0,
        ];
        let family: Vec<(f64, Vec<CurveRow>)> =
            n2s.iter().map(|&n| (n, rows(Case::Hydro))).collect();
        let chart = fig6_chart(&family, Case::Hydro);
        let labels: Vec<&str> = chart
            .series
            .iter()
            .map(|s| s.label.as_str())
            .filter(|l| l.starts_with("n2"))
            .collect();
        assert_eq!(
            labels,
            [
                "n2 = 0",
                "n2 = 0.1",
                "n2 = 0.24",
                "n2 = 0.5",
                "n2 = 0.8",
                "n2 = 1"
            ]
        );
        let mut colours = Vec::new();
        for k in 0..6 {
            let group: Vec<_> = (3 * k..3 * k + 3)
                .map(|i| series_colour(&chart.series, i))
                .collect();
            assert!(group.iter().all(|c| *c == group[0]), "n2 #{k}: {group:?}");
            assert_eq!(chart.series[3 * k].style, Style::Markers);
            assert_eq!(chart.series[3 * k + 1].style, Style::Line);
            assert_eq!(chart.series[3 * k + 2].style, Style::Dashed);
            colours.push(group[0]);
        }
        for (i, a) in colours.iter().enumerate() {
            for b in &colours[i + 1..] {
                assert_ne!(a, b);
            }
        }
        // The style keys come last, grey and without points.
        let keys = &chart.series[18..];
        assert_eq!(keys.len(), 3);
        assert!(keys
            .iter()
            .all(|s| s.points.is_empty() && s.colour == Some(GREY)));
    }

    #[test]
    fn fit_chart_colours_by_case_and_rounds_the_title() {
        let all: Vec<CurveRow> = Case::ALL.into_iter().flat_map(rows).collect();
        let chart = fit_chart(&all, 0.24000000000000007);
        assert_eq!(chart.title, "SC unit cell, n2 = 0.24");
        let colour = |i| series_colour(&chart.series, i);
        for k in 0..3 {
            assert_eq!(colour(3 * k), colour(3 * k + 1));
            assert_eq!(colour(3 * k), colour(3 * k + 2));
            assert_ne!(colour(3 * k), colour((3 * k + 3) % 9));
        }
        assert_eq!(chart.series[1].label, "simple");
        assert_eq!(
            chart.series[1].points,
            vec![(0.1, 1.1 * 0.1), (0.2, 1.1 * 0.2)]
        );
        assert_eq!(chart.series[9].label, "Storåkers (Eq. 14)");
    }
}
