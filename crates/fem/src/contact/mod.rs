//! Contact of the body with what bounds it, each kind a penalty on a gap
//! that adds its terms to the residual and tangent of
//! [`crate::assembly::Problem::evaluate`] and reports its reaction.
//!
//! * [`plane`]: rigid frictionless planes (the unit cells' walls and mirror
//!   planes, the free sphere's neighbours), a smoothed penalty on the gap
//!   of the boundary TRI6 faces' quadrature points.
//!
//! Deformable sphere–sphere contact (packings of many spheres) is to come as
//! a sibling `surface` module with the same role.

pub mod plane;

pub use plane::{ContactFace, FaceMatrix, FaceVector, Penalty, PlaneContact, RigidPlane};
