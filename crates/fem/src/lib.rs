//! # densify-fem
//!
//! The MDEM side of densify: one sphere (or its eighth) of a finite-strain
//! elastic–plastic material squeezed by rigid frictionless planes, solved with
//! quadratic tetrahedra, the curves `F(h)` that calibrate the DEM law
//! (Harthong et al. 2009, §3).
//!
//! Formulation: total Lagrangian. Unknowns are the nodal displacements `u` in
//! mm; the internal force is `∫ P : ∇₀δu dV₀` with the first Piola–Kirchhoff
//! stress of [`return_map`]; contact is a penalty on the gap to each plane,
//! integrated over the reference area of the boundary TRI6 faces
//! ([`contact`]). Everything derives from one incremental potential, so the
//! tangent is symmetric and is factorised by a sparse `LDLᵀ` ([`assembly`],
//! [`solve`]).
//!
//! Modules, in the order the algorithm uses them: [`return_map`] (material
//! point, with [`sym_eigen`] for its spectral decompositions), [`tet10`]
//! (element), [`contact`] (rigid planes; deformable surfaces), [`assembly`] (global system), [`solve`]
//! (load path, Newton, factorisation), [`unit_cell`] (models from TOML),
//! [`free_sphere`] (a whole sphere with its rigid-body modes), [`packing`]
//! (many deformable spheres in contact with each other and with walls),
//! [`output`] (files), [`runs`] (runs into folders, reused by their inputs).

pub mod assembly;
pub mod bcc;
pub mod contact;
pub mod elastic_sphere;
pub mod export;
pub mod free_sphere;
pub mod lattice;
pub mod output;
pub mod packing;
pub mod random_planes;
pub mod return_map;
pub mod run;
pub mod runs;
pub mod solve;
pub mod sym_eigen;
pub mod tet10;
pub mod unit_cell;

/// The solver's names at their path before [`solve`] was split by concept
/// (`densify_fem::newton::solve_path`, `…::Stop`, …), for callers outside
/// the crate.
pub mod newton {
    pub use crate::solve::{
        solve_path, FactorPrecision, LinearSolver, PathOutcome, SolverSettings, State, StepRecord,
        Stop, Timings,
    };
}

#[cfg(test)]
pub(crate) mod testing {
    use densify_law::{Elastic, Hardening, Material};

    /// The cube `[−½, ½]³` (2 × 2 × 2 hexahedra of 6 TET10) held by the
    /// 3-2-1 [`crate::free_sphere::Pins`], its 6 faces pressed by the 6
    /// axis planes at offset 0.49 (penetration 0.01 mm), plain penalty
    /// 1e4 N/mm³, lead: a small free body in contact on every side.
    pub fn free_box() -> (crate::assembly::Problem, crate::free_sphere::Pins) {
        use crate::assembly::{Problem, ProblemSpec};
        use crate::contact::{Penalty, RigidPlane};
        let mesh = densify_mesh::structured::box_tet10([1.0; 3], [2, 2, 2]);
        let nodes: Vec<[f64; 3]> = mesh.nodes.iter().map(|x| x.map(|v| v - 0.5)).collect();
        let pins = crate::free_sphere::Pins::choose(&nodes);
        let mut faces = Vec::new();
        for name in ["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"] {
            faces.extend(mesh.surface_faces(name).unwrap());
        }
        let planes = (0..6)
            .map(|k| {
                let mut normal = nalgebra::Vector3::zeros();
                normal[k / 2] = if k % 2 == 0 { -1.0 } else { 1.0 };
                RigidPlane {
                    normal,
                    offset: 0.49,
                }
            })
            .collect();
        let problem = Problem::new(ProblemSpec {
            nodes,
            connectivity: mesh.tets.clone(),
            faces,
            planes,
            penalty: Penalty::plain(1e4),
            model: crate::return_map::J2Hencky::new(&lead()),
            constrained: pins.constrained(),
            ties: Vec::new(),
        })
        .unwrap();
        (problem, pins)
    }

    /// `K x` for the symmetric `K` stored as the lower-triangle `values` of
    /// `problem`'s pattern.
    pub fn sym_matvec(problem: &crate::assembly::Problem, values: &[f64], x: &[f64]) -> Vec<f64> {
        let pat = problem.pattern();
        let mut y = vec![0.0; x.len()];
        for c in 0..pat.ncols() {
            let range = pat.col_ptr()[c]..pat.col_ptr()[c + 1];
            for (&r, &v) in pat.row_idx()[range.clone()].iter().zip(&values[range]) {
                y[r] += v * x[c];
                if r != c {
                    y[c] += v * x[r];
                }
            }
        }
        y
    }

    /// Lead, Harthong et al. 2009 §2 (the Ludwik law of their MDEM runs).
    pub fn lead() -> Material {
        Material {
            name: "lead".into(),
            source: None,
            density: None,
            elastic: Elastic {
                young: 10_000.0,
                poisson: 0.435,
            },
            hardening: Hardening::Ludwik {
                sigma_y: 5.0,
                k: 15.5,
                n: 0.35,
            },
        }
    }
}
