//! Ownership rules (see the crate documentation): who owns a triangle, a joint, and a group of
//! coincident nodes (thermal node / vertex-bound group). Each rule is a pure function of the
//! part vector, so every rank evaluates it identically without communication.

/// Number of nodes every triangle owns; node `k` of triangle `t` has global id `3 t + k`.
pub const NODES_PER_TRIANGLE: u32 = 3;

/// Triangle holding global node `node` (`node / 3`).
pub fn node_triangle(node: u32) -> u32 {
    node / NODES_PER_TRIANGLE
}

/// Owner of triangle `t`: its part. Panics if `t` is out of range.
pub fn triangle_owner(part: &[u32], t: u32) -> u32 {
    part[t as usize]
}

/// Owner of the joint between triangles `joint = [a, b]`: the part of the lower-id triangle
/// `min(a, b)` (with the mesh convention `a < b`, that is `a`). Panics if out of range.
pub fn joint_owner(part: &[u32], joint: [u32; 2]) -> u32 {
    part[joint[0].min(joint[1]) as usize]
}

/// Owner of a group of coincident global nodes (corners bound at one vertex, i.e. one thermal
/// node): the part of the triangle holding the group's lowest global node id. Since node
/// `3 t + k` lies in triangle `t`, this is also the part of the lowest-id triangle in the
/// group. `None` for an empty group. Panics if a node is out of range.
pub fn owner_of_lowest(part: &[u32], nodes: &[u32]) -> Option<u32> {
    nodes.iter().min().map(|&n| part[node_triangle(n) as usize])
}
