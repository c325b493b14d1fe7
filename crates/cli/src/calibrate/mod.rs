//! `densify calibrate`: the main job, from a material file to a validated DEM
//! law with a report and a drift check.
//!
//! # Algorithm
//! 1. Read and validate the config and every model file it needs (nothing
//!    is computed before the inputs are known to be good).
//! 2. `material`: read the material, fit σ = K2 ε^n2 (Eq. 2).
//! 3. `mesh`: generate the eighth-sphere mesh with gmsh, or use the committed
//!    one when gmsh is absent (one-line notice).
//! 4. `fe`: run the FE cells in parallel (`--jobs`), reusing any cell whose
//!    input hash matches unless `--force`.
//! 5. `fit`: fit θ of Eq. 10 to the SC curves; write `law.toml` in the
//!    config's `law.form`.
//! 6. `dem`: hydrostatic compaction of random packings with the fitted
//!    coefficients in every law form (`densify_law::form`), the paper's law
//!    and Storåkers'.
//! 7. `validation` (unless off): MDEM of the configured packings and the
//!    DEM of those laws from the same packing files, compared
//!    ([`validation`]; the MDEM reused when cached or committed as a
//!    reference run of the same inputs).
//! 8. `report`: `summary.json`, plots, `report.md`, `report.html`.
//! 9. With `--check EXPECTED.json`, compare the summary key by key and exit 1
//!    on drift. The file is an expected file (values and tolerances, from
//!    `--write-expected`) or an earlier run's `summary.json`, checked with
//!    the tolerances `--write-expected` would state.

mod check;
mod config;
mod document;
mod report;
mod stages;
mod validation;

use crate::progress::Progress;
use crate::CliError;
use clap::Args;
use config::CalibrationConfig;
use document::Block;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Run every stage of a calibration and write the law, a summary and a report.
///
/// Example: densify calibrate calibration/lead.toml --out out/lead --check data/expected/lead.json
#[derive(Args)]
pub struct CalibrateArgs {
    /// Calibration config (calibration/lead.toml is the worked example).
    config: PathBuf,
    /// Output directory.
    #[arg(long, default_value = "out/calibration")]
    out: PathBuf,
    /// Threads for the FE cells (they run in parallel).
    #[arg(long, default_value_t = 2)]
    jobs: usize,
    /// Compare summary.json with this expected file (from --write-expected)
    /// or an earlier run's summary.json (default tolerances); exit 1 on drift.
    #[arg(long)]
    check: Option<PathBuf>,
    /// Write an expected file (for --check) from this run's summary.
    #[arg(long)]
    write_expected: Option<PathBuf>,
    /// Rerun FE cells even when their inputs are unchanged.
    #[arg(long)]
    force: bool,
    /// Rerun the validation's MDEM even when a cached or committed
    /// reference run has its inputs.
    #[arg(long)]
    force_mdem: bool,
    /// Skip the validation stage (as `[validation] enabled = false`).
    #[arg(long)]
    no_validation: bool,
    /// Only notices, warnings and the final result on stderr.
    #[arg(long)]
    quiet: bool,
}

/// The tolerance `--write-expected` states for a summary key (`None`: not
/// checked), as `(abs, rel)`:
/// * timings, iteration and capped-evaluation counts: not checked (they
///   describe the run, not its result);
/// * `power_fit.*`: 1e-6 relative; `fe.*`: 1e-3 relative;
/// * `fit.coefficients.X` (Eq. 10) and `fit.power_decay.coefficients.X`:
///   2 % or one standard error of X, whichever is larger (an ill-determined
///   coefficient may slide along its valley of the cost without the law
///   changing); `fit.std_errors.*`, `fit.power_decay.std_errors.*`,
///   condition numbers and correlations: 25 %; other `fit.*`: 2 %;
/// * `dem.*`: 2 % (standard deviations over seeds: 25 %);
/// * `validation.mdem.*`: 1e-3 relative (an FE result, as `fe.*`);
///   `validation.dem.*.rel_diff*` (DEM/MDEM − 1 = d): 0.02 (1 + |d|)
///   absolute, what 2 % on the DEM force makes of d;
///   `validation.dem.*.valid_to_rho*` and `within_from_rho*`: 0.02
///   absolute; other `validation.dem.*`: 2 %;
/// * everything else: 1e-6 relative; always at least 1e-9 absolute.
fn drift_tolerance(
    key: &str,
    flat: &std::collections::BTreeMap<String, f64>,
) -> Option<(f64, f64)> {
    let unchecked = [
        "timings_s.",
        "iterations",
        "capped",
        "steps",
        "cost",
        "states",
        "wall_seconds_all_processes",
    ];
    if unchecked
        .iter()
        .any(|u| key.starts_with(u) || key.ends_with(u))
    {
        return None;
    }
    let floor = 1e-9_f64;
    if key.starts_with("validation.dem.") {
        // DEM/MDEM − 1 moves by 2 % of 1 + itself when the DEM force moves
        // by the 2 % of `dem.*`; a crossing density by about 0.02 where d
        // changes by 1 per unit of ρ.
        if key.contains(".rel_diff") {
            let v = flat.get(key).copied().unwrap_or(0.0);
            return Some((0.02 * (1.0 + v.abs()), 0.0));
        }
        if key.contains(".valid_to_rho") || key.contains(".within_from_rho") {
            return Some((0.02, 0.0));
        }
    }
    for fit in ["fit.", "fit.power_decay."] {
        if let Some(name) = key.strip_prefix(&format!("{fit}coefficients.")) {
            let se = flat
                .get(&format!("{fit}std_errors.{name}"))
                .copied()
                .unwrap_or(0.0);
            return Some((floor.max(se), 2e-2));
        }
    }
    let rel = if key.starts_with("power_fit.") {
        1e-6
    } else if key.starts_with("fe.") || key.starts_with("validation.mdem.") {
        1e-3
    } else if key.starts_with("fit.std_errors.")
        || key.starts_with("fit.power_decay.std_errors.")
        || key.ends_with("condition_number")
        || key.contains("correlation")
        || key.ends_with("_sd")
    {
        0.25
    } else if key.starts_with("fit.")
        || key.starts_with("dem.")
        || key.starts_with("validation.dem.")
    {
        2e-2
    } else {
        1e-6
    };
    Some((floor, rel))
}

pub fn run(args: CalibrateArgs) -> Result<(), CliError> {
    if args.jobs == 0 {
        return Err(CliError::Input(
            "--jobs 0: needs at least one thread".into(),
        ));
    }
    let config = CalibrationConfig::read(&args.config).map_err(CliError::input)?;
    for cell in &config.cells {
        let model = stages::model_path(*cell);
        if !model.is_file() {
            return Err(CliError::Input(format!(
                "{}: field `cells` names \"{}\", but its model {} does not exist",
                args.config.display(),
                cell.name(),
                model.display()
            )));
        }
    }
    let expected = match &args.check {
        Some(p) => Some(read_expected(p)?),
        None => None,
    };
    faer::set_global_parallelism(faer::Par::Seq);
    let progress = Progress::new(args.quiet);
    let summary = run_stages(&config, &args, &progress)?;
    if let Some(path) = &args.write_expected {
        let mut e = check::expected_from_summary(&summary, drift_tolerance);
        e.description = Some(format!("expected summary of {}", args.config.display()));
        write_json(path, &serde_json::to_value(&e).expect("serialisable"))?;
    }
    println!("{}", args.out.join("report.html").display());
    match expected {
        Some(e) => drift_check(&summary, &e, args.check.as_deref().unwrap_or(Path::new(""))),
        None => Ok(()),
    }
}

/// The expectation of `--check` from the file `path`: an expected file
/// (`{"keys": …}`, written by `--write-expected`), or an earlier run's
/// `summary.json`, whose numbers are then expected with the tolerances
/// `--write-expected` would state ([`drift_tolerance`]).
fn read_expected(path: &Path) -> Result<check::Expected, CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::Input(format!("{}: cannot read: {e}", path.display())))?;
    let value: Value = serde_json::from_str(&text)
        .map_err(|e| CliError::Input(format!("{}: not JSON: {e}", path.display())))?;
    expected_from_value(value).map_err(|why| CliError::Input(format!("{}: {why}", path.display())))
}

/// The keys by which `--check` recognises a `summary.json` of this command.
const SUMMARY_KEYS: [&str; 4] = ["power_fit", "fe", "fit", "dem"];

/// [`read_expected`] of parsed JSON; the error says in one line what was
/// expected and how to make it.
fn expected_from_value(value: Value) -> Result<check::Expected, String> {
    let Some(object) = value.as_object() else {
        return Err(format!(
            "--check expects a JSON object, found {}",
            json_kind(&value)
        ));
    };
    if object.contains_key("keys") {
        return serde_json::from_value(value)
            .map_err(|e| format!("not an expected file of --write-expected: {e}"));
    }
    if SUMMARY_KEYS.iter().all(|k| object.contains_key(*k)) {
        let mut e = check::expected_from_summary(&value, drift_tolerance);
        e.description = Some("an earlier summary.json, default tolerances".into());
        return Ok(e);
    }
    let found: Vec<&str> = object.keys().map(String::as_str).collect();
    Err(format!(
        "--check expects an expected file (top-level \"keys\", made by `densify calibrate CONFIG \
         --write-expected FILE`) or a summary.json of `densify calibrate` (top-level {}); found \
         top-level keys [{}]",
        SUMMARY_KEYS.join(", "),
        found.join(", ")
    ))
}

fn json_kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn drift_check(summary: &Value, expected: &check::Expected, path: &Path) -> Result<(), CliError> {
    let checks = check::check(summary, expected);
    print!("{}", check::table(&checks));
    let drifted: Vec<&str> = checks
        .iter()
        .filter(|c| !c.passed())
        .map(|c| c.key.as_str())
        .collect();
    if drifted.is_empty() {
        println!(
            "check: {} keys within tolerance of {}",
            checks.len(),
            path.display()
        );
        Ok(())
    } else {
        Err(CliError::Failed(format!(
            "drift against {}: {} of {} keys out of tolerance: {}",
            path.display(),
            drifted.len(),
            checks.len(),
            drifted.join(", ")
        )))
    }
}

/// Steps 2–7, timing each stage.
fn run_stages(
    config: &CalibrationConfig,
    args: &CalibrateArgs,
    progress: &Progress,
) -> Result<Value, CliError> {
    let out = &args.out;
    std::fs::create_dir_all(out)
        .map_err(|e| CliError::Failed(format!("{}: {e}", out.display())))?;
    let total = Instant::now();
    let mut timings = serde_json::Map::new();
    let mut timed = |name: &str, t: Instant| {
        timings.insert(name.to_string(), json!(t.elapsed().as_secs_f64()));
    };

    progress.stage("material");
    let t = Instant::now();
    let material = stages::material(config).map_err(CliError::failed)?;
    let pf = &material.power_fit;
    progress.done(&format!(
        "{}: K2 = {:.3} MPa, n2 = {:.4}",
        material.material.name, pf.k2, pf.n2
    ));
    timed("material", t);

    progress.stage("mesh");
    let t = Instant::now();
    let mesh = stages::mesh(config, out, progress).map_err(CliError::failed)?;
    progress.done(&format!("{} ({})", mesh.path.display(), mesh.origin));
    timed("mesh", t);

    progress.stage("fe");
    let t = Instant::now();
    let fe = stages::fe_cells(config, &mesh.path, out, args.jobs, args.force, progress)
        .map_err(CliError::failed)?;
    for r in &fe {
        let how = if r.outcome.reused { "reused" } else { "ran" };
        progress.done(&format!(
            "{}: {how} in {:.1} s",
            r.cell.name(),
            r.outcome.wall_time_s
        ));
    }
    timed("fe", t);

    progress.stage("fit");
    let t = Instant::now();
    let fit = stages::fit(&fe, &material.material, config.form, out).map_err(CliError::failed)?;
    for w in &fit.calibration.warnings {
        progress.notice(&format!("warning (fit): {w}"));
    }
    for w in &fit.power_decay.warnings {
        progress.notice(&format!("warning (fit, power-decay): {w}"));
    }
    timed("fit", t);

    progress.stage("dem");
    let t = Instant::now();
    let dem = stages::dem(config, &material, &fit.fitted(), out, args.jobs, progress)
        .map_err(CliError::failed)?;
    for r in dem.iter().filter(|r| r.stop != "reached") {
        progress.notice(&format!(
            "warning (dem): seed {} {}: {}",
            r.seed,
            r.law.name(),
            r.stop
        ));
    }
    timed("dem", t);

    let validation = if config.validation.enabled && !args.no_validation {
        progress.stage("validation");
        let v = validation::run(
            config,
            &material,
            &fit.fitted(),
            out,
            args.jobs,
            args.force_mdem,
            progress,
        )
        .map_err(CliError::failed)?;
        Some(v)
    } else {
        None
    };

    progress.stage("report");
    let t = Instant::now();
    let mut summary = json!({
        "name": config.name,
        "material": {"name": material.material.name, "file": config.material.display().to_string()},
        "power_fit": {"K2": pf.k2, "n2": pf.n2, "eps_min": pf.range.eps_min, "eps_max": pf.range.eps_max,
                      "rms_log_residual": pf.rms_log_residual},
        "mesh": {"level": config.mesh_level.name(), "origin": mesh.origin, "file": mesh.path.display().to_string()},
        "fe": fe_summary(&fe)?,
        "fit": report::fit_summary(&fit.calibration),
        "dem": report::dem_summary(&dem),
    });
    summary["fit"]["power_decay"] = report::power_decay_summary(&fit.power_decay);
    let mut blocks = report_blocks(config, &material, &fit, &fe, out).map_err(CliError::Failed)?;
    if let Some(bcc) = fe.iter().find(|r| r.cell == config::Cell::BccHydro) {
        blocks.extend(
            report::bcc_blocks(&bcc.outcome.dir, &summary["fe"]["bcc-hydro"]["bcc"], out)
                .map_err(CliError::Failed)?,
        );
    }
    blocks.extend(report::dem_blocks(&dem, &config.dem, out).map_err(CliError::Failed)?);
    if let Some(v) = &validation {
        summary["validation"] = validation::summary(v, &config.validation);
        blocks.extend(validation::blocks(v, &config.validation, out).map_err(CliError::Failed)?);
    }
    timed("report", t);
    if let Some(v) = &validation {
        timings.insert("validation_mdem".into(), json!(v.mdem_seconds));
        timings.insert("validation_dem".into(), json!(v.dem_seconds));
    }
    timings.insert("total".into(), json!(total.elapsed().as_secs_f64()));
    summary["timings_s"] = Value::Object(timings);
    write_report(out, &config.name, &blocks, &summary)?;
    Ok(summary)
}

/// The `fe` section: per cell the run's outcome and, for the SC cells, the
/// forces at the h/R targets; for BCC the comparison with the law
/// (`densify_fem::bcc::BccSummary`).
fn fe_summary(fe: &[stages::FeRun]) -> Result<Value, CliError> {
    let mut m = serde_json::Map::new();
    for r in fe {
        let s = &r.outcome.summary;
        let mut entry = json!({
            "completed": s["completed"],
            "h_over_R_reached": s["h_over_r_reached"],
            "steps": s["steps"],
            "newton_iterations": s["newton_iterations"],
            "max_penetration_over_R": s["max_penetration_over_r"],
            "min_scaled_jacobian_end": s["min_scaled_jacobian_end"],
        });
        if r.cell == config::Cell::BccHydro {
            let bcc = densify_fem::bcc::BccSummary::from_run_dir(&r.outcome.dir)
                .map_err(CliError::failed)?;
            entry["bcc"] = serde_json::to_value(bcc).expect("plain data serialises");
        } else {
            let curve = densify_fit::FeCurve::read(&r.outcome.dir.join("curve.csv"))
                .map_err(CliError::failed)?;
            let points: Vec<(f64, f64)> = curve.points.iter().map(|p| (p.x, p.force)).collect();
            entry["F_over_K2R2"] = report::forces_at_targets(&points, &report::H_TARGETS);
            if curve.points.iter().any(|p| p.rho > 0.0) {
                let by_rho: Vec<(f64, f64)> =
                    curve.points.iter().map(|p| (p.rho, p.force)).collect();
                entry["F_over_K2R2_at_rho"] =
                    report::forces_at_targets(&by_rho, &report::FE_RHO_TARGETS);
            }
        }
        m.insert(r.cell.name().to_string(), entry);
    }
    Ok(Value::Object(m))
}

fn report_blocks(
    config: &CalibrationConfig,
    material: &stages::MaterialStage,
    fit: &stages::FitStage,
    fe: &[stages::FeRun],
    out: &Path,
) -> Result<Vec<Block>, String> {
    let m = &material.material;
    let pf = &material.power_fit;
    let cal = &fit.calibration;
    let mut b = vec![
        Block::Heading(1, format!("densify calibration: {}", config.name)),
        Block::Paragraph(format!(
            "Material {} ({}): E = {} MPa, ν = {}. Power-law fit (Eq. 2) over total strain {}–{}: \
             K2 = {:.3} MPa, n2 = {:.4}.",
            m.name,
            config.material.display(),
            m.elastic.young,
            m.elastic.poisson,
            pf.range.eps_min,
            pf.range.eps_max,
            pf.k2,
            pf.n2
        )),
        report::image(
            out,
            "main.png",
            "FE unit cells and the fitted law",
            &report::main_chart(&fit.rows, &config.name),
        )?,
        Block::Heading(2, "Coefficients of Eq. 10".into()),
        report::coefficient_table(cal),
        Block::Heading(2, "Fit errors".into()),
        report::error_table(cal),
        Block::Heading(2, "The power-decay form beside Eq. 10".into()),
        Block::Paragraph(
            "S/(K2R) = a x^m e^{bx} + c x + α2 max(0, ρ − ρ0)²/(1 − ρ) e^{−c2 x} (law form \
             `power-decay`, docs/design.md §3), fitted on the same points by the same measure; \
             its coefficients are in `fit/law_power-decay.toml`."
                .into(),
        ),
        report::power_decay_coefficient_table(&fit.power_decay),
        report::forms_error_table(cal, &fit.power_decay),
    ];
    // Where the form of Eq. 10 misses (the fit's warnings: cases above 3 %
    // RMS and their h/R bins, ill-conditioned statistics, a failed held fit).
    b.extend(
        cal.warnings
            .iter()
            .map(|w| Block::Paragraph(format!("Warning (fit): {w}"))),
    );
    b.extend([Block::Heading(2, "Unit cells".into()), fe_table(fe)]);
    for case in densify_fit::Case::ALL {
        if fit.rows.iter().any(|r| r.case == case) {
            let file = format!("fe_{}.png", case.name());
            b.push(report::image(
                out,
                &file,
                &format!("SC {}", case.name()),
                &report::case_chart(&fit.rows, case, cal.n2),
            )?);
        }
    }
    Ok(b)
}

fn fe_table(fe: &[stages::FeRun]) -> Block {
    let rows = fe
        .iter()
        .map(|r| {
            let s = &r.outcome.summary;
            vec![
                r.cell.name().to_string(),
                s["stop_reason"].as_str().unwrap_or("?").to_string(),
                s["h_over_r_reached"]
                    .as_f64()
                    .map_or("?".into(), report::num),
                s["steps"].to_string(),
                s["newton_iterations"].to_string(),
                s["max_penetration_over_r"]
                    .as_f64()
                    .map_or("?".into(), report::num),
                format!("{:.1}", s["wall_time_s"].as_f64().unwrap_or(f64::NAN)),
            ]
        })
        .collect();
    Block::Table(
        [
            "cell",
            "stop",
            "h/R reached",
            "steps",
            "Newton iterations",
            "max penetration / R",
            "wall time (s)",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    )
}

fn write_report(
    out: &Path,
    title: &str,
    blocks: &[Block],
    summary: &Value,
) -> Result<(), CliError> {
    let io = |p: &Path, e: std::io::Error| {
        CliError::Failed(format!("stage `report` failed: {}: {e}", p.display()))
    };
    write_json(&out.join("summary.json"), summary)?;
    let md = out.join("report.md");
    std::fs::write(&md, document::to_markdown(blocks)).map_err(|e| io(&md, e))?;
    let html_path = out.join("report.html");
    let html = document::to_html(title, blocks, out).map_err(|e| io(&html_path, e))?;
    std::fs::write(&html_path, html).map_err(|e| io(&html_path, e))
}

fn write_json(path: &Path, v: &Value) -> Result<(), CliError> {
    crate::files::create_parent_or_fail(path)?;
    let text = serde_json::to_string_pretty(v).expect("JSON values serialise") + "\n";
    std::fs::write(path, text).map_err(|e| CliError::Failed(format!("{}: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary() -> Value {
        json!({"power_fit": {"K2": 20.26}, "fe": {"sc-simple": {"steps": 36}},
               "fit": {"coefficients": {"alpha1": 0.8}, "std_errors": {"alpha1": 0.05}},
               "dem": {"fitted": {"rho_reached_min": 0.95}}, "timings_s": {"total": 14.7}})
    }

    #[test]
    fn a_summary_is_expected_with_the_default_tolerances() {
        let e = expected_from_value(summary()).unwrap();
        let keys: Vec<&str> = e.keys.keys().map(String::as_str).collect();
        assert_eq!(
            keys,
            [
                "dem.fitted.rho_reached_min",
                "fit.coefficients.alpha1",
                "fit.std_errors.alpha1",
                "power_fit.K2"
            ],
            "timings and step counts are not checked"
        );
        let a = &e.keys["fit.coefficients.alpha1"];
        assert_eq!((a.value, a.abs, a.rel), (0.8, 0.05, 2e-2));
        assert_eq!(e.keys["power_fit.K2"].rel, 1e-6);
        assert!(check::check(&summary(), &e)
            .iter()
            .all(check::KeyCheck::passed));
    }

    #[test]
    fn an_expected_file_is_read_as_written() {
        let e = expected_from_value(json!({"keys": {"power_fit.K2": {"value": 20.0, "rel": 0.1}}}))
            .unwrap();
        assert_eq!(e.keys["power_fit.K2"].rel, 0.1);
        let bad = expected_from_value(json!({"keys": {"power_fit.K2": {"value": 20.0, "tol": 1}}}))
            .unwrap_err();
        assert!(bad.contains("unknown field `tol`"), "{bad}");
    }

    #[test]
    fn anything_else_is_refused_in_one_line_saying_how_to_make_one() {
        let e = expected_from_value(json!({"dem": {}, "fit": {}})).unwrap_err();
        assert!(!e.contains('\n'), "{e}");
        assert!(
            e.contains("--write-expected") && e.contains("summary.json"),
            "{e}"
        );
        assert!(e.contains("found top-level keys [dem, fit]"), "{e}");
        let e = expected_from_value(json!([1, 2])).unwrap_err();
        assert!(e.contains("found an array"), "{e}");
    }

    /// The power-decay form's coefficients as Eq. 10's: 2 % or one
    /// standard error; its errors and condition number 25 %.
    #[test]
    fn power_decay_keys_have_the_tolerances_of_eq10s() {
        let v = json!({"fit": {"power_decay": {
            "coefficients": {"a": 7.5, "c2": 0.78},
            "std_errors": {"a": 0.28, "c2": 0.0044},
            "condition_number": 1300.0, "rms_rel": {"die": 0.0165}}}});
        let e = check::expected_from_summary(&v, drift_tolerance);
        let tol = |k: &str| (e.keys[k].abs, e.keys[k].rel);
        assert_eq!(tol("fit.power_decay.coefficients.a"), (0.28, 2e-2));
        assert_eq!(tol("fit.power_decay.coefficients.c2"), (0.0044, 2e-2));
        assert_eq!(tol("fit.power_decay.std_errors.a"), (1e-9, 0.25));
        assert_eq!(tol("fit.power_decay.condition_number"), (1e-9, 0.25));
        assert_eq!(tol("fit.power_decay.rms_rel.die"), (1e-9, 2e-2));
    }

    /// The validation's keys: MDEM as an FE result, DEM/MDEM − 1 by what 2 %
    /// on the DEM force makes of it, crossings 0.02, the run's cost not at
    /// all.
    #[test]
    fn validation_keys_have_their_tolerances() {
        let v = json!({"validation": {
            "mdem": {"at": {"0.9": {"F_wall_over_K2R2": 14.8}},
                     "by_seed": {"5": {"states": 151, "wall_seconds_all_processes": 5941.0}}},
            "dem": {"fitted": {"at": {"0.95": {"rel_diff": 0.39, "F_wall_over_K2R2": 29.0}},
                               "valid_to_rho": 0.905, "within_from_rho_by_seed": {"4": 0.628}}}}});
        let e = check::expected_from_summary(&v, drift_tolerance);
        let tol = |k: &str| (e.keys[k].abs, e.keys[k].rel);
        assert_eq!(tol("validation.mdem.at.0.9.F_wall_over_K2R2"), (1e-9, 1e-3));
        let (abs, rel) = tol("validation.dem.fitted.at.0.95.rel_diff");
        assert!((abs - 0.02 * 1.39).abs() < 1e-15 && rel == 0.0);
        assert_eq!(
            tol("validation.dem.fitted.at.0.95.F_wall_over_K2R2"),
            (1e-9, 2e-2)
        );
        assert_eq!(tol("validation.dem.fitted.valid_to_rho"), (0.02, 0.0));
        assert_eq!(
            tol("validation.dem.fitted.within_from_rho_by_seed.4"),
            (0.02, 0.0)
        );
        assert!(
            !e.keys.keys().any(|k| k.contains("by_seed.5.")),
            "{:?}",
            e.keys.keys()
        );
    }
}
