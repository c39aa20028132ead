//! The thermal problem of one subdomain: per-triangle conduction matrices, lumped capacities,
//! boundary terms, fixed-temperature nodes, the temperature state and the reusable buffers of a
//! step. Built from a `Subdomain`, thermal materials per region and conditions per boundary.

use super::bc::{BoundaryCondition, TimeFunction};
use super::kernels::{conduction_matrix, corner_heat_rates, gather_slots};
use super::matrix::HeatMatrix;
use crate::comm::{Comm, Halo};
use crate::subdomain::Subdomain;

/// Thermal properties of a region. SI: W/(m K), J/(m^3 K), W/m^3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThermalMaterial {
    pub conductivity: f64,
    /// Volumetric heat capacity `rho c`.
    pub capacity: f64,
    pub source: f64,
}

/// The diagonal of `K + H` per corner (conduction, convection, gap conductance), before it is
/// summed onto the thermal nodes.
fn corner_diagonal(ke: &[[f64; 6]], hl: &[f64], gap_corner: &[u32], gap_coef: &[f64]) -> Vec<f64> {
    let mut d: Vec<f64> = (0..hl.len()).map(|i| ke[i / 3][i % 3] + hl[i]).collect();
    for (&c, &k) in gap_corner.iter().zip(gap_coef) {
        d[c as usize] += k;
    }
    d
}

/// The assembled thermal problem of a subdomain and its state.
pub struct ThermalProblem {
    pub n_triangles: usize,
    pub n_owned: usize,
    pub corner_tnode: Vec<u32>,
    pub tnode_gid: Vec<u64>,
    pub slot_ptr: Vec<u32>,
    pub slot_src: Vec<u32>,
    /// Conduction matrices, one per owned triangle.
    pub ke: Vec<[f64; 6]>,
    /// Lumped convection coefficient per corner, `h L / 2` (W/K).
    pub hl: Vec<f64>,
    /// Lumped heat input per corner: flux, convection ambient and source (W).
    pub q: Vec<f64>,
    /// Heat across broken joints: local corner, partner thermal node, conductance
    /// `h_gap L / 2` (W/K).
    pub gap_corner: Vec<u32>,
    pub gap_partner: Vec<u32>,
    pub gap_coef: Vec<f64>,
    /// Half length of each gap entry's joint, its joint and end (see `Subdomain`), and the
    /// conductances of open and closed (touching) crack faces, W/(m^2 K).
    pub gap_half_length: Vec<f64>,
    pub gap_joint: Vec<u32>,
    pub gap_end: Vec<u8>,
    pub gap_conductance: f64,
    pub contact_conductance: f64,
    /// Lumped capacity per owned thermal node (J/K).
    pub capacity: Vec<f64>,
    /// Lumped heat input `q` summed onto owned thermal nodes (W).
    pub q_node: Vec<f64>,
    /// Assembled diagonal of `K + H` per owned thermal node.
    pub diag_k: Vec<f64>,
    /// Owned fixed-temperature nodes and their prescribed values.
    pub fixed: Vec<(u32, TimeFunction)>,
    pub is_fixed: Vec<bool>,
    /// Temperatures of local thermal nodes (owned, then ghosts).
    pub temperature: Vec<f64>,
    pub halo: Halo,
    /// Counts the changes of `K + H` after set-up (crack closure changing a gap
    /// conductance), so that the implicit solvers know when to assemble their matrix again.
    pub(crate) operator_version: u64,
    /// Owned nodes whose conductance changed since [`take_changed_nodes`](Self::take_changed_nodes).
    changed_nodes: Vec<bool>,
    /// The PETSc matrix of the implicit and steady solves and its preconditioner (built on
    /// their first use; a rebuilt problem, new topology, starts without).
    pub(crate) matrix: Option<HeatMatrix>,
    // reusable buffers
    pub(crate) corner_buf: Vec<f64>,
    pub(crate) recv_buf: Vec<f64>,
    pub(crate) node_buf: Vec<f64>,
}

impl ThermalProblem {
    /// Assembles the problem. `conditions[b]` is the condition on boundary `b` (None:
    /// insulated); where a node lies on several fixed-temperature boundaries, the lowest
    /// boundary index wins. `initial[r]` is the initial temperature of region `r`; a thermal
    /// node takes that of the region of its lowest-id corner.
    pub fn new(
        sub: &Subdomain,
        materials: &[ThermalMaterial],
        conditions: &[Option<BoundaryCondition>],
        initial: &[f64],
        gap_conductance: f64,
    ) -> ThermalProblem {
        let n = sub.n_triangles();
        let mut ke = Vec::with_capacity(n);
        let mut q = vec![0.0; 3 * n];
        let mut hl = vec![0.0; 3 * n];
        let mut cap_corner = vec![0.0; 3 * n];
        for t in 0..n {
            let m = &materials[sub.tri_region[t] as usize];
            let p = [
                sub.node_xy[3 * t],
                sub.node_xy[3 * t + 1],
                sub.node_xy[3 * t + 2],
            ];
            let (k, area) = conduction_matrix(&p, m.conductivity);
            ke.push(k);
            for c in 0..3 {
                cap_corner[3 * t + c] = m.capacity * area / 3.0;
                q[3 * t + c] = m.source * area / 3.0;
            }
        }
        for e in &sub.boundary_edges {
            let t = e.tri as usize;
            let (a, b) = (e.edge as usize, (e.edge as usize + 1) % 3);
            let (pa, pb) = (sub.node_xy[3 * t + a], sub.node_xy[3 * t + b]);
            let half = 0.5 * ((pb[0] - pa[0]).powi(2) + (pb[1] - pa[1]).powi(2)).sqrt();
            match conditions[e.boundary as usize] {
                Some(BoundaryCondition::Flux(f)) => {
                    q[3 * t + a] += f * half;
                    q[3 * t + b] += f * half;
                }
                Some(BoundaryCondition::Convection { h, ambient }) => {
                    for c in [a, b] {
                        hl[3 * t + c] += h * half;
                        q[3 * t + c] += h * ambient * half;
                    }
                }
                _ => {}
            }
        }
        let th = &sub.thermal;
        let n_owned = th.n_owned_tnodes;
        let nt = sub.n_tnodes();
        let halo = Halo::new(th.neighbours.clone());
        // capacities and diagonals are summed onto nodes in `finish_setup` (they need the
        // neighbours' corners)
        let gap_coef: Vec<f64> = th
            .gap_half_length
            .iter()
            .map(|l| gap_conductance * l)
            .collect();
        let diag_corner = corner_diagonal(&ke, &hl, &th.gap_corner, &gap_coef);
        let mut fixed = Vec::new();
        let mut is_fixed = vec![false; n_owned];
        for (i, flag) in is_fixed.iter_mut().enumerate() {
            let bs = &th.tnode_boundary
                [th.tnode_boundary_ptr[i] as usize..th.tnode_boundary_ptr[i + 1] as usize];
            let first_fixed = bs.iter().find_map(|&b| match conditions[b as usize] {
                Some(BoundaryCondition::Temperature(f)) => Some(f),
                _ => None,
            });
            if let Some(f) = first_fixed {
                fixed.push((i as u32, f));
                *flag = true;
            }
        }
        // initial temperature of owned nodes from the region of their lowest corner (always
        // a local corner, by the ownership rule)
        let mut temperature = vec![0.0; nt];
        for (i, t) in temperature.iter_mut().enumerate().take(n_owned) {
            let tri = (th.slot_src[th.slot_ptr[i] as usize] / 3) as usize;
            *t = initial[sub.tri_region[tri] as usize];
        }
        ThermalProblem {
            n_triangles: n,
            n_owned,
            corner_tnode: th.corner_tnode.clone(),
            tnode_gid: th.tnode_gid.clone(),
            slot_ptr: th.slot_ptr.clone(),
            slot_src: th.slot_src.clone(),
            ke,
            hl,
            q,
            gap_corner: th.gap_corner.clone(),
            gap_partner: th.gap_partner.clone(),
            gap_coef,
            gap_half_length: th.gap_half_length.clone(),
            gap_joint: th.gap_joint.clone(),
            gap_end: th.gap_end.clone(),
            gap_conductance,
            contact_conductance: gap_conductance,
            // per corner until `finish_setup` sums them onto the nodes
            capacity: cap_corner,
            q_node: Vec::new(),
            diag_k: diag_corner,
            fixed,
            is_fixed,
            temperature,
            recv_buf: vec![0.0; halo.reverse_recv_total()],
            halo,
            operator_version: 0,
            changed_nodes: vec![false; n_owned],
            matrix: None,
            corner_buf: vec![0.0; 3 * n],
            node_buf: vec![0.0; n_owned],
        }
    }

    /// Finishes set-up collectively: sums capacities and diagonals onto owned nodes (a reverse
    /// each) and sends initial temperatures to ghosts. Must be called once on every rank.
    pub fn finish_setup(&mut self, comm: &Comm, t0: f64) {
        let cap_corner = std::mem::take(&mut self.capacity);
        let diag_corner = std::mem::take(&mut self.diag_k);
        self.capacity = self.gather(comm, &cap_corner);
        self.diag_k = self.gather(comm, &diag_corner);
        let q = std::mem::take(&mut self.q);
        self.q_node = self.gather(comm, &q);
        self.q = q;
        for (i, f) in &self.fixed {
            self.temperature[*i as usize] = f.at(t0);
        }
        self.halo.forward(comm, &mut self.temperature, 1);
    }

    /// Sets the conductance of every gap entry from whether its crack faces touch there
    /// (`closed[k]`: contact conductance, else the gap conductance) and re-assembles the
    /// diagonal (collective).
    pub fn set_crack_closure(&mut self, comm: &Comm, closed: &[bool]) {
        let mut changed = false;
        let before = self.gap_coef.clone();
        for (k, c) in self.gap_coef.iter_mut().enumerate() {
            let h = if closed[k] {
                self.contact_conductance
            } else {
                self.gap_conductance
            };
            let new = h * self.gap_half_length[k];
            changed |= new != *c;
            *c = new;
        }
        if comm.any(changed) {
            self.operator_version += 1;
            // the owned nodes whose conductance changed (through any of their corners)
            let mut flags = vec![0.0; 3 * self.n_triangles];
            for (k, (&c, &old)) in self.gap_corner.iter().zip(&before).enumerate() {
                if old != self.gap_coef[k] {
                    flags[c as usize] = 1.0;
                }
            }
            let hit = self.gather(comm, &flags);
            for (m, h) in self.changed_nodes.iter_mut().zip(hit) {
                *m |= h > 0.0;
            }
        }
        let diag_corner = corner_diagonal(&self.ke, &self.hl, &self.gap_corner, &self.gap_coef);
        self.diag_k = self.gather(comm, &diag_corner);
    }

    /// Reverse-sums per-corner values onto owned nodes in slot order.
    pub(crate) fn gather(&mut self, comm: &Comm, corner_values: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.n_owned];
        self.halo
            .reverse(comm, corner_values, &mut self.recv_buf, 1);
        gather_slots(
            &self.slot_ptr,
            &self.slot_src,
            corner_values,
            &self.recv_buf,
            &mut out,
        );
        out
    }

    /// Net heat rate `R = q - (K + H) T` at every owned node into `node_buf`; returns the
    /// global heat input rate from boundaries and sources, `sum (q - hl T)` over corners.
    pub fn heat_rates(&mut self, comm: &Comm) -> f64 {
        self.heat_rates_and_scale(comm).0
    }

    /// As `heat_rates`, also returning `sum |q - hl T|` over corners: the magnitude of the
    /// boundary and source flows, the scale of a steady balance.
    pub fn heat_rates_and_scale(&mut self, comm: &Comm) -> (f64, f64) {
        corner_heat_rates(
            &self.ke,
            &self.corner_tnode,
            &self.hl,
            &self.q,
            &self.temperature,
            &mut self.corner_buf,
        );
        // gap conductance across broken joints: heat from the partner to the corner
        for ((&c, &p), &k) in self
            .gap_corner
            .iter()
            .zip(&self.gap_partner)
            .zip(&self.gap_coef)
        {
            let tc = self.temperature[self.corner_tnode[c as usize] as usize];
            self.corner_buf[c as usize] += k * (self.temperature[p as usize] - tc);
        }
        self.halo
            .reverse(comm, &self.corner_buf, &mut self.recv_buf, 1);
        gather_slots(
            &self.slot_ptr,
            &self.slot_src,
            &self.corner_buf,
            &self.recv_buf,
            &mut self.node_buf,
        );
        let mut s = [0.0, 0.0];
        for c in 0..3 * self.n_triangles {
            let f = self.q[c] - self.hl[c] * self.temperature[self.corner_tnode[c] as usize];
            s[0] += f;
            s[1] += f.abs();
        }
        comm.sum_slice(&mut s);
        (s[0], s[1])
    }

    /// Stored heat `sum C_i T_i` over owned nodes, global (J, relative to T = 0).
    pub fn stored_heat(&self, comm: &Comm) -> f64 {
        let local: f64 = self
            .capacity
            .iter()
            .zip(&self.temperature)
            .map(|(c, t)| c * t)
            .sum();
        comm.sum(local)
    }

    /// Temperatures at the corners of owned triangles (3 per triangle), for output.
    pub fn corner_temperatures(&self) -> Vec<f64> {
        self.corners_of(&self.temperature)
    }

    /// Values of the local thermal nodes (`nodes`) at the corners of owned triangles.
    pub fn corners_of(&self, nodes: &[f64]) -> Vec<f64> {
        self.corner_tnode
            .iter()
            .map(|&i| nodes[i as usize])
            .collect()
    }

    /// Local node values (owned, then ghosts) from values at the corners of owned triangles
    /// (of this topology or an older one): an owned node takes its lowest corner's value
    /// (always local), ghosts are forwarded. Collective.
    pub fn nodes_from_corners(&mut self, comm: &Comm, corners: &[f64]) -> Vec<f64> {
        let mut v = vec![0.0; self.temperature.len()];
        self.owned_from_corners(corners, &mut v);
        self.halo.forward(comm, &mut v, 1);
        v
    }

    /// The owned entries of `nodes` from values at the corners of owned triangles: each
    /// owned node takes its lowest corner's value (always local).
    pub fn owned_from_corners(&self, corners: &[f64], nodes: &mut [f64]) {
        for (i, x) in nodes.iter_mut().enumerate().take(self.n_owned) {
            *x = corners[self.slot_src[self.slot_ptr[i] as usize] as usize];
        }
    }

    /// The owned nodes whose heat operator changed (crack closure) since the last call.
    pub fn take_changed_nodes(&mut self) -> Vec<bool> {
        let n = self.n_owned;
        std::mem::replace(&mut self.changed_nodes, vec![false; n])
    }

    /// Largest explicit time step (forward Euler), from the Gershgorin bound
    /// `dt_i = 2 C_i / sum_j |K_ij + H_ij|`, global minimum. Without the safety factor.
    pub fn stable_time_step(&mut self, comm: &Comm) -> f64 {
        let mut g = vec![0.0; 3 * self.n_triangles];
        for t in 0..self.n_triangles {
            let k = &self.ke[t];
            let rows = [
                k[0].abs() + k[3].abs() + k[5].abs(),
                k[3].abs() + k[1].abs() + k[4].abs(),
                k[5].abs() + k[4].abs() + k[2].abs(),
            ];
            for c in 0..3 {
                g[3 * t + c] = rows[c] + self.hl[3 * t + c];
            }
        }
        // the bound holds whether the crack faces touch or not
        let hmax = self.gap_conductance.max(self.contact_conductance);
        for (&c, &l) in self.gap_corner.iter().zip(&self.gap_half_length) {
            g[c as usize] += 2.0 * hmax * l;
        }
        let row = self.gather(comm, &g);
        let local = row
            .iter()
            .zip(&self.capacity)
            .zip(&self.is_fixed)
            .filter(|(_, &f)| !f)
            .map(|((r, c), _)| if *r > 0.0 { 2.0 * c / r } else { f64::INFINITY })
            .fold(f64::INFINITY, f64::min);
        comm.min(local)
    }
}
