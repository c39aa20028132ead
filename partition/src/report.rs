//! [`PartitionReport`]: per-part and total quality figures of a partition (sizes, cut joints,
//! neighbours, imbalance), with a `Display` table as printed by `fdemtm partition`.

use std::fmt;

use crate::error::PartitionError;

/// Figures for one part.
#[derive(Debug, Clone, PartialEq)]
pub struct PartStats {
    /// Part id.
    pub part: u32,
    /// Triangles owned.
    pub triangles: usize,
    /// Sum of the owned triangles' weights (when weights were given).
    pub weight: Option<i64>,
    /// Joints owned by this part (rule: the part of the joint's lower-id triangle).
    pub owned_joints: usize,
    /// Cut joints with one side in this part.
    pub cut_joints: usize,
    /// Distinct foreign triangles joined to this part (its one-layer joint ghosts).
    pub ghosts: usize,
    /// Other parts sharing a cut joint with this one, sorted.
    pub neighbours: Vec<u32>,
}

/// Quality of a partition of the element graph.
#[derive(Debug, Clone, PartialEq)]
pub struct PartitionReport {
    /// Triangles in the mesh.
    pub n_elements: usize,
    /// Joints (graph edges).
    pub n_joints: usize,
    /// Parts.
    pub n_parts: u32,
    /// One entry per part, in part order.
    pub parts: Vec<PartStats>,
    /// Joints whose two triangles lie in different parts.
    pub cut_joints: usize,
    /// `cut_joints / n_joints` (0 when there are no joints).
    pub edge_cut_fraction: f64,
    /// Largest part's triangle count over the mean `n_elements / n_parts` (1 is perfect).
    pub imbalance: f64,
    /// Largest part weight over the mean part weight (when weights were given).
    pub weighted_imbalance: Option<f64>,
}

impl PartitionReport {
    /// Measures partition `part` (one part id `< n_parts` per triangle) of the graph given by
    /// the joint pairs `adjacency`, optionally with per-triangle `weights`. Empty parts are
    /// reported, not rejected (use [`crate::validate_partition`] for that).
    pub fn new(
        part: &[u32],
        n_parts: u32,
        adjacency: &[[u32; 2]],
        weights: Option<&[i32]>,
    ) -> Result<PartitionReport, PartitionError> {
        let n = part.len();
        if n_parts == 0 {
            return Err(PartitionError::NoParts);
        }
        if let Some((element, &p)) = part.iter().enumerate().find(|(_, &p)| p >= n_parts) {
            return Err(PartitionError::PartOutOfRange {
                element,
                part: p,
                n_parts,
            });
        }
        if let Some(w) = weights {
            if w.len() != n {
                return Err(PartitionError::WeightsLength {
                    expected: n,
                    got: w.len(),
                });
            }
            if let Some((element, &weight)) = w.iter().enumerate().find(|(_, &x)| x <= 0) {
                return Err(PartitionError::NonPositiveWeight { element, weight });
            }
        }
        let k = n_parts as usize;
        let mut triangles = vec![0usize; k];
        for &p in part {
            triangles[p as usize] += 1;
        }
        let weight = weights.map(|w| {
            let mut sum = vec![0i64; k];
            for (&p, &x) in part.iter().zip(w) {
                sum[p as usize] += i64::from(x);
            }
            sum
        });

        let mut owned_joints = vec![0usize; k];
        let mut cut = vec![0usize; k];
        let mut foreign_parts: Vec<Vec<u32>> = vec![Vec::new(); k];
        let mut foreign_tris: Vec<Vec<u32>> = vec![Vec::new(); k];
        let mut cut_joints = 0usize;
        for (j, &[a, b]) in adjacency.iter().enumerate() {
            if a as usize >= n || b as usize >= n {
                return Err(PartitionError::AdjacencyOutOfRange {
                    joint: j,
                    pair: [a, b],
                    n_elements: n,
                });
            }
            let (pa, pb) = (part[a as usize], part[b as usize]);
            owned_joints[part[a.min(b) as usize] as usize] += 1;
            if pa != pb {
                cut_joints += 1;
                cut[pa as usize] += 1;
                cut[pb as usize] += 1;
                foreign_parts[pa as usize].push(pb);
                foreign_parts[pb as usize].push(pa);
                foreign_tris[pa as usize].push(b);
                foreign_tris[pb as usize].push(a);
            }
        }

        let parts = (0..k)
            .map(|p| {
                let mut nb = std::mem::take(&mut foreign_parts[p]);
                nb.sort_unstable();
                nb.dedup();
                let mut gh = std::mem::take(&mut foreign_tris[p]);
                gh.sort_unstable();
                gh.dedup();
                PartStats {
                    part: p as u32,
                    triangles: triangles[p],
                    weight: weight.as_ref().map(|w| w[p]),
                    owned_joints: owned_joints[p],
                    cut_joints: cut[p],
                    ghosts: gh.len(),
                    neighbours: nb,
                }
            })
            .collect();

        let max_over_mean = |max: f64, total: f64| {
            if total > 0.0 {
                max * k as f64 / total
            } else {
                0.0
            }
        };
        let imbalance = max_over_mean(
            triangles.iter().copied().max().unwrap_or(0) as f64,
            n as f64,
        );
        let weighted_imbalance = weight.as_ref().map(|w| {
            max_over_mean(
                w.iter().copied().max().unwrap_or(0) as f64,
                w.iter().sum::<i64>() as f64,
            )
        });
        let edge_cut_fraction = if adjacency.is_empty() {
            0.0
        } else {
            cut_joints as f64 / adjacency.len() as f64
        };
        Ok(PartitionReport {
            n_elements: n,
            n_joints: adjacency.len(),
            n_parts,
            parts,
            cut_joints,
            edge_cut_fraction,
            imbalance,
            weighted_imbalance,
        })
    }
}

impl fmt::Display for PartitionReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let weighted = self.weighted_imbalance.is_some();
        writeln!(
            f,
            "partition: {} triangles, {} joints, {} parts",
            self.n_elements, self.n_joints, self.n_parts
        )?;
        write!(f, "{:>6} {:>10}", "part", "triangles")?;
        if weighted {
            write!(f, " {:>12}", "weight")?;
        }
        writeln!(
            f,
            " {:>11} {:>10} {:>8}  neighbours",
            "own joints", "cut joints", "ghosts"
        )?;
        for s in &self.parts {
            write!(f, "{:>6} {:>10}", s.part, s.triangles)?;
            if weighted {
                write!(f, " {:>12}", s.weight.unwrap_or(0))?;
            }
            let nb: Vec<String> = s.neighbours.iter().map(u32::to_string).collect();
            let nb = if nb.is_empty() {
                "-".to_string()
            } else {
                nb.join(" ")
            };
            writeln!(
                f,
                " {:>11} {:>10} {:>8}  {nb}",
                s.owned_joints, s.cut_joints, s.ghosts
            )?;
        }
        writeln!(
            f,
            "cut joints: {} of {} ({:.2} %)",
            self.cut_joints,
            self.n_joints,
            100.0 * self.edge_cut_fraction
        )?;
        write!(f, "imbalance (max/mean triangles): {:.3}", self.imbalance)?;
        if let Some(w) = self.weighted_imbalance {
            write!(f, "\nweighted imbalance (max/mean weight): {w:.3}")?;
        }
        Ok(())
    }
}
