//! The solver core of every FE model: a load path followed in increments,
//! each solved by Newton–Raphson with sparse `LDLᵀ` factorisations.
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
//!   symbolic reuse).

pub mod linear;
pub mod newton;
pub mod path;
pub mod settings;
pub mod stepping;

pub use linear::{FactorPrecision, LinearSolver};
pub use newton::Timings;
pub use path::{solve_path, PathOutcome, State, StepRecord};
pub use settings::SolverSettings;
pub use stepping::Stop;
