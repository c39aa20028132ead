//! PartitionReport: every figure on a hand example, the Display table, and input errors.

use fdemtm_partition::{PartitionError, PartitionReport};

/// Chain 0-1-2-3-4-5 with a branch 1-6, three parts.
const JOINTS: [[u32; 2]; 6] = [[0, 1], [1, 2], [2, 3], [3, 4], [4, 5], [1, 6]];
const PART: [u32; 7] = [0, 0, 1, 1, 2, 2, 1];

#[test]
fn hand_example_figures() {
    let r = PartitionReport::new(&PART, 3, &JOINTS, None).unwrap();
    assert_eq!(r.n_elements, 7);
    assert_eq!(r.n_joints, 6);
    assert_eq!(r.n_parts, 3);
    assert_eq!(r.cut_joints, 3); // [1,2], [3,4], [1,6]
    assert!((r.edge_cut_fraction - 0.5).abs() < 1e-12);
    assert!((r.imbalance - 9.0 / 7.0).abs() < 1e-12);
    assert_eq!(r.weighted_imbalance, None);

    let p: Vec<_> = r
        .parts
        .iter()
        .map(|s| {
            (
                s.part,
                s.triangles,
                s.owned_joints,
                s.cut_joints,
                s.ghosts,
                s.neighbours.clone(),
            )
        })
        .collect();
    assert_eq!(
        p,
        vec![
            (0, 2, 3, 2, 2, vec![1]),
            (1, 3, 2, 3, 2, vec![0, 2]),
            (2, 2, 1, 1, 1, vec![1]),
        ]
    );
    assert!(r.parts.iter().all(|s| s.weight.is_none()));
}

#[test]
fn weighted_figures_and_table() {
    let w = [1, 1, 1, 1, 1, 1, 5];
    let r = PartitionReport::new(&PART, 3, &JOINTS, Some(&w)).unwrap();
    let weights: Vec<_> = r.parts.iter().map(|s| s.weight).collect();
    assert_eq!(weights, vec![Some(2), Some(7), Some(2)]);
    assert!((r.weighted_imbalance.unwrap() - 21.0 / 11.0).abs() < 1e-12);

    let table = r.to_string();
    println!("{table}");
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines[0], "partition: 7 triangles, 6 joints, 3 parts");
    let words = |l: &str| l.split_whitespace().map(str::to_string).collect::<Vec<_>>();
    assert_eq!(
        words(lines[1]),
        [
            "part",
            "triangles",
            "weight",
            "own",
            "joints",
            "cut",
            "joints",
            "ghosts",
            "neighbours"
        ]
    );
    assert_eq!(words(lines[2]), ["0", "2", "2", "3", "2", "2", "1"]);
    assert_eq!(words(lines[3]), ["1", "3", "7", "2", "3", "2", "0", "2"]);
    assert_eq!(words(lines[4]), ["2", "2", "2", "1", "1", "1", "1"]);
    assert_eq!(lines[5], "cut joints: 3 of 6 (50.00 %)");
    assert_eq!(lines[6], "imbalance (max/mean triangles): 1.286");
    assert_eq!(lines[7], "weighted imbalance (max/mean weight): 1.909");
    assert_eq!(lines.len(), 8);
}

#[test]
fn unweighted_table_has_no_weight_column_and_shows_isolated_parts() {
    // Part 1 has no cut joint: its neighbour list prints as "-"; part 2 is empty.
    let r = PartitionReport::new(&[0, 0, 1], 3, &[[0, 1]], None).unwrap();
    let table = r.to_string();
    assert!(!table.contains("weight"));
    let rows: Vec<&str> = table.lines().skip(2).take(3).collect();
    assert_eq!(
        rows[1].split_whitespace().collect::<Vec<_>>(),
        ["1", "1", "0", "0", "0", "-"]
    );
    assert_eq!(
        rows[2].split_whitespace().collect::<Vec<_>>(),
        ["2", "0", "0", "0", "0", "-"]
    );
    assert!((r.imbalance - 2.0).abs() < 1e-12);
    assert_eq!(r.cut_joints, 0);
}

#[test]
fn report_input_errors() {
    assert!(matches!(
        PartitionReport::new(&PART, 0, &JOINTS, None),
        Err(PartitionError::NoParts)
    ));
    assert!(matches!(
        PartitionReport::new(&[0, 3], 3, &[[0, 1]], None),
        Err(PartitionError::PartOutOfRange {
            element: 1,
            part: 3,
            n_parts: 3
        })
    ));
    assert!(matches!(
        PartitionReport::new(&[0, 1], 2, &[[0, 2]], None),
        Err(PartitionError::AdjacencyOutOfRange { joint: 0, .. })
    ));
    assert!(matches!(
        PartitionReport::new(&[0, 1], 2, &[[0, 1]], Some(&[1])),
        Err(PartitionError::WeightsLength { .. })
    ));
    assert!(matches!(
        PartitionReport::new(&[0, 1], 2, &[[0, 1]], Some(&[1, 0])),
        Err(PartitionError::NonPositiveWeight { element: 1, .. })
    ));
}
