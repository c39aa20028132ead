//! Vertex stars: a rank's view of the mesh vertices its corners sit at, the local data from
//! which it binds its thermal nodes without the global mesh. The star of a vertex is every
//! FDEM corner at that vertex (on any rank: global corner id, the rank of its triangle, the
//! boundaries it lies on) and every joint end that meets there (the joint's global id, its two
//! corners, half its length, whether it is broken). Under a set of broken joints the thermal
//! nodes at a vertex are the star's corners grouped through its intact joint ends, each named
//! by the lowest global corner id of its group: exactly what `thermal::binding::bind_nodes`
//! gives over the whole mesh, since a joint only ever binds coincident corners.
//!
//! Rank 0 builds every rank's stars at set-up from the global FDEM mesh ([`StarIndex`]); after
//! that a rank changes its own stars only, when joints break ([`VertexStars::mark_broken`],
//! [`VertexStars::rebind`]), at a cost proportional to the joints that broke. Plain data and
//! kernels: no MPI here (the exchange of broken joints is `comm::exchange`).

use crate::mesh::FdemMesh;

/// A rank's stars. Entries (star corners) are grouped by star, stars in ascending vertex id,
/// corners ascending within a star; joint ends likewise by star, ascending (joint, side).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VertexStars {
    /// The rank these stars belong to.
    pub rank: u32,
    /// Star -> its entries (CSR).
    pub corner_ptr: Vec<u32>,
    /// Per entry: global corner id and the rank that owns its triangle.
    pub corner: Vec<u64>,
    pub corner_rank: Vec<u32>,
    /// Per entry, the boundaries its corner lies on (CSR, ascending, no repeats).
    pub bnd_ptr: Vec<u32>,
    pub bnd: Vec<u32>,
    /// Per entry, the entry of the lowest corner bound to it through intact joints: its thermal
    /// node is `corner[root[e]]`, owned by `corner_rank[root[e]]`.
    pub root: Vec<u32>,
    /// Star -> its joint ends (CSR).
    pub end_ptr: Vec<u32>,
    /// Per joint end: the joint's global id, its side (0: corners a0/b0, 1: a1/b1), the entries
    /// of the corners `a_side` and `b_side` it binds, half the joint's length (m), broken.
    pub end_joint: Vec<u64>,
    pub end_side: Vec<u8>,
    pub end_entry: Vec<[u32; 2]>,
    pub end_half: Vec<f64>,
    pub end_broken: Vec<bool>,
    /// Entry of each owned corner (3 per owned triangle, in local order).
    pub own_entry: Vec<u32>,
    /// Ranks that share a star with this one, ascending (those a broken joint may concern).
    pub neighbours: Vec<u32>,
    /// (joint global id, joint end), sorted: the ends of a joint. Derived, not sent.
    ends_of_joint: Vec<(u64, u32)>,
}

/// Global look-up tables rank 0 builds once at set-up to cut every rank's stars out of the
/// FDEM mesh: vertex -> corners, vertex -> joint ends, corner -> boundaries.
pub struct StarIndex {
    vertex_ptr: Vec<u32>,
    vertex_corner: Vec<u32>,
    /// (joint, side) per vertex, ascending.
    vertex_end_ptr: Vec<u32>,
    vertex_end: Vec<(u32, u8)>,
    corner_bnd_ptr: Vec<u32>,
    corner_bnd: Vec<u32>,
}

/// Compressed rows from (row, value) pairs given in the order each row should keep.
fn csr<T: Copy>(
    n_rows: usize,
    items: impl Iterator<Item = (usize, T)> + Clone,
) -> (Vec<u32>, Vec<T>) {
    let mut ptr = vec![0u32; n_rows + 1];
    for (r, _) in items.clone() {
        ptr[r + 1] += 1;
    }
    for r in 0..n_rows {
        ptr[r + 1] += ptr[r];
    }
    let mut fill: Vec<u32> = ptr[..n_rows].to_vec();
    let mut out: Vec<Option<T>> = vec![None; ptr[n_rows] as usize];
    for (r, v) in items {
        out[fill[r] as usize] = Some(v);
        fill[r] += 1;
    }
    (ptr, out.into_iter().map(|v| v.expect("filled")).collect())
}

impl StarIndex {
    pub fn new(fdem: &FdemMesh) -> StarIndex {
        let nv = fdem.n_vertices;
        let (vertex_ptr, vertex_corner) = csr(
            nv,
            (0..fdem.n_nodes() as u32).map(|c| (fdem.node_vertex[c as usize] as usize, c)),
        );
        let ends = fdem.joints.iter().enumerate().flat_map(|(j, joint)| {
            let [a0, a1, _, _] = joint.nodes();
            [
                (fdem.node_vertex[a0 as usize] as usize, (j as u32, 0u8)),
                (fdem.node_vertex[a1 as usize] as usize, (j as u32, 1u8)),
            ]
        });
        let (vertex_end_ptr, vertex_end) = csr(nv, ends);
        let mut pairs: Vec<(u32, u32)> = fdem
            .boundary_edges
            .iter()
            .flat_map(|e| {
                [e.edge as u32, (e.edge as u32 + 1) % 3].map(|k| (3 * e.tri + k, e.boundary))
            })
            .collect();
        pairs.sort_unstable();
        pairs.dedup();
        let (corner_bnd_ptr, corner_bnd) =
            csr(fdem.n_nodes(), pairs.iter().map(|&(c, b)| (c as usize, b)));
        StarIndex {
            vertex_ptr,
            vertex_corner,
            vertex_end_ptr,
            vertex_end,
            corner_bnd_ptr,
            corner_bnd,
        }
    }

    /// The stars of `rank` (owned triangles `tri_gid`, ascending), `broken[j]` marking the
    /// joints broken at set-up (empty: none).
    pub fn stars_of(
        &self,
        fdem: &FdemMesh,
        part: &[u32],
        rank: u32,
        tri_gid: &[u64],
        broken: &[bool],
    ) -> VertexStars {
        let mut vertices: Vec<u32> = tri_gid
            .iter()
            .flat_map(|&t| (0..3).map(move |k| 3 * t as usize + k))
            .map(|c| fdem.node_vertex[c])
            .collect();
        vertices.sort_unstable();
        vertices.dedup();
        let mut s = VertexStars {
            rank,
            corner_ptr: vec![0],
            bnd_ptr: vec![0],
            end_ptr: vec![0],
            ..Default::default()
        };
        let mut neighbours = Vec::new();
        for &v in &vertices {
            let v = v as usize;
            let first = s.corner.len() as u32;
            let corners =
                &self.vertex_corner[self.vertex_ptr[v] as usize..self.vertex_ptr[v + 1] as usize];
            for &c in corners {
                let r = part[(c / 3) as usize];
                s.corner.push(c as u64);
                s.corner_rank.push(r);
                if r != rank {
                    neighbours.push(r);
                }
                let b = &self.corner_bnd[self.corner_bnd_ptr[c as usize] as usize
                    ..self.corner_bnd_ptr[c as usize + 1] as usize];
                s.bnd.extend_from_slice(b);
                s.bnd_ptr.push(s.bnd.len() as u32);
            }
            s.corner_ptr.push(s.corner.len() as u32);
            let entry =
                |c: u32| first + corners.binary_search(&c).expect("corner at its vertex") as u32;
            for &(j, side) in &self.vertex_end
                [self.vertex_end_ptr[v] as usize..self.vertex_end_ptr[v + 1] as usize]
            {
                let nd = fdem.joints[j as usize].nodes();
                let (a, b) = if side == 0 {
                    (nd[0], nd[2])
                } else {
                    (nd[1], nd[3])
                };
                let (a0, a1) = (nd[0] as usize, nd[1] as usize);
                let half = 0.5
                    * (fdem.node_x[a1] - fdem.node_x[a0]).hypot(fdem.node_y[a1] - fdem.node_y[a0]);
                s.end_joint.push(j as u64);
                s.end_side.push(side);
                s.end_entry.push([entry(a), entry(b)]);
                s.end_half.push(half);
                s.end_broken
                    .push(broken.get(j as usize).copied().unwrap_or(false));
            }
            s.end_ptr.push(s.end_joint.len() as u32);
        }
        s.root = (0..s.corner.len() as u32).collect();
        s.own_entry = tri_gid
            .iter()
            .flat_map(|&t| (0..3).map(move |k| 3 * t + k))
            .map(|c| {
                let v = fdem.node_vertex[c as usize];
                let k = vertices.binary_search(&v).expect("own vertex");
                let lo = s.corner_ptr[k] as usize;
                let hi = s.corner_ptr[k + 1] as usize;
                lo as u32 + s.corner[lo..hi].binary_search(&c).expect("own corner") as u32
            })
            .collect();
        neighbours.sort_unstable();
        neighbours.dedup();
        s.neighbours = neighbours;
        s.index_joints();
        let all: Vec<u32> = (0..s.n_stars() as u32).collect();
        s.rebind(&all);
        s
    }
}

impl VertexStars {
    pub fn n_stars(&self) -> usize {
        self.corner_ptr.len().saturating_sub(1)
    }

    /// The star holding entry `e`.
    pub fn star_of_entry(&self, e: u32) -> usize {
        self.corner_ptr.partition_point(|&p| p <= e) - 1
    }

    /// Entries of star `s`.
    pub fn entries(&self, s: usize) -> std::ops::Range<u32> {
        self.corner_ptr[s]..self.corner_ptr[s + 1]
    }

    /// Boundaries of entry `e`'s corner.
    pub fn boundaries(&self, e: u32) -> &[u32] {
        &self.bnd[self.bnd_ptr[e as usize] as usize..self.bnd_ptr[e as usize + 1] as usize]
    }

    /// The thermal node (global id) of entry `e` and its owner rank.
    pub fn tnode(&self, e: u32) -> u64 {
        self.corner[self.root[e as usize] as usize]
    }
    pub fn tnode_owner(&self, e: u32) -> u32 {
        self.corner_rank[self.root[e as usize] as usize]
    }

    fn index_joints(&mut self) {
        self.ends_of_joint = self
            .end_joint
            .iter()
            .enumerate()
            .map(|(k, &j)| (j, k as u32))
            .collect();
        self.ends_of_joint.sort_unstable();
    }

    /// The ends of joint `j` at these stars (none when it meets none of them).
    fn ends_of(&self, j: u64) -> impl Iterator<Item = u32> + '_ {
        let lo = self.ends_of_joint.partition_point(|&(g, _)| g < j);
        self.ends_of_joint[lo..]
            .iter()
            .take_while(move |&&(g, _)| g == j)
            .map(|&(_, k)| k)
    }

    fn star_of_end(&self, k: u32) -> usize {
        self.end_ptr.partition_point(|&p| p <= k) - 1
    }

    /// The other ranks that hold a star of joint `j` (both of its ends), ascending.
    pub fn ranks_concerned(&self, j: u64) -> Vec<u32> {
        let mut r: Vec<u32> = self
            .ends_of(j)
            .flat_map(|k| {
                let s = self.star_of_end(k);
                self.entries(s).map(|e| self.corner_rank[e as usize])
            })
            .filter(|&r| r != self.rank)
            .collect();
        r.sort_unstable();
        r.dedup();
        r
    }

    /// Marks joints broken (ids that meet none of these stars are ignored); returns the stars
    /// whose binding may have changed, ascending.
    pub fn mark_broken(&mut self, joints: &[u64]) -> Vec<u32> {
        let mut touched = Vec::new();
        for &j in joints {
            let ends: Vec<u32> = self.ends_of(j).collect();
            for k in ends {
                if !self.end_broken[k as usize] {
                    self.end_broken[k as usize] = true;
                    touched.push(self.star_of_end(k) as u32);
                }
            }
        }
        touched.sort_unstable();
        touched.dedup();
        touched
    }

    /// Binds the corners of `stars` again through their intact joint ends (union-find within
    /// each star; the root of a group is its lowest entry, hence its lowest corner).
    pub fn rebind(&mut self, stars: &[u32]) {
        let mut parent: Vec<u32> = Vec::new();
        for &s in stars {
            let s = s as usize;
            let lo = self.corner_ptr[s];
            let n = (self.corner_ptr[s + 1] - lo) as usize;
            parent.clear();
            parent.extend(0..n as u32);
            fn find(parent: &mut [u32], mut i: u32) -> u32 {
                while parent[i as usize] != i {
                    let p = parent[i as usize];
                    parent[i as usize] = parent[p as usize];
                    i = p;
                }
                i
            }
            for k in self.end_ptr[s] as usize..self.end_ptr[s + 1] as usize {
                if self.end_broken[k] {
                    continue;
                }
                let [a, b] = self.end_entry[k];
                let (ra, rb) = (find(&mut parent, a - lo), find(&mut parent, b - lo));
                let (keep, join) = (ra.min(rb), ra.max(rb));
                parent[join as usize] = keep;
            }
            for i in 0..n as u32 {
                self.root[(lo + i) as usize] = lo + find(&mut parent, i);
            }
        }
    }

    pub fn encode(&self, e: &mut crate::wire::Encoder) {
        e.u64(self.rank as u64);
        e.u32s(&self.corner_ptr);
        e.u64s(&self.corner);
        e.u32s(&self.corner_rank);
        e.u32s(&self.bnd_ptr);
        e.u32s(&self.bnd);
        e.u32s(&self.root);
        e.u32s(&self.end_ptr);
        e.u64s(&self.end_joint);
        let sides: Vec<u32> = self.end_side.iter().map(|&s| s as u32).collect();
        e.u32s(&sides);
        let ee: Vec<u32> = self.end_entry.iter().flatten().copied().collect();
        e.u32s(&ee);
        e.f64s(&self.end_half);
        let br: Vec<u32> = self.end_broken.iter().map(|&b| b as u32).collect();
        e.u32s(&br);
        e.u32s(&self.own_entry);
        e.u32s(&self.neighbours);
    }

    pub fn decode(d: &mut crate::wire::Decoder) -> Result<VertexStars, String> {
        let mut s = VertexStars {
            rank: d.u64()? as u32,
            corner_ptr: d.u32s()?,
            corner: d.u64s()?,
            corner_rank: d.u32s()?,
            bnd_ptr: d.u32s()?,
            bnd: d.u32s()?,
            root: d.u32s()?,
            end_ptr: d.u32s()?,
            end_joint: d.u64s()?,
            end_side: d.u32s()?.iter().map(|&s| s as u8).collect(),
            end_entry: d.u32s()?.chunks_exact(2).map(|c| [c[0], c[1]]).collect(),
            end_half: d.f64s()?,
            end_broken: d.u32s()?.iter().map(|&b| b != 0).collect(),
            own_entry: d.u32s()?,
            neighbours: d.u32s()?,
            ends_of_joint: Vec::new(),
        };
        let n = s.corner.len();
        let m = s.end_joint.len();
        let ok = s.corner_rank.len() == n
            && s.root.len() == n
            && s.bnd_ptr.len() == n + 1
            && s.corner_ptr.last().is_none_or(|&p| p as usize == n)
            && s.end_ptr.last().is_none_or(|&p| p as usize == m)
            && [
                s.end_side.len(),
                s.end_entry.len(),
                s.end_half.len(),
                s.end_broken.len(),
            ]
            .iter()
            .all(|&l| l == m)
            && s.end_entry.iter().flatten().all(|&e| (e as usize) < n)
            && s.own_entry.iter().all(|&e| (e as usize) < n);
        if !ok {
            return Err("corrupt vertex stars".into());
        }
        s.index_joints();
        Ok(s)
    }
}
