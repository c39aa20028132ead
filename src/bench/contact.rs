//! `fdemtm bench --contact`: contact detection (rebuild, broad phase), pair forces and the
//! mechanical step with contact, on a granular (every joint broken) and an intact unit square,
//! against the same square without contact; its steps are the run's explicit step
//! (`crate::step::explicit_step`).

use super::{rss_bytes, unit_square};
use crate::case::load_str;
use crate::comm::Comm;
use crate::model::distribute;
use crate::step::explicit_step;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// Figures of one configuration of the contact benchmark (global unless said otherwise; times
/// are wall seconds, max over ranks; "per participant" and "per pair" divide a wall time by the
/// global count, so they are machine-wide costs with every rank busy).
#[derive(Clone, Debug, Serialize)]
pub struct ContactCaseResult {
    /// `granular` (every joint broken: each triangle a discrete element), `intact` (joints
    /// intact, contact on: only the free boundary in search) or `intact_no_contact`.
    pub case: String,
    pub contact: bool,
    /// Triangles in contact search (participants), all ranks, and their share of all.
    pub participants: u64,
    pub participant_share: f64,
    /// Contact ghosts (other ranks' participants sent by the borders phase), all ranks.
    pub ghosts: u64,
    /// Candidate pairs (each kept by one rank) and pairs per participant.
    pub pairs: u64,
    pub pairs_per_participant: f64,
    /// Pairs touching (positive overlap) at the first evaluation and at the last timed step.
    pub touching_first: u64,
    pub touching: u64,
    /// The first build of the set (participants, borders, broad phase, allocations).
    pub first_build_s: f64,
    /// Forced rebuilds timed (`invalidate` then one evaluation) and the time of one: borders
    /// phase + broad phase + pair filtering + reverse lists (the `detection` timer).
    pub rebuilds_timed: usize,
    pub rebuild_s: f64,
    pub rebuild_ns_per_participant: f64,
    /// The broad phase alone (`BroadPhase::find_pairs` on the owned participants' boxes,
    /// without ghosts), timed apart; its share of the rebuild.
    pub broad_phase_s: f64,
    pub broad_phase_ns_per_participant: f64,
    /// Box tests of one rebuild, all ranks, per participant.
    pub box_tests_per_participant: f64,
    /// Timed mechanical steps, untimed steps before them, and rebuilds that happened during
    /// both (buffer or breakage).
    pub steps: usize,
    pub settle_steps: usize,
    pub rebuilds_during_steps: u64,
    /// Per step: the buffer test (largest participant displacement since the rebuild, then a
    /// global max), the narrow phase over all candidate pairs, the forward and reverse
    /// contact exchange, and the gather of contributions per owned triangle (the rest of the
    /// step's contact phase).
    pub buffer_check_s_per_step: f64,
    pub forces_s_per_step: f64,
    pub forces_ns_per_pair: f64,
    pub forces_ns_per_participant: f64,
    pub contact_exchange_s_per_step: f64,
    pub contact_gather_s_per_step: f64,
    /// The pair kernel alone, one thread, over this rank's pairs of two owned triangles at the
    /// end (rank 0): nanoseconds per touching pair and per candidate that does not touch.
    pub kernel_ns_touching_1thread: f64,
    pub kernel_ns_not_touching_1thread: f64,
    /// The full mechanical step (CST + joints + contact + assembly + central difference).
    pub s_per_step: f64,
    pub triangle_steps_per_s: f64,
    /// Seconds per step in each phase (max over ranks).
    pub phase_exchange: f64,
    pub phase_triangles: f64,
    pub phase_joints: f64,
    pub phase_contact: f64,
    pub phase_assembly: f64,
    pub phase_integration: f64,
    pub rss_bytes_per_triangle: f64,
}

/// Contact benchmark figures.
#[derive(Clone, Debug, Serialize)]
pub struct ContactBenchResult {
    pub ranks: usize,
    pub threads_per_rank: usize,
    pub triangles: u64,
    pub joints: u64,
    pub cases: Vec<ContactCaseResult>,
}

/// Relative inflation of every grain about its centroid in the granular case: neighbours
/// overlap at the start (a pre-compressed packing in a closed box; the initial contact stress
/// is ~ 2 x penalty x this, ~10 MPa, and relaxes as the grains compress elastically).
const GRAIN_INFLATION: f64 = 1e-5;

/// The contact benchmark on a generated unit square of about N triangles, mechanics only
/// (CST + joints + contact + damped central difference), every side fixed, gravity. Three
/// configurations on the same mesh: `granular` (every joint broken at the start, each grain
/// inflated by [`GRAIN_INFLATION`]: every triangle is a discrete element in contact search,
/// a confined packing), `intact` (joints intact, contact on: only triangles on the free
/// boundary in search) and `intact_no_contact`. Per configuration: the first build of the
/// contact set, `rebuilds` forced candidate rebuilds, (granular only) `settle` untimed steps
/// so the contact state is past the start-up transient (the local dynamics per step do not
/// depend on the mesh size, since the step scales with the element size: the same step count
/// gives the same contact state at every size), then `steps` timed steps.
pub fn run_contact(
    comm: &Comm,
    triangles: usize,
    steps: usize,
    rebuilds: usize,
    settle: usize,
    json: Option<&Path>,
) -> Result<ContactBenchResult, String> {
    let mesh = unit_square(triangles);
    let scene_text = |contact: bool| {
        let contact_table = if contact {
            "[contact]\npenalty = 5e11\nfriction = 0.5\nbuffer = 0.3\n"
        } else {
            ""
        };
        format!(
            r#"name = "bench_contact"
[physics]
thermal = false
mechanics = true
fracture = true
contact = {contact}
{mesh}[[material]]
density = 2700.0
young_modulus = 50e9
poisson_ratio = 0.25
normal_penalty = 5e11
tensile_strength = 5e6
cohesion = 20e6
friction_angle = 30.0
fracture_energy_mode1 = 20.0
fracture_energy_mode2 = 100.0
[mechanics]
plane = "stress"
coupling = "dynamic"
damping = 0.1
gravity = [0.0, -9.81]
[[mechanics.boundary]]
name = "bottom"
type = "fixed"
[[mechanics.boundary]]
name = "left"
type = "fixed"
[[mechanics.boundary]]
name = "right"
type = "fixed"
[[mechanics.boundary]]
name = "top"
type = "fixed"
{contact_table}[time]
end = 1.0
[output]
fields = false
"#
        )
    };
    let with =
        load_str(&scene_text(true), Path::new("bench_contact.toml")).map_err(|e| e.to_string())?;
    let without =
        load_str(&scene_text(false), Path::new("bench_contact.toml")).map_err(|e| e.to_string())?;
    let (sub, _) = distribute(comm, &with, None)?;
    let n_glob = sub.n_triangles_global;
    let mut cases = Vec::new();
    let mut joints = 0;
    for case in ["granular", "intact", "intact_no_contact"] {
        let scene = if case == "intact_no_contact" {
            &without
        } else {
            &with
        };
        let mut mech = crate::coupled::assemble_mechanics(comm, scene, &sub)?;
        joints = comm.sum_u64(
            mech.joint_tri
                .iter()
                .filter(|t| (t[0] as usize) < mech.n_tri)
                .count() as u64,
        );
        if case == "granular" {
            mech.state.broken.iter_mut().for_each(|b| *b = true);
            for t in 0..mech.n_tri {
                let i = 3 * t;
                let cx = (mech.x[i] + mech.x[i + 1] + mech.x[i + 2]) / 3.0;
                let cy = (mech.y[i] + mech.y[i + 1] + mech.y[i + 2]) / 3.0;
                for c in i..i + 3 {
                    mech.x[c] = cx + (1.0 + GRAIN_INFLATION) * (mech.x[c] - cx);
                    mech.y[c] = cy + (1.0 + GRAIN_INFLATION) * (mech.y[c] - cy);
                }
            }
            if let Some(cs) = mech.contact.as_mut() {
                cs.invalidate();
            }
        }
        let dt = 0.5 / 0.85 * mech.stable_time_step(comm);
        // the step stops where contact found a fragment beyond the allowed region
        let failure = |m: &crate::mechanics::problem::MechanicalProblem| {
            let f = m.contact.as_ref().and_then(|c| c.failure.clone());
            format!("contact bench ({case}): {}", f.unwrap_or_default())
        };
        comm.barrier();
        // first build
        mech.compute_forces(comm, 0.0);
        comm.barrier();
        let first = mech.contact.as_ref().map(|c| c.stats).unwrap_or_default();
        let touching_first = comm.sum_u64(first.touching as u64);
        // forced rebuilds: participants, borders, broad phase, pairs, reverse lists
        let nreb = if mech.contact.is_some() { rebuilds } else { 0 };
        for _ in 0..nreb {
            if let Some(cs) = mech.contact.as_mut() {
                cs.invalidate();
            }
            mech.compute_forces(comm, 0.0);
        }
        comm.barrier();
        let after_reb = mech.contact.as_ref().map(|c| c.stats).unwrap_or_default();
        // the broad phase alone on the owned participants' boxes
        let mut broad_s = 0.0;
        if let Some(cs) = mech.contact.as_ref() {
            let margin = 0.5 * cs.settings.buffer;
            let boxes: Vec<[f64; 4]> = cs
                .participants
                .iter()
                .map(|&t| {
                    let i = 3 * t as usize;
                    crate::contact::broad::triangle_box(
                        [mech.x[i], mech.x[i + 1], mech.x[i + 2]],
                        [mech.y[i], mech.y[i + 1], mech.y[i + 2]],
                        margin,
                    )
                })
                .collect();
            let mut bp = crate::contact::broad::BroadPhase::new();
            let mut out = Vec::new();
            bp.find_pairs(&boxes, &mut out)?;
            let reps = rebuilds.max(1);
            let t = Instant::now();
            for _ in 0..reps {
                bp.find_pairs(&boxes, &mut out)?;
            }
            broad_s = comm.max(t.elapsed().as_secs_f64() / reps as f64);
        }
        // settle (granular only), then timed steps
        let settle_steps = if case == "granular" { settle } else { 0 };
        for _ in 0..settle_steps {
            explicit_step(comm, &mut mech, 0.0, dt).map_err(|_| failure(&mech))?;
        }
        let before = mech.contact.as_ref().map(|c| c.stats).unwrap_or_default();
        mech.timers = Default::default();
        comm.barrier();
        let t0 = Instant::now();
        for k in 0..steps {
            explicit_step(comm, &mut mech, (k + 1) as f64 * dt, dt).map_err(|_| failure(&mech))?;
        }
        comm.barrier();
        let wall = t0.elapsed().as_secs_f64();
        let end = mech.contact.as_ref().map(|c| c.stats).unwrap_or_default();
        let kernel = kernel_split(&mech, dt);
        let st = steps.max(1) as f64;
        let rb = nreb.max(1) as f64;
        let tm = mech.timers;
        let participants = comm.sum_u64(end.participants as u64);
        let pairs = comm.sum_u64(end.pairs as u64);
        let np = participants.max(1) as f64;
        let npairs = pairs.max(1) as f64;
        let rebuild_s = comm.max(after_reb.detection - first.detection) / rb;
        let forces = comm.max(end.forces - before.forces) / st;
        let check = comm.max(end.detection - before.detection) / st;
        let cex = comm.max(end.exchange - before.exchange) / st;
        let gather = comm.max(
            tm.contact
                - ((end.detection - before.detection)
                    + (end.exchange - before.exchange)
                    + (end.forces - before.forces)),
        ) / st;
        let r = ContactCaseResult {
            case: case.to_string(),
            contact: mech.contact.is_some(),
            participants,
            participant_share: participants as f64 / n_glob as f64,
            ghosts: comm.sum_u64(end.ghosts as u64),
            pairs,
            pairs_per_participant: pairs as f64 / np,
            touching_first,
            touching: comm.sum_u64(end.touching as u64),
            first_build_s: comm.max(first.detection),
            rebuilds_timed: nreb,
            rebuild_s,
            rebuild_ns_per_participant: 1e9 * rebuild_s / np,
            broad_phase_s: broad_s,
            broad_phase_ns_per_participant: 1e9 * broad_s / np,
            box_tests_per_participant: comm.sum_u64(after_reb.box_tests - first.box_tests) as f64
                / rb
                / np,
            steps,
            settle_steps,
            rebuilds_during_steps: comm.max_u64(end.rebuilds - after_reb.rebuilds),
            buffer_check_s_per_step: check,
            forces_s_per_step: forces,
            forces_ns_per_pair: 1e9 * forces / npairs,
            forces_ns_per_participant: 1e9 * forces / np,
            contact_exchange_s_per_step: cex,
            contact_gather_s_per_step: gather,
            kernel_ns_touching_1thread: kernel[0],
            kernel_ns_not_touching_1thread: kernel[1],
            s_per_step: wall / st,
            triangle_steps_per_s: n_glob as f64 * st / wall,
            phase_exchange: comm.max(tm.exchange) / st,
            phase_triangles: comm.max(tm.triangles) / st,
            phase_joints: comm.max(tm.joints) / st,
            phase_contact: comm.max(tm.contact) / st,
            phase_assembly: comm.max(tm.assembly) / st,
            phase_integration: comm.max(tm.integration) / st,
            rss_bytes_per_triangle: comm.max(rss_bytes() / sub.n_triangles().max(1) as f64),
        };
        if comm.is_root() {
            eprintln!(
                "{case}: {} in search, {} pairs, rebuild {:.3e} s, forces {:.3e} s/step, step {:.3e} s",
                r.participants, r.pairs, r.rebuild_s, r.forces_s_per_step, r.s_per_step
            );
        }
        cases.push(r);
    }
    let r = ContactBenchResult {
        ranks: comm.size(),
        threads_per_rank: rayon::current_num_threads(),
        triangles: n_glob,
        joints,
        cases,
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

/// The pair kernel timed on one thread over the contact set's pairs of two owned triangles:
/// `[ns per touching pair, ns per candidate not touching]` (NaN where there is none).
fn kernel_split(mech: &crate::mechanics::problem::MechanicalProblem, dt: f64) -> [f64; 2] {
    use crate::contact::narrow::{pair_response, ContactTriangle};
    let Some(cs) = mech.contact.as_ref() else {
        return [f64::NAN; 2];
    };
    let n = mech.n_tri;
    let tri = |t: u32| {
        let t = t as usize;
        let i = 3 * t;
        ContactTriangle {
            x: [mech.x[i], mech.x[i + 1], mech.x[i + 2]],
            y: [mech.y[i], mech.y[i + 1], mech.y[i + 2]],
            vx: [mech.vx[i], mech.vx[i + 1], mech.vx[i + 2]],
            vy: [mech.vy[i], mech.vy[i + 1], mech.vy[i + 2]],
            mass: mech.geom.mass[t],
            size: mech.geom.size[t],
        }
    };
    let law = cs.settings.law;
    let mut lists = [Vec::new(), Vec::new()];
    for (p, &[a, b]) in cs.pairs.iter().enumerate() {
        if (a as usize) < n && (b as usize) < n {
            lists[usize::from(!cs.touching[p])].push(p);
        }
    }
    let mut out = [f64::NAN; 2];
    for (k, list) in lists.iter().enumerate() {
        if list.is_empty() {
            continue;
        }
        let t = Instant::now();
        for &p in list {
            let [a, b] = cs.pairs[p];
            let r = pair_response(&law, &tri(a), &tri(b), cs.history[p], dt);
            std::hint::black_box(r);
        }
        out[k] = 1e9 * t.elapsed().as_secs_f64() / list.len() as f64;
    }
    out
}
