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

/// Builds the thermal lists of the rank that holds `stars`, whose owned triangles are
/// `tri_gid` (ascending) and whose joints are `joint_gid` (ascending).
pub fn thermal_lists(tri_gid: &[u64], joint_gid: &[u64], stars: &VertexStars) -> ThermalLists {
    let rank = stars.rank;
    let s = stars;
    let local_tri = |t: u64| tri_gid.binary_search(&t).expect("owned triangle") as u32;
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
    // ranks that need an owned thermal node only as a gap partner
    let mut gap_needers: HashMap<u64, Vec<u32>> = HashMap::new();
    for g in &gaps {
        let r = s.corner_rank[g.corner as usize];
        if s.tnode_owner(g.partner) == rank && r != rank {
            gap_needers.entry(s.tnode(g.partner)).or_default().push(r);
        }
    }
    gaps.retain(|g| s.corner_rank[g.corner as usize] == rank);
    gaps.sort_unstable_by_key(|g| (g.joint, g.order));

    // thermal nodes: owned, then ghosts; the root entry of each
    let mut root_of: HashMap<u64, u32> = HashMap::new();
    let (mut owned, mut ghosts) = (Vec::new(), Vec::new());
    let own_partners = gaps.iter().map(|g| g.partner);
    for e in s.own_entry.iter().copied().chain(own_partners) {
        let g = s.tnode(e);
        root_of.insert(g, s.root[e as usize]);
        if s.tnode_owner(e) == rank {
            owned.push(g);
        } else {
            ghosts.push(g);
        }
    }
    // (a gap partner owned here is also one of our corners' nodes: dedup takes it once)
    owned.sort_unstable();
    owned.dedup();
    ghosts.sort_unstable();
    ghosts.dedup();
    let n_owned = owned.len();
    let mut tnode_gid = owned;
    tnode_gid.extend_from_slice(&ghosts);
    let local_tnode: HashMap<u64, u32> = tnode_gid
        .iter()
        .enumerate()
        .map(|(i, &g)| (g, i as u32))
        .collect();
    let corner_tnode: Vec<u32> = s
        .own_entry
        .iter()
        .map(|&e| local_tnode[&s.tnode(e)])
        .collect();
    // the corners (entries) of an owned thermal node, ascending corner id
    let group = |g: u64| -> Vec<u32> {
        let r = root_of[&g];
        s.entries(s.star_of_entry(r))
            .filter(|&e| s.root[e as usize] == r)
            .collect()
    };
    let groups: Vec<Vec<u32>> = tnode_gid[..n_owned].iter().map(|&g| group(g)).collect();

    // neighbours: ranks with corners in our owned nodes (or needing them as gap partners),
    // and the owners of our ghosts
    let owner_of = |g: u64| s.corner_rank[root_of[&g] as usize];
    let mut nb_ranks: Vec<u32> = ghosts.iter().map(|&g| owner_of(g)).collect();
    for (i, &g) in tnode_gid[..n_owned].iter().enumerate() {
        nb_ranks.extend(groups[i].iter().map(|&e| s.corner_rank[e as usize]));
        if let Some(r) = gap_needers.get(&g) {
            nb_ranks.extend_from_slice(r);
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
    for (i, &g) in tnode_gid[..n_owned].iter().enumerate() {
        let mut to: Vec<u32> = groups[i]
            .iter()
            .map(|&e| s.corner_rank[e as usize])
            .chain(gap_needers.get(&g).into_iter().flatten().copied())
            .filter(|&r| r != rank)
            .collect();
        to.sort_unstable();
        to.dedup();
        for r in to {
            neighbours[nb_index(r)].forward_send.push(i as u32);
        }
    }
    for (j, &g) in ghosts.iter().enumerate() {
        neighbours[nb_index(owner_of(g))]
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
    // receive layout: per neighbour (ascending rank), its corners of our owned nodes in
    // ascending corner id (the neighbour's reverse_send order)
    let mut recv_lists: Vec<Vec<u64>> = vec![Vec::new(); nb_ranks.len()];
    for grp in &groups {
        for &e in grp {
            let r = s.corner_rank[e as usize];
            if r != rank {
                recv_lists[nb_index(r)].push(s.corner[e as usize]);
            }
        }
    }
    let mut recv_pos: HashMap<u64, u32> = HashMap::new();
    let mut offset = 0u32;
    for (k, list) in recv_lists.iter_mut().enumerate() {
        list.sort_unstable();
        neighbours[k].reverse_recv_offset = offset;
        neighbours[k].reverse_recv_len = list.len() as u32;
        for (j, &c) in list.iter().enumerate() {
            recv_pos.insert(c, offset + j as u32);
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
            let c = s.corner[e as usize];
            if s.corner_rank[e as usize] == rank {
                slot_src.push(3 * local_tri(c / 3) + (c % 3) as u32);
            } else {
                slot_src.push(nc + recv_pos[&c]);
            }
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
        n_owned_tnodes: n_owned,
        tnode_boundary_ptr,
        tnode_boundary,
        slot_ptr,
        slot_src,
        neighbours,
        gap_corner: gaps
            .iter()
            .map(|g| {
                let c = s.corner[g.corner as usize];
                3 * local_tri(c / 3) + (c % 3) as u32
            })
            .collect(),
        gap_partner: gaps
            .iter()
            .map(|g| local_tnode[&s.tnode(g.partner)])
            .collect(),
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
        tnode_gid,
    }
}
