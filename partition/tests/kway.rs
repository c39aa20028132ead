//! partition_kway: quality on a structured grid (non-empty parts, balance, small cut),
//! determinism, weights, tiny/degenerate graphs, and every input error.

mod common;

use common::{grid, part_sizes};
use fdemtm_partition::{partition_kway, PartitionError, PartitionReport};

#[test]
fn grid_fixture_is_consistent() {
    let g = grid(40, 40);
    assert_eq!(g.n_triangles, 3200);
    assert_eq!(g.joints.len(), 1600 + 2 * 40 * 39);
    for &[a, b] in &g.joints {
        assert!(a < b);
        let va = g.triangle_vertices[a as usize];
        let vb = g.triangle_vertices[b as usize];
        let shared = va.iter().filter(|v| vb.contains(v)).count();
        assert_eq!(shared, 2, "joint [{a}, {b}] must sit on a shared edge");
    }
}

#[test]
fn grid_40x40_into_2_3_4_parts_is_balanced_with_small_cut() {
    let g = grid(40, 40);
    for n_parts in [2u32, 3, 4] {
        let part = partition_kway(g.n_triangles, &g.joints, n_parts, None).unwrap();
        assert_eq!(part.len(), g.n_triangles);
        let sizes = part_sizes(&part, n_parts);
        assert!(sizes.iter().all(|&s| s > 0), "empty part: {sizes:?}");
        let r = PartitionReport::new(&part, n_parts, &g.joints, None).unwrap();
        assert!(
            r.imbalance < 1.05,
            "{n_parts} parts: imbalance {}",
            r.imbalance
        );
        // A straight cut through the 40x40 grid crosses ~40-80 joints out of 4720 (~1-2 %);
        // allow a generous 5 %.
        assert!(
            r.edge_cut_fraction < 0.05,
            "{n_parts} parts: cut {} of {} joints",
            r.cut_joints,
            r.n_joints
        );
        assert!(r.cut_joints > 0);
        println!("{r}");
    }
}

#[test]
fn same_input_gives_same_parts() {
    let g = grid(40, 40);
    for n_parts in [2u32, 3, 4, 7] {
        let a = partition_kway(g.n_triangles, &g.joints, n_parts, None).unwrap();
        let b = partition_kway(g.n_triangles, &g.joints, n_parts, None).unwrap();
        assert_eq!(a, b, "{n_parts} parts differ between runs");
    }
}

#[test]
fn joint_order_and_orientation_do_not_change_the_result() {
    let g = grid(30, 20);
    let reference = partition_kway(g.n_triangles, &g.joints, 4, None).unwrap();
    let mut shuffled: Vec<[u32; 2]> = g.joints.iter().rev().map(|&[a, b]| [b, a]).collect();
    shuffled.rotate_left(17);
    let again = partition_kway(g.n_triangles, &shuffled, 4, None).unwrap();
    assert_eq!(reference, again);
}

#[test]
fn one_part_is_all_zero() {
    let g = grid(5, 5);
    let part = partition_kway(g.n_triangles, &g.joints, 1, None).unwrap();
    assert_eq!(part, vec![0; g.n_triangles]);
    assert_eq!(partition_kway(1, &[], 1, None).unwrap(), vec![0]);
}

#[test]
fn weights_balance_work_not_triangle_count() {
    let g = grid(40, 40);
    // Triangles in the left half (columns < 20) cost 3, the rest 1.
    let weights: Vec<i32> = (0..g.n_triangles)
        .map(|t| if (t / 2) % 40 < 20 { 3 } else { 1 })
        .collect();
    let part = partition_kway(g.n_triangles, &g.joints, 2, Some(&weights)).unwrap();
    let r = PartitionReport::new(&part, 2, &g.joints, Some(&weights)).unwrap();
    let wi = r.weighted_imbalance.unwrap();
    assert!(wi < 1.05, "weighted imbalance {wi}");
    // Equal work means unequal triangle counts: the cheap side gets more triangles.
    assert!(r.imbalance > 1.2, "triangle imbalance {}", r.imbalance);
}

#[test]
fn tiny_and_degenerate_graphs_have_no_empty_part() {
    let cases: Vec<(usize, Vec<[u32; 2]>, u32)> = vec![
        (2, vec![[0, 1]], 2),
        (3, vec![[0, 1], [1, 2]], 3),
        (5, vec![[0, 1], [1, 2], [2, 3], [3, 4]], 5),
        (5, vec![[0, 1], [1, 2], [2, 3], [3, 4]], 4),
        (10, vec![], 3),                      // no joints at all
        (6, vec![[0, 1], [2, 3], [4, 5]], 3), // three separate pieces
        (7, vec![[0, 1], [0, 2], [0, 3]], 6), // star plus isolated triangles
        (4, vec![[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]], 4),
    ];
    for (n, joints, k) in cases {
        let part = partition_kway(n, &joints, k, None).unwrap();
        let sizes = part_sizes(&part, k);
        assert!(
            sizes.iter().all(|&s| s > 0),
            "n={n} k={k} joints={joints:?}: sizes {sizes:?}"
        );
        assert_eq!(part, partition_kway(n, &joints, k, None).unwrap());
    }
}

#[test]
fn input_errors() {
    let j = [[0u32, 1], [1, 2], [2, 3]];
    assert!(matches!(
        partition_kway(4, &j, 0, None),
        Err(PartitionError::NoParts)
    ));
    let e = partition_kway(4, &j, 5, None).unwrap_err();
    assert!(matches!(
        e,
        PartitionError::TooManyParts {
            n_parts: 5,
            n_elements: 4
        }
    ));
    assert!(
        e.to_string().contains("more ranks (5) than triangles (4)"),
        "{e}"
    );
    assert!(matches!(
        partition_kway(0, &[], 1, None),
        Err(PartitionError::NoElements)
    ));
    assert!(matches!(
        partition_kway(4, &j, 2, Some(&[1, 1, 1])),
        Err(PartitionError::WeightsLength {
            expected: 4,
            got: 3
        })
    ));
    assert!(matches!(
        partition_kway(4, &j, 2, Some(&[1, 0, 1, 1])),
        Err(PartitionError::NonPositiveWeight {
            element: 1,
            weight: 0
        })
    ));
    assert!(matches!(
        partition_kway(4, &j, 2, Some(&[1, 1, -2, 1])),
        Err(PartitionError::NonPositiveWeight {
            element: 2,
            weight: -2
        })
    ));
    assert!(matches!(
        partition_kway(4, &[[0, 1], [2, 4]], 2, None),
        Err(PartitionError::AdjacencyOutOfRange {
            joint: 1,
            pair: [2, 4],
            n_elements: 4
        })
    ));
    // Out-of-range joints are rejected even for one part (no METIS call).
    assert!(matches!(
        partition_kway(4, &[[0, 9]], 1, None),
        Err(PartitionError::AdjacencyOutOfRange { .. })
    ));
    assert!(matches!(
        partition_kway(4, &[[0, 1], [2, 2]], 2, None),
        Err(PartitionError::SelfJoint {
            joint: 1,
            element: 2
        })
    ));
    assert!(matches!(
        partition_kway(4, &[[0, 1], [1, 2], [1, 0]], 2, None),
        Err(PartitionError::DuplicateJoint { pair: [0, 1] })
    ));
}

#[test]
fn concurrent_calls_stay_deterministic() {
    // METIS keeps its random state in a C global; the crate serialises calls so that threads
    // partitioning at the same time still get the single-threaded answer.
    let g = grid(30, 20);
    let reference = partition_kway(g.n_triangles, &g.joints, 5, None).unwrap();
    let results: Vec<Vec<u32>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..4)
            .map(|_| s.spawn(|| partition_kway(g.n_triangles, &g.joints, 5, None).unwrap()))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for r in results {
        assert_eq!(r, reference);
    }
}
