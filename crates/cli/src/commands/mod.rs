//! One module per `densify` subcommand.

pub mod law;
pub mod material;
pub mod mesh;
