//! Intact joints as ties (`fracture.joints = "adaptive"`): the corners of a vertex that are
//! joined through intact, not yet activated joints share one displacement, as the thermal
//! binding shares one temperature, so the intact rock is the CST continuum itself, with no
//! joint penalty in its stiffness or its stable step. A joint is *activated* (its corners
//! unbound, the seed's joint law put on it) when the traction the continuum carries across
//! it reaches `fraction` of its strength; the law then starts from that traction (an offset
//! of its opening and slip, [`activation_offset`]), so the force it transmits does not jump.
//!
//! A *tie node* is a group of corners at a vertex; its id is its lowest global corner id and
//! it belongs to the rank of that corner, exactly as a thermal node (`crate::thermal_lists`
//! builds both from vertex stars: here the "broken" ends of the stars are the untied ones).
//! Per explicit step: the corner forces of a tie node are summed in ascending global corner id
//! (reverse phase for corners on other ranks), the node is advanced once by the central
//! difference, and its new state is copied onto its corners (forward phase): bitwise the same
//! on any rank count. The Newton path solves for the tie nodes' displacements.
//!
//! Activation is decided by every rank that holds the joint from the same forwarded stresses
//! (the same answer on every rank), and the owner sends the ids to the ranks that share its
//! vertex stars (`comm::exchange`), which split their tie nodes there: cost in proportion to
//! the joints that changed plus one rebuild of the rank's tie lists.

use super::material::JointMaterial;
use crate::comm::exchange::exchange_ids;
use crate::comm::{Comm, Halo};
use crate::stars::VertexStars;
use crate::thermal_lists::{thermal_lists, ThermalLists};

/// The activation state of the ties, to go back to (`Ties::reset`): tied and offset per local
/// joint, this rank's counters, and whether any joint anywhere is active.
#[derive(Clone, Debug, PartialEq)]
pub struct TieState {
    pub tied: Vec<bool>,
    pub offset: Vec<[f64; 2]>,
    pub activated: u64,
    pub over_strength: u64,
    pub any_active: bool,
}

/// Per owned corner: mass, external force, prescribed velocity, support boundary (owned
/// arrays; [`CornerData::view`] lends them as [`CornerConditions`]).
pub struct CornerData {
    pub mass: Vec<f64>,
    pub ext: Vec<[f64; 2]>,
    pub fixed: Vec<[f64; 2]>,
    pub boundary: Vec<u32>,
}

impl CornerData {
    pub fn view(&self) -> CornerConditions<'_> {
        CornerConditions {
            mass: &self.mass,
            ext: &self.ext,
            fixed: &self.fixed,
            boundary: &self.boundary,
        }
    }
}

/// Loads and supports of each owned corner (set-up data the tie nodes sum).
pub struct CornerConditions<'a> {
    pub mass: &'a [f64],
    pub ext: &'a [[f64; 2]],
    /// Prescribed velocity per component (NaN: free).
    pub fixed: &'a [[f64; 2]],
    /// Boundary of the corner's support (`u32::MAX`: none).
    pub boundary: &'a [u32],
}

/// The ties of a subdomain.
pub struct Ties {
    /// Activation at this fraction of the joint's strength.
    pub fraction: f64,
    stars: VertexStars,
    /// The stars as the ties began (pre-cracks untied), to go back to (`reset`).
    initial_stars: VertexStars,
    lists: ThermalLists,
    halo: Halo,
    joint_gid: Vec<u64>,
    /// Per local joint: intact and tied (not activated, not broken).
    pub tied: Vec<bool>,
    /// Per local joint: the opening and slip (m) its law starts from (set at activation).
    pub offset: Vec<[f64; 2]>,
    /// Per local joint: tied when the ties began (not a pre-crack).
    tied_at_start: Vec<bool>,
    /// Per owned tie node: summed mass, member count (the damping `mu` acts per corner),
    /// summed external force, prescribed velocity (the first prescribed member's, in corner
    /// id order) and that member's support boundary.
    mass: Vec<f64>,
    members: Vec<f64>,
    ext: Vec<[f64; 2]>,
    fixed: Vec<[f64; 2]>,
    boundary: Vec<u32>,
    /// Per owned tie node: the summed force and contact force of the last evaluation.
    force: Vec<[f64; 2]>,
    cforce: Vec<[f64; 2]>,
    recv: Vec<f64>,
    values: Vec<f64>,
    /// Joints this rank owns that were activated, and of them those activated at or above
    /// their strength (a load step too big for the fraction to catch them before the peak).
    pub activated: u64,
    pub over_strength: u64,
    /// Some joint anywhere is activated (global): its penalty then enters the stable step.
    pub any_active: bool,
    /// The stable step leaves the penalty out while no joint is activated (quasi-static
    /// runs, whose relaxation shortens its step at the first activation, and scenes without
    /// fracture); dynamic runs with fracture keep the penalty's step throughout.
    pub penalty_free_step: bool,
    /// The stable step changed (the first activation) since the last `take_step_change`.
    step_changed: bool,
    /// Counts the changes of the tie nodes (a Newton system built for other tie nodes is
    /// built again).
    pub version: u64,
}

/// Width of a tie node's forwarded state: x, y, vx, vy.
const STATE: usize = 4;

impl Ties {
    /// Ties over every intact joint of the rank holding `stars` (its joints `joint_gid`,
    /// ascending, `broken` per local joint). Collective (neighbours).
    pub fn new(
        comm: &Comm,
        stars: &VertexStars,
        joint_gid: &[u64],
        broken: &[bool],
        fraction: f64,
        corners: &CornerConditions<'_>,
    ) -> Ties {
        let mut stars = stars.clone();
        let gone: Vec<u64> = joint_gid
            .iter()
            .zip(broken)
            .filter(|&(_, &b)| b)
            .map(|(&g, _)| g)
            .collect();
        let touched = stars.mark_broken(&gone);
        stars.rebind(&touched);
        let lists = thermal_lists(joint_gid, &stars);
        let mut t = Ties {
            fraction,
            halo: Halo::new(lists.neighbours.clone()),
            lists,
            initial_stars: stars.clone(),
            stars,
            joint_gid: joint_gid.to_vec(),
            tied: broken.iter().map(|&b| !b).collect(),
            tied_at_start: broken.iter().map(|&b| !b).collect(),
            offset: vec![[0.0; 2]; broken.len()],
            mass: Vec::new(),
            members: Vec::new(),
            ext: Vec::new(),
            fixed: Vec::new(),
            boundary: Vec::new(),
            force: Vec::new(),
            cforce: Vec::new(),
            recv: Vec::new(),
            values: Vec::new(),
            activated: 0,
            over_strength: 0,
            any_active: false,
            penalty_free_step: true,
            step_changed: false,
            version: 0,
        };
        t.gather_conditions(comm, corners);
        t
    }

    /// Whether local joint `j` was tied when the ties began (a pre-crack was not).
    pub fn tied_at_start(&self, j: usize) -> bool {
        self.tied_at_start[j]
    }

    /// The activation state (see [`TieState`]).
    pub fn state(&self) -> TieState {
        TieState {
            tied: self.tied.clone(),
            offset: self.offset.clone(),
            activated: self.activated,
            over_strength: self.over_strength,
            any_active: self.any_active,
        }
    }

    /// Owned tie nodes.
    pub fn n_owned(&self) -> usize {
        self.lists.n_owned_tnodes
    }

    /// Local tie nodes (owned, then ghosts).
    pub fn n_local(&self) -> usize {
        self.lists.tnode_gid.len()
    }

    /// Local tie node of owned corner `c`.
    #[inline]
    pub fn node_of(&self, c: usize) -> usize {
        self.lists.corner_tnode[c] as usize
    }

    /// The owned corner that represents owned tie node `k` (its lowest corner, always local).
    #[inline]
    pub fn representative(&self, k: usize) -> usize {
        self.lists.slot_src[self.lists.slot_ptr[k] as usize] as usize
    }

    /// Corners (local and received) of owned tie node `k`.
    pub fn member_count(&self, k: usize) -> usize {
        (self.lists.slot_ptr[k + 1] - self.lists.slot_ptr[k]) as usize
    }

    /// Prescribed velocity of owned tie node `k` (NaN: free).
    pub fn fixed(&self, k: usize) -> [f64; 2] {
        self.fixed[k]
    }

    pub fn external(&self, k: usize) -> [f64; 2] {
        self.ext[k]
    }

    /// Summed force and contact force of owned tie node `k` at the last evaluation.
    pub fn force(&self, k: usize) -> [f64; 2] {
        self.force[k]
    }
    pub fn contact_force(&self, k: usize) -> [f64; 2] {
        self.cforce[k]
    }

    /// Sums per owned tie node of per-corner fields (`fields[f][c]`, owned corners) over its
    /// members in ascending global corner id; `out[k * nf + f]`. Collective (reverse phase).
    pub fn sum_fields(&mut self, comm: &Comm, fields: &[&[f64]], out: &mut Vec<f64>) {
        let nf = fields.len();
        let nc = self.lists.corner_tnode.len();
        self.recv.resize(self.halo.reverse_recv_total() * nf, 0.0);
        self.halo.reverse_fields(comm, fields, &mut self.recv);
        let no = self.n_owned();
        out.clear();
        out.resize(no * nf, 0.0);
        if let [fx, fy] = fields {
            // the step's case: two fields
            let recv = &self.recv;
            let at = |f: &[f64], s: usize, o: usize| {
                if s < nc {
                    f[s]
                } else {
                    recv[(s - nc) * 2 + o]
                }
            };
            for k in 0..no {
                let lo = self.lists.slot_ptr[k] as usize;
                let hi = self.lists.slot_ptr[k + 1] as usize;
                let (mut sx, mut sy) = (0.0, 0.0);
                for &s in &self.lists.slot_src[lo..hi] {
                    sx += at(fx, s as usize, 0);
                    sy += at(fy, s as usize, 1);
                }
                out[2 * k] = sx;
                out[2 * k + 1] = sy;
            }
            return;
        }
        for k in 0..no {
            let lo = self.lists.slot_ptr[k] as usize;
            let hi = self.lists.slot_ptr[k + 1] as usize;
            for &s in &self.lists.slot_src[lo..hi] {
                let s = s as usize;
                for f in 0..nf {
                    out[k * nf + f] += if s < nc {
                        fields[f][s]
                    } else {
                        self.recv[(s - nc) * nf + f]
                    };
                }
            }
        }
    }

    /// Gathers the owned tie nodes' masses, loads and supports from their corners.
    fn gather_conditions(&mut self, comm: &Comm, c: &CornerConditions<'_>) {
        let nc = self.lists.corner_tnode.len();
        let col = |f: &dyn Fn(usize) -> f64| -> Vec<f64> { (0..nc).map(f).collect() };
        let fields = [
            col(&|i| c.mass[i]),
            col(&|i| c.ext[i][0]),
            col(&|i| c.ext[i][1]),
            col(&|i| c.fixed[i][0]),
            col(&|i| c.fixed[i][1]),
            col(&|i| c.boundary[i] as f64),
        ];
        let refs: Vec<&[f64]> = fields.iter().map(|v| &v[..]).collect();
        let nf = refs.len();
        self.recv.resize(self.halo.reverse_recv_total() * nf, 0.0);
        self.halo.reverse_fields(comm, &refs, &mut self.recv);
        let no = self.n_owned();
        self.mass = vec![0.0; no];
        self.members = vec![0.0; no];
        self.ext = vec![[0.0; 2]; no];
        self.fixed = vec![[f64::NAN; 2]; no];
        self.boundary = vec![u32::MAX; no];
        for k in 0..no {
            let lo = self.lists.slot_ptr[k] as usize;
            let hi = self.lists.slot_ptr[k + 1] as usize;
            for &s in &self.lists.slot_src[lo..hi] {
                let s = s as usize;
                let v: [f64; 6] = std::array::from_fn(|f| {
                    if s < nc {
                        refs[f][s]
                    } else {
                        self.recv[(s - nc) * nf + f]
                    }
                });
                self.mass[k] += v[0];
                self.members[k] += 1.0;
                self.ext[k][0] += v[1];
                self.ext[k][1] += v[2];
                for d in 0..2 {
                    if self.fixed[k][d].is_nan() && !v[3 + d].is_nan() {
                        self.fixed[k][d] = v[3 + d];
                        if self.boundary[k] == u32::MAX {
                            self.boundary[k] = v[5] as u32;
                        }
                    }
                }
            }
        }
        self.force = vec![[0.0; 2]; no];
        self.cforce = vec![[0.0; 2]; no];
    }

    /// Sums the corner forces `fx`, `fy` (and contact forces) onto the owned tie nodes;
    /// returns the largest unbalanced free component (the residual's numerator). Collective.
    pub fn sum_forces(
        &mut self,
        comm: &Comm,
        fx: &[f64],
        fy: &[f64],
        contact: Option<(&[f64], &[f64])>,
    ) -> f64 {
        let mut out = std::mem::take(&mut self.values);
        match contact {
            Some((cx, cy)) => self.sum_fields(comm, &[fx, fy, cx, cy], &mut out),
            None => self.sum_fields(comm, &[fx, fy], &mut out),
        }
        let nf = if contact.is_some() { 4 } else { 2 };
        let mut rmax = 0.0f64;
        for k in 0..self.n_owned() {
            let f = [out[nf * k], out[nf * k + 1]];
            self.force[k] = f;
            self.cforce[k] = match contact {
                Some(_) => [out[nf * k + 2], out[nf * k + 3]],
                None => [0.0; 2],
            };
            for (fd, fixed) in f.iter().zip(self.fixed[k]) {
                if fixed.is_nan() {
                    rmax = rmax.max(fd.abs());
                }
            }
        }
        self.values = out;
        rmax
    }

    /// Reactions of the supports from the last sums: minus the net force on every prescribed
    /// component, per boundary (local sums).
    pub fn add_reactions(&self, reaction: &mut [[f64; 2]]) {
        for k in 0..self.n_owned() {
            let b = self.boundary[k];
            if b == u32::MAX {
                continue;
            }
            let r = &mut reaction[b as usize];
            for ((rd, fixed), fd) in r.iter_mut().zip(self.fixed[k]).zip(self.force[k]) {
                if !fixed.is_nan() {
                    *rd -= fd;
                }
            }
        }
    }

    /// One damped central-difference step of every owned tie node with the summed forces
    /// (`v += (F - n mu v) dt / M`, `x += v dt`, prescribed components at their velocity),
    /// then its state onto every corner (collective: forward phase). `x`..`vy`: owned corners.
    /// Returns the work of the loads, the damping and the contact work (local sums).
    pub fn update(&mut self, comm: &Comm, state: [&mut [f64]; 4], mu: f64, dt: f64) -> [f64; 3] {
        let [x, y, vx, vy] = state;
        let (mut work, mut damp, mut cwork) = (0.0, 0.0, 0.0);
        let nl = self.n_local();
        let mut vals = std::mem::take(&mut self.values);
        vals.clear();
        vals.resize(STATE * nl, 0.0);
        for k in 0..self.n_owned() {
            let c = self.representative(k);
            let (m, mu_k) = (self.mass[k], mu * self.members[k]);
            let mut p = [x[c], y[c]];
            let mut v = [vx[c], vy[c]];
            for d in 0..2 {
                let (f, fixed, ext, fc) = (
                    self.force[k][d],
                    self.fixed[k][d],
                    self.ext[k][d],
                    self.cforce[k][d],
                );
                if fixed.is_nan() {
                    let v_old = v[d];
                    v[d] += (f - mu_k * v[d]) * dt / m;
                    let vm = 0.5 * (v_old + v[d]);
                    work += ext * vm * dt;
                    damp += mu_k * vm * vm * dt;
                    cwork += fc * vm * dt;
                } else {
                    v[d] = fixed;
                    work -= (f - ext) * fixed * dt;
                    cwork += fc * fixed * dt;
                }
                p[d] += v[d] * dt;
            }
            vals[STATE * k..STATE * k + STATE].copy_from_slice(&[p[0], p[1], v[0], v[1]]);
        }
        self.halo.forward(comm, &mut vals, STATE);
        for c in 0..x.len() {
            let k = self.node_of(c);
            let s = &vals[STATE * k..STATE * k + STATE];
            (x[c], y[c], vx[c], vy[c]) = (s[0], s[1], s[2], s[3]);
        }
        self.values = vals;
        [work, damp, cwork]
    }

    /// Moves every prescribed component of the owned tie nodes by its velocity times
    /// `dt * fraction` and copies the positions onto the corners (collective).
    pub fn move_supports(
        &mut self,
        comm: &Comm,
        x: &mut [f64],
        y: &mut [f64],
        dt: f64,
        fraction: f64,
    ) {
        let mut du = vec![0.0; 2 * self.n_owned()];
        for k in 0..self.n_owned() {
            for d in 0..2 {
                if !self.fixed[k][d].is_nan() {
                    du[2 * k + d] = self.fixed[k][d] * dt * fraction;
                }
            }
        }
        self.displace(comm, &du, x, y);
    }

    /// Adds the displacement `du` of the owned tie nodes (x, y per node) to the positions of
    /// every corner of theirs, on every rank (collective: forward phase).
    pub fn displace(&mut self, comm: &Comm, du: &[f64], x: &mut [f64], y: &mut [f64]) {
        let d = self.spread(comm, du);
        for c in 0..x.len() {
            let k = self.node_of(c);
            x[c] += d[2 * k];
            y[c] += d[2 * k + 1];
        }
    }

    /// Values of the owned tie nodes (two per node) onto the ghosts too: `2 * n_local`
    /// values (collective).
    pub fn spread(&mut self, comm: &Comm, owned: &[f64]) -> Vec<f64> {
        let mut d = vec![0.0; 2 * self.n_local()];
        d[..owned.len()].copy_from_slice(owned);
        self.halo.forward(comm, &mut d, 2);
        d
    }

    /// Unties the joints `activated` (local id, the offset its law starts from, at or above
    /// its strength, owned here); those this rank owns are sent to the ranks that share their vertex stars,
    /// and every rank splits its tie nodes there and rebuilds its tie lists. Collective: every
    /// rank calls it when any rank activated a joint.
    pub fn activate(
        &mut self,
        comm: &Comm,
        activated: &[(usize, [f64; 2], bool, bool)],
        corners: &CornerConditions<'_>,
    ) {
        let mut own = Vec::new();
        for &(j, off, over, owned) in activated {
            if !self.tied[j] {
                continue;
            }
            self.tied[j] = false;
            self.offset[j] = off;
            if owned {
                own.push(self.joint_gid[j]);
                self.activated += 1;
                self.over_strength += over as u64;
            }
        }
        self.untie(comm, &own, corners);
        self.step_changed |= !self.any_active;
        self.any_active = true;
    }

    /// Whether the stable step changed since the last call (a joint was activated for the
    /// first time: its penalty now stiffens the nodes).
    pub fn take_step_change(&mut self) -> bool {
        std::mem::take(&mut self.step_changed)
    }

    /// Joints broken (global ids this rank owns) leave their tie nodes too: a broken joint is
    /// never tied. Collective.
    pub fn untie(&mut self, comm: &Comm, owned_gids: &[u64], corners: &CornerConditions<'_>) {
        let (own, send) = crate::bookkeeping::addressed_in(&self.stars, owned_gids);
        let received = exchange_ids(comm, &self.stars.neighbours, &send);
        let mut all = own;
        all.extend(received.into_iter().flatten());
        for &g in &all {
            if let Ok(j) = self.joint_gid.binary_search(&g) {
                self.tied[j] = false;
            }
        }
        let touched = self.stars.mark_broken(&all);
        self.stars.rebind(&touched);
        self.lists = thermal_lists(&self.joint_gid, &self.stars);
        self.halo = Halo::new(self.lists.neighbours.clone());
        self.gather_conditions(comm, corners);
        self.version += 1;
    }

    /// Goes back to an earlier activation state (`tied`, `offset` per local joint and the
    /// counters): the ties are bound again from the initial stars and every untied joint this
    /// rank owns (`owned`) is untied again on every rank that shares its stars. Collective.
    pub fn reset(
        &mut self,
        comm: &Comm,
        saved: &TieState,
        owned: &[bool],
        corners: &CornerConditions<'_>,
    ) {
        let (tied, any) = (&saved.tied, saved.any_active);
        self.stars = self.initial_stars.clone();
        self.tied.copy_from_slice(tied);
        self.offset.copy_from_slice(&saved.offset);
        (self.activated, self.over_strength, self.any_active) =
            (saved.activated, saved.over_strength, any);
        // a caller's step may be the penalty-free one: have it taken again
        self.step_changed |= any;
        let gids: Vec<u64> = (0..tied.len())
            .filter(|&j| !tied[j] && owned[j])
            .map(|j| self.joint_gid[j])
            .collect();
        self.untie(comm, &gids, corners);
    }

    /// Bytes held.
    pub fn heap_bytes(&self) -> usize {
        fn b<T>(v: &Vec<T>) -> usize {
            v.capacity() * std::mem::size_of::<T>()
        }
        let l = &self.lists;
        b(&l.corner_tnode)
            + b(&l.tnode_gid)
            + b(&l.slot_ptr)
            + b(&l.slot_src)
            + b(&self.tied)
            + b(&self.offset)
            + b(&self.mass)
            + b(&self.members)
            + b(&self.ext)
            + b(&self.fixed)
            + b(&self.boundary)
            + b(&self.force)
            + b(&self.cforce)
            + b(&self.values)
    }
}

/// The largest fraction of its strength an activated joint starts from.
pub const PEAK_START: f64 = 0.999;

/// Whether a tied joint with the continuum traction `sigma_n` (normal, tension positive) and
/// `tau` (shear, along the joint's tangent) across it is activated at `fraction` of its
/// strength, and if so the opening and slip (m) its law starts from, so that it carries that
/// traction at once: on the hardening parabola `f g(u)`, `g(u) = 2u - u^2`, `u = o / o_t`,
/// `o_t = 2 h f_t / p_n` (in compression the penalty `p_n o / h`), and likewise in shear with
/// `f_s = c + max(0, -sigma_n) tan(phi)`. The flag says the traction was at or above the
/// strength (the law then starts at `PEAK_START` of it). `tan_phi`: `tan(m.friction_angle)`.
pub fn activation_offset(
    m: &JointMaterial,
    tan_phi: f64,
    h: f64,
    sigma_n: f64,
    tau: f64,
    fraction: f64,
) -> Option<([f64; 2], bool)> {
    let ft = m.tensile_strength;
    let fs = m.cohesion + (-sigma_n).max(0.0) * tan_phi;
    if sigma_n < fraction * ft && tau.abs() < fraction * fs {
        return None;
    }
    // u with g(u) = r, r in [0, PEAK_START]: a joint found at or over its strength starts
    // just below the peak, so that where its damage begins is decided by the next solve and
    // not by the round-off of the traction it was found with
    let inverse = |r: f64| 1.0 - (1.0 - r.clamp(0.0, PEAK_START)).sqrt();
    let o = if sigma_n >= 0.0 {
        inverse(sigma_n / ft) * 2.0 * h * ft / m.normal_penalty
    } else {
        sigma_n * h / m.normal_penalty
    };
    let s = tau.signum() * inverse(tau.abs() / fs) * 2.0 * h * fs / m.tangential_penalty;
    let over = sigma_n >= ft || tau.abs() >= fs;
    Some(([o, s], over))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::joint::point_law;

    fn granite_joint() -> JointMaterial {
        JointMaterial {
            normal_penalty: 5e12,
            tangential_penalty: 5e12,
            tensile_strength: 8e6,
            cohesion: 20e6,
            friction_angle: 0.6,
            gf_mode1: 30.0,
            gf_mode2: 150.0,
        }
    }

    #[test]
    fn the_offset_carries_the_activation_traction() {
        let m = granite_joint();
        let h = 0.004;
        for (sn, tau) in [(7.3e6, 0.0), (2e6, 19e6), (-5e6, 22e6), (7.9e6, -5e6)] {
            let (off, over) =
                activation_offset(&m, m.friction_angle.tan(), h, sn, tau, 0.9).expect("activated");
            assert!(!over);
            let q = point_law(&m, h, off[0], off[1], 0.0);
            assert!(
                (q.sigma - sn).abs() <= 1e-6 * m.tensile_strength,
                "{sn}: {}",
                q.sigma
            );
            assert!((q.tau - tau).abs() <= 1e-6 * m.cohesion, "{tau}: {}", q.tau);
        }
    }

    #[test]
    fn below_the_fraction_nothing_activates_and_above_the_strength_it_says_so() {
        let m = granite_joint();
        assert!(activation_offset(&m, m.friction_angle.tan(), 0.004, 7.1e6, 1e6, 0.9).is_none());
        assert!(activation_offset(&m, m.friction_angle.tan(), 0.004, -50e6, 30e6, 0.9).is_none());
        let (off, over) =
            activation_offset(&m, m.friction_angle.tan(), 0.004, 9e6, 0.0, 0.9).unwrap();
        assert!(over);
        let q = point_law(&m, 0.004, off[0], off[1], 0.0);
        assert!((q.sigma - PEAK_START * m.tensile_strength).abs() < 1e-6 * m.tensile_strength);
        assert_eq!(q.d_current, 0.0);
    }
}
