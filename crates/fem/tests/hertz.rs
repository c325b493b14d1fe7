//! An elastic sphere (no yield) pressed by a rigid plane, against two
//! references: Hertz's half-space law `F = (4/3) E* √R δ^{3/2}`,
//! `E* = E/(1 − ν²)` (Johnson 1985, §4.2), and the exact linear-elastic
//! sphere between two plates under Hertz's pressure
//! ([`densify_fem::elastic_sphere::SphereBetweenPlates`], a Legendre series).
//! The eighth sphere on its symmetry planes is a whole sphere between two
//! planes; each plane's approach to the centre is `δ = h/2` less the
//! penetration the penalty leaves at the pole. The mesh is refined at the
//! contact pole (`size_pole` of `fem_models/eighth_sphere.geo`), generated
//! with gmsh (NOTICE when absent).
//!
//! Measured (2636 TET10): F is within 0.63 % of the finite sphere for
//! δ/R ∈ [0.002, 0.01] and 1.04 % at δ/R = 5e-4 (the smallest contact,
//! a ≈ 5 elements of the pole). F exceeds Hertz by 2.1 % at δ/R = 5e-4
//! rising to 5.3 % at 0.01, because Hertz's δ is an approach to points far
//! away in a half-space while the sphere's centre is at distance R: the
//! finite sphere itself exceeds Hertz by 1.05 % at 5e-4 and 4.84 % at 0.01.
//! How far the exact sphere is from Hertz at δ/R = 0.01 depends on ν
//! (`SphereBetweenPlates`): +0.7 % at ν = 0, +4.4 % at 0.2, +5.0 % at 0.25,
//! +5.3 % at 0.3, +5.4 % at 0.35, +5.2 % at 0.4, +4.8 % at 0.435 (lead),
//! +3.9 % at 0.49. For 0.25 ≤ ν ≤ 0.42, so for most metals, an exact solver
//! would itself be more than 5 % above Hertz at δ/R = 0.01.
//! Asserted: within 1 % of the finite sphere for δ/R ≥ 0.002 and 1.5 %
//! below; within 5 % of Hertz up to δ/R = 0.008 and 6 % up to 0.01.

use densify_fem::elastic_sphere::{hertz_force, SphereBetweenPlates};
use densify_fem::newton::{solve_path, SolverSettings, Stop};
use densify_fem::unit_cell::UnitCell;
use densify_mesh::gmsh::{GenerateOptions, Gmsh};
use densify_mesh::Model;
use std::path::Path;

const ELASTIC: &str = r#"
name = "lead-elastic"
source = "lead elasticity (Harthong et al. 2009) with a yield stress that is never reached"
[elastic]
E = 10000.0
nu = 0.435
[hardening]
form = "ludwik"
sigma_y = 1.0e12
k = 15.5
n = 0.35
"#;

#[test]
#[cfg_attr(debug_assertions, ignore = "release only (cargo test --release)")]
fn elastic_sphere_on_a_rigid_plane_follows_hertz() {
    let gmsh = match Gmsh::locate() {
        Ok(g) => g,
        Err(e) => {
            println!("NOTICE: elastic_sphere_on_a_rigid_plane_follows_hertz NOT RUN: {e}");
            return;
        }
    };
    let dir = tempfile::tempdir().unwrap();
    let mesh = dir.path().join("pole.msh");
    let numbers = [
        ("R", 5.0),
        ("level", 1.0),
        ("size_pole", 0.03),
        ("pole_growth", 0.2),
    ];
    gmsh.generate(
        &Model::EighthSphere.template(),
        &numbers,
        &mesh,
        &GenerateOptions {
            binary: true,
            ..GenerateOptions::default()
        },
    )
    .unwrap();
    let material = dir.path().join("elastic.toml");
    std::fs::write(&material, ELASTIC).unwrap();
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fem_models/sc_simple.toml");
    let mut cell = UnitCell::read(&model, Some(&material), Some(&mesh)).unwrap();
    // ε = 1e4 E/R: the pole penetration is ~1e-3 of δ (and subtracted). The
    // plain penalty: the default onset s₀ = 1e-4 R is a fifth of the smallest δ.
    cell.penalty = 1e4;
    cell.smoothing = 0.0;
    let mut problem = cell.problem().unwrap();
    let (e, nu, r) = (10_000.0, 0.435, cell.radius);
    let e_star = e / (1.0 - nu * nu);
    let sphere = SphereBetweenPlates {
        young: e,
        poisson: nu,
        radius: r,
    };
    let share = cell.planes[cell.force_plane].share;
    let settings = SolverSettings {
        initial_step: 0.001,
        max_step: 0.001,
        ..SolverSettings::default()
    };
    let mut rows = Vec::new();
    let out = solve_path(
        &mut problem,
        &|x| cell.offsets(x),
        0.02,
        &settings,
        &mut |rec, _, _| {
            let c = &rec.planes[cell.force_plane];
            let delta = 0.5 * rec.t * r - c.max_penetration;
            let f = c.reaction / share;
            let hertz = hertz_force(e_star, r, delta);
            rows.push((
                delta / r,
                f,
                hertz,
                sphere.force(delta),
                c.max_penetration / (0.5 * rec.t * r),
            ));
        },
    );
    assert_eq!(out.stop, Stop::Completed, "{}", out.stop);
    println!(
        "{} TET10; delta/R   F (N)   Hertz (N)   F/Hertz-1   sphere (N)   F/sphere-1   sphere/Hertz-1   penetration/delta",
        problem.elements.len()
    );
    let (mut worst8, mut worst10): (f64, f64) = (0.0, 0.0);
    let mut worst_sphere: f64 = 0.0;
    for &(d, f, h, s, pen) in &rows {
        let err = f / h - 1.0;
        let err_s = f / s - 1.0;
        println!(
            "{d:.4}  {f:9.3}  {h:9.3}  {err:+.4}  {s:9.3}  {err_s:+.4}  {:+.4}  {pen:.1e}",
            s / h - 1.0
        );
        if d >= 0.002 - 1e-9 {
            worst_sphere = worst_sphere.max(err_s.abs());
        }
        if d <= 0.008 + 1e-9 {
            worst8 = worst8.max(err.abs());
        }
        worst10 = worst10.max(err.abs());
        assert!(pen < 5e-3, "penetration {pen} of delta");
    }
    println!(
        "worst |F/F_Hertz - 1|: {worst8:.4} for delta/R <= 0.008, {worst10:.4} for delta/R <= 0.01"
    );
    assert!(rows.last().unwrap().0 > 0.0099);
    let worst_all = rows
        .iter()
        .map(|&(_, f, _, s, _)| (f / s - 1.0).abs())
        .fold(0.0, f64::max);
    println!(
        "worst |F/F_sphere - 1|: {worst_sphere:.4} for delta/R >= 0.002, {worst_all:.4} for all"
    );
    assert!(worst_sphere < 0.01, "{worst_sphere}");
    assert!(worst_all < 0.015, "{worst_all}");
    assert!(worst8 < 0.05, "{worst8}");
    assert!(worst10 < 0.06, "{worst10}");
}
