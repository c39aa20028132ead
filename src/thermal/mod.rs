//! Heat conduction on the FDEM mesh: temperatures at thermal nodes (coincident FDEM nodes bound
//! by intact joints share one), lumped capacity, the linear-triangle conduction operator, boundary
//! conditions, and the explicit, theta (backward Euler / Crank-Nicolson) and steady solvers (the
//! last two with PETSc's CG and algebraic multigrid on the assembled operator, `matrix.rs`).
//!
//! Kernels here are plain functions over slices; the solvers reach other ranks only through
//! `comm::Halo` (forward temperatures, reverse corner contributions) and `comm::Comm`
//! reductions.

pub mod bc;
pub mod binding;
pub mod kernels;
mod matrix;
pub mod problem;
pub mod solve;
pub mod step_control;

#[cfg(test)]
mod gap_tests;

pub use bc::{BoundaryCondition, TimeFunction};
pub use problem::ThermalProblem;
pub use step_control::{AdaptiveStep, StepController, StepLog, Verdict};
