//! The thermal part of a subdomain ([`ThermalLists`]: thermal nodes, corner -> node map, contribution slots,
//! boundary lists, forward/reverse halo lists, gap pairs across broken joints) built from the
//! rank's own data alone: its owned triangles, its joints and its vertex stars
//! (`crate::stars`). Set-up and the fracture bookkeeping both build it this way, so a
//! subdomain's thermal topology after breakage is the one a fresh set-up with the same broken
//! joints would give. No MPI, no global arrays.
//!
//! Ownership and order (see `crate::subdomain`): a thermal node belongs to the rank of its
//! lowest corner (its global id); local thermal nodes are the owned ones in ascending global id,
//! then the ghosts in ascending global id; every owned node sums its corner contributions in
//! ascending global corner id.

use crate::comm::Neighbour;
use crate::stars::VertexStars;
use crate::wire::{Decoder, Encoder};
use std::collections::HashMap;

/// The thermal part of a [`crate::subdomain::Subdomain`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ThermalLists {
    /// Local thermal node of each owned corner (3 per owned triangle).
    pub corner_tnode: Vec<u32>,
    /// Global ids of local thermal nodes: owned first, then ghosts.
    pub tnode_gid: Vec<u64>,
    pub n_owned_tnodes: usize,
    /// Per owned thermal node, the boundaries any of its corners (on any rank) lie on: CSR.
    pub tnode_boundary_ptr: Vec<u32>,
    pub tnode_boundary: Vec<u32>,
    /// Per owned thermal node, its contribution sources in ascending global corner id: CSR over
    /// `slot_src`; a source `s < 3 * n_owned_triangles` is a local corner, otherwise entry
    /// `s - 3 n` of the reverse receive buffer.
    pub slot_ptr: Vec<u32>,
    pub slot_src: Vec<u32>,
    /// Halo lists for thermal nodes (forward) and corner contributions (reverse).
    pub neighbours: Vec<Neighbour>,
    /// Heat across broken joints: the local corner, the local thermal node of the coincident
    /// corner across the crack, and half the joint's length (m), one entry per corner.
    pub gap_corner: Vec<u32>,
    pub gap_partner: Vec<u32>,
    pub gap_half_length: Vec<f64>,
    /// The local joint of each gap entry and the joint end (0: nodes a0/b0, 1: a1/b1) its
    /// corner sits at: whether the crack is closed there decides its conductance.
    pub gap_joint: Vec<u32>,
    pub gap_end: Vec<u8>,
}

impl ThermalLists {
    pub fn encode(&self, e: &mut Encoder) {
        e.u64(self.n_owned_tnodes as u64);
        e.u32s(&self.corner_tnode);
        e.u64s(&self.tnode_gid);
        e.u32s(&self.tnode_boundary_ptr);
        e.u32s(&self.tnode_boundary);
        e.u32s(&self.slot_ptr);
        e.u32s(&self.slot_src);
        e.u64(self.neighbours.len() as u64);
        for n in &self.neighbours {
            e.u32s(&[n.rank, n.reverse_recv_offset, n.reverse_recv_len]);
            e.u32s(&n.forward_send);
            e.u32s(&n.forward_recv);
            e.u32s(&n.reverse_send);
        }
        e.u32s(&self.gap_corner);
        e.u32s(&self.gap_partner);
        e.f64s(&self.gap_half_length);
        e.u32s(&self.gap_joint);
        let ends: Vec<u32> = self.gap_end.iter().map(|&k| k as u32).collect();
        e.u32s(&ends);
    }

    pub fn decode(d: &mut Decoder) -> Result<ThermalLists, String> {
        let n_owned_tnodes = d.u64()? as usize;
        let corner_tnode = d.u32s()?;
        let tnode_gid = d.u64s()?;
        let tnode_boundary_ptr = d.u32s()?;
        let tnode_boundary = d.u32s()?;
        let slot_ptr = d.u32s()?;
        let slot_src = d.u32s()?;
        let nn = d.u64()? as usize;
        let mut neighbours = Vec::with_capacity(nn.min(1 << 16));
        for _ in 0..nn {
            let hdr = d.u32s()?;
            if hdr.len() != 3 {
                return Err("corrupt neighbour header".into());
            }
            neighbours.push(Neighbour {
                rank: hdr[0],
                reverse_recv_offset: hdr[1],
                reverse_recv_len: hdr[2],
                forward_send: d.u32s()?,
                forward_recv: d.u32s()?,
                reverse_send: d.u32s()?,
            });
        }
        Ok(ThermalLists {
            corner_tnode,
            tnode_gid,
            n_owned_tnodes,
            tnode_boundary_ptr,
            tnode_boundary,
            slot_ptr,
            slot_src,
            neighbours,
            gap_corner: d.u32s()?,
            gap_partner: d.u32s()?,
            gap_half_length: d.f64s()?,
            gap_joint: d.u32s()?,
            gap_end: d.u32s()?.iter().map(|&k| k as u8).collect(),
        })
    }
}

/// One direction of a broken joint end: heat from the corner of entry `corner` to the thermal
/// node of entry `partner` across the crack. `order` places the four directions of a joint as
/// the set-up always has: a0 -> b0, a1 -> b1, b0 -> a0, b1 -> a1.
struct Gap {
    joint: u64,
    order: u8,
    corner: u32,
    partner: u32,
    half: f64,
    side: u8,
}

/// Builds the thermal lists of the rank that holds `stars`, whose joints are `joint_gid`
/// (ascending). One pass over the rank's stars, indexed by star entry (no global arrays).
pub fn thermal_lists(joint_gid: &[u64], stars: &VertexStars) -> ThermalLists {
    let rank = stars.rank;
    let s = stars;
    let n_entries = s.corner.len();
    // the local corner of each entry whose corner is owned (u32::MAX: another rank's)
    let mut local_corner = vec![u32::MAX; n_entries];
    for (c, &e) in s.own_entry.iter().enumerate() {
        local_corner[e as usize] = c as u32;
    }
    let mut gaps: Vec<Gap> = Vec::new();
    for k in 0..s.end_joint.len() {
        if !s.end_broken[k] {
            continue;
        }
        let [a, b] = s.end_entry[k];
        let side = s.end_side[k];
        for (corner, partner, order) in [(a, b, side), (b, a, 2 + side)] {
            gaps.push(Gap {
                joint: s.end_joint[k],
                order,
                corner,
                partner,
                half: s.end_half[k],
                side,
            });
        }
    }
    // ranks that need an owned thermal node (by root entry) only as a gap partner
    let mut gap_needers: HashMap<u32, Vec<u32>> = HashMap::new();
    for g in &gaps {
        let r = s.corner_rank[g.corner as usize];
        if s.tnode_owner(g.partner) == rank && r != rank {
            gap_needers
                .entry(s.root[g.partner as usize])
                .or_default()
                .push(r);
        }
    }
    gaps.retain(|g| s.corner_rank[g.corner as usize] == rank);
    gaps.sort_unstable_by_key(|g| (g.joint, g.order));

    // thermal nodes by their root entries: owned, then ghosts, each in ascending global id
    let (mut owned, mut ghosts) = (Vec::new(), Vec::new());
    let own_partners = gaps.iter().map(|g| g.partner);
    for e in s.own_entry.iter().copied().chain(own_partners) {
        let r = s.root[e as usize];
        if s.corner_rank[r as usize] == rank {
            owned.push(r);
        } else {
            ghosts.push(r);
        }
    }
    // (a gap partner owned here is also one of our corners' nodes: dedup takes it once)
    for list in [&mut owned, &mut ghosts] {
        list.sort_unstable_by_key(|&r| s.corner[r as usize]);
        list.dedup();
    }
    let n_owned = owned.len();
    let mut roots = owned;
    roots.extend_from_slice(&ghosts);
    let mut local_tnode = vec![u32::MAX; n_entries];
    for (i, &r) in roots.iter().enumerate() {
        local_tnode[r as usize] = i as u32;
    }
    let tnode_of = |e: u32| local_tnode[s.root[e as usize] as usize];
    let corner_tnode: Vec<u32> = s.own_entry.iter().map(|&e| tnode_of(e)).collect();
    // the entries of each owned thermal node, ascending corner id
    let groups: Vec<Vec<u32>> = roots[..n_owned]
        .iter()
        .map(|&r| {
            s.entries(s.star_of_entry(r))
                .filter(|&e| s.root[e as usize] == r)
                .collect()
        })
        .collect();

    // neighbours: ranks with corners in our owned nodes (or needing them as gap partners),
    // and the owners of our ghosts
    let mut nb_ranks: Vec<u32> = ghosts.iter().map(|&r| s.corner_rank[r as usize]).collect();
    for (i, &r) in roots[..n_owned].iter().enumerate() {
        nb_ranks.extend(groups[i].iter().map(|&e| s.corner_rank[e as usize]));
        if let Some(g) = gap_needers.get(&r) {
            nb_ranks.extend_from_slice(g);
        }
    }
    nb_ranks.retain(|&r| r != rank);
    nb_ranks.sort_unstable();
    nb_ranks.dedup();
    let mut neighbours: Vec<Neighbour> = nb_ranks
        .iter()
        .map(|&r| Neighbour {
            rank: r,
            ..Default::default()
        })
        .collect();
    let nb_index = |r: u32| nb_ranks.binary_search(&r).expect("neighbour rank");

    // forward: owned nodes to every rank with a corner in the group (or a gap needing it);
    // ghosts from their owners; both in ascending global id
    for (i, &r) in roots[..n_owned].iter().enumerate() {
        let mut to: Vec<u32> = groups[i]
            .iter()
            .map(|&e| s.corner_rank[e as usize])
            .chain(gap_needers.get(&r).into_iter().flatten().copied())
            .filter(|&q| q != rank)
            .collect();
        to.sort_unstable();
        to.dedup();
        for q in to {
            neighbours[nb_index(q)].forward_send.push(i as u32);
        }
    }
    for (j, &r) in ghosts.iter().enumerate() {
        neighbours[nb_index(s.corner_rank[r as usize])]
            .forward_recv
            .push((n_owned + j) as u32);
    }
    // reverse: our corners whose node is a ghost go to its owner, ascending corner id
    for (c, &e) in s.own_entry.iter().enumerate() {
        let r = s.tnode_owner(e);
        if r != rank {
            neighbours[nb_index(r)].reverse_send.push(c as u32);
        }
    }
    // receive layout: per neighbour (ascending rank), its corners (entries) of our owned
    // nodes in ascending corner id (the neighbour's reverse_send order)
    let mut recv_lists: Vec<Vec<u32>> = vec![Vec::new(); nb_ranks.len()];
    for grp in &groups {
        for &e in grp {
            let r = s.corner_rank[e as usize];
            if r != rank {
                recv_lists[nb_index(r)].push(e);
            }
        }
    }
    let mut recv_pos = vec![u32::MAX; n_entries];
    let mut offset = 0u32;
    for (k, list) in recv_lists.iter_mut().enumerate() {
        list.sort_unstable_by_key(|&e| s.corner[e as usize]);
        neighbours[k].reverse_recv_offset = offset;
        neighbours[k].reverse_recv_len = list.len() as u32;
        for (j, &e) in list.iter().enumerate() {
            recv_pos[e as usize] = offset + j as u32;
        }
        offset += list.len() as u32;
    }
    // slots and boundary lists of owned nodes
    let nc = s.own_entry.len() as u32;
    let mut slot_ptr = vec![0u32];
    let mut slot_src = Vec::new();
    let mut tnode_boundary_ptr = vec![0u32];
    let mut tnode_boundary = Vec::new();
    for grp in &groups {
        let mut bset: Vec<u32> = Vec::new();
        for &e in grp {
            slot_src.push(match local_corner[e as usize] {
                u32::MAX => nc + recv_pos[e as usize],
                c => c,
            });
            bset.extend_from_slice(s.boundaries(e));
        }
        slot_ptr.push(slot_src.len() as u32);
        bset.sort_unstable();
        bset.dedup();
        tnode_boundary.extend_from_slice(&bset);
        tnode_boundary_ptr.push(tnode_boundary.len() as u32);
    }
    ThermalLists {
        corner_tnode,
        tnode_gid: roots.iter().map(|&r| s.corner[r as usize]).collect(),
        n_owned_tnodes: n_owned,
        tnode_boundary_ptr,
        tnode_boundary,
        slot_ptr,
        slot_src,
        neighbours,
        gap_corner: gaps
            .iter()
            .map(|g| local_corner[g.corner as usize])
            .collect(),
        gap_partner: gaps.iter().map(|g| tnode_of(g.partner)).collect(),
        gap_half_length: gaps.iter().map(|g| g.half).collect(),
        gap_joint: gaps
            .iter()
            .map(|g| {
                joint_gid
                    .binary_search(&g.joint)
                    .expect("a broken joint touches the gap corner's triangle")
                    as u32
            })
            .collect(),
        gap_end: gaps.iter().map(|g| g.side).collect(),
    }
}
