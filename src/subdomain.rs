//! Subdomains: what one rank holds of the FDEM mesh. Built on rank 0 from the global FDEM mesh,
//! the partition (part of every triangle) and the node binding, then handed to its rank; after
//! that no rank keeps global arrays.
//!
//! Ownership (see also `fdemtm_partition`): a triangle and its three FDEM nodes belong to the
//! triangle's part; a thermal node belongs to the part of the triangle that holds its lowest
//! global corner id (which is the thermal node's global id). A rank's thermal nodes are its
//! owned ones (ascending global id) followed by ghosts (thermal nodes touched by its corners but
//! owned elsewhere, ascending global id).
//!
//! Reproducibility: every owned thermal node sums its corner contributions in ascending global
//! corner id, whether the corner is local or arrives from a neighbour, so fields do not depend
//! on the number of ranks.

use crate::comm::Neighbour;
use crate::mesh::FdemMesh;
use crate::stars::{StarIndex, VertexStars};
use crate::thermal_lists::ThermalLists;

/// One boundary edge of an owned triangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LocalBoundaryEdge {
    /// Local triangle index.
    pub tri: u32,
    pub edge: u8,
    pub boundary: u32,
}

/// A rank's part of the FDEM mesh and its thermal topology.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Subdomain {
    pub rank: u32,
    pub n_ranks: u32,
    pub n_triangles_global: u64,
    pub n_nodes_global: u64,
    pub n_thermal_nodes_global: u64,
    /// Global ids of owned triangles, ascending.
    pub tri_gid: Vec<u64>,
    /// Initial node coordinates, 3 per owned triangle.
    pub node_xy: Vec<[f64; 2]>,
    pub tri_region: Vec<u32>,
    pub region_names: Vec<String>,
    pub boundary_names: Vec<String>,
    /// Boundary edges of owned triangles, sorted by (tri, edge).
    pub boundary_edges: Vec<LocalBoundaryEdge>,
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
    /// Mechanics: ghost triangles (one layer across every cut joint), ascending global id;
    /// local triangle `n_triangles() + k` is ghost `k`.
    pub ghost_tri_gid: Vec<u64>,
    /// Initial node coordinates of ghost triangles, 3 each.
    pub ghost_node_xy: Vec<[f64; 2]>,
    pub ghost_tri_region: Vec<u32>,
    /// Joints touching an owned triangle, ascending global joint id: local triangles and edges.
    pub joint_gid: Vec<u64>,
    pub joint_tri: Vec<[u32; 2]>,
    pub joint_edge: Vec<[u8; 2]>,
    /// For every owned triangle and local edge, the local joint on it (`u32::MAX`: none).
    pub tri_edge_joint: Vec<[u32; 3]>,
    /// Heat across broken joints: the local corner, the local thermal node of the coincident
    /// corner across the crack, and half the joint's length (m), one entry per corner.
    pub gap_corner: Vec<u32>,
    pub gap_partner: Vec<u32>,
    pub gap_half_length: Vec<f64>,
    /// The local joint of each gap entry and the joint end (0: nodes a0/b0, 1: a1/b1) its
    /// corner sits at: whether the crack is closed there decides its conductance.
    pub gap_joint: Vec<u32>,
    pub gap_end: Vec<u8>,
    /// Halo lists for node positions of ghost triangles (forward only: joints on cut edges
    /// are computed by both ranks from the same inputs, each keeping its own side's forces).
    pub mech_neighbours: Vec<Neighbour>,
    /// The vertex stars of the owned corners: what the fracture bookkeeping binds the thermal
    /// nodes from after joints break (`crate::stars`).
    pub stars: VertexStars,
}

impl Subdomain {
    pub fn n_triangles(&self) -> usize {
        self.tri_gid.len()
    }
    pub fn n_tnodes(&self) -> usize {
        self.tnode_gid.len()
    }
    /// Initial area of owned triangle `t` (m^2, positive: triangles are counter-clockwise).
    /// Puts new thermal lists (after breakage) in place of the present ones.
    pub fn set_thermal_lists(&mut self, l: ThermalLists) {
        self.corner_tnode = l.corner_tnode;
        self.tnode_gid = l.tnode_gid;
        self.n_owned_tnodes = l.n_owned_tnodes;
        self.tnode_boundary_ptr = l.tnode_boundary_ptr;
        self.tnode_boundary = l.tnode_boundary;
        self.slot_ptr = l.slot_ptr;
        self.slot_src = l.slot_src;
        self.neighbours = l.neighbours;
        self.gap_corner = l.gap_corner;
        self.gap_partner = l.gap_partner;
        self.gap_half_length = l.gap_half_length;
        self.gap_joint = l.gap_joint;
        self.gap_end = l.gap_end;
    }
    pub fn triangle_area(&self, t: usize) -> f64 {
        let p = &self.node_xy[3 * t..3 * t + 3];
        0.5 * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1])
            - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]))
    }
}

/// Global corner groups: for every thermal node (by global id) the corners bound to it.
pub struct CornerGroups {
    /// Thermal node global id of each corner.
    pub tnode_of_corner: Vec<u64>,
    /// Corners sorted by (thermal node, corner id), CSR by group.
    pub group_ptr: Vec<u32>,
    pub group_corner: Vec<u32>,
    /// Group index of each thermal node global id (`u32::MAX` when the id names no group).
    pub group_of_tnode: Vec<u32>,
}

impl CornerGroups {
    pub fn new(tnode_of_corner: Vec<u64>) -> CornerGroups {
        let n = tnode_of_corner.len();
        let mut order: Vec<u32> = (0..n as u32).collect();
        order.sort_unstable_by_key(|&c| (tnode_of_corner[c as usize], c));
        let mut group_ptr = vec![0u32];
        let mut group_of_tnode = vec![u32::MAX; n];
        for (k, &c) in order.iter().enumerate() {
            let g = tnode_of_corner[c as usize];
            if k == 0 || tnode_of_corner[order[k - 1] as usize] != g {
                if k > 0 {
                    group_ptr.push(k as u32);
                }
                group_of_tnode[g as usize] = (group_ptr.len() - 1) as u32;
            }
        }
        group_ptr.push(n as u32);
        CornerGroups {
            tnode_of_corner,
            group_ptr,
            group_corner: order,
            group_of_tnode,
        }
    }
    pub fn n_groups(&self) -> usize {
        self.group_ptr.len() - 1
    }
    fn corners_of(&self, tnode_gid: u64) -> &[u32] {
        let g = self.group_of_tnode[tnode_gid as usize] as usize;
        &self.group_corner[self.group_ptr[g] as usize..self.group_ptr[g + 1] as usize]
    }
}

/// Builds the subdomain of `rank` from the global FDEM mesh, the part of every triangle and the
/// corner groups of the node binding.
///
/// `broken[j]` marks broken joints (empty: none): their coincident corners are unbound (the
/// groups must come from the same flags) and exchange heat through a gap conductance, so each
/// corner's partner thermal node is made local here.
pub fn build_subdomain(
    fdem: &FdemMesh,
    part: &[u32],
    n_ranks: u32,
    rank: u32,
    groups: &CornerGroups,
    broken: &[bool],
) -> Subdomain {
    let n_tri = fdem.n_triangles();
    let part_of_corner = |c: u64| part[(c / 3) as usize];
    // gap pairs of broken joints: (corner, coincident corner across the crack, half length)
    let mut all_gaps: Vec<(u32, u32, f64, u64, u8)> = Vec::new();
    for (j, joint) in fdem.joints.iter().enumerate() {
        if !broken.get(j).copied().unwrap_or(false) {
            continue;
        }
        let [a0, a1, b0, b1] = joint.nodes();
        let half = 0.5
            * (fdem.node_x[a1 as usize] - fdem.node_x[a0 as usize])
                .hypot(fdem.node_y[a1 as usize] - fdem.node_y[a0 as usize]);
        for (c, p, end) in [(a0, b0, 0), (a1, b1, 1), (b0, a0, 0), (b1, a1, 1)] {
            all_gaps.push((c, p, half, j as u64, end));
        }
    }
    // ranks that need a thermal node only as a gap partner
    let mut gap_needers: std::collections::HashMap<u64, Vec<u32>> = Default::default();
    for &(c, p, ..) in &all_gaps {
        let g = groups.tnode_of_corner[p as usize];
        if part_of_corner(g) == rank && part_of_corner(c as u64) != rank {
            gap_needers
                .entry(g)
                .or_default()
                .push(part_of_corner(c as u64));
        }
    }
    let tri_gid: Vec<u64> = (0..n_tri as u64)
        .filter(|&t| part[t as usize] == rank)
        .collect();
    let mut local_tri = vec![u32::MAX; 0];
    if n_ranks > 1 {
        local_tri = vec![u32::MAX; n_tri];
        for (l, &t) in tri_gid.iter().enumerate() {
            local_tri[t as usize] = l as u32;
        }
    }
    let local_of = |t: u64| -> u32 {
        if n_ranks > 1 {
            local_tri[t as usize]
        } else {
            t as u32
        }
    };
    let n_local = tri_gid.len();

    // geometry and regions
    let mut node_xy = Vec::with_capacity(3 * n_local);
    let mut tri_region = Vec::with_capacity(n_local);
    for &t in &tri_gid {
        for k in 0..3 {
            let c = 3 * t as usize + k;
            node_xy.push([fdem.node_x[c], fdem.node_y[c]]);
        }
        tri_region.push(fdem.triangle_region[t as usize]);
    }
    let boundary_edges: Vec<LocalBoundaryEdge> = fdem
        .boundary_edges
        .iter()
        .filter(|e| part[e.tri as usize] == rank)
        .map(|e| LocalBoundaryEdge {
            tri: local_of(e.tri as u64),
            edge: e.edge,
            boundary: e.boundary,
        })
        .collect();
    // boundaries touched by each corner (global), for the thermal node boundary lists
    let mut corner_boundaries: std::collections::HashMap<u32, Vec<u32>> = Default::default();
    for e in &fdem.boundary_edges {
        for k in [e.edge as u32, (e.edge as u32 + 1) % 3] {
            corner_boundaries
                .entry(3 * e.tri + k)
                .or_default()
                .push(e.boundary);
        }
    }

    // thermal nodes: owned, then ghosts
    let mut owned: Vec<u64> = Vec::new();
    let mut ghosts: Vec<u64> = Vec::new();
    for &t in &tri_gid {
        for k in 0..3 {
            let g = groups.tnode_of_corner[3 * t as usize + k];
            if part_of_corner(g) == rank {
                owned.push(g);
            } else {
                ghosts.push(g);
            }
        }
    }
    let my_gaps: Vec<(u32, u32, f64, u64, u8)> = all_gaps
        .iter()
        .copied()
        .filter(|&(c, ..)| part_of_corner(c as u64) == rank)
        .collect();
    for &(_, p, ..) in &my_gaps {
        let g = groups.tnode_of_corner[p as usize];
        if part_of_corner(g) != rank {
            ghosts.push(g);
        }
    }
    owned.sort_unstable();
    owned.dedup();
    ghosts.sort_unstable();
    ghosts.dedup();
    let n_owned_tnodes = owned.len();
    let mut tnode_gid = owned;
    tnode_gid.extend_from_slice(&ghosts);
    let local_tnode: std::collections::HashMap<u64, u32> = tnode_gid
        .iter()
        .enumerate()
        .map(|(i, &g)| (g, i as u32))
        .collect();
    let corner_tnode: Vec<u32> = tri_gid
        .iter()
        .flat_map(|&t| (0..3).map(move |k| 3 * t as usize + k))
        .map(|c| local_tnode[&groups.tnode_of_corner[c]])
        .collect();

    // neighbours: ranks whose corners touch our owned thermal nodes, or who own our ghosts
    let mut nb_ranks: Vec<u32> = ghosts.iter().map(|&g| part_of_corner(g)).collect();
    for &g in &tnode_gid[..n_owned_tnodes] {
        for &c in groups.corners_of(g) {
            nb_ranks.push(part_of_corner(c as u64));
        }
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
    let nb_index = |r: u32| nb_ranks.binary_search(&r).unwrap();

    // forward: send owned thermal nodes to every neighbour with a corner in the group;
    // receive ghosts from their owners. Both in ascending global id.
    for (i, &g) in tnode_gid[..n_owned_tnodes].iter().enumerate() {
        let mut to: Vec<u32> = groups
            .corners_of(g)
            .iter()
            .map(|&c| part_of_corner(c as u64))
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
        let r = part_of_corner(g);
        neighbours[nb_index(r)]
            .forward_recv
            .push((n_owned_tnodes + j) as u32);
    }
    // reverse: our corners whose thermal node is a ghost go to its owner, ascending corner id
    for (l, &t) in tri_gid.iter().enumerate() {
        for k in 0..3 {
            let g = groups.tnode_of_corner[3 * t as usize + k];
            let r = part_of_corner(g);
            if r != rank {
                neighbours[nb_index(r)]
                    .reverse_send
                    .push((3 * l + k) as u32);
            }
        }
    }
    // receive layout: per neighbour (ascending rank), the neighbour's corners of our owned
    // thermal nodes in ascending corner id (the neighbour's reverse_send order)
    let mut recv_lists: Vec<Vec<u32>> = vec![Vec::new(); nb_ranks.len()];
    for &g in &tnode_gid[..n_owned_tnodes] {
        for &c in groups.corners_of(g) {
            let r = part_of_corner(c as u64);
            if r != rank {
                recv_lists[nb_index(r)].push(c);
            }
        }
    }
    let mut recv_pos: std::collections::HashMap<u32, u32> = Default::default();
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
    // slots and boundary lists of owned thermal nodes
    let mut slot_ptr = vec![0u32];
    let mut slot_src = Vec::new();
    let mut tnode_boundary_ptr = vec![0u32];
    let mut tnode_boundary = Vec::new();
    let nc = 3 * n_local as u32;
    for &g in &tnode_gid[..n_owned_tnodes] {
        let mut bset: Vec<u32> = Vec::new();
        for &c in groups.corners_of(g) {
            let t = (c / 3) as u64;
            if part[t as usize] == rank {
                slot_src.push(3 * local_of(t) + c % 3);
            } else {
                slot_src.push(nc + recv_pos[&c]);
            }
            if let Some(bs) = corner_boundaries.get(&c) {
                bset.extend_from_slice(bs);
            }
        }
        slot_ptr.push(slot_src.len() as u32);
        bset.sort_unstable();
        bset.dedup();
        tnode_boundary.extend_from_slice(&bset);
        tnode_boundary_ptr.push(tnode_boundary.len() as u32);
    }

    let mech = build_mechanics_lists(fdem, part, rank, &tri_gid, &local_of);
    let gap_corner: Vec<u32> = my_gaps
        .iter()
        .map(|&(c, ..)| 3 * local_of((c / 3) as u64) + c % 3)
        .collect();
    let gap_partner: Vec<u32> = my_gaps
        .iter()
        .map(|&(_, p, ..)| local_tnode[&groups.tnode_of_corner[p as usize]])
        .collect();
    let gap_half_length: Vec<f64> = my_gaps.iter().map(|g| g.2).collect();
    let gap_joint: Vec<u32> = my_gaps
        .iter()
        .map(|g| {
            mech.joint_gid
                .binary_search(&g.3)
                .expect("a broken joint touches the gap corner's triangle") as u32
        })
        .collect();
    let gap_end: Vec<u8> = my_gaps.iter().map(|g| g.4).collect();
    let stars = StarIndex::new(fdem).stars_of(fdem, part, rank, &tri_gid, broken);

    Subdomain {
        rank,
        n_ranks,
        n_triangles_global: n_tri as u64,
        n_nodes_global: fdem.n_nodes() as u64,
        n_thermal_nodes_global: groups.n_groups() as u64,
        tri_gid,
        node_xy,
        tri_region,
        region_names: fdem.region_names.clone(),
        boundary_names: fdem.boundary_names.clone(),
        boundary_edges,
        corner_tnode,
        tnode_gid,
        n_owned_tnodes,
        tnode_boundary_ptr,
        tnode_boundary,
        slot_ptr,
        slot_src,
        neighbours,
        ghost_tri_gid: mech.ghost_tri_gid,
        ghost_node_xy: mech.ghost_node_xy,
        ghost_tri_region: mech.ghost_tri_region,
        joint_gid: mech.joint_gid,
        joint_tri: mech.joint_tri,
        joint_edge: mech.joint_edge,
        tri_edge_joint: mech.tri_edge_joint,
        mech_neighbours: mech.mech_neighbours,
        gap_corner,
        gap_partner,
        gap_half_length,
        gap_joint,
        gap_end,
        stars,
    }
}

/// The mechanics part of a subdomain.
struct MechLists {
    ghost_tri_gid: Vec<u64>,
    ghost_node_xy: Vec<[f64; 2]>,
    ghost_tri_region: Vec<u32>,
    joint_gid: Vec<u64>,
    joint_tri: Vec<[u32; 2]>,
    joint_edge: Vec<[u8; 2]>,
    tri_edge_joint: Vec<[u32; 3]>,
    mech_neighbours: Vec<Neighbour>,
}

fn build_mechanics_lists(
    fdem: &FdemMesh,
    part: &[u32],
    rank: u32,
    tri_gid: &[u64],
    local_of: &dyn Fn(u64) -> u32,
) -> MechLists {
    let n_local = tri_gid.len() as u32;
    // joints touching owned triangles (the joint list is sorted by (tri[0], edge[0]))
    let touching: Vec<usize> = (0..fdem.joints.len())
        .filter(|&j| {
            let t = fdem.joints[j].tri;
            part[t[0] as usize] == rank || part[t[1] as usize] == rank
        })
        .collect();
    let mut ghost_tri_gid: Vec<u64> = touching
        .iter()
        .flat_map(|&j| fdem.joints[j].tri)
        .filter(|&t| part[t as usize] != rank)
        .map(|t| t as u64)
        .collect();
    ghost_tri_gid.sort_unstable();
    ghost_tri_gid.dedup();
    let ghost_local = |t: u64| -> u32 {
        n_local + ghost_tri_gid.binary_search(&t).expect("ghost triangle") as u32
    };
    let local_tri = |t: u32| -> u32 {
        if part[t as usize] == rank {
            local_of(t as u64)
        } else {
            ghost_local(t as u64)
        }
    };
    let mut ghost_node_xy = Vec::with_capacity(3 * ghost_tri_gid.len());
    let mut ghost_tri_region = Vec::with_capacity(ghost_tri_gid.len());
    for &t in &ghost_tri_gid {
        for k in 0..3 {
            let c = 3 * t as usize + k;
            ghost_node_xy.push([fdem.node_x[c], fdem.node_y[c]]);
        }
        ghost_tri_region.push(fdem.triangle_region[t as usize]);
    }
    let mut tri_edge_joint = vec![[u32::MAX; 3]; n_local as usize];
    let mut joint_gid = Vec::with_capacity(touching.len());
    let mut joint_tri = Vec::with_capacity(touching.len());
    let mut joint_edge = Vec::with_capacity(touching.len());
    for (l, &j) in touching.iter().enumerate() {
        let jt = fdem.joints[j];
        let lt = [local_tri(jt.tri[0]), local_tri(jt.tri[1])];
        for s in 0..2 {
            if lt[s] < n_local {
                tri_edge_joint[lt[s] as usize][jt.edge[s] as usize] = l as u32;
            }
        }
        joint_gid.push(j as u64);
        joint_tri.push(lt);
        joint_edge.push(jt.edge);
    }
    // forward lists: our owned triangles that are ghosts elsewhere, their ghosts here
    let mut nb: std::collections::BTreeMap<u32, Neighbour> = Default::default();
    for &j in &touching {
        let t = fdem.joints[j].tri;
        let (pa, pb) = (part[t[0] as usize], part[t[1] as usize]);
        if pa != pb {
            let (mine, other, r) = if pa == rank {
                (t[0], t[1], pb)
            } else {
                (t[1], t[0], pa)
            };
            let e = nb.entry(r).or_insert_with(|| Neighbour {
                rank: r,
                ..Default::default()
            });
            // collected as triangle ids here, expanded to nodes below
            e.forward_send.push(mine);
            e.forward_recv.push(other);
        }
    }
    let mech_neighbours = nb
        .into_values()
        .map(|mut n| {
            for list in [&mut n.forward_send, &mut n.forward_recv] {
                list.sort_unstable();
                list.dedup();
                *list = list
                    .iter()
                    .flat_map(|&t| {
                        let l = local_tri(t);
                        [3 * l, 3 * l + 1, 3 * l + 2]
                    })
                    .collect();
            }
            n
        })
        .collect();
    MechLists {
        ghost_tri_gid,
        ghost_node_xy,
        ghost_tri_region,
        joint_gid,
        joint_tri,
        joint_edge,
        tri_edge_joint,
        mech_neighbours,
    }
}

impl Subdomain {
    /// Encodes the subdomain for sending to its rank.
    pub fn encode(&self) -> Vec<u8> {
        let mut e = crate::wire::Encoder::default();
        e.u64s(&[
            self.rank as u64,
            self.n_ranks as u64,
            self.n_triangles_global,
            self.n_nodes_global,
            self.n_thermal_nodes_global,
            self.n_owned_tnodes as u64,
        ]);
        e.u64s(&self.tri_gid);
        let xy: Vec<f64> = self.node_xy.iter().flatten().copied().collect();
        e.f64s(&xy);
        e.u32s(&self.tri_region);
        e.strs(&self.region_names);
        e.strs(&self.boundary_names);
        let be: Vec<u32> = self
            .boundary_edges
            .iter()
            .flat_map(|b| [b.tri, b.edge as u32, b.boundary])
            .collect();
        e.u32s(&be);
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
        e.u64s(&self.ghost_tri_gid);
        let gxy: Vec<f64> = self.ghost_node_xy.iter().flatten().copied().collect();
        e.f64s(&gxy);
        e.u32s(&self.ghost_tri_region);
        e.u64s(&self.joint_gid);
        let jt: Vec<u32> = self.joint_tri.iter().flatten().copied().collect();
        e.u32s(&jt);
        let je: Vec<u32> = self
            .joint_edge
            .iter()
            .flat_map(|e| [e[0] as u32, e[1] as u32])
            .collect();
        e.u32s(&je);
        let tej: Vec<u32> = self.tri_edge_joint.iter().flatten().copied().collect();
        e.u32s(&tej);
        e.u32s(&self.gap_corner);
        e.u32s(&self.gap_partner);
        e.f64s(&self.gap_half_length);
        e.u32s(&self.gap_joint);
        let ends: Vec<u32> = self.gap_end.iter().map(|&k| k as u32).collect();
        e.u32s(&ends);
        e.u64(self.mech_neighbours.len() as u64);
        for n in &self.mech_neighbours {
            e.u32s(&[n.rank]);
            e.u32s(&n.forward_send);
            e.u32s(&n.forward_recv);
        }
        self.stars.encode(&mut e);
        e.buf
    }

    /// Decodes a subdomain sent by rank 0.
    pub fn decode(buf: &[u8]) -> Result<Subdomain, String> {
        let mut d = crate::wire::Decoder::new(buf);
        let h = d.u64s()?;
        if h.len() != 6 {
            return Err("corrupt subdomain header".into());
        }
        let tri_gid = d.u64s()?;
        let xy = d.f64s()?;
        let node_xy = xy.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
        let tri_region = d.u32s()?;
        let region_names = d.strs()?;
        let boundary_names = d.strs()?;
        let be = d.u32s()?;
        let boundary_edges = be
            .chunks_exact(3)
            .map(|c| LocalBoundaryEdge {
                tri: c[0],
                edge: c[1] as u8,
                boundary: c[2],
            })
            .collect();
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
        let ghost_tri_gid = d.u64s()?;
        let gxy = d.f64s()?;
        let ghost_node_xy = gxy.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
        let ghost_tri_region = d.u32s()?;
        let joint_gid = d.u64s()?;
        let jt = d.u32s()?;
        let joint_tri = jt.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
        let je = d.u32s()?;
        let joint_edge = je
            .chunks_exact(2)
            .map(|c| [c[0] as u8, c[1] as u8])
            .collect();
        let tej = d.u32s()?;
        let tri_edge_joint = tej.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let gap_corner = d.u32s()?;
        let gap_partner = d.u32s()?;
        let gap_half_length = d.f64s()?;
        let gap_joint = d.u32s()?;
        let gap_end = d.u32s()?.iter().map(|&k| k as u8).collect();
        let nm = d.u64()? as usize;
        let mut mech_neighbours = Vec::with_capacity(nm.min(1 << 16));
        for _ in 0..nm {
            let r = d.u32s()?;
            mech_neighbours.push(Neighbour {
                rank: *r.first().ok_or("corrupt mechanics neighbour")?,
                forward_send: d.u32s()?,
                forward_recv: d.u32s()?,
                ..Default::default()
            });
        }
        let stars = VertexStars::decode(&mut d)?;
        Ok(Subdomain {
            stars,
            gap_corner,
            gap_partner,
            gap_half_length,
            gap_joint,
            gap_end,
            ghost_tri_gid,
            ghost_node_xy,
            ghost_tri_region,
            joint_gid,
            joint_tri,
            joint_edge,
            tri_edge_joint,
            mech_neighbours,
            rank: h[0] as u32,
            n_ranks: h[1] as u32,
            n_triangles_global: h[2],
            n_nodes_global: h[3],
            n_thermal_nodes_global: h[4],
            n_owned_tnodes: h[5] as usize,
            tri_gid,
            node_xy,
            tri_region,
            region_names,
            boundary_names,
            boundary_edges,
            corner_tnode,
            tnode_gid,
            tnode_boundary_ptr,
            tnode_boundary,
            slot_ptr,
            slot_src,
            neighbours,
        })
    }
}
