//! `fdemtm bench`: measures the heat step on a generated unit square of about N triangles, on
//! however many ranks it runs: explicit and implicit (backward Euler) node updates per second,
//! time per step, halo time share, bytes exchanged per step, memory per triangle. Measures
//! only; tests never assert wall time.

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
    pub implicit_s_per_step: f64,
    pub implicit_cg_iterations_per_step: f64,
    pub implicit_node_updates_per_s: f64,
    pub halo_bytes_per_explicit_step: f64,
    /// Largest resident set of any rank after set-up, per triangle of that rank (bytes).
    pub rss_bytes_per_triangle: f64,
}

fn rss_bytes() -> f64 {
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
    // a Delaunay-refined mesh of target size h has about 3.7 / h^2 triangles per unit area
    // (1.6 per equilateral triangle of side h)
    let h = (3.7 / triangles as f64).sqrt();
    let text = format!(
        r#"name = "bench_heat"
[mesh]
generator = "rectangle"
width = 1.0
height = 1.0
element_size = {h:e}
[[material]]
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
        );
        iters += r.iterations;
    }
    comm.barrier();
    let im = t2.elapsed().as_secs_f64();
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
        halo_bytes_per_explicit_step: bytes / steps_f,
        rss_bytes_per_triangle: rss,
    };
    if comm.is_root() {
        println!("{}", serde_json::to_string_pretty(&r).unwrap());
        if let Some(j) = json {
            crate::io::write_bytes_atomic(j, serde_json::to_string_pretty(&r).unwrap().as_bytes())
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(r)
}

/// Mechanical step benchmark figures (global).
#[derive(Clone, Debug, Serialize)]
pub struct MechBenchResult {
    pub ranks: usize,
    pub threads_per_rank: usize,
    pub triangles: u64,
    pub joints_per_rank_max: u64,
    pub steps: usize,
    pub s_per_step: f64,
    pub triangle_steps_per_s: f64,
    /// Seconds per step in each phase (max over ranks).
    pub phase_heat: f64,
    pub phase_exchange: f64,
    pub phase_triangles: f64,
    pub phase_joints: f64,
    pub phase_assembly: f64,
    pub phase_integration: f64,
    pub rss_bytes_per_triangle: f64,
}

/// The coupled step (explicit heat + CST + joints + central difference, one shared step) on a
/// generated unit square of about N triangles, left edge fixed and heated, right edge pulled.
pub fn run_mechanics(
    comm: &Comm,
    triangles: usize,
    steps: usize,
    json: Option<&Path>,
) -> Result<MechBenchResult, String> {
    let h = (3.7 / triangles as f64).sqrt();
    let text = format!(
        r#"name = "bench_mechanics"
[physics]
thermal = true
mechanics = true
fracture = true
[mesh]
generator = "rectangle"
width = 1.0
height = 1.0
element_size = {h:e}
[[material]]
density = 2700.0
specific_heat = 800.0
conductivity = 3.0
young_modulus = 50e9
poisson_ratio = 0.25
thermal_expansion = 1e-5
tensile_strength = 5e6
cohesion = 20e6
friction_angle = 30.0
fracture_energy_mode1 = 20.0
fracture_energy_mode2 = 100.0
[thermal]
scheme = "explicit"
initial_temperature = 293.15
[[thermal.boundary]]
name = "left"
type = "temperature"
value = 393.15
[mechanics]
plane = "stress"
coupling = "dynamic"
damping = 0.1
[[mechanics.boundary]]
name = "left"
type = "fixed"
[[mechanics.boundary]]
name = "right"
type = "traction"
tx = 1e6
[time]
end = 1.0
[output]
fields = false
"#
    );
    let scene = load_str(&text, Path::new("bench_mechanics.toml")).map_err(|e| e.to_string())?;
    let (sub, _) = distribute(comm, &scene, None)?;
    let mut th = assemble(comm, &scene, &sub)?;
    let mut mech = crate::coupled::assemble_mechanics(comm, &scene, &sub)?;
    let dt = 0.5 / 0.85 * mech.stable_time_step(comm);
    let mut ledger = HeatLedger::default();
    let mut heat = 0.0;
    mech.compute_forces(comm, 0.0);
    comm.barrier();
    mech.timers = Default::default();
    let t0 = Instant::now();
    for k in 0..steps {
        let th0 = Instant::now();
        th.explicit_step(comm, k as f64 * dt, dt, &mut ledger);
        crate::coupled::thermal_load(&mut mech, &th, 293.15);
        heat += th0.elapsed().as_secs_f64();
        mech.advance(dt);
        mech.compute_forces(comm, (k + 1) as f64 * dt);
    }
    comm.barrier();
    let wall = t0.elapsed().as_secs_f64();
    let st = steps.max(1) as f64;
    let tm = mech.timers;
    let r = MechBenchResult {
        ranks: comm.size(),
        threads_per_rank: rayon::current_num_threads(),
        triangles: sub.n_triangles_global,
        joints_per_rank_max: comm.max_u64(mech.joints.len() as u64),
        steps,
        s_per_step: wall / st,
        triangle_steps_per_s: sub.n_triangles_global as f64 * st / wall,
        phase_heat: comm.max(heat) / st,
        phase_exchange: comm.max(tm.exchange) / st,
        phase_triangles: comm.max(tm.triangles) / st,
        phase_joints: comm.max(tm.joints) / st,
        phase_assembly: comm.max(tm.assembly) / st,
        phase_integration: comm.max(tm.integration) / st,
        rss_bytes_per_triangle: comm.max(rss_bytes() / sub.n_triangles().max(1) as f64),
    };
    if comm.is_root() {
        let j = serde_json::to_string_pretty(&r).unwrap();
        println!("{j}");
        if let Some(p) = json {
            crate::io::write_bytes_atomic(p, j.as_bytes()).map_err(|e| e.to_string())?;
        }
    }
    Ok(r)
}
