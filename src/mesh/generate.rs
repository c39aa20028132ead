//! Built-in mesh generators for the scenes of rock mechanics: rectangle/strip, disk, annulus
//! (hollow cylinder), plate with a circular hole. Unstructured, quality (Delaunay-refined)
//! triangles of a target size, with named boundaries; and a structured block (square cells of
//! side at most h, each cut by its diagonal into two triangles), the mesh of the peer
//! comparison of explicit FDEM codes (`fdemtm bench --mechanics-only`).
//!
//! Method: the boundary is discretised into segments of length at most `h` (points on circles
//! lie on the circle), a constrained Delaunay triangulation of these points (spade) is refined
//! (Ruppert/Chew: minimum angle 30 degrees, maximum area `sqrt(3)/4 h^2`, faces outside the
//! domain and inside holes excluded). Refinement may split boundary segments; the new points lie
//! on the chord and are then moved onto the circle (unless that would invert a triangle).
//! Triangles are then ordered along a Hilbert curve of their centroids and vertices by first
//! use (memory locality); boundary edges are tagged by geometry.
//!
//! Features (`MeshFeatures`: a grain structure, a fracture network) add their segments as
//! constraint edges, split where they cross each other (spade's `add_constraint_and_split`), so
//! that no triangle crosses a grain boundary or a fracture; with grains, every triangle's
//! region is its grain's mineral.

use super::grains::Grains;
use super::network::FractureNetwork;
use super::quality::sorted_edges;
use super::segments::{Polygons, Segment};
use super::{Boundary, Mesh, MeshError};
use spade::{
    AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation,
};
use std::collections::HashSet;
use std::f64::consts::PI;

/// A generated shape. Lengths in m.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// `[0, width] x [0, height]`; boundaries `left`, `right`, `bottom`, `top`.
    Rectangle { width: f64, height: f64 },
    /// `[0, width] x [0, height]` in `ceil(width / h) x ceil(height / h)` equal cells, two
    /// triangles per cell (diagonal from lower left to upper right); boundaries as `Rectangle`.
    Block { width: f64, height: f64 },
    /// Centred at the origin; boundary `outer`.
    Disk { radius: f64 },
    /// Centred at the origin; boundaries `inner`, `outer`.
    Annulus {
        inner_radius: f64,
        outer_radius: f64,
    },
    /// `[-width/2, width/2] x [-height/2, height/2]` with a hole of `radius` at the origin;
    /// boundaries `left`, `right`, `bottom`, `top`, `hole`.
    PlateWithHole {
        width: f64,
        height: f64,
        radius: f64,
    },
}

/// Most triangles a generated mesh may have (a guard against a mistyped `h`).
pub const MAX_TRIANGLES: f64 = 5e7;

/// Most (estimated) triangles a case may ask the generator for without `mesh.allow_large =
/// true` (an estimate of 5e7 took 2.2 GB in meshing alone).
pub const DEFAULT_MAX_TRIANGLES: f64 = 2e7;

/// Grains and fractures a generated mesh follows (default: none).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshFeatures {
    pub grains: Option<Grains>,
    pub fractures: Option<FractureNetwork>,
}

impl MeshFeatures {
    /// Every segment the mesh's edges must follow: grain boundaries, then fractures.
    pub fn constraints(&self) -> Vec<Segment> {
        let g = self.grains.iter().flat_map(|g| g.boundaries.iter());
        let f = self.fractures.iter().flat_map(|f| f.segments.iter());
        g.chain(f).copied().collect()
    }
}

/// Fewest segments on a circle, whatever `h`.
const MIN_CIRCLE_SEGMENTS: usize = 8;

/// Refined triangles per equilateral triangle of edge `h` (measured: ~1.3-1.6 for the area bound
/// `sqrt(3)/4 h^2` with a 30 degree angle limit). Used for the size guard and vertex budget.
const TRIANGLES_PER_EQUILATERAL: f64 = 1.6;

/// One piece of the geometric boundary, used to tag boundary edges.
#[derive(Clone, Copy, Debug)]
enum Curve {
    /// The line `x = c`.
    VLine(f64),
    /// The line `y = c`.
    HLine(f64),
    /// The circle of radius `r` around the origin.
    Circle(f64),
}

impl Curve {
    fn distance(&self, x: f64, y: f64) -> f64 {
        match *self {
            Curve::VLine(c) => (x - c).abs(),
            Curve::HLine(c) => (y - c).abs(),
            Curve::Circle(r) => (x.hypot(y) - r).abs(),
        }
    }
}

impl Shape {
    /// Exact area of the domain (m^2).
    pub fn area(&self) -> f64 {
        match *self {
            Shape::Rectangle { width, height } | Shape::Block { width, height } => width * height,
            Shape::Disk { radius } => PI * radius * radius,
            Shape::Annulus {
                inner_radius,
                outer_radius,
            } => PI * (outer_radius * outer_radius - inner_radius * inner_radius),
            Shape::PlateWithHole {
                width,
                height,
                radius,
            } => width * height - PI * radius * radius,
        }
    }

    /// Boundary names in the order of `Mesh::boundaries`.
    pub fn boundary_names(&self) -> &'static [&'static str] {
        match self {
            Shape::Rectangle { .. } | Shape::Block { .. } => &["left", "right", "bottom", "top"],
            Shape::Disk { .. } => &["outer"],
            Shape::Annulus { .. } => &["inner", "outer"],
            Shape::PlateWithHole { .. } => &["left", "right", "bottom", "top", "hole"],
        }
    }

    /// The geometric curve of each boundary (same order as `boundary_names`).
    fn curves(&self) -> Vec<Curve> {
        match *self {
            Shape::Rectangle { width, height } | Shape::Block { width, height } => vec![
                Curve::VLine(0.0),
                Curve::VLine(width),
                Curve::HLine(0.0),
                Curve::HLine(height),
            ],
            Shape::Disk { radius } => vec![Curve::Circle(radius)],
            Shape::Annulus {
                inner_radius,
                outer_radius,
            } => vec![Curve::Circle(inner_radius), Curve::Circle(outer_radius)],
            Shape::PlateWithHole {
                width,
                height,
                radius,
            } => vec![
                Curve::VLine(-0.5 * width),
                Curve::VLine(0.5 * width),
                Curve::HLine(-0.5 * height),
                Curve::HLine(0.5 * height),
                Curve::Circle(radius),
            ],
        }
    }

    fn validate(&self, h: f64) -> Result<(), MeshError> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(MeshError::Invalid(format!(
                    "mesh generator: {name} must be a positive finite length, got {v}"
                )))
            }
        };
        positive("element size h", h)?;
        match *self {
            Shape::Rectangle { width, height } | Shape::Block { width, height } => {
                positive("rectangle width", width)?;
                positive("rectangle height", height)?;
            }
            Shape::Disk { radius } => positive("disk radius", radius)?,
            Shape::Annulus {
                inner_radius,
                outer_radius,
            } => {
                positive("annulus inner_radius", inner_radius)?;
                positive("annulus outer_radius", outer_radius)?;
                if inner_radius >= outer_radius {
                    return Err(MeshError::Invalid(format!(
                        "mesh generator: annulus inner_radius ({inner_radius}) must be smaller \
                         than outer_radius ({outer_radius})"
                    )));
                }
            }
            Shape::PlateWithHole {
                width,
                height,
                radius,
            } => {
                positive("plate width", width)?;
                positive("plate height", height)?;
                positive("plate hole radius", radius)?;
                let limit = 0.5 * width.min(height);
                // Leave a ligament of at least 1e-3 of the half size between hole and edge.
                if radius >= limit * (1.0 - 1e-3) {
                    return Err(MeshError::Invalid(format!(
                        "mesh generator: plate hole radius ({radius}) must be smaller than half \
                         the smaller plate side ({limit}): the hole does not fit in the plate"
                    )));
                }
            }
        }
        let estimate = self.estimated_triangles(h);
        if estimate > MAX_TRIANGLES {
            return Err(MeshError::Invalid(format!(
                "mesh generator: element size h = {h} is too small for this domain (area {}): \
                 about {estimate:.3e} triangles, more than the limit of {MAX_TRIANGLES:.0e}",
                self.area()
            )));
        }
        Ok(())
    }

    /// Rough number of triangles `generate(self, h)` produces.
    pub fn estimated_triangles(&self, h: f64) -> f64 {
        match *self {
            Shape::Block { width, height } => {
                let (nx, ny) = block_cells(width, height, h);
                2.0 * nx as f64 * ny as f64
            }
            _ => TRIANGLES_PER_EQUILATERAL * self.area() / (0.25 * 3f64.sqrt() * h * h),
        }
    }

    /// Boundary points and constraint edges (closed loops).
    fn boundary_loops(&self, h: f64) -> (Vec<Point2<f64>>, Vec<[usize; 2]>) {
        let mut pts = Vec::new();
        let mut edges = Vec::new();
        let mut close_loop = |pts: &mut Vec<Point2<f64>>, start: usize| {
            let n = pts.len() - start;
            for i in 0..n {
                edges.push([start + i, start + (i + 1) % n]);
            }
        };
        let segments = |len: f64| ((len / h).ceil() as usize).max(1);
        let rect = |pts: &mut Vec<Point2<f64>>, x0: f64, y0: f64, w: f64, hh: f64| {
            let (nx, ny) = (segments(w), segments(hh));
            // Counter-clockwise from (x0, y0); corners exact.
            for i in 0..nx {
                pts.push(Point2::new(x0 + w * i as f64 / nx as f64, y0));
            }
            for j in 0..ny {
                pts.push(Point2::new(x0 + w, y0 + hh * j as f64 / ny as f64));
            }
            for i in 0..nx {
                pts.push(Point2::new(x0 + w - w * i as f64 / nx as f64, y0 + hh));
            }
            for j in 0..ny {
                pts.push(Point2::new(x0, y0 + hh - hh * j as f64 / ny as f64));
            }
        };
        let circle = |pts: &mut Vec<Point2<f64>>, r: f64| {
            let n = circle_segments(r, h);
            for k in 0..n {
                let t = 2.0 * PI * k as f64 / n as f64;
                pts.push(Point2::new(r * t.cos(), r * t.sin()));
            }
        };
        match *self {
            Shape::Rectangle { width, height } | Shape::Block { width, height } => {
                rect(&mut pts, 0.0, 0.0, width, height);
                close_loop(&mut pts, 0);
            }
            Shape::Disk { radius } => {
                circle(&mut pts, radius);
                close_loop(&mut pts, 0);
            }
            Shape::Annulus {
                inner_radius,
                outer_radius,
            } => {
                circle(&mut pts, outer_radius);
                close_loop(&mut pts, 0);
                let s = pts.len();
                circle(&mut pts, inner_radius);
                close_loop(&mut pts, s);
            }
            Shape::PlateWithHole {
                width,
                height,
                radius,
            } => {
                rect(&mut pts, -0.5 * width, -0.5 * height, width, height);
                close_loop(&mut pts, 0);
                let s = pts.len();
                circle(&mut pts, radius);
                close_loop(&mut pts, s);
            }
        }
        (pts, edges)
    }
}

impl Shape {
    /// The boundary loops the generator starts from for element size `h`: points and the
    /// loops' edges (index pairs).
    pub fn loops(&self, h: f64) -> (Vec<[f64; 2]>, Vec<[usize; 2]>) {
        let (pts, edges) = self.boundary_loops(h);
        (pts.iter().map(|p| [p.x, p.y]).collect(), edges)
    }

    /// The boundary (index into `boundary_names`) that point `p` lies on, within `tol` of the
    /// loops of `loops(h)`.
    pub fn boundary_at(&self, domain: &Polygons<'_>, p: [f64; 2], tol: f64) -> Option<usize> {
        let e = domain.edge_near(p, tol)?;
        let [a, b] = domain.edges[e].map(|i| domain.points[i]);
        Some(nearest_curve(
            &self.curves(),
            0.5 * (a[0] + b[0]),
            0.5 * (a[1] + b[1]),
        ))
    }

    /// Whether `p` lies in the (exact, not discretised) domain, or within `tol` of it.
    pub fn contains(&self, p: [f64; 2], tol: f64) -> bool {
        let r = p[0].hypot(p[1]);
        let in_box = |x0: f64, y0: f64, w: f64, hh: f64| {
            p[0] >= x0 - tol && p[0] <= x0 + w + tol && p[1] >= y0 - tol && p[1] <= y0 + hh + tol
        };
        match *self {
            Shape::Rectangle { width, height } | Shape::Block { width, height } => {
                in_box(0.0, 0.0, width, height)
            }
            Shape::Disk { radius } => r <= radius + tol,
            Shape::Annulus {
                inner_radius,
                outer_radius,
            } => r >= inner_radius - tol && r <= outer_radius + tol,
            Shape::PlateWithHole {
                width,
                height,
                radius,
            } => in_box(-0.5 * width, -0.5 * height, width, height) && r >= radius - tol,
        }
    }

    /// The pairs of boundaries that a percolating fracture network joins: opposite sides of
    /// a rectangle, and the hole or inner circle with the outer boundary.
    pub fn percolation_pairs(&self) -> Vec<(usize, usize)> {
        match self {
            Shape::Rectangle { .. } | Shape::Block { .. } => vec![(0, 1), (2, 3)],
            Shape::PlateWithHole { .. } => vec![(0, 1), (2, 3), (4, 0), (4, 1), (4, 2), (4, 3)],
            Shape::Annulus { .. } => vec![(0, 1)],
            Shape::Disk { .. } => Vec::new(),
        }
    }
}

/// Segments on a circle of radius `r` for element size `h`.
fn circle_segments(r: f64, h: f64) -> usize {
    ((2.0 * PI * r / h).ceil() as usize).max(MIN_CIRCLE_SEGMENTS)
}

/// Generates a mesh of `shape` with target element (edge) size `h`.
///
/// The result is deterministic (same input, same mesh), has one region `"rock"`, and the
/// boundaries of `Shape::boundary_names` (in that order), each edge oriented as in its triangle.
pub fn generate(shape: &Shape, h: f64) -> Result<Mesh, MeshError> {
    generate_with(shape, h, &MeshFeatures::default())
}

/// [`generate`] with edges along every segment of `features` and, with grains, the
/// triangles' regions their grains' minerals (the regions named after the minerals).
pub fn generate_with(shape: &Shape, h: f64, features: &MeshFeatures) -> Result<Mesh, MeshError> {
    shape.validate(h)?;
    let constraints = features.constraints();
    if !constraints.is_empty() && matches!(shape, Shape::Block { .. }) {
        return Err(MeshError::Invalid(
            "mesh generator: the structured block cannot follow grains or fractures: use the \
             rectangle generator"
                .into(),
        ));
    }
    let (vx, vy, tris) = match *shape {
        Shape::Block { width, height } => block_cells_triangulated(width, height, h),
        _ => refined_triangulation(shape, h, &constraints)?,
    };
    // segment ends on a circle's chord stay there (the fracture's joints end there)
    let pinned: HashSet<[u64; 2]> = constraints
        .iter()
        .flat_map(|s| [s.a, s.b])
        .map(|p| p.map(f64::to_bits))
        .collect();
    let mut mesh = finish(shape, vx, vy, tris, &pinned)?;
    if let Some(g) = &features.grains {
        let grain = super::grains::triangle_grains(&mesh, g).map_err(MeshError::Invalid)?;
        mesh.triangle_region = grain.iter().map(|&k| g.mineral[k as usize]).collect();
        mesh.regions = g.spec.minerals.clone();
    }
    Ok(mesh)
}

/// Cells of the structured block in x and y.
fn block_cells(width: f64, height: f64, h: f64) -> (usize, usize) {
    let n = |l: f64| ((l / h * (1.0 - 1e-12)).ceil() as usize).max(1);
    (n(width), n(height))
}

/// Vertices and triangles of the structured block (counter-clockwise).
fn block_cells_triangulated(
    width: f64,
    height: f64,
    h: f64,
) -> (Vec<f64>, Vec<f64>, Vec<[u32; 3]>) {
    let (nx, ny) = block_cells(width, height, h);
    let mut vx = Vec::with_capacity((nx + 1) * (ny + 1));
    let mut vy = Vec::with_capacity((nx + 1) * (ny + 1));
    for j in 0..=ny {
        for i in 0..=nx {
            vx.push(width * i as f64 / nx as f64);
            vy.push(height * j as f64 / ny as f64);
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut tris = Vec::with_capacity(2 * nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            tris.push([a, b, c]);
            tris.push([a, c, d]);
        }
    }
    (vx, vy, tris)
}

/// Delaunay-refined triangulation of a shape's boundary loops.
#[allow(clippy::type_complexity)]
fn refined_triangulation(
    shape: &Shape,
    h: f64,
    constraints: &[Segment],
) -> Result<(Vec<f64>, Vec<f64>, Vec<[u32; 3]>), MeshError> {
    let (pts, edges) = shape.boundary_loops(h);
    let n_boundary_points = pts.len() + 2 * constraints.len();
    let failed = |e| MeshError::Invalid(format!("mesh generator: triangulation failed: {e:?}"));
    let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::bulk_load_cdt(pts, edges)
        .map_err(failed)?;
    for s in constraints {
        let a = cdt.insert(Point2::new(s.a[0], s.a[1])).map_err(failed)?;
        let b = cdt.insert(Point2::new(s.b[0], s.b[1])).map_err(failed)?;
        if a != b {
            cdt.add_constraint_and_split(a, b, |p| p);
        }
    }

    // spade excludes faces by the parity of the constraint edges crossed from outside, which
    // grain boundaries and fractures would upset: with them, the whole hull is refined (holes
    // too) and the faces outside the loops are dropped by their centroids below
    let own_exclusion = !constraints.is_empty();
    let (lo, hi) = cdt
        .vertices()
        .fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |b, v| {
            let p = v.position();
            (
                [b.0[0].min(p.x), b.0[1].min(p.y)],
                [b.1[0].max(p.x), b.1[1].max(p.y)],
            )
        });
    let hull_area = (hi[0] - lo[0]) * (hi[1] - lo[1]);
    let estimate = match own_exclusion {
        true => shape.estimated_triangles(h) * (hull_area / shape.area()).max(1.0),
        false => shape.estimated_triangles(h),
    };
    let budget = (2.0 * estimate) as usize + 20 * n_boundary_points + 1000;
    let params = RefinementParameters::<f64>::new()
        .exclude_outer_faces(!own_exclusion)
        .with_angle_limit(AngleLimit::from_deg(30.0))
        .with_max_allowed_area(0.25 * 3f64.sqrt() * h * h)
        .with_max_additional_vertices(budget);
    let result = cdt.refine(params);
    if !result.refinement_complete {
        return Err(MeshError::Invalid(format!(
            "mesh generator: Delaunay refinement did not finish within {budget} added vertices \
             (h = {h}); parts of the domain much thinner than h need many small triangles: \
             use a smaller h"
        )));
    }

    // Extract the inner (kept) faces.
    let mut excluded = vec![false; cdt.num_all_faces()];
    for f in &result.excluded_faces {
        excluded[f.index()] = true;
    }
    if own_exclusion {
        let (points, edges) = shape.loops(h);
        let domain = Polygons {
            points: &points,
            edges: &edges,
        };
        // the outer loops are convex (their hull is the domain's): only a hole has faces to drop
        let hole = match *shape {
            Shape::Annulus { inner_radius, .. } => inner_radius,
            Shape::PlateWithHole { radius, .. } => radius,
            _ => 0.0,
        };
        for f in cdt.inner_faces() {
            let [a, b, c] = f.vertices().map(|v| v.position());
            let m = [(a.x + b.x + c.x) / 3.0, (a.y + b.y + c.y) / 3.0];
            excluded[f.fix().index()] = m[0].hypot(m[1]) < hole && !domain.contains(m);
        }
    }
    let nv = cdt.num_vertices();
    let mut vx = Vec::with_capacity(nv);
    let mut vy = Vec::with_capacity(nv);
    for v in cdt.vertices() {
        let p = v.position();
        vx.push(p.x);
        vy.push(p.y);
    }
    let mut tris: Vec<[u32; 3]> = Vec::with_capacity(cdt.num_inner_faces());
    for f in cdt.inner_faces() {
        if excluded[f.fix().index()] {
            continue;
        }
        let [a, b, c] = f.vertices().map(|v| v.fix().index() as u32);
        tris.push([a, b, c]);
    }
    drop(cdt);
    Ok((vx, vy, tris))
}

/// Orders the triangles along a Hilbert curve, makes them counter-clockwise, tags the boundary
/// edges and moves chord points onto circles.
fn finish(
    shape: &Shape,
    vx: Vec<f64>,
    vy: Vec<f64>,
    tris: Vec<[u32; 3]>,
    pinned: &HashSet<[u64; 2]>,
) -> Result<Mesh, MeshError> {
    let nv = vx.len();
    if tris.is_empty() {
        return Err(MeshError::Invalid(
            "mesh generator: the triangulation has no triangles inside the domain".into(),
        ));
    }

    // Order triangles along a Hilbert curve of their centroids, vertices by first use.
    let (xmin, xmax) = min_max(&vx);
    let (ymin, ymax) = min_max(&vy);
    let ext = (xmax - xmin).max(ymax - ymin).max(f64::MIN_POSITIVE);
    const ORDER: u32 = 20;
    let scale = ((1u64 << ORDER) - 1) as f64 / ext;
    let mut keyed: Vec<(u64, u32)> = tris
        .iter()
        .enumerate()
        .map(|(t, tri)| {
            let [a, b, c] = tri.map(|v| v as usize);
            let cx = (vx[a] + vx[b] + vx[c]) / 3.0;
            let cy = (vy[a] + vy[b] + vy[c]) / 3.0;
            let ix = ((cx - xmin) * scale) as u64;
            let iy = ((cy - ymin) * scale) as u64;
            (hilbert_index(ORDER, ix, iy), t as u32)
        })
        .collect();
    keyed.sort_unstable();
    let mut new_id = vec![u32::MAX; nv];
    let mut x = Vec::with_capacity(nv);
    let mut y = Vec::with_capacity(nv);
    let mut triangles = Vec::with_capacity(tris.len());
    for &(_, t) in &keyed {
        let tri = tris[t as usize].map(|v| {
            let v = v as usize;
            if new_id[v] == u32::MAX {
                new_id[v] = x.len() as u32;
                x.push(vx[v]);
                y.push(vy[v]);
            }
            new_id[v]
        });
        triangles.push(tri);
    }
    drop(tris);
    drop(keyed);

    // Make sure all triangles are counter-clockwise (spade's are).
    for tri in triangles.iter_mut() {
        if signed_area(&x, &y, tri) < 0.0 {
            tri.swap(1, 2);
        }
    }

    // Boundary edges: triangle edges with no neighbour, tagged by the nearest curve.
    let curves = shape.curves();
    let mut boundaries: Vec<Boundary> = shape
        .boundary_names()
        .iter()
        .map(|n| Boundary {
            name: n.to_string(),
            edges: Vec::new(),
        })
        .collect();
    let sorted = sorted_edges(&triangles);
    let mut i = 0;
    while i < sorted.len() {
        let mut j = i + 1;
        while j < sorted.len() && sorted[j].key == sorted[i].key {
            j += 1;
        }
        if j - i == 1 {
            let e = &sorted[i];
            let tri = triangles[e.tri as usize];
            let (a, b) = (tri[e.edge as usize], tri[(e.edge as usize + 1) % 3]);
            let mx = 0.5 * (x[a as usize] + x[b as usize]);
            let my = 0.5 * (y[a as usize] + y[b as usize]);
            let k = nearest_curve(&curves, mx, my);
            boundaries[k].edges.push([a, b]);
        }
        i = j;
    }
    drop(sorted);

    // Move points that refinement put on a chord of a circle onto the circle.
    project_onto_circles(&curves, &boundaries, &triangles, &mut x, &mut y, pinned);

    let n = triangles.len();
    Ok(Mesh {
        x,
        y,
        triangles,
        triangle_region: vec![0; n],
        regions: vec!["rock".to_string()],
        boundaries,
    })
}

fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &a| {
            (lo.min(a), hi.max(a))
        })
}

fn signed_area(x: &[f64], y: &[f64], tri: &[u32; 3]) -> f64 {
    let [a, b, c] = tri.map(|v| v as usize);
    0.5 * ((x[b] - x[a]) * (y[c] - y[a]) - (x[c] - x[a]) * (y[b] - y[a]))
}

fn nearest_curve(curves: &[Curve], x: f64, y: f64) -> usize {
    let mut best = 0;
    let mut best_d = f64::INFINITY;
    for (k, c) in curves.iter().enumerate() {
        let d = c.distance(x, y);
        if d < best_d {
            best_d = d;
            best = k;
        }
    }
    best
}

/// Puts the vertices of circular boundaries exactly on their circle, except where that would
/// invert (or nearly flatten) an adjacent triangle.
fn project_onto_circles(
    curves: &[Curve],
    boundaries: &[Boundary],
    triangles: &[[u32; 3]],
    x: &mut [f64],
    y: &mut [f64],
    pinned: &HashSet<[u64; 2]>,
) {
    let mut moved: Vec<(u32, f64, f64)> = Vec::new();
    let mut is_moved = vec![false; x.len()];
    for (c, b) in curves.iter().zip(boundaries) {
        let Curve::Circle(r) = *c else { continue };
        for e in &b.edges {
            for &v in e {
                let vi = v as usize;
                if is_moved[vi] || pinned.contains(&[x[vi].to_bits(), y[vi].to_bits()]) {
                    continue;
                }
                let rho = x[vi].hypot(y[vi]);
                if rho > 0.0 && (rho - r).abs() > 1e-15 * r {
                    is_moved[vi] = true;
                    moved.push((v, x[vi], y[vi]));
                    x[vi] *= r / rho;
                    y[vi] *= r / rho;
                }
            }
        }
    }
    if moved.is_empty() {
        return;
    }
    // Undo moves that spoil a triangle; repeat (an undo can only help its neighbours).
    for _ in 0..4 {
        let mut undo = Vec::new();
        for tri in triangles {
            if !tri.iter().any(|&v| is_moved[v as usize]) {
                continue;
            }
            let a = signed_area(x, y, tri);
            let [p, q, s] = tri.map(|v| v as usize);
            let l2 = [(p, q), (q, s), (s, p)]
                .iter()
                .map(|&(i, j)| (x[i] - x[j]).powi(2) + (y[i] - y[j]).powi(2))
                .fold(0.0, f64::max);
            if a <= 0.05 * l2 {
                undo.extend(tri.iter().copied().filter(|&v| is_moved[v as usize]));
            }
        }
        if undo.is_empty() {
            break;
        }
        for v in undo {
            is_moved[v as usize] = false;
        }
        for &(v, ox, oy) in &moved {
            if !is_moved[v as usize] {
                x[v as usize] = ox;
                y[v as usize] = oy;
            }
        }
    }
}

/// Position of cell `(x, y)` along the Hilbert curve filling a `2^order` square grid.
fn hilbert_index(order: u32, mut x: u64, mut y: u64) -> u64 {
    let n = 1u64 << order;
    let mut d = 0u64;
    let mut s = n >> 1;
    while s > 0 {
        let rx = u64::from(x & s != 0);
        let ry = u64::from(y & s != 0);
        d += s * s * ((3 * rx) ^ ry);
        if ry == 0 {
            if rx == 1 {
                x = n - 1 - x;
                y = n - 1 - y;
            }
            std::mem::swap(&mut x, &mut y);
        }
        s >>= 1;
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::quality::{check, edge_key, find_edge};

    fn boundary_length(m: &Mesh, name: &str) -> f64 {
        let b = &m.boundaries[m.boundary_index(name).unwrap()];
        b.edges
            .iter()
            .map(|&[p, q]| {
                let (p, q) = (p as usize, q as usize);
                (m.x[p] - m.x[q]).hypot(m.y[p] - m.y[q])
            })
            .sum()
    }

    fn total_area(m: &Mesh) -> f64 {
        (0..m.n_triangles()).map(|t| m.triangle_area(t)).sum()
    }

    /// Checks common to all shapes; returns the mesh.
    fn generated(shape: Shape, h: f64) -> Mesh {
        let m = generate(&shape, h).unwrap();
        let q = check(&m).unwrap();
        assert!(q.min_angle_deg >= 28.0, "{shape:?}: {q}");
        assert!(q.h_max <= 1.5 * h, "{shape:?}: {q}");
        assert_eq!(m.regions, vec!["rock".to_string()]);
        assert!(m.triangle_region.iter().all(|&r| r == 0));
        let names: Vec<&str> = m.boundaries.iter().map(|b| b.name.as_str()).collect();
        assert_eq!(names, shape.boundary_names());
        for b in &m.boundaries {
            assert!(!b.edges.is_empty(), "{shape:?}: boundary {} empty", b.name);
        }
        // Every boundary edge (edge of one triangle) is in exactly one named boundary, and runs
        // the triangle's way round.
        let sorted = sorted_edges(&m.triangles);
        let mut n_free = 0;
        let mut i = 0;
        while i < sorted.len() {
            let mut j = i + 1;
            while j < sorted.len() && sorted[j].key == sorted[i].key {
                j += 1;
            }
            if j - i == 1 {
                n_free += 1;
            }
            i = j;
        }
        let n_named: usize = m.boundaries.iter().map(|b| b.edges.len()).sum();
        assert_eq!(n_free, n_named);
        for b in &m.boundaries {
            for &[p, q] in &b.edges {
                let e = sorted[find_edge(&sorted, edge_key(p, q)).start];
                let t = m.triangles[e.tri as usize];
                assert_eq!([t[e.edge as usize], t[(e.edge as usize + 1) % 3]], [p, q]);
            }
        }
        // Every vertex is used (first-use numbering).
        let mut used = vec![false; m.n_vertices()];
        for t in &m.triangles {
            for &v in t {
                used[v as usize] = true;
            }
        }
        assert!(used.iter().all(|&u| u));
        m
    }

    /// Area lost by an inscribed regular n-gon of a circle of radius r.
    fn chord_loss(r: f64, n: usize) -> f64 {
        PI * r * r - 0.5 * n as f64 * r * r * (2.0 * PI / n as f64).sin()
    }

    #[test]
    fn block() {
        // 2 x 1 m in cells of at most 0.3 m: 7 x 4 cells, 56 right triangles
        let (w, hh, h) = (2.0, 1.0, 0.3);
        let shape = Shape::Block {
            width: w,
            height: hh,
        };
        let m = generate(&shape, h).unwrap();
        let q = check(&m).unwrap();
        assert_eq!(m.n_triangles(), 56);
        assert_eq!(shape.estimated_triangles(h), 56.0);
        // cells of 2/7 x 1/4 m: the smallest angle is atan(0.25 / (2/7))
        let expected = (0.25f64 / (2.0 / 7.0)).atan().to_degrees();
        assert!((q.min_angle_deg - expected).abs() < 1e-9, "{q}");
        assert!((total_area(&m) - w * hh).abs() <= 1e-12 * w * hh);
        for (name, len, edges) in [
            ("left", hh, 4),
            ("right", hh, 4),
            ("bottom", w, 7),
            ("top", w, 7),
        ] {
            assert!((boundary_length(&m, name) - len).abs() < 1e-12, "{name}");
            let b = &m.boundaries[m.boundary_index(name).unwrap()];
            assert_eq!(b.edges.len(), edges, "{name}");
        }
        // a cell size that divides the side exactly gives exactly that many cells
        let m = generate(
            &Shape::Block {
                width: 1.0,
                height: 1.0,
            },
            0.25,
        )
        .unwrap();
        assert_eq!(m.n_triangles(), 32);
    }

    #[test]
    fn rectangle() {
        let (w, hh, h) = (2.0, 1.0, 0.05);
        let m = generated(
            Shape::Rectangle {
                width: w,
                height: hh,
            },
            h,
        );
        assert!((total_area(&m) - w * hh).abs() <= 1e-12 * w * hh);
        for (name, len) in [("left", hh), ("right", hh), ("bottom", w), ("top", w)] {
            assert!((boundary_length(&m, name) - len).abs() < 1e-12, "{name}");
        }
        // Boundary vertices lie on their side.
        let b = &m.boundaries[m.boundary_index("right").unwrap()];
        assert!(b.edges.iter().flatten().all(|&v| m.x[v as usize] == w));
        let b = &m.boundaries[m.boundary_index("bottom").unwrap()];
        assert!(b.edges.iter().flatten().all(|&v| m.y[v as usize] == 0.0));
        // About 1.6 triangles per equilateral triangle of edge h.
        let est = Shape::Rectangle {
            width: w,
            height: hh,
        }
        .estimated_triangles(h);
        let n = m.n_triangles() as f64;
        assert!(n > 0.4 * est && n < 1.5 * est, "{n} vs estimate {est}");
    }

    #[test]
    fn disk() {
        let (r, h) = (1.0, 0.08);
        let m = generated(Shape::Disk { radius: r }, h);
        let n = circle_segments(r, h);
        let a = total_area(&m);
        assert!(
            a <= PI * r * r + 1e-12 && a >= PI * r * r - chord_loss(r, n),
            "{a}"
        );
        let l = boundary_length(&m, "outer");
        assert!(l <= 2.0 * PI * r && l >= n as f64 * 2.0 * r * (PI / n as f64).sin() - 1e-12);
        // Boundary vertices on the circle.
        let b = &m.boundaries[0];
        for &v in b.edges.iter().flatten() {
            let rho = m.x[v as usize].hypot(m.y[v as usize]);
            assert!((rho - r).abs() < 1e-12, "{rho}");
        }
    }

    #[test]
    fn annulus() {
        let (a, b, h) = (0.3, 1.0, 0.05);
        let m = generated(
            Shape::Annulus {
                inner_radius: a,
                outer_radius: b,
            },
            h,
        );
        let exact = PI * (b * b - a * a);
        let (na, nb) = (circle_segments(a, h), circle_segments(b, h));
        let area = total_area(&m);
        assert!(
            area >= exact - chord_loss(b, nb) - 1e-12 && area <= exact + chord_loss(a, na) + 1e-12,
            "{area} vs {exact}"
        );
        for (name, r, n) in [("inner", a, na), ("outer", b, nb)] {
            let l = boundary_length(&m, name);
            let chord = n as f64 * 2.0 * r * (PI / n as f64).sin();
            assert!(
                l <= 2.0 * PI * r + 1e-12 && l >= chord - 1e-12,
                "{name}: {l}"
            );
            let bd = &m.boundaries[m.boundary_index(name).unwrap()];
            for &v in bd.edges.iter().flatten() {
                let rho = m.x[v as usize].hypot(m.y[v as usize]);
                assert!((rho - r).abs() < 1e-12, "{name}: {rho}");
            }
        }
        // No triangle inside the hole.
        for t in 0..m.n_triangles() {
            let [p, q, s] = m.triangles[t].map(|v| v as usize);
            let cx = (m.x[p] + m.x[q] + m.x[s]) / 3.0;
            let cy = (m.y[p] + m.y[q] + m.y[s]) / 3.0;
            assert!(cx.hypot(cy) > a * (PI / na as f64).cos() - 1e-12);
        }
    }

    #[test]
    fn plate_with_hole() {
        let (w, hh, r, h) = (2.0, 1.5, 0.25, 0.05);
        let m = generated(
            Shape::PlateWithHole {
                width: w,
                height: hh,
                radius: r,
            },
            h,
        );
        let n = circle_segments(r, h);
        let exact = w * hh - PI * r * r;
        let area = total_area(&m);
        assert!(area >= exact - 1e-12 && area <= exact + chord_loss(r, n) + 1e-12);
        for (name, len) in [("left", hh), ("right", hh), ("bottom", w), ("top", w)] {
            assert!((boundary_length(&m, name) - len).abs() < 1e-12, "{name}");
        }
        let l = boundary_length(&m, "hole");
        assert!(l <= 2.0 * PI * r && l > 0.99 * 2.0 * PI * r);
    }

    #[test]
    fn coarse_shapes() {
        // h larger than the domain: still a valid mesh.
        for shape in [
            Shape::Rectangle {
                width: 1.0,
                height: 0.5,
            },
            Shape::Disk { radius: 0.1 },
            Shape::Annulus {
                inner_radius: 0.05,
                outer_radius: 0.1,
            },
            Shape::PlateWithHole {
                width: 1.0,
                height: 1.0,
                radius: 0.2,
            },
        ] {
            let m = generate(&shape, 10.0).unwrap();
            check(&m).unwrap();
            let names: Vec<&str> = m.boundaries.iter().map(|b| b.name.as_str()).collect();
            assert_eq!(names, shape.boundary_names(), "{shape:?}");
        }
    }

    #[test]
    fn deterministic() {
        let shape = Shape::PlateWithHole {
            width: 1.0,
            height: 1.0,
            radius: 0.2,
        };
        let a = generate(&shape, 0.04).unwrap();
        let b = generate(&shape, 0.04).unwrap();
        assert_eq!(a.x, b.x);
        assert_eq!(a.y, b.y);
        assert_eq!(a.triangles, b.triangles);
        for (p, q) in a.boundaries.iter().zip(&b.boundaries) {
            assert_eq!(p.edges, q.edges);
        }
    }

    #[test]
    fn locality() {
        // Hilbert ordering: consecutive triangles are close on average.
        let m = generate(
            &Shape::Rectangle {
                width: 1.0,
                height: 1.0,
            },
            0.02,
        )
        .unwrap();
        let c = |t: usize| {
            let [p, q, s] = m.triangles[t].map(|v| v as usize);
            (
                (m.x[p] + m.x[q] + m.x[s]) / 3.0,
                (m.y[p] + m.y[q] + m.y[s]) / 3.0,
            )
        };
        let n = m.n_triangles();
        let mean: f64 = (1..n)
            .map(|t| {
                let (a, b) = (c(t - 1), c(t));
                (a.0 - b.0).hypot(a.1 - b.1)
            })
            .sum::<f64>()
            / (n - 1) as f64;
        assert!(mean < 0.05, "mean centroid step {mean}");
    }

    #[test]
    fn invalid_inputs() {
        let msg = |shape: Shape, h: f64| match generate(&shape, h) {
            Err(MeshError::Invalid(m)) => m,
            other => panic!("{shape:?} h={h}: expected an error, got {other:?}"),
        };
        let sq = Shape::Rectangle {
            width: 1.0,
            height: 1.0,
        };
        assert!(msg(sq.clone(), 0.0).contains("element size h"));
        assert!(msg(sq.clone(), f64::NAN).contains("element size h"));
        assert!(msg(sq.clone(), 1e-5).contains("too small"));
        assert!(msg(
            Shape::Rectangle {
                width: -1.0,
                height: 1.0
            },
            0.1
        )
        .contains("width"));
        assert!(msg(Shape::Disk { radius: 0.0 }, 0.1).contains("radius"));
        assert!(msg(
            Shape::Annulus {
                inner_radius: 1.0,
                outer_radius: 1.0
            },
            0.1
        )
        .contains("inner_radius"));
        assert!(msg(
            Shape::PlateWithHole {
                width: 1.0,
                height: 2.0,
                radius: 0.5
            },
            0.1
        )
        .contains("hole"));
    }

    #[test]
    fn hilbert_is_a_bijection() {
        let mut seen = [false; 64];
        for x in 0..8 {
            for y in 0..8 {
                let d = hilbert_index(3, x, y) as usize;
                assert!(!seen[d]);
                seen[d] = true;
            }
        }
        // Consecutive cells are neighbours.
        let mut cells = vec![(0u64, 0u64); 64];
        for x in 0..8 {
            for y in 0..8 {
                cells[hilbert_index(3, x, y) as usize] = (x, y);
            }
        }
        for w in cells.windows(2) {
            assert_eq!(w[0].0.abs_diff(w[1].0) + w[0].1.abs_diff(w[1].1), 1);
        }
    }

    /// `cargo test --release -p fdemtm --lib mesh::generate::tests::timing_1m -- --ignored
    /// --nocapture`
    #[test]
    #[ignore]
    fn timing_1m() {
        let shape = Shape::Rectangle {
            width: 1.0,
            height: 1.0,
        };
        let h = (TRIANGLES_PER_EQUILATERAL / (0.25 * 3f64.sqrt() * 1e6)).sqrt();
        let t0 = std::time::Instant::now();
        let m = generate(&shape, h).unwrap();
        let t1 = t0.elapsed();
        let q = check(&m).unwrap();
        let t2 = t0.elapsed();
        let f = crate::mesh::FdemMesh::from_mesh(&m).unwrap();
        let t3 = t0.elapsed();
        println!(
            "h = {h:.3e}: {} triangles; generate {:.2?}, check {:.2?}, fdem {:.2?}; {q}; {} joints",
            m.n_triangles(),
            t1,
            t2 - t1,
            t3 - t2,
            f.joints.len()
        );
    }
}
