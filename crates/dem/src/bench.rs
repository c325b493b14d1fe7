//! Throughput measurements of the DEM (not pass/fail): radical cells per
//! second, relaxation iterations (steps) per second and particle-steps per
//! second with a Hertz law and with the Harthong law (exact radical cells at
//! every step, or the incremental update of [`crate::SolverOptions`]).
//!
//! Packings: the jammed 15-sphere box of the paper's §5 (walls), and dense
//! periodic packings built from an FCC lattice of `c³` cubes (4c³ spheres),
//! centres displaced by up to 5 % of R and the cell compressed by 1 %, so
//! that most neighbours overlap. Each figure is the best of `repeats` timed
//! repetitions; the caller chooses the thread pool.

use crate::{
    jam, lattice, random_sequential, BoundaryKind, ContactLaw, DemError, JamOptions, Lattice,
    Packing, Simulation, SolverOptions, Tessellation, Vec3,
};
use densify_law::{Harthong, HarthongCoefficients, StiffnessCap};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// The dense periodic FCC-based packing of `cells³` cubes (module docs).
pub fn dense(cells: usize) -> Result<Packing, DemError> {
    let mut p = lattice(Lattice::Fcc, 1.0, [cells; 3], BoundaryKind::Periodic)?;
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
    Ok(p)
}

/// The jammed 15-sphere start (R = 0.19 mm, walls, seed 0).
pub fn small() -> Result<Packing, DemError> {
    let p = random_sequential(15, 0.19, 0.0, 0.15, BoundaryKind::Walls, 0)?;
    Ok(jam(p, JamOptions::default())?.packing)
}

/// The packing with about `n` spheres: the 15-sphere box for `n ≤ 15`,
/// otherwise the dense FCC packing of `4c³` spheres with `c ≥ 2` nearest
/// (1 000 → 864, 10 000 → 10 976).
pub fn packing_of_size(n: usize) -> Result<Packing, DemError> {
    if n <= 15 {
        return small();
    }
    let c = ((n as f64 / 4.0).cbrt().round() as usize).max(2);
    dense(c)
}

/// The Hertz law of the benchmark (E* = 1000 MPa).
pub fn hertz() -> ContactLaw {
    ContactLaw::Hertz { modulus: 1000.0 }
}

/// The Harthong law of the benchmark (paper coefficients, n2 = 0.24).
pub fn harthong() -> ContactLaw {
    ContactLaw::Harthong {
        law: Harthong::new(
            HarthongCoefficients::paper(0.24),
            StiffnessCap::bulk_modulus(1e4, 0.435, 20.5),
        ),
        k2: 20.5,
    }
}

/// CPU time (user + system, all threads) of this process in seconds, from
/// `/proc/self/stat` (clock ticks of 1/100 s); `None` where unavailable.
pub fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are the
    // 14th and 15th fields of the line.
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

fn best_of(repeats: usize, mut f: impl FnMut() -> Result<f64, DemError>) -> Result<f64, DemError> {
    let mut best = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        best = best.min(f()?);
    }
    Ok(best)
}

/// Radical cells per second: full tessellations of `p` (cell list, all
/// cells, volumes), about `work` cells per repetition.
pub fn cells_per_second(p: &Packing, work: usize, repeats: usize) -> Result<f64, DemError> {
    let s = crate::Spheres {
        positions: &p.positions,
        radii: &p.radii,
        domain: &p.domain,
    };
    let range = crate::voronoi::default_range(s);
    let reps = (work / p.len().max(1)).max(1);
    let t = best_of(repeats, || {
        let start = Instant::now();
        for _ in 0..reps {
            std::hint::black_box(Tessellation::new(s, range).volumes()?);
        }
        Ok(start.elapsed().as_secs_f64())
    })?;
    Ok((reps * p.len()) as f64 / t)
}

/// Relaxation iterations per second of `p` under `law` with `options`
/// (tolerance forced to 1e-12 so every iteration runs), about `work`
/// particle-steps per repetition (5 to 2000 steps).
pub fn steps_per_second(
    p: &Packing,
    law: ContactLaw,
    options: SolverOptions,
    work: usize,
    repeats: usize,
) -> Result<f64, DemError> {
    let steps = (work / p.len().max(1)).clamp(5, 2000);
    let options = SolverOptions {
        tolerance: 1e-12,
        max_iterations: steps,
        ..options
    };
    let t = best_of(repeats, || {
        let mut sim = Simulation::new(p.clone(), law, options)?;
        let start = Instant::now();
        std::hint::black_box(sim.relax()?);
        Ok(start.elapsed().as_secs_f64())
    })?;
    Ok(steps as f64 / t)
}

/// One row of the benchmark table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub spheres: usize,
    pub threads: usize,
    pub cells_per_s: f64,
    pub hertz_steps_per_s: f64,
    pub harthong_steps_per_s: f64,
    /// With the incremental cell update (`None` when not measured).
    pub harthong_incremental_steps_per_s: Option<f64>,
}

impl Row {
    pub const HEADER: &'static str = "spheres,threads,cells_per_s,hertz_steps_per_s,\
        hertz_particle_steps_per_s,harthong_steps_per_s,harthong_particle_steps_per_s,\
        harthong_incremental_steps_per_s,harthong_incremental_particle_steps_per_s";

    /// The CSV line of [`Row::HEADER`].
    pub fn csv(&self) -> String {
        let n = self.spheres as f64;
        let (inc, inc_p) = match self.harthong_incremental_steps_per_s {
            Some(s) => (format!("{s:.3e}"), format!("{:.3e}", s * n)),
            None => (String::new(), String::new()),
        };
        format!(
            "{},{},{:.3e},{:.3e},{:.3e},{:.3e},{:.3e},{inc},{inc_p}",
            self.spheres,
            self.threads,
            self.cells_per_s,
            self.hertz_steps_per_s,
            self.hertz_steps_per_s * n,
            self.harthong_steps_per_s,
            self.harthong_steps_per_s * n,
        )
    }
}

/// What to measure for one packing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plan {
    /// Particle-steps (or cells) of work per timed repetition.
    pub work: usize,
    /// Work of a Harthong repetition (each step tessellates all cells).
    pub harthong_work: usize,
    pub repeats: usize,
    /// Tolerance of the incremental cell update to measure too (None: skip).
    pub incremental: Option<f64>,
}

impl Default for Plan {
    fn default() -> Self {
        Plan {
            // 182 Hertz steps at 10 976 spheres: fewer are dominated by the
            // first steps (cold caches), which ran at 40 % of the steady rate.
            work: 2_000_000,
            harthong_work: 40_000,
            repeats: 3,
            incremental: Some(1e-3),
        }
    }
}

/// Measure one packing in the current thread pool.
pub fn measure(p: &Packing, threads: usize, plan: Plan) -> Result<Row, DemError> {
    let o = SolverOptions::default();
    let inc = match plan.incremental {
        Some(tol) => Some(steps_per_second(
            p,
            harthong(),
            SolverOptions {
                cell_update_tolerance: tol,
                ..o
            },
            plan.harthong_work,
            plan.repeats,
        )?),
        None => None,
    };
    Ok(Row {
        spheres: p.len(),
        threads,
        cells_per_s: cells_per_second(p, plan.work / 100, plan.repeats)?,
        hertz_steps_per_s: steps_per_second(p, hertz(), o, plan.work, plan.repeats)?,
        harthong_steps_per_s: steps_per_second(p, harthong(), o, plan.harthong_work, plan.repeats)?,
        harthong_incremental_steps_per_s: inc,
    })
}
