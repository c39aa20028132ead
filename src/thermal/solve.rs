//! Time integration and steady solves of a `ThermalProblem`: explicit forward Euler, the theta
//! scheme (backward Euler theta = 1, Crank-Nicolson theta = 1/2) with one linear solve per
//! step, and the steady-state solve. The linear solves are PETSc's CG with algebraic multigrid
//! on the assembled operator (`matrix.rs`), whose matrix and preconditioner are kept while the
//! step, theta and the operator stay the same. Each keeps a heat ledger (stored heat against
//! heat in through boundaries, sources and fixed-temperature nodes).

use super::kernels::{corner_operator, gather_slots};
use super::matrix::HeatMatrix;
use super::problem::ThermalProblem;
use crate::comm::Comm;
use std::time::Instant;

/// Heat accounting of a run (J): what came in and what is stored.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HeatLedger {
    /// Stored heat at the start.
    pub stored_start: f64,
    /// Heat in through flux and convection boundaries and volumetric sources.
    pub boundary_in: f64,
    /// Heat supplied at fixed-temperature nodes (the reactions).
    pub fixed_in: f64,
}

impl HeatLedger {
    /// Relative imbalance `|dE - in| / max(|dE|, |in|)` given the stored heat now.
    pub fn imbalance(&self, stored_now: f64) -> f64 {
        let de = stored_now - self.stored_start;
        let inp = self.boundary_in + self.fixed_in;
        let scale = de.abs().max(self.boundary_in.abs() + self.fixed_in.abs());
        if scale == 0.0 {
            0.0
        } else {
            (de - inp).abs() / scale
        }
    }
}

/// Linear solver settings: the Krylov solve stops at `||b - A x|| <= tolerance ||b||`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverSettings {
    pub tolerance: f64,
    pub max_iterations: usize,
}

/// Outcome of one implicit or steady linear solve (PETSc's Krylov method, CG by default).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CgResult {
    pub iterations: usize,
    /// Final `||b - A x|| / ||b||` (the Krylov recurrence's residual).
    pub relative_residual: f64,
    pub converged: bool,
    /// Seconds creating (pattern, preallocation) and assembling the matrix for this solve (0:
    /// the previous matrix was reused).
    pub assembly_s: f64,
    /// Seconds building the preconditioner (multigrid set-up) in this solve (~0: reused).
    pub setup_s: f64,
}

impl ThermalProblem {
    /// One forward-Euler step from `time` to `time + dt`.
    pub fn explicit_step(&mut self, comm: &Comm, time: f64, dt: f64, ledger: &mut HeatLedger) {
        let input = self.heat_rates(comm);
        let mut fixed_in = 0.0;
        for i in 0..self.n_owned {
            if !self.is_fixed[i] {
                self.temperature[i] += dt * self.node_buf[i] / self.capacity[i];
            }
        }
        for &(i, f) in &self.fixed {
            let i = i as usize;
            let new = f.at(time + dt);
            fixed_in += self.capacity[i] * (new - self.temperature[i]) - dt * self.node_buf[i];
            self.temperature[i] = new;
        }
        self.halo.forward(comm, &mut self.temperature, 1);
        ledger.boundary_in += dt * input;
        ledger.fixed_in += comm.sum(fixed_in);
    }

    /// One theta-scheme step from `time` to `time + dt`. Returns the linear solve's outcome;
    /// an error only where PETSc fails (an unconverged solve is `converged: false`).
    #[allow(clippy::too_many_arguments)]
    pub fn theta_step(
        &mut self,
        comm: &Comm,
        time: f64,
        dt: f64,
        theta: f64,
        settings: SolverSettings,
        ledger: &mut HeatLedger,
        work: &mut ThetaWork,
    ) -> Result<CgResult, String> {
        let n = self.n_owned;
        let w = work;
        // R(T^n) at owned nodes and the input rate at T^n
        let input_old = self.heat_rates(comm);
        w.r_old.clear();
        w.r_old.extend_from_slice(&self.node_buf);
        w.old.clear();
        w.old.extend_from_slice(&self.temperature[..n]);
        // right-hand side: C/dt T^n + (1-theta) R(T^n) + theta q, minus A g for fixed values
        w.gfix.clear();
        w.gfix.resize(self.temperature.len(), 0.0);
        for &(i, f) in &self.fixed {
            w.gfix[i as usize] = f.at(time + dt);
        }
        self.halo.forward(comm, &mut w.gfix, 1);
        w.ag.resize(n, 0.0);
        self.operator(comm, theta, 1.0 / dt)
            .apply_local(&w.gfix, &mut w.ag);
        w.b.clear();
        w.y.clear();
        for i in 0..n {
            if self.is_fixed[i] {
                w.b.push(0.0);
                w.y.push(0.0);
            } else {
                w.b.push(
                    self.capacity[i] / dt * w.old[i]
                        + (1.0 - theta) * w.r_old[i]
                        + theta * self.q_node[i]
                        - w.ag[i],
                );
                w.y.push(w.old[i]);
            }
        }
        let res = self.linear_solve(comm, theta, 1.0 / dt, &w.b, &mut w.y, settings)?;
        for ((t, y), g) in self.temperature.iter_mut().zip(&w.y).zip(&w.gfix) {
            *t = y + g;
        }
        self.halo.forward(comm, &mut self.temperature, 1);
        // ledger: theta-weighted input and reactions at fixed nodes
        let input_new = self.heat_rates(comm);
        let mut fixed_in = 0.0;
        for &(i, _) in &self.fixed {
            let i = i as usize;
            let r = theta * self.node_buf[i] + (1.0 - theta) * w.r_old[i];
            fixed_in += self.capacity[i] * (self.temperature[i] - w.old[i]) - dt * r;
        }
        ledger.boundary_in += dt * (theta * input_new + (1.0 - theta) * input_old);
        ledger.fixed_in += comm.sum(fixed_in);
        Ok(res)
    }

    /// Solves the steady problem `(K + H) T = q` with the fixed temperatures at `time`.
    /// Errors when the problem has no fixed-temperature or convection boundary (singular).
    pub fn steady_solve(
        &mut self,
        comm: &Comm,
        time: f64,
        settings: SolverSettings,
    ) -> Result<CgResult, String> {
        let anchored =
            comm.sum_u64(self.fixed.len() as u64) > 0 || comm.any(self.hl.iter().any(|&h| h > 0.0));
        if !anchored {
            return Err(
                "a steady thermal problem needs at least one fixed-temperature or \
                        convection boundary (otherwise the temperature is undetermined)"
                    .into(),
            );
        }
        let n = self.n_owned;
        let mut gfix = vec![0.0; self.temperature.len()];
        for &(i, f) in &self.fixed {
            gfix[i as usize] = f.at(time);
        }
        self.halo.forward(comm, &mut gfix, 1);
        let mut ag = vec![0.0; n];
        self.operator(comm, 1.0, 0.0).apply_local(&gfix, &mut ag);
        let b: Vec<f64> = (0..n)
            .map(|i| {
                if self.is_fixed[i] {
                    0.0
                } else {
                    self.q_node[i] - ag[i]
                }
            })
            .collect();
        let mut y: Vec<f64> = (0..n)
            .map(|i| {
                if self.is_fixed[i] {
                    0.0
                } else {
                    self.temperature[i]
                }
            })
            .collect();
        let res = self.linear_solve(comm, 1.0, 0.0, &b, &mut y, settings)?;
        for i in 0..n {
            self.temperature[i] = y[i] + gfix[i];
        }
        self.halo.forward(comm, &mut self.temperature, 1);
        Ok(res)
    }

    /// Solves `(inv_dt C + theta (K + H)) y = b` on the owned nodes, fixed nodes eliminated,
    /// from the guess in `y`, with the problem's PETSc matrix (created on first use, assembled
    /// again only where `inv_dt`, `theta` or the operator changed).
    fn linear_solve(
        &mut self,
        comm: &Comm,
        theta: f64,
        inv_dt: f64,
        b: &[f64],
        y: &mut [f64],
        settings: SolverSettings,
    ) -> Result<CgResult, String> {
        let start = Instant::now();
        let mut m = match self.matrix.take() {
            Some(m) => m,
            None => HeatMatrix::new(comm, self)?,
        };
        let created_s = start.elapsed().as_secs_f64();
        let assembly_s = created_s + m.prepare(self, theta, inv_dt)?;
        let res = m.solve(comm, b, y, settings);
        self.matrix = Some(m);
        Ok(CgResult { assembly_s, ..res? })
    }

    /// Steady heat balance: net heat rate into the body through boundaries and sources plus the
    /// reactions at fixed nodes (zero at equilibrium), and the sum of the magnitudes of those
    /// flows (W), the scale of the balance.
    pub fn steady_balance(&mut self, comm: &Comm) -> (f64, f64) {
        let (input, scale) = self.heat_rates_and_scale(comm);
        let mut r = [0.0, 0.0];
        for &(i, _) in &self.fixed {
            let reaction = -self.node_buf[i as usize];
            r[0] += reaction;
            r[1] += reaction.abs();
        }
        comm.sum_slice(&mut r);
        (input + r[0], scale + r[1])
    }

    fn operator<'a>(&'a mut self, comm: &'a Comm, theta: f64, inv_dt: f64) -> ThetaOperator<'a> {
        ThetaOperator {
            p: self,
            comm,
            theta,
            inv_dt,
        }
    }
}

/// Reusable buffers of the theta scheme.
#[derive(Default)]
pub struct ThetaWork {
    r_old: Vec<f64>,
    old: Vec<f64>,
    gfix: Vec<f64>,
    ag: Vec<f64>,
    b: Vec<f64>,
    y: Vec<f64>,
}

/// `A = C / dt + theta (K + H)` on owned nodes, matrix-free (no elimination of fixed nodes):
/// the right-hand side's `A g` for the fixed values `g`.
struct ThetaOperator<'a> {
    p: &'a mut ThermalProblem,
    comm: &'a Comm,
    theta: f64,
    inv_dt: f64,
}

impl ThetaOperator<'_> {
    /// `y = A x` for a local vector whose ghosts are already current.
    fn apply_local(&mut self, x_local: &[f64], y: &mut [f64]) {
        let p = &mut *self.p;
        corner_operator(
            &p.ke,
            &p.corner_tnode,
            &p.hl,
            self.theta,
            x_local,
            &mut p.corner_buf,
        );
        for ((&c, &q), &k) in p.gap_corner.iter().zip(&p.gap_partner).zip(&p.gap_coef) {
            let xc = x_local[p.corner_tnode[c as usize] as usize];
            p.corner_buf[c as usize] += self.theta * k * (xc - x_local[q as usize]);
        }
        p.halo.reverse(self.comm, &p.corner_buf, &mut p.recv_buf, 1);
        gather_slots(&p.slot_ptr, &p.slot_src, &p.corner_buf, &p.recv_buf, y);
        for i in 0..p.n_owned {
            y[i] += self.inv_dt * p.capacity[i] * x_local[i];
        }
    }
}
