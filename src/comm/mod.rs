//! Communication: the only code that calls MPI point-to-point or reductions. `Comm` is the rank's
//! view of the run (serial for unit tests, MPI otherwise); `Halo` moves ghost data in named
//! phases:
//! - **forward**: owner values copied onto the ghosts of neighbour ranks (temperatures now;
//!   positions and velocities later);
//! - **reverse**: contributions computed on a rank for entities owned elsewhere are sent to the
//!   owner, which stores them in fixed slots and sums them in global-id order (heat now; joint
//!   and contact forces later).
//!
//! - **exchange** (`exchange.rs`): after joints broke, the ids of the broken joints go to the
//!   neighbour ranks that share a vertex star with them; each rank then rebuilds its own
//!   ghost and halo lists from them (`crate::bookkeeping`), once per bookkeeping step, never
//!   per time step.
//!
//! The contact borders phase lives with contact (`Comm::all_to_all_v`). A single rank has no
//! neighbours, so every phase is a no-op on the same code path.

pub mod exchange;
pub mod halo;
pub mod reduce;

pub use halo::{Halo, HaloStats, Neighbour};
pub use reduce::Comm;
