//! METIS k-way partitioning of the element graph: [`partition_kway`] (from the joint list) and
//! [`partition_kway_csr`] (from an already built [`Csr`]). Input checks, a fixed METIS seed for
//! reproducibility, and a guarantee that every part is non-empty. METIS calls are serialised
//! process-wide: its random-number state (GKlib `mt[]`) is a C global, so two threads
//! partitioning at once would disturb each other's results.

use std::sync::Mutex;

use crate::csr::Csr;
use crate::empty_parts::fill_empty_parts;
use crate::error::PartitionError;

/// Seed handed to METIS (`METIS_OPTION_SEED`), so the same graph always gives the same parts.
pub const METIS_SEED: i32 = 20_240_601;

/// Held while METIS runs; see the module comment.
static METIS_LOCK: Mutex<()> = Mutex::new(());

/// Partitions `n_elements` triangles, adjacent through the joint pairs `adjacency`, into
/// `n_parts` parts with METIS k-way; returns the part id (`0..n_parts`) of every triangle.
///
/// `weights` (one per triangle, each `> 0`) balances work instead of triangle counts.
/// `n_parts == 1` puts everything in part 0 without calling METIS. The result is
/// deterministic (fixed seed, rows of the graph sorted, METIS calls serialised across threads)
/// and every part is non-empty.
///
/// Errors: `n_parts == 0`, no triangles, `n_parts > n_elements`, weights of the wrong length
/// or not positive, a joint naming a missing triangle, a self- or repeated joint, a METIS
/// failure.
pub fn partition_kway(
    n_elements: usize,
    adjacency: &[[u32; 2]],
    n_parts: u32,
    weights: Option<&[i32]>,
) -> Result<Vec<u32>, PartitionError> {
    check_counts(n_elements, n_parts, weights)?;
    let graph = Csr::from_joints(n_elements, adjacency)?;
    partition_kway_csr(&graph, n_parts, weights)
}

/// As [`partition_kway`], for a graph already in CSR form.
pub fn partition_kway_csr(
    graph: &Csr,
    n_parts: u32,
    weights: Option<&[i32]>,
) -> Result<Vec<u32>, PartitionError> {
    let n = graph.n_elements();
    check_counts(n, n_parts, weights)?;
    if n_parts == 1 {
        return Ok(vec![0; n]);
    }
    let too_large = |what| PartitionError::TooLarge { what };
    let xadj = graph
        .offsets()
        .iter()
        .map(|&o| i32::try_from(o).map_err(|_| too_large("2 x joints exceeds i32::MAX")))
        .collect::<Result<Vec<i32>, _>>()?;
    i32::try_from(n).map_err(|_| too_large("triangles exceed i32::MAX"))?;
    // Element ids are < n <= i32::MAX, so this cast is lossless.
    let adjncy: Vec<i32> = graph.adjacency().iter().map(|&v| v as i32).collect();
    let nparts = i32::try_from(n_parts).map_err(|_| too_large("parts exceed i32::MAX"))?;

    let mut part = vec![0i32; n];
    let metis_err = |e: &dyn std::fmt::Display| PartitionError::Metis(e.to_string());
    let mut g = metis::Graph::new(1, nparts, &xadj, &adjncy)
        .map_err(|e| metis_err(&e))?
        .set_option(metis::option::Seed(METIS_SEED));
    if let Some(w) = weights {
        g = g.set_vwgt(w);
    }
    {
        // A panic elsewhere while holding the lock leaves no METIS state behind: ignore poison.
        let _guard = METIS_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        g.part_kway(&mut part).map_err(|e| metis_err(&e))?;
    }

    let mut part = part
        .into_iter()
        .map(|p| {
            u32::try_from(p)
                .ok()
                .filter(|&p| p < n_parts)
                .ok_or_else(|| PartitionError::Metis(format!("returned part id {p}")))
        })
        .collect::<Result<Vec<u32>, _>>()?;
    fill_empty_parts(&mut part, n_parts, graph);
    Ok(part)
}

/// Checks shared by both entry points: part count against element count, weights.
fn check_counts(
    n_elements: usize,
    n_parts: u32,
    weights: Option<&[i32]>,
) -> Result<(), PartitionError> {
    if n_parts == 0 {
        return Err(PartitionError::NoParts);
    }
    if n_elements == 0 {
        return Err(PartitionError::NoElements);
    }
    if n_parts as usize > n_elements {
        return Err(PartitionError::TooManyParts {
            n_parts,
            n_elements,
        });
    }
    if let Some(w) = weights {
        if w.len() != n_elements {
            return Err(PartitionError::WeightsLength {
                expected: n_elements,
                got: w.len(),
            });
        }
        if let Some((element, &weight)) = w.iter().enumerate().find(|(_, &x)| x <= 0) {
            return Err(PartitionError::NonPositiveWeight { element, weight });
        }
        if w.iter().map(|&x| i64::from(x)).sum::<i64>() > i64::from(i32::MAX) {
            return Err(PartitionError::TooLarge {
                what: "sum of weights exceeds i32::MAX",
            });
        }
    }
    Ok(())
}
