//! Case files: one TOML file describes a scene (mesh, materials, physics, initial and boundary
//! conditions, time control, output). `load` parses and validates it into a `Scene`; every error
//! names the file, the line and column where it can (from the TOML spans, `spans`) with that
//! line, and the key. SI units throughout (see `UNITS.md`). No solving and no output here.

mod accuracy;
mod contact;
mod features;
mod mechanics;
mod scene;
mod schema;
mod spans;

pub use contact::ContactSetup;
pub use mechanics::{Coupling, Equilibrium, LinearSolver, MechanicsSetup};
pub use scene::{
    load, load_str, CaseError, JointMode, MeshSource, OutputSetup, Scene, Scheme, ThermalSetup,
    MAX_OUTPUT_STEPS,
};
pub use schema::{FractureTable, GrainBoundaryTable, PatchTable, PreCrackTable, VerifySpec};
