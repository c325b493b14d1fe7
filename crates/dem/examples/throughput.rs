//! Quick throughput probe: `cargo run --release -p densify-dem --example
//! throughput -- WHAT N THREADS` with WHAT one of cells, hertz, harthong,
//! incremental (tolerance 1e-3 R), N the sphere count (15, 864, 10976, …);
//! or `error N TOL_E6`: the density error of the incremental update at
//! tolerance TOL_E6·1e-6 R (15: compaction to ρ = 0.95 checked at every
//! record; larger N: 200 relaxation steps of the dense packing); or
//! `jam TOL OVERSHOOT PRESSURE`: start densities of the 15-sphere seeds 0–9.

use densify_dem::bench::{cells_per_second, harthong, hertz, packing_of_size, steps_per_second};
use densify_dem::SolverOptions;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let what = args.get(1).map_or("cells", |s| s.as_str());
    if what == "jam" {
        return jam_densities(&args[2..]);
    }
    let n: usize = args.get(2).map_or(Ok(10_976), |s| s.parse())?;
    let threads: usize = args.get(3).map_or(Ok(1), |s| s.parse())?;
    let p = packing_of_size(n)?;
    if what == "stats" {
        stats(&p);
        return Ok(());
    }
    if what == "error" {
        return error(p, threads);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let o = SolverOptions::default();
    let inc = SolverOptions {
        cell_update_tolerance: 1e-3,
        ..o
    };
    let (wall0, cpu0) = (std::time::Instant::now(), densify_dem::bench::cpu_seconds());
    let rate = pool.install(|| match what {
        "cells" => cells_per_second(&p, 20_000, 3),
        "hertz" => steps_per_second(&p, hertz(), o, 200_000, 3),
        "hertz-long" => steps_per_second(&p, hertz(), o, 2_000_000, 1),
        "harthong" => steps_per_second(&p, harthong(), o, 40_000, 3),
        _ => steps_per_second(&p, harthong(), inc, 40_000, 3),
    })?;
    let per = if what == "cells" { 1.0 } else { p.len() as f64 };
    if let (Some(a), Some(b)) = (cpu0, densify_dem::bench::cpu_seconds()) {
        let wall = wall0.elapsed().as_secs_f64();
        println!(
            "cpu/wall over all repetitions: {:.2} ({:.2} s cpu)",
            (b - a) / wall,
            b - a
        );
        if what == "cells" {
            let done = 3 * (20_000 / p.len()).max(1) * p.len();
            println!("cells per cpu-second: {:.3e}", done as f64 / (b - a));
        }
    }
    println!(
        "{what} n={} threads={threads}: {rate:.3e} /s ({:.3e} per particle)",
        p.len(),
        rate * per
    );
    Ok(())
}

#[allow(dead_code)]
fn stats(p: &densify_dem::Packing) {
    let s = densify_dem::Spheres {
        positions: &p.positions,
        radii: &p.radii,
        domain: &p.domain,
    };
    let t = densify_dem::Tessellation::new(s, densify_dem::voronoi::default_range(s));
    let mut ws = densify_dem::CellWorkspace::default();
    let (mut cut, mut faces, mut verts) = (0, 0, 0);
    for i in 0..p.len() {
        t.cell_into(i, &mut ws).unwrap();
        cut += ws.cutters.len();
        faces += ws.poly.face_count();
        verts += ws.poly.vertex_count(1e-12);
    }
    let n = p.len() as f64;
    println!(
        "cutters {:.1} faces {:.1} verts {:.1}",
        cut as f64 / n,
        faces as f64 / n,
        verts as f64 / n
    );
}

fn error(p: densify_dem::Packing, tol_e6: usize) -> Result<(), Box<dyn std::error::Error>> {
    use densify_dem::{Compaction, DemError, LoadMode, Simulation};
    let tol = tol_e6 as f64 * 1e-6;
    let o = SolverOptions {
        cell_update_tolerance: tol,
        ..SolverOptions::default()
    };
    let mut worst = 0.0f64;
    let n = p.len();
    let mut sim = if n <= 15 {
        let mut sim = Simulation::new(p, harthong(), o)?;
        let spec = Compaction {
            mode: LoadMode::Hydrostatic,
            rho_max: 0.95,
        };
        sim.compact::<DemError>(&spec, |s, _| {
            let exact = s.exact_densities()?;
            for (a, b) in exact.iter().zip(&s.densities) {
                worst = worst.max((a - b).abs());
            }
            Ok(())
        })?;
        sim
    } else {
        let o = SolverOptions {
            tolerance: 1e-12,
            max_iterations: 200,
            ..o
        };
        let mut sim = Simulation::new(p, harthong(), o)?;
        sim.relax()?;
        let exact = sim.exact_densities()?;
        for (a, b) in exact.iter().zip(&sim.densities) {
            worst = worst.max((a - b).abs());
        }
        sim
    };
    let computed = sim.cells_computed();
    sim.options.cell_update_tolerance = 0.0;
    println!("n={n} tol={tol:.1e}: cells computed {computed}, max |drho_i| = {worst:.3e}");
    Ok(())
}

fn jam_densities(args: &[String]) -> Result<(), Box<dyn std::error::Error>> {
    use densify_dem::{jam, random_sequential, BoundaryKind, JamOptions};
    let get = |k: usize, d: f64| args.get(k).map_or(Ok(d), |s| s.parse::<f64>());
    let o = JamOptions {
        tolerance: get(0, 1e-3)?,
        overshoot: get(1, 1.0)?,
        pressure: get(2, 1e-3)?,
        ..JamOptions::default()
    };
    let rhos = (0..10)
        .map(|seed| {
            let p = random_sequential(15, 0.19, 0.0, 0.15, BoundaryKind::Walls, seed)?;
            Ok(jam(p, o)?.rho)
        })
        .collect::<Result<Vec<f64>, densify_dem::DemError>>()?;
    let mean = rhos.iter().sum::<f64>() / 10.0;
    let sd = (rhos.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / 9.0).sqrt();
    println!(
        "{o:?}: start rho mean {mean:.4} sd {sd:.4} min {:.4} max {:.4}",
        rhos.iter().cloned().fold(f64::INFINITY, f64::min),
        rhos.iter().cloned().fold(0.0, f64::max)
    );
    Ok(())
}
