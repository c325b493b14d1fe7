//! One module per `densify` subcommand.

pub mod dem;
pub mod fem;
pub mod fit;
pub mod law;
pub mod material;
pub mod mesh;
