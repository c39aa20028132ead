//! [`Csr`]: the element graph (triangles adjacent through joints) in compressed-sparse-row form,
//! built and checked from the joint list `[[a, b]]`. Rows are sorted, so the graph (and hence
//! the METIS result) does not depend on the order in which joints are listed.

use crate::error::PartitionError;

/// Undirected element graph in CSR form: the neighbours of element `i` are
/// `neighbours[offsets[i]..offsets[i + 1]]`, sorted ascending, without repeats or self-loops.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Csr {
    offsets: Vec<usize>,
    neighbours: Vec<u32>,
}

impl Csr {
    /// Builds the graph of `n_elements` elements from joint pairs (each pair once, either
    /// orientation accepted; the mesh convention is `a < b`).
    ///
    /// Errors: an id `>= n_elements` ([`PartitionError::AdjacencyOutOfRange`]), a pair
    /// `[a, a]` ([`PartitionError::SelfJoint`]), the same pair twice
    /// ([`PartitionError::DuplicateJoint`]).
    pub fn from_joints(n_elements: usize, joints: &[[u32; 2]]) -> Result<Csr, PartitionError> {
        if u32::try_from(n_elements).is_err() {
            return Err(PartitionError::TooLarge {
                what: "triangle ids exceed u32",
            });
        }
        let mut degree = vec![0usize; n_elements + 1];
        for (j, &[a, b]) in joints.iter().enumerate() {
            if a as usize >= n_elements || b as usize >= n_elements {
                return Err(PartitionError::AdjacencyOutOfRange {
                    joint: j,
                    pair: [a, b],
                    n_elements,
                });
            }
            if a == b {
                return Err(PartitionError::SelfJoint {
                    joint: j,
                    element: a,
                });
            }
            degree[a as usize + 1] += 1;
            degree[b as usize + 1] += 1;
        }
        for i in 0..n_elements {
            degree[i + 1] += degree[i];
        }
        let offsets = degree;
        let mut fill = offsets.clone();
        let mut neighbours = vec![0u32; 2 * joints.len()];
        for &[a, b] in joints {
            neighbours[fill[a as usize]] = b;
            fill[a as usize] += 1;
            neighbours[fill[b as usize]] = a;
            fill[b as usize] += 1;
        }
        for i in 0..n_elements {
            let row = &mut neighbours[offsets[i]..offsets[i + 1]];
            row.sort_unstable();
            if let Some(w) = row.windows(2).find(|w| w[0] == w[1]) {
                let other = w[0];
                return Err(PartitionError::DuplicateJoint {
                    pair: [(i as u32).min(other), (i as u32).max(other)],
                });
            }
        }
        Ok(Csr {
            offsets,
            neighbours,
        })
    }

    /// Number of elements (graph vertices).
    pub fn n_elements(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Number of joints (undirected edges).
    pub fn n_joints(&self) -> usize {
        self.neighbours.len() / 2
    }

    /// Sorted neighbours of element `i`. Panics if `i >= n_elements()`.
    pub fn neighbours(&self, i: usize) -> &[u32] {
        &self.neighbours[self.offsets[i]..self.offsets[i + 1]]
    }

    /// Row offsets, length `n_elements() + 1`.
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }

    /// Concatenated sorted rows, length `2 * n_joints()`.
    pub fn adjacency(&self) -> &[u32] {
        &self.neighbours
    }
}
