//! Meshes: the triangulated domain (`Mesh`, from a built-in generator or a Gmsh file) and the
//! FDEM mesh built from it (`FdemMesh`: every triangle owns its three nodes, a 4-node joint on
//! every shared edge). Pure data and kernels: no MPI, no file output.

pub mod fdem;
pub mod feature_report;
pub mod generate;
pub mod gmsh;
pub mod grains;
mod msh_scan;
pub mod network;
pub mod quality;
pub mod random;
pub mod segments;

pub use fdem::{BoundaryEdge, FdemMesh, Joint};

/// A conforming triangulation with named boundaries and material regions.
///
/// Triangles are counter-clockwise (positive area). Boundary edges are vertex pairs; each
/// boundary edge belongs to exactly one triangle. SI units (m).
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Vertex x coordinates (m).
    pub x: Vec<f64>,
    /// Vertex y coordinates (m).
    pub y: Vec<f64>,
    /// Vertex indices of each triangle, counter-clockwise.
    pub triangles: Vec<[u32; 3]>,
    /// Region (material) index of each triangle, into `regions`.
    pub triangle_region: Vec<u32>,
    /// Region names; at least one (`"rock"` for generated meshes).
    pub regions: Vec<String>,
    /// Named boundaries: each a set of boundary edges.
    pub boundaries: Vec<Boundary>,
}

/// A named part of the boundary: a list of edges (vertex pairs) on the outer or inner boundary.
#[derive(Clone, Debug, Default)]
pub struct Boundary {
    pub name: String,
    pub edges: Vec<[u32; 2]>,
}

impl Mesh {
    pub fn n_vertices(&self) -> usize {
        self.x.len()
    }
    pub fn n_triangles(&self) -> usize {
        self.triangles.len()
    }
    /// Index of the named boundary, if it exists.
    pub fn boundary_index(&self, name: &str) -> Option<usize> {
        self.boundaries.iter().position(|b| b.name == name)
    }
    /// Signed area of triangle `t` (positive when counter-clockwise).
    pub fn triangle_area(&self, t: usize) -> f64 {
        let [a, b, c] = self.triangles[t].map(|v| v as usize);
        0.5 * ((self.x[b] - self.x[a]) * (self.y[c] - self.y[a])
            - (self.x[c] - self.x[a]) * (self.y[b] - self.y[a]))
    }
}

/// Errors of mesh generation, import and checking. Every message names what is wrong and where.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("{0}")]
    Invalid(String),
    #[error("{path}: {msg}")]
    File { path: String, msg: String },
}
