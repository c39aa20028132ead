//! fdemtm-partition: domain decomposition of the FDEM element graph (triangles adjacent through
//! joints) with METIS k-way. Pure data, testable without MPI; the only I/O is the optional
//! partition-file wrappers in [`read_partition_file`] / [`write_partition_file`].
//!
//! # Mesh conventions
//!
//! * `N` triangles with global ids `0..N`; triangle `t` owns the three nodes `3t, 3t+1, 3t+2`.
//! * A joint sits on every edge two triangles share, given as the pair `[a, b]` with `a < b`.
//! * `triangle_vertices[t]` are the mesh-vertex ids of triangle `t`'s corners; the corners of
//!   the triangles around one vertex are coincident nodes (bound into one thermal node).
//!
//! # Ownership rules
//!
//! Every rank evaluates these from the same part vector, so they agree without communication:
//!
//! 1. **Triangle**: owned by its part, `part[t]` ([`triangle_owner`]). Its three nodes go with it.
//! 2. **Joint** `[a, b]`, `a < b`: owned by the part of its lower-id triangle, `part[a]`
//!    ([`joint_owner`]). A cut joint is therefore computed on exactly one rank, which needs
//!    triangle `b` as a (one-layer, joint-based) ghost.
//! 3. **Group of coincident nodes** (vertex-bound group / thermal node): owned by the part of
//!    the triangle holding the group's lowest global node id ([`owner_of_lowest`]); since node
//!    `3t+k` lies in triangle `t`, that is the lowest-id triangle around the vertex. The owner
//!    needs every triangle at the vertex, i.e. one layer of [`vertex_ghosts`].
//!
//! # Ghosts
//!
//! * [`ghost_triangles`]: non-owned triangles within `layers` joint hops of the owned set
//!   (mechanics: 1 layer).
//! * [`vertex_ghosts`]: non-owned triangles within `layers` "shares a vertex" hops (node
//!   binding: 1 layer; contact: more). Vertex ghosts contain the joint ghosts of the same depth.
//!
//! # Determinism
//!
//! [`partition_kway`] sorts each graph row and fixes the METIS seed ([`METIS_SEED`]): the same
//! graph gives the same parts on every run and rank. Every part is guaranteed non-empty.

mod csr;
mod empty_parts;
mod error;
mod file;
mod ghosts;
mod kway;
mod ownership;
mod report;
mod validate;
mod vertex_ghosts;

pub use csr::Csr;
pub use error::{FileProblem, PartitionError};
pub use file::{format_partition, parse_partition, read_partition_file, write_partition_file};
pub use ghosts::{ghost_layers, ghost_triangles};
pub use kway::{partition_kway, partition_kway_csr, METIS_SEED};
pub use ownership::{
    joint_owner, node_triangle, owner_of_lowest, triangle_owner, NODES_PER_TRIANGLE,
};
pub use report::{PartStats, PartitionReport};
pub use validate::validate_partition;
pub use vertex_ghosts::{vertex_ghost_layers, vertex_ghosts};
