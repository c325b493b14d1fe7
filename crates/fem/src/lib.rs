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
//! [`newton`]).
//!
//! Modules, in the order the algorithm uses them: [`return_map`] (material
//! point, with [`sym_eigen`] for its spectral decompositions), [`tet10`] (element), [`contact`] (planes), [`assembly`] (global
//! system), [`newton`] (load stepping), [`unit_cell`] (models from TOML),
//! [`output`] (files).

pub mod assembly;
pub mod bcc;
pub mod contact;
pub mod elastic_sphere;
pub mod export;
pub mod free_sphere;
pub mod lattice;
pub mod newton;
pub mod output;
pub mod random_planes;
pub mod return_map;
pub mod run;
pub mod surface_contact;
pub mod sym_eigen;
pub mod tet10;
pub mod unit_cell;

#[cfg(test)]
pub(crate) mod testing {
    use densify_law::{Elastic, Hardening, Material};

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
