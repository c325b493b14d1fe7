//! Unit-cell meshes for densify: the in-memory quadratic tetrahedral mesh, gmsh
//! driving, MSH readers, uniform refinement and MSH/VTU/PVD/INP writers.
//!
//! # Node ordering (the project's TET10 convention)
//! Corners `0..4`, then the edge nodes
//! `4:(0,1) 5:(1,2) 6:(2,0) 7:(0,3) 8:(1,3) 9:(2,3)`, which is the VTK
//! (`VTK_QUADRATIC_TETRA`, cell type 24) and ABAQUS C3D10 order. Gmsh's type-11
//! element swaps the last two (`8:(2,3) 9:(1,3)`); readers convert once.
//! TRI6: corners `0..3`, then `3:(0,1) 4:(1,2) 5:(2,0)` (gmsh, VTK and ABAQUS agree).
//!
//! # Entry points
//! - [`read_msh`]: gmsh MSH 4.1 (ASCII, binary) and 2.2 (ASCII) into a [`Mesh`];
//! - [`models::load`]`(Model::EighthSphere, &MeshParams::new(r, Level::Default))`:
//!   the committed mesh scaled to radius `r` (no gmsh needed), or a gmsh run
//!   for a level that is not committed; [`models::committed_levels`] lists the
//!   committed levels of a model (every level of both), [`models::committed_mesh`]
//!   gives a file's path;
//! - [`gmsh::Gmsh::locate`] then [`gmsh::Gmsh::generate`] or [`models::generate`];
//! - [`quality::check`]: scaled Jacobians, inverted elements, volume and areas,
//!   [`quality::QualityReport::errors`] against the exact sphere;
//! - [`refine::refine`]: every TET10 into eight on the mesh's own geometry (a
//!   nested family for convergence studies), [`refine::snap_to_sphere`];
//! - [`msh::write_msh22`] (gmsh MSH 2.2 ASCII, read back by gmsh and meshio),
//!   [`vtu::write_vtu`], [`vtu::PvdSeries`] (ParaView) and [`inp::write_inp_mesh`]
//!   (ABAQUS/CalculiX model data into any `Write`, for the caller to append steps);
//! - [`tools::not_run`]: how a test reports a missing external tool (a notice,
//!   or a failure under `DENSIFY_REQUIRE_TOOLS=1`, as in CI).

pub mod element;
pub mod gmsh;
pub mod inp;
mod mesh;
pub mod models;
pub mod msh;
pub mod quality;
pub mod refine;
pub mod structured;
pub mod tools;
pub mod vtu;

pub use mesh::{GroupDim, Mesh, MeshError, PhysicalGroup};
pub use models::{Level, Model};
pub use msh::{read_msh, MshError};
