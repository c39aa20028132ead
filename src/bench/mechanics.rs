//! `fdemtm bench --mechanics`: the coupled mechanical step (heat + CST + joints + integration)
//! per phase on a generated unit square, steps of the run's own time loop (`crate::step`); `--mechanics-only`: the peer comparison of explicit
//! FDEM codes, mechanics alone (joints on every inner edge, no heat, no contact) on a
//! structured block of N x N cells, two triangles per cell, bottom fixed, top pushed down.

use super::{rss_bytes, unit_square};
use crate::case::load_str;
use crate::comm::Comm;
use crate::coupled::RunControl;
use crate::model::distribute;
use crate::solver::Overrides;
use crate::step::{Run, RunOptions};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// Seconds per step in each phase of the mechanical step (max over ranks).
#[derive(Clone, Debug, Default, Serialize)]
pub struct MechPhases {
    /// Explicit heat step and thermal load (0 in `--mechanics-only`).
    pub heat: f64,
    /// Ghost positions forward.
    pub exchange: f64,
    pub triangles: f64,
    pub joints: f64,
    /// Fixed-order sums, residual and reactions.
    pub assembly: f64,
    /// Adaptive joints: tie-node sums and activation checks (0 without ties).
    pub ties: f64,
    /// Damped central difference.
    pub integration: f64,
}

/// Mechanical step benchmark figures (global).
#[derive(Clone, Debug, Serialize)]
pub struct MechBenchResult {
    /// `"coupled"` (`--mechanics`) or `"mechanics_only"` (`--mechanics-only`).
    pub scene: String,
    pub ranks: usize,
    pub threads: usize,
    pub triangles: u64,
    pub joints: u64,
    pub joints_per_rank_max: u64,
    pub steps: usize,
    /// Mechanical steps per heat step (the heat's own step, as in a dynamic coupled run).
    pub heat_interval: u64,
    pub s_per_step: f64,
    pub triangle_steps_per_s: f64,
    /// Triangle-steps per CPU second of the processes (user + system time of every rank):
    /// the rate per core, robust to other load on the machine.
    pub triangle_steps_per_cpu_s: f64,
    /// Bytes of the mechanical state (every array the step reads or writes) per triangle,
    /// largest rank.
    pub bytes_per_triangle: f64,
    /// Resident memory of the largest rank after the run over its triangles (the set-up's
    /// peak included: the allocator keeps freed memory).
    pub rss_bytes_per_triangle: f64,
    pub phases_s: MechPhases,
    /// Mechanical time step (s): half the stable estimate.
    pub time_step: f64,
}

/// The coupled step (explicit heat every `heat_interval` steps + thermal load + CST + joints +
/// central difference) on a generated unit square of about N triangles, left edge fixed and
/// heated, right edge pulled.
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
{mesh}{ROCK}thermal_expansion = 1e-5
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
safety = 0.5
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
    time_steps(comm, "coupled", &text, steps, json)
}

/// Mechanics alone on a structured block of `n x n` cells (`n = round(sqrt(triangles / 2))`)
/// of a 1 m square: joints with the full law on every inner edge (fracture on), no heat, no
/// contact, bottom fixed, top pushed down at 0.01 m/s, dynamic (undamped central difference
/// at half the stable step). What the serial FDEM codes (Y2D and its kin) run.
/// `adaptive`: intact joints as ties (`fracture.joints = "adaptive"`), each step checking
/// every tied joint for activation; the dynamic run keeps the penalty's stable step.
pub fn run_mechanics_only(
    comm: &Comm,
    triangles: usize,
    steps: usize,
    adaptive: bool,
    json: Option<&Path>,
) -> Result<MechBenchResult, String> {
    let n = ((triangles as f64 / 2.0).sqrt().round() as usize).max(1);
    let h = 1.0 / n as f64;
    let text = format!(
        r#"name = "bench_mechanics_only"
[physics]
thermal = false
mechanics = true
fracture = true
[mesh]
generator = "block"
width = 1.0
height = 1.0
element_size = {h:e}
allow_large = true
{ROCK}[mechanics]
plane = "stress"
coupling = "dynamic"
damping = 0.0
safety = 0.5
[[mechanics.boundary]]
name = "bottom"
type = "fixed"
[[mechanics.boundary]]
name = "top"
type = "velocity"
vy = -0.01
[time]
end = 1.0
[output]
fields = false
"#
    );
    let text = match adaptive {
        true => format!("{text}[fracture]\njoints = \"adaptive\"\n"),
        false => text,
    };
    time_steps(comm, "mechanics_only", &text, steps, json)
}

/// The rock of both scenes (a granite-like material; heat and expansion keys where used).
const ROCK: &str = r#"[[material]]
density = 2700.0
specific_heat = 800.0
conductivity = 3.0
young_modulus = 50e9
poisson_ratio = 0.25
tensile_strength = 5e6
cohesion = 20e6
friction_angle = 30.0
fracture_energy_mode1 = 20.0
fracture_energy_mode2 = 100.0
"#;

/// Sets the scene up and times `steps` steps of the run's time loop (`crate::step`), dynamic
/// at half the stable mechanical step (`mechanics.safety = 0.5` in the scenes).
fn time_steps(
    comm: &Comm,
    scene_name: &str,
    text: &str,
    steps: usize,
    json: Option<&Path>,
) -> Result<MechBenchResult, String> {
    let scene = load_str(text, Path::new("bench_mechanics.toml")).map_err(|e| e.to_string())?;
    let (sub, _) = distribute(comm, &scene, None)?;
    let options = RunOptions {
        overrides: &Overrides::default(),
        extra_times: &[],
        progress: false,
        mechanics: true,
    };
    let mut control = RunControl::default();
    let no_output = &mut |_: f64, _: Option<&_>, _: Option<&mut _>| Ok(());
    let mut run =
        Run::start(comm, &scene, &sub, options, &mut control, no_output).map_err(String::from)?;
    comm.barrier();
    let mech = &mut run.mech.as_mut().expect("mechanics").problem;
    mech.timers = Default::default();
    let heat_s0 = run.summary.heat_s;
    let cpu0 = cpu_seconds();
    let t0 = Instant::now();
    for _ in 0..steps {
        if run.done() {
            break;
        }
        run.step(no_output).map_err(String::from)?;
    }
    comm.barrier();
    let wall = t0.elapsed().as_secs_f64();
    let cpu = comm.sum(cpu_seconds() - cpu0);
    let st = steps.max(1) as f64;
    let heat_s = run.summary.heat_s - heat_s0;
    let (every, dt) = (run.summary.heat_interval, run.summary.mechanical_time_step);
    let mech = run.finish().mech.expect("mechanics");
    let tm = mech.timers;
    let tri_steps = sub.n_triangles_global as f64 * st;
    let r = MechBenchResult {
        scene: scene_name.into(),
        ranks: comm.size(),
        threads: rayon::current_num_threads(),
        triangles: sub.n_triangles_global,
        joints: comm.sum_u64(mech.owned_joints() as u64),
        joints_per_rank_max: comm.max_u64(mech.joints.len() as u64),
        steps,
        heat_interval: every,
        s_per_step: wall / st,
        triangle_steps_per_s: tri_steps / wall,
        triangle_steps_per_cpu_s: tri_steps / cpu,
        bytes_per_triangle: comm.max(mech.heap_bytes() as f64 / sub.n_triangles().max(1) as f64),
        rss_bytes_per_triangle: comm.max(rss_bytes() / sub.n_triangles().max(1) as f64),
        time_step: dt,
        phases_s: MechPhases {
            heat: comm.max(heat_s) / st,
            exchange: comm.max(tm.exchange) / st,
            triangles: comm.max(tm.triangles) / st,
            joints: comm.max(tm.joints) / st,
            assembly: comm.max(tm.assembly) / st,
            ties: comm.max(tm.ties) / st,
            integration: comm.max(tm.integration) / st,
        },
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

/// User + system CPU seconds of this process (all its threads).
fn cpu_seconds() -> f64 {
    // SAFETY: getrusage writes into the struct it is given
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    let s = |t: libc::timeval| t.tv_sec as f64 + 1e-6 * t.tv_usec as f64;
    s(u.ru_utime) + s(u.ru_stime)
}
