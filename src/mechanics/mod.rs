//! Mechanics kernels (issue 4 groundwork): constant-strain triangles with thermal stress and the
//! Munjiza/Yan joint law. Plain functions over slices; no MPI, no I/O.

pub mod conditions;
pub mod cst;
pub mod forces;
pub mod integrate;
pub mod joint;
pub mod material;
pub mod newton;
pub mod problem;
