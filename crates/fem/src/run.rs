//! Running a unit cell: solve along `h/R`, collect the curve, write the files
//! of [`crate::output`].
//!
//! # Algorithm ([`run`])
//! 1. Fit σ = K2 ε^n2 to the material (`densify_law::fit_power_law`) for the
//!    scaling `F/(K2 R²)` and the paper-law column.
//! 2. Build the discrete problem and follow `x = h/R` from 0 to the stopping
//!    rule ([`crate::solve::path::solve_path`]); at every converged increment turn
//!    the plane reactions into whole-contact forces (`F = reaction / share`),
//!    report progress and write a snapshot every `snapshot_every` steps.
//! 3. Integrate the paper law (Eq. 10, Eq. 11 coefficients at n2) along the
//!    same path at the same `h/R` values.
//! 4. Write `curve.csv`, `run.json`, `run.log` and the final snapshot, also
//!    when the solver stopped early (the summary says why). A BCC cell writes
//!    its own `curve.csv` and `bcc.json` ([`crate::bcc`]).

use crate::assembly::Problem;
use crate::assembly::ProblemError;
use crate::bcc;
use crate::free_sphere;
use crate::lattice;
use crate::output::{self, CurvePoint, OutputError, RunSummary, Snapshots};
use crate::random_planes;
use crate::solve::path::{solve_path, State, StepRecord};
use crate::unit_cell::{CellKind, UnitCell};
use densify_law::{
    fit_power_law, integrate_path, CellPath, Harthong, LawConstants, PowerFit, PowerFitRange,
};
use std::path::PathBuf;

/// Where and how much to write.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub out_dir: PathBuf,
    /// Write a VTU snapshot every this many increments (0: only the last).
    pub snapshot_every: usize,
}

/// A finished (or stopped) run.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub summary: RunSummary,
    pub points: Vec<CurvePoint>,
}

/// Errors that prevent a run or its output (a solver that stops early is
/// not one: see [`RunSummary::stop_reason`]).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{0}")]
    Problem(#[from] ProblemError),
    #[error("{0}")]
    Output(#[from] OutputError),
    #[error("power-law fit of the material: {0}")]
    Fit(#[from] densify_law::PowerFitError),
}

/// Steps 1–4 of the module docs; `progress` sees every converged point.
pub fn run(
    cell: &UnitCell,
    opts: &RunOptions,
    progress: &mut dyn FnMut(&CurvePoint),
) -> Result<RunResult, RunError> {
    let fit = fit_power_law(&cell.material, PowerFitRange::default())?;
    let mut problem = cell.problem()?;
    output::create_dir(&opts.out_dir)?;
    let v0 = problem.reference_volume();
    let r = cell.radius;
    let scale = fit.k2 * r * r;
    let mut snapshots = Snapshots::new(&opts.out_dir);
    let mut points = Vec::new();
    let mut write_error = None;
    let offsets = |x: f64| cell.offsets(x);
    let mut free_steps = Vec::new();
    let mut observe = |rec: &StepRecord, p: &Problem, st: &State| {
        let point = curve_point(cell, rec, v0, scale);
        progress(&point);
        points.push(point);
        let due = opts.snapshot_every > 0 && points.len() % opts.snapshot_every == 0;
        if due && write_error.is_none() {
            write_error = snapshots
                .write(rec.t, &cell.mesh, &p.elements, &p.model, st)
                .err();
        }
    };
    let outcome = match cell.pins() {
        None => solve_path(
            &mut problem,
            &offsets,
            cell.x_end,
            &cell.solver,
            &mut observe,
        ),
        Some(pins) => free_sphere::solve_path(
            &mut problem,
            pins,
            &offsets,
            cell.x_end,
            &cell.solver,
            &mut |rec, free, p, st| {
                free_steps.push(*free);
                observe(rec, p, st);
            },
        ),
    };
    if let Some(e) = write_error {
        return Err(e.into());
    }
    add_paper_law(cell, &fit, &mut points);
    let final_due = opts.snapshot_every == 0 || points.len() % opts.snapshot_every != 0;
    if final_due && !points.is_empty() {
        let t = points.last().map_or(0.0, |p| p.x);
        snapshots.write(
            t,
            &cell.mesh,
            &problem.elements,
            &problem.model,
            &outcome.state,
        )?;
    }
    let summary = RunSummary {
        cell: cell.cell.name().to_string(),
        material: cell.material.name.clone(),
        material_file: cell.material_path.display().to_string(),
        k2: fit.k2,
        n2: fit.n2,
        radius: r,
        mesh: cell.mesh_path.display().to_string(),
        model: cell.path.display().to_string(),
        nodes: problem.nodes.len(),
        elements: problem.elements.len(),
        equations: problem.dofs.free(),
        stop_rule: cell.stop_rule.clone(),
        stop_reason: outcome.stop.to_string(),
        completed: outcome.stop == crate::solve::stepping::Stop::Completed,
        h_over_r_reached: points.last().map_or(0.0, |p| p.x),
        steps: points.len(),
        newton_iterations: outcome.total_iterations,
        max_penetration_over_r: points
            .iter()
            .map(|p| p.max_penetration_over_r)
            .fold(0.0, f64::max),
        min_scaled_jacobian_start: output::min_scaled_jacobian(
            &cell.mesh,
            &vec![0.0; outcome.state.u.len()],
        ),
        min_scaled_jacobian_end: output::min_scaled_jacobian(&cell.mesh, &outcome.state.u),
        penalty_n_per_mm3: problem.penalty.stiffness,
        penalty_smoothing_mm: problem.penalty.smoothing,
        wall_time_s: outcome.timings.total,
        assembly_s: outcome.timings.assembly,
        factorization_s: outcome.timings.factorization,
        solve_s: outcome.timings.solve,
        evaluations: outcome.timings.evaluations,
        factorizations: outcome.timings.factorizations,
    };
    let names: Vec<String> = cell.planes.iter().map(|p| p.name.clone()).collect();
    match cell.cell {
        CellKind::Path(CellPath::BccHydro) => {
            let rows = bcc::rows(cell, &points, scale, &paper_law(cell, &fit));
            bcc::write_curve(&opts.out_dir, &names, &rows, &points, scale)?;
            output::write_json(
                &opts.out_dir.join("bcc.json"),
                &bcc::BccSummary::from_rows(&rows),
            )?;
        }
        CellKind::Path(_) => output::write_curve(&opts.out_dir, &names, &points)?,
        CellKind::RandomPlanes => {
            let rows =
                random_planes::rows(cell, &points, &free_steps, scale, &paper_law(cell, &fit));
            random_planes::write_curve(&opts.out_dir, cell, &rows, &points)?;
            output::write_json(
                &opts.out_dir.join("random_planes.json"),
                &random_planes::RandomPlanesSummary::from_rows(cell, &rows),
            )?;
        }
    }
    output::write_summary(&opts.out_dir, &summary)?;
    output::write_log(&opts.out_dir, &outcome.steps, &summary.stop_reason)?;
    Ok(RunResult { summary, points })
}

/// Step 2: one converged increment as a curve point (paper column left 0).
fn curve_point(cell: &UnitCell, rec: &StepRecord, v0: f64, scale: f64) -> CurvePoint {
    let plane_forces: Vec<f64> = rec
        .planes
        .iter()
        .zip(&cell.planes)
        .map(|(c, spec)| c.reaction / spec.share)
        .collect();
    let force = plane_forces[cell.force_plane];
    CurvePoint {
        x: rec.t,
        rho: cell.rho(rec.t),
        force,
        force_scaled: force / scale,
        paper_scaled: 0.0,
        plane_forces,
        iterations: rec.iterations,
        cutbacks: rec.cutbacks,
        lu_fallbacks: rec.lu_fallbacks,
        residual: rec.residuals.last().copied().unwrap_or(0.0),
        max_penetration_over_r: rec
            .planes
            .iter()
            .map(|c| c.max_penetration)
            .fold(0.0, f64::max)
            / cell.radius,
        max_eps_p: rec.max_eps_p,
        volume_change: rec.volume / v0 - 1.0,
    }
}

/// Eq. 10 with the Eq. 11 coefficients at the material's n2, S2 capped as in
/// the DEM.
pub fn paper_law(cell: &UnitCell, fit: &PowerFit) -> Harthong {
    LawConstants::of(&cell.material, fit).paper()
}

/// Step 3: the paper law along the same path.
fn add_paper_law(cell: &UnitCell, fit: &PowerFit, points: &mut [CurvePoint]) {
    let law = paper_law(cell, fit);
    let xs: Vec<f64> = points.iter().map(|p| p.x).collect();
    let CellKind::Path(path) = cell.cell else {
        // A free sphere: the law for a touching plane along ρ(x) of the cell.
        let f = lattice::law_force(&law, 1.0, &xs, &|x| cell.rho(x));
        for (p, q) in points.iter_mut().zip(f) {
            p.paper_scaled = q;
        }
        return;
    };
    if let Ok(curve) = integrate_path(&law, path, &xs, 0.999) {
        for (p, q) in points.iter_mut().zip(&curve.points) {
            p.paper_scaled = q.force;
        }
    }
}
