//! The FDEM mesh: every triangle gets its own three nodes (global node id `3 t + k` for corner
//! `k` of triangle `t`), a 4-node joint element on every edge two triangles share, boundary edges
//! tagged with their boundary, and the map from FDEM nodes back to mesh vertices.
//!
//! Local edge `e` of a triangle runs from corner `e` to corner `(e + 1) % 3`.

use super::quality::{edge_key, find_edge, sorted_edges};
use super::{Mesh, MeshError};

/// A joint element between edge `edge[0]` of triangle `tri[0]` and edge `edge[1]` of
/// triangle `tri[1]`, with `tri[0] < tri[1]`. Its four nodes are the edges' end corners: corner
/// `edge[0]` of `tri[0]` coincides with corner `(edge[1] + 1) % 3` of `tri[1]`, and corner
/// `(edge[0] + 1) % 3` of `tri[0]` with corner `edge[1]` of `tri[1]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Joint {
    pub tri: [u32; 2],
    pub edge: [u8; 2],
}

impl Joint {
    /// The four global FDEM node ids: `[a0, a1, b0, b1]` where `a0`-`a1` is the edge on
    /// `tri[0]` and `b0` coincides with `a0`, `b1` with `a1`.
    pub fn nodes(&self) -> [u32; 4] {
        let (ta, ea) = (self.tri[0], self.edge[0] as u32);
        let (tb, eb) = (self.tri[1], self.edge[1] as u32);
        [
            3 * ta + ea,
            3 * ta + (ea + 1) % 3,
            3 * tb + (eb + 1) % 3,
            3 * tb + eb,
        ]
    }
}

/// Edge `edge` of triangle `tri` lies on boundary `boundary` (index into the boundary names).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BoundaryEdge {
    pub tri: u32,
    pub edge: u8,
    pub boundary: u32,
}

/// The FDEM discretisation of a `Mesh`.
#[derive(Clone, Debug, Default)]
pub struct FdemMesh {
    /// Initial node coordinates, `3 * n_triangles` entries (m).
    pub node_x: Vec<f64>,
    pub node_y: Vec<f64>,
    /// Mesh vertex of each FDEM node.
    pub node_vertex: Vec<u32>,
    /// Region index of each triangle.
    pub triangle_region: Vec<u32>,
    pub region_names: Vec<String>,
    /// Joints on every shared edge, sorted by `(tri[0], edge[0])`.
    pub joints: Vec<Joint>,
    /// Boundary edges sorted by `(tri, edge)`.
    pub boundary_edges: Vec<BoundaryEdge>,
    pub boundary_names: Vec<String>,
    /// Number of mesh vertices (the size of the `node_vertex` range).
    pub n_vertices: usize,
}

impl FdemMesh {
    pub fn n_triangles(&self) -> usize {
        self.triangle_region.len()
    }
    pub fn n_nodes(&self) -> usize {
        self.node_x.len()
    }
    /// Builds the FDEM mesh. The mesh must already have passed `quality::check`.
    pub fn from_mesh(mesh: &Mesh) -> Result<FdemMesh, MeshError> {
        build(mesh)
    }
}

fn build(mesh: &Mesh) -> Result<FdemMesh, MeshError> {
    let nt = mesh.triangles.len();
    let nv = mesh.x.len();
    if nt == 0 {
        return Err(MeshError::Invalid(
            "FDEM mesh: the mesh has no triangles".into(),
        ));
    }
    if 3 * nt > u32::MAX as usize {
        return Err(MeshError::Invalid(format!(
            "FDEM mesh: {nt} triangles need more than 2^32 nodes"
        )));
    }
    if mesh.triangle_region.len() != nt {
        return Err(MeshError::Invalid(format!(
            "FDEM mesh: {nt} triangles but {} triangle region entries",
            mesh.triangle_region.len()
        )));
    }
    let mut node_x = Vec::with_capacity(3 * nt);
    let mut node_y = Vec::with_capacity(3 * nt);
    let mut node_vertex = Vec::with_capacity(3 * nt);
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for &v in tri {
            if v as usize >= nv {
                return Err(MeshError::Invalid(format!(
                    "FDEM mesh: triangle {t} refers to vertex {v}, but there are only {nv} vertices"
                )));
            }
            node_x.push(mesh.x[v as usize]);
            node_y.push(mesh.y[v as usize]);
            node_vertex.push(v);
        }
    }

    // Joints: pairs of uses of one edge. `sorted` is ordered by (key, tri, edge), so within a
    // pair the first entry has the smaller triangle.
    let sorted = sorted_edges(&mesh.triangles);
    let mut joints = Vec::with_capacity(sorted.len() / 2);
    let mut i = 0;
    while i < sorted.len() {
        let mut j = i + 1;
        while j < sorted.len() && sorted[j].key == sorted[i].key {
            j += 1;
        }
        match j - i {
            1 => {}
            2 => joints.push(Joint {
                tri: [sorted[i].tri, sorted[i + 1].tri],
                edge: [sorted[i].edge, sorted[i + 1].edge],
            }),
            n => {
                return Err(MeshError::Invalid(format!(
                    "FDEM mesh: edge {}-{} is shared by {n} triangles (non-manifold mesh)",
                    sorted[i].key >> 32,
                    sorted[i].key as u32
                )))
            }
        }
        i = j;
    }
    joints.sort_unstable_by_key(|jt| (jt.tri[0], jt.edge[0]));

    let mut boundary_edges = Vec::new();
    for (bi, b) in mesh.boundaries.iter().enumerate() {
        for &[p, q] in &b.edges {
            let r = find_edge(&sorted, edge_key(p, q));
            if r.len() != 1 {
                return Err(MeshError::Invalid(format!(
                    "FDEM mesh: edge {p}-{q} of boundary '{}' is an edge of {} triangles, not of \
                     exactly one",
                    b.name,
                    r.len()
                )));
            }
            let e = sorted[r.start];
            boundary_edges.push(BoundaryEdge {
                tri: e.tri,
                edge: e.edge,
                boundary: bi as u32,
            });
        }
    }
    boundary_edges.sort_unstable_by_key(|b| (b.tri, b.edge, b.boundary));

    Ok(FdemMesh {
        node_x,
        node_y,
        node_vertex,
        triangle_region: mesh.triangle_region.clone(),
        region_names: mesh.regions.clone(),
        joints,
        boundary_edges,
        boundary_names: mesh.boundaries.iter().map(|b| b.name.clone()).collect(),
        n_vertices: nv,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::{generate, Shape};
    use crate::mesh::quality::check;
    use crate::mesh::Boundary;

    fn square() -> Mesh {
        Mesh {
            x: vec![0.0, 1.0, 1.0, 0.0, 0.5],
            y: vec![0.0, 0.0, 1.0, 1.0, 0.5],
            triangles: vec![[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]],
            triangle_region: vec![0, 1, 0, 1],
            regions: vec!["granite".into(), "marble".into()],
            boundaries: vec![
                Boundary {
                    name: "bottom".into(),
                    edges: vec![[0, 1]],
                },
                Boundary {
                    name: "sides".into(),
                    edges: vec![[3, 0], [1, 2]],
                },
            ],
        }
    }

    /// Invariants of an FDEM mesh built from `m`.
    fn verify(m: &Mesh, f: &FdemMesh) {
        let nt = m.n_triangles();
        assert_eq!(f.n_triangles(), nt);
        assert_eq!(f.n_nodes(), 3 * nt);
        assert_eq!(f.node_vertex.len(), 3 * nt);
        assert_eq!(f.n_vertices, m.n_vertices());
        for t in 0..nt {
            for k in 0..3 {
                let v = m.triangles[t][k];
                assert_eq!(f.node_vertex[3 * t + k], v);
                assert_eq!(f.node_x[3 * t + k], m.x[v as usize]);
                assert_eq!(f.node_y[3 * t + k], m.y[v as usize]);
            }
        }
        // Joints: one per interior edge, sorted, nodes coincide.
        let sorted = sorted_edges(&m.triangles);
        let mut interior = 0;
        let mut boundary = 0;
        let mut i = 0;
        while i < sorted.len() {
            let mut j = i + 1;
            while j < sorted.len() && sorted[j].key == sorted[i].key {
                j += 1;
            }
            match j - i {
                1 => boundary += 1,
                2 => interior += 1,
                _ => unreachable!(),
            }
            i = j;
        }
        assert_eq!(f.joints.len(), interior);
        assert!(f
            .joints
            .windows(2)
            .all(|w| (w[0].tri[0], w[0].edge[0]) < (w[1].tri[0], w[1].edge[0])));
        for jt in &f.joints {
            assert!(jt.tri[0] < jt.tri[1]);
            let [a0, a1, b0, b1] = jt.nodes();
            assert_eq!(f.node_vertex[a0 as usize], f.node_vertex[b0 as usize]);
            assert_eq!(f.node_vertex[a1 as usize], f.node_vertex[b1 as usize]);
            assert_ne!(f.node_vertex[a0 as usize], f.node_vertex[a1 as usize]);
            assert_eq!(
                (f.node_x[a0 as usize], f.node_y[a0 as usize]),
                (f.node_x[b0 as usize], f.node_y[b0 as usize])
            );
            assert_eq!(a0 / 3, jt.tri[0]);
            assert_eq!(b0 / 3, jt.tri[1]);
        }
        // Euler: 3 T = 2 interior + boundary.
        assert_eq!(3 * nt, 2 * interior + boundary);
        // Boundary edges.
        let named: usize = m.boundaries.iter().map(|b| b.edges.len()).sum();
        assert_eq!(f.boundary_edges.len(), named);
        assert!(f
            .boundary_edges
            .windows(2)
            .all(|w| (w[0].tri, w[0].edge) <= (w[1].tri, w[1].edge)));
        for be in &f.boundary_edges {
            let t = be.tri as usize;
            let (a, b) = (
                m.triangles[t][be.edge as usize],
                m.triangles[t][(be.edge as usize + 1) % 3],
            );
            let bd = &m.boundaries[be.boundary as usize];
            assert!(bd
                .edges
                .iter()
                .any(|e| edge_key(e[0], e[1]) == edge_key(a, b)));
        }
        let names: Vec<String> = m.boundaries.iter().map(|b| b.name.clone()).collect();
        assert_eq!(f.boundary_names, names);
        assert_eq!(f.region_names, m.regions);
        assert_eq!(f.triangle_region, m.triangle_region);
    }

    #[test]
    fn square_split() {
        let m = square();
        check(&m).unwrap();
        let f = FdemMesh::from_mesh(&m).unwrap();
        verify(&m, &f);
        assert_eq!(f.joints.len(), 4);
        assert_eq!(
            f.joints,
            vec![
                Joint {
                    tri: [0, 1],
                    edge: [1, 2]
                },
                Joint {
                    tri: [0, 3],
                    edge: [2, 1]
                },
                Joint {
                    tri: [1, 2],
                    edge: [1, 2]
                },
                Joint {
                    tri: [2, 3],
                    edge: [1, 2]
                },
            ]
        );
        assert_eq!(
            f.boundary_edges,
            vec![
                BoundaryEdge {
                    tri: 0,
                    edge: 0,
                    boundary: 0
                },
                BoundaryEdge {
                    tri: 1,
                    edge: 0,
                    boundary: 1
                },
                BoundaryEdge {
                    tri: 3,
                    edge: 0,
                    boundary: 1
                },
            ]
        );
        // Joint 0: corner 1 of triangle 0 (vertex 1) coincides with corner 0 of triangle 1.
        assert_eq!(f.joints[0].nodes(), [1, 2, 3, 5]);
    }

    #[test]
    fn generated_meshes() {
        for shape in [
            Shape::Rectangle {
                width: 1.0,
                height: 0.5,
            },
            Shape::Block {
                width: 1.0,
                height: 0.5,
            },
            Shape::Annulus {
                inner_radius: 0.2,
                outer_radius: 0.5,
            },
            Shape::PlateWithHole {
                width: 1.0,
                height: 1.0,
                radius: 0.1,
            },
        ] {
            let m = generate(&shape, 0.05).unwrap();
            let f = FdemMesh::from_mesh(&m).unwrap();
            verify(&m, &f);
        }
    }

    #[test]
    fn errors() {
        let mut m = square();
        m.boundaries[0].edges.push([0, 4]);
        match FdemMesh::from_mesh(&m) {
            Err(MeshError::Invalid(msg)) => assert!(msg.contains("'bottom'"), "{msg}"),
            other => panic!("{other:?}"),
        }
        assert!(FdemMesh::from_mesh(&Mesh::default()).is_err());
    }
}
