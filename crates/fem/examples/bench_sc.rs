//! Benchmark of the SC unit cells (not a test): wall time, Newton iterations
//! and where the time goes, per model.
//!
//! `cargo run --release -p densify-fem --example bench_sc [MODEL.toml ...]`
//! (default: the three fem_models/sc_*.toml). Outputs go to a temporary
//! directory, or below `--out DIR`.

use densify_fem::run::{run, RunOptions};
use densify_fem::unit_cell::UnitCell;
use std::path::PathBuf;

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fem_models");
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let keep = args.iter().position(|a| a == "--out").map(|i| {
        args.remove(i);
        PathBuf::from(args.remove(i))
    });
    let mut models: Vec<PathBuf> = args.into_iter().map(PathBuf::from).collect();
    if models.is_empty() {
        models = ["sc_simple.toml", "sc_die.toml", "sc_hydro.toml"]
            .map(|m| root.join(m))
            .to_vec();
    }
    let tmp = tempfile::tempdir().expect("temporary directory");
    println!("model           steps  iterations  wall_s  assembly_s  factor_s  stop");
    for m in &models {
        let cell = match UnitCell::read(m, None, None) {
            Ok(c) => c,
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(2);
            }
        };
        let name = m
            .file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        let opts = RunOptions {
            out_dir: keep.as_deref().unwrap_or(tmp.path()).join(&name),
            snapshot_every: 0,
        };
        match run(&cell, &opts, &mut |_| {}) {
            Ok(r) => {
                let s = &r.summary;
                println!(
                    "{name:15} {:5}  {:10}  {:6.2}  {:10.2}  {:8.2}  {}",
                    s.steps,
                    s.newton_iterations,
                    s.wall_time_s,
                    s.assembly_s,
                    s.factorization_s,
                    s.stop_reason
                );
                for p in r
                    .points
                    .iter()
                    .filter(|p| ((p.x * 10.0).round() - p.x * 10.0).abs() < 1e-9)
                {
                    println!("    h/R {:.2} rho {:.4} F/(K2R2) {:.4} paper {:.4} pen/R {:.1e} dV/V {:.1e}", p.x, p.rho, p.force_scaled, p.paper_scaled, p.max_penetration_over_r, p.volume_change);
                }
            }
            Err(e) => eprintln!("{name}: {e}"),
        }
    }
}
