//! The 3-vector of the DEM: [`densify_law::polyhedron::Vec3`] (dot, cross,
//! norms, component access by axis index for walls and cell lists), shared
//! with the convex polyhedron of the radical cells.

pub use densify_law::polyhedron::Vec3;
