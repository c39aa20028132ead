//! Node binding: the FDEM nodes of coincident corners joined by intact joints form one thermal
//! node. A thermal node is named by the lowest global FDEM node id of its group, so the naming
//! does not depend on the partition. When a joint breaks, binding with it marked broken
//! unbinds the corners across it (heat then crosses only through a gap conductance).
//!
//! This is the binding over the whole mesh, the definition the runs follow; the runs
//! themselves bind per vertex star on each rank (`crate::stars`), and the tests check that the
//! two agree.

use crate::mesh::Joint;

/// For every global FDEM node (corner), the global id of its thermal node: the lowest corner id
/// among the corners bound to it through intact joints (`intact[j]` for joint `j`).
pub fn bind_nodes(n_nodes: usize, joints: &[Joint], intact: &[bool]) -> Vec<u64> {
    let mut parent: Vec<u32> = (0..n_nodes as u32).collect();
    fn find(parent: &mut [u32], mut i: u32) -> u32 {
        while parent[i as usize] != i {
            let p = parent[i as usize];
            parent[i as usize] = parent[p as usize];
            i = p;
        }
        i
    }
    for (j, joint) in joints.iter().enumerate() {
        if !intact[j] {
            continue;
        }
        let [a0, a1, b0, b1] = joint.nodes();
        for (u, v) in [(a0, b0), (a1, b1)] {
            let (ru, rv) = (find(&mut parent, u), find(&mut parent, v));
            // the root is always the lowest id of the group
            if ru < rv {
                parent[rv as usize] = ru;
            } else if rv < ru {
                parent[ru as usize] = rv;
            }
        }
    }
    (0..n_nodes as u32)
        .map(|i| find(&mut parent, i) as u64)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_triangles_bind_and_unbind() {
        // triangles 0 (corners 0,1,2) and 1 (3,4,5) share edge 1 of t0 and edge 2 of t1:
        // corner 1 ~ corner 3 (edge 2 of t1 runs corner 2 -> corner 0, i.e. 5 -> 3), corner 2 ~ 5
        let joints = [Joint {
            tri: [0, 1],
            edge: [1, 2],
        }];
        let b = bind_nodes(6, &joints, &[true]);
        assert_eq!(b, vec![0, 1, 2, 1, 4, 2]);
        let u = bind_nodes(6, &joints, &[false]);
        assert_eq!(u, vec![0, 1, 2, 3, 4, 5]);
    }
}
