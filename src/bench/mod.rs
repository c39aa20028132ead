//! `fdemtm bench`: measures the heat step on a generated unit square of about N triangles, on
//! however many ranks it runs: explicit and implicit (backward Euler) node updates per second,
//! time per step, halo time share, bytes exchanged per step, memory per triangle; for the
//! implicit step (PETSc CG + AMG) also the matrix assembly and multigrid set-up, paid once, apart
//! from the per-step solve, and a steady solve. Measures
//! only; tests never assert wall time. `--mechanics` (`mechanics.rs`): the coupled mechanical
//! step; `--mechanics-only`: mechanics alone on a structured block (the peer comparison);
//! `--contact` (`contact.rs`): contact detection, pair forces and the mechanical step
//! with contact on a granular (every joint broken) and an intact square.

mod contact;
mod mechanics;

pub use contact::{run_contact, ContactBenchResult, ContactCaseResult};
pub use mechanics::{run_mechanics, run_mechanics_only, MechBenchResult, MechPhases};

use crate::case::load_str;
use crate::comm::Comm;
use crate::model::distribute;
use crate::solver::assemble;
use crate::thermal::solve::{HeatLedger, SolverSettings, ThetaWork};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// Benchmark figures (global).
#[derive(Clone, Debug, Serialize)]
pub struct BenchResult {
    pub ranks: usize,
    pub threads_per_rank: usize,
    pub triangles: u64,
    pub thermal_nodes: u64,
    pub setup_s: f64,
    pub explicit_steps: usize,
    pub explicit_s_per_step: f64,
    pub explicit_node_updates_per_s: f64,
    pub explicit_triangle_steps_per_s: f64,
    pub explicit_halo_share: f64,
    pub implicit_steps: usize,
    /// Wall time of the implicit steps over their count, the one-time assembly and set-up
    /// included.
    pub implicit_s_per_step: f64,
    pub implicit_cg_iterations_per_step: f64,
    pub implicit_node_updates_per_s: f64,
    /// Seconds creating and assembling the implicit matrix over all implicit steps (once: the
    /// step is constant), max over ranks.
    pub implicit_assembly_s: f64,
    /// Seconds building the preconditioner (multigrid set-up) over all implicit steps (once),
    /// max over ranks.
    pub implicit_setup_s: f64,
    /// Implicit time per step without the assembly and set-up: the cost of a step that
    /// reuses the matrix and its preconditioner.
    pub implicit_solve_s_per_step: f64,
    /// Implicit steps whose linear solve missed its tolerance.
    pub implicit_unconverged: usize,
    /// The steady solve `(K + H) T = q` afterwards: wall time (assembly and set-up included),
    /// of which set-up, and CG iterations.
    pub steady_s: f64,
    pub steady_setup_s: f64,
    pub steady_cg_iterations: usize,
    pub halo_bytes_per_explicit_step: f64,
    /// Largest resident set of any rank after set-up, per triangle of that rank (bytes).
    pub rss_bytes_per_triangle: f64,
}

/// The `[mesh]` table of the benchmark's unit square of about `triangles` triangles: a
/// Delaunay-refined mesh of target size h has about 3.7 / h^2 triangles per unit area (1.6 per
/// equilateral triangle of side h).
pub(crate) fn unit_square(triangles: usize) -> String {
    let h = (3.7 / triangles as f64).sqrt();
    format!("[mesh]\ngenerator = \"rectangle\"\nwidth = 1.0\nheight = 1.0\nelement_size = {h:e}\n")
}

pub(crate) fn rss_bytes() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmRSS:")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|v| v.parse::<f64>().ok())
            })
        })
        .map(|kb| kb * 1024.0)
        .unwrap_or(f64::NAN)
}

/// Runs the benchmark and prints it on rank 0.
pub fn run(
    comm: &Comm,
    triangles: usize,
    steps: usize,
    implicit_steps: usize,
    json: Option<&Path>,
) -> Result<BenchResult, String> {
    let mesh = unit_square(triangles);
    let text = format!(
        r#"name = "bench_heat"
{mesh}[[material]]
density = 2700.0
specific_heat = 800.0
conductivity = 3.0
[thermal]
scheme = "explicit"
[[thermal.boundary]]
name = "left"
type = "temperature"
value = 100.0
[[thermal.boundary]]
name = "right"
type = "convection"
heat_transfer_coefficient = 10.0
ambient_temperature = 0.0
[time]
end = 1.0
[output]
fields = false
"#
    );
    let scene = load_str(&text, Path::new("bench.toml")).map_err(|e| e.to_string())?;
    let t0 = Instant::now();
    let (sub, _) = distribute(comm, &scene, None)?;
    let mut p = assemble(comm, &scene, &sub)?;
    comm.barrier();
    let setup_s = t0.elapsed().as_secs_f64();
    let n_tri = sub.n_triangles_global;
    let n_nodes = sub.n_thermal_nodes_global;
    let dt = 0.9 * p.stable_time_step(comm);
    let mut ledger = HeatLedger::default();
    // warm-up step, then timed steps
    p.explicit_step(comm, 0.0, dt, &mut ledger);
    comm.barrier();
    let halo0 = p.halo.stats;
    let t1 = Instant::now();
    for k in 0..steps {
        p.explicit_step(comm, (k + 1) as f64 * dt, dt, &mut ledger);
    }
    comm.barrier();
    let ex = t1.elapsed().as_secs_f64();
    let halo_s = comm.max(p.halo.stats.seconds - halo0.seconds);
    let bytes = comm.sum_u64(p.halo.stats.bytes_sent - halo0.bytes_sent) as f64;
    let settings = SolverSettings {
        tolerance: 1e-8,
        max_iterations: 10_000,
    };
    let mut work = ThetaWork::default();
    let dt_i = 100.0 * dt;
    let mut iters = 0usize;
    let mut unconverged = 0usize;
    let (mut assembly_s, mut setup_s_im) = (0.0, 0.0);
    let t2 = Instant::now();
    for k in 0..implicit_steps {
        let r = p.theta_step(
            comm,
            k as f64 * dt_i,
            dt_i,
            1.0,
            settings,
            &mut ledger,
            &mut work,
        )?;
        iters += r.iterations;
        unconverged += usize::from(!r.converged);
        assembly_s += r.assembly_s;
        setup_s_im += r.setup_s;
    }
    comm.barrier();
    let im = t2.elapsed().as_secs_f64();
    let assembly_s = comm.max(assembly_s);
    let setup_s_im = comm.max(setup_s_im);
    // the steady solve on a new matrix: PETSc's GAMG would otherwise keep the prolongators it
    // built for the implicit operator (same pattern), which the mass term made local
    p.matrix = None;
    let t3 = Instant::now();
    let st = p.steady_solve(comm, 0.0, settings)?;
    comm.barrier();
    let steady_s = t3.elapsed().as_secs_f64();
    let rss = comm.max(rss_bytes() / sub.n_triangles().max(1) as f64);
    let steps_f = steps.max(1) as f64;
    let imp_f = implicit_steps.max(1) as f64;
    let r = BenchResult {
        ranks: comm.size(),
        threads_per_rank: rayon::current_num_threads(),
        triangles: n_tri,
        thermal_nodes: n_nodes,
        setup_s,
        explicit_steps: steps,
        explicit_s_per_step: ex / steps_f,
        explicit_node_updates_per_s: n_nodes as f64 * steps_f / ex,
        explicit_triangle_steps_per_s: n_tri as f64 * steps_f / ex,
        explicit_halo_share: halo_s / ex,
        implicit_steps,
        implicit_s_per_step: im / imp_f,
        implicit_cg_iterations_per_step: iters as f64 / imp_f,
        implicit_node_updates_per_s: n_nodes as f64 * imp_f / im,
        implicit_assembly_s: assembly_s,
        implicit_setup_s: setup_s_im,
        implicit_solve_s_per_step: (im - assembly_s - setup_s_im) / imp_f,
        implicit_unconverged: unconverged,
        steady_s,
        steady_setup_s: comm.max(st.setup_s),
        steady_cg_iterations: st.iterations,
        halo_bytes_per_explicit_step: bytes / steps_f,
        rss_bytes_per_triangle: rss,
    };
    if comm.is_root() {
        crate::guard::print_line(&serde_json::to_string_pretty(&r).unwrap());
        if let Some(j) = json {
            crate::io::write_bytes_atomic(j, serde_json::to_string_pretty(&r).unwrap().as_bytes())
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(r)
}
