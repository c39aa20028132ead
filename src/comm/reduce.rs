//! The rank's communicator, global reductions (sums, minima, maxima) and the variable-count
//! collectives (gather, all-gather, all-to-all). The collectives are generic over the message
//! element: `f64` for genuinely floating-point data, or a record of [`super::messages`] (ids as
//! integers, flags as booleans); the single-rank and serial paths copy the message without MPI.
//! Sums of floating-point values across ranks are used only where the result need not be
//! bitwise rank-count independent (CG dot products, norms, energy totals); fields never depend
//! on them.

use mpi::collective::SystemOperation;
use mpi::datatype::PartitionMut;
use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::traits::*;

/// The communicator of a run. `Serial` runs without MPI (unit tests, library use); `Mpi` is a
/// real communicator, possibly of size 1.
pub enum Comm {
    Serial,
    Mpi(SimpleCommunicator),
}

impl Comm {
    pub fn rank(&self) -> usize {
        match self {
            Comm::Serial => 0,
            Comm::Mpi(c) => c.rank() as usize,
        }
    }
    pub fn size(&self) -> usize {
        match self {
            Comm::Serial => 1,
            Comm::Mpi(c) => c.size() as usize,
        }
    }
    pub fn is_root(&self) -> bool {
        self.rank() == 0
    }
    /// The MPI communicator, if any.
    pub fn mpi(&self) -> Option<&SimpleCommunicator> {
        match self {
            Comm::Serial => None,
            Comm::Mpi(c) => Some(c),
        }
    }
    fn reduce_f64(&self, x: f64, op: SystemOperation) -> f64 {
        match self {
            Comm::Serial => x,
            Comm::Mpi(c) => {
                let mut out = 0.0f64;
                c.all_reduce_into(&x, &mut out, op);
                out
            }
        }
    }
    pub fn sum(&self, x: f64) -> f64 {
        self.reduce_f64(x, SystemOperation::sum())
    }
    /// Element-wise global sum of a small vector (energy totals, several dot products at once).
    pub fn sum_slice(&self, x: &mut [f64]) {
        if let Comm::Mpi(c) = self {
            let local = x.to_vec();
            c.all_reduce_into(&local[..], x, SystemOperation::sum());
        }
    }
    /// A global sum that does not depend on the partition: every value is rounded to a fixed
    /// point of 2^-40 of the largest magnitude and the integers are summed exactly. Relative
    /// accuracy ~1e-12 of the largest term; for parameters that must be bitwise identical on
    /// any rank count (damping from the mean element size, say). Up to 2^23 terms per call.
    pub fn sum_exact(&self, local: &[f64]) -> f64 {
        let m = self.max(local.iter().fold(0.0f64, |a, v| a.max(v.abs())));
        if m == 0.0 || !m.is_finite() {
            return self.sum(local.iter().sum());
        }
        let q = (1u64 << 40) as f64 / m;
        let s: i64 = local.iter().map(|v| (v * q).round() as i64).sum();
        let total = match self {
            Comm::Serial => s,
            Comm::Mpi(c) => {
                let mut out = 0i64;
                c.all_reduce_into(&s, &mut out, SystemOperation::sum());
                out
            }
        };
        total as f64 / q
    }
    pub fn min(&self, x: f64) -> f64 {
        self.reduce_f64(x, SystemOperation::min())
    }
    pub fn max(&self, x: f64) -> f64 {
        self.reduce_f64(x, SystemOperation::max())
    }
    pub fn sum_u64(&self, x: u64) -> u64 {
        match self {
            Comm::Serial => x,
            Comm::Mpi(c) => {
                let mut out = 0u64;
                c.all_reduce_into(&x, &mut out, SystemOperation::sum());
                out
            }
        }
    }
    pub fn max_u64(&self, x: u64) -> u64 {
        match self {
            Comm::Serial => x,
            Comm::Mpi(c) => {
                let mut out = 0u64;
                c.all_reduce_into(&x, &mut out, SystemOperation::max());
                out
            }
        }
    }
    /// True on every rank when any rank passes true (used to fail collectively).
    pub fn any(&self, flag: bool) -> bool {
        self.max_u64(flag as u64) != 0
    }
    /// Gathers every rank's values onto rank 0 in rank order (None on other ranks). For small
    /// data only (verification plots, reports), never for fields in the time loop.
    pub fn gather_to_root<T: Message>(&self, local: &[T]) -> Option<Vec<T>> {
        match self {
            Comm::Serial => Some(local.to_vec()),
            Comm::Mpi(c) => {
                let root = c.process_at_rank(0);
                let n = local.len() as i32;
                if c.rank() == 0 {
                    let mut counts = vec![0i32; c.size() as usize];
                    root.gather_into_root(&n, &mut counts[..]);
                    let displs = displacements(&counts);
                    let total: i32 = counts.iter().sum();
                    let mut all = vec![T::default(); total as usize];
                    let mut part = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
                    root.gather_varcount_into_root(local, &mut part);
                    Some(all)
                } else {
                    root.gather_into(&n);
                    root.gather_varcount_into(local);
                    None
                }
            }
        }
    }
    /// Every rank's values concatenated in rank order, on every rank (small data only:
    /// crack events, reports).
    pub fn all_gather<T: Message>(&self, local: &[T]) -> Vec<T> {
        match self {
            Comm::Serial => local.to_vec(),
            Comm::Mpi(c) => {
                let root = c.process_at_rank(0);
                let mut all = self.gather_to_root(local).unwrap_or_default();
                let mut n = all.len() as u64;
                root.broadcast_into(&mut n);
                all.resize(n as usize, T::default());
                root.broadcast_into(&mut all[..]);
                all
            }
        }
    }
    /// Borders phase: every rank sends `send[r]` to rank `r` and receives what every rank sent
    /// it (`result[r]` from rank `r`). Collective; used when ghost lists change (contact
    /// candidates across ranks), never per step.
    pub fn all_to_all_v<T: Message>(&self, send: &[Vec<T>]) -> Vec<Vec<T>> {
        match self {
            Comm::Serial => vec![send.first().cloned().unwrap_or_default()],
            Comm::Mpi(c) => {
                let n = c.size() as usize;
                assert_eq!(send.len(), n, "all_to_all_v: one message per rank");
                let counts: Vec<i32> = send.iter().map(|m| m.len() as i32).collect();
                let mut recv_counts = vec![0i32; n];
                c.all_to_all_into(&counts[..], &mut recv_counts[..]);
                let flat: Vec<T> = send.iter().flatten().copied().collect();
                let sd = displacements(&counts);
                let rd = displacements(&recv_counts);
                let total: i32 = recv_counts.iter().sum();
                let mut all = vec![T::default(); total as usize];
                {
                    let sp = mpi::datatype::Partition::new(&flat[..], &counts[..], &sd[..]);
                    let mut rp = PartitionMut::new(&mut all[..], &recv_counts[..], &rd[..]);
                    c.all_to_all_varcount_into(&sp, &mut rp);
                }
                (0..n)
                    .map(|r| all[rd[r] as usize..(rd[r] + recv_counts[r]) as usize].to_vec())
                    .collect()
            }
        }
    }
    pub fn barrier(&self) {
        if let Comm::Mpi(c) = self {
            c.barrier();
        }
    }
}

/// What the collectives send: a value MPI knows the layout of (a primitive, or a record of
/// [`super::messages`] with a derived datatype), copied as it is.
pub trait Message: Equivalence + Copy + Default {}

impl<T: Equivalence + Copy + Default> Message for T {}

/// Exclusive prefix sums of message counts: where each rank's part starts.
fn displacements(counts: &[i32]) -> Vec<i32> {
    counts
        .iter()
        .scan(0, |acc, &x| {
            let d = *acc;
            *acc += x;
            Some(d)
        })
        .collect()
}
