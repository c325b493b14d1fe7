//! The solver core of every FE model: a load path followed in increments,
//! each solved by Newton–Raphson with sparse `LDLᵀ` factorisations.
//!
//! A model is what it contributes through two traits: [`newton::Equations`]
//! (the residual and tangent of a [`crate::assembly::Problem`], the
//! factorisation and solve of that tangent, and any unknowns of its own
//! after the displacement equations) and [`path::PathModel`] (how the load
//! level sets the planes, and what a converged state records). The unit
//! cells are [`path::MovingPlanes`] (planes at `offsets(t)`, nothing more);
//! the free sphere is [`crate::free_sphere::FreeSphere`] (its translation as
//! 3 extra unknowns, a bordered solve); a packing of spheres is
//! [`crate::packing::PackingModel`] (the sphere–sphere contact coupling
//! solved by preconditioned GMRES on the block-diagonal factor). All run the
//! same Newton loop and path driver, so every setting means the same for
//! all.
//!
//! One concept per module, in the order the algorithm uses them:
//! * [`settings`]: the `[solver]` table of a model file;
//! * [`stepping`]: the increments (landmarks, growth, halving, the stop
//!   below `min_step`);
//! * [`path`]: the load path (predictor, plastic start, commit and cut-back
//!   of an increment, the records);
//! * [`newton`]: Newton at one load level (line search, L-BFGS, the
//!   convergence test);
//! * [`linear`]: the factorisation and solves (`f64`/`f32`, LU fallback,
//!   symbolic reuse);
//! * [`krylov`]: restarted GMRES for systems that are only applied.

pub mod krylov;
pub mod linear;
pub mod newton;
pub mod path;
pub mod settings;
pub mod stepping;

pub use linear::{FactorPrecision, LinearSolver};
pub use newton::{Equations, Timings};
pub use path::{follow_path, solve_path, MovingPlanes, PathModel, PathOutcome, State, StepRecord};
pub use settings::SolverSettings;
pub use stepping::Stop;
