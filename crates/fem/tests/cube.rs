//! Homogeneous uniaxial compression of a cube between frictionless planes:
//! the whole solver (element, contact, symmetry elimination, Newton) against
//! the uniaxial hardening curve.

use densify_fem::assembly::{Problem, ProblemSpec};
use densify_fem::contact::{Penalty, RigidPlane};
use densify_fem::newton::{solve_path, SolverSettings, Stop};
use densify_fem::return_map::J2Hencky;
use densify_law::power_fit::uniaxial_stress;
use densify_law::Material;
use densify_mesh::structured::box_tet10;
use nalgebra::Vector3;
use std::path::Path;

fn lead() -> Material {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../calibration/materials/lead.toml");
    Material::read(&p).unwrap()
}

/// Unit cube on the symmetry planes x = y = z = 0, pressed by a plane on top.
fn cube_problem(material: &Material) -> Problem {
    let mesh = box_tet10([1.0; 3], [2, 2, 2]);
    let mut constrained = Vec::new();
    for (axis, name) in ["xmin", "ymin", "zmin"].iter().enumerate() {
        for n in mesh.surface_nodes(name).unwrap() {
            constrained.push(3 * n + axis);
        }
    }
    Problem::new(ProblemSpec {
        nodes: mesh.nodes.clone(),
        connectivity: mesh.tets.clone(),
        faces: mesh.surface_faces("zmax").unwrap(),
        planes: vec![RigidPlane {
            normal: Vector3::new(0.0, 0.0, 1.0),
            offset: 1.0,
        }],
        penalty: Penalty::plain(1e6),
        model: J2Hencky::new(material),
        constrained,
        ties: Vec::new(),
    })
    .unwrap()
}

#[test]
fn uniaxial_compression_follows_the_hardening_curve_to_log_strain_one() {
    let material = lead();
    let mut problem = cube_problem(&material);
    // t is the nominal log strain of the plane: offset = exp(-t).
    let offsets = |t: f64| vec![(-t).exp()];
    let settings = SolverSettings {
        initial_step: 0.01,
        max_step: 0.05,
        ..SolverSettings::default()
    };
    let corner = problem
        .nodes
        .iter()
        .position(|x| *x == [1.0, 1.0, 1.0])
        .unwrap();
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    let mut last_strain = 0.0;
    let out = solve_path(&mut problem, &offsets, 1.0, &settings, &mut |rec, _, st| {
        let u = &st.u[3 * corner..3 * corner + 3];
        let strain = -(1.0 + u[2]).ln();
        let area = (1.0 + u[0]) * (1.0 + u[1]);
        let cauchy = rec.planes[0].reaction / area;
        let reference = uniaxial_stress(&material, strain);
        if strain > 0.01 {
            worst = worst.max((cauchy / reference - 1.0).abs());
            checked += 1;
        }
        last_strain = strain;
    });
    assert_eq!(out.stop, Stop::Completed);
    println!("uniaxial: {checked} states up to log strain {last_strain:.4}, worst relative stress error {worst:.2e}");
    assert!(last_strain > 0.999, "{last_strain}");
    assert!(checked >= 10);
    assert!(worst < 5e-3, "{worst}");
}

#[test]
fn plastic_increment_converges_quadratically() {
    let material = lead();
    let mut problem = cube_problem(&material);
    // A tilted plane makes the deformation inhomogeneous.
    problem.planes[0].normal = Vector3::new(0.2, 0.1, 1.0).normalize();
    let n = problem.planes[0].normal;
    let start = [1.0, 1.0, 1.0f64]
        .iter()
        .zip(n.iter())
        .map(|(a, b)| a * b)
        .sum::<f64>();
    let offsets = move |t: f64| vec![start - t];
    let settings = SolverSettings {
        initial_step: 0.02,
        max_step: 0.02,
        ..SolverSettings::default()
    };
    let out = solve_path(&mut problem, &offsets, 0.1, &settings, &mut |_, _, _| {});
    assert_eq!(out.stop, Stop::Completed, "{}", out.stop);
    let last = out.steps.last().unwrap();
    assert!(last.max_eps_p > 0.01, "plastic step expected");
    let r = &last.residuals;
    println!("residual history of the last increment: {r:?}");
    // Order of convergence from the last three residuals: q = log(r₂/r₁) / log(r₁/r₀).
    assert!(r.len() >= 4, "{r:?}");
    let k = r.len() - 3;
    let order = (r[k + 2] / r[k + 1]).ln() / (r[k + 1] / r[k]).ln();
    println!("estimated order of convergence {order:.2}");
    assert!(order > 1.7, "not quadratic: order {order:.2} in {r:?}");
}
