//! One module per `densify` subcommand.

pub mod dem;
pub mod dem_lammps;
pub mod fem;
pub mod fem_cells;
pub mod fit;
pub mod law;
pub mod material;
pub mod mdem;
pub mod mdem_compare;
pub mod mdem_diff;
pub mod mesh;
pub mod start;
