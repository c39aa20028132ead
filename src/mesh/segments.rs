//! Straight segments inside a mesh's domain (pre-cracks, fracture networks, grain boundaries):
//! whether a mesh edge lies on one (`Segment::covers`, and a hashed grid of segments to ask
//! that of every joint in time linear in the joints), segment intersection, clipping to the
//! domain's boundary polygons, and the connectivity of a set of segments (union-find). Pure
//! geometry: no case keys, no MPI.

use std::collections::HashMap;

/// A segment from `a` to `b` (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub a: [f64; 2],
    pub b: [f64; 2],
}

/// Relative tolerance of `covers` (of the segment's length).
pub const COVER_TOLERANCE: f64 = 1e-9;

impl Segment {
    pub fn new(a: [f64; 2], b: [f64; 2]) -> Segment {
        Segment { a, b }
    }

    pub fn length(&self) -> f64 {
        (self.b[0] - self.a[0]).hypot(self.b[1] - self.a[1])
    }

    /// The point at parameter `t` (0 at `a`, 1 at `b`).
    pub fn at(&self, t: f64) -> [f64; 2] {
        [
            self.a[0] + t * (self.b[0] - self.a[0]),
            self.a[1] + t * (self.b[1] - self.a[1]),
        ]
    }

    /// Whether the edge `p`-`q` lies on the segment (both ends within `COVER_TOLERANCE` of its
    /// length off its line and between its ends).
    pub fn covers(&self, p: [f64; 2], q: [f64; 2]) -> bool {
        let (dx, dy) = (self.b[0] - self.a[0], self.b[1] - self.a[1]);
        let l2 = dx * dx + dy * dy;
        if l2.is_nan() || l2 <= 0.0 {
            return false;
        }
        let tol = COVER_TOLERANCE * l2.sqrt();
        [p, q].iter().all(|p| {
            let (px, py) = (p[0] - self.a[0], p[1] - self.a[1]);
            let along = (px * dx + py * dy) / l2;
            let off = (px * dy - py * dx).abs() / l2.sqrt();
            off <= tol && (-COVER_TOLERANCE..=1.0 + COVER_TOLERANCE).contains(&along)
        })
    }

    /// Parameters `(s, t)` on `self` and `other` of their crossing or touching point, if any
    /// (parallel segments: none, even where they overlap).
    pub fn intersection(&self, other: &Segment) -> Option<(f64, f64)> {
        let r = [self.b[0] - self.a[0], self.b[1] - self.a[1]];
        let s = [other.b[0] - other.a[0], other.b[1] - other.a[1]];
        let den = r[0] * s[1] - r[1] * s[0];
        let scale = (r[0].hypot(r[1]) * s[0].hypot(s[1])).max(f64::MIN_POSITIVE);
        if den.abs() <= 1e-14 * scale {
            return None;
        }
        let w = [other.a[0] - self.a[0], other.a[1] - self.a[1]];
        let t = (w[0] * s[1] - w[1] * s[0]) / den;
        let u = (w[0] * r[1] - w[1] * r[0]) / den;
        let e = 1e-12;
        ((-e..=1.0 + e).contains(&t) && (-e..=1.0 + e).contains(&u))
            .then_some((t.clamp(0.0, 1.0), u.clamp(0.0, 1.0)))
    }

    /// Distance from point `p` to the segment.
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        let (dx, dy) = (self.b[0] - self.a[0], self.b[1] - self.a[1]);
        let l2 = dx * dx + dy * dy;
        let t = if l2 > 0.0 {
            (((p[0] - self.a[0]) * dx + (p[1] - self.a[1]) * dy) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let c = self.at(t);
        (p[0] - c[0]).hypot(p[1] - c[1])
    }
}

/// Segments hashed into square cells, to find the segment an edge lies on.
pub struct SegmentIndex {
    segments: Vec<Segment>,
    cell: f64,
    cells: HashMap<(i64, i64), Vec<u32>>,
}

impl SegmentIndex {
    /// Indexes `segments` (cells of about one segment each, at least 1e-6 of their extent).
    pub fn new(segments: Vec<Segment>) -> SegmentIndex {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        let mut total = 0.0;
        for s in &segments {
            for p in [s.a, s.b] {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            total += s.length();
        }
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(f64::MIN_POSITIVE);
        let mean = total / segments.len().max(1) as f64;
        let cell = mean.max(1e-6 * extent).max(f64::MIN_POSITIVE);
        let mut cells: HashMap<(i64, i64), Vec<u32>> = HashMap::new();
        for (k, s) in segments.iter().enumerate() {
            // pieces of at most one cell, each entered in the cells its padded box touches
            let pad = COVER_TOLERANCE * s.length() + 1e-12 * extent;
            let n = ((s.length() / cell).ceil() as usize).max(1);
            for i in 0..n {
                let (p, q) = (s.at(i as f64 / n as f64), s.at((i + 1) as f64 / n as f64));
                let c0 = Self::cell_of(cell, [p[0].min(q[0]) - pad, p[1].min(q[1]) - pad]);
                let c1 = Self::cell_of(cell, [p[0].max(q[0]) + pad, p[1].max(q[1]) + pad]);
                for cx in c0.0..=c1.0 {
                    for cy in c0.1..=c1.1 {
                        let v = cells.entry((cx, cy)).or_default();
                        if v.last() != Some(&(k as u32)) {
                            v.push(k as u32);
                        }
                    }
                }
            }
        }
        SegmentIndex {
            segments,
            cell,
            cells,
        }
    }

    fn cell_of(cell: f64, p: [f64; 2]) -> (i64, i64) {
        ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64)
    }

    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The first segment (by index) that the edge `p`-`q` lies on.
    pub fn covering(&self, p: [f64; 2], q: [f64; 2]) -> Option<usize> {
        self.covering_all(p, q).into_iter().min()
    }

    /// Every segment that the edge `p`-`q` lies on.
    pub fn covering_all(&self, p: [f64; 2], q: [f64; 2]) -> Vec<usize> {
        let m = [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])];
        let Some(list) = self.cells.get(&Self::cell_of(self.cell, m)) else {
            return Vec::new();
        };
        list.iter()
            .map(|&k| k as usize)
            .filter(|&k| self.segments[k].covers(p, q))
            .collect()
    }
}

/// Union-find over `n` items (path halving, union by index).
pub struct UnionFind(Vec<u32>);

impl UnionFind {
    pub fn new(n: usize) -> UnionFind {
        UnionFind((0..n as u32).collect())
    }
    pub fn find(&mut self, mut i: usize) -> usize {
        while self.0[i] as usize != i {
            self.0[i] = self.0[self.0[i] as usize];
            i = self.0[i] as usize;
        }
        i
    }
    pub fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            let (lo, hi) = (ra.min(rb), ra.max(rb));
            self.0[hi] = lo as u32;
        }
    }
}

/// The domain bounded by closed polygons (an outer loop and holes): `points` and the loops'
/// `edges` as index pairs, as the generators build them.
pub struct Polygons<'a> {
    pub points: &'a [[f64; 2]],
    pub edges: &'a [[usize; 2]],
}

impl Polygons<'_> {
    fn edge(&self, e: &[usize; 2]) -> Segment {
        Segment::new(self.points[e[0]], self.points[e[1]])
    }

    /// Whether `p` is inside (even-odd rule over all loops).
    pub fn contains(&self, p: [f64; 2]) -> bool {
        let mut inside = false;
        for e in self.edges {
            let (a, b) = (self.points[e[0]], self.points[e[1]]);
            if (a[1] > p[1]) != (b[1] > p[1]) {
                let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                if p[0] < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// The loop edge within `tol` of `p`, if any (the nearest).
    pub fn edge_near(&self, p: [f64; 2], tol: f64) -> Option<usize> {
        self.edges
            .iter()
            .enumerate()
            .map(|(i, e)| (i, self.edge(e).distance(p)))
            .filter(|&(_, d)| d <= tol)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// The pieces of `s` inside the domain, pieces along the boundary and pieces shorter than
    /// `min_length` dropped; `tol` is the distance at which a point counts as on the boundary.
    pub fn clip(&self, s: &Segment, tol: f64, min_length: f64) -> Vec<Segment> {
        let mut ts = vec![0.0, 1.0];
        for e in self.edges {
            if let Some((t, _)) = s.intersection(&self.edge(e)) {
                ts.push(t);
            }
        }
        ts.sort_by(f64::total_cmp);
        let mut pieces: Vec<(f64, f64)> = Vec::new();
        for w in ts.windows(2) {
            let (t0, t1) = (w[0], w[1]);
            if t1 - t0 <= 0.0 {
                continue;
            }
            let m = s.at(0.5 * (t0 + t1));
            if self.edge_near(m, tol).is_some() || !self.contains(m) {
                continue;
            }
            match pieces.last_mut() {
                Some(last) if last.1 == t0 => last.1 = t1,
                _ => pieces.push((t0, t1)),
            }
        }
        pieces
            .into_iter()
            .map(|(t0, t1)| Segment::new(s.at(t0), s.at(t1)))
            .filter(|p| p.length() >= min_length)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn covers_and_index_find_the_segment_of_an_edge() {
        let segs = vec![
            Segment::new([0.0, 0.0], [1.0, 1.0]),
            Segment::new([0.0, 1.0], [1.0, 0.0]),
            Segment::new([0.2, 0.5], [0.9, 0.5]),
        ];
        let idx = SegmentIndex::new(segs);
        assert_eq!(idx.covering([0.1, 0.1], [0.3, 0.3]), Some(0));
        assert_eq!(idx.covering([0.75, 0.25], [1.0, 0.0]), Some(1));
        assert_eq!(idx.covering([0.3, 0.5], [0.4, 0.5]), Some(2));
        assert_eq!(idx.covering([0.1, 0.5], [0.3, 0.5]), None); // sticks out of segment 2
        assert_eq!(idx.covering([0.1, 0.1], [0.3, 0.31]), None);
    }

    #[test]
    fn clip_to_a_square_with_a_hole() {
        // unit square with a square hole [0.4, 0.6]^2
        let points = [
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.4, 0.4],
            [0.6, 0.4],
            [0.6, 0.6],
            [0.4, 0.6],
        ];
        let edges = [
            [0, 1],
            [1, 2],
            [2, 3],
            [3, 0],
            [4, 5],
            [5, 6],
            [6, 7],
            [7, 4],
        ];
        let d = Polygons {
            points: &points,
            edges: &edges,
        };
        let pieces = d.clip(&Segment::new([-0.5, 0.5], [1.5, 0.5]), 1e-12, 1e-9);
        assert_eq!(pieces.len(), 2);
        let close = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) < 1e-12;
        assert!(close(pieces[0].a, [0.0, 0.5]) && close(pieces[0].b, [0.4, 0.5]));
        assert!(close(pieces[1].a, [0.6, 0.5]) && close(pieces[1].b, [1.0, 0.5]));
        // along the boundary: dropped; fully outside: nothing
        assert!(d
            .clip(&Segment::new([0.2, 0.0], [0.8, 0.0]), 1e-12, 1e-9)
            .is_empty());
        assert!(d
            .clip(&Segment::new([2.0, 2.0], [3.0, 2.0]), 1e-12, 1e-9)
            .is_empty());
    }

    #[test]
    fn union_find_joins_components() {
        let mut u = UnionFind::new(5);
        u.union(3, 4);
        u.union(1, 4);
        assert_eq!(u.find(3), u.find(1));
        assert_ne!(u.find(0), u.find(1));
    }
}
