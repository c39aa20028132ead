//! The mechanical problem of one subdomain: node state of owned and ghost triangles, CST and
//! joint constants, boundary conditions, and one damped central-difference step. Forces on an
//! owned node are summed in a fixed order (its triangle's CST force, then the joints on the
//! triangle's edges 0, 1, 2), so they do not depend on the partition. Joints on cut edges are
//! evaluated by both ranks from the same forwarded positions; each keeps its own side. With
//! adaptive joints (`ties`) the forces are summed per tie node and the update runs per tie
//! node; tied joints are checked for activation after every force evaluation that may change
//! damage.
//!
//! Reaches other ranks only through `comm::Halo` (forward positions and stresses), the ties'
//! halo and exchange, and `Comm` reductions.

use super::conditions::NodeConditions;
use super::cst::{
    cst_response, cst_rotated_stress, triangle_energies, triangle_forces, Coords, CstGeometry,
    Forces, TriangleFields,
};
use super::forces::{
    edge_slot_refs, joint_pass, triangle_pass, JointBreak, JointInputs, TriangleInputs,
};
use super::integrate::{
    central_difference_update, kinetic_energy, stable_time_step, Motion, UpdateInputs,
};
use super::joint::{
    joint_energies, BreakContext, BreakEvent, IntactConstants, JointGeometry, JointState,
};
use super::ties::{activation_offset, CornerData, TieState, Ties};
use rayon::prelude::*;
use std::time::Instant;

/// Triangles (and joints) per rayon task: 10 tasks at 10^4 triangles, so that two threads
/// share even small meshes evenly.
const CHUNK: usize = 1024;

/// Wall time spent in each phase of the mechanical step (s), for benchmarks.
#[derive(Clone, Copy, Debug, Default)]
pub struct MechanicalTimers {
    pub exchange: f64,
    /// The triangle pass: CST forces and the fixed-order node sums with the residual.
    pub triangles: f64,
    /// The joint pass: the law of every joint into its slot.
    pub joints: f64,
    /// Contact detection, exchange and pair forces.
    pub contact: f64,
    /// Crack events and support reactions.
    pub assembly: f64,
    /// Adaptive joints: the tie-node sums and the activation checks.
    pub ties: f64,
    pub integration: f64,
}
use super::material::{Assignment, ElasticConstants, JointMaterial};
use crate::comm::{Comm, Halo};
use crate::contact::set::{ContactSet, ContactSettings, MechanicsView, NodeState};
use crate::subdomain::Subdomain;

/// A mechanical condition on a named boundary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MechanicalCondition {
    /// Prescribed velocity per component (`None`: free); zero velocity fixes the component.
    Velocity { vx: Option<f64>, vy: Option<f64> },
    /// Traction (Pa) in x and y on the boundary's edges.
    Traction { tx: f64, ty: f64 },
    /// Pressure (Pa), positive pushing into the body.
    Pressure(f64),
}

/// Settings of the mechanical step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MechanicalSettings {
    /// Damping coefficient `mu` of `C = mu I` (kg/(m s) per unit thickness).
    pub damping: f64,
    pub gravity: [f64; 2],
    /// Initial stress `[sxx, syy, sxy]` (Pa), applied as the stress-free state's offset.
    pub initial_stress: [f64; 3],
    /// Contact between triangles (None: no contact search).
    pub contact: Option<ContactSettings>,
}

/// Energies of the mechanical state (J per m of thickness), global.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MechanicalEnergy {
    pub kinetic: f64,
    pub elastic: f64,
    pub joint: f64,
    /// Work of external loads and prescribed velocities so far.
    pub external_work: f64,
    /// Dissipated by damping so far.
    pub damping: f64,
    /// Work of the contact forces so far (minus the energy stored in contact overlaps and
    /// lost to friction and contact damping).
    pub contact_work: f64,
}

/// What [`MechanicalProblem::snapshot`] keeps.
pub struct MechanicalSnapshot {
    x: Vec<f64>,
    y: Vec<f64>,
    vx: Vec<f64>,
    vy: Vec<f64>,
    state: JointState,
    events: usize,
    steps: u64,
    heat_step: (u64, f64),
    energy: MechanicalEnergy,
    contact_history: Option<Vec<f64>>,
    /// The ties' activation state (adaptive joints).
    ties: Option<TieState>,
}

/// The assembled mechanical problem of a subdomain.
pub struct MechanicalProblem {
    pub n_tri: usize,
    /// Node coordinates of owned then ghost triangles (3 per triangle).
    pub x0: Vec<f64>,
    pub y0: Vec<f64>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// Velocities of owned nodes (entries of ghosts are filled only for contact ghosts).
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub fx: Vec<f64>,
    pub fy: Vec<f64>,
    /// Forces of owned nodes (a node's mass is a third of its triangle's, `geom.mass`).
    /// Contact forces on owned nodes (part of `fx`, `fy`), for the contact work (empty
    /// without contact).
    pub cfx: Vec<f64>,
    pub cfy: Vec<f64>,
    /// Global ids of owned then joint-ghost triangles.
    pub tri_gid: Vec<u64>,
    /// Contact set (None when contact does not run).
    pub contact: Option<ContactSet>,
    /// Node entries of owned and joint-ghost triangles (contact ghosts follow).
    base_len: usize,
    /// The last step taken (for the friction increment).
    last_dt: f64,
    /// Quasi-static friction (Newton): the owned nodes' positions at the last converged
    /// equilibrium, from which the contact's slip is measured (None: dynamic friction).
    friction_ref: Option<(Vec<f64>, Vec<f64>)>,
    /// Loads and supports, held where a node has one (`conditions.rs`).
    pub conditions: NodeConditions,
    /// The owned nodes with a prescribed velocity, ascending.
    supported: Vec<u32>,
    pub geom: CstGeometry,
    pub mats: Vec<ElasticConstants>,
    pub tri_mat: Vec<u32>,
    pub joints: JointGeometry,
    /// Joint materials (set with `set_joint_materials`) and each joint's index into them.
    joint_mats: Vec<JointMaterial>,
    /// The intact branch's constants of `joint_mats`.
    joint_intact: Vec<IntactConstants>,
    joint_mat: Vec<u32>,
    /// Joint materials from this index on are grain-boundary materials (`u32::MAX`: none).
    grain_boundary_from: u32,
    pub state: JointState,
    /// Local joint on each owned triangle edge (`u32::MAX`: none).
    pub tri_edge_joint: Vec<[u32; 3]>,
    pub joint_tri: Vec<[u32; 2]>,
    pub joint_gid: Vec<u64>,
    /// Joint forces, one slot per joint and a last one that stays zero (`forces`).
    joint_slots: Vec<[f64; 4]>,
    /// Each owned triangle edge's reference to its joint's slot (`forces::edge_slot_refs`).
    edge_slot: Vec<[u32; 3]>,
    /// Mechanical steps taken (relaxation included): the order of crack events.
    pub steps: u64,
    /// Heat step of the forces (the crack events' `heat_step`): counts the distinct times
    /// `compute_forces` was called at since `heat_step_time` (0 for the t = 0 equilibrium;
    /// a restart sets both).
    pub heat_step: u64,
    pub heat_step_time: f64,
    /// Stress-free temperature (K): a crack event's temperature is it plus the rise.
    pub reference_temperature: f64,
    pub timers: MechanicalTimers,
    /// Temperature rise above the stress-free temperature, per owned triangle.
    pub delta_t: Vec<f64>,
    /// Cauchy stress and strain per owned triangle (allocated and filled by `update_fields`).
    pub stress: [Vec<f64>; 4],
    pub strain: [Vec<f64>; 3],
    pub settings: MechanicalSettings,
    pub halo: Halo,
    /// Breakages of owned joints (the crack event list), in order.
    pub events: Vec<BreakEvent>,
    step_events: Vec<BreakEvent>,
    pub energy: MechanicalEnergy,
    /// Reaction force per boundary from the last step (local sums).
    pub reaction: Vec<[f64; 2]>,
    /// Largest unbalanced force at a free node component and largest internal force of the
    /// last step (local maxima).
    pub residual: [f64; 2],
    /// Joint damage held at its stored value in `compute_forces` (the Newton equilibrium's
    /// solves); the damage grows and joints break only when it is false.
    pub frozen_damage: bool,
    /// Per joint the compression at its Gauss points that the frozen law holds the shear
    /// strength at (set by the Newton equilibrium before it freezes the damage; empty before).
    pub frozen_sigma_n: Vec<[f64; 2]>,
    /// Smallest force scale of the relative residual (N/m): the force of a strain of 1e-9 on
    /// a mean element, so that a body at rest and unloaded, whose forces are round-off, is in
    /// equilibrium. 0 until the coupled set-up sets it.
    pub force_floor: f64,
    /// Intact joints as ties (`fracture.joints = "adaptive"`, `mechanics::ties`); None: every
    /// joint carries its penalty law.
    pub ties: Option<Ties>,
    /// The triangle stresses of the activation check (`triangle_stresses`), kept between
    /// steps (empty until adaptive joints check).
    stress_buf: [Vec<f64>; 3],
}

impl MechanicalProblem {
    /// Assembles the problem. `elastic[r]`, `joint[r]`: materials of region `r` (a joint
    /// between two regions takes the one with the lower tensile strength); `conditions[b]`:
    /// the condition on boundary `b`.
    pub fn new(
        sub: &Subdomain,
        elastic: &[ElasticConstants],
        joint: &[JointMaterial],
        conditions: &[Option<MechanicalCondition>],
        settings: MechanicalSettings,
    ) -> Result<MechanicalProblem, String> {
        let n = sub.n_triangles();
        let xy: Vec<[f64; 2]> = sub
            .node_xy
            .iter()
            .chain(sub.ghost_node_xy.iter())
            .copied()
            .collect();
        let x0: Vec<f64> = xy.iter().map(|p| p[0]).collect();
        let y0: Vec<f64> = xy.iter().map(|p| p[1]).collect();
        let tri_mat = sub.tri_region.clone();
        let geom = CstGeometry::new(
            &x0[..3 * n],
            &y0[..3 * n],
            Assignment::indexed(elastic, &tri_mat)?,
        )?;
        let mut mass = vec![0.0; 3 * n];
        geom.node_masses(&mut mass);
        // loads and supports per node while setting up (dense), kept as a table below
        let mut ext = vec![[0.0f64; 2]; 3 * n];
        let mut fixed = vec![[f64::NAN; 2]; 3 * n];
        let mut node_boundary = vec![u32::MAX; 3 * n];
        let region_of = |t: u32| -> u32 {
            if (t as usize) < n {
                sub.tri_region[t as usize]
            } else {
                sub.ghost_tri_region[t as usize - n]
            }
        };
        let joint_mat: Vec<u32> = sub
            .joint_tri
            .iter()
            .map(|&[a, b]| {
                let (ra, rb) = (region_of(a), region_of(b));
                if joint[rb as usize].tensile_strength < joint[ra as usize].tensile_strength {
                    rb
                } else {
                    ra
                }
            })
            .collect();
        let joints = JointGeometry::new(
            sub.joint_tri
                .iter()
                .copied()
                .zip(sub.joint_edge.iter().copied()),
            &x0,
            &y0,
        )?;
        let nj = joints.len();
        let edge_slot = edge_slot_refs(&joints, n);
        let n_nodes = x0.len();
        let mut p = MechanicalProblem {
            n_tri: n,
            x: x0.clone(),
            y: y0.clone(),
            x0,
            y0,
            vx: vec![0.0; n_nodes],
            vy: vec![0.0; n_nodes],
            cfx: if settings.contact.is_some() {
                vec![0.0; 3 * n]
            } else {
                Vec::new()
            },
            cfy: if settings.contact.is_some() {
                vec![0.0; 3 * n]
            } else {
                Vec::new()
            },
            tri_gid: sub
                .tri_gid
                .iter()
                .chain(&sub.ghost_tri_gid)
                .copied()
                .collect(),
            contact: settings.contact.map(|c| ContactSet::new(c, n)),
            base_len: n_nodes,
            last_dt: 0.0,
            friction_ref: None,
            fx: vec![0.0; 3 * n],
            fy: vec![0.0; 3 * n],
            conditions: NodeConditions::default(),
            supported: Vec::new(),
            geom,
            mats: elastic.to_vec(),
            tri_mat,
            joints,
            joint_mats: joint.to_vec(),
            joint_intact: joint.iter().map(IntactConstants::of).collect(),
            joint_mat,
            grain_boundary_from: u32::MAX,
            state: JointState::new(nj),
            tri_edge_joint: sub.tri_edge_joint.clone(),
            joint_tri: sub.joint_tri.clone(),
            joint_gid: sub.joint_gid.clone(),
            joint_slots: vec![[0.0; 4]; nj + 1],
            edge_slot,
            steps: 0,
            heat_step: 0,
            heat_step_time: 0.0,
            reference_temperature: 0.0,
            timers: MechanicalTimers::default(),
            delta_t: vec![0.0; n],
            stress: Default::default(),
            strain: Default::default(),
            settings,
            halo: Halo::new(sub.mech_neighbours.clone()),
            events: Vec::new(),
            step_events: Vec::new(),
            energy: MechanicalEnergy::default(),
            reaction: vec![[0.0; 2]; sub.boundary_names.len()],
            residual: [0.0; 2],
            frozen_damage: false,
            frozen_sigma_n: Vec::new(),
            force_floor: 0.0,
            ties: None,
            stress_buf: Default::default(),
        };
        // gravity
        for (e, &m) in ext.iter_mut().zip(&mass) {
            e[0] += m * settings.gravity[0];
            e[1] += m * settings.gravity[1];
        }
        let gravity_force = ext.clone();
        // boundary conditions, edge by edge (sorted by triangle and edge: a fixed order)
        for e in &sub.boundary_edges {
            let Some(c) = conditions[e.boundary as usize] else {
                continue;
            };
            let t = e.tri as usize;
            let (a, b) = (3 * t + e.edge as usize, 3 * t + (e.edge as usize + 1) % 3);
            let (dx, dy) = (p.x0[b] - p.x0[a], p.y0[b] - p.y0[a]);
            let len = dx.hypot(dy);
            match c {
                MechanicalCondition::Velocity { vx, vy } => {
                    for i in [a, b] {
                        if let Some(v) = vx {
                            fixed[i][0] = v;
                        }
                        if let Some(v) = vy {
                            fixed[i][1] = v;
                        }
                        node_boundary[i] = e.boundary;
                    }
                }
                MechanicalCondition::Traction { tx, ty } => {
                    for i in [a, b] {
                        ext[i][0] += 0.5 * tx * len;
                        ext[i][1] += 0.5 * ty * len;
                    }
                }
                MechanicalCondition::Pressure(pr) => {
                    // counter-clockwise triangles: the outward normal is (dy, -dx) / len
                    for i in [a, b] {
                        ext[i][0] -= 0.5 * pr * dy;
                        ext[i][1] += 0.5 * pr * dx;
                    }
                }
            }
        }
        p.supported = (0..3 * n as u32)
            .filter(|&i| node_boundary[i as usize] != u32::MAX)
            .collect();
        // initial stress: the nodal forces of a uniform stress s on each triangle,
        // f_k = -1/2 s . n_k L_k (as the heat flux), balanced inside, applied at boundaries
        let s = settings.initial_stress;
        if s.iter().any(|&v| v != 0.0) {
            for e in &sub.boundary_edges {
                let t = e.tri as usize;
                let (a, b) = (3 * t + e.edge as usize, 3 * t + (e.edge as usize + 1) % 3);
                let (dx, dy) = (p.x0[b] - p.x0[a], p.y0[b] - p.y0[a]);
                // outward normal times length: (dy, -dx); traction = s . n
                let (nx, ny) = (dy, -dx);
                let (tx, ty) = (s[0] * nx + s[2] * ny, s[2] * nx + s[1] * ny);
                for i in [a, b] {
                    ext[i][0] += 0.5 * tx;
                    ext[i][1] += 0.5 * ty;
                }
            }
        }
        p.conditions = NodeConditions::from_dense(
            &ext,
            &fixed,
            &node_boundary,
            &gravity_force,
            settings.gravity,
        );
        Ok(p)
    }

    /// The largest stable step of the central difference (without safety), global minimum:
    /// `0.85 h / sqrt((M + p) / rho)` (h: smallest altitude, M: P-wave modulus, p: largest
    /// joint penalty); damping adds `mu dt / m < 2`.
    pub fn stable_time_step(&self, comm: &Comm) -> f64 {
        self.stable_time_step_for(comm, self.contact_penalty())
    }

    /// The stable step for a given contact penalty (0: as without contact), global minimum.
    pub fn stable_time_step_for(&self, comm: &Comm, contact_penalty: f64) -> f64 {
        // tied joints carry no penalty: only activated ones stiffen the nodes
        let penalty = match &self.ties {
            Some(t) if !t.any_active && t.penalty_free_step => 0.0,
            _ => self
                .joint_mats
                .iter()
                .map(|m| m.normal_penalty.max(m.tangential_penalty))
                .fold(0.0, f64::max),
        };
        // the element's and the joints' stiffness add at a node: sqrt((M + p) / rho)
        // (measured: 0.73-0.90 of the true limit 2 / omega_max on the verification meshes);
        // a contact is about three times stiffer than a joint of the same penalty (the
        // potential rises over a third of the altitude), and a node may sit in two contacts:
        // 5 p_c puts the estimate at ~0.8 of the measured limit of a contact-dominated impact
        // (unstable at 1.2-1.5 times an estimate with 3 p_c), the margin the joints have
        let penalty = penalty + 5.0 * contact_penalty;
        let mmin = (0..3 * self.n_tri)
            .map(|i| self.node_mass(i))
            .fold(f64::INFINITY, f64::min);
        let dt = stable_time_step(
            &self.geom,
            Assignment::indexed(&self.mats, &self.tri_mat).expect("materials"),
            penalty,
            mmin,
            self.settings.damping,
        );
        comm.min(dt)
    }

    /// Whether the stable step changed since the last call (adaptive joints: the first
    /// activation brings the joint penalty into it).
    pub fn take_step_change(&mut self) -> bool {
        self.ties.as_mut().is_some_and(|t| t.take_step_change())
    }

    /// Moves every prescribed component by its velocity times `dt * fraction`.
    pub fn move_supports(&mut self, comm: &Comm, dt: f64, fraction: f64) {
        if let Some(t) = self.ties.as_mut() {
            let n = 3 * self.n_tri;
            t.move_supports(comm, &mut self.x[..n], &mut self.y[..n], dt, fraction);
            return;
        }
        for &i in &self.supported {
            let i = i as usize;
            let fixed = self.conditions.fixed(i);
            if !fixed[0].is_nan() {
                self.x[i] += fixed[0] * dt * fraction;
            }
            if !fixed[1].is_nan() {
                self.y[i] += fixed[1] * dt * fraction;
            }
        }
    }

    /// Mass of owned node `i` (kg/m): a third of its triangle's.
    #[inline]
    pub fn node_mass(&self, i: usize) -> f64 {
        self.geom.mass[i / 3] / 3.0
    }

    /// Prescribed velocity of owned node `i` per component (NaN: free).
    #[inline]
    pub fn fixed_velocity(&self, i: usize) -> [f64; 2] {
        self.conditions.fixed(i)
    }

    /// Constant external force on owned node `i` (gravity, tractions, pressure, initial stress).
    #[inline]
    pub fn external_force(&self, i: usize) -> [f64; 2] {
        self.conditions.external(i, self.node_mass(i))
    }

    /// Joint materials and each joint's index into them.
    pub fn joint_materials(&self) -> (&[JointMaterial], &[u32]) {
        (&self.joint_mats, &self.joint_mat)
    }

    /// Replaces the joint materials: joint `j` uses `table[index[j]]`.
    pub fn set_joint_materials(&mut self, table: Vec<JointMaterial>, index: Vec<u32>) {
        assert_eq!(
            index.len(),
            self.joints.len(),
            "one material index per joint"
        );
        assert!(index.iter().all(|&i| (i as usize) < table.len()));
        self.joint_intact = table.iter().map(IntactConstants::of).collect();
        self.joint_mats = table;
        self.joint_mat = index;
    }

    /// Marks the joint materials from index `from` on as grain-boundary materials (their
    /// joints' crack events say so).
    pub fn mark_grain_boundary_materials(&mut self, from: u32) {
        self.grain_boundary_from = from;
    }

    /// Whether local joint `j` lies on a grain boundary.
    pub fn joint_on_grain_boundary(&self, j: usize) -> bool {
        self.joint_mat[j] >= self.grain_boundary_from
    }

    /// Bytes held by the arrays of this problem (capacities; the halo and contact buffers
    /// left out): the state a mechanical step reads and writes.
    pub fn heap_bytes(&self) -> usize {
        fn b<T>(v: &Vec<T>) -> usize {
            v.capacity() * std::mem::size_of::<T>()
        }
        let g = &self.geom;
        let j = &self.joints;
        [
            b(&self.x0),
            b(&self.y0),
            b(&self.x),
            b(&self.y),
            b(&self.vx),
            b(&self.vy),
            b(&self.fx),
            b(&self.fy),
            b(&self.cfx),
            b(&self.cfy),
            b(&self.tri_gid),
            self.conditions.heap_bytes(),
            b(&self.supported),
            b(&g.inv0),
            b(&g.area),
            b(&g.mass),
            b(&g.size),
            b(&self.tri_mat),
            b(&j.nodes),
            b(&j.h),
            b(&j.orient),
            b(&self.joint_mat),
            b(&self.state.damage),
            b(&self.state.broken),
            b(&self.tri_edge_joint),
            b(&self.joint_tri),
            b(&self.joint_gid),
            b(&self.joint_slots),
            b(&self.edge_slot),
            b(&self.delta_t),
            b(&self.frozen_sigma_n),
            b(&self.events),
        ]
        .iter()
        .sum::<usize>()
            + self.stress.iter().chain(&self.strain).map(b).sum::<usize>()
            + self.ties.as_ref().map_or(0, |t| t.heap_bytes())
            + self.stress_buf.iter().map(b).sum::<usize>()
    }

    /// Whether this rank owns local joint `j`: it owns the joint's side-a triangle (a cut
    /// joint is held by both ranks, owned by one).
    #[inline]
    pub fn owns_joint(&self, j: usize) -> bool {
        (self.joint_tri[j][0] as usize) < self.n_tri
    }

    /// Joints this rank owns.
    pub fn owned_joints(&self) -> usize {
        (0..self.joints.len())
            .filter(|&j| self.owns_joint(j))
            .count()
    }

    /// The largest contact penalty (Pa), 0 without contact.
    pub fn contact_penalty(&self) -> f64 {
        self.settings
            .contact
            .map_or(0.0, |c| c.law.penalty.max(c.law.tangential_penalty))
    }

    /// Starts quasi-static friction (an equilibrium by Newton): from here the contact pairs'
    /// friction is their history plus the elastic stick of the slip since the positions now,
    /// capped at Coulomb, and their tangent holds that stick. A no-op without contact or where
    /// the case holds friction in equilibria (`contact.equilibrium_friction = "held"`).
    pub fn begin_static_friction(&mut self) {
        if let Some(cs) = self.contact.as_mut() {
            cs.set_quasi_static(true);
            if !cs.is_quasi_static() {
                return;
            }
            let n = 3 * self.n_tri;
            self.friction_ref = Some((self.x[..n].to_vec(), self.y[..n].to_vec()));
        }
    }

    /// A load level converged: the friction of the last evaluation becomes the pairs'
    /// history and the slip is measured from the positions now.
    pub fn commit_static_friction(&mut self) {
        if let (Some(cs), Some((rx, ry))) = (self.contact.as_mut(), self.friction_ref.as_mut()) {
            cs.commit_friction();
            let n = rx.len();
            rx.copy_from_slice(&self.x[..n]);
            ry.copy_from_slice(&self.y[..n]);
        }
    }

    /// Ends quasi-static friction, keeping the friction of the last evaluation as history
    /// (where the relaxation takes over, it goes on from the forces it was handed).
    pub fn end_static_friction(&mut self) {
        self.commit_static_friction();
        if let Some(cs) = self.contact.as_mut() {
            cs.set_quasi_static(false);
        }
        self.friction_ref = None;
    }

    /// Forward phase: positions of ghost triangles' nodes from their owners.
    pub fn forward_positions(&mut self, comm: &Comm) {
        let t = Instant::now();
        self.halo
            .forward_fields(comm, &mut [&mut self.x, &mut self.y]);
        self.timers.exchange += t.elapsed().as_secs_f64();
    }

    /// Computes node forces at the current positions (forward positions first); returns the
    /// number of joints that broke. Breakages of owned joints are recorded as events.
    pub fn compute_forces(&mut self, comm: &Comm, time: f64) -> usize {
        let n = self.n_tri;
        let step = self.steps;
        if time != self.heat_step_time {
            self.heat_step += 1;
            self.heat_step_time = time;
        }
        self.forward_positions(comm);
        // 1. joints: the law of every joint, forces into its slot (parallel over joint
        // ranges), breakages gathered in joint order
        let t_joint = Instant::now();
        let breaks: Vec<JointBreak> = {
            let inp = JointInputs {
                geom: &self.joints,
                mats: Assignment::indexed(&self.joint_mats, &self.joint_mat)
                    .expect("joint materials"),
                intact: Assignment::indexed(&self.joint_intact, &self.joint_mat)
                    .expect("joint materials"),
                x: &self.x,
                y: &self.y,
                frozen_sigma_n: self.frozen_damage.then_some(&self.frozen_sigma_n[..]),
                ties: self.ties.as_ref().map(|t| (&t.tied[..], &t.offset[..])),
            };
            let nj = self.joints.len();
            let per_range: Vec<Vec<JointBreak>> = self
                .state
                .damage
                .par_chunks_mut(CHUNK)
                .zip(self.state.broken.par_chunks_mut(CHUNK))
                .zip(self.joint_slots[..nj].par_chunks_mut(CHUNK))
                .enumerate()
                .map(|(ci, ((d, b), s))| {
                    let mut out = Vec::new();
                    let r = ci * CHUNK..ci * CHUNK + d.len();
                    joint_pass(&inp, r, d, b, s, &mut out);
                    out
                })
                .collect();
            per_range.into_iter().flatten().collect()
        };
        self.step_events.clear();
        self.step_events.extend(breaks.iter().map(|b| BreakEvent {
            joint: b.joint,
            time,
            step,
            x: b.x,
            y: b.y,
            mode: b.mode,
            d_mode1: b.d_mode1,
            d_mode2: b.d_mode2,
            at: BreakContext::default(),
        }));
        let t_contact = Instant::now();
        self.timers.joints += (t_contact - t_joint).as_secs_f64();
        // 2. contact, a peer of the joints: pair forces per owned node
        if let Some(cs) = self.contact.as_mut() {
            if !self.step_events.is_empty() {
                cs.invalidate();
            }
            let view = MechanicsView {
                n_tri: n,
                tri_gid: &self.tri_gid,
                mass: &self.geom.mass,
                size: &self.geom.size,
                tri_edge_joint: &self.tri_edge_joint,
                joint_tri: &self.joint_tri,
                broken: &self.state.broken,
                x0: &self.x0,
                y0: &self.y0,
            };
            // quasi-static friction: the velocity fields carry the displacements since the
            // last converged equilibrium (the contact ghosts' arrive with the forward phase)
            if let Some((rx, ry)) = self.friction_ref.as_ref() {
                let m = rx.len();
                for (v, (&x, &r)) in self.vx[..m].iter_mut().zip(self.x.iter().zip(rx)) {
                    *v = x - r;
                }
                for (v, (&y, &r)) in self.vy[..m].iter_mut().zip(self.y.iter().zip(ry)) {
                    *v = y - r;
                }
            }
            let state = NodeState {
                x: &mut self.x,
                y: &mut self.y,
                vx: &mut self.vx,
                vy: &mut self.vy,
                base: self.base_len,
            };
            cs.evaluate(comm, &view, state, self.last_dt);
            // the friction increment belongs to the step just taken: a second evaluation
            // before the next step (a relaxation restarting) adds none
            self.last_dt = 0.0;
            // contact forces per owned node, each triangle in ascending partner gid
            let cs = cs.sources();
            self.cfx
                .par_chunks_mut(3 * CHUNK)
                .zip(self.cfy.par_chunks_mut(3 * CHUNK))
                .enumerate()
                .for_each(|(ci, (fx, fy))| {
                    let t0 = ci * CHUNK;
                    for k in 0..fx.len() / 3 {
                        let t = t0 + k;
                        let f = cs.triangle_forces(t);
                        for c in 0..3 {
                            fx[3 * k + c] = f[2 * c];
                            fy[3 * k + c] = f[2 * c + 1];
                        }
                    }
                });
        }
        let t_tri = Instant::now();
        self.timers.contact += (t_tri - t_contact).as_secs_f64();
        // 3. triangles: CST forces, loads, joint slots and contact summed per node in a fixed
        // order, with the residual and its force scale (maxima: exact in any order)
        let [rmax, fmax] = {
            let inp = TriangleInputs {
                geom: &self.geom,
                mats: &self.mats,
                tri_mat: &self.tri_mat,
                delta_t: &self.delta_t,
                x: &self.x,
                y: &self.y,
                tri_mass: &self.geom.mass,
                conditions: &self.conditions,
                slots: &self.joint_slots,
                edge_slot: &self.edge_slot,
                contact: self
                    .contact
                    .is_some()
                    .then_some((&self.cfx[..], &self.cfy[..])),
            };
            self.fx
                .par_chunks_mut(3 * CHUNK)
                .zip(self.fy.par_chunks_mut(3 * CHUNK))
                .enumerate()
                .map(|(ci, (fx, fy))| triangle_pass(&inp, ci * CHUNK, fx, fy))
                .reduce(|| [0.0; 2], |a, b| [a[0].max(b[0]), a[1].max(b[1])])
        };
        let t_asm = Instant::now();
        self.timers.triangles += (t_asm - t_tri).as_secs_f64();
        // ties: the corner forces summed per tie node, whose balance is the residual
        let t_ties = Instant::now();
        let rmax = match self.ties.as_mut() {
            Some(t) => {
                let contact = self
                    .contact
                    .is_some()
                    .then_some((&self.cfx[..], &self.cfy[..]));
                t.sum_forces(comm, &self.fx, &self.fy, contact)
            }
            None => rmax,
        };
        self.timers.ties += t_ties.elapsed().as_secs_f64();
        let t_asm = Instant::now();
        let broke = self.step_events.len();
        let step_events = std::mem::take(&mut self.step_events);
        for ev in step_events.iter().copied() {
            if self.owns_joint(ev.joint) {
                let mut ev = ev;
                ev.at = self.break_context(ev.joint);
                ev.joint = self.joint_gid[ev.joint] as usize;
                self.events.push(ev);
            }
        }
        // the buffer back, emptied (its capacity kept)
        self.step_events = step_events;
        self.step_events.clear();
        // reactions (boundary nodes, in node order)
        for r in self.reaction.iter_mut() {
            *r = [0.0; 2];
        }
        if let Some(t) = &self.ties {
            t.add_reactions(&mut self.reaction);
        }
        for &i in self.supported.iter().filter(|_| self.ties.is_none()) {
            let i = i as usize;
            let (fxv, fyv) = (self.fx[i], self.fy[i]);
            let row = self
                .conditions
                .of_triangle(i / 3)
                .expect("a supported node has a row");
            let (fixed, b) = (row.fixed[i % 3], row.boundary[i % 3]);
            // the support supplies minus the net force on fixed components
            let r = &mut self.reaction[b as usize];
            if !fixed[0].is_nan() {
                r[0] -= fxv;
            }
            if !fixed[1].is_nan() {
                r[1] -= fyv;
            }
        }
        self.residual = [rmax, fmax];
        self.timers.assembly += t_asm.elapsed().as_secs_f64();
        // ties whose traction reached the activation threshold are untied, and the forces
        // evaluated again with their joints (the sums above were over the old tie nodes)
        let t_act = Instant::now();
        let activated = !self.frozen_damage && self.activate_ties(comm);
        self.timers.ties += t_act.elapsed().as_secs_f64();
        if activated {
            return broke + self.compute_forces(comm, time);
        }
        broke
    }

    /// Per owned corner: mass, external force, prescribed velocity and support boundary
    /// (what the tie nodes sum).
    fn corner_conditions(&self) -> CornerData {
        let n = 3 * self.n_tri;
        CornerData {
            mass: (0..n).map(|i| self.node_mass(i)).collect(),
            ext: (0..n).map(|i| self.external_force(i)).collect(),
            fixed: (0..n).map(|i| self.fixed_velocity(i)).collect(),
            boundary: (0..n)
                .map(|i| {
                    self.conditions
                        .of_triangle(i / 3)
                        .map_or(u32::MAX, |r| r.boundary[i % 3])
                })
                .collect(),
        }
    }

    /// Goes back to an activation state of the ties (collective).
    fn reset_ties(&mut self, comm: &Comm, saved: &TieState) {
        let corners = self.corner_conditions();
        let owned: Vec<bool> = (0..self.joints.len()).map(|j| self.owns_joint(j)).collect();
        if let Some(t) = self.ties.as_mut() {
            t.reset(comm, saved, &owned, &corners.view());
        }
        self.clear_tied_slots();
    }

    /// Sets the ties to a restart's state: `tied` and `offset` per local joint (broken joints
    /// untied), `over_strength` the run's count so far (kept on rank 0). Collective.
    pub fn set_tie_state(
        &mut self,
        comm: &Comm,
        tied: &[bool],
        offset: &[[f64; 2]],
        over_strength: u64,
    ) {
        let Some(t) = self.ties.as_ref() else {
            return;
        };
        let activated = (0..tied.len()).filter(|&j| !tied[j] && t.tied[j]).count();
        let any = comm.any(activated > 0);
        let over = if comm.is_root() { over_strength } else { 0 };
        self.reset_ties(
            comm,
            &TieState {
                tied: tied.to_vec(),
                offset: offset.to_vec(),
                activated: 0,
                over_strength: over,
                any_active: any,
            },
        );
        if let Some(t) = self.ties.as_mut() {
            t.activated = (0..tied.len())
                .filter(|&j| {
                    t.tied_at_start(j) && !tied[j] && (self.joint_tri[j][0] as usize) < self.n_tri
                })
                .count() as u64;
        }
    }

    /// Zeroes the slots of tied joints (the joint pass leaves them alone).
    fn clear_tied_slots(&mut self) {
        if let Some(t) = &self.ties {
            for j in (0..self.joints.len()).filter(|&j| t.tied[j]) {
                self.joint_slots[j] = [0.0; 4];
            }
        }
    }

    /// Turns the intact joints into ties (adaptive joints), activated at `fraction` of their
    /// strength (infinite: never, a scene without fracture). Collective.
    pub fn enable_ties(
        &mut self,
        comm: &Comm,
        stars: &crate::stars::VertexStars,
        fraction: f64,
        penalty_free_step: bool,
    ) {
        let corners = self.corner_conditions();
        let corners = corners.view();
        self.ties = Some(Ties::new(
            comm,
            stars,
            &self.joint_gid,
            &self.state.broken,
            fraction,
            &corners,
        ));
        if let Some(t) = self.ties.as_mut() {
            t.penalty_free_step = penalty_free_step;
        }
        self.clear_tied_slots();
        // tied corners of one tie node start together (coincident corners, one velocity)
        let n = 3 * self.n_tri;
        if let Some(t) = self.ties.as_mut() {
            let mut state = vec![0.0; 2 * t.n_owned()];
            for k in 0..t.n_owned() {
                let c = t.representative(k);
                state[2 * k] = self.vx[c];
                state[2 * k + 1] = self.vy[c];
            }
            let v = t.spread(comm, &state);
            for c in 0..n {
                let k = t.node_of(c);
                self.vx[c] = v[2 * k];
                self.vy[c] = v[2 * k + 1];
            }
        }
    }

    /// The traction the continuum carries across every local joint: the mean Cauchy stress
    /// of its two triangles on the joint's current normal (outward of side a) and tangent,
    /// `[sigma_n, tau]` (tension positive; NaN where face A has collapsed). Collective: the
    /// stresses of ghost triangles come from their owners (forward phase), so every rank
    /// holding a joint gets the same numbers.
    pub fn continuum_tractions(&mut self, comm: &Comm) -> Vec<[f64; 2]> {
        self.triangle_stresses(comm);
        let s = &self.stress_buf;
        (0..self.joints.len())
            .map(|j| traction_at(&self.joints, &self.x, &self.y, s, j))
            .collect()
    }

    /// The stress of every owned and joint-ghost triangle (`cst_rotated_stress`), into
    /// `stress_buf` on its corners' entries of three node arrays (sxx, syy, sxy); ghosts' from
    /// their owners (forward phase, collective: it moves the nodes a joint needs, those of the
    /// ghost's joint edge, so every corner carries its triangle's stress).
    fn triangle_stresses(&mut self, comm: &Comm) {
        let n = self.n_tri;
        let len = self.x.len();
        // the buffer of the last check (every entry a joint reads is written below or
        // forwarded, so none needs clearing)
        let mut s = std::mem::take(&mut self.stress_buf);
        for v in s.iter_mut() {
            v.resize(len, 0.0);
        }
        {
            let [a, b, c] = &mut s;
            a[..3 * n]
                .par_chunks_mut(3 * CHUNK)
                .zip(b[..3 * n].par_chunks_mut(3 * CHUNK))
                .zip(c[..3 * n].par_chunks_mut(3 * CHUNK))
                .enumerate()
                .for_each(|(ci, ((a, b), c))| {
                    for k in 0..a.len() / 3 {
                        let t = ci * CHUNK + k;
                        let xs = [self.x[3 * t], self.x[3 * t + 1], self.x[3 * t + 2]];
                        let ys = [self.y[3 * t], self.y[3 * t + 1], self.y[3 * t + 2]];
                        let m = &self.mats[self.tri_mat[t] as usize];
                        let st = cst_rotated_stress(&self.geom.inv0[t], m, xs, ys, self.delta_t[t]);
                        a[3 * k..3 * k + 3].fill(st[0]);
                        b[3 * k..3 * k + 3].fill(st[1]);
                        c[3 * k..3 * k + 3].fill(st[2]);
                    }
                });
            self.halo.forward_fields(comm, &mut [a, b, c]);
        }
        self.stress_buf = s;
    }

    /// The continuum traction across every tied joint (the mean stress of its two
    /// triangles on the joint's current normal and tangent); joints at or above the
    /// activation threshold are untied on every rank that holds them. Returns whether any
    /// joint anywhere was activated. Collective where ties exist.
    fn activate_ties(&mut self, comm: &Comm) -> bool {
        let Some(fraction) = self.ties.as_ref().map(|t| t.fraction) else {
            return false;
        };
        if !fraction.is_finite() {
            return false;
        }
        self.triangle_stresses(comm);
        let s = &self.stress_buf;
        let tied = &self.ties.as_ref().expect("ties").tied[..];
        let nj = self.joints.len();
        let (jt, jg, x, y) = (&self.joint_tri, &self.joints, &self.x, &self.y);
        let (mats, intact, jmat) = (&self.joint_mats, &self.joint_intact, &self.joint_mat);
        let n = self.n_tri;
        let found: Vec<(usize, [f64; 2], bool, bool)> = (0..nj.div_ceil(CHUNK))
            .into_par_iter()
            .flat_map_iter(|ci| {
                let mut out = Vec::new();
                for j in ci * CHUNK..((ci + 1) * CHUNK).min(nj) {
                    if !tied[j] {
                        continue;
                    }
                    let [sn, tau] = traction_at(jg, x, y, s, j);
                    if sn.is_nan() {
                        continue;
                    }
                    let k = jmat[j] as usize;
                    let (m, tan_phi) = (&mats[k], intact[k].tan_phi);
                    if let Some((off, over)) =
                        activation_offset(m, tan_phi, jg.h[j], sn, tau, fraction)
                    {
                        out.push((j, off, over, (jt[j][0] as usize) < n));
                    }
                }
                out
            })
            .collect();
        if !comm.any(!found.is_empty()) {
            return false;
        }
        let corners = self.corner_conditions();
        let corners = corners.view();
        if let Some(t) = self.ties.as_mut() {
            t.activate(comm, &found, &corners);
        }
        true
    }

    /// One damped central-difference step of `dt` with the forces of `compute_forces`:
    /// `v += (f - mu v) dt / m`, `x += v dt`; prescribed components move at their velocity.
    pub fn advance(&mut self, comm: &Comm, dt: f64) {
        let t0 = Instant::now();
        self.steps += 1;
        self.last_dt = dt;
        let n3 = 3 * self.n_tri;
        let mu = self.settings.damping;
        let contact = self
            .contact
            .is_some()
            .then_some((&self.cfx[..], &self.cfy[..]));
        if let Some(t) = self.ties.as_mut() {
            let w = t.update(
                comm,
                [
                    &mut self.x[..n3],
                    &mut self.y[..n3],
                    &mut self.vx[..n3],
                    &mut self.vy[..n3],
                ],
                mu,
                dt,
            );
            self.energy.external_work += w[0];
            self.energy.damping += w[1];
            self.energy.contact_work += w[2];
            self.timers.integration += t0.elapsed().as_secs_f64();
            return;
        }
        let (fx, fy, tri_mass, conditions) =
            (&self.fx, &self.fy, &self.geom.mass, &self.conditions);
        // node ranges of CHUNK triangles in parallel; their works summed in range order (the
        // same sums whatever the thread count)
        let works: Vec<[f64; 3]> = self.x[..n3]
            .par_chunks_mut(3 * CHUNK)
            .zip(self.y[..n3].par_chunks_mut(3 * CHUNK))
            .zip(self.vx[..n3].par_chunks_mut(3 * CHUNK))
            .zip(self.vy[..n3].par_chunks_mut(3 * CHUNK))
            .enumerate()
            .map(|(ci, (((x, y), vx), vy))| {
                let r = 3 * ci * CHUNK..3 * ci * CHUNK + x.len();
                let part = UpdateInputs {
                    first: ci * CHUNK,
                    tri_mass,
                    conditions,
                    fx: &fx[r.clone()],
                    fy: &fy[r.clone()],
                    contact: contact.map(|(cx, cy)| (&cx[r.clone()], &cy[r.clone()])),
                };
                central_difference_update(&part, Motion { x, y, vx, vy }, mu, dt)
            })
            .collect();
        for w in works {
            self.energy.external_work += w[0];
            self.energy.damping += w[1];
            self.energy.contact_work += w[2];
        }
        self.timers.integration += t0.elapsed().as_secs_f64();
    }

    /// Global relative residual: largest unbalanced free-node force over the largest internal
    /// force (maxima are exact, so the value does not depend on the rank count).
    pub fn relative_residual(&self, comm: &Comm) -> f64 {
        let r = comm.max(self.residual[0]);
        let f = comm.max(self.residual[1]).max(self.force_floor);
        if f > 0.0 {
            r / f
        } else if r > 0.0 {
            f64::INFINITY
        } else {
            0.0
        }
    }

    /// Global reaction force on boundary `b` from the last force evaluation.
    pub fn boundary_reaction(&self, comm: &Comm, b: usize) -> [f64; 2] {
        let mut r = self.reaction[b];
        comm.sum_slice(&mut r);
        r
    }

    /// Global energies at the current state.
    pub fn energies(&mut self, comm: &Comm) -> MechanicalEnergy {
        let n = self.n_tri;
        let mats = Assignment::indexed(&self.mats, &self.tri_mat).expect("materials");
        let mut buf = vec![0.0; n];
        let el = triangle_energies(
            &self.geom,
            mats,
            Coords {
                x: &self.x[..3 * n],
                y: &self.y[..3 * n],
            },
            Some(&self.delta_t),
            &mut buf,
        );
        let mut jb = vec![0.0; self.joints.len()];
        joint_energies(
            &self.joints,
            Assignment::indexed(&self.joint_mats, &self.joint_mat).expect("joint materials"),
            Coords {
                x: &self.x,
                y: &self.y,
            },
            &self.state,
            &mut jb,
        );
        // owned joints only (cut joints are held by both ranks)
        let je: f64 = jb
            .iter()
            .enumerate()
            .filter(|&(j, _)| self.owns_joint(j))
            .map(|(_, e)| e)
            .sum();
        let ke = kinetic_energy(&self.geom.mass, &self.vx[..3 * n], &self.vy[..3 * n]);
        let mut s = [
            ke,
            el,
            je,
            self.energy.external_work,
            self.energy.damping,
            self.energy.contact_work,
        ];
        comm.sum_slice(&mut s);
        MechanicalEnergy {
            kinetic: s[0],
            elastic: s[1],
            joint: s[2],
            external_work: s[3],
            damping: s[4],
            contact_work: s[5],
        }
    }

    /// Computes the stress and strain of every owned triangle (for output).
    pub fn update_fields(&mut self) {
        let n = self.n_tri;
        let mats = Assignment::indexed(&self.mats, &self.tri_mat).expect("materials");
        let mut fx = vec![0.0; 3 * n];
        let mut fy = vec![0.0; 3 * n];
        let [s0, s1, s2, s3] = &mut self.stress;
        let [e0, e1, e2] = &mut self.strain;
        for v in [
            &mut *s0, &mut *s1, &mut *s2, &mut *s3, &mut *e0, &mut *e1, &mut *e2,
        ] {
            v.resize(n, 0.0);
        }
        triangle_forces(
            &self.geom,
            mats,
            Coords {
                x: &self.x[..3 * n],
                y: &self.y[..3 * n],
            },
            Some(&self.delta_t),
            Forces {
                fx: &mut fx,
                fy: &mut fy,
            },
            Some(TriangleFields {
                sxx: s0,
                syy: s1,
                sxy: s2,
                szz: s3,
                exx: e0,
                eyy: e1,
                exy: e2,
            }),
        );
    }

    /// Damage per owned triangle: the largest damage of the joints on its edges.
    pub fn triangle_damage(&self) -> Vec<f64> {
        self.tri_edge_joint
            .iter()
            .map(|e| {
                e.iter()
                    .filter(|&&j| j != u32::MAX)
                    .map(|&j| {
                        if self.state.broken[j as usize] {
                            1.0
                        } else {
                            self.state.damage[j as usize]
                        }
                    })
                    .fold(0.0, f64::max)
            })
            .collect()
    }

    /// Normal opening (m) of local joint `j` at end `end` (0: nodes a0/b0, 1: a1/b1) at the
    /// current positions: positive apart, negative where the faces overlap (touch).
    pub fn joint_end_opening(&self, j: usize, end: usize) -> f64 {
        let nd = self.joints.nodes[j].map(|i| i as usize);
        let (dx, dy) = (self.x[nd[1]] - self.x[nd[0]], self.y[nd[1]] - self.y[nd[0]]);
        let len = dx.hypot(dy);
        if len <= 0.0 {
            return 0.0;
        }
        // side a's edge runs counter-clockwise: its outward normal is (dy, -dx) / len
        let (a, b) = (nd[end], nd[2 + end]);
        ((self.x[b] - self.x[a]) * dy - (self.y[b] - self.y[a]) * dx) / len
    }

    /// The context of a breakage of owned local joint `j` at the current positions: the heat
    /// step, the joint's initial ends, and its side-a triangle's temperature and stress
    /// resolved on the joint (the joint has just released; the triangle still carries what it
    /// transmitted in this evaluation).
    fn break_context(&self, j: usize) -> BreakContext {
        let nd = self.joints.nodes[j].map(|i| i as usize);
        let t = self.joint_tri[j][0] as usize;
        let xs = [self.x[3 * t], self.x[3 * t + 1], self.x[3 * t + 2]];
        let ys = [self.y[3 * t], self.y[3 * t + 1], self.y[3 * t + 2]];
        let r = cst_response(
            &self.geom.inv0[t],
            self.geom.area[t],
            &self.mats[self.tri_mat[t] as usize],
            xs,
            ys,
            self.delta_t[t],
        );
        let (dx, dy) = (self.x[nd[1]] - self.x[nd[0]], self.y[nd[1]] - self.y[nd[0]]);
        let [sxx, syy, sxy, _] = r.stress;
        // counter-clockwise triangles: the outward normal of face A is (ty, -tx)
        let [sigma_n, tau] = resolve_on_edge([sxx, syy, sxy], dx, dy, 1.0);
        let tau = tau.abs();
        BreakContext {
            heat_step: self.heat_step,
            end0: [self.x0[nd[0]], self.y0[nd[0]]],
            end1: [self.x0[nd[1]], self.y0[nd[1]]],
            temperature: self.reference_temperature + self.delta_t[t],
            sigma_n,
            tau,
            grain_boundary: self.joint_on_grain_boundary(j),
        }
    }

    /// Displacements of owned nodes.
    pub fn displacement(&self) -> Vec<[f64; 2]> {
        (0..3 * self.n_tri)
            .map(|i| [self.x[i] - self.x0[i], self.y[i] - self.y0[i]])
            .collect()
    }

    /// Node entries of owned and joint-ghost triangles; contact ghosts follow them.
    pub fn base_len(&self) -> usize {
        self.base_len
    }

    /// The state an equilibrium or a mechanical step changes, to go back to (a heat step
    /// taken again shorter after a burst of breakage). Local: no communication.
    pub fn snapshot(&self) -> MechanicalSnapshot {
        // owned and joint-ghost nodes (contact ghosts come again with the contact rebuild)
        let n = self.base_len;
        MechanicalSnapshot {
            x: self.x[..n].to_vec(),
            y: self.y[..n].to_vec(),
            vx: self.vx[..n].to_vec(),
            vy: self.vy[..n].to_vec(),
            state: self.state.clone(),
            events: self.events.len(),
            steps: self.steps,
            heat_step: (self.heat_step, self.heat_step_time),
            energy: self.energy,
            contact_history: self.contact.as_ref().map(|c| c.history_rows()),
            ties: self.ties.as_ref().map(|t| t.state()),
        }
    }

    /// Goes back to `s` (taken from this problem): positions, velocities, joint damage and
    /// breakage, crack events, counters, energies and contact friction history (the contact
    /// participants and candidates are rebuilt at the next evaluation).
    pub fn restore_snapshot(&mut self, comm: &Comm, s: &MechanicalSnapshot) {
        if let Some(state) = &s.ties {
            self.reset_ties(comm, state);
        }
        let n = s.x.len();
        self.x[..n].copy_from_slice(&s.x);
        self.y[..n].copy_from_slice(&s.y);
        self.vx[..n].copy_from_slice(&s.vx);
        self.vy[..n].copy_from_slice(&s.vy);
        self.state.clone_from(&s.state);
        self.events.truncate(s.events);
        self.steps = s.steps;
        (self.heat_step, self.heat_step_time) = s.heat_step;
        self.energy = s.energy;
        if let (Some(c), Some(rows)) = (self.contact.as_mut(), s.contact_history.as_ref()) {
            c.restore_history(rows);
        }
    }

    /// Global ids of broken joints held by this rank (owned ones).
    pub fn broken_owned(&self) -> Vec<u64> {
        (0..self.joints.len())
            .filter(|&j| self.state.broken[j] && self.owns_joint(j))
            .map(|j| self.joint_gid[j])
            .collect()
    }
}

/// `[sigma_n, tau]` across local joint `j` from the triangle stresses `s` (see
/// `continuum_tractions`).
#[inline]
fn traction_at(
    joints: &JointGeometry,
    x: &[f64],
    y: &[f64],
    s: &[Vec<f64>; 3],
    j: usize,
) -> [f64; 2] {
    // the stresses on the joint's own corners (those a ghost triangle's forward phase moves)
    let nd = joints.nodes[j];
    let (ta, tb) = (nd[0] as usize, nd[3] as usize);
    let sxx = 0.5 * (s[0][ta] + s[0][tb]);
    let syy = 0.5 * (s[1][ta] + s[1][tb]);
    let sxy = 0.5 * (s[2][ta] + s[2][tb]);
    let (n0, n1) = (nd[0] as usize, nd[1] as usize);
    let (dx, dy) = (x[n1] - x[n0], y[n1] - y[n0]);
    resolve_on_edge([sxx, syy, sxy], dx, dy, joints.orient[j])
}

/// The stress `[sxx, syy, sxy]` resolved on an edge along `(dx, dy)` (face A of a joint, whose
/// outward normal is `orient (ty, -tx)`): `[sigma_n, tau]`, tension positive, `tau` along the
/// edge; NaN for an edge of no length.
#[inline]
fn resolve_on_edge(s: [f64; 3], dx: f64, dy: f64, orient: f64) -> [f64; 2] {
    let [sxx, syy, sxy] = s;
    let l = dx.hypot(dy);
    if l <= 0.0 {
        return [f64::NAN; 2];
    }
    let (tx, ty) = (dx / l, dy / l);
    let (nx, ny) = (orient * ty, -orient * tx);
    let (fx, fy) = (sxx * nx + sxy * ny, sxy * nx + syy * ny);
    [fx * nx + fy * ny, fx * tx + fy * ty]
}
