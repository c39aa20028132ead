//! Mesh checks and quality report: degenerate or inverted triangles, duplicate vertices, open or
//! non-manifold meshes are errors; the report gives minimum angle and size range.
//!
//! What is an error: no triangles; vertex index out of range; a region index out of range;
//! degenerate (`area <= 1e-12 * longest_edge^2`) or clockwise triangles; two vertices closer
//! than `1e-9` times the bounding-box diagonal; an edge of more than two triangles; two
//! neighbours that run their shared edge the same way (overlap / inconsistent orientation); a
//! vertex whose triangles do not form one fan (bow-tie, or angles summing past 360 degrees);
//! a named-boundary edge that is not an edge of exactly one triangle (or is listed twice in one
//! boundary). Boundary edges in no named boundary are allowed (free, insulated).
//! All checks are O(n log n).

use super::{Mesh, MeshError};

/// Quality figures of a valid mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct QualityReport {
    pub n_vertices: usize,
    pub n_triangles: usize,
    pub min_angle_deg: f64,
    pub max_angle_deg: f64,
    /// Shortest and longest edge (m).
    pub h_min: f64,
    pub h_max: f64,
    pub h_mean: f64,
    pub area_min: f64,
    pub area_max: f64,
}

impl std::fmt::Display for QualityReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} vertices, {} triangles; angles {:.2}..{:.2} deg; edges {:.4e}..{:.4e} m \
             (mean {:.4e}); areas {:.4e}..{:.4e} m^2",
            self.n_vertices,
            self.n_triangles,
            self.min_angle_deg,
            self.max_angle_deg,
            self.h_min,
            self.h_max,
            self.h_mean,
            self.area_min,
            self.area_max
        )
    }
}

/// One triangle edge: local edge `edge` (corner `edge` to `(edge + 1) % 3`) of triangle `tri`,
/// `key = min_vertex << 32 | max_vertex`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct EdgeRef {
    pub key: u64,
    pub tri: u32,
    pub edge: u8,
}

/// The key of the undirected edge `a`-`b`.
#[inline]
pub(crate) fn edge_key(a: u32, b: u32) -> u64 {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    (u64::from(lo) << 32) | u64::from(hi)
}

/// All triangle edges sorted by `(key, tri, edge)`: the uses of one edge are adjacent.
pub(crate) fn sorted_edges(triangles: &[[u32; 3]]) -> Vec<EdgeRef> {
    let mut v: Vec<EdgeRef> = Vec::with_capacity(3 * triangles.len());
    for (t, tri) in triangles.iter().enumerate() {
        for e in 0..3 {
            v.push(EdgeRef {
                key: edge_key(tri[e], tri[(e + 1) % 3]),
                tri: t as u32,
                edge: e as u8,
            });
        }
    }
    v.sort_unstable();
    v
}

/// The range of entries of `sorted` with edge key `key`.
pub(crate) fn find_edge(sorted: &[EdgeRef], key: u64) -> std::ops::Range<usize> {
    let start = sorted.partition_point(|e| e.key < key);
    let end = start + sorted[start..].partition_point(|e| e.key == key);
    start..end
}

fn err<T>(msg: String) -> Result<T, MeshError> {
    Err(MeshError::Invalid(msg))
}

/// Checks the mesh and reports its quality; any defect is an error naming the element.
pub fn check(mesh: &Mesh) -> Result<QualityReport, MeshError> {
    let nv = mesh.x.len();
    let nt = mesh.triangles.len();
    if mesh.y.len() != nv {
        return err(format!(
            "mesh check: {} x coordinates but {} y coordinates",
            nv,
            mesh.y.len()
        ));
    }
    if nt == 0 {
        return err("mesh check: the mesh has no triangles".into());
    }
    if mesh.triangle_region.len() != nt {
        return err(format!(
            "mesh check: {} triangles but {} triangle region entries",
            nt,
            mesh.triangle_region.len()
        ));
    }
    if mesh.regions.is_empty() {
        return err("mesh check: the mesh has no region names".into());
    }
    if let Some(i) = mesh.x.iter().chain(&mesh.y).position(|c| !c.is_finite()) {
        return err(format!(
            "mesh check: vertex {} has a non-finite coordinate",
            i % nv
        ));
    }
    let desc = |t: usize| -> String {
        let tri = mesh.triangles[t];
        let p: Vec<String> = tri
            .iter()
            .map(|&v| {
                format!(
                    "{} ({:.6e}, {:.6e})",
                    v, mesh.x[v as usize], mesh.y[v as usize]
                )
            })
            .collect();
        format!("triangle {t} [vertices {}]", p.join(", "))
    };

    // Indices and regions.
    for (t, tri) in mesh.triangles.iter().enumerate() {
        if let Some(&v) = tri.iter().find(|&&v| v as usize >= nv) {
            return err(format!(
                "mesh check: triangle {t} {tri:?} refers to vertex {v}, but there are only {nv} \
                 vertices"
            ));
        }
        if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
            return err(format!(
                "mesh check: degenerate {}: a vertex is repeated",
                desc(t)
            ));
        }
        let r = mesh.triangle_region[t];
        if r as usize >= mesh.regions.len() {
            return err(format!(
                "mesh check: triangle {t} has region {r}, but there are only {} regions",
                mesh.regions.len()
            ));
        }
    }

    // Areas, angles.
    let (mut amin, mut amax) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut angmin, mut angmax) = (f64::INFINITY, f64::NEG_INFINITY);
    // Angle at each corner, for the fan check.
    let mut angle_sum = vec![0.0f64; nv];
    for t in 0..nt {
        let [a, b, c] = mesh.triangles[t].map(|v| v as usize);
        let p = [
            (mesh.x[a], mesh.y[a]),
            (mesh.x[b], mesh.y[b]),
            (mesh.x[c], mesh.y[c]),
        ];
        let l2 = |i: usize, j: usize| (p[i].0 - p[j].0).powi(2) + (p[i].1 - p[j].1).powi(2);
        let lmax2 = l2(0, 1).max(l2(1, 2)).max(l2(2, 0));
        let area = mesh.triangle_area(t);
        if area.abs() <= 1e-12 * lmax2 {
            return err(format!(
                "mesh check: degenerate {} (area {area:.3e})",
                desc(t)
            ));
        }
        if area < 0.0 {
            return err(format!(
                "mesh check: inverted (clockwise) {} (area {area:.3e})",
                desc(t)
            ));
        }
        amin = amin.min(area);
        amax = amax.max(area);
        for k in 0..3 {
            let (o, i, j) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
            let (ux, uy) = (i.0 - o.0, i.1 - o.1);
            let (wx, wy) = (j.0 - o.0, j.1 - o.1);
            let ang = (ux * wy - uy * wx).atan2(ux * wx + uy * wy);
            angmin = angmin.min(ang);
            angmax = angmax.max(ang);
            angle_sum[[a, b, c][k]] += ang;
        }
    }

    check_duplicates(mesh)?;

    // Edges: manifold, orientation, lengths, boundary incidence per vertex.
    let sorted = sorted_edges(&mesh.triangles);
    let mut boundary_count = vec![0u32; nv];
    let (mut hmin, mut hmax, mut hsum, mut nedges) = (f64::INFINITY, 0.0f64, 0.0f64, 0usize);
    let mut i = 0;
    while i < sorted.len() {
        let mut j = i + 1;
        while j < sorted.len() && sorted[j].key == sorted[i].key {
            j += 1;
        }
        let (a, b) = ((sorted[i].key >> 32) as u32, sorted[i].key as u32);
        match j - i {
            1 => {
                boundary_count[a as usize] += 1;
                boundary_count[b as usize] += 1;
            }
            2 => {
                let dir = |e: &EdgeRef| mesh.triangles[e.tri as usize][e.edge as usize] == a;
                if dir(&sorted[i]) == dir(&sorted[i + 1]) {
                    return err(format!(
                        "mesh check: triangles {} and {} both run their shared edge {a}-{b} the \
                         same way (overlapping or inconsistently oriented neighbours)",
                        sorted[i].tri,
                        sorted[i + 1].tri
                    ));
                }
            }
            _ => {
                let ts: Vec<u32> = sorted[i..j].iter().map(|e| e.tri).collect();
                return err(format!(
                    "mesh check: non-manifold edge {a}-{b} is shared by {} triangles {ts:?}",
                    j - i
                ));
            }
        }
        let l = (mesh.x[a as usize] - mesh.x[b as usize])
            .hypot(mesh.y[a as usize] - mesh.y[b as usize]);
        hmin = hmin.min(l);
        hmax = hmax.max(l);
        hsum += l;
        nedges += 1;
        i = j;
    }

    // Vertex fans: an interior vertex (no boundary edge) has one closed fan (angles sum to 360
    // degrees), a boundary vertex exactly two boundary edges and one open fan (< 360 degrees).
    let full = 2.0 * std::f64::consts::PI;
    for v in 0..nv {
        let nb = boundary_count[v];
        let s = angle_sum[v];
        if nb > 2 {
            return err(format!(
                "mesh check: vertex {v} ({:.6e}, {:.6e}) is a bow-tie vertex: its triangles form \
                 {} separate fans ({nb} boundary edges meet there)",
                mesh.x[v],
                mesh.y[v],
                nb / 2
            ));
        }
        if s > full * (1.0 + 1e-9) {
            return err(format!(
                "mesh check: the triangles around vertex {v} ({:.6e}, {:.6e}) overlap (their \
                 angles add up to {:.3} degrees)",
                mesh.x[v],
                mesh.y[v],
                s.to_degrees()
            ));
        }
        if nb == 0 && s > 0.0 && s < full * (1.0 - 1e-9) {
            return err(format!(
                "mesh check: the triangles around interior vertex {v} ({:.6e}, {:.6e}) do not \
                 close (their angles add up to {:.3} degrees)",
                mesh.x[v],
                mesh.y[v],
                s.to_degrees()
            ));
        }
    }

    // Named boundaries.
    for b in &mesh.boundaries {
        let mut keys: Vec<(u64, usize)> = Vec::with_capacity(b.edges.len());
        for (k, &[p, q]) in b.edges.iter().enumerate() {
            if p as usize >= nv || q as usize >= nv {
                return err(format!(
                    "mesh check: edge {k} ({p}-{q}) of boundary '{}' refers to a vertex out of \
                     range (there are {nv} vertices)",
                    b.name
                ));
            }
            let r = find_edge(&sorted, edge_key(p, q));
            if r.len() != 1 {
                return err(format!(
                    "mesh check: edge {k} ({p}-{q}, from ({:.6e}, {:.6e}) to ({:.6e}, {:.6e})) \
                     of boundary '{}' is an edge of {} triangles, not of exactly one",
                    mesh.x[p as usize],
                    mesh.y[p as usize],
                    mesh.x[q as usize],
                    mesh.y[q as usize],
                    b.name,
                    r.len()
                ));
            }
            keys.push((edge_key(p, q), k));
        }
        keys.sort_unstable();
        if let Some(w) = keys.windows(2).find(|w| w[0].0 == w[1].0) {
            return err(format!(
                "mesh check: boundary '{}' lists the edge {}-{} twice (edges {} and {})",
                b.name,
                w[0].0 >> 32,
                w[0].0 as u32,
                w[0].1,
                w[1].1
            ));
        }
    }

    Ok(QualityReport {
        n_vertices: nv,
        n_triangles: nt,
        min_angle_deg: angmin.to_degrees(),
        max_angle_deg: angmax.to_degrees(),
        h_min: hmin,
        h_max: hmax,
        h_mean: hsum / nedges as f64,
        area_min: amin,
        area_max: amax,
    })
}

/// Two vertices closer than `1e-9` of the bounding-box diagonal are an error. Grid cells of the
/// tolerance size, sorted; each vertex looks at its 3x3 cell neighbourhood.
fn check_duplicates(mesh: &Mesh) -> Result<(), MeshError> {
    let nv = mesh.x.len();
    if nv < 2 {
        return Ok(());
    }
    let fold = |v: &[f64]| {
        v.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &a| {
                (lo.min(a), hi.max(a))
            })
    };
    let (x0, x1) = fold(&mesh.x);
    let (y0, y1) = fold(&mesh.y);
    let diag = (x1 - x0).hypot(y1 - y0);
    if diag == 0.0 {
        return err("mesh check: vertices 0 and 1 coincide (all vertices at one point)".into());
    }
    let tol = 1e-9 * diag;
    let cell = |x: f64, y: f64| -> (i64, i64) {
        (
            ((x - x0) / tol).floor() as i64,
            ((y - y0) / tol).floor() as i64,
        )
    };
    let mut cells: Vec<((i64, i64), u32)> = (0..nv)
        .map(|v| (cell(mesh.x[v], mesh.y[v]), v as u32))
        .collect();
    cells.sort_unstable();
    for v in 0..nv {
        let (cx, cy) = cell(mesh.x[v], mesh.y[v]);
        for dx in -1..=1 {
            for dy in -1..=1 {
                let c = (cx + dx, cy + dy);
                let start = cells.partition_point(|e| e.0 < c);
                for &(cc, w) in &cells[start..] {
                    if cc != c {
                        break;
                    }
                    let w = w as usize;
                    if w <= v {
                        continue;
                    }
                    let d = (mesh.x[v] - mesh.x[w]).hypot(mesh.y[v] - mesh.y[w]);
                    if d < tol {
                        return err(format!(
                            "mesh check: duplicate vertices {v} ({:.9e}, {:.9e}) and {w} \
                             ({:.9e}, {:.9e}) are {d:.3e} apart (tolerance {tol:.3e})",
                            mesh.x[v], mesh.y[v], mesh.x[w], mesh.y[w]
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Boundary;

    /// Unit square split into 4 triangles around its centre (vertex 4), with the four sides
    /// as boundaries.
    fn square() -> Mesh {
        Mesh {
            x: vec![0.0, 1.0, 1.0, 0.0, 0.5],
            y: vec![0.0, 0.0, 1.0, 1.0, 0.5],
            triangles: vec![[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]],
            triangle_region: vec![0; 4],
            regions: vec!["rock".into()],
            boundaries: vec![
                Boundary {
                    name: "bottom".into(),
                    edges: vec![[0, 1]],
                },
                Boundary {
                    name: "right".into(),
                    edges: vec![[1, 2]],
                },
            ],
        }
    }

    fn error(m: &Mesh) -> String {
        match check(m) {
            Err(MeshError::Invalid(msg)) => msg,
            other => panic!("expected an error, got {other:?}"),
        }
    }

    #[test]
    fn report() {
        let r = check(&square()).unwrap();
        assert_eq!((r.n_vertices, r.n_triangles), (5, 4));
        assert!((r.min_angle_deg - 45.0).abs() < 1e-12);
        assert!((r.max_angle_deg - 90.0).abs() < 1e-12);
        assert!((r.h_min - 0.5f64.sqrt()).abs() < 1e-15);
        assert!((r.h_max - 1.0).abs() < 1e-15);
        let mean = (4.0 + 4.0 * 0.5f64.sqrt()) / 8.0;
        assert!((r.h_mean - mean).abs() < 1e-15);
        assert_eq!((r.area_min, r.area_max), (0.25, 0.25));
        assert!(r.to_string().contains("4 triangles"));
    }

    #[test]
    fn empty_mesh() {
        assert!(error(&Mesh::default()).contains("no triangles"));
    }

    #[test]
    fn index_out_of_range() {
        let mut m = square();
        m.triangles[2] = [2, 3, 7];
        let msg = error(&m);
        assert!(
            msg.contains("triangle 2") && msg.contains("vertex 7"),
            "{msg}"
        );
    }

    #[test]
    fn region_out_of_range() {
        let mut m = square();
        m.triangle_region[1] = 3;
        assert!(error(&m).contains("triangle 1 has region 3"));
    }

    #[test]
    fn inverted_triangle() {
        let mut m = square();
        m.triangles[1] = [1, 4, 2];
        let msg = error(&m);
        assert!(
            msg.contains("inverted") && msg.contains("triangle 1"),
            "{msg}"
        );
        assert!(msg.contains("(1.000000e0, 0.000000e0)"), "{msg}");
    }

    #[test]
    fn degenerate_triangle() {
        let mut m = square();
        // Move the centre onto the bottom side: triangle 0 has zero area.
        m.y[4] = 0.0;
        let msg = error(&m);
        assert!(
            msg.contains("degenerate") && msg.contains("triangle 0"),
            "{msg}"
        );
        let mut m = square();
        m.triangles[0] = [0, 1, 1];
        assert!(error(&m).contains("repeated"));
    }

    #[test]
    fn duplicate_vertices() {
        let mut m = square();
        // Vertex 5 on top of vertex 2, used by a split copy of triangle 2.
        m.x.push(1.0 + 1e-12);
        m.y.push(1.0);
        m.triangles[2] = [5, 3, 4];
        let msg = error(&m);
        assert!(
            msg.contains("duplicate vertices 2") && msg.contains(" and 5 "),
            "{msg}"
        );
    }

    #[test]
    fn non_manifold_edge() {
        // A fifth triangle on edge 0-1, inside the square (vertex 5 below the centre).
        let mut m = square();
        m.x.push(0.5);
        m.y.push(0.25);
        m.triangles.push([0, 1, 5]);
        m.triangle_region.push(0);
        // Edge 0-1 is used by triangles 0 and 4 the same way: overlap.
        let msg = error(&m);
        assert!(msg.contains("same way"), "{msg}");
        // Three triangles on edge 0-1.
        m.x.push(0.5);
        m.y.push(-0.5);
        m.triangles.push([1, 0, 6]);
        m.triangle_region.push(0);
        let msg = error(&m);
        assert!(
            msg.contains("non-manifold edge 0-1") && msg.contains("3 triangles"),
            "{msg}"
        );
    }

    #[test]
    fn bow_tie_vertex() {
        // Two triangles touching at vertex 0 only.
        let m = Mesh {
            x: vec![0.0, 1.0, 1.0, -1.0, -1.0],
            y: vec![0.0, -0.5, 0.5, 0.5, -0.5],
            triangles: vec![[0, 1, 2], [0, 3, 4]],
            triangle_region: vec![0; 2],
            regions: vec!["rock".into()],
            boundaries: vec![],
        };
        let msg = error(&m);
        assert!(msg.contains("vertex 0") && msg.contains("bow-tie"), "{msg}");
    }

    #[test]
    fn overlapping_fan() {
        // A fan that winds twice around vertex 0: eight triangles over 720 degrees, each
        // neighbour pair consistent, the mesh closed combinatorially (triangle 7 joins 0).
        let n = 8;
        let mut x = vec![0.0];
        let mut y = vec![0.0];
        for k in 0..n {
            let a = 4.0 * std::f64::consts::PI * k as f64 / n as f64;
            x.push(a.cos() * (1.0 + 0.1 * k as f64));
            y.push(a.sin() * (1.0 + 0.1 * k as f64));
        }
        let triangles: Vec<[u32; 3]> = (0..n)
            .map(|k| [0, 1 + k as u32, 1 + ((k + 1) % n) as u32])
            .collect();
        let m = Mesh {
            x,
            y,
            triangle_region: vec![0; n],
            triangles,
            regions: vec!["rock".into()],
            boundaries: vec![],
        };
        let msg = error(&m);
        assert!(msg.contains("vertex 0") && msg.contains("overlap"), "{msg}");
    }

    #[test]
    fn boundary_edges() {
        // An interior edge in a boundary.
        let mut m = square();
        m.boundaries[0].edges.push([0, 4]);
        let msg = error(&m);
        assert!(
            msg.contains("boundary 'bottom'") && msg.contains("2 triangles"),
            "{msg}"
        );
        // An edge of no triangle.
        let mut m = square();
        m.boundaries[1].edges.push([0, 2]);
        assert!(error(&m).contains("0 triangles"));
        // Out of range.
        let mut m = square();
        m.boundaries[1].edges.push([0, 9]);
        assert!(error(&m).contains("out of range"));
        // Listed twice (either direction).
        let mut m = square();
        m.boundaries[1].edges.push([2, 1]);
        assert!(error(&m).contains("twice"));
        // Unnamed boundary edges (top, left) are fine; an edge in two boundaries too.
        let mut m = square();
        m.boundaries.push(Boundary {
            name: "all".into(),
            edges: vec![[0, 1], [1, 2], [2, 3], [3, 0]],
        });
        check(&m).unwrap();
    }

    #[test]
    fn many_triangles_scale() {
        // A structured 300x300 grid (180,000 triangles): checked quickly.
        let n = 300;
        let mut m = Mesh::default();
        for j in 0..=n {
            for i in 0..=n {
                m.x.push(i as f64);
                m.y.push(j as f64);
            }
        }
        let id = |i: u32, j: u32| j * (n + 1) + i;
        for j in 0..n {
            for i in 0..n {
                m.triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                m.triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        m.triangle_region = vec![0; m.triangles.len()];
        m.regions = vec!["rock".into()];
        let r = check(&m).unwrap();
        assert_eq!(r.n_triangles, 2 * 300 * 300);
        assert!((r.min_angle_deg - 45.0).abs() < 1e-9);
    }
}
