//! Time integration and steady solves of a `ThermalProblem`: explicit forward Euler, the theta
//! scheme (backward Euler theta = 1, Crank-Nicolson theta = 1/2) with a preconditioned CG solve
//! per step, and the direct steady-state solve. Each keeps a heat ledger (stored heat against
//! heat in through boundaries, sources and fixed-temperature nodes).

use super::cg::{pcg, CgResult, CgWork, Operator};
use super::kernels::{corner_operator, gather_slots};
use super::problem::ThermalProblem;
use crate::comm::Comm;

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

/// Linear solver settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverSettings {
    pub tolerance: f64,
    pub max_iterations: usize,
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

    /// One theta-scheme step from `time` to `time + dt`. Returns the CG outcome.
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
    ) -> CgResult {
        let n = self.n_owned;
        // R(T^n) at owned nodes and the input rate at T^n
        let input_old = self.heat_rates(comm);
        work.r_old.clear();
        work.r_old.extend_from_slice(&self.node_buf);
        let old: Vec<f64> = self.temperature[..n].to_vec();
        // right-hand side: C/dt T^n + (1-theta) R(T^n) + theta q, minus A g for fixed values
        work.gfix.clear();
        work.gfix.resize(self.temperature.len(), 0.0);
        for &(i, f) in &self.fixed {
            work.gfix[i as usize] = f.at(time + dt);
        }
        self.halo.forward(comm, &mut work.gfix, 1);
        let q_nodes = self.sum_corners(comm, Corners::Q);
        let mut b = vec![0.0; n];
        let ag = {
            let mut ag = vec![0.0; n];
            let mut op = self.operator(comm, theta, 1.0 / dt, false);
            op.apply_local(&work.gfix, &mut ag);
            ag
        };
        for i in 0..n {
            b[i] = if self.is_fixed[i] {
                0.0
            } else {
                self.capacity[i] / dt * old[i] + (1.0 - theta) * work.r_old[i] + theta * q_nodes[i]
                    - ag[i]
            };
        }
        let inv_diag: Vec<f64> = (0..n)
            .map(|i| {
                if self.is_fixed[i] {
                    1.0
                } else {
                    1.0 / (self.capacity[i] / dt + theta * self.diag_k[i])
                }
            })
            .collect();
        let mut y: Vec<f64> = (0..n)
            .map(|i| if self.is_fixed[i] { 0.0 } else { old[i] })
            .collect();
        let res = {
            let mut op = self.operator(comm, theta, 1.0 / dt, true);
            pcg(
                &mut op,
                &inv_diag,
                &b,
                &mut y,
                settings.tolerance,
                settings.max_iterations,
                &mut work.cg,
            )
        };
        for ((t, y), g) in self.temperature.iter_mut().zip(&y).zip(&work.gfix) {
            *t = y + g;
        }
        self.halo.forward(comm, &mut self.temperature, 1);
        // ledger: theta-weighted input and reactions at fixed nodes
        let input_new = self.heat_rates(comm);
        let mut fixed_in = 0.0;
        for &(i, _) in &self.fixed {
            let i = i as usize;
            let r = theta * self.node_buf[i] + (1.0 - theta) * work.r_old[i];
            fixed_in += self.capacity[i] * (self.temperature[i] - old[i]) - dt * r;
        }
        ledger.boundary_in += dt * (theta * input_new + (1.0 - theta) * input_old);
        ledger.fixed_in += comm.sum(fixed_in);
        res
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
        let q_nodes = self.sum_corners(comm, Corners::Q);
        let mut ag = vec![0.0; n];
        self.operator(comm, 1.0, 0.0, false)
            .apply_local(&gfix, &mut ag);
        let b: Vec<f64> = (0..n)
            .map(|i| {
                if self.is_fixed[i] {
                    0.0
                } else {
                    q_nodes[i] - ag[i]
                }
            })
            .collect();
        let inv_diag: Vec<f64> = (0..n)
            .map(|i| {
                if self.is_fixed[i] {
                    1.0
                } else {
                    1.0 / self.diag_k[i]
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
        let res = {
            let mut op = self.operator(comm, 1.0, 0.0, true);
            pcg(
                &mut op,
                &inv_diag,
                &b,
                &mut y,
                settings.tolerance,
                settings.max_iterations,
                &mut CgWork::default(),
            )
        };
        for i in 0..n {
            self.temperature[i] = y[i] + gfix[i];
        }
        self.halo.forward(comm, &mut self.temperature, 1);
        Ok(res)
    }

    /// Steady heat balance: net heat rate into the body through boundaries and sources plus the
    /// reactions at fixed nodes (zero at equilibrium), and the sum of the magnitudes of those
    /// flows (W), the scale of the balance.
    pub fn steady_balance(&mut self, comm: &Comm) -> (f64, f64) {
        let input = self.heat_rates(comm);
        let mut r = [0.0, 0.0];
        for &(i, _) in &self.fixed {
            let reaction = -self.node_buf[i as usize];
            r[0] += reaction;
            r[1] += reaction.abs();
        }
        comm.sum_slice(&mut r);
        (input + r[0], input.abs() + r[1])
    }

    fn sum_corners(&mut self, comm: &Comm, which: Corners) -> Vec<f64> {
        let src = match which {
            Corners::Q => self.q.clone(),
        };
        let mut out = vec![0.0; self.n_owned];
        self.halo.reverse(comm, &src, &mut self.recv_buf, 1);
        gather_slots(
            &self.slot_ptr,
            &self.slot_src,
            &src,
            &self.recv_buf,
            &mut out,
        );
        out
    }

    fn operator<'a>(
        &'a mut self,
        comm: &'a Comm,
        theta: f64,
        inv_dt: f64,
        masked: bool,
    ) -> ThetaOperator<'a> {
        let nt = self.temperature.len();
        ThetaOperator {
            p: self,
            comm,
            theta,
            inv_dt,
            masked,
            x_local: vec![0.0; nt],
        }
    }
}

enum Corners {
    Q,
}

/// Reusable buffers of the theta scheme.
#[derive(Default)]
pub struct ThetaWork {
    r_old: Vec<f64>,
    gfix: Vec<f64>,
    cg: CgWork,
}

/// `A = C / dt + theta (K + H)` on owned nodes; masked: fixed nodes are identity rows and
/// their columns are dropped (symmetric elimination).
struct ThetaOperator<'a> {
    p: &'a mut ThermalProblem,
    comm: &'a Comm,
    theta: f64,
    inv_dt: f64,
    masked: bool,
    x_local: Vec<f64>,
}

impl ThetaOperator<'_> {
    /// `y = A x` for a local vector whose ghosts are already current (no masking).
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
        p.halo.reverse(self.comm, &p.corner_buf, &mut p.recv_buf, 1);
        gather_slots(&p.slot_ptr, &p.slot_src, &p.corner_buf, &p.recv_buf, y);
        for i in 0..p.n_owned {
            y[i] += self.inv_dt * p.capacity[i] * x_local[i];
        }
    }
}

impl Operator for ThetaOperator<'_> {
    fn len(&self) -> usize {
        self.p.n_owned
    }
    fn apply(&mut self, x: &[f64], y: &mut [f64]) {
        let n = self.p.n_owned;
        let mut xl = std::mem::take(&mut self.x_local);
        xl[..n].copy_from_slice(x);
        if self.masked {
            for (i, v) in xl[..n].iter_mut().enumerate() {
                if self.p.is_fixed[i] {
                    *v = 0.0;
                }
            }
        }
        self.p.halo.forward(self.comm, &mut xl, 1);
        self.apply_local(&xl, y);
        if self.masked {
            for i in 0..n {
                if self.p.is_fixed[i] {
                    y[i] = x[i];
                }
            }
        }
        self.x_local = xl;
    }
    fn dot(&self, a: &[f64], b: &[f64]) -> f64 {
        let local: f64 = a.iter().zip(b).map(|(a, b)| a * b).sum();
        self.comm.sum(local)
    }
}
