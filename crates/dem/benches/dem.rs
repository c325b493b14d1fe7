//! Throughput of the DEM (not a pass/fail test): `cargo bench -p densify-dem`.
//!
//! For N ≈ 15, 1 000 and 10 000 spheres and 1 and 2 threads it prints
//! - radical cells per second (periodic, polydisperse ±20 %, dense FCC-based
//!   packing with random displacements; walls for the 15-sphere box);
//! - relaxation iterations (steps) per second and particle-steps per second
//!   with a Hertz law (no densities) and with the Harthong law (exact radical
//!   cells at every step).
//!
//! Each figure is the best of three timed repetitions.

use densify_dem::*;
use densify_law::{Harthong, HarthongCoefficients, StiffnessCap};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// A dense periodic packing: FCC with `cells³` cubes, centres displaced by up
/// to 5 % of R, compressed by 1 % so that most neighbours overlap.
fn dense(cells: usize) -> Packing {
    let mut p = lattice(Lattice::Fcc, 1.0, [cells; 3], BoundaryKind::Periodic).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for x in &mut p.positions {
        for a in 0..3 {
            x[a] += rng.gen_range(-0.05..0.05);
        }
    }
    let d = p.domain.scaled(Vec3::new(0.99, 0.99, 0.99));
    for x in &mut p.positions {
        *x = p.domain.map_point(&d, *x);
    }
    p.domain = d;
    p
}

fn small() -> Packing {
    let p = random_sequential(15, 0.19, 0.0, 0.15, BoundaryKind::Walls, 0).unwrap();
    jam(p, JamOptions::default()).unwrap().packing
}

fn best_of_three(mut f: impl FnMut() -> f64) -> f64 {
    (0..3).map(|_| f()).fold(f64::INFINITY, f64::min)
}

fn cells_per_second(p: &Packing) -> f64 {
    let s = Spheres {
        positions: &p.positions,
        radii: &p.radii,
        domain: &p.domain,
    };
    let reps = (20_000 / p.len()).max(1);
    let t = best_of_three(|| {
        let start = Instant::now();
        for _ in 0..reps {
            std::hint::black_box(cell_volumes(s).unwrap());
        }
        start.elapsed().as_secs_f64()
    });
    (reps * p.len()) as f64 / t
}

fn steps_per_second(p: &Packing, law: ContactLaw) -> f64 {
    let steps = (200_000 / p.len()).clamp(5, 2000);
    let options = SolverOptions {
        tolerance: 1e-12,
        max_iterations: steps,
        ..SolverOptions::default()
    };
    let t = best_of_three(|| {
        let mut sim = Simulation::new(p.clone(), law, options).unwrap();
        let start = Instant::now();
        std::hint::black_box(sim.relax().unwrap());
        start.elapsed().as_secs_f64()
    });
    steps as f64 / t
}

fn main() {
    let hertz = ContactLaw::Hertz { modulus: 1000.0 };
    let harthong = ContactLaw::Harthong {
        law: Harthong::new(
            HarthongCoefficients::paper(0.24),
            StiffnessCap::bulk_modulus(1e4, 0.435, 20.5),
        ),
        k2: 20.5,
    };
    let packings = [
        ("15 (walls)", small()),
        ("864", dense(6)),
        ("10976", dense(14)),
    ];
    println!("spheres,threads,cells_per_s,hertz_steps_per_s,hertz_particle_steps_per_s,harthong_steps_per_s,harthong_particle_steps_per_s");
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            for (name, p) in &packings {
                let n = p.len() as f64;
                let cells = cells_per_second(p);
                let hz = steps_per_second(p, hertz);
                let ht = steps_per_second(p, harthong);
                println!(
                    "{name},{threads},{cells:.3e},{hz:.3e},{:.3e},{ht:.3e},{:.3e}",
                    hz * n,
                    ht * n
                );
            }
        });
    }
}
