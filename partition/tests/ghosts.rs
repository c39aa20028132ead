//! Ghost layers: hand-checked joint and vertex ghosts on tiny graphs, and brute-force checks on
//! a partitioned grid (ghosts cover every cut joint and every vertex group the rank owns).

mod common;

use std::collections::BTreeSet;

use common::grid;
use fdemtm_partition::{
    ghost_layers, ghost_triangles, owner_of_lowest, partition_kway, vertex_ghost_layers,
    vertex_ghosts, Csr,
};

/// Chain 0-1-2-3-4-5 with a branch 1-6; rank 0 owns {0, 1}, rank 1 the rest.
fn chain() -> (Csr, Vec<u32>) {
    let joints = [[0, 1], [1, 2], [2, 3], [3, 4], [4, 5], [1, 6]];
    (
        Csr::from_joints(7, &joints).unwrap(),
        vec![0, 0, 1, 1, 1, 1, 1],
    )
}

#[test]
fn joint_ghosts_on_hand_graph() {
    let (g, part) = chain();
    assert_eq!(ghost_triangles(&part, 0, &g, 0), Vec::<u32>::new());
    assert_eq!(ghost_triangles(&part, 0, &g, 1), vec![2, 6]);
    assert_eq!(ghost_triangles(&part, 0, &g, 2), vec![2, 3, 6]);
    assert_eq!(ghost_triangles(&part, 0, &g, 3), vec![2, 3, 4, 6]);
    assert_eq!(ghost_triangles(&part, 0, &g, 10), vec![2, 3, 4, 5, 6]);
    assert_eq!(
        ghost_layers(&part, 0, &g, 5),
        vec![vec![2, 6], vec![3], vec![4], vec![5], vec![]]
    );
    assert_eq!(ghost_triangles(&part, 1, &g, 1), vec![1]);
    assert_eq!(ghost_triangles(&part, 1, &g, 2), vec![0, 1]);
    // A rank owning nothing has no ghosts.
    assert_eq!(ghost_triangles(&part, 7, &g, 3), Vec::<u32>::new());
}

#[test]
fn joint_ghosts_of_a_split_owned_set() {
    let (g, _) = chain();
    let part = vec![0, 1, 1, 1, 1, 0, 1];
    assert_eq!(ghost_triangles(&part, 0, &g, 1), vec![1, 4]);
    assert_eq!(
        ghost_layers(&part, 0, &g, 2),
        vec![vec![1, 4], vec![2, 3, 6]]
    );
}

#[test]
fn vertex_ghosts_on_hand_mesh() {
    // 2 x 1 grid: vertices 0 1 2 (bottom row), 3 4 5 (top row).
    // Triangles: 0 = [0,1,4], 1 = [0,4,3], 2 = [1,2,5], 3 = [1,5,4].
    let g = grid(2, 1);
    assert_eq!(
        g.triangle_vertices,
        vec![[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]]
    );
    let csr = Csr::from_joints(g.n_triangles, &g.joints).unwrap();
    let part = vec![1, 0, 1, 1];
    // Through joints, triangle 1 only touches triangle 0 ...
    assert_eq!(ghost_triangles(&part, 0, &csr, 1), vec![0]);
    // ... but it shares vertex 4 with triangle 3 too.
    assert_eq!(vertex_ghosts(&part, 0, &g.triangle_vertices, 1), vec![0, 3]);
    assert_eq!(
        vertex_ghost_layers(&part, 0, &g.triangle_vertices, 2),
        vec![vec![0, 3], vec![2]]
    );
    assert_eq!(
        vertex_ghosts(&part, 0, &g.triangle_vertices, 0),
        Vec::<u32>::new()
    );
    assert_eq!(vertex_ghosts(&part, 1, &g.triangle_vertices, 1), vec![1]);
}

#[test]
fn grid_ghosts_match_brute_force_and_cover_owned_work() {
    let g = grid(24, 18);
    let n = g.n_triangles;
    let csr = Csr::from_joints(n, &g.joints).unwrap();
    let n_parts = 4;
    let part = partition_kway(n, &g.joints, n_parts, None).unwrap();
    // Corners (global node ids 3t+k) grouped by mesh vertex: the thermal-node groups.
    let n_vertices = 25 * 19;
    let mut groups: Vec<Vec<u32>> = vec![Vec::new(); n_vertices];
    for (t, tv) in g.triangle_vertices.iter().enumerate() {
        for (k, &v) in tv.iter().enumerate() {
            groups[v as usize].push(3 * t as u32 + k as u32);
        }
    }
    for rank in 0..n_parts {
        let owned = |t: u32| part[t as usize] == rank;
        // Brute force: 1 and 2 joint hops.
        let mut hop1 = BTreeSet::new();
        for &[a, b] in &g.joints {
            if owned(a) && !owned(b) {
                hop1.insert(b);
            }
            if owned(b) && !owned(a) {
                hop1.insert(a);
            }
        }
        let mut hop2 = hop1.clone();
        for &[a, b] in &g.joints {
            if hop1.contains(&a) && !owned(b) {
                hop2.insert(b);
            }
            if hop1.contains(&b) && !owned(a) {
                hop2.insert(a);
            }
        }
        let g1 = ghost_triangles(&part, rank, &csr, 1);
        let g2 = ghost_triangles(&part, rank, &csr, 2);
        assert_eq!(g1, hop1.iter().copied().collect::<Vec<_>>());
        assert_eq!(g2, hop2.iter().copied().collect::<Vec<_>>());
        assert!(g1.windows(2).all(|w| w[0] < w[1]));

        // Vertex ghosts contain joint ghosts of the same depth.
        let v1 = vertex_ghosts(&part, rank, &g.triangle_vertices, 1);
        let v2 = vertex_ghosts(&part, rank, &g.triangle_vertices, 2);
        assert!(g1.iter().all(|t| v1.binary_search(t).is_ok()));
        assert!(g2.iter().all(|t| v2.binary_search(t).is_ok()));
        assert!(v1.len() > g1.len());

        // Every thermal node the rank owns has all its corners on the rank (owned or ghost).
        let local = |t: u32| owned(t) || v1.binary_search(&t).is_ok();
        for group in &groups {
            if owner_of_lowest(&part, group) == Some(rank) {
                assert!(group.iter().all(|&node| local(node / 3)));
            }
        }
    }
}
