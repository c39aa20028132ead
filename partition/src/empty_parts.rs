//! Repair for METIS results with empty parts (possible on tiny or disconnected graphs): each
//! empty part receives one triangle from the currently largest part, chosen deterministically.

use crate::csr::Csr;

/// Makes every part in `0..n_parts` non-empty by moving single elements.
///
/// For each empty part (in increasing id) the donor is the largest part (lowest id on ties),
/// and the element moved is the donor's element with the fewest neighbours inside the donor
/// (lowest id on ties), which disturbs the donor's cut the least. Requires
/// `part.len() >= n_parts`, which guarantees the donor has at least two elements.
pub(crate) fn fill_empty_parts(part: &mut [u32], n_parts: u32, graph: &Csr) {
    debug_assert!(part.len() >= n_parts as usize);
    let mut count = vec![0usize; n_parts as usize];
    for &p in part.iter() {
        count[p as usize] += 1;
    }
    for empty in 0..n_parts {
        if count[empty as usize] > 0 {
            continue;
        }
        let donor = (0..n_parts)
            .max_by_key(|&p| (count[p as usize], std::cmp::Reverse(p)))
            .expect("n_parts > 0");
        let moved = (0..part.len())
            .filter(|&e| part[e] == donor)
            .min_by_key(|&e| {
                let inside = graph
                    .neighbours(e)
                    .iter()
                    .filter(|&&v| part[v as usize] == donor)
                    .count();
                (inside, e)
            })
            .expect("donor part is non-empty");
        part[moved] = empty;
        count[donor as usize] -= 1;
        count[empty as usize] += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fills_every_empty_part() {
        // Path 0-1-2-3, all in part 0, four parts wanted.
        let g = Csr::from_joints(4, &[[0, 1], [1, 2], [2, 3]]).unwrap();
        let mut part = vec![0, 0, 0, 0];
        fill_empty_parts(&mut part, 4, &g);
        // Each step moves the lowest-id element with the fewest same-part neighbours:
        // 0 (a leaf), then 1 (now a leaf of the donor), then 2.
        assert_eq!(part, vec![1, 2, 3, 0]);
    }

    #[test]
    fn leaves_full_partitions_alone() {
        let g = Csr::from_joints(4, &[[0, 1], [1, 2], [2, 3]]).unwrap();
        let mut part = vec![0, 0, 1, 1];
        fill_empty_parts(&mut part, 2, &g);
        assert_eq!(part, vec![0, 0, 1, 1]);
    }
}
