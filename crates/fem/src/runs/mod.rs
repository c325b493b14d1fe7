//! Run orchestration: runs done into folders and reused by the content hash
//! of their inputs, for `densify mdem compaction`, `densify calibrate` and
//! `densify fit family` (docs/design.md §10, §11). The library computes and
//! tells progress through callbacks; the CLI maps arguments and prints.
//!
//! One concept per module:
//! * [`hash`]: FNV-1a and the executable's digest, of which every
//!   `inputs.hash` is made.
//! * [`mdem`]: one MDEM packing compaction into a folder ([`mdem::execute`])
//!   and its `run.json`.
//! * [`solver_file`]: the solver file of an MDEM run (`--solver FILE`), its
//!   fields written over the run's defaults.
//! * [`resume`]: what a resumed MDEM run must share with its checkpoint's
//!   run, and the `mixed` mark of a folder resumed from other inputs.
//! * [`reuse`]: an MDEM run reused, copied from a committed reference or
//!   computed ([`reuse::run_or_reuse`]).
//! * [`cell_batch`]: a batch of FE unit-cell runs in parallel, each reused
//!   when its inputs are unchanged.
//! * [`error`]: the one error type, [`RunsError`].

pub mod cell_batch;
pub mod error;
pub mod hash;
pub mod mdem;
pub mod resume;
pub mod reuse;
pub mod solver_file;

pub use error::RunsError;
