//! Exchange phase: after joints broke, every rank sends the global ids of the joints it owns
//! that broke to the neighbour ranks whose data they change (the ranks that share a vertex
//! star with them), and receives theirs. Point-to-point between neighbours only, counts first,
//! then ids; no rank collects anything for the others. Once per fracture bookkeeping step,
//! never per time step.

use super::Comm;
use mpi::traits::*;

const TAG_COUNT: i32 = 31;
const TAG_IDS: i32 = 32;

/// Sends `send[k]` to rank `neighbours[k]` and returns what each neighbour sent, in the same
/// order. The neighbour relation must be symmetric (every rank lists the ranks that list it);
/// with no neighbours (one rank) it sends nothing. Collective over the neighbours.
pub fn exchange_ids(comm: &Comm, neighbours: &[u32], send: &[Vec<u64>]) -> Vec<Vec<u64>> {
    assert_eq!(send.len(), neighbours.len(), "one list per neighbour");
    let Some(world) = comm.mpi().filter(|_| !neighbours.is_empty()) else {
        return vec![Vec::new(); neighbours.len()];
    };
    let counts: Vec<u64> = send.iter().map(|v| v.len() as u64).collect();
    let mut recv_counts = vec![0u64; neighbours.len()];
    mpi::request::scope(|scope| {
        let mut reqs = Vec::with_capacity(2 * neighbours.len());
        for (c, &r) in recv_counts.iter_mut().zip(neighbours) {
            let p = world.process_at_rank(r as i32);
            reqs.push(p.immediate_receive_into_with_tag(scope, c, TAG_COUNT));
        }
        for (c, &r) in counts.iter().zip(neighbours) {
            let p = world.process_at_rank(r as i32);
            reqs.push(p.immediate_send_with_tag(scope, c, TAG_COUNT));
        }
        reqs.into_iter().for_each(|q| {
            q.wait();
        });
    });
    let mut recv: Vec<Vec<u64>> = recv_counts
        .iter()
        .map(|&n| vec![0u64; n as usize])
        .collect();
    mpi::request::scope(|scope| {
        let mut reqs = Vec::with_capacity(2 * neighbours.len());
        for (buf, &r) in recv.iter_mut().zip(neighbours) {
            let p = world.process_at_rank(r as i32);
            reqs.push(p.immediate_receive_into_with_tag(scope, &mut buf[..], TAG_IDS));
        }
        for (buf, &r) in send.iter().zip(neighbours) {
            let p = world.process_at_rank(r as i32);
            reqs.push(p.immediate_send_with_tag(scope, &buf[..], TAG_IDS));
        }
        reqs.into_iter().for_each(|q| {
            q.wait();
        });
    });
    recv
}
