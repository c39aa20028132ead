//! Fracture bookkeeping after joints broke: the shared thermal nodes across the broken joints
//! are split on the ranks that hold them, each rank working on its own subdomain. The rank that
//! owns a broken joint sends its id to the ranks that share one of its two vertex stars
//! (`comm::exchange`); every rank marks the joints it hears of in its stars, binds those stars
//! again, and rebuilds the thermal lists of its subdomain (`crate::thermal_lists`). No rank
//! holds the global mesh and nothing goes through rank 0: the exchange and the rebinding cost
//! in proportion to the joints that broke; the lists are rebuilt by one pass over the rank's
//! own subdomain (the thermal problem is reassembled from them anyway, also per rank).

use crate::comm::exchange::exchange_ids;
use crate::comm::Comm;
use crate::stars::VertexStars;
use crate::subdomain::Subdomain;
use crate::thermal_lists::thermal_lists;
use std::time::Instant;

/// What one bookkeeping step did on this rank, for the run's summary.
#[derive(Clone, Copy, Debug, Default)]
pub struct SplitReport {
    /// Joint ids this rank processed (its own and its neighbours'), and the stars it bound
    /// again.
    pub joints: u64,
    pub stars: u64,
    /// Seconds in the exchange with the neighbours (waiting for them included) and the global
    /// node count; in this rank's own work on the stars (addressing the joints, marking them,
    /// binding the stars again); in the rebuild of the thermal lists.
    pub exchange_s: f64,
    pub rebind_s: f64,
    pub lists_s: f64,
}

/// Splits the thermal nodes of `sub` across `broken_owned` (global ids of joints this rank
/// owns that broke since the last call, or any broken joints: marking one twice is harmless).
/// Collective (neighbours exchange, one sum for the global node count).
pub fn split_thermal_nodes(comm: &Comm, sub: &mut Subdomain, broken_owned: &[u64]) -> SplitReport {
    let t0 = Instant::now();
    let (own, send) = addressed(sub, broken_owned);
    let addressed_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let received = exchange_ids(comm, &sub.stars.neighbours, &send);
    let mut exchange_s = t1.elapsed().as_secs_f64();
    let mut all = own;
    all.extend(received.into_iter().flatten());
    let mut report = apply_breaks(sub, &all);
    let t2 = Instant::now();
    sub.n_thermal_nodes_global = comm.sum_u64(sub.thermal.n_owned_tnodes as u64);
    exchange_s += t2.elapsed().as_secs_f64();
    report.exchange_s = exchange_s;
    report.rebind_s += addressed_s;
    report
}

/// The owned broken joints (ascending, once each) and, per star neighbour of `sub`, those of
/// them it must hear of (the ranks that share one of the joint's two stars).
pub fn addressed(sub: &Subdomain, broken_owned: &[u64]) -> (Vec<u64>, Vec<Vec<u64>>) {
    addressed_in(&sub.stars, broken_owned)
}

/// As [`addressed`], for any stars of this rank (the mechanical ties' as well as the thermal
/// binding's).
pub fn addressed_in(stars: &VertexStars, broken_owned: &[u64]) -> (Vec<u64>, Vec<Vec<u64>>) {
    let mut own: Vec<u64> = broken_owned.to_vec();
    own.sort_unstable();
    own.dedup();
    let mut send: Vec<Vec<u64>> = vec![Vec::new(); stars.neighbours.len()];
    for &j in &own {
        for r in stars.ranks_concerned(j) {
            let k = stars
                .neighbours
                .binary_search(&r)
                .expect("a rank sharing a star is a neighbour");
            send[k].push(j);
        }
    }
    (own, send)
}

/// Marks `joints` broken in the stars of `sub` (ids that meet none of them are ignored), binds
/// the stars they touch again and rebuilds the thermal lists. Leaves the global node count to
/// the caller.
pub fn apply_breaks(sub: &mut Subdomain, joints: &[u64]) -> SplitReport {
    let t0 = Instant::now();
    let touched = sub.stars.mark_broken(joints);
    sub.stars.rebind(&touched);
    let rebind_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    sub.thermal = thermal_lists(&sub.joint_gid, &sub.stars);
    SplitReport {
        joints: joints.len() as u64,
        stars: touched.len() as u64,
        exchange_s: 0.0,
        rebind_s,
        lists_s: t1.elapsed().as_secs_f64(),
    }
}
