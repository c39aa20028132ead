//! The local fracture bookkeeping against the global node binding: on a disk with thousands of
//! joints, 40% of them broken in three batches, every rank's subdomain after the local splits
//! equals the one a set-up with the same broken joints builds from the global mesh, and every
//! corner's thermal node is the one `bind_nodes` gives over the whole mesh; on 1, 2 and 3
//! ranks. The exchange between ranks is played here by handing each rank what its neighbours
//! address to it. (Before rank 0's global rebuild was removed, the same test compared the
//! local splits with it, field by field: equal.)

use crate::bookkeeping::{addressed, apply_breaks};
use crate::mesh::generate::{generate, Shape};
use crate::mesh::FdemMesh;
use crate::model::partition;
use crate::stars::StarIndex;
use crate::subdomain::{build_subdomain, Subdomain};
use crate::thermal::binding::bind_nodes;

fn disk() -> FdemMesh {
    let mesh = generate(&Shape::Disk { radius: 0.05 }, 0.004).unwrap();
    FdemMesh::from_mesh(&mesh).unwrap()
}

/// Batch (0, 1, 2) a joint breaks in, or None (a fixed scramble of the joint id).
fn batch(j: usize) -> Option<usize> {
    let h = (j as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
    (h % 10 < 4).then_some((h % 3) as usize)
}

fn global_build(fdem: &FdemMesh, part: &[u32], n: u32, broken: &[bool]) -> Vec<Subdomain> {
    let index = StarIndex::new(fdem);
    let mut subs: Vec<Subdomain> = (0..n)
        .map(|r| build_subdomain(fdem, part, n, r, &index, broken))
        .collect();
    let total: usize = subs.iter().map(|s| s.thermal.n_owned_tnodes).sum();
    subs.iter_mut()
        .for_each(|s| s.n_thermal_nodes_global = total as u64);
    subs
}

#[test]
fn local_splits_equal_the_global_rebinding() {
    let fdem = disk();
    assert!(fdem.joints.len() > 2000, "{}", fdem.joints.len());
    for n in 1..=3u32 {
        let part = match n {
            1 => vec![0; fdem.n_triangles()],
            _ => partition(&fdem, n).unwrap(),
        };
        let mut subs = global_build(&fdem, &part, n, &vec![false; fdem.joints.len()]);
        let mut broken = vec![false; fdem.joints.len()];
        for b in 0..3 {
            let new: Vec<usize> = (0..fdem.joints.len())
                .filter(|&j| batch(j) == Some(b))
                .collect();
            new.iter().for_each(|&j| broken[j] = true);
            // each rank addresses its owned new joints; then each applies what it heard of
            let mut inbox: Vec<Vec<u64>> = vec![Vec::new(); n as usize];
            for (r, sub) in subs.iter().enumerate() {
                let owned: Vec<u64> = new
                    .iter()
                    .filter(|&&j| part[fdem.joints[j].tri[0] as usize] == r as u32)
                    .map(|&j| j as u64)
                    .collect();
                let (own, send) = addressed(sub, &owned);
                inbox[r].extend_from_slice(&own);
                for (k, &to) in sub.stars.neighbours.iter().enumerate() {
                    inbox[to as usize].extend_from_slice(&send[k]);
                }
            }
            for (sub, ids) in subs.iter_mut().zip(&inbox) {
                apply_breaks(sub, ids);
            }
            let total: usize = subs.iter().map(|s| s.thermal.n_owned_tnodes).sum();
            let expect = global_build(&fdem, &part, n, &broken);
            let intact: Vec<bool> = broken.iter().map(|b| !b).collect();
            let bound = bind_nodes(fdem.n_nodes(), &fdem.joints, &intact);
            let mut distinct = bound.clone();
            distinct.sort_unstable();
            distinct.dedup();
            assert_eq!(total, distinct.len());
            for (r, (sub, want)) in subs.iter_mut().zip(&expect).enumerate() {
                sub.n_thermal_nodes_global = total as u64;
                for (c, &t) in sub.thermal.corner_tnode.iter().enumerate() {
                    let g = 3 * sub.tri_gid[c / 3] as usize + c % 3;
                    assert_eq!(sub.thermal.tnode_gid[t as usize], bound[g], "corner {g}");
                }
                assert!(
                    *sub == *want,
                    "{n} ranks, rank {r}, batch {b}: the local split differs from the global \
                     rebinding"
                );
            }
        }
        assert!(subs.iter().all(|s| !s.thermal.gap_corner.is_empty()));
    }
}
