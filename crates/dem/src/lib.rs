//! # densify-dem
//!
//! Discrete elements for the high-density compaction of Harthong et al. (2009),
//! §§ 3.2–5: frictionless spheres whose contact stiffness depends on the local
//! relative density (Eq. 10), computed from radical Voronoi cells (Fig. 4a).
//!
//! | module | concern |
//! |---|---|
//! | [`vec3`] | the 3-vector |
//! | [`boundary`] | walls or periodic cell; strain-controlled load steps |
//! | [`packing`] | spheres, SC/BCC/FCC lattices, random sequential addition |
//! | [`packing_file`] | the packing file (CSV): centres, radii, box, boundary |
//! | [`cell_list`] | neighbour search through periodic images |
//! | [`voronoi`] | radical cells by half-space clipping; ρ_i |
//! | [`contact`] | contact history; Harthong (Eqs. 6–10), Storåkers (Eq. 14), linear, Hertz |
//! | [`output`] | `curve.csv`, contact appearances, VTK point files |
//! | [`solver`] | quasi-static strain-controlled compaction; jammed random starts |
//! | [`lammps`] | a state (data file, densities, contact histories) and an input script for the LAMMPS plugin |
//! | [`lammps_run`] | running such a case in LAMMPS; its thermo rows as `curve.csv` |
//! | [`validation`] | a DEM curve against a reference of the same packing (Fig. 12): relative difference, valid-to density |
//! | [`bench`](mod@bench) | throughput measurements (cells/s, steps/s) |
//!
//! Conventions (docs/design.md §2): units mm, N, MPa; approach `h = r_i + r_j − d`;
//! sphere–wall indentation δ gives `h = 2δ` with `ρ_ij = ρ_i` (mirror image).

pub mod bench;
pub mod boundary;
pub mod cell_list;
pub mod contact;
pub mod lammps;
pub mod lammps_run;
pub mod output;
pub mod packing;
pub mod packing_file;
pub mod solver;
pub mod validation;
pub mod vec3;
pub mod voronoi;

pub use boundary::{BoundaryKind, Domain, LoadMode};
pub use contact::{Contact, ContactLaw, Partner};
pub use packing::{lattice, random_sequential, Lattice, Packing, PackingError};
pub use packing_file::PackingFileError;
pub use solver::{
    jam, Appearance, Compaction, DemError, JamOptions, Jammed, PairDensity, Record, Simulation,
    SolverOptions, Stop,
};
pub use vec3::Vec3;
pub use voronoi::{cell_volumes, CellWorkspace, Polyhedron, Spheres, Tessellation, VoronoiError};
