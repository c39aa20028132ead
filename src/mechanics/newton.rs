//! Quasi-static equilibrium by Newton-Krylov with algebraic multigrid: the implicit path of
//! `mechanics.equilibrium = "newton"`, beside the damped explicit relaxation.
//!
//! One equilibrium (after a heat step) moves the load (the triangles' temperature rise, the
//! prescribed displacements) from the last equilibrium's to the new one, in one load step or,
//! where that fails, in sub-steps. At every load level the joint damage settles in *passes*:
//! in a pass the damage is frozen (`joint_response_frozen`: an undamaged joint on its
//! hardening parabola, a damaged one on the secant through its softening curve, the shear
//! strength held at the pass's compression), so the pass problem is positive and
//! has an equilibrium; Newton solves it; then the damage is updated once from the converged
//! positions (growth, breakage, crack events, as the explicit path does at every step). Passes
//! repeat until none breaks a joint nor grows a damage by more than `damage_tolerance` (a
//! staggered fixed point, monotonic because damage never decreases; with
//! `NewtonSettings::damage_acceleration` the next pass's damage is Anderson-mixed from the last
//! passes, `damage_mixing`); a last solve then makes
//! the state an equilibrium with the damage it reports. A crack cascade (unstable growth: the
//! passes keep breaking joints at a constant load) goes on from where its passes are, in up
//! to `CASCADE_ROUNDS` rounds of `max_passes`. A pass inside a cascade (a further round, or
//! past `INEXACT_AFTER` passes) that stagnates (Newton giving up after `STALL_ITERATIONS`
//! without progress, on the frozen law's kinks at the peaks ahead of the cracks) within
//! `INEXACT_PASS` of equilibrium has its damage updated all the same (the cascade's last
//! solve must meet the tolerance). Any other pass that finds no equilibrium is retried at a
//! fraction of the load step (load sub-steps). A pass that fails at 1/1024 of
//! the load step, or a cascade that does not settle, mean no quasi-static path from here:
//! `converged = false`, and the caller carries the cascade on by the damped explicit
//! relaxation, handing back to Newton once no damage grows.
//!
//! The tangent is the central difference of the same kernels the residual uses
//! (`cst_response`, `joint_response_frozen`, the contact pair kernel through
//! `ContactSet::pair_tangents`), element by element and not symmetrised (the co-rotated joints
//! and the potential contact are not gradients of an energy: their symmetric part made Newton
//! stagnate in crack cascades, measured in BENCHMARKS.md): no second copy of the
//! physics. A contact pair whose partner triangle is another rank's adds both triangles' rows
//! (the partner's PETSc rows forwarded by the contact halo) where friction sticks, only its
//! own rows where friction is held (`contact.equilibrium_friction`); friction is quasi-static (`MechanicalProblem::begin_static_friction`): each pair's
//! history plus the elastic stick of its slip since the last converged load level, capped at
//! Coulomb, committed when a level converges, its tangent by the same central difference
//! (the stick stiffness, and at the cap the slip force's dependence on the normal force). Each linear step is a
//! direct factorisation (MUMPS) or GMRES + GAMG (`crate::solve`; `NewtonSettings::direct`,
//! chosen by `mechanics.linear_solver`); where GMRES misses its tolerance the rest of the
//! equilibrium is solved by MUMPS. The pattern is preallocated with the triangles, the joints
//! and every contact candidate pair (`ContactSet::partner_counts`); a candidate rebuild that
//! brings a pair outside it builds the system again (`follow_contacts`), and every candidate
//! enters each assembly, a zero block where its tangent is zero, so an assembly never grows
//! the matrix (which PETSc does by copying all of it). Rigid-body freedom (a free body, a
//! fragment) is regularised by a relative diagonal
//! shift of the tangent (`RIGID_SHIFT`, raised by a Levenberg-Marquardt rule where a step does
//! not lower the residual) and a per-node trust region; the residual stays exact, so a
//! converged state is a true equilibrium.
//!
//! Where `NewtonSettings::reuse_tangent` (`mechanics.reuse_tangent`: by default while no
//! joint is damaged) allows it, an iteration solves with the tangent assembled last (its
//! factorisation or multigrid reused: modified Newton) while each such step halves the
//! residual; otherwise, and after a rejected step, it assembles afresh.
//!
//! `FDEMTM_NEWTON_DEBUG=1` in the environment traces every iteration and pass on rank 0.
//!
//! Cost per Newton iteration: one residual, one assembly (O(N) element work) and one solve;
//! AMG iterations stay flat with the mesh on intact rock (BENCHMARKS.md), direct solves do not.
//! Newton results agree across rank counts to the solver tolerance, not bitwise (PETSc's sums
//! depend on the partition).

use super::cst::{cst_response, CstGeometry};
use super::damage_mixing::DamageMixing;
use super::joint::{
    joint_compression, joint_response_frozen, with_offset, JointGeometry, JointState, GAUSS_XI,
};
use super::material::{ElasticConstants, JointMaterial};
use super::problem::MechanicalProblem;
use crate::comm::Comm;
use crate::solve::{LinearResult, LinearSettings, SparseSystem};
use rayon::prelude::*;
use std::collections::HashSet;
use std::time::Instant;

/// Global unknowns up to which `linear_solver = "auto"` solves every Newton step directly
/// (MUMPS). Measured (1 rank x 2 threads, BENCHMARKS.md): on the main cracking scene at 21,713
/// triangles (130k unknowns) a direct solve took 0.75 s and GMRES + GAMG 6.5 s (59 iterations:
/// the stiff penalty joints between soft triangles are hard for smoothed aggregation); on the
/// intact thermoelastic cylinder direct and CG + GAMG cost the same at 218,180 triangles (56 s
/// and 59 s per equilibrium; 2.6 and 1.1 GB), direct 2.6x faster at 55,027. Direct grows as
/// ~N^1.5 in time in 2D and faster in memory, the multigrid as N: 2e6 unknowns (~330k
/// triangles) is where Krylov takes over.
pub const DIRECT_LIMIT: usize = 2_000_000;

/// A Newton step solved with an earlier iterate's tangent keeps it for the next step where it
/// lowered the residual at least by this factor.
const LAG_RATE: f64 = 0.5;

/// Newton iterations in a row that may fail to lower a pass's smallest residual by 10% before
/// the pass gives up (measured in crack cascades: such passes stagnate at ~1e-3 on the frozen
/// law's kinks, rejected steps repeating the same residual, for all their remaining
/// iterations; slow but steady convergence near a kink is left alone).
const STALL_ITERATIONS: usize = 12;

/// Relative diagonal shift of the tangent that pins rigid-body modes weakly.
pub const RIGID_SHIFT: f64 = 1e-8;

/// Elements per assembly chunk (computed in parallel, inserted serially).
const CHUNK: usize = 4096;

/// Settings of the Newton equilibrium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonSettings {
    /// Converged when the largest unbalanced force is below this fraction of the largest
    /// internal force (the relaxation's measure).
    pub tolerance: f64,
    /// Newton iterations per pass.
    pub max_iterations: usize,
    /// Relative tolerance and iteration limit of each linear solve.
    pub linear: LinearSettings,
    /// Largest damage growth of a joint for the passes to stop.
    pub damage_tolerance: f64,
    /// Passes per equilibrium.
    pub max_passes: usize,
    /// Every linear step by the direct factorisation (MUMPS), no Krylov attempt.
    pub direct: bool,
    /// When Newton iterations may solve with the tangent of an earlier iterate (its
    /// factorisation or multigrid reused) while that lowers the residual by `LAG_RATE` per
    /// step.
    pub reuse_tangent: TangentReuse,
    /// Anderson acceleration of the damage passes (`damage_mixing`).
    pub damage_acceleration: bool,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            tolerance: 1e-4,
            max_iterations: 50,
            linear: LinearSettings {
                rtol: 1e-6,
                max_iterations: 100,
            },
            damage_tolerance: 1e-2,
            max_passes: 60,
            direct: false,
            reuse_tangent: TangentReuse::Never,
            damage_acceleration: false,
        }
    }
}

/// When a Newton iteration may solve with the tangent assembled last (modified Newton).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TangentReuse {
    /// While no joint is damaged (the passes then reach the same equilibria as with fresh
    /// tangents, to the tolerance); fresh from the first damage on.
    Intact,
    /// Always (with damage the passes may stop at another iterate within
    /// `damage_tolerance`).
    Always,
    Never,
}

/// What one equilibrium did (global counts, the same on every rank).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EquilibriumStats {
    pub newton_iterations: u64,
    pub linear_iterations: u64,
    pub passes: u64,
    /// Further rounds of `max_passes` passes that crack cascades took at one load level.
    pub cascade_rounds: u64,
    /// Passes inside a cascade that stagnated short of the tolerance, their damage updated
    /// all the same.
    pub inexact_passes: u64,
    /// Passes solved with a mixed damage (Anderson acceleration).
    pub mixed_passes: u64,
    /// Load sub-steps accepted.
    pub load_steps: u64,
    /// Linear solves by the direct factorisation (all of them with `direct`, else those after
    /// a Krylov failure).
    pub direct_solves: u64,
    /// Tangent assemblies (each with its factorisation or multigrid set-up): Newton iterations
    /// minus those that solved with an earlier iterate's tangent.
    pub assemblies: u64,
    /// Systems built again for contact pairs outside the preallocated pattern.
    pub pattern_rebuilds: u64,
    /// Assemblies' growths of the matrix storage beyond the preallocation, summed over the
    /// ranks (0 where the preallocation holds every coupling).
    pub pattern_growths: u64,
    pub converged: bool,
    /// Relative residual at the end.
    pub residual: f64,
    /// Seconds in assembly and in linear solves.
    pub assembly_s: f64,
    pub linear_s: f64,
}

/// The distributed tangent system and the map of node components onto PETSc rows.
pub struct NewtonSolver {
    system: SparseSystem,
    /// PETSc row of component c of node i (owned and ghost nodes) at `2 i + c`; -1 where the
    /// component is prescribed.
    row: Vec<i32>,
    pub settings: NewtonSettings,
    /// Temperature rise per triangle at the last equilibrium (the start of the next one's
    /// load path); None before the first.
    last_delta_t: Option<Vec<f64>>,
    /// The Krylov solve failed in this equilibrium: its remaining solves are direct.
    direct_now: bool,
    /// Rows on this rank: 6 per owned triangle, or 2 per owned tie node (adaptive joints).
    n_rows: usize,
    /// The tie nodes the system was built for (`Ties::version`).
    tie_version: u64,
    /// The shift and linear path the assembled tangent (and its factorisation or multigrid)
    /// was built with; None before the first assembly. A Newton iteration may solve with it
    /// again (`NewtonSettings::reuse_tangent`).
    tangent: Option<(f64, bool)>,
    /// The contact couplings the system was preallocated for: this rank's candidate pairs
    /// (global ids) when it was built (`follow_contacts`).
    contact_pairs: HashSet<[u64; 2]>,
    /// The contact set's rebuild count the cached pattern check and `ghost_rows` are for.
    contact_rebuilds: u64,
    /// PETSc rows (x, y) of every node the contact halo holds, owned and contact ghosts
    /// (quasi-static friction without ties), forwarded once per candidate rebuild.
    ghost_rows: Option<[Vec<f64>; 2]>,
    /// The matrix's storage growths counted so far (`SparseSystem::pattern_growths`).
    growths_seen: f64,
}

/// This rank's candidate pairs (global ids) and the contact set's rebuild count, for
/// `NewtonSolver::follow_contacts`.
fn contact_pattern(mech: &MechanicalProblem) -> (HashSet<[u64; 2]>, u64) {
    match &mech.contact {
        Some(cs) => (cs.pair_gid.iter().copied().collect(), cs.stats.rebuilds),
        None => (HashSet::new(), 0),
    }
}

impl NewtonSolver {
    /// The temperature rise per owned triangle at the last equilibrium (where the next load
    /// path starts); None before the first. For checkpoints.
    pub fn load_path(&self) -> Option<&[f64]> {
        self.last_delta_t.as_deref()
    }

    /// Restores [`load_path`](Self::load_path) (a restart).
    pub fn set_load_path(&mut self, delta_t: Option<Vec<f64>>) {
        self.last_delta_t = delta_t;
    }

    /// Builds the tangent's pattern for the subdomain (collective).
    pub fn new(
        comm: &Comm,
        mech: &mut MechanicalProblem,
        settings: NewtonSettings,
    ) -> Result<NewtonSolver, String> {
        let n = mech.n_tri;
        if mech.ties.is_some() {
            return Self::new_tied(comm, mech, settings);
        }
        let mut d_nnz = vec![6i32; 6 * n];
        let mut o_nnz = vec![0i32; 6 * n];
        for t in 0..n {
            for (e, &j) in mech.tri_edge_joint[t].iter().enumerate() {
                if j == u32::MAX {
                    continue;
                }
                let [a, b] = mech.joint_tri[j as usize];
                let partner = if a as usize == t { b } else { a } as usize;
                for c in [e, (e + 1) % 3] {
                    for k in 0..2 {
                        let r = 2 * (3 * t + c) + k;
                        if partner < n {
                            d_nnz[r] += 4;
                        } else {
                            o_nnz[r] += 4;
                        }
                    }
                }
            }
        }
        // contact: a candidate pair couples every node of its two triangles (preallocated, so
        // that no assembly grows the pattern: PETSc copies the whole matrix to do that)
        if let Some(cs) = &mech.contact {
            for (t, [here, there]) in cs.partner_counts(n).into_iter().enumerate() {
                for r in 6 * t..6 * t + 6 {
                    d_nnz[r] += 6 * here as i32;
                    o_nnz[r] += 6 * there as i32;
                }
            }
        }
        let mut system = SparseSystem::new(comm, 2, 6 * n, &d_nnz, &o_nnz)?;
        if mech.contact.is_some() {
            // a contact pair across ranks is held by one of them, which adds both sides' rows
            system.allow_off_process_rows()?;
        }
        // the tangent is not symmetric (co-rotated joints, potential contact)
        system.use_gmres();
        system.set_options_prefix("mech_");
        let first = system.first_row();
        if first + 6 * n > i32::MAX as usize {
            return Err(
                "more than 2^31 mechanical unknowns: PETSc is built with 32-bit indices".into(),
            );
        }
        // owned and joint-ghost nodes: contact ghosts (appended behind them by a candidate
        // rebuild) get their rows through the contact halo (`ghost_rows`)
        let len = mech.base_len();
        let mut gx = vec![-1.0; len];
        let mut gy = vec![-1.0; len];
        for i in 0..3 * n {
            let fixed = mech.fixed_velocity(i);
            if fixed[0].is_nan() {
                gx[i] = (first + 2 * i) as f64;
            }
            if fixed[1].is_nan() {
                gy[i] = (first + 2 * i + 1) as f64;
            }
        }
        mech.halo.forward_fields(comm, &mut [&mut gx, &mut gy]);
        let row = (0..len)
            .flat_map(|i| [gx[i] as i32, gy[i] as i32])
            .collect();
        let (contact_pairs, contact_rebuilds) = contact_pattern(mech);
        Ok(NewtonSolver {
            system,
            row,
            settings,
            last_delta_t: None,
            direct_now: false,
            n_rows: 6 * n,
            tie_version: 0,
            tangent: None,
            contact_pairs,
            contact_rebuilds,
            ghost_rows: None,
            growths_seen: 0.0,
        })
    }

    /// The system of the tie nodes (adaptive joints): two rows per owned tie node, a corner's
    /// rows its tie node's; rows of tie nodes owned elsewhere are sent to their owner by PETSc.
    /// The pattern is estimated from the member count (a tie node couples with about as many
    /// others as it has corners; activated joints add their far face) and the contact
    /// partners of its corners' triangles (three tie nodes each, at most).
    fn new_tied(
        comm: &Comm,
        mech: &mut MechanicalProblem,
        settings: NewtonSettings,
    ) -> Result<NewtonSolver, String> {
        let n = mech.n_tri;
        // owned and joint-ghost nodes (not the contact ghosts behind them)
        let len = mech.base_len();
        let partners: Vec<f64> = match &mech.contact {
            Some(cs) => cs
                .partner_counts(n)
                .iter()
                .flat_map(|&[a, b]| [f64::from(a + b); 3])
                .collect(),
            None => vec![0.0; 3 * n],
        };
        let ties = mech.ties.as_mut().expect("ties");
        let mut contact = Vec::new();
        ties.sum_fields(comm, &[&partners], &mut contact);
        let no = ties.n_owned();
        let nnz: Vec<i32> = (0..no)
            .flat_map(|k| {
                let z = 2 * (ties.member_count(k) as i32 + 1) + 8 + 6 * contact[k] as i32;
                [z, z]
            })
            .collect();
        let mut system = SparseSystem::new(comm, 2, 2 * no, &nnz, &nnz)?;
        system.allow_off_process_rows()?;
        system.use_gmres();
        system.set_options_prefix("mech_");
        let first = system.first_row();
        if first + 2 * no > i32::MAX as usize {
            return Err(
                "more than 2^31 mechanical unknowns: PETSc is built with 32-bit indices".into(),
            );
        }
        let own: Vec<f64> = (0..no)
            .flat_map(|k| {
                let fixed = ties.fixed(k);
                [0, 1].map(|d| match fixed[d].is_nan() {
                    true => (first + 2 * k + d) as f64,
                    false => -1.0,
                })
            })
            .collect();
        let rows = ties.spread(comm, &own);
        let (mut gx, mut gy) = (vec![-1.0; len], vec![-1.0; len]);
        for c in 0..3 * mech.n_tri {
            let k = ties.node_of(c);
            (gx[c], gy[c]) = (rows[2 * k], rows[2 * k + 1]);
        }
        mech.halo.forward_fields(comm, &mut [&mut gx, &mut gy]);
        let (contact_pairs, contact_rebuilds) = contact_pattern(mech);
        Ok(NewtonSolver {
            system,
            row: (0..len)
                .flat_map(|i| [gx[i] as i32, gy[i] as i32])
                .collect(),
            settings,
            last_delta_t: None,
            direct_now: false,
            n_rows: 2 * no,
            tie_version: ties_version(mech),
            tangent: None,
            contact_pairs,
            contact_rebuilds,
            ghost_rows: None,
            growths_seen: 0.0,
        })
    }

    /// Builds the system again where the tie nodes changed (joints activated) since it was
    /// built, keeping the settings and the state of the equilibrium (collective: every rank
    /// sees the same activations).
    fn follow_ties(&mut self, comm: &Comm, mech: &mut MechanicalProblem) -> Result<(), String> {
        if mech.ties.is_none() || ties_version(mech) == self.tie_version {
            return Ok(());
        }
        self.rebuild(comm, mech)
    }

    /// Builds the system again where the contact candidates were rebuilt with a pair outside
    /// the pattern it was preallocated for (collective: the rebuilds are), so that no
    /// assembly inserts a new nonzero (PETSc would copy the whole matrix for each row that
    /// overflows: quadratic in the mesh where a fracture network comes into contact at once).
    /// A rebuild within the pattern keeps the system and its factorisation's symbolic part.
    /// Returns whether it built the system again.
    fn follow_contacts(
        &mut self,
        comm: &Comm,
        mech: &mut MechanicalProblem,
    ) -> Result<bool, String> {
        let Some(cs) = &mech.contact else {
            return Ok(false);
        };
        if cs.stats.rebuilds == self.contact_rebuilds {
            return Ok(false);
        }
        // a new contact halo: the rows forwarded onto it are out of date
        self.contact_rebuilds = cs.stats.rebuilds;
        self.ghost_rows = None;
        let outside = cs.pair_gid.iter().any(|g| !self.contact_pairs.contains(g));
        if !comm.any(outside) {
            return Ok(false);
        }
        self.rebuild(comm, mech)?;
        Ok(true)
    }

    /// A fresh system for the current tie nodes and contact candidates, keeping the settings
    /// and the state of the equilibrium (collective).
    fn rebuild(&mut self, comm: &Comm, mech: &mut MechanicalProblem) -> Result<(), String> {
        let mut fresh = match mech.ties {
            Some(_) => Self::new_tied(comm, mech, self.settings)?,
            None => Self::new(comm, mech, self.settings)?,
        };
        fresh.last_delta_t = self.last_delta_t.take();
        fresh.direct_now = self.direct_now;
        *self = fresh;
        Ok(())
    }

    /// Assembles the tangent `K = -df/dx` at the current positions (collective), counting in
    /// `stats` a system built again for new contact pairs and any growth of its storage.
    fn assemble(
        &mut self,
        comm: &Comm,
        mech: &mut MechanicalProblem,
        shift: f64,
        stats: &mut EquilibriumStats,
    ) -> Result<(), String> {
        if self.follow_contacts(comm, mech)? {
            stats.pattern_rebuilds += 1;
        }
        self.assemble_values(comm, mech, shift)?;
        let growths = self.system.pattern_growths()?;
        stats.pattern_growths += comm.sum_u64((growths - self.growths_seen) as u64);
        self.growths_seen = growths;
        Ok(())
    }

    /// The values of the tangent into the system's pattern (collective).
    fn assemble_values(
        &mut self,
        comm: &Comm,
        mech: &mut MechanicalProblem,
        shift: f64,
    ) -> Result<(), String> {
        let n = mech.n_tri;
        self.system.zero()?;
        let mut diag = vec![0.0f64; 6 * n];
        let first = self.system.first_row() as i32;
        // triangles
        let (x, y) = (&mech.x, &mech.y);
        let v = TangentView {
            geom: &mech.geom,
            mats: &mech.mats,
            tri_mat: &mech.tri_mat,
            delta_t: &mech.delta_t,
            joints: &mech.joints,
            joint_mats: mech.joint_materials().0,
            joint_mat: mech.joint_materials().1,
            state: &mech.state,
            sigma_n: &mech.frozen_sigma_n,
            ties: mech.ties.as_ref().map(|t| (&t.tied[..], &t.offset[..])),
            // the floor serves the multigrid only: a direct solve factorises the tangent
            // itself (direct_now is the same on every rank)
            floor: !self.direct_now,
        };
        for c0 in (0..n).step_by(CHUNK) {
            let c1 = (c0 + CHUNK).min(n);
            let blocks: Vec<[f64; 36]> = (c0..c1)
                .into_par_iter()
                .map(|t| triangle_tangent(&v, t, x, y))
                .collect();
            for (k, kb) in blocks.iter().enumerate() {
                let t = c0 + k;
                let dofs: [i32; 6] = std::array::from_fn(|q| self.row[6 * t + q]);
                self.system.add(&dofs, &dofs, kb)?;
                for q in 0..6 {
                    diag[6 * t + q] += kb[7 * q];
                }
            }
        }
        // joints: rows of this rank's nodes only (a cut joint is held by both ranks)
        let nj = mech.joints.len();
        let mut floored = false;
        for c0 in (0..nj).step_by(CHUNK) {
            let c1 = (c0 + CHUNK).min(nj);
            let blocks: Vec<Option<JointTangent>> = (c0..c1)
                .into_par_iter()
                .map(|j| joint_tangent(&v, j, x, y))
                .collect();
            for (k, kb) in blocks.iter().enumerate() {
                let Some((kb, floor)) = kb else { continue };
                floored |= floor.is_some();
                let j = c0 + k;
                let nodes = mech.joints.nodes[j];
                let dofs: [i32; 8] =
                    std::array::from_fn(|q| self.row[2 * nodes[q / 2] as usize + q % 2]);
                for pair in [[0usize, 1], [2, 3]] {
                    if nodes[pair[0]] as usize >= 3 * n {
                        continue;
                    }
                    // rows of this face's two nodes
                    let rows: [i32; 4] = std::array::from_fn(|q| dofs[2 * pair[q / 2] + q % 2]);
                    let mut vals = [0.0; 32];
                    for r in 0..4 {
                        let rr = 2 * pair[r / 2] + r % 2;
                        vals[8 * r..8 * r + 8].copy_from_slice(&kb[8 * rr..8 * rr + 8]);
                        let local = 2 * nodes[pair[r / 2]] as usize + r % 2;
                        diag[local] += kb[9 * rr];
                    }
                    self.system.add(&rows, &dofs, &vals)?;
                    if let Some(fl) = floor {
                        for r in 0..4 {
                            let rr = 2 * pair[r / 2] + r % 2;
                            vals[8 * r..8 * r + 8].copy_from_slice(&fl[8 * rr..8 * rr + 8]);
                        }
                        self.system.add_to_preconditioner(&rows, &dofs, &vals);
                    }
                }
            }
        }
        // contacts touching at the last evaluation. Quasi-static friction (stick), without
        // ties: every row and column of the pair, a contact ghost's PETSc rows forwarded from
        // its owner (collective), so that a body held across ranks by friction is held in the
        // tangent too; otherwise rows of this rank's nodes and columns whose PETSc row is
        // known here (a contact ghost's coupling left out)
        let v_floor = v.floor;
        if let Some(cs) = mech.contact.as_mut() {
            let both_sides = cs.is_quasi_static() && mech.ties.is_none();
            if both_sides && self.ghost_rows.is_none() {
                let len = mech.x.len();
                let (mut gx, mut gy) = (vec![-1.0; len], vec![-1.0; len]);
                for i in 0..3 * n {
                    gx[i] = self.row[2 * i] as f64;
                    gy[i] = self.row[2 * i + 1] as f64;
                }
                cs.forward_node_fields(comm, &mut [&mut gx, &mut gy]);
                self.ghost_rows = Some([gx, gy]);
            }
            let ghost_rows = self.ghost_rows.as_ref().filter(|_| both_sides);
            let known = self.row.len() / 2;
            let row_of = |node: usize, c: usize| -> i32 {
                match ghost_rows {
                    Some(g) if node >= known => g[c][node] as i32,
                    _ => self.row.get(2 * node + c).copied().unwrap_or(-1),
                }
            };
            let blocks = cs.pair_tangents(
                n,
                &mech.geom.mass,
                &mech.geom.size,
                &mech.x,
                &mech.y,
                [&mech.vx, &mech.vy],
            );
            // every candidate pair goes in, a zero block where its tangent is zero: the
            // pattern stays the preallocated one however the touching pairs change
            let mut next = blocks.iter().peekable();
            let zero = [0.0; 144];
            for (k, &[a, b]) in cs.pairs.iter().enumerate() {
                let kb = match next.next_if(|(p, _)| *p == k) {
                    Some((_, kb)) => kb,
                    None => &zero,
                };
                let nodes: [usize; 6] = std::array::from_fn(|q| {
                    let t = if q < 3 { a } else { b } as usize;
                    3 * t + q % 3
                });
                let cols: [i32; 12] = std::array::from_fn(|q| row_of(nodes[q / 2], q % 2));
                let rows: [i32; 12] = std::array::from_fn(|q| {
                    if both_sides || nodes[q / 2] < 3 * n {
                        cols[q]
                    } else {
                        -1
                    }
                });
                self.system.add(&rows, &cols, kb)?;
            }
        }
        let floor_now = v_floor && comm.any(floored);
        if let Some(t) = mech.ties.as_mut() {
            return self.finish_tied(comm, t, &mech.x, &mech.y, &diag, shift, floor_now);
        }
        // prescribed components: a unit-scaled diagonal; free ones: the rigid-mode shift
        let scale = diag.iter().fold(0.0f64, |a, &d| a.max(d.abs()));
        for (i, &d) in diag.iter().enumerate() {
            let r = [first + i as i32];
            let v = diagonal_entry(self.row[i] < 0, d, scale, shift);
            self.system.add(&r, &r, &[v])?;
        }
        let coords: Vec<f64> = (0..3 * n).flat_map(|i| [mech.x[i], mech.y[i]]).collect();
        self.system.separate_preconditioner(floor_now);
        self.system.finish(&coords)
    }

    /// The diagonal of the tie nodes' rows (the corners' diagonal entries summed: prescribed
    /// rows get it as their unit-scaled diagonal, free ones the rigid-mode shift of it) and
    /// the end of the assembly, with the tie nodes' coordinates as the near-null space.
    #[allow(clippy::too_many_arguments)]
    fn finish_tied(
        &mut self,
        comm: &Comm,
        ties: &mut super::ties::Ties,
        x: &[f64],
        y: &[f64],
        diag: &[f64],
        shift: f64,
        floor_now: bool,
    ) -> Result<(), String> {
        let nc = diag.len() / 2;
        let dx: Vec<f64> = (0..nc).map(|i| diag[2 * i]).collect();
        let dy: Vec<f64> = (0..nc).map(|i| diag[2 * i + 1]).collect();
        let mut d = Vec::new();
        ties.sum_fields(comm, &[&dx, &dy], &mut d);
        let scale = d.iter().fold(0.0f64, |a, &v| a.max(v.abs()));
        let first = self.system.first_row() as i32;
        for k in 0..ties.n_owned() {
            let fixed = ties.fixed(k);
            for c in 0..2 {
                let r = [first + (2 * k + c) as i32];
                let dv = d[2 * k + c];
                let v = diagonal_entry(!fixed[c].is_nan(), dv, scale, shift);
                self.system.add(&r, &r, &[v])?;
            }
        }
        let coords: Vec<f64> = (0..ties.n_owned())
            .flat_map(|k| {
                let c = ties.representative(k);
                [x[c], y[c]]
            })
            .collect();
        self.system.separate_preconditioner(floor_now);
        self.system.finish(&coords)
    }
}

/// The diagonal entry added to a row whose assembled diagonal is `d` (`scale`: the largest
/// magnitude of the diagonal): a prescribed component gets a unit-scaled diagonal (its own,
/// else the scale), a free one the rigid-mode shift of it.
fn diagonal_entry(prescribed: bool, d: f64, scale: f64, shift: f64) -> f64 {
    match prescribed {
        true if d > 0.0 => d,
        true => scale.max(1.0),
        false => shift * d.abs().max(1e-3 * scale),
    }
}

/// The work of the loads over a displacement `dx` of one node component with net force `f`,
/// external force `ext` and prescribed velocity `fixed` (NaN: free): a free component does the
/// load's work, a prescribed one also the support's.
fn load_work(dx: f64, f: f64, ext: f64, fixed: f64) -> f64 {
    if fixed.is_nan() {
        ext * dx
    } else {
        (ext - f) * dx
    }
}

fn ties_version(mech: &MechanicalProblem) -> u64 {
    mech.ties.as_ref().map_or(0, |t| t.version)
}

/// What the element tangents read (shareable between threads).
struct TangentView<'a> {
    geom: &'a CstGeometry,
    mats: &'a [ElasticConstants],
    tri_mat: &'a [u32],
    delta_t: &'a [f64],
    joints: &'a JointGeometry,
    joint_mats: &'a [JointMaterial],
    joint_mat: &'a [u32],
    state: &'a JointState,
    sigma_n: &'a [[f64; 2]],
    /// Adaptive joints: tied per joint and the activated ones' offsets.
    ties: Option<(&'a [bool], &'a [[f64; 2]])>,
    /// Compute the preconditioner's secant floor (Krylov solves only).
    floor: bool,
}

/// FD step for the tangent, relative to the element size.
const FD_REL: f64 = 1e-8;

/// The 6 x 6 tangent of triangle `t` (rows and columns: x0, y0, x1, y1, x2, y2).
fn triangle_tangent(mech: &TangentView<'_>, t: usize, x: &[f64], y: &[f64]) -> [f64; 36] {
    let m = &mech.mats[mech.tri_mat[t] as usize];
    let (inv0, area, dt) = (&mech.geom.inv0[t], mech.geom.area[t], mech.delta_t[t]);
    let xs = [x[3 * t], x[3 * t + 1], x[3 * t + 2]];
    let ys = [y[3 * t], y[3 * t + 1], y[3 * t + 2]];
    let eps = FD_REL * mech.geom.size[t];
    let mut k = [0.0; 36];
    for col in 0..6 {
        let f = |s: f64| {
            let (mut xp, mut yp) = (xs, ys);
            if col % 2 == 0 {
                xp[col / 2] += s;
            } else {
                yp[col / 2] += s;
            }
            cst_response(inv0, area, m, xp, yp, dt).force
        };
        let (fp, fm) = (f(eps), f(-eps));
        for row in 0..6 {
            k[6 * row + col] = -(fp[row / 2][row % 2] - fm[row / 2][row % 2]) / (2.0 * eps);
        }
    }
    k
}

/// Holds every joint's shear strength at its current compression (the frozen law's).
fn freeze_compression(mech: &mut MechanicalProblem) {
    let (g, (jm, jmat), x, y) = (&mech.joints, mech.joint_materials(), &mech.x, &mech.y);
    let offset = mech.ties.as_ref().map(|t| &t.offset[..]);
    let frozen: Vec<[f64; 2]> = (0..g.len())
        .into_par_iter()
        .with_min_len(CHUNK)
        .map(|j| {
            let p = g.nodes[j].map(|i| [x[i as usize], y[i as usize]]);
            let p = with_offset(p, g.orient[j], offset.map_or([0.0; 2], |o| o[j]));
            joint_compression(&jm[jmat[j] as usize], g.h[j], g.orient[j], p)
        })
        .collect();
    mech.frozen_sigma_n = frozen;
}

/// An intact joint's 8 x 8 tangent and, where its pre-peak stiffness is low, the floor that
/// the preconditioner's matrix adds to it (`secant_floor`).
type JointTangent = ([f64; 64], Option<[f64; 64]>);

/// The tangent of intact joint `j` with frozen damage (None when broken).
fn joint_tangent(mech: &TangentView<'_>, j: usize, x: &[f64], y: &[f64]) -> Option<JointTangent> {
    if mech.state.broken[j] || mech.ties.is_some_and(|(tied, _)| tied[j]) {
        return None;
    }
    let g = &mech.joints;
    let m = &mech.joint_mats[mech.joint_mat[j] as usize];
    let p0 = g.nodes[j].map(|i| [x[i as usize], y[i as usize]]);
    let off = mech.ties.map_or([0.0; 2], |(_, o)| o[j]);
    let (d, sn, h, orient) = (mech.state.damage[j], mech.sigma_n[j], g.h[j], g.orient[j]);
    let k = fd_tangent(p0, h, |p| {
        joint_response_frozen(m, h, orient, d, sn, with_offset(p, orient, off)).force
    });
    let mut floor = [0.0; 64];
    let floored = mech.floor
        && d == 0.0
        && secant_floor(&mut floor, m, h, orient, sn, with_offset(p0, orient, off));
    Some((k, floored.then_some(floor)))
}

/// `-df/dx` of a joint's 8 node forces `force(p)` at positions `p0`, by central differences
/// (step `FD_REL` of the joint's size `h`).
fn fd_tangent(p0: [[f64; 2]; 4], h: f64, force: impl Fn([[f64; 2]; 4]) -> [f64; 8]) -> [f64; 64] {
    let eps = FD_REL * h;
    let mut k = [0.0; 64];
    for col in 0..8 {
        let f = |s: f64| {
            let mut p = p0;
            p[col / 2][col % 2] += s;
            force(p)
        };
        let (fp, fm) = (f(eps), f(-eps));
        for row in 0..8 {
            k[8 * row + col] = -(fp[row] - fm[row]) / (2.0 * eps);
        }
    }
    k
}

/// Opening (slip) over its peak value above which the preconditioner gets the secant floor.
const FLOOR_FROM: f64 = 0.25;

/// The floor that raises the pre-peak part of an undamaged joint's tangent to its secant, for
/// the preconditioner only: on the hardening parabola `sigma = f_t u (2 - u)` (`u = o / o_t`)
/// the slope falls to zero at the peak, the secant only to half the initial slope. Adds
/// `w (k_secant - k_tangent) b b^T` per Gauss point and direction where `u > FLOOR_FROM` (`b`
/// the gradient of the opening or slip with respect to the four nodes) and returns whether it
/// added anything. Joints near their strength then do not make the multigrid's matrix nearly
/// singular (measured: CG + GAMG reports an indefinite preconditioner on the bare tangent,
/// and Newton on the floored tangent itself needs 3.6x the iterations; as a preconditioner of
/// the exact tangent it keeps Newton's iterations).
fn secant_floor(
    k: &mut [f64; 64],
    m: &JointMaterial,
    h: f64,
    orient: f64,
    sigma_n: [f64; 2],
    p: [[f64; 2]; 4],
) -> bool {
    let (tx, ty) = (p[1][0] - p[0][0], p[1][1] - p[0][1]);
    let len = tx.hypot(ty);
    if len <= 0.0 {
        return false;
    }
    let et = [tx / len, ty / len];
    let en = [orient * et[1], -orient * et[0]];
    let d = [
        [p[2][0] - p[0][0], p[2][1] - p[0][1]],
        [p[3][0] - p[1][0], p[3][1] - p[1][1]],
    ];
    let w = 0.5 * len;
    let ot = m.peak_opening(h);
    let mut added = false;
    for (g, xi) in GAUSS_XI.into_iter().enumerate() {
        let fs = m.shear_strength(sigma_n[g]);
        let sp = m.peak_slip(h, fs);
        for (e, strength, peak, normal) in [(en, m.tensile_strength, ot, true), (et, fs, sp, false)]
        {
            let v = (1.0 - xi) * (d[0][0] * e[0] + d[0][1] * e[1])
                + xi * (d[1][0] * e[0] + d[1][1] * e[1]);
            let u = if normal { v / peak } else { v.abs() / peak };
            if !(FLOOR_FROM..=1.0).contains(&u) {
                continue;
            }
            added = true;
            let dk = w * strength / peak * u;
            // gradient of the opening (slip) at this point: nodes 0, 1 (face A) and 2, 3
            let b = [
                -(1.0 - xi) * e[0],
                -(1.0 - xi) * e[1],
                -xi * e[0],
                -xi * e[1],
                (1.0 - xi) * e[0],
                (1.0 - xi) * e[1],
                xi * e[0],
                xi * e[1],
            ];
            for r in 0..8 {
                for c in 0..8 {
                    k[8 * r + c] += dk * b[r] * b[c];
                }
            }
        }
    }
    added
}

/// Global L2 norm of the unbalanced force on free components.
fn free_norm(comm: &Comm, mech: &MechanicalProblem) -> f64 {
    if let Some(t) = &mech.ties {
        let s: f64 = (0..t.n_owned())
            .map(|k| {
                let (f, fixed) = (t.force(k), t.fixed(k));
                (0..2)
                    .filter(|&d| fixed[d].is_nan())
                    .map(|d| f[d] * f[d])
                    .sum::<f64>()
            })
            .sum();
        return comm.sum(s).sqrt();
    }
    let n = 3 * mech.n_tri;
    let s: f64 = (0..n)
        .map(|i| {
            let fixed = mech.fixed_velocity(i);
            let fx = if fixed[0].is_nan() { mech.fx[i] } else { 0.0 };
            let fy = if fixed[1].is_nan() { mech.fy[i] } else { 0.0 };
            fx * fx + fy * fy
        })
        .sum();
    comm.sum(s).sqrt()
}

/// Newton at frozen damage from the current positions; returns whether it converged.
fn newton_pass(
    comm: &Comm,
    mech: &mut MechanicalProblem,
    solver: &mut NewtonSolver,
    time: f64,
    stats: &mut EquilibriumStats,
) -> Result<bool, String> {
    let s = solver.settings;
    let n = 3 * mech.n_tri;
    solver.follow_ties(comm, mech)?;
    mech.forward_positions(comm);
    freeze_compression(mech);
    mech.frozen_damage = true;
    mech.compute_forces(comm, time);
    // Levenberg-Marquardt shift: the rigid-mode floor while Newton steps succeed, raised
    // where a step fails to lower the residual (a softened or unsupported region), which
    // turns the step into a damped, diagonally scaled one until Newton takes over again
    let mut shift = RIGID_SHIFT;
    // solve with the tangent assembled last (a pass starts from it: damage and contact
    // changed little since), where the settings allow it here
    let allowed = match s.reuse_tangent {
        TangentReuse::Always => true,
        TangentReuse::Never => false,
        TangentReuse::Intact => !comm.any(mech.state.damage.iter().any(|&d| d > 0.0)),
    };
    let mut lag = allowed;
    // the smallest residual so far and the iterations since it last fell by 10%
    let (mut best, mut stalled) = (f64::INFINITY, 0usize);
    for _ in 0..s.max_iterations {
        let rel = mech.relative_residual(comm);
        stats.residual = rel;
        if rel <= s.tolerance {
            return Ok(true);
        }
        if !rel.is_finite() {
            return Ok(false);
        }
        if rel <= 0.9 * best {
            (best, stalled) = (rel, 0);
        } else {
            stalled += 1;
            if stalled > STALL_ITERATIONS {
                // stagnating (the frozen law's kinks): no equilibrium from here
                return Ok(false);
            }
        }
        let opts = (time, rel, shift);
        let Some(Direction {
            du,
            lin,
            clamped,
            lagged,
        }) = newton_direction(comm, mech, solver, opts, lag, stats)?
        else {
            return Ok(false);
        };
        let norm0 = free_norm(comm, mech);
        let (x0, y0) = (mech.x[..n].to_vec(), mech.y[..n].to_vec());
        let mut alpha = 1.0;
        let mut norm;
        let accepted = loop {
            for i in 0..n {
                mech.x[i] = x0[i] + alpha * du[2 * i];
                mech.y[i] = y0[i] + alpha * du[2 * i + 1];
            }
            mech.compute_forces(comm, time);
            norm = free_norm(comm, mech);
            if norm.is_finite() && norm < (1.0 - 1e-4 * alpha) * norm0 {
                break true;
            }
            if alpha < 1.0 / 16.0 {
                break false;
            }
            alpha *= 0.5;
        };
        if !accepted {
            // back to where the step started, with a stronger shift
            mech.x[..n].copy_from_slice(&x0);
            mech.y[..n].copy_from_slice(&y0);
            mech.compute_forces(comm, time);
            if lagged {
                // the earlier iterate's tangent found no descent: this iterate's next
                lag = false;
                continue;
            }
            shift = (shift * 100.0).min(1e2);
        } else if alpha == 1.0 && lin.converged {
            shift = (shift * 0.1).max(RIGID_SHIFT);
        } else if !lin.converged {
            shift = (shift * 10.0).min(1e2);
        }
        // the tangent is kept while it lowers the residual fast enough
        lag = allowed && accepted && norm <= LAG_RATE * norm0;
        if std::env::var_os("FDEMTM_NEWTON_DEBUG").is_some() && comm.is_root() {
            eprintln!(
                "newton t = {time:.4e}: step {alpha} accepted {accepted}, shift {shift:.1e}, \
                 {clamped} nodes clamped, lagged {lagged}"
            );
        }
    }
    let rel = mech.relative_residual(comm);
    stats.residual = rel;
    Ok(rel <= s.tolerance)
}

/// One Newton direction at the current positions (collective): assembles the tangent with
/// the diagonal shift, solves it for the unbalanced forces (GMRES + GAMG, or direct: where the
/// Krylov solve fails, the rest of the equilibrium is direct), limits every node's move to
/// twice its triangle's size (a fragment that lost its support must not be thrown away along
/// a regularised rigid mode; the other nodes keep their full step) and returns the move per
/// corner (`2 c + d`), the linear result and the nodes clamped. None where even the direct
/// solve failed. `rel`: the relative residual, for the trace. With `lag`, the tangent
/// assembled last is used again where it was built with the same options (no assembly; the
/// direct factorisation or the multigrid is reused by PETSc): a modified Newton step.
fn newton_direction(
    comm: &Comm,
    mech: &mut MechanicalProblem,
    solver: &mut NewtonSolver,
    (time, rel, shift): (f64, f64, f64),
    lag: bool,
    stats: &mut EquilibriumStats,
) -> Result<Option<Direction>, String> {
    let n = 3 * mech.n_tri;
    let mut rhs = vec![0.0; solver.n_rows];
    let mut du = vec![0.0; solver.n_rows];
    let t0 = Instant::now();
    let key = (shift, solver.direct_now);
    let lagged = lag && solver.tangent == Some(key);
    if !lagged {
        solver.assemble(comm, mech, shift, stats)?;
        solver.tangent = Some(key);
        stats.assemblies += 1;
    }
    let t1 = Instant::now();
    match &mech.ties {
        Some(t) => {
            for k in 0..t.n_owned() {
                let (f, fixed) = (t.force(k), t.fixed(k));
                for d in 0..2 {
                    rhs[2 * k + d] = if fixed[d].is_nan() { f[d] } else { 0.0 };
                }
            }
        }
        None => {
            for i in 0..n {
                let fixed = mech.fixed_velocity(i);
                rhs[2 * i] = if fixed[0].is_nan() { mech.fx[i] } else { 0.0 };
                rhs[2 * i + 1] = if fixed[1].is_nan() { mech.fy[i] } else { 0.0 };
            }
        }
    }
    let debug = std::env::var_os("FDEMTM_NEWTON_DEBUG").is_some();
    let mut lin = if solver.direct_now {
        LinearResult::default()
    } else {
        solver.system.solve(&rhs, &mut du, solver.settings.linear)?
    };
    if !lin.converged {
        if debug && comm.is_root() && !solver.direct_now {
            eprintln!(
                "newton t = {time:.4e}: Krylov failed after {} its (reason {})",
                lin.iterations, lin.reason
            );
        }
        // from here to the end of this equilibrium the tangent stays hard: direct
        solver.direct_now = true;
        // the Krylov solve missed its tolerance: a direct factorisation of this tangent
        stats.linear_iterations += lin.iterations as u64;
        stats.direct_solves += 1;
        lin = solver.system.solve_direct(&rhs, &mut du)?;
        if !lin.converged {
            return Ok(None);
        }
    }
    stats.assembly_s += (t1 - t0).as_secs_f64();
    stats.linear_s += t1.elapsed().as_secs_f64();
    stats.linear_iterations += lin.iterations as u64;
    stats.newton_iterations += 1;
    if debug {
        let norms = [
            comm.sum(rhs.iter().map(|v| v * v).sum::<f64>()).sqrt(),
            comm.sum(du.iter().map(|v| v * v).sum::<f64>()).sqrt(),
            comm.sum_u64(solver.n_rows as u64) as f64,
        ];
        if comm.is_root() {
            eprintln!(
                "newton t = {time:.4e}: residual {rel:.3e}, linear {} its (reason {}, set-up \
                 {:.3} s, solve {:.3} s), |rhs| {:.6e}, |du| {:.6e}, {} rows",
                lin.iterations,
                lin.reason,
                lin.setup_s,
                t1.elapsed().as_secs_f64(),
                norms[0],
                norms[1],
                norms[2]
            );
        }
    }
    // trust region per node
    let mut clamped = 0usize;
    let size = |i: usize| match &mech.ties {
        Some(t) => mech.geom.size[t.representative(i) / 3],
        None => mech.geom.size[i / 3],
    };
    for i in 0..du.len() / 2 {
        let d = du[2 * i].hypot(du[2 * i + 1]);
        let lim = 2.0 * size(i);
        if d > lim {
            du[2 * i] *= lim / d;
            du[2 * i + 1] *= lim / d;
            clamped += 1;
        }
    }
    // the tie nodes' step onto their corners
    if let Some(t) = mech.ties.as_mut() {
        let d = t.spread(comm, &du);
        du = (0..n)
            .flat_map(|c| {
                let k = t.node_of(c);
                [d[2 * k], d[2 * k + 1]]
            })
            .collect();
    }
    Ok(Some(Direction {
        du,
        lin,
        clamped,
        lagged,
    }))
}

/// A Newton direction (`newton_direction`): the move per corner, the linear solve's result,
/// the nodes the trust region clamped, and whether it was solved with the tangent of an
/// earlier iterate.
struct Direction {
    du: Vec<f64>,
    lin: LinearResult,
    clamped: usize,
    lagged: bool,
}

/// How the damage passes at one load level ended (`settle_damage`), with the joints they broke.
enum Settle {
    /// The damage settled: the state is an equilibrium with the damage it reports.
    Settled(usize),
    /// Every pass converged but the damage still grew (a crack cascade under way): the
    /// positions are the last pass's equilibrium, the damage is committed.
    RanOut(usize),
    /// A pass found no equilibrium: positions back at that pass's start (the damage of the
    /// converged passes before it is kept); the caller puts them back at the load step's
    /// start.
    Failed(usize),
}

/// Damage passes at the current load from the current positions, at most
/// `NewtonSettings::max_passes`.
fn settle_damage(
    comm: &Comm,
    mech: &mut MechanicalProblem,
    solver: &mut NewtonSolver,
    time: f64,
    stats: &mut EquilibriumStats,
    cascade: bool,
) -> Result<Settle, String> {
    let n = 3 * mech.n_tri;
    let nj = mech.joints.len();
    let mut broke_total = 0usize;
    let owned: Vec<bool> = (0..nj)
        .map(|j| (mech.joint_tri[j][0] as usize) < mech.n_tri)
        .collect();
    let mut mixing = solver.settings.damage_acceleration.then(DamageMixing::new);
    // the largest growth of the last pass (a pass that grew more restarts the mixing: the
    // growth is accelerating towards a breakage, where mixing would point back)
    let mut last_grown = f64::INFINITY;
    // the law's damage the mixed damage of the current pass came from (a failed pass puts it
    // back: no damage committed that no equilibrium gave)
    let mut from_law: Option<Vec<f64>> = None;
    for k in 0..solver.settings.max_passes {
        stats.passes += 1;
        let (px, py) = (mech.x[..n].to_vec(), mech.y[..n].to_vec());
        let mut ok = newton_pass(comm, mech, solver, time, stats)?;
        // this pass stopped short of the tolerance (inside a cascade)
        let mut inexact = false;
        if !ok && (cascade || k >= INEXACT_AFTER) && stats.residual <= INEXACT_PASS {
            // a pass inside a cascade that stagnates near equilibrium (the frozen law's
            // kinks at the peaks ahead of the cracks): its damage update goes on from there
            ok = true;
            inexact = true;
            stats.inexact_passes += 1;
        }
        if !ok {
            // no equilibrium found: back to the pass's start, no damage committed from a
            // state that is not an equilibrium
            mech.x[..n].copy_from_slice(&px);
            mech.y[..n].copy_from_slice(&py);
            if let Some(d) = from_law.take() {
                mech.state.damage.copy_from_slice(&d);
            }
            return Ok(Settle::Failed(broke_total));
        }
        // the damage update from the converged positions (growth and breakage)
        let before = mech.state.damage.clone();
        mech.frozen_damage = false;
        let broke = mech.compute_forces(comm, time);
        mech.steps += 1;
        broke_total += broke;
        let grown = (0..nj)
            .filter(|&j| owned[j])
            .map(|j| mech.state.damage[j] - before[j])
            .fold(0.0f64, f64::max);
        let grown = comm.max(grown);
        let broke_any = comm.any(broke > 0);
        if std::env::var_os("FDEMTM_NEWTON_DEBUG").is_some() && comm.is_root() {
            eprintln!(
                "pass {}: broke {broke}, damage grown {grown:.3e}, residual {:.3e}",
                stats.passes, stats.residual
            );
        }
        // settled: nothing broke and no damage grew by more than the damage tolerance (the
        // positions are in equilibrium with the damage of the pass, which lags the committed
        // damage by at most that: the IMPL-EX error, controlled)
        if !broke_any && grown <= solver.settings.damage_tolerance {
            // a last Newton solve with the committed damage, so that the state and its
            // forces are an equilibrium with the damage it reports (no update after it: the
            // growth it would cause is below the tolerance and found at the next update)
            let (qx, qy) = (mech.x[..n].to_vec(), mech.y[..n].to_vec());
            if !newton_pass(comm, mech, solver, time, stats)? {
                mech.x[..n].copy_from_slice(&qx);
                mech.y[..n].copy_from_slice(&qy);
                mech.compute_forces(comm, time);
                if inexact {
                    // no equilibrium at the end: the cascade's passes go on
                    mech.frozen_damage = false;
                    return Ok(Settle::Failed(broke_total));
                }
            }
            mech.frozen_damage = false;
            return Ok(Settle::Settled(broke_total));
        }
        // the next pass's damage: the law's, or mixed with the passes before (not after the
        // last pass: a cascade that runs out keeps the law's damage)
        from_law = None;
        if let Some(m) = mixing
            .as_mut()
            .filter(|_| k + 1 < solver.settings.max_passes)
        {
            if broke_any || grown > last_grown {
                m.reset();
            } else if let Some(next) = m.mix(
                comm,
                (&before, &mech.state.damage),
                &mech.state.broken,
                &owned,
            ) {
                from_law = Some(std::mem::replace(&mut mech.state.damage, next));
                stats.mixed_passes += 1;
            }
        }
        last_grown = grown;
    }
    Ok(Settle::RanOut(broke_total))
}

/// Relative residual up to which a pass inside a crack cascade that stagnates is accepted for
/// its damage update (not as the cascade's end: that needs the tolerance).
const INEXACT_PASS: f64 = 1e-2;

/// Passes of a load step after which it counts as a crack cascade whose stagnating passes may
/// be inexact. Short runs of passes stay exact: accepting them from the second pass on made
/// the adaptive heat steps of a bursting plate depend on the rank count (the inexact verdict
/// sits at the solver tolerance's noise), 26 against 34 heat steps on 1 and 2 ranks.
const INEXACT_AFTER: usize = 20;

/// Smallest load sub-step (fraction of the step's load change) before Newton gives up.
const MIN_LOAD_FRACTION: f64 = 1.0 / 1024.0;

/// Rounds of `max_passes` damage passes a crack cascade may take at one load level before
/// the relaxation takes over (measured at 5,522 triangles: the cascades of the main scene
/// settled in 118 and 152 passes; one at 1,382 triangles had not in 480).
const CASCADE_ROUNDS: u32 = 5;

/// Brings the subdomain to equilibrium at `time` after the loads changed (collective): the
/// temperature rise moves from the last equilibrium's to the current one, and prescribed
/// components by their velocity times `dt_load`, in load sub-steps (one when that converges;
/// halved where damage passes fail, doubled again after successes); at every sub-step the
/// damage passes of `settle_damage`. Velocities end at zero; the work of loads and supports
/// is added to the energy account.
pub fn newton_equilibrium(
    comm: &Comm,
    mech: &mut MechanicalProblem,
    solver: &mut NewtonSolver,
    time: f64,
    dt_load: f64,
) -> Result<(EquilibriumStats, usize), String> {
    let n = 3 * mech.n_tri;
    let (xs, ys) = (mech.x[..n].to_vec(), mech.y[..n].to_vec());
    mech.vx[..n].fill(0.0);
    mech.vy[..n].fill(0.0);
    let target = mech.delta_t.clone();
    solver.direct_now = solver.settings.direct;
    let from = solver
        .last_delta_t
        .take()
        .unwrap_or_else(|| vec![0.0; target.len()]);
    // no load change (an equilibrium handed back by the relaxation): no sub-steps to take
    let constant_load = dt_load == 0.0 && !comm.any(from != target);
    // friction sticks elastically from here, its history committed at each converged level
    mech.begin_static_friction();
    let mut stats = EquilibriumStats::default();
    let mut broke_total = 0usize;
    let (mut lambda, mut step) = (0.0f64, 1.0f64);
    loop {
        let next = (lambda + step).min(1.0);
        for (d, (&a, &b)) in mech.delta_t.iter_mut().zip(from.iter().zip(&target)) {
            *d = a + next * (b - a);
        }
        let (px, py) = (mech.x[..n].to_vec(), mech.y[..n].to_vec());
        mech.move_supports(comm, dt_load, next - lambda);
        let mut outcome = settle_damage(comm, mech, solver, time, &mut stats, false)?;
        // a crack cascade at this load: its passes go on from where they are (a shorter load
        // step from the positions before would meet the grown damage far from equilibrium)
        let mut rounds = 1;
        while let Settle::RanOut(b) = outcome {
            if rounds == CASCADE_ROUNDS {
                break;
            }
            broke_total += b;
            rounds += 1;
            stats.cascade_rounds += 1;
            outcome = settle_damage(comm, mech, solver, time, &mut stats, true)?;
        }
        match outcome {
            Settle::RanOut(b) => {
                // the cascade did not settle: the relaxation takes over from here
                broke_total += b;
                stats.converged = false;
                mech.move_supports(comm, dt_load, 1.0 - next);
                break;
            }
            Settle::Settled(b) => {
                broke_total += b;
                stats.load_steps += 1;
                mech.commit_static_friction();
                lambda = next;
                if lambda >= 1.0 {
                    stats.converged = true;
                    break;
                }
                step = (2.0 * step).min(1.0);
            }
            Settle::Failed(b) => {
                broke_total += b;
                mech.x[..n].copy_from_slice(&px);
                mech.y[..n].copy_from_slice(&py);
                step *= 0.25;
                if step < MIN_LOAD_FRACTION || constant_load {
                    stats.converged = false;
                    // the caller relaxes from here at the full load
                    mech.move_supports(comm, dt_load, 1.0 - lambda);
                    break;
                }
            }
        }
    }
    mech.delta_t.copy_from_slice(&target);
    solver.last_delta_t = Some(target);
    mech.frozen_damage = false;
    if !stats.converged {
        // the forces at the full load, for the relaxation that takes over
        mech.compute_forces(comm, time);
    }
    mech.end_static_friction();
    stats.residual = mech.relative_residual(comm);
    // work of the loads and supports over the displacement of this equilibrium
    let mut work = 0.0;
    let mut cwork = 0.0;
    if let Some(t) = &mech.ties {
        for k in 0..t.n_owned() {
            let c = t.representative(k);
            let (f, ext, fixed, fc) = (t.force(k), t.external(k), t.fixed(k), t.contact_force(k));
            let dx = [mech.x[c] - xs[c], mech.y[c] - ys[c]];
            for d in 0..2 {
                work += load_work(dx[d], f[d], ext[d], fixed[d]);
                cwork += fc[d] * dx[d];
            }
        }
    }
    for i in (0..n).filter(|_| mech.ties.is_none()) {
        let (ext, fixed) = (mech.external_force(i), mech.fixed_velocity(i));
        for (dx, f, ext, fixed, fc) in [
            (
                mech.x[i] - xs[i],
                mech.fx[i],
                ext[0],
                fixed[0],
                mech.cfx.get(i).copied().unwrap_or(0.0),
            ),
            (
                mech.y[i] - ys[i],
                mech.fy[i],
                ext[1],
                fixed[1],
                mech.cfy.get(i).copied().unwrap_or(0.0),
            ),
        ] {
            work += load_work(dx, f, ext, fixed);
            cwork += fc * dx;
        }
    }
    mech.energy.external_work += work;
    mech.energy.contact_work += cwork;
    mech.vx[..n].fill(0.0);
    mech.vy[..n].fill(0.0);
    Ok((stats, broke_total))
}
