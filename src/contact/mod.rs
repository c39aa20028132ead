//! Contact between discrete triangles (the "discrete" half of FDEM): the broad phase (which
//! triangle pairs may touch), the narrow phase (Munjiza's potential-based contact force with
//! Coulomb friction and contact damping) and the contact set of a subdomain (participants,
//! candidate pairs and their friction history). Kernels are plain functions over slices: no
//! MPI, no I/O.

pub mod broad;
pub mod narrow;
pub mod set;
