//! The random-planes cell (paper §5): the committed plane set, its polyhedron
//! volume against Monte Carlo, and (release only, about 60 s) the free
//! sphere's run with its equilibrium at every step.

use densify_fem::random_planes::{
    generate, polyhedron_volume, PlaneSetParams, RandomPlanesSummary,
};
use densify_fem::run::{run, RunOptions};
use densify_fem::unit_cell::{CellKind, UnitCell};
use densify_law::CellPath;
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn cell() -> UnitCell {
    UnitCell::read(&root().join("fem_models/random_planes.toml"), None, None).unwrap()
}

#[test]
fn committed_plane_set_is_the_generators_output_for_its_seed() {
    let set = generate(1, &PlaneSetParams::default()).unwrap();
    let committed = std::fs::read_to_string(root().join("data/random_planes.toml")).unwrap();
    assert_eq!(
        committed,
        set.to_toml(5.0),
        "regenerate with `densify fem random-planes --seed 1`"
    );
    assert!(set.min_separation_deg >= 60.0);
}

#[test]
fn polyhedron_volume_matches_monte_carlo() {
    // Independent reference: the fraction of uniform points of the bounding
    // box that satisfy every n_i·y ≤ d_i. With N points the standard error of
    // the volume is V_box sqrt(p(1−p)/N); the tolerance is 4 standard errors.
    let c = cell();
    let offsets = c.offsets(0.0);
    let v = polyhedron_volume(&c.normals, &offsets).unwrap();
    let l = 1.5 * c.radius; // every vertex lies within 1.5 R (checked below)
    let n = 400_000;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut inside = 0usize;
    let mut far = 0.0f64;
    for _ in 0..n {
        let y = Vector3::new(
            rng.gen_range(-l..l),
            rng.gen_range(-l..l),
            rng.gen_range(-l..l),
        );
        if c.normals
            .iter()
            .zip(&offsets)
            .all(|(nn, d)| nn.dot(&y) <= *d)
        {
            inside += 1;
            far = far.max(y.norm());
        }
    }
    assert!(far < l * 0.99);
    let p = inside as f64 / n as f64;
    let v_box = (2.0 * l).powi(3);
    let (v_mc, se) = (v_box * p, v_box * (p * (1.0 - p) / n as f64).sqrt());
    println!("V = {v:.4} mm³, Monte Carlo {v_mc:.4} ± {se:.4}");
    assert!((v - v_mc).abs() < 4.0 * se, "{v} vs {v_mc} ± {se}");
    // A cube when the planes form one: the 6 axis planes at R give (2R)³.
    let axes: Vec<Vector3<f64>> = (0..6)
        .map(|k| {
            let mut e = Vector3::zeros();
            e[k / 2] = if k % 2 == 0 { 1.0 } else { -1.0 };
            e
        })
        .collect();
    let cube = polyhedron_volume(&axes, &[c.radius; 6]).unwrap();
    assert!((cube - (2.0 * c.radius).powi(3)).abs() < 1e-9 * cube);
}

#[test]
fn model_density_follows_the_lattice_scaling() {
    let c = cell();
    assert_eq!(c.cell, CellKind::RandomPlanes);
    assert_eq!(c.planes.len(), 14);
    assert!(c.pins().is_some());
    let v_sphere = 4.0 / 3.0 * PI * c.radius.powi(3);
    let rho0 = v_sphere / polyhedron_volume(&c.normals, &c.offsets(0.0)).unwrap();
    assert!((c.rho(0.0) - rho0).abs() < 1e-12);
    // Every plane moves with the lattice: V(x) = λ³ V(0).
    for x in [0.05, 0.1, 0.15] {
        let l3 = CellPath::lattice_factor(x).powi(3);
        assert!((c.rho(x) - rho0 / l3).abs() < 1e-10, "{x}");
    }
    assert!((c.rho(c.x_end) - 0.95).abs() < 1e-9);
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "release only (cargo test --release): a whole-sphere run"
)]
fn free_sphere_is_in_equilibrium_at_every_step() {
    let tmp = tempfile::tempdir().unwrap();
    let c = cell();
    let opts = RunOptions {
        out_dir: tmp.path().join("rp"),
        snapshot_every: 0,
    };
    let r = run(&c, &opts, &mut |_| {}).unwrap();
    assert!(r.summary.completed, "{}", r.summary.stop_reason);
    let s: RandomPlanesSummary = serde_json::from_str(
        &std::fs::read_to_string(opts.out_dir.join("random_planes.json")).unwrap(),
    )
    .unwrap();
    // Equilibrium: |Σ F_i n_i| relative to the largest plane force, every step
    // (from curve.csv: the column is written per step).
    let rows = densify_fem::output::read_columns(
        &opts.out_dir.join("curve.csv"),
        &["rho", "net_force_over_max", "moment_over_max_FR"],
    )
    .unwrap();
    assert_eq!(rows.len(), r.points.len());
    for row in &rows {
        assert!(
            row[1] < 1e-5,
            "rho {}: net force / max force {}",
            row[0],
            row[1]
        );
        assert!(
            row[2] < 0.06,
            "rho {}: moment / (max F R) {}",
            row[0],
            row[2]
        );
    }
    println!("{}", serde_json::to_string_pretty(&s).unwrap());
    println!(
        "wall time {:.1} s, {} steps",
        r.summary.wall_time_s, r.summary.steps
    );
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "release only (cargo test --release): two short whole-sphere runs"
)]
fn free_sphere_honours_the_quasi_newton_settings() {
    // The free sphere runs on the unit cells' Newton loop: L-BFGS on a held
    // factorisation (`quasi_newton`, `refactor_each_increment`) must take
    // fewer factorisations than iterations, where Newton factorises at every
    // iteration, and reach the same equilibria (independent reference: the
    // Newton run). Same fixed increments for both, since the plastic update
    // depends on them.
    let tmp = tempfile::tempdir().unwrap();
    let mut runs = Vec::new();
    for (name, qn) in [("newton", 0), ("lbfgs", 10)] {
        let mut c = cell();
        c.x_end = 0.02;
        c.solver.initial_step = 0.005;
        c.solver.max_step = 0.005;
        c.solver.max_iterations = 60;
        c.solver.quasi_newton = qn;
        c.solver.refactor_each_increment = true;
        let opts = RunOptions {
            out_dir: tmp.path().join(name),
            snapshot_every: 0,
        };
        let r = run(&c, &opts, &mut |_| {}).unwrap();
        assert!(r.summary.completed, "{name}: {}", r.summary.stop_reason);
        println!(
            "{name}: {} steps, {} iterations, {} factorisations",
            r.summary.steps, r.summary.newton_iterations, r.summary.factorizations
        );
        runs.push(r);
    }
    let (newton, lbfgs) = (&runs[0].summary, &runs[1].summary);
    assert_eq!((newton.steps, lbfgs.steps), (4, 4), "no cut-back");
    assert_eq!(newton.factorizations, newton.newton_iterations);
    assert!(lbfgs.factorizations < lbfgs.newton_iterations);
    let (a, b) = (
        runs[0].points.last().unwrap(),
        runs[1].points.last().unwrap(),
    );
    assert_eq!(a.x, b.x);
    let max = a.plane_forces.iter().fold(0.0f64, |m, f| m.max(f.abs()));
    let spread = a
        .plane_forces
        .iter()
        .zip(&b.plane_forces)
        .fold(0.0f64, |m, (fa, fb)| m.max((fa - fb).abs()));
    println!("largest plane-force difference {spread:.3e} N of {max:.3} N");
    for (fa, fb) in a.plane_forces.iter().zip(&b.plane_forces) {
        assert!((fa - fb).abs() < 1e-5 * max, "{fa} vs {fb} N (max {max})");
    }
}
