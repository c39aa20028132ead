//! The only code touching PETSc: its generated bindings (`petsc`, from `build.rs`), its
//! start and end (`init`), and a distributed sparse system solved by a Krylov method with
//! algebraic multigrid (`SparseSystem`). Callers see plain slices, global row numbers and
//! Rust errors; no PETSc type leaves this module.

pub mod init;
#[allow(
    non_upper_case_globals,
    non_camel_case_types,
    non_snake_case,
    dead_code,
    clippy::all
)]
mod petsc;
pub mod sparse;

pub use init::{finalize, petsc_version};
pub use sparse::{LinearResult, LinearSettings, SparseSystem};
