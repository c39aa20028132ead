//! Broad-phase contact detection: which axis-aligned boxes (one per discrete triangle, already
//! inflated by the caller's buffer) overlap. A hashed cell grid in the spirit of Munjiza's NBS /
//! MR linear search: O(N) time and memory for N boxes of similar size, whatever the spread of
//! the items (fragments that fly far away cost nothing: there is no dense grid over the bounding
//! box of all items, only a hash table of about 2N buckets).
//!
//! This module owns the broad-phase buffers ([`BroadPhase`]), the pair search and the box of a
//! triangle ([`triangle_box`]). It must not do MPI or I/O, and it knows nothing about meshes,
//! subdomains or contact forces: it takes a slice of boxes and returns index pairs.
//!
//! Method (see [`BroadPhase::find_pairs`]):
//! - cell size `c` = the largest box extent (bumped by a few ulps so that it is never below a
//!   box's exact extent; span / sqrt(N) when every box is a point); every box then overlaps at
//!   most 2x2 cells;
//! - each item goes in the cell of its box's minimum corner, `k = floor(xmin / c)` per axis (the
//!   minimum corner is an input value, so the key has no rounding of its own: see below);
//! - the cell coordinates are hashed into `B` buckets (`B` = the next power of two >= 2N, at
//!   least 16) by a locality-keeping hash `(kx + stride * ky) mod B`, and the items are
//!   counting-sorted by bucket, ascending item order in a bucket;
//! - item `i` visits the distinct buckets of the cells `floor((xmin_i - c) / c) ..= floor(xmax_i
//!   / c)` per axis (2x2 or 3x3 cells, all within the 3x3 block around its own cell) and tests
//!   every item `j > i` there; items of other cells that share a bucket fail the box test.
//!
//! Exactness: if boxes `i` and `j` overlap then `xmin_i - c <= xmin_j <= xmax_i` (as real
//! numbers, since `c` is at least `j`'s exact extent), so by the monotonicity of rounding and of
//! `x -> floor(x / c)`, `j`'s key lies in `i`'s window whatever the magnitude of the
//! coordinates: no pair is lost to rounding, even at 1e12 or 1e300. (A centre key with a fixed
//! +-1 neighbourhood can lose a pair when rounding pushes two centres two cells apart.)
//!
//! Cost: linear for boxes of similar size. One box much larger than the others makes the cells
//! large and the search tends to O(N^2) (a single cell size cannot serve both); so does a pile
//! of boxes on one spot, whose output is quadratic anyway. The search walks the items in index
//! order, so items numbered in spatial order (as a mesh usually is) keep the bucket reads in
//! cache; a random numbering is 2-3x slower at 1e6 items (memory-bound), with the same
//! result. The index build and the search run on rayon (chunks of items); the output does not
//! depend on the number of threads.

use rayon::prelude::*;

/// Items per rayon task of the pair search.
const CHUNK: usize = 4096;

/// Reusable broad-phase buffers (allocated once, grown as needed; never a fixed capacity that
/// fails).
#[derive(Debug, Default)]
pub struct BroadPhase {
    /// Bucket of each item.
    bucket: Vec<u32>,
    /// Bucket offsets into `slot` (length `B + 1`).
    start: Vec<u32>,
    /// Items and their boxes in bucket order (ascending items within a bucket): bucket `b`
    /// is `slot[start[b]..start[b + 1]]`.
    slot: Vec<Slot>,
    /// Per-task output of the parallel search.
    chunks: Vec<ChunkBuf>,
    /// Number of hash buckets of the last search (0 after an empty one).
    nbuckets: usize,
}

/// What a pass over boxes learns: the first bad item (non-finite or inverted box), the
/// largest extent and the bounds.
#[derive(Clone, Copy, Debug)]
struct Scan {
    bad: Option<usize>,
    wmax: f64,
    lo: [f64; 2],
    hi: [f64; 2],
}

impl Default for Scan {
    fn default() -> Self {
        Self {
            bad: None,
            wmax: 0.0,
            lo: [f64::MAX; 2],
            hi: [-f64::MAX; 2],
        }
    }
}

impl Scan {
    /// The scan of `boxes`, the items `first..`.
    fn of(first: usize, boxes: &[[f64; 4]]) -> Self {
        let mut s = Self::default();
        for (i, b) in boxes.iter().enumerate() {
            // finite and not inverted (NaN fails the comparisons)
            let good = b.iter().all(|v| v.is_finite()) && b[0] <= b[2] && b[1] <= b[3];
            if !good {
                s.bad = Some(first + i);
                return s;
            }
            s.wmax = s.wmax.max(b[2] - b[0]).max(b[3] - b[1]);
            s.lo = [s.lo[0].min(b[0]), s.lo[1].min(b[1])];
            s.hi = [s.hi[0].max(b[2]), s.hi[1].max(b[3])];
        }
        s
    }

    fn merge(a: Self, b: Self) -> Self {
        Self {
            bad: match (a.bad, b.bad) {
                (Some(x), Some(y)) => Some(x.min(y)),
                (x, y) => x.or(y),
            },
            wmax: a.wmax.max(b.wmax),
            lo: [a.lo[0].min(b.lo[0]), a.lo[1].min(b.lo[1])],
            hi: [a.hi[0].max(b.hi[0]), a.hi[1].max(b.hi[1])],
        }
    }
}

/// An item and a copy of its box, stored in bucket order.
#[derive(Clone, Copy, Debug, Default)]
struct Slot {
    b: [f64; 4],
    id: u32,
}

/// One rayon task's output and scratch.
#[derive(Debug, Default)]
struct ChunkBuf {
    pairs: Vec<[u32; 2]>,
    visit: Vec<u32>,
    tested: u64,
}

/// Statistics of the last search.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BroadStats {
    /// Number of boxes.
    pub items: usize,
    /// Number of distinct occupied cells (not buckets).
    pub cells: usize,
    /// Cell size used (0 for an empty input).
    pub cell_size: f64,
    /// Number of box-overlap tests done.
    pub tested: u64,
    /// Number of pairs found (the output length).
    pub pairs: usize,
}

/// The read-only index one search shares between its tasks.
struct Index<'a> {
    boxes: &'a [[f64; 4]],
    /// Cell size and its inverse.
    c: f64,
    r: f64,
    /// Smallest and largest key per axis over all items (windows are clipped to them).
    kmin: [i64; 2],
    kmax: [i64; 2],
    hash: CellHash,
    start: &'a [u32],
    slot: &'a [Slot],
}

/// Closed-interval overlap of two boxes (touching counts).
#[inline(always)]
fn overlap(a: &[f64; 4], b: &[f64; 4]) -> bool {
    a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3]
}

/// Cell coordinate of `v` for the inverse cell size `r`: monotone non-decreasing in `v`
/// (the float-to-int cast saturates, which keeps it monotone).
#[inline(always)]
fn cell(v: f64, r: f64) -> i64 {
    (v * r).floor() as i64
}

/// The cell hash `(kx + stride * ky) mod B`: a rank-1 lattice that wraps the plane onto the
/// table. Cells next to each other along x land in consecutive buckets, so a window row reads
/// one stretch of memory; `stride` ~ B / golden ratio keeps any two cells that share a bucket
/// about sqrt(B) cells apart or more (no short vector in the lattice of collisions), so a
/// compact cloud of N items meets few collisions in B >= 2N buckets.
#[derive(Clone, Copy, Debug)]
struct CellHash {
    mask: u64,
    stride: u64,
}

impl CellHash {
    fn new(buckets: usize) -> Self {
        let stride = ((buckets as f64 * 0.618_033_988_749_894_9) as u64) | 1;
        Self {
            mask: buckets as u64 - 1,
            stride,
        }
    }

    #[inline(always)]
    fn bucket(self, k: [i64; 2]) -> u32 {
        ((k[0] as u64).wrapping_add((k[1] as u64).wrapping_mul(self.stride)) & self.mask) as u32
    }
}

impl Index<'_> {
    /// Pairs `(i, j)`, `j > i`, of the items `range`, in ascending `(i, j)`, appended to
    /// `pairs`; returns the number of box tests.
    fn search(
        &self,
        range: std::ops::Range<usize>,
        pairs: &mut Vec<[u32; 2]>,
        visit: &mut Vec<u32>,
    ) -> u64 {
        let mut tested = 0u64;
        for i in range {
            let bx = &self.boxes[i];
            // window of cells that may hold the minimum corner of an overlapping box
            let lo = [
                cell((bx[0] - self.c).max(-f64::MAX), self.r).max(self.kmin[0]),
                cell((bx[1] - self.c).max(-f64::MAX), self.r).max(self.kmin[1]),
            ];
            let hi = [
                cell(bx[2], self.r).min(self.kmax[0]),
                cell(bx[3], self.r).min(self.kmax[1]),
            ];
            // the distinct buckets of the window, sorted: runs of consecutive buckets are one
            // stretch of `slot` (a window row is such a run unless it wraps the table)
            visit.clear();
            for ky in lo[1]..=hi[1] {
                for kx in lo[0]..=hi[0] {
                    visit.push(self.hash.bucket([kx, ky]));
                }
            }
            visit.sort_unstable();
            visit.dedup();
            let seg = pairs.len();
            let iu = i as u32;
            let mut q = 0;
            while q < visit.len() {
                let first = visit[q] as usize;
                let mut last = first;
                q += 1;
                while q < visit.len() && visit[q] as usize == last + 1 {
                    last += 1;
                    q += 1;
                }
                let run = &self.slot[self.start[first] as usize..self.start[last + 1] as usize];
                for e in run {
                    if e.id > iu {
                        tested += 1;
                        if overlap(bx, &e.b) {
                            pairs.push([iu, e.id]);
                        }
                    }
                }
            }
            if pairs.len() - seg > 1 {
                pairs[seg..].sort_unstable_by_key(|p| p[1]);
            }
        }
        tested
    }
}

impl BroadPhase {
    /// Empty buffers; the first search allocates them.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of hash buckets of the last search (`<= 4N + 16`; 0 after an empty input).
    pub fn buckets(&self) -> usize {
        self.nbuckets
    }

    /// Clears `out` and fills it with the overlapping pairs `[i, j]`, `i < j` (closed boxes:
    /// touching counts), each once, sorted by (i, j). Items with a non-finite coordinate, or an
    /// inverted box (`xmin > xmax` or `ymin > ymax`), are an error naming the item index (the
    /// lowest bad one), with `out` left empty; an empty input gives no pairs.
    pub fn find_pairs(
        &mut self,
        boxes: &[[f64; 4]],
        out: &mut Vec<[u32; 2]>,
    ) -> Result<BroadStats, String> {
        self.find_pairs_chunked(boxes, out, CHUNK)
    }

    /// [`Self::find_pairs`] with `chunk` items per rayon task (the output does not depend on it).
    fn find_pairs_chunked(
        &mut self,
        boxes: &[[f64; 4]],
        out: &mut Vec<[u32; 2]>,
        chunk: usize,
    ) -> Result<BroadStats, String> {
        out.clear();
        let n = boxes.len();
        if n == 0 {
            self.nbuckets = 0;
            return Ok(BroadStats::default());
        }
        if n > u32::MAX as usize {
            return Err(format!(
                "broad phase: {n} items exceed the u32 item index range"
            ));
        }

        // validate; largest extent and spread
        let scanned = if n <= chunk {
            Scan::of(0, boxes)
        } else {
            boxes
                .par_chunks(chunk)
                .enumerate()
                .map(|(t, bs)| Scan::of(t * chunk, bs))
                .reduce(Scan::default, Scan::merge)
        };
        if let Some(i) = scanned.bad {
            let b = boxes[i];
            return Err(if b.iter().all(|v| v.is_finite()) {
                format!("broad phase: item {i} has an inverted box {b:?} (min > max)")
            } else {
                format!("broad phase: item {i} has a non-finite box coordinate {b:?}")
            });
        }
        let Scan { wmax, lo, hi, .. } = scanned;

        // cell size: never below a box's exact extent (the rounded extent is bumped by 4 eps,
        // more than its rounding error); infinite when an extent overflows (one cell then)
        let c = if wmax > 0.0 {
            wmax * (1.0 + 4.0 * f64::EPSILON)
        } else {
            // all boxes are points: any cell size is exact; spread them over ~N cells
            let span = (hi[0] - lo[0]).max(hi[1] - lo[1]);
            let c = span / (n as f64).sqrt().ceil();
            if c.is_finite() && c > 0.0 {
                c
            } else {
                1.0
            }
        };
        let r = if c.is_finite() { 1.0 / c } else { 0.0 };

        // table of B buckets
        let nb = (2 * n).next_power_of_two().max(16);
        let hash = CellHash::new(nb);
        self.nbuckets = nb;

        // buckets, and the key range
        self.bucket.clear();
        self.bucket.resize(n, 0);
        let keyer = |bs: &[[f64; 4]], hs: &mut [u32]| {
            let (mut kmin, mut kmax) = ([i64::MAX; 2], [i64::MIN; 2]);
            for (b, h) in bs.iter().zip(hs) {
                let k = [cell(b[0], r), cell(b[1], r)];
                *h = hash.bucket(k);
                kmin = [kmin[0].min(k[0]), kmin[1].min(k[1])];
                kmax = [kmax[0].max(k[0]), kmax[1].max(k[1])];
            }
            (kmin, kmax)
        };
        let (kmin, kmax) = if n <= chunk {
            keyer(boxes, &mut self.bucket)
        } else {
            boxes
                .par_chunks(chunk)
                .zip(self.bucket.par_chunks_mut(chunk))
                .map(|(bs, hs)| keyer(bs, hs))
                .reduce(
                    || ([i64::MAX; 2], [i64::MIN; 2]),
                    |a, b| {
                        (
                            [a.0[0].min(b.0[0]), a.0[1].min(b.0[1])],
                            [a.1[0].max(b.1[0]), a.1[1].max(b.1[1])],
                        )
                    },
                )
        };

        // counting sort by bucket: counts, inclusive prefix sums, fill from the back (so each
        // bucket ends up in ascending item order and start[b] is its first slot)
        self.start.clear();
        self.start.resize(nb + 1, 0);
        for &b in &self.bucket {
            self.start[b as usize] += 1;
        }
        let mut acc = 0u32;
        for s in self.start.iter_mut() {
            acc += *s;
            *s = acc;
        }
        self.slot.clear();
        self.slot.resize(n, Slot::default());
        for i in (0..n).rev() {
            let b = self.bucket[i] as usize;
            self.start[b] -= 1;
            let k = self.start[b] as usize;
            self.slot[k] = Slot {
                b: boxes[i],
                id: i as u32,
            };
        }

        // distinct occupied cells: an item counts when no later item of its bucket shares its
        // cell (buckets are short; a crowded cell finds its match at the next slot)
        let key_of = |b: &[f64; 4]| [cell(b[0], r), cell(b[1], r)];
        let cells_in = |buckets: std::ops::Range<usize>| {
            let mut cells = 0usize;
            for b in buckets {
                let slot = &self.slot[self.start[b] as usize..self.start[b + 1] as usize];
                for (m, e) in slot.iter().enumerate() {
                    let k = key_of(&e.b);
                    if !slot[m + 1..].iter().any(|other| key_of(&other.b) == k) {
                        cells += 1;
                    }
                }
            }
            cells
        };
        let cells = if n <= chunk {
            cells_in(0..nb)
        } else {
            let per = 2 * chunk;
            (0..nb.div_ceil(per))
                .into_par_iter()
                .map(|t| cells_in(t * per..((t + 1) * per).min(nb)))
                .sum()
        };

        // pair search, item by item in ascending order
        let index = Index {
            boxes,
            c,
            r,
            kmin,
            kmax,
            hash,
            start: &self.start,
            slot: &self.slot,
        };
        let tested = if n <= chunk {
            if self.chunks.is_empty() {
                self.chunks.push(ChunkBuf::default());
            }
            index.search(0..n, out, &mut self.chunks[0].visit)
        } else {
            let ntask = n.div_ceil(chunk);
            if self.chunks.len() < ntask {
                self.chunks.resize_with(ntask, ChunkBuf::default);
            }
            self.chunks[..ntask]
                .par_iter_mut()
                .enumerate()
                .for_each(|(t, buf)| {
                    buf.pairs.clear();
                    let range = t * chunk..((t + 1) * chunk).min(n);
                    buf.tested = index.search(range, &mut buf.pairs, &mut buf.visit);
                });
            let total: usize = self.chunks[..ntask].iter().map(|b| b.pairs.len()).sum();
            out.reserve(total);
            for buf in &self.chunks[..ntask] {
                out.extend_from_slice(&buf.pairs);
            }
            self.chunks[..ntask].iter().map(|b| b.tested).sum()
        };

        Ok(BroadStats {
            items: n,
            cells,
            cell_size: c,
            tested,
            pairs: out.len(),
        })
    }
}

/// The axis-aligned box `[xmin, ymin, xmax, ymax]` of a triangle's three nodes, inflated by
/// `margin` on every side (`margin >= 0`; a negative one can invert the box). A NaN node
/// coordinate gives an all-NaN box, which [`BroadPhase::find_pairs`] rejects.
pub fn triangle_box(x: [f64; 3], y: [f64; 3], margin: f64) -> [f64; 4] {
    if x.iter().chain(&y).any(|v| v.is_nan()) || margin.is_nan() {
        return [f64::NAN; 4];
    }
    [
        x[0].min(x[1]).min(x[2]) - margin,
        y[0].min(y[1]).min(y[2]) - margin,
        x[0].max(x[1]).max(x[2]) + margin,
        y[0].max(y[1]).max(y[2]) + margin,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// splitmix64: a deterministic generator, no crates.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform in [a, b).
        fn uniform(&mut self, a: f64, b: f64) -> f64 {
            a + (b - a) * ((self.next() >> 11) as f64 / (1u64 << 53) as f64)
        }
    }

    /// `n` boxes of side in [smin, smax] with their minimum corner uniform in [0, side)^2.
    fn random_boxes(n: usize, side: f64, smin: f64, smax: f64, seed: u64) -> Vec<[f64; 4]> {
        let mut rng = Rng(seed);
        (0..n)
            .map(|_| {
                let (x, y) = (rng.uniform(0.0, side), rng.uniform(0.0, side));
                let (w, h) = (rng.uniform(smin, smax), rng.uniform(smin, smax));
                [x, y, x + w, y + h]
            })
            .collect()
    }

    /// The O(N^2) reference.
    fn brute_force(boxes: &[[f64; 4]]) -> Vec<[u32; 2]> {
        let mut out = Vec::new();
        for i in 0..boxes.len() {
            for j in i + 1..boxes.len() {
                let (a, b) = (&boxes[i], &boxes[j]);
                let apart = a[2] < b[0] || b[2] < a[0] || a[3] < b[1] || b[3] < a[1];
                if !apart {
                    out.push([i as u32, j as u32]);
                }
            }
        }
        out
    }

    /// An independent O(N log N + pairs) reference: sweep along x, then sort.
    fn sweep(boxes: &[[f64; 4]]) -> Vec<[u32; 2]> {
        let mut order: Vec<usize> = (0..boxes.len()).collect();
        order.sort_by(|&a, &b| boxes[a][0].total_cmp(&boxes[b][0]));
        let mut out = Vec::new();
        for (p, &i) in order.iter().enumerate() {
            for &j in &order[p + 1..] {
                if boxes[j][0] > boxes[i][2] {
                    break;
                }
                if overlap(&boxes[i], &boxes[j]) {
                    out.push([i.min(j) as u32, i.max(j) as u32]);
                }
            }
        }
        out.sort_unstable();
        out
    }

    fn pairs_of(boxes: &[[f64; 4]]) -> (Vec<[u32; 2]>, BroadStats, usize) {
        let mut bp = BroadPhase::new();
        let mut out = vec![[7, 7]]; // must be cleared
        let stats = bp.find_pairs(boxes, &mut out).unwrap();
        (out, stats, bp.buckets())
    }

    #[test]
    fn random_boxes_match_brute_force() {
        for seed in [1, 2, 3] {
            let boxes = random_boxes(2000, 60.0, 0.5, 1.0, seed);
            let (out, stats, buckets) = pairs_of(&boxes);
            let expect = brute_force(&boxes);
            assert!(
                expect.len() > 1000,
                "too few pairs to be a test: {}",
                expect.len()
            );
            assert_eq!(out, expect);
            assert_eq!(stats.items, 2000);
            assert_eq!(stats.pairs, expect.len());
            assert_eq!(buckets, 4096);
            let wmax = boxes
                .iter()
                .map(|b| (b[2] - b[0]).max(b[3] - b[1]))
                .fold(0.0, f64::max);
            assert!(stats.cell_size >= wmax && stats.cell_size <= wmax * (1.0 + 1e-14));
            // ~0.55 boxes per unit area, cells ~1: most cells hold one or two items
            assert!(stats.cells > 1000 && stats.cells <= 2000, "{stats:?}");
            // linear work: a few tests per item, far from the 2e6 of brute force
            assert!(stats.tested < 10 * 2000, "{stats:?}");
            assert!(stats.tested >= stats.pairs as u64);
        }
    }

    #[test]
    fn chunked_parallel_search_equals_serial() {
        let boxes = random_boxes(3000, 50.0, 0.2, 1.0, 11);
        let mut bp = BroadPhase::new();
        let (mut serial, mut par) = (Vec::new(), Vec::new());
        let s = bp
            .find_pairs_chunked(&boxes, &mut serial, usize::MAX)
            .unwrap();
        for chunk in [1, 7, 100, 2999] {
            let p = bp.find_pairs_chunked(&boxes, &mut par, chunk).unwrap();
            assert_eq!(par, serial, "chunk {chunk}");
            assert_eq!(p, s, "chunk {chunk}");
        }
        assert_eq!(serial, brute_force(&boxes));
    }

    #[test]
    fn far_outliers_match_brute_force_and_stay_linear() {
        let mut boxes = random_boxes(2000, 60.0, 0.5, 1.0, 5);
        // a fragment cloud 1e12 away, overlapping among itself
        let cloud = random_boxes(40, 6.0, 0.5, 1.0, 6);
        for b in &cloud {
            boxes.push([b[0] + 1e12, b[1] - 1e12, b[2] + 1e12, b[3] - 1e12]);
        }
        // lone far boxes and huge coordinates (two identical point boxes at 1e300 are a pair;
        // so are two boxes touching at 1e18, where the ulp is 128)
        boxes.push([-1e12, 1e12, -1e12 + 0.75, 1e12 + 0.75]);
        boxes.push([1e300, 1e300, 1e300, 1e300]);
        boxes.push([-1e300, 5.0, -1e300, 5.5]);
        boxes.push([1e300, 1e300, 1e300, 1e300]);
        boxes.push([1e18, 3.0, 1e18, 3.5]);
        boxes.push([1e18, 3.5, 1e18, 4.0]);
        boxes.push([f64::MAX, -f64::MAX, f64::MAX, -f64::MAX]);
        boxes.push([30.0, 30.0, 30.5, 30.5]);
        let n = boxes.len();
        let (out, stats, buckets) = pairs_of(&boxes);
        let expect = brute_force(&boxes);
        assert_eq!(out, expect);
        // the far cloud and the huge-coordinate pairs are found
        assert!(out.iter().filter(|p| p[0] >= 2000 && p[0] < 2040).count() > 10);
        assert!(out.contains(&[2041, 2043]));
        assert!(out.contains(&[2044, 2045]));
        // O(N) buckets and buffers, O(N) work: the spread does not matter
        assert!(buckets <= 4 * n + 16, "{buckets} buckets for {n} items");
        let mut bp = BroadPhase::new();
        let mut o = Vec::new();
        bp.find_pairs(&boxes, &mut o).unwrap();
        assert_eq!(bp.start.len(), bp.buckets() + 1);
        assert_eq!((bp.bucket.len(), bp.slot.len()), (n, n));
        assert!(stats.tested < 10 * n as u64, "{stats:?}");
        assert!(stats.cells > 1000, "{stats:?}");
    }

    #[test]
    fn boxes_on_cell_boundaries_at_large_offsets_match_brute_force() {
        // corners on a half-unit lattice, sides 0.5 or 1 (the cell size): many boxes touch
        // exactly, and many corners sit on cell boundaries; shifted far from the origin where
        // rounding is coarse
        for offset in [0.0, 2f64.powi(30), 1e9 + 0.25, -3.0e12] {
            let mut rng = Rng(99);
            let boxes: Vec<[f64; 4]> = (0..1500)
                .map(|_| {
                    let x = offset + 0.5 * (rng.next() % 80) as f64;
                    let y = -offset + 0.5 * (rng.next() % 80) as f64;
                    let w = 0.5 * (1 + rng.next() % 2) as f64;
                    let h = 0.5 * (1 + rng.next() % 2) as f64;
                    [x, y, x + w, y + h]
                })
                .collect();
            let (out, stats, _) = pairs_of(&boxes);
            assert_eq!(out, brute_force(&boxes), "offset {offset}");
            assert!(stats.cells <= 40 * 40 + 81, "{stats:?}");
        }
    }

    #[test]
    fn touching_boxes_are_pairs() {
        let boxes = [
            [0.0, 0.0, 1.0, 1.0],
            [1.0, 0.2, 2.0, 0.8], // shares an edge with 0
            [2.0, 0.8, 3.0, 1.8], // touches 1 at the corner (2, 0.8)
            [f64::from_bits(3f64.to_bits() + 1), 0.0, 4.0, 1.0], // one ulp right of 2
            [0.0, 1.0, 1.0, 2.0], // on top of 0
        ];
        let (out, stats, _) = pairs_of(&boxes);
        assert_eq!(out, vec![[0, 1], [0, 4], [1, 2]]);
        assert_eq!(stats.pairs, 3);
        assert_eq!(stats.items, 5);
    }

    #[test]
    fn empty_and_single_give_no_pairs() {
        let mut bp = BroadPhase::new();
        let mut out = vec![[1, 2]];
        let s = bp.find_pairs(&[], &mut out).unwrap();
        assert!(out.is_empty());
        assert_eq!(s, BroadStats::default());
        assert_eq!(bp.buckets(), 0);
        out.push([1, 2]);
        let s = bp.find_pairs(&[[0.0, 0.0, 1.0, 1.0]], &mut out).unwrap();
        assert!(out.is_empty());
        assert_eq!((s.items, s.cells, s.pairs, s.tested), (1, 1, 0, 0));
        assert_eq!(s.cell_size, 1.0 + 4.0 * f64::EPSILON);
        assert_eq!(bp.buckets(), 16);
    }

    #[test]
    fn bad_boxes_are_errors_naming_the_item() {
        let mut boxes = random_boxes(20, 5.0, 0.5, 1.0, 3);
        let mut bp = BroadPhase::new();
        let mut out = Vec::new();
        for (item, slot, v) in [
            (3, 0, f64::NAN),
            (7, 2, f64::INFINITY),
            (19, 3, f64::NEG_INFINITY),
            (0, 1, f64::NAN),
        ] {
            let keep = boxes[item][slot];
            boxes[item][slot] = v;
            let e = bp.find_pairs(&boxes, &mut out).unwrap_err();
            assert!(e.contains(&format!("item {item} ")), "{e}");
            assert!(e.contains("non-finite"), "{e}");
            assert!(out.is_empty());
            boxes[item][slot] = keep;
        }
        boxes[12] = [1.0, 0.0, 0.5, 1.0];
        let e = bp.find_pairs(&boxes, &mut out).unwrap_err();
        assert!(e.contains("item 12 ") && e.contains("inverted"), "{e}");
        // several bad items, scanned in parallel chunks: the lowest is named
        boxes[15][1] = f64::NAN;
        boxes[5][3] = -10.0;
        for chunk in [1, 4, 100] {
            let e = bp.find_pairs_chunked(&boxes, &mut out, chunk).unwrap_err();
            assert!(e.contains("item 5 ") && e.contains("inverted"), "{e}");
        }
    }

    #[test]
    fn unit_grid_has_eight_neighbours() {
        let m = 100usize;
        let mut boxes = Vec::new();
        for iy in 0..m {
            for ix in 0..m {
                let (x, y) = (ix as f64, iy as f64);
                boxes.push([x - 0.1, y - 0.1, x + 1.1, y + 1.1]);
            }
        }
        let (out, stats, _) = pairs_of(&boxes);
        // horizontal + vertical + two diagonals
        let expect = 2 * (m - 1) * m + 2 * (m - 1) * (m - 1);
        assert_eq!(out.len(), 39402);
        assert_eq!(out.len(), expect);
        assert_eq!(stats.pairs, expect);
        let mut degree = vec![0usize; m * m];
        for p in &out {
            degree[p[0] as usize] += 1;
            degree[p[1] as usize] += 1;
        }
        for iy in 0..m {
            for ix in 0..m {
                let edge = (ix == 0 || ix == m - 1) as usize + (iy == 0 || iy == m - 1) as usize;
                let want = [8, 5, 3][edge];
                assert_eq!(degree[iy * m + ix], want, "box ({ix}, {iy})");
            }
        }
        assert_eq!(out, sweep(&boxes));
        // cells of 1.2: minimum corners -0.1..98.9 fall in cells -1..=82 per axis
        assert_eq!(stats.cells, 84 * 84);
    }

    #[test]
    fn point_boxes_pair_only_when_equal() {
        let mut rng = Rng(8);
        let mut boxes: Vec<[f64; 4]> = (0..500)
            .map(|_| {
                let (x, y) = (rng.uniform(-1e-3, 1e-3), rng.uniform(-1e-3, 1e-3));
                [x, y, x, y]
            })
            .collect();
        boxes.push(boxes[17]);
        boxes.push(boxes[400]);
        let (out, stats, _) = pairs_of(&boxes);
        assert_eq!(out, vec![[17, 500], [400, 501]]);
        assert!(stats.cell_size > 0.0 && stats.cell_size < 1e-3, "{stats:?}");
        assert!(stats.tested < 20 * 502, "{stats:?}");
    }

    #[test]
    fn one_huge_box_is_exact() {
        let mut boxes = random_boxes(300, 20.0, 0.1, 0.3, 4);
        boxes.insert(150, [-1.0, -1.0, 10.0, 30.0]);
        boxes.push([-f64::MAX, 0.0, f64::MAX, 1.0]); // its extent overflows: one cell
        let (out, stats, _) = pairs_of(&boxes);
        assert_eq!(out, brute_force(&boxes));
        assert_eq!(stats.cell_size, f64::INFINITY);
        assert_eq!(stats.cells, 1);
        boxes.pop();
        let (out, _, _) = pairs_of(&boxes);
        assert_eq!(out, brute_force(&boxes));
    }

    #[test]
    fn buffers_are_reusable() {
        let big = random_boxes(6000, 60.0, 0.2, 1.0, 21);
        let small = random_boxes(50, 5.0, 0.2, 1.0, 22);
        let mut bp = BroadPhase::new();
        let mut out = Vec::new();
        for boxes in [&big, &small, &big, &small] {
            let s = bp.find_pairs(boxes, &mut out).unwrap();
            let (fresh, fs, fb) = pairs_of(boxes);
            assert_eq!(out, fresh);
            assert_eq!(s, fs);
            assert_eq!(bp.buckets(), fb);
        }
    }

    #[test]
    fn large_run_matches_sweep() {
        let n = 200_000;
        let side = (n as f64 / 0.55).sqrt();
        let boxes = random_boxes(n, side, 0.5, 1.0, 31);
        let (out, stats, buckets) = pairs_of(&boxes);
        assert_eq!(out, sweep(&boxes));
        assert!(out.len() > n / 2, "{stats:?}");
        assert_eq!(buckets, 1 << 19);
        assert!(stats.tested < 10 * n as u64, "{stats:?}");
    }

    #[test]
    fn triangle_box_inflates_the_node_bounds() {
        let b = triangle_box([1.0, -2.0, 0.5], [3.0, 4.0, -1.0], 0.25);
        assert_eq!(b, [-2.25, -1.25, 1.25, 4.25]);
        assert_eq!(triangle_box([0.0; 3], [0.0; 3], 0.0), [0.0, 0.0, 0.0, 0.0]);
        let nan = triangle_box([0.0, f64::NAN, 1.0], [0.0; 3], 0.1);
        assert!(nan.iter().all(|v| v.is_nan()));
        let e = BroadPhase::new()
            .find_pairs(&[[0.0, 0.0, 1.0, 1.0], nan], &mut Vec::new())
            .unwrap_err();
        assert!(e.contains("item 1 "), "{e}");
    }

    /// Timings: `cargo test --release --lib contact::broad -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn timing_1e5_1e6() {
        for n in [100_000usize, 1_000_000] {
            let side = (n as f64 / 0.55).sqrt();
            let random = random_boxes(n, side, 0.5, 1.0, 41);
            // the same boxes numbered in spatial order (strips of 8 rows, like a mesh)
            let mut spatial = random.clone();
            spatial.sort_by(|a, b| {
                ((a[1] / 8.0).floor(), a[0])
                    .partial_cmp(&((b[1] / 8.0).floor(), b[0]))
                    .unwrap()
            });
            for (order, boxes) in [("random", &random), ("spatial", &spatial)] {
                let mut bp = BroadPhase::new();
                let mut out = Vec::new();
                let t = std::time::Instant::now();
                let s = bp.find_pairs(boxes, &mut out).unwrap();
                let cold = t.elapsed();
                let mut warm = f64::INFINITY;
                for _ in 0..3 {
                    let t = std::time::Instant::now();
                    let s2 = bp.find_pairs(boxes, &mut out).unwrap();
                    warm = warm.min(t.elapsed().as_secs_f64());
                    assert_eq!(s, s2);
                }
                println!(
                    "broad phase n={n} {order} order: cold {:.1} ms, warm (best of 3) {:.1} ms, \
                     threads {}, {s:?}",
                    cold.as_secs_f64() * 1e3,
                    warm * 1e3,
                    rayon::current_num_threads()
                );
                assert_eq!(out, sweep(boxes));
            }
        }
    }
}
