//! Benchmark of the SC unit cells (not a test): wall time, Newton
//! iterations, factorisations and where the time goes, per model, with the
//! curve F/(K2 R²) at h/R = 0.1 … 0.5.
//!
//! `cargo run --release -p densify-fem --example bench_sc [MODEL.toml ...]
//! [--set solver_key=value ...] [--material FILE] [--mesh FILE] [--refine N] [--x-end X] [-v]`
//! (default: the three fem_models/sc_*.toml; `--set` overrides a `[solver]`
//! setting of every model, `--refine N` refines the mesh uniformly N times
//! (`densify_mesh::refine`, the contact surface snapped to the sphere), `--x-end` the final h/R, `-v` prints every
//! increment's residuals). Factorisation is sequential (faer `Par::Seq`, as
//! in the CLI). No files are written.

use densify_fem::newton::{solve_path, SolverSettings};
use densify_fem::unit_cell::UnitCell;
use densify_law::{fit_power_law, PowerFitRange};
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    densify_fem::assembly::join_global_pool().expect("first use of the rayon pool");
    if let Err(e) = bench() {
        eprintln!("bench_sc: {e}");
        std::process::exit(2);
    }
}

fn bench() -> Result<(), String> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fem_models");
    let mut models = Vec::new();
    let mut sets = Vec::new();
    let mut verbose = false;
    let mut x_end: Option<f64> = None;
    let mut material: Option<PathBuf> = None;
    let mut mesh: Option<PathBuf> = None;
    let mut refinements = 0usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "-v" => verbose = true,
            "--material" => material = args.next().map(PathBuf::from),
            "--mesh" => mesh = args.next().map(PathBuf::from),
            "--refine" => refinements = args.next().and_then(|v| v.parse().ok()).unwrap_or(0),
            "--x-end" => x_end = args.next().and_then(|v| v.parse().ok()),
            "--set" => sets.push(args.next().ok_or("--set needs key=value")?),
            _ => models.push(PathBuf::from(a)),
        }
    }
    faer::set_global_parallelism(faer::Par::Seq);
    if models.is_empty() {
        models = ["sc_simple.toml", "sc_die.toml", "sc_hydro.toml"]
            .map(|m| root.join(m))
            .to_vec();
    }
    println!("model        steps  iters  evals  factors  wall_s  assembly_s  factor_s  solve_s  F/(K2R2) at h/R = 0.1 0.2 0.3 0.4 0.5");
    for m in &models {
        let mut cell =
            UnitCell::read(m, material.as_deref(), mesh.as_deref()).map_err(|e| e.to_string())?;
        if let Some(x) = x_end {
            cell.x_end = x;
        }
        for _ in 0..refinements {
            cell.mesh = densify_mesh::refine::refine(&cell.mesh).map_err(|e| e.to_string())?;
            densify_mesh::refine::snap_to_sphere(
                &mut cell.mesh,
                &cell.contact_surface,
                cell.radius,
            )
            .map_err(|e| e.to_string())?;
        }
        cell.solver = override_settings(&cell.solver, &sets)?;
        let fit =
            fit_power_law(&cell.material, PowerFitRange::default()).map_err(|e| e.to_string())?;
        let scale = fit.k2 * cell.radius * cell.radius;
        let mut problem = cell.problem().map_err(|e| e.to_string())?;
        let share = cell.planes[cell.force_plane].share;
        let mut curve = vec![(0.0, 0.0)];
        let started = Instant::now();
        let out = solve_path(
            &mut problem,
            &|x| cell.offsets(x),
            cell.x_end,
            &cell.solver,
            &mut |rec, _, _| {
                if verbose {
                    let r: Vec<String> = rec.residuals.iter().map(|r| format!("{r:.1e}")).collect();
                    println!("  t {:.4} it {} [{}]", rec.t, rec.iterations, r.join(" "));
                }
                curve.push((rec.t, rec.planes[cell.force_plane].reaction / share / scale));
            },
        );
        let wall = started.elapsed().as_secs_f64();
        let name = m.file_stem().unwrap_or_default().to_string_lossy();
        let at = |x: f64| {
            curve
                .windows(2)
                .find(|w| w[0].0 <= x + 1e-9 && x <= w[1].0 + 1e-9)
                .map_or(f64::NAN, |w| {
                    w[0].1 + (w[1].1 - w[0].1) * (x - w[0].0) / (w[1].0 - w[0].0)
                })
        };
        let t = &out.timings;
        println!(
            "{name:12} {:5}  {:5}  {:5}  {:7}  {wall:6.2}  {:10.2}  {:8.2}  {:7.2}  {:.4} {:.4} {:.4} {:.4} {:.4}  {}",
            out.steps.len(),
            out.total_iterations,
            t.evaluations,
            t.factorizations,
            t.assembly,
            t.factorization,
            t.solve,
            at(0.1),
            at(0.2),
            at(0.3),
            at(0.4),
            at(0.5),
            out.stop
        );
    }
    Ok(())
}

/// `[solver]` with `key=value` overrides (TOML values).
fn override_settings(s: &SolverSettings, sets: &[String]) -> Result<SolverSettings, String> {
    let mut table = toml::Table::try_from(s).map_err(|e| e.to_string())?;
    for kv in sets {
        let (k, v) = kv
            .split_once('=')
            .ok_or(format!("--set {kv}: expected key=value"))?;
        let v: toml::Value = toml::from_str::<toml::Table>(&format!("v = {v}"))
            .map_err(|e| format!("--set {kv}: {e}"))?
            .remove("v")
            .ok_or("value")?;
        table.insert(k.to_string(), v);
    }
    table.try_into().map_err(|e: toml::de::Error| e.to_string())
}
