//! Subdomains: what one rank holds of the FDEM mesh. Built on rank 0 from the global FDEM mesh
//! and the partition (part of every triangle), then handed to its rank; after that no rank
//! keeps global arrays, and only the fracture bookkeeping changes a subdomain (its vertex
//! stars and thermal lists, `crate::bookkeeping`; the thermal lists are built by
//! `crate::thermal_lists` both at set-up and after breakage).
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
use crate::thermal_lists::{thermal_lists, ThermalLists};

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
    /// The thermal nodes, contribution slots, halo lists and gap pairs (`crate::thermal_lists`).
    pub thermal: ThermalLists,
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
        self.thermal.tnode_gid.len()
    }
    /// Initial area of owned triangle `t` (m^2, positive: triangles are counter-clockwise).
    pub fn triangle_area(&self, t: usize) -> f64 {
        let p = &self.node_xy[3 * t..3 * t + 3];
        0.5 * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1])
            - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]))
    }
}

/// Builds the subdomain of `rank` from the global FDEM mesh and the part of every triangle
/// (rank 0, at set-up). `broken[j]` marks the joints broken from the start (pre-cracks; empty:
/// none): the thermal nodes are bound across the others only, and the corners across a broken
/// one exchange heat through a gap conductance. `n_thermal_nodes_global` is left 0: it is a sum
/// over the ranks, which the caller forms.
pub fn build_subdomain(
    fdem: &FdemMesh,
    part: &[u32],
    n_ranks: u32,
    rank: u32,
    index: &StarIndex,
    broken: &[bool],
) -> Subdomain {
    let n_tri = fdem.n_triangles();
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
    let mech = build_mechanics_lists(fdem, part, rank, &tri_gid, &local_of);
    let stars = index.stars_of(fdem, part, rank, &tri_gid, broken);
    let mut sub = Subdomain {
        rank,
        n_ranks,
        n_triangles_global: n_tri as u64,
        n_nodes_global: fdem.n_nodes() as u64,
        n_thermal_nodes_global: 0,
        tri_gid,
        node_xy,
        tri_region,
        region_names: fdem.region_names.clone(),
        boundary_names: fdem.boundary_names.clone(),
        boundary_edges,
        ghost_tri_gid: mech.ghost_tri_gid,
        ghost_node_xy: mech.ghost_node_xy,
        ghost_tri_region: mech.ghost_tri_region,
        joint_gid: mech.joint_gid,
        joint_tri: mech.joint_tri,
        joint_edge: mech.joint_edge,
        tri_edge_joint: mech.tri_edge_joint,
        mech_neighbours: mech.mech_neighbours,
        stars,
        ..Default::default()
    };
    sub.thermal = thermal_lists(&sub.joint_gid, &sub.stars);
    sub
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
        self.thermal.encode(&mut e);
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
        if h.len() != 5 {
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
        let thermal = ThermalLists::decode(&mut d)?;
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
            rank: h[0] as u32,
            n_ranks: h[1] as u32,
            n_triangles_global: h[2],
            n_nodes_global: h[3],
            n_thermal_nodes_global: h[4],
            tri_gid,
            node_xy,
            tri_region,
            region_names,
            boundary_names,
            boundary_edges,
            thermal,
            ghost_tri_gid,
            ghost_node_xy,
            ghost_tri_region,
            joint_gid,
            joint_tri,
            joint_edge,
            tri_edge_joint,
            mech_neighbours,
            stars,
        })
    }
}
