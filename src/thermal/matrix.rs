//! The implicit heat operator `A = C / dt + theta (K + H)` (steady: `K + H`) of a
//! `ThermalProblem` as a PETSc matrix (`solve::SparseSystem`, block size 1) and its solve by CG
//! with algebraic multigrid (GAMG with its default constant near-null space; `PETSC_OPTIONS`
//! selects others, e.g. `-heat_pc_type hypre`).
//!
//! Rows: the owned thermal nodes of rank r are PETSc's rows `first_row ..` in local order; the
//! ghosts learn their owner's row numbers through a forward of the thermal halo. Every rank adds
//! the element matrices of its own triangles, also into the rows of ghost nodes (PETSc sends
//! those to the owner when the assembly ends), the gap conductances of its gap entries and the
//! capacities of its owned nodes. Fixed-temperature nodes are eliminated symmetrically as in the
//! matrix-free operator: their rows are identity rows and their columns are dropped (row -1),
//! the caller moves their values to the right-hand side.
//!
//! The matrix is assembled again only when `1/dt`, `theta` or the operator (crack closure:
//! `ThermalProblem::operator_version`) changed; otherwise the solve reuses the matrix and its
//! multigrid hierarchy. A new thermal topology is a new `ThermalProblem`, hence a new matrix.

use super::problem::ThermalProblem;
use super::solve::{CgResult, SolverSettings};
use crate::comm::Comm;
use crate::solve::{LinearSettings, SparseSystem};
use std::time::Instant;

/// The PETSc matrix of a thermal problem and what it holds.
pub(crate) struct HeatMatrix {
    system: SparseSystem,
    /// PETSc row of every local thermal node (owned, then ghosts); -1 at fixed nodes.
    row: Vec<i32>,
    /// `(1/dt, theta, operator_version)` of the assembled values, if any.
    assembled: Option<(f64, f64, u64)>,
}

impl HeatMatrix {
    /// Creates the matrix with its pattern preallocated and the row numbers of the ghosts
    /// (collective).
    pub(crate) fn new(comm: &Comm, p: &mut ThermalProblem) -> Result<HeatMatrix, String> {
        let n = p.n_owned;
        let nt = p.temperature.len();
        let ntri = p.n_triangles;
        // local adjacency of every local node: the other corners of its triangles and the
        // partners of its gap entries
        let mut count = vec![0u32; nt];
        for &u in &p.corner_tnode[..3 * ntri] {
            count[u as usize] += 2;
        }
        for &c in &p.gap_corner {
            count[p.corner_tnode[c as usize] as usize] += 1;
        }
        let mut ptr = vec![0usize; nt + 1];
        for u in 0..nt {
            ptr[u + 1] = ptr[u] + count[u] as usize;
        }
        let mut fill = ptr.clone();
        let mut adj = vec![0u32; ptr[nt]];
        for t in 0..ntri {
            let nodes = &p.corner_tnode[3 * t..3 * t + 3];
            for a in 0..3 {
                let u = nodes[a] as usize;
                for b in [(a + 1) % 3, (a + 2) % 3] {
                    adj[fill[u]] = nodes[b];
                    fill[u] += 1;
                }
            }
        }
        for (&c, &q) in p.gap_corner.iter().zip(&p.gap_partner) {
            let u = p.corner_tnode[c as usize] as usize;
            adj[fill[u]] = q;
            fill[u] += 1;
        }
        // entries other ranks add to owned rows (their triangles' corners at our nodes): at
        // most 2 per corner and 1 per gap entry, by the reverse sum of those counts
        let mut per_corner = vec![2.0; 3 * ntri];
        for &c in &p.gap_corner {
            per_corner[c as usize] += 1.0;
        }
        let all = p.gather(comm, &per_corner);
        let n_global = comm.sum_u64(n as u64) as usize;
        let mut d_nnz = vec![1i32; n];
        let mut o_nnz = vec![0i32; n];
        for u in 0..n {
            if p.is_fixed[u] {
                continue;
            }
            let cols = &mut adj[ptr[u]..ptr[u + 1]];
            cols.sort_unstable();
            let mut prev = u32::MAX;
            let (mut ld, mut lo) = (0usize, 0usize);
            for &v in cols.iter() {
                if v != prev && v as usize != u {
                    if (v as usize) < n {
                        ld += 1;
                    } else {
                        lo += 1;
                    }
                }
                prev = v;
            }
            let remote = (all[u] - count[u] as f64).round().max(0.0) as usize;
            d_nnz[u] = (1 + ld + remote).min(n) as i32;
            o_nnz[u] = (lo + remote).min(n_global - n) as i32;
        }
        let mut system = SparseSystem::new(comm, 1, n, &d_nnz, &o_nnz)?;
        system.allow_off_process_rows()?;
        system.use_true_residual();
        system.set_options_prefix("heat_");
        let first = system.first_row();
        if first + n > i32::MAX as usize {
            return Err(
                "more than 2^31 thermal unknowns: PETSc is built with 32-bit indices".into(),
            );
        }
        let mut r = vec![-1.0; nt];
        for (i, v) in r.iter_mut().enumerate().take(n) {
            if !p.is_fixed[i] {
                *v = (first + i) as f64;
            }
        }
        p.halo.forward(comm, &mut r, 1);
        Ok(HeatMatrix {
            system,
            row: r.iter().map(|&v| v as i32).collect(),
            assembled: None,
        })
    }

    /// Makes the matrix `inv_dt C + theta (K + H)` of `p`, assembling it only where it holds
    /// other values (collective: every rank decides alike). Returns the seconds spent
    /// assembling (0: reused).
    pub(crate) fn prepare(
        &mut self,
        p: &ThermalProblem,
        theta: f64,
        inv_dt: f64,
    ) -> Result<f64, String> {
        let key = (inv_dt, theta, p.operator_version);
        if self.assembled == Some(key) {
            return Ok(0.0);
        }
        let start = Instant::now();
        let s = &mut self.system;
        if self.assembled.take().is_some() {
            s.reset_solver();
        }
        s.zero()?;
        for (t, k) in p.ke.iter().enumerate() {
            let nodes = &p.corner_tnode[3 * t..3 * t + 3];
            let r: [i32; 3] = std::array::from_fn(|a| self.row[nodes[a] as usize]);
            if r.iter().all(|&v| v < 0) {
                continue;
            }
            let h = &p.hl[3 * t..3 * t + 3];
            let vals = [
                k[0] + h[0],
                k[3],
                k[5],
                k[3],
                k[1] + h[1],
                k[4],
                k[5],
                k[4],
                k[2] + h[2],
            ]
            .map(|v| theta * v);
            s.add(&r, &r, &vals)?;
        }
        for ((&c, &q), &k) in p.gap_corner.iter().zip(&p.gap_partner).zip(&p.gap_coef) {
            let r = self.row[p.corner_tnode[c as usize] as usize];
            if r >= 0 {
                s.add(&[r], &[r, self.row[q as usize]], &[theta * k, -theta * k])?;
            }
        }
        let first = s.first_row();
        for i in 0..p.n_owned {
            let (r, v) = if p.is_fixed[i] {
                ((first + i) as i32, 1.0)
            } else {
                (self.row[i], inv_dt * p.capacity[i])
            };
            s.add(&[r], &[r], &[v])?;
        }
        s.end_assembly(None)?;
        self.assembled = Some(key);
        Ok(start.elapsed().as_secs_f64())
    }

    /// Solves `A y = b` on the owned nodes from the guess in `y` (collective); `b = 0` gives
    /// `y = 0` without a Krylov solve.
    pub(crate) fn solve(
        &mut self,
        comm: &Comm,
        b: &[f64],
        y: &mut [f64],
        settings: SolverSettings,
    ) -> Result<CgResult, String> {
        let bb: f64 = b.iter().map(|v| v * v).sum();
        if comm.sum(bb) == 0.0 {
            y.iter_mut().for_each(|v| *v = 0.0);
            return Ok(CgResult {
                converged: true,
                ..Default::default()
            });
        }
        let settings = LinearSettings {
            rtol: settings.tolerance,
            max_iterations: settings.max_iterations,
        };
        let lin = self.system.solve_with_guess(b, y, settings, true)?;
        Ok(CgResult {
            iterations: lin.iterations,
            relative_residual: lin.relative_residual,
            converged: lin.converged,
            assembly_s: 0.0,
            setup_s: lin.setup_s,
        })
    }
}
