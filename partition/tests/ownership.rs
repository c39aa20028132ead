//! Ownership rules: triangle, joint (lower-id triangle) and coincident-node group (lowest node
//! id), and that on a partitioned grid each cut joint is owned by exactly one rank that has
//! both of its triangles locally with one ghost layer.

mod common;

use common::grid;
use fdemtm_partition::{
    ghost_triangles, joint_owner, node_triangle, owner_of_lowest, partition_kway, triangle_owner,
    Csr,
};

#[test]
fn rules_on_hand_partition() {
    let part = vec![2, 0, 1, 1];
    assert_eq!(triangle_owner(&part, 0), 2);
    assert_eq!(joint_owner(&part, [0, 3]), 2);
    assert_eq!(joint_owner(&part, [3, 0]), 2, "orientation must not matter");
    assert_eq!(joint_owner(&part, [1, 2]), 0);
    assert_eq!(node_triangle(0), 0);
    assert_eq!(node_triangle(5), 1);
    assert_eq!(node_triangle(9), 3);
    // Nodes 11 (triangle 3), 4 (triangle 1), 7 (triangle 2): lowest is 4 -> part[1] = 0.
    assert_eq!(owner_of_lowest(&part, &[11, 4, 7]), Some(0));
    assert_eq!(owner_of_lowest(&part, &[9]), Some(1));
    assert_eq!(owner_of_lowest(&part, &[]), None);
}

#[test]
fn cut_joints_have_one_owner_with_both_sides_local() {
    let g = grid(20, 20);
    let csr = Csr::from_joints(g.n_triangles, &g.joints).unwrap();
    let n_parts = 3;
    let part = partition_kway(g.n_triangles, &g.joints, n_parts, None).unwrap();
    let ghosts: Vec<Vec<u32>> = (0..n_parts)
        .map(|r| ghost_triangles(&part, r, &csr, 1))
        .collect();
    let mut cut = 0;
    for &[a, b] in &g.joints {
        let owner = joint_owner(&part, [a, b]);
        assert_eq!(owner, part[a as usize]);
        if part[a as usize] != part[b as usize] {
            cut += 1;
            assert!(ghosts[owner as usize].binary_search(&b).is_ok());
        }
    }
    assert!(cut > 0);
}
