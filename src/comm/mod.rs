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
//! - **collectives** (`reduce.rs`): reductions, and gather / all-gather / all-to-all of
//!   variable-length messages, generic over the element: `f64` for floating-point data, or a
//!   typed record of `messages.rs` (ids as integers, flags as booleans, never encoded as
//!   `f64`).
//!
//! The contact borders phase lives with contact (`crate::contact`), its records
//! (`messages::{Offender, RankMap, ContactGhost, ReverseKey}`) here, sent through
//! `Comm::all_gather` and `Comm::all_to_all_v`. A single rank has no neighbours, so every phase
//! is a no-op on the same code path.
//!
//! Two phases outside the time loop call MPI themselves, already with typed buffers: the
//! set-up scatter of the subdomains (`crate::model`: each subdomain as bytes of
//! `crate::wire`, integers as integers) and the field file's redistribution plan
//! (`crate::io::hdf5_output`: triangle ids as `u64`).

pub mod exchange;
pub mod halo;
pub mod messages;
pub mod reduce;

pub use halo::{Halo, HaloStats, Neighbour};
pub use reduce::Comm;
