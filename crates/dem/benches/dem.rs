//! Throughput of the DEM (not a pass/fail test): `cargo bench -p densify-dem`
//! (the same measurements as `densify bench dem`, see [`densify_dem::bench`]).
//!
//! For N = 15, 864 and 10 976 spheres and 1 and 2 threads it prints radical
//! cells per second, and relaxation iterations (steps) and particle-steps per
//! second with a Hertz law and with the Harthong law (exact cells at every
//! step, and the incremental cell update at tolerance 1e-3 R).

use densify_dem::bench::{measure, packing_of_size, Plan, Row};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let packings = [15, 864, 10_976]
        .map(packing_of_size)
        .into_iter()
        .collect::<Result<Vec<_>, _>>()?;
    println!("{}", Row::HEADER);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()?;
        for p in &packings {
            let row = pool.install(|| measure(p, threads, Plan::default()))?;
            println!("{}", row.csv());
        }
    }
    Ok(())
}
