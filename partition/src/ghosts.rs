//! Joint-based ghost layers: the non-owned triangles within `layers` joint hops of a rank's
//! owned set ([`ghost_triangles`], or per layer with [`ghost_layers`]). One layer is what the
//! mechanics needs for joint forces across cut joints; contact needs more.

use crate::csr::Csr;

/// Ghosts of `rank` by hop distance: entry `k` holds the sorted ids of the non-owned triangles
/// exactly `k + 1` joint hops from the nearest triangle owned by `rank`. Always `layers`
/// entries (trailing ones may be empty).
///
/// Panics if `part.len() != graph.n_elements()`.
pub fn ghost_layers(part: &[u32], rank: u32, graph: &Csr, layers: usize) -> Vec<Vec<u32>> {
    assert_eq!(
        part.len(),
        graph.n_elements(),
        "part vector and graph differ in element count"
    );
    layered_bfs(part, rank, layers, |t, out| {
        out.extend_from_slice(graph.neighbours(t as usize))
    })
}

/// Sorted global ids of the triangles not owned by `rank` that lie within `layers` joint hops
/// of the owned set (`layers == 0` gives none).
///
/// Panics if `part.len() != graph.n_elements()`.
pub fn ghost_triangles(part: &[u32], rank: u32, graph: &Csr, layers: usize) -> Vec<u32> {
    flatten_sorted(ghost_layers(part, rank, graph, layers))
}

/// Concatenates layers and sorts the ids.
pub(crate) fn flatten_sorted(layers: Vec<Vec<u32>>) -> Vec<u32> {
    let mut all: Vec<u32> = layers.into_iter().flatten().collect();
    all.sort_unstable();
    all
}

/// Multi-source breadth-first search from the triangles of `rank`, `layers` levels deep.
/// `neighbours(t, out)` appends the triangles adjacent to `t` (repeats allowed) to `out`.
pub(crate) fn layered_bfs(
    part: &[u32],
    rank: u32,
    layers: usize,
    mut neighbours: impl FnMut(u32, &mut Vec<u32>),
) -> Vec<Vec<u32>> {
    let mut seen: Vec<bool> = part.iter().map(|&p| p == rank).collect();
    let mut frontier: Vec<u32> = (0..part.len() as u32)
        .filter(|&t| seen[t as usize])
        .collect();
    let mut result = Vec::with_capacity(layers);
    let mut scratch = Vec::new();
    for _ in 0..layers {
        let mut next = Vec::new();
        for &t in &frontier {
            scratch.clear();
            neighbours(t, &mut scratch);
            for &v in &scratch {
                if !seen[v as usize] {
                    seen[v as usize] = true;
                    next.push(v);
                }
            }
        }
        next.sort_unstable();
        frontier.clone_from(&next);
        result.push(next);
    }
    result
}
