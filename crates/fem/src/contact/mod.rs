//! Contact of the body with what bounds it, each kind a penalty on a gap
//! that adds its terms to the residual and tangent of
//! [`crate::assembly::Problem::evaluate`] and reports its reaction.
//!
//! * [`plane`]: rigid frictionless planes (the unit cells' walls and mirror
//!   planes, the free sphere's neighbours), a smoothed penalty on the gap
//!   of the boundary TRI6 faces' quadrature points.
//!
//! * [`surface`]: frictionless contact between two deformable TRI6
//!   surfaces (sphere–sphere in packings): closest-point projection on the
//!   curved master face, symmetric two-pass smoothed penalty, consistent
//!   tangent. Not yet assembled into a model (the packing model is to come).

pub mod plane;
pub mod surface;

pub use plane::{ContactFace, FaceMatrix, FaceVector, Penalty, PlaneContact, RigidPlane};
