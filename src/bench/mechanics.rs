//! `fdemtm bench --mechanics`: the coupled mechanical step (heat + CST + joints + integration)
//! per phase on a generated unit square.

use super::{rss_bytes, unit_square};
use crate::case::load_str;
use crate::comm::Comm;
use crate::model::distribute;
use crate::solver::assemble;
use crate::thermal::solve::HeatLedger;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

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
    let mesh = unit_square(triangles);
    let text = format!(
        r#"name = "bench_mechanics"
[physics]
thermal = true
mechanics = true
fracture = true
{mesh}[[material]]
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
        crate::guard::print_line(&j);
        if let Some(p) = json {
            crate::io::write_bytes_atomic(p, j.as_bytes()).map_err(|e| e.to_string())?;
        }
    }
    Ok(r)
}
