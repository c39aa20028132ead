//! Vertex-based ghost layers: the non-owned triangles sharing a mesh vertex with the owned set
//! (and, for more layers, with the previous layer). Layer 1 is what binding coincident corners
//! into thermal nodes needs; more layers give a contact search range.

use crate::ghosts::{flatten_sorted, layered_bfs};

/// Ghosts of `rank` by vertex-hop distance: entry `k` holds the sorted ids of the non-owned
/// triangles first reached after `k + 1` steps "share a vertex with". Always `layers` entries.
///
/// `triangle_vertices[t]` are the mesh-vertex ids of triangle `t`'s corners.
/// Panics if `part.len() != triangle_vertices.len()`.
pub fn vertex_ghost_layers(
    part: &[u32],
    rank: u32,
    triangle_vertices: &[[u32; 3]],
    layers: usize,
) -> Vec<Vec<u32>> {
    assert_eq!(
        part.len(),
        triangle_vertices.len(),
        "part vector and triangle_vertices differ in element count"
    );
    if layers == 0 {
        return Vec::new();
    }
    let (offsets, tris) = vertex_to_triangles(triangle_vertices);
    layered_bfs(part, rank, layers, |t, out| {
        for &v in &triangle_vertices[t as usize] {
            out.extend_from_slice(&tris[offsets[v as usize]..offsets[v as usize + 1]]);
        }
    })
}

/// Sorted global ids of the triangles not owned by `rank` within `layers` vertex hops of the
/// owned set; `layers == 1` gives every foreign triangle touching an owned triangle's vertex.
///
/// Panics if `part.len() != triangle_vertices.len()`.
pub fn vertex_ghosts(
    part: &[u32],
    rank: u32,
    triangle_vertices: &[[u32; 3]],
    layers: usize,
) -> Vec<u32> {
    flatten_sorted(vertex_ghost_layers(part, rank, triangle_vertices, layers))
}

/// CSR map vertex -> triangles using it: `(offsets, triangles)`, sized by the largest id.
fn vertex_to_triangles(triangle_vertices: &[[u32; 3]]) -> (Vec<usize>, Vec<u32>) {
    let n_vertices = triangle_vertices
        .iter()
        .flatten()
        .max()
        .map_or(0, |&v| v as usize + 1);
    let mut offsets = vec![0usize; n_vertices + 1];
    for &v in triangle_vertices.iter().flatten() {
        offsets[v as usize + 1] += 1;
    }
    for i in 0..n_vertices {
        offsets[i + 1] += offsets[i];
    }
    let mut fill = offsets.clone();
    let mut tris = vec![0u32; offsets[n_vertices]];
    for (t, tv) in triangle_vertices.iter().enumerate() {
        for &v in tv {
            tris[fill[v as usize]] = t as u32;
            fill[v as usize] += 1;
        }
    }
    (offsets, tris)
}
