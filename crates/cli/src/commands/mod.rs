//! One module per `densify` subcommand.

pub mod dem;
pub mod fit;
pub mod fem;
pub mod law;
pub mod material;
pub mod mesh;
