//! Test meshes: a structured grid of `nx x ny` squares, each split along its diagonal into two
//! triangles, with the joint list (sorted pairs `a < b`, list sorted) and corner vertices.

#![allow(dead_code)]

/// A triangulated structured grid.
pub struct Grid {
    pub n_triangles: usize,
    pub joints: Vec<[u32; 2]>,
    pub triangle_vertices: Vec<[u32; 3]>,
}

/// Square `(i, j)` (column `i < nx`, row `j < ny`) holds triangles `2 (j nx + i)` (lower right,
/// corners v00 v10 v11) and `2 (j nx + i) + 1` (upper left, corners v00 v11 v01).
pub fn grid(nx: usize, ny: usize) -> Grid {
    let vid = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let lower = |i: usize, j: usize| (2 * (j * nx + i)) as u32;
    let upper = |i: usize, j: usize| lower(i, j) + 1;
    let mut joints = Vec::with_capacity(3 * nx * ny);
    let mut triangle_vertices = Vec::with_capacity(2 * nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let (v00, v10, v01, v11) = (vid(i, j), vid(i + 1, j), vid(i, j + 1), vid(i + 1, j + 1));
            triangle_vertices.push([v00, v10, v11]);
            triangle_vertices.push([v00, v11, v01]);
            joints.push([lower(i, j), upper(i, j)]); // diagonal
            if j > 0 {
                joints.push(sorted(lower(i, j), upper(i, j - 1))); // bottom edge
            }
            if i + 1 < nx {
                joints.push(sorted(lower(i, j), upper(i + 1, j))); // right edge
            }
        }
    }
    joints.sort_unstable();
    Grid {
        n_triangles: 2 * nx * ny,
        joints,
        triangle_vertices,
    }
}

fn sorted(a: u32, b: u32) -> [u32; 2] {
    [a.min(b), a.max(b)]
}

/// Number of triangles in each of `n_parts` parts.
pub fn part_sizes(part: &[u32], n_parts: u32) -> Vec<usize> {
    let mut sizes = vec![0; n_parts as usize];
    for &p in part {
        sizes[p as usize] += 1;
    }
    sizes
}
