//! Grain-based rock: a Voronoi grain structure in a rectangle, its minerals, and the grains of
//! a mesh that conforms to it.
//!
//! What the structure is: `n = round(W H / a)` grain seeds, `a = pi d^2 / 4` the area of a
//! circle of the target grain size `d`, placed by a Poisson process (uniform, seeded), moved
//! `lloyd_iterations` times to the centroids of their Voronoi cells (Lloyd relaxation), the
//! cells of the final seeds clipped to the rectangle. So the mean grain area is `W H / n`
//! (the target, to the rounding of `n`), and the spread of the sizes is the Voronoi
//! tessellation's: wide for Poisson seeds (coefficient of variation of the area 0.53), narrowing
//! with every Lloyd step towards near-hexagonal grains. Minerals are given to grains in a
//! seeded random order, each to the mineral furthest below its target area, then single
//! grains are moved from the mineral most above its target to the one most below while that
//! brings both closer: the area fractions land within about one small grain of the targets.
//!
//! The grain boundaries (Voronoi edges inside the rectangle) become constraint edges of the
//! mesh; edges shorter than `min_edge` (a fraction of the element size) are contracted to a
//! point so that the mesh needs no triangles much smaller than the element size, and ends
//! on the rectangle's sides within `min_edge` of a boundary point are moved onto that point.
//! A mesh's triangles are grouped into grains by flood fill across every edge that is not on a
//! grain boundary; each group takes the grain (and mineral) of the seed nearest to most of its
//! area.

use super::segments::{Segment, SegmentIndex, UnionFind};
use super::Mesh;
use crate::mesh::random::Rng;
use spade::{DelaunayTriangulation, Point2, Triangulation};
use std::f64::consts::PI;

/// The validated request for a grain structure.
#[derive(Clone, Debug, PartialEq)]
pub struct GrainSpec {
    /// Target grain size (m): the diameter of the circle of the mean grain area.
    pub grain_size: f64,
    pub lloyd_iterations: usize,
    pub seed: u64,
    /// Mineral names (the mesh's regions, in this order) and their target area fractions
    /// (summing to 1).
    pub minerals: Vec<String>,
    pub fractions: Vec<f64>,
}

/// A realised grain structure in `[0, width] x [0, height]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Grains {
    pub spec: GrainSpec,
    pub width: f64,
    pub height: f64,
    /// The final seed of every grain, its mineral (index into `spec.minerals`) and the area
    /// of its Voronoi cell.
    pub seeds: Vec<[f64; 2]>,
    pub mineral: Vec<u32>,
    pub cell_area: Vec<f64>,
    /// The grain boundaries inside the rectangle, as the mesh follows them.
    pub boundaries: Vec<Segment>,
}

/// Shortest grain-boundary edge kept, as a fraction of the element size.
pub const MIN_EDGE_FRACTION: f64 = 0.3;

/// The label of a cell edge: a side of the rectangle (negative) or the neighbouring seed.
type Label = i64;

/// A cell: its vertices counter-clockwise, each with the label of the edge starting there.
type Cell = Vec<([f64; 2], Label)>;

/// Builds the grain structure of `spec` in a `width` x `height` rectangle for element size
/// `h`; `boundary_points` are the points of the rectangle's boundary loop (grain boundary ends
/// on it snap to those within `MIN_EDGE_FRACTION h`).
pub fn build(
    spec: &GrainSpec,
    width: f64,
    height: f64,
    h: f64,
    boundary_points: &[[f64; 2]],
) -> Result<Grains, String> {
    let a = 0.25 * PI * spec.grain_size * spec.grain_size;
    let n = ((width * height / a).round() as usize).max(1);
    if n > 2_000_000 {
        return Err(format!(
            "{n} grains of size {} m in {width} x {height} m: more than the limit of 2e6",
            spec.grain_size
        ));
    }
    let mut rng = Rng::new(spec.seed, 0);
    let mut seeds: Vec<[f64; 2]> = (0..n)
        .map(|_| [rng.uniform(0.0, width), rng.uniform(0.0, height)])
        .collect();
    let mut cells = voronoi_cells(&seeds, width, height)?;
    for _ in 0..spec.lloyd_iterations {
        seeds = cells.iter().map(|c| area_centroid(c).1).collect();
        cells = voronoi_cells(&seeds, width, height)?;
    }
    let cell_area: Vec<f64> = cells.iter().map(|c| area_centroid(c).0).collect();
    let mineral = assign_minerals(&cell_area, &spec.fractions, &mut rng);
    let boundaries = boundary_graph(
        &cells,
        width,
        height,
        MIN_EDGE_FRACTION * h,
        boundary_points,
    );
    Ok(Grains {
        spec: spec.clone(),
        width,
        height,
        seeds,
        mineral,
        cell_area,
        boundaries,
    })
}

/// The Voronoi cell of every seed clipped to the rectangle: vertices counter-clockwise, each
/// with the label of the edge that starts at it.
fn voronoi_cells(seeds: &[[f64; 2]], width: f64, height: f64) -> Result<Vec<Cell>, String> {
    let mut dt = DelaunayTriangulation::<Point2<f64>>::new();
    let mut seed_of = Vec::with_capacity(seeds.len());
    for (i, s) in seeds.iter().enumerate() {
        let v = dt
            .insert(Point2::new(s[0], s[1]))
            .map_err(|e| format!("grain seed {i} at {s:?}: {e:?}"))?;
        if v.index() != seed_of.len() {
            return Err(format!(
                "grain seeds {} and {i} coincide at {s:?}",
                v.index()
            ));
        }
        seed_of.push(i);
    }
    let rect = vec![
        ([0.0, 0.0], -2),
        ([width, 0.0], -3),
        ([width, height], -4),
        ([0.0, height], -1),
    ];
    let mut cells = Vec::with_capacity(seeds.len());
    for v in dt.vertices() {
        let i = seed_of[v.fix().index()];
        let mut cell = rect.clone();
        for e in v.out_edges() {
            let j = seed_of[e.to().fix().index()];
            cell = clip_half_plane(&cell, seeds[i], seeds[j], j as Label);
        }
        cells.push(cell);
    }
    Ok(cells)
}

/// The part of polygon `cell` nearer to `si` than to `sj` (the new edge labelled `label`).
fn clip_half_plane(
    cell: &[([f64; 2], Label)],
    si: [f64; 2],
    sj: [f64; 2],
    label: Label,
) -> Vec<([f64; 2], Label)> {
    let nrm = [sj[0] - si[0], sj[1] - si[1]];
    let mid = [0.5 * (si[0] + sj[0]), 0.5 * (si[1] + sj[1])];
    let f = |p: [f64; 2]| (p[0] - mid[0]) * nrm[0] + (p[1] - mid[1]) * nrm[1];
    let mut out: Vec<([f64; 2], Label)> = Vec::with_capacity(cell.len() + 1);
    for k in 0..cell.len() {
        let (p, lab) = cell[k];
        let q = cell[(k + 1) % cell.len()].0;
        let (fp, fq) = (f(p), f(q));
        let cross = |t: f64| [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])];
        if fp <= 0.0 {
            out.push((p, lab));
            if fq > 0.0 {
                out.push((cross(fp / (fp - fq)), label));
            }
        } else if fq <= 0.0 {
            out.push((cross(fp / (fp - fq)), lab));
        }
    }
    // drop repeated points (a clip through a vertex), keeping the later label
    let mut clean: Vec<([f64; 2], Label)> = Vec::with_capacity(out.len());
    for (p, lab) in out {
        match clean.last_mut() {
            Some(last) if last.0 == p => last.1 = lab,
            _ => clean.push((p, lab)),
        }
    }
    while clean.len() > 1 && clean[0].0 == clean[clean.len() - 1].0 {
        clean.pop();
    }
    clean
}

/// Area and centroid of a polygon (counter-clockwise).
fn area_centroid(cell: &[([f64; 2], Label)]) -> (f64, [f64; 2]) {
    let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for k in 0..cell.len() {
        let (p, q) = (cell[k].0, cell[(k + 1) % cell.len()].0);
        let w = p[0] * q[1] - q[0] * p[1];
        a += w;
        cx += (p[0] + q[0]) * w;
        cy += (p[1] + q[1]) * w;
    }
    if a.abs() < f64::MIN_POSITIVE {
        let p = cell.first().map_or([0.0; 2], |c| c.0);
        return (0.0, p);
    }
    (0.5 * a, [cx / (3.0 * a), cy / (3.0 * a)])
}

/// Minerals by area: grains in a random order each to the mineral furthest below its target,
/// then single grains moved from the mineral most above target to the one most below while
/// that brings both nearer.
fn assign_minerals(area: &[f64], fractions: &[f64], rng: &mut Rng) -> Vec<u32> {
    let total: f64 = area.iter().sum();
    let target: Vec<f64> = fractions.iter().map(|f| f * total).collect();
    let mut order: Vec<usize> = (0..area.len()).collect();
    for i in (1..order.len()).rev() {
        order.swap(i, rng.below(i + 1));
    }
    let mut got = vec![0.0; fractions.len()];
    let mut mineral = vec![0u32; area.len()];
    for &g in &order {
        let m = (0..got.len())
            .max_by(|&a, &b| (target[a] - got[a]).total_cmp(&(target[b] - got[b])))
            .unwrap_or(0);
        mineral[g] = m as u32;
        got[m] += area[g];
    }
    for _ in 0..area.len() {
        let err: Vec<f64> = got.iter().zip(&target).map(|(g, t)| g - t).collect();
        let by_err = |a: &usize, b: &usize| err[*a].total_cmp(&err[*b]);
        let (Some(over), Some(under)) =
            ((0..err.len()).max_by(by_err), (0..err.len()).min_by(by_err))
        else {
            break;
        };
        let room = err[over].min(-err[under]);
        // the grain of `over` whose area is nearest to `room`: moving it helps if below 2 room
        let best = order
            .iter()
            .copied()
            .filter(|&g| mineral[g] as usize == over && area[g] < 2.0 * room)
            .min_by(|&a, &b| (area[a] - room).abs().total_cmp(&(area[b] - room).abs()));
        let Some(g) = best else { break };
        mineral[g] = under as u32;
        got[over] -= area[g];
        got[under] += area[g];
    }
    mineral
}

/// The grain boundaries inside the rectangle: the cells' edges between two seeds, their ends
/// merged where closer than `min_edge` (onto the rectangle's side or corner where one end is
/// there), ends on the sides moved onto a point of `boundary_points` within `min_edge`.
fn boundary_graph(
    cells: &[Cell],
    width: f64,
    height: f64,
    min_edge: f64,
    boundary_points: &[[f64; 2]],
) -> Vec<Segment> {
    let mut pts: Vec<[f64; 2]> = Vec::new();
    let mut edges: Vec<[usize; 2]> = Vec::new();
    for (i, cell) in cells.iter().enumerate() {
        for k in 0..cell.len() {
            let (p, lab) = cell[k];
            if lab > i as Label {
                let q = cell[(k + 1) % cell.len()].0;
                edges.push([pts.len(), pts.len() + 1]);
                pts.push(p);
                pts.push(q);
            }
        }
    }
    // merge ends closer than min_edge (hashed in cells of min_edge)
    let mut uf = UnionFind::new(pts.len());
    let key = |p: [f64; 2]| {
        (
            (p[0] / min_edge).floor() as i64,
            (p[1] / min_edge).floor() as i64,
        )
    };
    let mut grid: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
    for (i, &p) in pts.iter().enumerate() {
        grid.entry(key(p)).or_default().push(i);
    }
    for (i, &p) in pts.iter().enumerate() {
        let (cx, cy) = key(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for &j in grid.get(&(cx + dx, cy + dy)).into_iter().flatten() {
                    let q = pts[j];
                    if j > i && (p[0] - q[0]).hypot(p[1] - q[1]) < min_edge {
                        uf.union(i, j);
                    }
                }
            }
        }
    }
    for e in &edges {
        let (p, q) = (pts[e[0]], pts[e[1]]);
        if (p[0] - q[0]).hypot(p[1] - q[1]) < min_edge {
            uf.union(e[0], e[1]);
        }
    }
    // one position per group: a corner, else on the side, else the mean
    let tol = 1e-12 * width.max(height);
    let sides = |p: [f64; 2]| -> u8 {
        u8::from(p[0] <= tol)
            | u8::from(p[0] >= width - tol) << 1
            | u8::from(p[1] <= tol) << 2
            | u8::from(p[1] >= height - tol) << 3
    };
    let n = pts.len();
    let mut sum = vec![[0.0f64; 3]; n];
    let mut flags = vec![0u8; n];
    for (i, &p) in pts.iter().enumerate() {
        let r = uf.find(i);
        let s = sides(p);
        // points on a side outweigh inner ones in the mean
        let w = if s != 0 { 1e6 } else { 1.0 };
        sum[r][0] += w * p[0];
        sum[r][1] += w * p[1];
        sum[r][2] += w;
        flags[r] |= s;
    }
    let position = |r: usize| -> [f64; 2] {
        let mut p = [sum[r][0] / sum[r][2], sum[r][1] / sum[r][2]];
        let f = flags[r];
        if f & 1 != 0 {
            p[0] = 0.0;
        } else if f & 2 != 0 {
            p[0] = width;
        }
        if f & 4 != 0 {
            p[1] = 0.0;
        } else if f & 8 != 0 {
            p[1] = height;
        }
        if f != 0 {
            if let Some(b) = boundary_points
                .iter()
                .filter(|b| (b[0] - p[0]).hypot(b[1] - p[1]) < min_edge)
                .min_by(|a, b| {
                    let d = |c: &&[f64; 2]| (c[0] - p[0]).hypot(c[1] - p[1]);
                    d(a).total_cmp(&d(b))
                })
            {
                p = *b;
            }
        }
        p
    };
    let mut out: Vec<([usize; 2], Segment)> = Vec::new();
    for e in &edges {
        let (ra, rb) = (uf.find(e[0]), uf.find(e[1]));
        if ra == rb {
            continue;
        }
        let (a, b) = (position(ra), position(rb));
        // an edge along a side of the rectangle is no grain boundary
        if (sides(a) & sides(b)) != 0 || a == b {
            continue;
        }
        out.push(([ra.min(rb), ra.max(rb)], Segment::new(a, b)));
    }
    out.sort_by_key(|(k, _)| *k);
    out.dedup_by_key(|(k, _)| *k);
    out.into_iter().map(|(_, s)| s).collect()
}

/// The grain of every triangle of `mesh` (a mesh generated to conform to `grains`): groups of
/// triangles joined across edges that are not on a grain boundary, each taking the grain
/// whose seed is nearest to most of its area.
pub fn triangle_grains(mesh: &Mesh, grains: &Grains) -> Result<Vec<u32>, String> {
    let nt = mesh.n_triangles();
    let index = SegmentIndex::new(grains.boundaries.clone());
    let at = |v: u32| [mesh.x[v as usize], mesh.y[v as usize]];
    let sorted = super::quality::sorted_edges(&mesh.triangles);
    let mut uf = UnionFind::new(nt);
    for w in sorted.windows(2) {
        if w[0].key == w[1].key {
            let (a, b) = ((w[0].key >> 32) as u32, w[0].key as u32);
            if index.covering(at(a), at(b)).is_none() {
                uf.union(w[0].tri as usize, w[1].tri as usize);
            }
        }
    }
    // nearest seed of every centroid (spade's walk, hinted by the last query)
    let mut dt = DelaunayTriangulation::<Point2<f64>>::new();
    for (i, s) in grains.seeds.iter().enumerate() {
        let v = dt
            .insert(Point2::new(s[0], s[1]))
            .map_err(|e| format!("grain seed {i}: {e:?}"))?;
        if v.index() != i {
            return Err(format!("grain seeds {} and {i} coincide", v.index()));
        }
    }
    let mut votes: Vec<(u32, u32, f64)> = (0..nt)
        .map(|t| {
            let [a, b, c] = mesh.triangles[t].map(at);
            let m = Point2::new((a[0] + b[0] + c[0]) / 3.0, (a[1] + b[1] + c[1]) / 3.0);
            let s = dt.nearest_neighbor(m).map_or(0, |v| v.fix().index() as u32);
            (uf.find(t) as u32, s, mesh.triangle_area(t))
        })
        .collect();
    let group_of: Vec<u32> = votes.iter().map(|v| v.0).collect();
    votes.sort_by_key(|v| (v.0, v.1));
    let mut winner = vec![(u32::MAX, -1.0f64); nt];
    let mut i = 0;
    while i < votes.len() {
        let mut j = i;
        let mut area = 0.0;
        while j < votes.len() && votes[j].0 == votes[i].0 && votes[j].1 == votes[i].1 {
            area += votes[j].2;
            j += 1;
        }
        let w = &mut winner[votes[i].0 as usize];
        if area > w.1 {
            *w = (votes[i].1, area);
        }
        i = j;
    }
    Ok(group_of.iter().map(|&g| winner[g as usize].0).collect())
}

/// Figures of the grains of a mesh: measured from its triangles.
#[derive(Clone, Debug, PartialEq)]
pub struct GrainStats {
    pub n_grains: usize,
    /// Mean grain area (m^2) and its coefficient of variation.
    pub mean_area: f64,
    pub cv_area: f64,
    /// Mean equivalent-circle diameter `sqrt(4 A / pi)` (m).
    pub mean_diameter: f64,
    /// Area fraction of every mineral.
    pub fractions: Vec<f64>,
}

/// Measures the grains (`grain` of every triangle, as `triangle_grains` gives) of a mesh.
pub fn stats(mesh: &Mesh, grain: &[u32], n_minerals: usize) -> GrainStats {
    let mut area: std::collections::BTreeMap<u32, f64> = Default::default();
    let mut by_mineral = vec![0.0; n_minerals];
    for (t, &g) in grain.iter().enumerate().take(mesh.n_triangles()) {
        let a = mesh.triangle_area(t);
        *area.entry(g).or_default() += a;
        if let Some(m) = by_mineral.get_mut(mesh.triangle_region[t] as usize) {
            *m += a;
        }
    }
    let n = area.len().max(1) as f64;
    let total: f64 = area.values().sum();
    let mean = total / n;
    let var = area.values().map(|a| (a - mean).powi(2)).sum::<f64>() / n;
    let diameter = area.values().map(|a| (4.0 * a / PI).sqrt()).sum::<f64>() / n;
    GrainStats {
        n_grains: area.len(),
        mean_area: mean,
        cv_area: var.sqrt() / mean,
        mean_diameter: diameter,
        fractions: by_mineral.iter().map(|a| a / total).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(lloyd: usize) -> GrainSpec {
        GrainSpec {
            grain_size: 0.1,
            lloyd_iterations: lloyd,
            seed: 5,
            minerals: vec!["q".into(), "f".into(), "b".into()],
            fractions: vec![0.35, 0.55, 0.10],
        }
    }

    #[test]
    fn cells_tile_the_rectangle() {
        let g = build(&spec(0), 2.0, 1.0, 0.01, &[]).unwrap();
        let a: f64 = g.cell_area.iter().sum();
        assert!((a - 2.0).abs() < 1e-12, "{a}");
        assert_eq!(
            g.seeds.len(),
            (2.0 / (0.25 * PI * 0.01f64)).round() as usize
        );
    }

    #[test]
    fn mineral_areas_meet_the_targets() {
        let g = build(&spec(3), 2.0, 1.0, 0.01, &[]).unwrap();
        let mut got = [0.0; 3];
        for (m, a) in g.mineral.iter().zip(&g.cell_area) {
            got[*m as usize] += a / 2.0;
        }
        for (f, t) in got.iter().zip(&g.spec.fractions) {
            assert!((f - t).abs() < 0.01 * t, "{got:?}");
        }
    }

    #[test]
    fn same_seed_same_grains() {
        assert_eq!(
            build(&spec(2), 1.0, 1.0, 0.01, &[]),
            build(&spec(2), 1.0, 1.0, 0.01, &[])
        );
    }
}
