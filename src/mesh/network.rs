//! Pre-existing fracture networks: segments read from a CSV file or drawn in sets (positions
//! by a Poisson process, orientations uniform or von Mises (the 2-D Fisher distribution),
//! lengths by a truncated power law, all seeded), clipped to the mesh's domain, and the
//! network's figures: P21 intensity (length per area) and percolation (whether connected
//! fractures join two opposite sides). The mesh generator makes its edges follow every segment;
//! the joints on them start broken. No case keys here: the case layer validates the numbers.

use super::random::{PowerLaw, Rng};
use super::segments::{Polygons, Segment, UnionFind};
use std::f64::consts::PI;

/// How a set's fractures are oriented (angles in radians, counter-clockwise from +x).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Orientation {
    Uniform,
    /// Von Mises of mean direction `mean` and concentration `kappa`.
    VonMises {
        mean: f64,
        kappa: f64,
    },
}

/// How many fractures a set has.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Count {
    /// Exactly this many.
    Exact(usize),
    /// A Poisson number of mean `density` times the area of the domain's bounding box.
    Density(f64),
}

/// One fracture set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FractureSet {
    pub count: Count,
    pub orientation: Orientation,
    pub length: PowerLaw,
}

impl FractureSet {
    /// The set's fractures before clipping: centres uniform in the box `lo`-`hi`.
    pub fn sample(&self, rng: &mut Rng, lo: [f64; 2], hi: [f64; 2]) -> Vec<Segment> {
        let n = match self.count {
            Count::Exact(n) => n,
            Count::Density(d) => rng.poisson(d * (hi[0] - lo[0]) * (hi[1] - lo[1])),
        };
        (0..n)
            .map(|_| {
                let c = [rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1])];
                let theta = self.angle(rng);
                let l = self.length.sample(rng);
                let (dx, dy) = (0.5 * l * theta.cos(), 0.5 * l * theta.sin());
                Segment::new([c[0] - dx, c[1] - dy], [c[0] + dx, c[1] + dy])
            })
            .collect()
    }

    /// One orientation (rad).
    pub fn angle(&self, rng: &mut Rng) -> f64 {
        match self.orientation {
            Orientation::Uniform => rng.uniform(0.0, PI),
            Orientation::VonMises { mean, kappa } => rng.von_mises(mean, kappa),
        }
    }
}

/// A realised network: its segments (inside the domain) and the set of each (`None`: from the
/// file).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FractureNetwork {
    pub segments: Vec<Segment>,
    pub set: Vec<Option<u32>>,
}

/// Draws the sets (stream `k` of `seed` for set `k`) and clips them to the domain; `tol`: the
/// distance at which a point is on the boundary, `min_length`: shorter pieces are dropped.
pub fn draw(
    sets: &[FractureSet],
    seed: u64,
    domain: &Polygons<'_>,
    tol: f64,
    min_length: f64,
) -> FractureNetwork {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in domain.points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let mut net = FractureNetwork::default();
    for (k, set) in sets.iter().enumerate() {
        let mut rng = Rng::new(seed, k as u64 + 1);
        for s in set.sample(&mut rng, lo, hi) {
            for piece in domain.clip(&s, tol, min_length) {
                net.segments.push(piece);
                net.set.push(Some(k as u32));
            }
        }
    }
    net
}

/// Reads segments `x0,y0,x1,y1` (m), one a line; blank lines, `#` comments and a first line
/// that is not numbers (a header) are skipped. Errors name the line.
pub fn read_csv(text: &str) -> Result<Vec<(usize, Segment)>, String> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let l = line.split('#').next().unwrap_or("").trim();
        if l.is_empty() {
            continue;
        }
        let fields: Vec<&str> = l.split(',').map(str::trim).collect();
        let nums: Result<Vec<f64>, _> = fields.iter().map(|f| f.parse::<f64>()).collect();
        let nums = match nums {
            Ok(n) => n,
            Err(_) if out.is_empty() && i == 0 => continue,
            Err(_) => {
                return Err(format!(
                    "line {}: expected four numbers x0,y0,x1,y1, got '{l}'",
                    i + 1
                ))
            }
        };
        if nums.len() != 4 || nums.iter().any(|x| !x.is_finite()) {
            return Err(format!(
                "line {}: expected four finite numbers x0,y0,x1,y1, got '{l}'",
                i + 1
            ));
        }
        let s = Segment::new([nums[0], nums[1]], [nums[2], nums[3]]);
        if s.length() == 0.0 {
            return Err(format!(
                "line {}: the two ends of the fracture coincide",
                i + 1
            ));
        }
        out.push((i + 1, s));
    }
    Ok(out)
}

/// Moves segment ends on the boundary (within `tol` of a loop edge) onto the nearest loop
/// point within `snap` (so that the boundary needs no edge much shorter than the elements).
pub fn snap_to_boundary(net: &mut FractureNetwork, domain: &Polygons<'_>, tol: f64, snap: f64) {
    for s in &mut net.segments {
        for p in [&mut s.a, &mut s.b] {
            if domain.edge_near(*p, tol).is_none() {
                continue;
            }
            let near = domain
                .points
                .iter()
                .map(|q| (q, (q[0] - p[0]).hypot(q[1] - p[1])))
                .filter(|(_, d)| *d < snap)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((q, _)) = near {
                *p = *q;
            }
        }
    }
    net.segments.retain(|s| s.length() > 0.0);
}

/// P21 and connectivity of a network.
#[derive(Clone, Debug, PartialEq)]
pub struct NetworkStats {
    pub n_segments: usize,
    pub total_length: f64,
    /// Total length over the domain's area (1/m).
    pub p21: f64,
    /// Clusters of connected fractures (crossing or touching).
    pub n_clusters: usize,
    /// For each pair of boundaries asked about, whether one cluster touches both.
    pub percolation: Vec<(String, String, bool)>,
}

/// The figures of `net` in a domain of `area`; `boundary_of(p)`: the boundary a segment end
/// lies on, if any; `pairs`: the boundary pairs whose connection is asked for.
pub fn stats(
    net: &FractureNetwork,
    area: f64,
    boundary_of: &dyn Fn([f64; 2]) -> Option<usize>,
    names: &[&str],
    pairs: &[(usize, usize)],
) -> NetworkStats {
    let n = net.segments.len();
    let nb = names.len();
    // segments 0..n, then one node per boundary
    let mut uf = UnionFind::new(n + nb);
    for i in 0..n {
        for j in i + 1..n {
            if net.segments[i].intersection(&net.segments[j]).is_some() {
                uf.union(i, j);
            }
        }
        for p in [net.segments[i].a, net.segments[i].b] {
            if let Some(b) = boundary_of(p) {
                uf.union(i, n + b);
            }
        }
    }
    let total: f64 = net.segments.iter().map(Segment::length).sum();
    let mut roots: Vec<usize> = (0..n).map(|i| uf.find(i)).collect();
    roots.sort_unstable();
    roots.dedup();
    let percolation = pairs
        .iter()
        .map(|&(a, b)| {
            let joined = n > 0 && uf.find(n + a) == uf.find(n + b);
            (names[a].to_string(), names[b].to_string(), joined)
        })
        .collect();
    NetworkStats {
        n_segments: n,
        total_length: total,
        p21: total / area,
        n_clusters: roots.len(),
        percolation,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_with_header_and_comments() {
        let t = "x0,y0,x1,y1\n# a comment\n0,0,1,1\n\n0.5, 0, 0.5, 1 # trailing\n";
        let s = read_csv(t).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s[1].0, 5);
        assert!(read_csv("0,0,1\n").unwrap_err().contains("line 1"));
        assert!(read_csv("0,0,1,1\n1,1,1,1\n")
            .unwrap_err()
            .contains("line 2: the two ends"));
        assert!(read_csv("0,0,1,1\nfoo\n").unwrap_err().contains("line 2"));
    }

    #[test]
    fn percolation_of_a_crossing_pair() {
        let net = FractureNetwork {
            segments: vec![
                Segment::new([0.0, 0.2], [0.6, 0.8]),
                Segment::new([0.3, 0.9], [1.0, 0.1]),
                Segment::new([0.1, 0.1], [0.2, 0.1]),
            ],
            set: vec![None; 3],
        };
        let on = |p: [f64; 2]| match p[0] {
            0.0 => Some(0),
            1.0 => Some(1),
            _ => None,
        };
        let s = stats(&net, 1.0, &on, &["left", "right"], &[(0, 1)]);
        assert_eq!(s.n_clusters, 2);
        assert!(s.percolation[0].2);
        assert!((s.p21 - (0.72f64.sqrt() + 1.13f64.sqrt() + 0.1)).abs() < 1e-12);
    }
}
