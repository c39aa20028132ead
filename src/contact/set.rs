//! The contact set of a subdomain: which owned triangles take part in contact search
//! (participants: those with a free boundary edge or a broken joint), the contact ghosts
//! (other ranks' participants within reach), the candidate pairs with their friction history,
//! and one contact force evaluation per mechanical step.
//!
//! Phases (LAMMPS's Verlet-list pattern, communication through `comm` only):
//! - **borders** (`rebuild`, collective, only when a participant node has moved more than
//!   half the buffer since the last rebuild, or joints broke): every rank publishes the box of
//!   its participants and a coarse tile map of where they are; each rank sends the
//!   participants that reach another rank's occupied tiles; the
//!   broad phase finds candidate pairs among owned participants and contact ghosts; a pair is
//!   kept by the rank that owns its lower-gid triangle (found once, owned once); the owner
//!   tells the other triangle's rank which contributions it will send. The messages are the
//!   typed records of `crate::comm::messages` (`Offender`, `RankMap`, `ContactGhost`,
//!   `ReverseKey`), sent through `Comm::all_gather` and `Comm::all_to_all_v`.
//! - **forward** (every step): positions and velocities of contact ghosts from their owners.
//! - **narrow phase** (every step): the pair kernel, parallel over pairs, each pair writing its
//!   own slots.
//! - **reverse** (every step): contributions for triangles owned elsewhere go to their owners.
//!
//! Reproducibility: a pair is evaluated with its lower-gid triangle first, from forwarded
//! (identical) inputs; an owned triangle sums its contact contributions in ascending partner
//! gid. Candidate sets may differ between rank counts only by pairs that do not touch, which
//! contribute zero and carry no history, so forces do not depend on the partition.

use super::broad::{triangle_box, BroadPhase};
use super::narrow::{pair_response, ContactLaw, ContactTriangle};
use crate::comm::messages::{ContactGhost, Offender, RankMap, ReverseKey, TILES};
use crate::comm::{Comm, Halo, Neighbour};
use rayon::prelude::*;
use std::time::Instant;

/// The tile index ranges `[i0, i1], [j0, j1]` of the `TILES x TILES` grid over `rank_box` that
/// box `b` overlaps (clamped to the grid).
fn tile_range(rank_box: &[f64], b: &[f64; 4]) -> ([usize; 2], [usize; 2]) {
    let axis = |lo: f64, hi: f64, b0: f64, b1: f64| -> [usize; 2] {
        let w = (hi - lo) / TILES as f64;
        let idx = |v: f64| -> usize {
            if w.is_nan() || w <= 0.0 {
                return 0;
            }
            let k = ((v - lo) / w).floor();
            if k.is_nan() || k < 0.0 {
                0
            } else {
                (k as usize).min(TILES - 1)
            }
        };
        [idx(b0), idx(b1)]
    };
    (
        axis(rank_box[0], rank_box[2], b[0], b[2]),
        axis(rank_box[1], rank_box[3], b[1], b[3]),
    )
}

/// Masses and sizes of owned triangles and contact ghosts (shareable between threads).
struct Bodies<'a> {
    n_tri: usize,
    mass: &'a [f64],
    size: &'a [f64],
    ghost_mass: &'a [f64],
    ghost_size: &'a [f64],
    first_ghost: usize,
}

impl Bodies<'_> {
    /// Local triangle `t` (owned below `n_tri`, else a contact ghost) as the pair kernel sees
    /// it, at positions `xy` and velocities `v` (None: at rest).
    fn triangle(&self, t: u32, xy: [&[f64]; 2], v: Option<[&[f64]; 2]>) -> ContactTriangle {
        let t = t as usize;
        let i = 3 * t;
        let (mass, size) = if t < self.n_tri {
            (self.mass[t], self.size[t])
        } else {
            let g = t - self.first_ghost;
            (self.ghost_mass[g], self.ghost_size[g])
        };
        let three = |a: &[f64]| [a[i], a[i + 1], a[i + 2]];
        ContactTriangle {
            x: three(xy[0]),
            y: three(xy[1]),
            vx: v.map_or([0.0; 3], |v| three(v[0])),
            vy: v.map_or([0.0; 3], |v| three(v[1])),
            mass,
            size,
        }
    }
}

/// Contact settings of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactSettings {
    pub law: ContactLaw,
    /// Candidate buffer (m): pairs whose boxes come within it are candidates; candidates are
    /// rebuilt when a participant node has moved half of it.
    pub buffer: f64,
    /// Initial domain box `[xmin, ymin, xmax, ymax]` and how many domain sizes outside it a
    /// fragment may go before the run stops.
    pub domain: [f64; 4],
    pub max_extent: f64,
    /// Friction sticks elastically in a Newton equilibrium (else it is held at its history).
    pub stick_in_equilibrium: bool,
}

/// Counters and timers of the contact phases.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactStats {
    pub rebuilds: u64,
    /// Local sizes after the last rebuild.
    pub participants: usize,
    pub ghosts: usize,
    pub pairs: usize,
    /// Pairs touching at the last evaluation (local).
    pub touching: usize,
    /// Wall time (s): rebuilds (borders + broad phase), forward/reverse, pair forces.
    pub detection: f64,
    pub exchange: f64,
    pub forces: f64,
    /// Box tests of the broad phase, summed over rebuilds.
    pub box_tests: u64,
}

/// What the contact set needs to know of the mechanical problem.
pub struct MechanicsView<'a> {
    /// Owned triangles.
    pub n_tri: usize,
    /// Global ids of owned triangles (ascending) and of the joint ghosts after them.
    pub tri_gid: &'a [u64],
    /// Mass and element size of owned triangles.
    pub mass: &'a [f64],
    pub size: &'a [f64],
    pub tri_edge_joint: &'a [[u32; 3]],
    pub joint_tri: &'a [[u32; 2]],
    pub broken: &'a [bool],
    /// Initial node coordinates of owned triangles (3 per triangle).
    pub x0: &'a [f64],
    pub y0: &'a [f64],
}

impl MechanicsView<'_> {
    /// Per corner of owned triangle `t`: its initial position and whether every joint of the
    /// triangle at that corner is intact (the corner is still bound to its neighbours there).
    fn corners(&self, t: usize) -> [([f64; 2], bool); 3] {
        let j = self.tri_edge_joint[t];
        let intact = |e: usize| j[e] == u32::MAX || !self.broken[j[e] as usize];
        std::array::from_fn(|c| {
            (
                [self.x0[3 * t + c], self.y0[3 * t + c]],
                intact(c) && intact((c + 2) % 3),
            )
        })
    }
}

/// Node state arrays of the mechanical problem (owned, joint ghosts, then contact ghosts;
/// 3 entries per triangle). Contact ghosts are appended after `base` entries.
pub struct NodeState<'a> {
    pub x: &'a mut Vec<f64>,
    pub y: &'a mut Vec<f64>,
    pub vx: &'a mut Vec<f64>,
    pub vy: &'a mut Vec<f64>,
    pub base: usize,
}

/// Read-only view of the contact contributions to owned triangles.
pub struct ContactSources<'a> {
    ptr: &'a [u32],
    src: &'a [u32],
    contrib: &'a [f64],
    recv: &'a [f64],
    n_slots: usize,
}

impl ContactSources<'_> {
    /// Sum of the contact forces on the three nodes of owned triangle `t`, its sources added
    /// in ascending partner gid: `[fx0, fy0, fx1, fy1, fx2, fy2]`.
    pub fn triangle_forces(&self, t: usize) -> [f64; 6] {
        let mut f = [0.0; 6];
        for &s in &self.src[self.ptr[t] as usize..self.ptr[t + 1] as usize] {
            let s = s as usize;
            let c = if s < self.n_slots {
                &self.contrib[6 * s..6 * s + 6]
            } else {
                &self.recv[6 * (s - self.n_slots)..6 * (s - self.n_slots) + 6]
            };
            for q in 0..6 {
                f[q] += c[q];
            }
        }
        f
    }
}

/// The contact set of a subdomain.
pub struct ContactSet {
    pub settings: ContactSettings,
    /// Owned participant triangles, ascending.
    pub participants: Vec<u32>,
    /// Participants must be recomputed and candidates rebuilt (start, joints broke).
    dirty: bool,
    /// Participant node positions at the last rebuild.
    ref_xy: Vec<[f64; 2]>,
    /// Contact ghosts: global id, owner rank, mass, size; local triangle `first_ghost + k`.
    pub ghost_gid: Vec<u64>,
    ghost_rank: Vec<u32>,
    ghost_mass: Vec<f64>,
    ghost_size: Vec<f64>,
    /// Initial corner positions and bound flags of contact ghosts (as `MechanicsView::corners`).
    ghost_corners: Vec<[([f64; 2], bool); 3]>,
    first_ghost: usize,
    /// Candidate pairs: local triangles (lower gid first), their gids, friction history.
    pub pairs: Vec<[u32; 2]>,
    pub pair_gid: Vec<[u64; 2]>,
    pub history: Vec<[f64; 2]>,
    /// Quasi-static friction (the Newton equilibrium): the evaluation takes the nodes'
    /// velocity fields as their displacements since the last converged equilibrium and a unit
    /// step, so a pair's friction is its committed `history` plus the elastic stick of the
    /// slip since then, capped at Coulomb (a return mapping); it writes `trial` and leaves
    /// `history` alone until [`ContactSet::commit_friction`]. No contact damping.
    quasi_static: bool,
    trial: Vec<[f64; 2]>,
    pub touching: Vec<bool>,
    /// Per pair the forces on the nodes of its two triangles: 12 values (slot `2p`: a's
    /// three nodes, slot `2p + 1`: b's).
    contrib: Vec<f64>,
    /// Per owned triangle its contribution sources in ascending partner gid (CSR): `s < 2
    /// pairs` is a local slot, otherwise receive entry `s - 2 pairs`.
    pub src_ptr: Vec<u32>,
    pub src: Vec<u32>,
    recv: Vec<f64>,
    halo: Halo,
    broad: BroadPhase,
    boxes: Vec<[f64; 4]>,
    found: Vec<[u32; 2]>,
    /// Set when a fragment left the allowed region (the run must stop).
    pub failure: Option<String>,
    pub stats: ContactStats,
}

impl ContactSet {
    pub fn new(settings: ContactSettings, n_tri: usize) -> ContactSet {
        ContactSet {
            settings,
            participants: Vec::new(),
            dirty: true,
            ref_xy: Vec::new(),
            ghost_gid: Vec::new(),
            ghost_rank: Vec::new(),
            ghost_mass: Vec::new(),
            ghost_size: Vec::new(),
            ghost_corners: Vec::new(),
            first_ghost: 0,
            pairs: Vec::new(),
            pair_gid: Vec::new(),
            history: Vec::new(),
            quasi_static: false,
            trial: Vec::new(),
            touching: Vec::new(),
            contrib: Vec::new(),
            src_ptr: vec![0; n_tri + 1],
            src: Vec::new(),
            recv: Vec::new(),
            halo: Halo::new(Vec::new()),
            broad: BroadPhase::new(),
            boxes: Vec::new(),
            found: Vec::new(),
            failure: None,
            stats: ContactStats::default(),
        }
    }

    /// Marks the participants and candidates out of date (joints broke).
    pub fn invalidate(&mut self) {
        self.dirty = true;
    }

    /// Switches quasi-static friction on or off (see the `quasi_static` field; on only where
    /// the settings let friction stick in an equilibrium); switching drops any uncommitted
    /// trial.
    pub fn set_quasi_static(&mut self, on: bool) {
        self.quasi_static = on && self.settings.stick_in_equilibrium;
        self.trial.clear();
    }

    /// Whether the evaluation is quasi-static (velocities are displacements since the last
    /// converged equilibrium).
    pub fn is_quasi_static(&self) -> bool {
        self.quasi_static
    }

    /// Forward phase of node fields onto the contact ghosts (collective): entries of owned
    /// nodes to the ghost slots of the last evaluation's halo, as the positions go.
    pub fn forward_node_fields(&mut self, comm: &Comm, fields: &mut [&mut [f64]]) {
        self.halo.forward_fields(comm, fields);
    }

    /// Makes the friction of the last quasi-static evaluation the pairs' history (a converged
    /// load level: the slip since the last one becomes history). A no-op outside the
    /// quasi-static mode or before its first evaluation.
    pub fn commit_friction(&mut self) {
        if self.quasi_static && self.trial.len() == self.history.len() {
            self.history.copy_from_slice(&self.trial);
        }
    }

    /// The law and friction step of an evaluation: quasi-static without damping at a unit
    /// step (its velocities are displacements), dynamic as given.
    fn law_and_step(&self, dt: f64) -> (ContactLaw, f64) {
        let mut law = self.settings.law;
        if self.quasi_static {
            law.damping_ratio = 0.0;
            (law, 1.0)
        } else {
            (law, dt)
        }
    }

    /// The pairs that carry friction history, as rows `[gid a, gid b, h0, h1]` (for a
    /// checkpoint; each pair is held by one rank, the owner of its lower-gid triangle).
    pub fn history_rows(&self) -> Vec<f64> {
        self.pair_gid
            .iter()
            .zip(&self.history)
            .filter(|(_, h)| h[0] != 0.0 || h[1] != 0.0)
            .flat_map(|(g, h)| [g[0] as f64, g[1] as f64, h[0], h[1]])
            .collect()
    }

    /// Restores friction history from checkpoint rows (`[gid a, gid b, h0, h1]`, those of
    /// the pairs this rank holds) and forces a rebuild at the next evaluation, which carries
    /// the history onto the rebuilt candidate pairs.
    pub fn restore_history(&mut self, rows: &[f64]) {
        let mut v: Vec<([u64; 2], [f64; 2])> = rows
            .chunks_exact(4)
            .map(|r| ([r[0] as u64, r[1] as u64], [r[2], r[3]]))
            .collect();
        v.sort_by_key(|p| p.0);
        self.pair_gid = v.iter().map(|p| p.0).collect();
        self.history = v.iter().map(|p| p.1).collect();
        self.pairs.clear();
        self.touching.clear();
        self.dirty = true;
    }

    /// The contributions of the last evaluation, for assembly (shareable across threads).
    pub fn sources(&self) -> ContactSources<'_> {
        ContactSources {
            ptr: &self.src_ptr,
            src: &self.src,
            contrib: &self.contrib,
            recv: &self.recv,
            n_slots: 2 * self.pairs.len(),
        }
    }

    /// Evaluates every candidate pair at the current state (collective: may rebuild, and
    /// always runs the forward and reverse phases). `dt`: the step of the friction
    /// increment. Afterwards owned triangles find their contributions through `src`.
    pub fn evaluate(&mut self, comm: &Comm, m: &MechanicsView, s: NodeState, dt: f64) {
        // rebuild when a node moved half the buffer, or joints broke (one global max)
        let t0 = Instant::now();
        let moved = if self.dirty {
            f64::INFINITY
        } else {
            // squared distances, parallel over participants (maxima are exact in any order)
            let (x, y, rxy) = (&*s.x, &*s.y, &self.ref_xy);
            let d2 = self
                .participants
                .par_iter()
                .enumerate()
                .with_min_len(4096)
                .map(|(k, &t)| {
                    let mut d = 0.0f64;
                    for c in 0..3 {
                        let i = 3 * t as usize + c;
                        let r = rxy[3 * k + c];
                        let (dx, dy) = (x[i] - r[0], y[i] - r[1]);
                        let q = dx * dx + dy * dy;
                        // a NaN position forces a rebuild (which reports it)
                        d = if q.is_nan() { f64::INFINITY } else { d.max(q) };
                    }
                    d
                })
                .reduce(|| 0.0, f64::max);
            d2.sqrt()
        };
        let rebuild = comm.max(moved) > 0.5 * self.settings.buffer;
        self.stats.detection += t0.elapsed().as_secs_f64();
        let NodeState { x, y, vx, vy, base } = s;
        if rebuild {
            let t = Instant::now();
            self.rebuild(comm, m, x, y, vx, vy, base);
            self.stats.detection += t.elapsed().as_secs_f64();
        } else {
            let t = Instant::now();
            self.halo.forward_fields(comm, &mut [x, y, vx, vy]);
            self.stats.exchange += t.elapsed().as_secs_f64();
        }
        // narrow phase: each pair writes its own slots and history
        let t1 = Instant::now();
        let n = m.n_tri;
        let (law, dt) = self.law_and_step(dt);
        let (x, y, vx, vy) = (&*x, &*y, &*vx, &*vy);
        let bodies = Bodies {
            n_tri: n,
            mass: m.mass,
            size: m.size,
            ghost_mass: &self.ghost_mass,
            ghost_size: &self.ghost_size,
            first_ghost: self.first_ghost,
        };
        let tri = |t: u32| bodies.triangle(t, [x, y], Some([vx, vy]));
        self.contrib.resize(12 * self.pairs.len(), 0.0);
        // dynamic: the history moves on; quasi-static: the trial does, from the history
        if self.quasi_static {
            self.trial.clear();
            self.trial.extend_from_slice(&self.history);
        }
        let written = if self.quasi_static {
            &mut self.trial
        } else {
            &mut self.history
        };
        self.contrib
            .par_chunks_mut(12)
            .zip(written.par_iter_mut())
            .zip(self.touching.par_iter_mut())
            .zip(self.pairs.par_iter())
            .with_min_len(256)
            .for_each(|(((c, h), touch), &[a, b])| {
                let r = pair_response(&law, &tri(a), &tri(b), *h, dt);
                for (k, f) in r.force.iter().enumerate() {
                    c[2 * k] = f[0];
                    c[2 * k + 1] = f[1];
                }
                *h = r.tangential;
                *touch = r.touching;
            });
        self.stats.touching = self.touching.iter().filter(|&&t| t).count();
        self.stats.forces += t1.elapsed().as_secs_f64();
        let t2 = Instant::now();
        self.halo.reverse(comm, &self.contrib, &mut self.recv, 6);
        self.stats.exchange += t2.elapsed().as_secs_f64();
    }

    /// Per owned triangle (`n_tri` of them), its candidate partners at the last rebuild:
    /// `[among this rank's triangles, among other ranks']`, counting the pairs other ranks hold
    /// (their sources). The couplings a tangent's rows of the triangle can get from contact:
    /// what the Newton system preallocates.
    pub fn partner_counts(&self, n_tri: usize) -> Vec<[u32; 2]> {
        let slots = 2 * self.pairs.len();
        (0..n_tri)
            .map(|t| {
                let mut c = [0u32; 2];
                let sources = match self.src_ptr.get(t + 1) {
                    Some(&end) => &self.src[self.src_ptr[t] as usize..end as usize],
                    None => &[],
                };
                for &s in sources {
                    let s = s as usize;
                    let local = s < slots && (self.pairs[s / 2][1 - s % 2] as usize) < n_tri;
                    c[usize::from(!local)] += 1;
                }
                c
            })
            .collect()
    }

    /// The stiffness `-df/dx` of every pair that touched at the last evaluation (quasi-static:
    /// of every candidate pair with a nonzero difference, so pairs at zero gap too), by central
    /// differences of the pair kernel at positions `x`, `y`, not symmetrised (the Newton
    /// equilibrium's contact tangent): 12 x 12, rows and columns a's nodes then b's, x and y
    /// interleaved. Quasi-static (the Newton path), the velocities `v` are the displacements
    /// since the last converged equilibrium and move with the positions, so the tangent holds
    /// the elastic stick and, at the Coulomb cap, the slip's dependence on the normal force;
    /// otherwise velocities are zero and friction is held. Parallel over the pairs.
    /// `n_tri`, `mass`, `size`: the owned triangles (as in `MechanicsView`). Each block comes
    /// with its pair's index in `pairs`; the pairs left out have a zero tangent.
    #[allow(clippy::too_many_arguments)]
    pub fn pair_tangents(
        &self,
        n_tri: usize,
        mass: &[f64],
        size: &[f64],
        x: &[f64],
        y: &[f64],
        v: [&[f64]; 2],
    ) -> Vec<(usize, [f64; 144])> {
        let (law, dt) = self.law_and_step(0.0);
        let quasi_static = self.quasi_static;
        let bodies = Bodies {
            n_tri,
            mass,
            size,
            ghost_mass: &self.ghost_mass,
            ghost_size: &self.ghost_size,
            first_ghost: self.first_ghost,
        };
        let tri = |t: u32| bodies.triangle(t, [x, y], quasi_static.then_some(v));
        let (pairs, touching, history) = (&self.pairs, &self.touching, &self.history);
        // quasi-static, every candidate: a pair at zero gap (the faces of a fracture or of a fresh crack)
        // touches at one side of the difference and gets half its stiffness, so a body held
        // only by such contacts is not a free rigid body to the linear step
        (0..pairs.len())
            .into_par_iter()
            .filter(|&k| quasi_static || touching[k])
            .filter_map(|k| {
                let [a, b] = pairs[k];
                let (ta, tb) = (tri(a), tri(b));
                let eps = 1e-8 * ta.size.min(tb.size);
                let mut kb = [0.0; 144];
                for col in 0..12 {
                    let f = |s: f64| {
                        let (mut pa, mut pb) = (ta, tb);
                        let t = if col < 6 { &mut pa } else { &mut pb };
                        let c = (col % 6) / 2;
                        if col % 2 == 0 {
                            t.x[c] += s;
                            t.vx[c] += if quasi_static { s } else { 0.0 };
                        } else {
                            t.y[c] += s;
                            t.vy[c] += if quasi_static { s } else { 0.0 };
                        }
                        pair_response(&law, &pa, &pb, history[k], dt).force
                    };
                    let (fp, fm) = (f(eps), f(-eps));
                    for row in 0..12 {
                        let (q, r) = (row / 2, row % 2);
                        kb[12 * row + col] = -(fp[q][r] - fm[q][r]) / (2.0 * eps);
                    }
                }
                kb.iter().any(|&v| v != 0.0).then_some((k, kb))
            })
            .collect()
    }

    /// The total contact force on pair `p`'s first (lower-gid) triangle at the last
    /// evaluation; its partner gets minus this.
    pub fn pair_force(&self, p: usize) -> [f64; 2] {
        let c = &self.contrib[12 * p..12 * p + 6];
        [c[0] + c[2] + c[4], c[1] + c[3] + c[5]]
    }

    /// The deepest interpenetration (m) among this rank's touching pairs at positions `x`,
    /// `y` (the node arrays the set was evaluated on): `pair_penetration` of each.
    pub fn max_penetration(&self, x: &[f64], y: &[f64]) -> f64 {
        self.pairs
            .iter()
            .zip(&self.touching)
            .filter(|(_, &t)| t)
            .map(|(&pair, _)| pair_penetration(pair, x, y))
            .fold(0.0f64, f64::max)
    }

    /// Borders phase and broad phase (collective).
    #[allow(clippy::too_many_arguments)]
    fn rebuild(
        &mut self,
        comm: &Comm,
        m: &MechanicsView,
        x: &mut Vec<f64>,
        y: &mut Vec<f64>,
        vx: &mut Vec<f64>,
        vy: &mut Vec<f64>,
        base: usize,
    ) {
        let n = m.n_tri;
        let me = comm.rank();
        let nr = comm.size();
        self.stats.rebuilds += 1;
        if self.dirty {
            self.participants = (0..n as u32)
                .filter(|&t| {
                    m.tri_edge_joint[t as usize]
                        .iter()
                        .any(|&j| j == u32::MAX || m.broken[j as usize])
                })
                .collect();
            self.dirty = false;
        }
        // fragments flying off, or positions gone bad: the run stops (every rank knows why)
        let set = &self.settings;
        let d = set.domain;
        let reach = set.max_extent * (d[2] - d[0]).max(d[3] - d[1]);
        let allowed = [d[0] - reach, d[1] - reach, d[2] + reach, d[3] + reach];
        let mut offender: Vec<Offender> = Vec::new();
        for &t in &self.participants {
            let i = 3 * t as usize;
            let (cx, cy) = (
                (x[i] + x[i + 1] + x[i + 2]) / 3.0,
                (y[i] + y[i + 1] + y[i + 2]) / 3.0,
            );
            let inside =
                cx >= allowed[0] && cx <= allowed[2] && cy >= allowed[1] && cy <= allowed[3];
            if !inside {
                offender = vec![Offender {
                    gid: m.tri_gid[t as usize],
                    x: cx,
                    y: cy,
                }];
                break;
            }
        }
        let all = comm.all_gather(&offender);
        if let Some(o) = all.first() {
            self.failure = Some(if o.x.is_finite() && o.y.is_finite() {
                format!(
                    "triangle {} reached ({:.4e}, {:.4e}) m, more than contact.max_extent = {} \
                     domain sizes outside the initial domain [{:.4e}, {:.4e}] x [{:.4e}, \
                     {:.4e}] m: fragments are flying apart beyond what the scene models (check \
                     the loads, the time step and the contact penalty; raise \
                     contact.max_extent if this is intended)",
                    o.gid, o.x, o.y, set.max_extent, d[0], d[2], d[1], d[3]
                )
            } else {
                format!(
                    "the position of triangle {} is no longer finite: the mechanics diverged \
                     (time step above the stable limit, or a contact penalty too stiff for it)",
                    o.gid
                )
            });
            self.pairs.clear();
            self.pair_gid.clear();
            self.history.clear();
            self.touching.clear();
            self.src_ptr.iter_mut().for_each(|p| *p = 0);
            self.src.clear();
            self.halo = Halo::new(Vec::new());
            return;
        }

        // boxes of owned participants, and the rank's box
        let margin = 0.5 * set.buffer;
        let np = self.participants.len();
        self.boxes.clear();
        let mut rank_box = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for &t in &self.participants {
            let i = 3 * t as usize;
            let b = triangle_box(
                [x[i], x[i + 1], x[i + 2]],
                [y[i], y[i + 1], y[i + 2]],
                margin,
            );
            for k in 0..2 {
                rank_box[k] = rank_box[k].min(b[k]);
                rank_box[k + 2] = rank_box[k + 2].max(b[k + 2]);
            }
            self.boxes.push(b);
        }
        // every rank publishes its box and which tiles of a TILES x TILES grid over it its
        // participants' boxes touch, so that only participants near another rank's own go
        // there (a band along the cut, not the whole overlap of the two boxes)
        let mut map = RankMap {
            bbox: rank_box,
            ..RankMap::default()
        };
        for b in &self.boxes {
            let ([i0, i1], [j0, j1]) = tile_range(&rank_box, b);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    map.tiles[j * TILES + i] = true;
                }
            }
        }
        let maps = comm.all_gather(std::slice::from_ref(&map));
        let overlaps = |a: &[f64; 4], b: &[f64; 4]| {
            a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3]
        };
        // a box reaches rank r if it overlaps a tile r's participants touch: for a pair of
        // overlapping boxes a common point lies in one tile of both ranges (the tile index
        // is monotone in the coordinate), so no pair is missed
        let reaches = |b: &[f64; 4], m: &RankMap| {
            if !overlaps(b, &m.bbox) {
                return false;
            }
            let ([i0, i1], [j0, j1]) = tile_range(&m.bbox, b);
            (j0..=j1).any(|j| (i0..=i1).any(|i| m.tiles[j * TILES + i]))
        };
        // borders: participants reaching another rank's participants go there as contact
        // ghosts
        let mut sends: Vec<Vec<ContactGhost>> = vec![Vec::new(); nr];
        let mut send_tris: Vec<Vec<u32>> = vec![Vec::new(); nr];
        for r in 0..nr {
            if r == me || !overlaps(&maps[r].bbox, &rank_box) {
                continue;
            }
            for (k, &t) in self.participants.iter().enumerate() {
                if reaches(&self.boxes[k], &maps[r]) {
                    let i = 3 * t as usize;
                    let nodes = |v: &[f64]| [v[i], v[i + 1], v[i + 2]];
                    let corners = m.corners(t as usize);
                    sends[r].push(ContactGhost {
                        gid: m.tri_gid[t as usize],
                        mass: m.mass[t as usize],
                        size: m.size[t as usize],
                        x: nodes(x),
                        y: nodes(y),
                        vx: nodes(vx),
                        vy: nodes(vy),
                        corner: corners.map(|c| c.0),
                        bonded: corners.map(|c| c.1),
                        spare: [0; 5],
                    });
                    send_tris[r].push(t);
                }
            }
        }
        let received = comm.all_to_all_v(&sends);
        self.ghost_gid.clear();
        self.ghost_rank.clear();
        self.ghost_mass.clear();
        self.ghost_size.clear();
        self.ghost_corners.clear();
        self.first_ghost = base / 3;
        for v in [&mut *x, &mut *y, &mut *vx, &mut *vy] {
            v.truncate(base);
        }
        let mut recv_tris: Vec<Vec<u32>> = vec![Vec::new(); nr];
        for (r, msg) in received.iter().enumerate() {
            if r == me {
                continue;
            }
            for g in msg {
                recv_tris[r].push((self.first_ghost + self.ghost_gid.len()) as u32);
                self.ghost_gid.push(g.gid);
                self.ghost_rank.push(r as u32);
                self.ghost_mass.push(g.mass);
                self.ghost_size.push(g.size);
                x.extend_from_slice(&g.x);
                y.extend_from_slice(&g.y);
                vx.extend_from_slice(&g.vx);
                vy.extend_from_slice(&g.vy);
                self.ghost_corners
                    .push(std::array::from_fn(|c| (g.corner[c], g.bonded[c])));
            }
        }
        for k in 0..self.ghost_gid.len() {
            let i = 3 * (self.first_ghost + k);
            self.boxes.push(triangle_box(
                [x[i], x[i + 1], x[i + 2]],
                [y[i], y[i + 1], y[i + 2]],
                margin,
            ));
        }
        // broad phase over owned participants (items < np) and contact ghosts
        let local_of_item = |i: u32| -> u32 {
            if (i as usize) < np {
                self.participants[i as usize]
            } else {
                (self.first_ghost + i as usize - np) as u32
            }
        };
        let gid_of_item = |i: u32| -> u64 {
            if (i as usize) < np {
                m.tri_gid[self.participants[i as usize] as usize]
            } else {
                self.ghost_gid[i as usize - np]
            }
        };
        match self.broad.find_pairs(&self.boxes, &mut self.found) {
            Ok(st) => self.stats.box_tests += st.tested,
            Err(e) => {
                self.failure = Some(format!("contact detection failed: {e}"));
                self.found.clear();
            }
        }
        // bonded pairs do not contact: neighbours across an intact joint, and triangles that
        // share a vertex where all their joints are intact (a chain of intact joints around
        // the vertex binds them; once one of them has a broken joint there they may meet)
        let corners_of = |t: u32| -> [([f64; 2], bool); 3] {
            if (t as usize) < n {
                m.corners(t as usize)
            } else {
                self.ghost_corners[t as usize - self.first_ghost]
            }
        };
        let bonded = |a: u32, b: u32, gb: u64| -> bool {
            let across_joint = m.tri_edge_joint[a as usize].iter().any(|&j| {
                if j == u32::MAX || m.broken[j as usize] {
                    return false;
                }
                let jt = m.joint_tri[j as usize];
                let other = if jt[0] == a { jt[1] } else { jt[0] };
                m.tri_gid[other as usize] == gb
            });
            let (ca, cb) = (corners_of(a), corners_of(b));
            across_joint
                || ca
                    .iter()
                    .any(|&(pa, ba)| ba && cb.iter().any(|&(pb, bb)| bb && pa == pb))
        };
        let mut new_pairs: Vec<([u64; 2], [u32; 2])> = Vec::with_capacity(self.found.len());
        for &[i, j] in &self.found {
            let (gi, gj) = (gid_of_item(i), gid_of_item(j));
            let (lo, hi) = if gi < gj { (i, j) } else { (j, i) };
            if (lo as usize) >= np {
                continue; // the lower-gid triangle is not ours: its owner keeps the pair
            }
            let (a, b) = (local_of_item(lo), local_of_item(hi));
            let (ga, gb) = (gid_of_item(lo), gid_of_item(hi));
            if ga == gb || bonded(a, b, gb) {
                continue;
            }
            new_pairs.push(([ga, gb], [a, b]));
        }
        new_pairs.sort_unstable_by_key(|p| p.0);
        // carry the friction history of pairs that stay candidates
        let mut history = Vec::with_capacity(new_pairs.len());
        let mut k = 0;
        for (g, _) in &new_pairs {
            while k < self.pair_gid.len() && self.pair_gid[k] < *g {
                k += 1;
            }
            if k < self.pair_gid.len() && self.pair_gid[k] == *g {
                history.push(self.history[k]);
            } else {
                history.push([0.0; 2]);
            }
        }
        self.history = history;
        self.pair_gid = new_pairs.iter().map(|p| p.0).collect();
        self.pairs = new_pairs.iter().map(|p| p.1).collect();
        self.touching = vec![false; self.pairs.len()];
        // reverse lists: contributions to contact ghosts go to their owners, in ascending
        // (ghost gid, partner gid); the owners learn the list now
        let npairs = self.pairs.len();
        let mut rev: Vec<Vec<(u64, u64, u32)>> = vec![Vec::new(); nr];
        for (p, &[_, b]) in self.pairs.iter().enumerate() {
            if (b as usize) >= self.first_ghost {
                let k = b as usize - self.first_ghost;
                let g = self.pair_gid[p];
                rev[self.ghost_rank[k] as usize].push((g[1], g[0], (2 * p + 1) as u32));
            }
        }
        let mut keys: Vec<Vec<ReverseKey>> = vec![Vec::new(); nr];
        for (r, list) in rev.iter_mut().enumerate() {
            list.sort_unstable();
            keys[r] = list
                .iter()
                .map(|e| ReverseKey {
                    owned_gid: e.0,
                    partner_gid: e.1,
                })
                .collect();
        }
        let incoming = comm.all_to_all_v(&keys);
        // neighbours: ranks we exchange contact ghosts with (symmetric by construction)
        let mut neighbours = Vec::new();
        let mut offset = 0u32;
        let mut entries: Vec<(u32, u64, u32)> = Vec::new(); // (owned tri, partner gid, source)
        for r in 0..nr {
            if r == me || (send_tris[r].is_empty() && recv_tris[r].is_empty()) {
                continue;
            }
            let inc = &incoming[r];
            for (q, e) in inc.iter().enumerate() {
                let t = m.tri_gid[..n]
                    .binary_search(&e.owned_gid)
                    .expect("reverse contact entry for a triangle this rank owns")
                    as u32;
                entries.push((t, e.partner_gid, (2 * npairs) as u32 + offset + q as u32));
            }
            let len = inc.len() as u32;
            let expand = |ts: &[u32]| -> Vec<u32> {
                ts.iter()
                    .flat_map(|&t| [3 * t, 3 * t + 1, 3 * t + 2])
                    .collect()
            };
            neighbours.push(Neighbour {
                rank: r as u32,
                forward_send: expand(&send_tris[r]),
                forward_recv: expand(&recv_tris[r]),
                reverse_send: rev[r].iter().map(|e| e.2).collect(),
                reverse_recv_offset: offset,
                reverse_recv_len: len,
            });
            offset += len;
        }
        self.recv = vec![0.0; 6 * offset as usize];
        self.halo = Halo::new(neighbours);
        // sources of owned triangles, ascending partner gid
        for (p, &[a, b]) in self.pairs.iter().enumerate() {
            let g = self.pair_gid[p];
            entries.push((a, g[1], (2 * p) as u32));
            if (b as usize) < n {
                entries.push((b, g[0], (2 * p + 1) as u32));
            }
        }
        entries.sort_unstable_by_key(|e| (e.0, e.1));
        self.src_ptr.clear();
        self.src_ptr.resize(n + 1, 0);
        for e in &entries {
            self.src_ptr[e.0 as usize + 1] += 1;
        }
        for t in 0..n {
            self.src_ptr[t + 1] += self.src_ptr[t];
        }
        self.src = entries.iter().map(|e| e.2).collect();
        // reference positions for the buffer test
        self.ref_xy.clear();
        for &t in &self.participants {
            for c in 0..3 {
                let i = 3 * t as usize + c;
                self.ref_xy.push([x[i], y[i]]);
            }
        }
        self.stats.participants = np;
        self.stats.ghosts = self.ghost_gid.len();
        self.stats.pairs = npairs;
    }
}

/// The deepest interpenetration (m) of triangles `a` and `b` at positions `x`, `y`: for every
/// vertex of one inside the other, its distance to the other's nearest edge (0 where none is
/// inside).
pub fn pair_penetration([a, b]: [u32; 2], x: &[f64], y: &[f64]) -> f64 {
    let mut worst = 0.0f64;
    for (p, q) in [(a, b), (b, a)] {
        let (p, q) = (3 * p as usize, 3 * q as usize);
        for v in p..p + 3 {
            // distance inside q: the smallest signed distance to q's edges
            let mut depth = f64::INFINITY;
            for e in 0..3 {
                let (i, j) = (q + e, q + (e + 1) % 3);
                let (dx, dy) = (x[j] - x[i], y[j] - y[i]);
                let len = dx.hypot(dy);
                if len <= 0.0 {
                    depth = f64::NEG_INFINITY;
                    break;
                }
                // inward normal of a counter-clockwise edge: (-dy, dx) / len
                depth = depth.min((-(x[v] - x[i]) * dy + (y[v] - y[i]) * dx) / len);
            }
            worst = worst.max(depth);
        }
    }
    worst
}
