//! Check of an in-memory part vector against the mesh: one entry per triangle, ids in range,
//! no empty part. Used for partitions that come from outside METIS (files, callers).

use crate::error::PartitionError;

/// Checks that `part` has `n_elements` entries, all `< n_parts`, and that every part in
/// `0..n_parts` owns at least one triangle.
pub fn validate_partition(
    part: &[u32],
    n_elements: usize,
    n_parts: u32,
) -> Result<(), PartitionError> {
    if n_parts == 0 {
        return Err(PartitionError::NoParts);
    }
    if part.len() != n_elements {
        return Err(PartitionError::PartLength {
            expected: n_elements,
            got: part.len(),
        });
    }
    let mut used = vec![false; n_parts as usize];
    for (element, &p) in part.iter().enumerate() {
        if p >= n_parts {
            return Err(PartitionError::PartOutOfRange {
                element,
                part: p,
                n_parts,
            });
        }
        used[p as usize] = true;
    }
    match used.iter().position(|&u| !u) {
        Some(p) => Err(PartitionError::EmptyPart {
            part: p as u32,
            n_parts,
        }),
        None => Ok(()),
    }
}
