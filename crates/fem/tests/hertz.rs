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
//!
//! Two spheres are tested, on the same mesh and increments:
//! * lead's elasticity (ν = 0.435), asserted within 1 % of the finite
//!   sphere for δ/R ≥ 0.002 and 1.5 % below; within 5 % of Hertz up to
//!   δ/R = 0.008 and 6 % up to 0.01;
//! * a nearly incompressible sphere (ν = 0.49: plastic flow is isochoric,
//!   so the elements' behaviour near incompressibility matters), whose exact
//!   excess over Hertz is smaller. Measured: within 0.92 % of the finite
//!   sphere for δ/R ≥ 0.002 and 1.72 % at 5e-4 (the 4-point TET10 is
//!   slightly stiffer than at ν = 0.435: +0.77 % against +0.46 % at
//!   δ/R = 0.01), and 4.70 % above Hertz at δ/R = 0.01. Asserted: within
//!   1 % of the finite sphere for δ/R ≥ 0.002 and 2 % below, and within 5 %
//!   of Hertz for δ/R ≤ 0.01.

use densify_fem::elastic_sphere::{hertz_force, SphereBetweenPlates};
use densify_fem::newton::{solve_path, SolverSettings, Stop};
use densify_fem::unit_cell::UnitCell;
use densify_mesh::gmsh::{GenerateOptions, Gmsh};
use densify_mesh::Model;
use std::path::Path;

/// Young's modulus of both spheres, MPa (lead's).
const YOUNG: f64 = 10_000.0;

/// An elastic material of Poisson ratio `nu` with a yield stress that is
/// never reached.
fn elastic_material(nu: f64) -> String {
    format!(
        r#"
name = "elastic-{nu}"
source = "lead's Young's modulus (Harthong et al. 2009), a yield stress that is never reached"
[elastic]
E = {YOUNG:?}
nu = {nu:?}
[hardening]
form = "ludwik"
sigma_y = 1.0e12
k = 15.5
n = 0.35
"#
    )
}

/// One row per converged increment.
struct Row {
    /// Approach of the plane to the centre over R.
    delta: f64,
    /// FE force over Hertz's, less one.
    vs_hertz: f64,
    /// FE force over the finite sphere's, less one.
    vs_sphere: f64,
}

/// Press the elastic eighth sphere of Poisson ratio `nu` to h/R = 0.02
/// (δ/R = 0.01) and compare every increment with both references (module
/// docs); `None` (with a NOTICE) without gmsh.
fn press(name: &str, nu: f64) -> Option<Vec<Row>> {
    let gmsh = match Gmsh::locate() {
        Ok(g) => g,
        Err(e) => {
            densify_mesh::tools::not_run(name, &e.to_string());
            return None;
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
    std::fs::write(&material, elastic_material(nu)).unwrap();
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fem_models/sc_simple.toml");
    let mut cell = UnitCell::read(&model, Some(&material), Some(&mesh)).unwrap();
    // ε = 1e4 E/R: the pole penetration is ~1e-3 of δ (and subtracted). The
    // plain penalty: the default onset s₀ = 1e-4 R is a fifth of the smallest δ.
    cell.penalty = 1e4;
    cell.smoothing = 0.0;
    let mut problem = cell.problem().unwrap();
    let r = cell.radius;
    let e_star = YOUNG / (1.0 - nu * nu);
    let sphere = SphereBetweenPlates {
        young: YOUNG,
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
    println!(
        "{name}: delta/R   F (N)   Hertz (N)   F/Hertz-1   sphere (N)   F/sphere-1   sphere/Hertz-1   penetration/delta"
    );
    let out = solve_path(
        &mut problem,
        &|x| cell.offsets(x),
        0.02,
        &settings,
        &mut |rec, _, _| {
            let c = &rec.planes[cell.force_plane];
            let delta = 0.5 * rec.t * r - c.max_penetration;
            let f = c.reaction / share;
            let (h, s) = (hertz_force(e_star, r, delta), sphere.force(delta));
            let pen = c.max_penetration / (0.5 * rec.t * r);
            println!(
                "{:.4}  {f:9.3}  {h:9.3}  {:+.4}  {s:9.3}  {:+.4}  {:+.4}  {pen:.1e}",
                delta / r,
                f / h - 1.0,
                f / s - 1.0,
                s / h - 1.0
            );
            assert!(pen < 5e-3, "penetration {pen} of delta");
            rows.push(Row {
                delta: delta / r,
                vs_hertz: f / h - 1.0,
                vs_sphere: f / s - 1.0,
            });
        },
    );
    assert_eq!(out.stop, Stop::Completed, "{}", out.stop);
    assert!(rows.last().unwrap().delta > 0.0099);
    Some(rows)
}

/// The largest `|error(row)|` over the rows with `δ/R` in `[lo, hi]`.
fn worst(rows: &[Row], lo: f64, hi: f64, error: fn(&Row) -> f64) -> f64 {
    rows.iter()
        .filter(|r| r.delta >= lo - 1e-9 && r.delta <= hi + 1e-9)
        .map(|r| error(r).abs())
        .fold(0.0, f64::max)
}

/// The worst `|F/F_sphere − 1|` for `δ/R ≥ 0.002` and over all rows, printed.
fn against_the_finite_sphere(rows: &[Row]) -> (f64, f64) {
    let large = worst(rows, 0.002, 1.0, |r| r.vs_sphere);
    let all = worst(rows, 0.0, 1.0, |r| r.vs_sphere);
    println!("worst |F/F_sphere - 1|: {large:.4} for delta/R >= 0.002, {all:.4} for all");
    (large, all)
}

#[test]
#[cfg_attr(debug_assertions, ignore = "release only (cargo test --release)")]
fn elastic_sphere_on_a_rigid_plane_follows_hertz() {
    let Some(rows) = press("elastic_sphere_on_a_rigid_plane_follows_hertz", 0.435) else {
        return;
    };
    let (h8, h10) = (
        worst(&rows, 0.0, 0.008, |r| r.vs_hertz),
        worst(&rows, 0.0, 0.01, |r| r.vs_hertz),
    );
    let (s_large, s_all) = against_the_finite_sphere(&rows);
    println!("worst |F/F_Hertz - 1|: {h8:.4} for delta/R <= 0.008, {h10:.4} for delta/R <= 0.01");
    assert!(s_large < 0.01, "{s_large}");
    assert!(s_all < 0.015, "{s_all}");
    assert!(h8 < 0.05, "{h8}");
    assert!(h10 < 0.06, "{h10}");
}

#[test]
#[cfg_attr(debug_assertions, ignore = "release only (cargo test --release)")]
fn nearly_incompressible_sphere_is_within_5_percent_of_hertz() {
    let name = "nearly_incompressible_sphere_is_within_5_percent_of_hertz";
    let Some(rows) = press(name, 0.49) else {
        return;
    };
    let h10 = worst(&rows, 0.0, 0.01, |r| r.vs_hertz);
    let (s_large, s_all) = against_the_finite_sphere(&rows);
    println!("worst |F/F_Hertz - 1|: {h10:.4} for delta/R <= 0.01");
    assert!(s_large < 0.01, "{s_large}");
    assert!(s_all < 0.02, "{s_all}");
    assert!(h10 < 0.05, "{h10}");
}
