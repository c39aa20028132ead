//! The loads and supports of a subdomain's nodes, held only where a node has one: a table with
//! one row per owned triangle that has a loaded or supported node (boundary tractions and
//! pressures, the initial stress's boundary forces, prescribed velocities), and per triangle
//! the index of its row. Every other node carries gravity alone (`m g`, computed where it is
//! needed), so the arrays of a step stay at the size of the boundary, not of the mesh.

/// No row: the triangle's nodes are free and carry gravity only.
pub const NONE: u32 = u32::MAX;

/// One triangle's row: its three nodes' loads and supports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleConditions {
    /// External force per node (N/m), gravity included.
    pub ext: [[f64; 2]; 3],
    /// Prescribed velocity per node component (m/s); NaN: free.
    pub fixed: [[f64; 2]; 3],
    /// Boundary of each node's support (for the reactions); `NONE` where unsupported.
    pub boundary: [u32; 3],
    /// Some node has a load other than gravity's / some component is prescribed.
    pub loaded: bool,
    pub supported: bool,
}

/// The table of a subdomain.
#[derive(Clone, Debug, Default)]
pub struct NodeConditions {
    /// Row of each owned triangle (`NONE`: none).
    pub row: Vec<u32>,
    pub rows: Vec<TriangleConditions>,
    pub gravity: [f64; 2],
}

impl NodeConditions {
    /// The table of a subdomain from dense per-node arrays (set-up only): external forces
    /// `ext` (gravity included), prescribed velocities `fixed` (NaN: free) and support
    /// boundaries (`NONE`: none); `gravity_force[i]` is node `i`'s gravity force `m g`.
    pub fn from_dense(
        ext: &[[f64; 2]],
        fixed: &[[f64; 2]],
        boundary: &[u32],
        gravity_force: &[[f64; 2]],
        gravity: [f64; 2],
    ) -> Self {
        let n = ext.len() / 3;
        let mut c = NodeConditions {
            row: vec![NONE; n],
            rows: Vec::new(),
            gravity,
        };
        for t in 0..n {
            let nodes = 3 * t..3 * t + 3;
            let loaded = nodes.clone().any(|i| ext[i] != gravity_force[i]);
            let supported = nodes.clone().any(|i| fixed[i].iter().any(|v| !v.is_nan()));
            if loaded || supported {
                c.row[t] = c.rows.len() as u32;
                c.rows.push(TriangleConditions {
                    ext: std::array::from_fn(|k| ext[3 * t + k]),
                    fixed: std::array::from_fn(|k| fixed[3 * t + k]),
                    boundary: std::array::from_fn(|k| boundary[3 * t + k]),
                    loaded,
                    supported,
                });
            }
        }
        c
    }

    /// Row of triangle `t`, if it has one.
    #[inline(always)]
    pub fn of_triangle(&self, t: usize) -> Option<&TriangleConditions> {
        match self.row[t] {
            NONE => None,
            r => Some(&self.rows[r as usize]),
        }
    }

    /// Prescribed velocity of node `i` per component (NaN: free).
    #[inline]
    pub fn fixed(&self, i: usize) -> [f64; 2] {
        self.of_triangle(i / 3)
            .map_or([f64::NAN; 2], |r| r.fixed[i % 3])
    }

    /// External force on node `i` of mass `node_mass` (gravity included).
    #[inline]
    pub fn external(&self, i: usize, node_mass: f64) -> [f64; 2] {
        match self.of_triangle(i / 3) {
            Some(r) => r.ext[i % 3],
            None => self.gravity_force(node_mass),
        }
    }

    /// `m g` as the set-up adds it to a node that starts unloaded (`0 + m g`).
    #[inline(always)]
    pub fn gravity_force(&self, node_mass: f64) -> [f64; 2] {
        [
            0.0 + node_mass * self.gravity[0],
            0.0 + node_mass * self.gravity[1],
        ]
    }

    /// Whether gravity acts.
    pub fn has_gravity(&self) -> bool {
        self.gravity != [0.0; 2]
    }

    /// Bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.row.capacity() * 4 + self.rows.capacity() * std::mem::size_of::<TriangleConditions>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_only_where_a_node_has_a_condition() {
        let nan = f64::NAN;
        // two triangles: the first free under gravity, the second with a traction on node 4
        // and node 5's x prescribed
        let g = [0.0, -9.81];
        let gf: Vec<[f64; 2]> = (0..6).map(|_| [0.0, -9.81 * 2.0]).collect();
        let mut ext = gf.clone();
        ext[4][0] += 3.0;
        let mut fixed = vec![[nan, nan]; 6];
        fixed[5][0] = 0.5;
        let mut boundary = vec![NONE; 6];
        boundary[5] = 2;
        let c = NodeConditions::from_dense(&ext, &fixed, &boundary, &gf, g);
        assert_eq!(c.row, vec![NONE, 0]);
        assert!(c.rows[0].loaded && c.rows[0].supported);
        assert_eq!(c.external(1, 2.0), [0.0, -9.81 * 2.0]);
        assert_eq!(c.external(4, 2.0), [3.0, -9.81 * 2.0]);
        assert!(c.fixed(0)[0].is_nan() && c.fixed(5)[1].is_nan());
        assert_eq!(c.fixed(5)[0], 0.5);
        assert_eq!(c.rows[0].boundary, [NONE, NONE, 2]);
    }
}
