//! fdemtm: the coupled thermo-mechanical combined finite-discrete element method (FDEM-TM) for
//! thermal cracking of rock. Layers (each uses only those below it):
//! `cli`/`verify` -> `solver` -> `thermal`, `io` -> `case`, `comm` -> `mesh`, `mechanics`.

pub mod bench;
pub mod bookkeeping;
pub mod case;
pub mod checkpoint;
pub mod comm;
pub mod contact;
pub mod coupled;
pub mod guard;
pub mod io;
pub mod joint_sets;
pub mod mechanics;
pub mod mesh;
pub mod model;
pub mod progress;
pub mod report;
pub mod signals;
pub mod solve;
pub mod solver;
pub mod stars;
pub mod step;
pub mod study;
pub mod subdomain;
pub mod thermal;
pub mod thermal_lists;
pub mod verify;
pub mod wire;

#[cfg(test)]
mod bookkeeping_tests;
