//! The mechanics of a run, the pieces the time loop (`crate::step`) calls: the mechanical
//! problem of a scene, the thermal load, the quasi-static equilibrium (Newton, falling back
//! to the damped relaxation), the explicit step's contact check, the energy guard, the crack
//! closure's heat, the checkpoints and their restore, and the run's summary; `run_coupled`,
//! a run with mechanics (the loop with the scene's heat, if any).

use crate::bookkeeping::split_thermal_nodes;
use crate::case::{Coupling, LinearSolver, MechanicsSetup, Scene};
use crate::checkpoint::{CheckpointPlan, CheckpointState, Scalars};
use crate::comm::messages::CrackEvent;
use crate::comm::Comm;
use crate::contact::narrow::ContactLaw;
use crate::contact::set::ContactSettings;
use crate::mechanics::joint::{BreakContext, BreakEvent, BreakMode};
use crate::mechanics::material::{ElasticConstants, JointMaterial};
use crate::mechanics::newton::{newton_equilibrium, EquilibriumStats, NewtonSolver};
use crate::mechanics::problem::{MechanicalEnergy, MechanicalProblem, MechanicalSettings};
use crate::solver::{assemble, Overrides};
use crate::step::{Run, RunOptions};
use crate::subdomain::Subdomain;
use crate::thermal::problem::ThermalProblem;
use crate::thermal::solve::HeatLedger;
use crate::thermal::{StepController, StepLog};
use std::time::Instant;

/// What a coupled run reports at its end (its counters are also a checkpoint's).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct CoupledSummary {
    pub coupling: String,
    /// Heat steps (quasi-static) or shared steps (dynamic).
    pub steps: u64,
    /// Mechanical steps in all (relaxation iterations included).
    pub mechanical_steps: u64,
    /// Equilibria that missed their tolerance (relaxation at its step limit, also after a
    /// Newton fallback), and the times at which they did.
    pub unconverged_relaxations: u64,
    pub unconverged_times: Vec<f64>,
    /// `newton` or `relaxation` (quasi-static), `none` (dynamic).
    pub equilibrium: String,
    /// Newton's linear steps: `direct` (MUMPS) or `krylov` (GMRES + GAMG, direct after a
    /// failure); empty without Newton.
    #[serde(default)]
    pub linear_solver: String,
    /// Newton: iterations, linear (Krylov) iterations, damage passes, and the equilibria that
    /// fell back to the damped explicit relaxation (and when).
    pub newton_iterations: u64,
    pub linear_iterations: u64,
    pub damage_passes: u64,
    /// Linear solves by the direct factorisation (every one with `linear_solver = direct`,
    /// else those after a Krylov failure).
    pub direct_solves: u64,
    /// Newton: tangent assemblies (the other iterations reused an earlier iterate's tangent).
    #[serde(default)]
    pub tangent_assemblies: u64,
    /// Newton: further rounds of damage passes that crack cascades took at one load level.
    #[serde(default)]
    pub cascade_rounds: u64,
    /// Newton: systems built again for contact pairs outside the preallocated pattern, and
    /// assemblies' growths of the matrix storage beyond it (0 expected: each is a copy of
    /// the whole matrix).
    #[serde(default)]
    pub pattern_rebuilds: u64,
    #[serde(default)]
    pub pattern_growths: u64,
    /// Newton: passes inside cascades that stagnated short of the tolerance and had their
    /// damage updated all the same.
    #[serde(default)]
    pub inexact_passes: u64,
    /// Newton: damage passes solved with an Anderson-mixed damage
    /// (`mechanics.damage_acceleration`).
    #[serde(default)]
    pub mixed_passes: u64,
    /// Fallbacks whose relaxation handed back to Newton once the cascade had arrested, and
    /// Newton then converged (the others relaxed to the tolerance).
    #[serde(default)]
    pub handbacks: u64,
    pub fallbacks: u64,
    pub fallback_times: Vec<f64>,
    /// Equilibria solved (quasi-static), the t = 0 one included.
    pub equilibria: u64,
    /// Seconds in the heat steps, the equilibria (Newton assembly and linear solves apart),
    /// and the explicit steps.
    pub heat_s: f64,
    pub equilibrium_s: f64,
    pub assembly_s: f64,
    pub linear_s: f64,
    pub mechanical_time_step: f64,
    pub mechanical_stable_limit: f64,
    pub thermal_time_step: f64,
    /// Dynamic coupling: mechanical steps per heat step (the heat advances every so many
    /// explicit mechanical steps, the thermal load with it); 1 quasi-static.
    #[serde(default)]
    pub heat_interval: u64,
    pub end_time: f64,
    pub broken_joints: u64,
    /// Total initial length of the broken joints (m): the crack length of the run.
    pub broken_length: f64,
    /// Rebuilds of the thermal topology after joints broke (bookkeeping steps that split
    /// thermal nodes).
    pub thermal_rebuilds: u64,
    /// Error-controlled heat steps (None: fixed steps).
    #[serde(default)]
    pub adaptive: Option<StepLog>,
    #[serde(skip)]
    pub energy: MechanicalEnergy,
    /// Wall seconds, the segments before a restart included.
    pub wall_s: f64,
    pub outputs: usize,
    /// Every crack event of the run (global, sorted by time).
    #[serde(skip)]
    pub crack_events: Vec<BreakEvent>,
    /// Contact (None when it does not run).
    #[serde(skip)]
    pub contact: Option<ContactSummary>,
    /// Checkpoints written and restarts taken (over all segments of the run), and the seconds
    /// spent writing the checkpoints.
    pub checkpoints: u64,
    pub checkpoint_s: f64,
    /// Seconds in the fracture bookkeeping (rank 0's clock): the thermal nodes split across
    /// newly broken joints on the ranks that hold them, then the thermal problem assembled
    /// again on each rank (the heat matrix is built at the next heat step, see
    /// `bookkeeping_steps`).
    #[serde(default)]
    pub bookkeeping_s: f64,
    /// Broken joints the bookkeeping split thermal nodes across (all ranks, each once).
    #[serde(default)]
    pub split_joints: u64,
    /// How intact joints were modelled: `penalty` or `adaptive` (ties).
    #[serde(default)]
    pub joint_mode: String,
    /// Adaptive joints: joints activated (untied, the law put on them), all ranks, and of
    /// them those whose traction was already at or above the strength when found.
    #[serde(default)]
    pub activated_joints: u64,
    #[serde(default)]
    pub activated_over_strength: u64,
    /// Every bookkeeping step, [`BOOKKEEPING_COLUMNS`]: time (s), joints split (all ranks),
    /// and rank 0's seconds in the exchange (waiting for the neighbours included), in its own
    /// work on the stars, in the thermal lists, in the reassembly of the thermal problem, and
    /// in the creation, assembly and multigrid set-up of the new heat matrix in the next heat
    /// step (implicit schemes; its first try).
    #[serde(default)]
    pub bookkeeping_steps: Vec<[f64; 7]>,
    /// Seconds creating and assembling the heat matrix and setting up its preconditioner in
    /// the last heat step's first try (0: reused, or explicit).
    #[serde(skip)]
    pub heat_matrix_s: f64,
    pub restarts: u64,
    /// Columns of a checkpoint's crack event rows ([`EVENT_COLUMNS`]; absent, 0, in
    /// checkpoints whose rows had the first 8 only).
    #[serde(default)]
    pub event_columns: u64,
    /// The newest checkpoint this segment wrote.
    #[serde(skip)]
    pub last_checkpoint: Option<std::path::PathBuf>,
    /// The stop signal that ended this segment early (after a checkpoint), if any.
    #[serde(skip)]
    pub interrupted: Option<i32>,
}

impl CoupledSummary {
    /// Counts one Newton equilibrium in.
    fn add_newton(&mut self, st: &EquilibriumStats) {
        self.newton_iterations += st.newton_iterations;
        self.linear_iterations += st.linear_iterations;
        self.damage_passes += st.passes;
        self.direct_solves += st.direct_solves;
        self.tangent_assemblies += st.assemblies;
        self.cascade_rounds += st.cascade_rounds;
        self.pattern_rebuilds += st.pattern_rebuilds;
        self.pattern_growths += st.pattern_growths;
        self.inexact_passes += st.inexact_passes;
        self.mixed_passes += st.mixed_passes;
        self.assembly_s += st.assembly_s;
        self.linear_s += st.linear_s;
    }
}

/// Checkpoints and restart of a run (none by default).
#[derive(Default)]
pub struct RunControl {
    /// When and where to write checkpoints (None: never, a stop signal included).
    pub checkpoints: Option<CheckpointPlan>,
    /// The state to continue from.
    pub restart: Option<CheckpointState>,
    /// The case file's text (stored in checkpoints, checked at restarts).
    pub case_text: String,
    /// Poll the stop signals (see [`crate::signals`]).
    pub stop_on_signal: bool,
}

/// Names of the columns of [`CoupledSummary::bookkeeping_steps`].
pub const BOOKKEEPING_COLUMNS: [&str; 7] = [
    "time",
    "joints",
    "exchange_s",
    "rebind_s",
    "thermal_lists_s",
    "thermal_reassembly_s",
    "heat_matrix_next_step_s",
];

/// Contact statistics of a run (global).
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactSummary {
    /// Triangles in contact search at the end, and their share of all triangles.
    pub participants: u64,
    pub share: f64,
    /// Candidate rebuilds (borders + broad phase).
    pub rebuilds: u64,
    /// Candidate pairs and touching pairs at the end.
    pub pairs: u64,
    pub touching: u64,
    /// Contact ghosts (participants held by a second rank) at the end.
    pub ghosts: u64,
    /// Work of the contact forces (J/m).
    pub work: f64,
}

/// Why a run stopped before its end, by kind: callers decide on the kind (keep the output
/// written so far, a verification's expected refusal), never on the message's text. The
/// message (`Display`) names the time, the quantity and what to change.
#[derive(Clone, Debug, PartialEq)]
pub enum RunError {
    /// The energy guard: the mechanical energy became NaN or infinite (`non_finite`) or grew
    /// without cause (J/m; `supplied`: the most the loads, damping, contact, heat and the
    /// initial state can account for). The output up to the last output time is complete.
    Energy {
        time: f64,
        non_finite: bool,
        kinetic: f64,
        elastic: f64,
        joints: f64,
        supplied: f64,
        dt: f64,
        limit: f64,
    },
    /// Contact found a fragment beyond the allowed region (`what`: which and where). The
    /// output up to the last output time is complete.
    Contact { time: f64, what: String },
    /// `mechanics.time_step` of case `file` is above the stable limit (refused at the start).
    StepAboveLimit { file: String, dt: f64, limit: f64 },
    /// Anything else (bad input, a failed solve, I/O): the message says what and where.
    Other(String),
}

impl RunError {
    /// The output written so far is complete up to the last output time and is kept.
    pub fn keep_output(&self) -> bool {
        matches!(self, RunError::Energy { .. } | RunError::Contact { .. })
    }
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Energy {
                time,
                non_finite,
                kinetic,
                elastic,
                joints,
                supplied,
                dt,
                limit,
            } => write!(
                f,
                "stopped at t = {time:.6e} s: the mechanical energy {} (kinetic {kinetic:.3e} \
                 J/m, elastic {elastic:.3e}, joints {joints:.3e}; supplied at most \
                 {supplied:.3e}); time step {dt:.3e} s, stable limit {limit:.3e} s. The output \
                 up to the last output time is kept.",
                if *non_finite {
                    "became NaN or infinite"
                } else {
                    "grows without cause"
                },
            ),
            RunError::Contact { time, what } => write!(
                f,
                "stopped at t = {time:.6e} s: {what}. The output up to the last output time is \
                 kept."
            ),
            RunError::StepAboveLimit { file, dt, limit } => write!(
                f,
                "{file}: mechanics.time_step = {dt:e} s is above the stable limit {limit:.6e} s \
                 (element size, modulus, joint penalty and damping): use at most that"
            ),
            RunError::Other(msg) => f.write_str(msg),
        }
    }
}

impl From<&str> for RunError {
    fn from(msg: &str) -> Self {
        RunError::Other(msg.to_string())
    }
}

impl From<String> for RunError {
    fn from(msg: String) -> Self {
        RunError::Other(msg)
    }
}

impl From<RunError> for String {
    fn from(e: RunError) -> String {
        e.to_string()
    }
}

/// Called at every output time with the heat state (if heat runs) and the mechanical state.
pub type CoupledObserver<'a> =
    dyn FnMut(f64, Option<&ThermalProblem>, &mut MechanicalProblem) -> Result<(), String> + 'a;

/// Mean element size for the critical damping: `sqrt(2 A_mean)` (global, bitwise the same
/// on any rank count).
pub fn mean_size(comm: &Comm, sub: &Subdomain) -> f64 {
    let areas: Vec<f64> = (0..sub.n_triangles())
        .map(|t| sub.triangle_area(t))
        .collect();
    // partition-independent, so that the damping is the same on any rank count
    let a = comm.sum_exact(&areas);
    (2.0 * a / sub.n_triangles_global as f64).sqrt()
}

/// Global bounding box of the mesh.
fn extent(comm: &Comm, sub: &Subdomain) -> ([f64; 2], [f64; 2]) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in &sub.node_xy {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (
        [comm.min(lo[0]), comm.min(lo[1])],
        [comm.max(hi[0]), comm.max(hi[1])],
    )
}

/// Weibull variate of mean 1 for joint `gid` (deterministic in seed and global id).
fn weibull_factor(seed: u64, gid: u64, modulus: f64) -> f64 {
    // splitmix64 of (seed, gid)
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(gid.wrapping_mul(0xBF58_476D_1CE4_E5B9));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    let u = ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    let scale = 1.0 / gamma(1.0 + 1.0 / modulus);
    scale * (-u.ln()).powf(1.0 / modulus)
}

/// The gamma function (Lanczos, g = 7), for x > 0.5.
fn gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    (2.0 * std::f64::consts::PI).sqrt() * t.powf(x + 0.5) * (-t).exp() * a
}

/// Builds the mechanical problem of a subdomain from a scene (collective for the damping).
pub fn assemble_mechanics(
    comm: &Comm,
    scene: &Scene,
    sub: &Subdomain,
) -> Result<MechanicalProblem, String> {
    let me = scene
        .mechanics
        .as_ref()
        .ok_or("the case has no mechanics")?;
    let bound = scene
        .bind(&sub.region_names, &sub.boundary_names)
        .map_err(|e| e.to_string())?;
    let h = mean_size(comm, sub);
    let mu_c = bound
        .elastic
        .iter()
        .map(|m: &ElasticConstants| 2.0 * h * (m.density * m.young).sqrt())
        .fold(0.0, f64::max);
    let damping = match (me.damping, me.coupling) {
        (Some(f), _) => f * mu_c,
        (None, Coupling::Dynamic) => 0.0,
        (None, Coupling::QuasiStatic) => {
            // critical for the slowest mode: mu = 2 m omega_1, omega_1 = pi c / L
            let (lo, hi) = extent(comm, sub);
            let l = (hi[0] - lo[0]).max(hi[1] - lo[1]);
            bound
                .elastic
                .iter()
                .map(|m| {
                    let c = (m.wave_modulus() / m.density).sqrt();
                    2.0 * (m.density * h * h / 6.0) * std::f64::consts::PI * c / l
                })
                .fold(0.0, f64::max)
        }
    };
    let contact = match &scene.contact {
        None => None,
        Some(c) => {
            let penalty = c.penalty.unwrap_or_else(|| {
                bound
                    .joints
                    .iter()
                    .map(|j| j.normal_penalty)
                    .fold(0.0, f64::max)
            });
            let friction = c.friction.unwrap_or_else(|| {
                let angles: Vec<f64> = scene
                    .materials
                    .iter()
                    .filter_map(|m| m.friction_angle)
                    .collect();
                if angles.is_empty() {
                    0.0
                } else {
                    angles
                        .iter()
                        .fold(f64::INFINITY, |a, &b| a.min(b))
                        .to_radians()
                        .tan()
                }
            });
            let (lo, hi) = extent(comm, sub);
            Some(ContactSettings {
                law: ContactLaw {
                    penalty,
                    tangential_penalty: c.tangential_penalty.unwrap_or(penalty),
                    friction,
                    damping_ratio: c.damping_ratio,
                },
                buffer: c.buffer * h,
                domain: [lo[0], lo[1], hi[0], hi[1]],
                max_extent: c.max_extent,
                stick_in_equilibrium: c.stick_in_equilibrium,
            })
        }
    };
    let settings = MechanicalSettings {
        damping,
        gravity: me.gravity,
        initial_stress: me.initial_stress,
        contact,
    };
    let mut p = MechanicalProblem::new(
        sub,
        &bound.elastic,
        &bound.joints,
        &bound.mech_conditions,
        settings,
    )?;
    p.reference_temperature = me.reference_temperature;
    let e_max = bound.elastic.iter().map(|m| m.young).fold(0.0, f64::max);
    p.force_floor = 1e-9 * e_max * h;
    // grain boundaries: their joints take [fracture.grain_boundary] (after the regions')
    if let Some((index, gb)) = crate::joint_sets::grain_boundaries(scene) {
        let (table, of_joint) = p.joint_materials();
        let n = table.len() as u32;
        let mut all = table.to_vec();
        for m in table {
            let g = crate::joint_sets::grain_boundary_material(m, gb);
            g.validate()
                .map_err(|e| format!("{}: fracture.grain_boundary: {e}", scene.file.display()))?;
            all.push(g);
        }
        let at = |i: u32| [p.x0[i as usize], p.y0[i as usize]];
        let of_joint: Vec<u32> = (0..p.joints.len())
            .map(|j| {
                let nd = p.joints.nodes[j];
                match index.covering(at(nd[0]), at(nd[1])) {
                    Some(_) => of_joint[j] + n,
                    None => of_joint[j],
                }
            })
            .collect();
        p.set_joint_materials(all, of_joint);
        p.mark_grain_boundary_materials(n);
    }
    // pre-existing cracks and fracture networks: their joints start broken (no crack event)
    if let Some(cracks) = crate::joint_sets::initial_cracks(scene) {
        for j in 0..p.joints.len() {
            let nd = p.joints.nodes[j];
            let at = |i: u32| [p.x0[i as usize], p.y0[i as usize]];
            if cracks.index.covering(at(nd[0]), at(nd[1])).is_some() {
                p.state.broken[j] = true;
            }
        }
    }
    for t in 0..p.n_tri {
        let v = bound.initial_velocity[sub.tri_region[t] as usize];
        for c in 0..3 {
            p.vx[3 * t + c] = v[0];
            p.vy[3 * t + c] = v[1];
        }
    }
    if let Some(w) = scene
        .fracture
        .as_ref()
        .and_then(|f| f.weibull_modulus.map(|m| (m, f.seed)))
    {
        // one material per joint, strengths scaled by a Weibull variate of the global id
        let per_joint: Vec<JointMaterial> = p
            .joint_materials()
            .1
            .iter()
            .zip(&p.joint_gid)
            .map(|(&r, &g)| {
                let mut m = p.joint_materials().0[r as usize];
                let f = weibull_factor(w.1, g, w.0);
                m.tensile_strength *= f;
                m.cohesion *= f;
                m
            })
            .collect();
        let index = (0..per_joint.len() as u32).collect();
        p.set_joint_materials(per_joint, index);
    }
    if let crate::case::JointMode::Adaptive { activation } = scene.joints {
        let penalty_free = me.coupling == Coupling::QuasiStatic || !activation.is_finite();
        p.enable_ties(comm, &sub.stars, activation, penalty_free);
    }
    Ok(p)
}

/// All ranks' crack events so far, sorted by (time, mechanical step, joint), on every rank.
pub fn gather_events(comm: &Comm, mech: &MechanicalProblem) -> Vec<BreakEvent> {
    let local: Vec<CrackEvent> = mech.events.iter().map(crack_message).collect();
    let all = comm.all_gather(&local);
    let mut v: Vec<BreakEvent> = all.iter().map(crack_from_message).collect();
    v.sort_by(|a, b| {
        a.time
            .total_cmp(&b.time)
            .then(a.step.cmp(&b.step))
            .then(a.joint.cmp(&b.joint))
    });
    v
}

/// A crack event as the gather sends it.
fn crack_message(e: &BreakEvent) -> CrackEvent {
    let a = &e.at;
    CrackEvent {
        joint: e.joint as u64,
        step: e.step,
        heat_step: a.heat_step,
        time: e.time,
        x: e.x,
        y: e.y,
        d_mode1: e.d_mode1,
        d_mode2: e.d_mode2,
        end0: a.end0,
        end1: a.end1,
        temperature: a.temperature,
        sigma_n: a.sigma_n,
        tau: a.tau,
        mode: mode_code(e.mode) as u8,
        grain_boundary: a.grain_boundary as u8,
        spare: [0; 6],
    }
}

fn crack_from_message(m: &CrackEvent) -> BreakEvent {
    BreakEvent {
        joint: m.joint as usize,
        time: m.time,
        step: m.step,
        x: m.x,
        y: m.y,
        mode: mode_of_code(m.mode),
        d_mode1: m.d_mode1,
        d_mode2: m.d_mode2,
        at: BreakContext {
            heat_step: m.heat_step,
            end0: m.end0,
            end1: m.end1,
            temperature: m.temperature,
            sigma_n: m.sigma_n,
            tau: m.tau,
            grain_boundary: m.grain_boundary != 0,
        },
    }
}

/// The mode of [`mode_code`] `c` (anything above 1: mixed).
fn mode_of_code(c: u8) -> BreakMode {
    match c {
        0 => BreakMode::Tensile,
        1 => BreakMode::Shear,
        _ => BreakMode::Mixed,
    }
}

/// 0 tensile (mode I), 1 shear (mode II), 2 mixed.
pub fn mode_code(m: BreakMode) -> f64 {
    match m {
        BreakMode::Tensile => 0.0,
        BreakMode::Shear => 1.0,
        BreakMode::Mixed => 2.0,
    }
}

/// Sets the triangles' temperature rise from the heat solution (mean of the corners).
pub fn thermal_load(mech: &mut MechanicalProblem, thermal: &ThermalProblem, t0: f64) {
    for (t, d) in mech.delta_t.iter_mut().enumerate() {
        let c = &thermal.corner_tnode[3 * t..3 * t + 3];
        let s: f64 = c.iter().map(|&i| thermal.temperature[i as usize]).sum();
        *d = s / 3.0 - t0;
    }
}

/// Watches the mechanical energy: stops on NaN, or when the energy balance breaks down: the
/// stored energy (kinetic + elastic + joints) plus the energy damped out, minus the work of
/// loads and supports and the energy at the start, exceeds ten times the scale of everything
/// that could have supplied energy (that work, the damped energy, the largest strain energy
/// the thermal load can store when fully restrained, the energy at the start). A stable run
/// stays within that (fracture only loses energy); an unstable step violates it by orders.
pub(crate) struct EnergyGuard {
    pub(crate) initial: Option<f64>,
    /// Round-off floor of the imbalance: the strain energy of a strain of 1e-9 everywhere,
    /// `1e-18 sum A E` (a body at rest and unloaded has only round-off energies, which must
    /// not stop it).
    pub(crate) floor: f64,
}

impl EnergyGuard {
    /// Upper bound of the strain energy the thermal load can store: the fully restrained
    /// energy `A (beta dT)^2 / (2 (lambda_2d + mu))`, doubled, summed (global).
    fn thermal_bound(comm: &Comm, mech: &MechanicalProblem) -> f64 {
        let local: f64 = (0..mech.n_tri)
            .map(|t| {
                let m = &mech.mats[mech.tri_mat[t] as usize];
                let s = m.beta * mech.delta_t[t];
                mech.geom.area[t] * s * s / (m.lambda_2d + m.mu)
            })
            .sum();
        comm.sum(local)
    }

    pub(crate) fn check(
        &mut self,
        comm: &Comm,
        mech: &mut MechanicalProblem,
        time: f64,
        dt: f64,
        limit: f64,
    ) -> Result<(), RunError> {
        let e = mech.energies(comm);
        let vals = [
            e.kinetic,
            e.elastic,
            e.joint,
            e.external_work,
            e.damping,
            e.contact_work,
        ];
        let bad = !vals.iter().all(|v| v.is_finite())
            || comm.any(!mech.x.iter().chain(&mech.y).all(|v| v.is_finite()));
        let stored = e.kinetic + e.elastic + e.joint;
        let initial = *self.initial.get_or_insert(stored);
        let supplied = e.external_work.abs()
            + e.damping.abs()
            + e.contact_work.abs()
            + Self::thermal_bound(comm, mech)
            + initial.abs();
        let imbalance = (stored + e.damping - e.external_work - e.contact_work - initial).abs();
        let exploding = imbalance > 10.0 * supplied && imbalance > self.floor;
        if bad || exploding {
            return Err(RunError::Energy {
                time,
                non_finite: bad,
                kinetic: e.kinetic,
                elastic: e.elastic,
                joints: e.joint,
                supplied,
                dt,
                limit,
            });
        }
        Ok(())
    }
}

/// Heat through contacts: each gap entry conducts with the contact conductance where its
/// crack faces are pressed together (they overlap: opening < 0 at its end), else with the gap
/// conductance (collective).
pub(crate) fn update_crack_closure(comm: &Comm, th: &mut ThermalProblem, mech: &MechanicalProblem) {
    if th.contact_conductance == th.gap_conductance {
        return;
    }
    let closed: Vec<bool> = th
        .gap_joint
        .iter()
        .zip(&th.gap_end)
        .map(|(&j, &e)| mech.joint_end_opening(j as usize, e as usize) < 0.0)
        .collect();
    th.set_crack_closure(comm, &closed);
}

/// Stops the run when contact found a fragment beyond the allowed region (every rank sees
/// the same failure).
pub(crate) fn contact_check(mech: &MechanicalProblem, time: f64) -> Result<(), RunError> {
    match mech.contact.as_ref().and_then(|c| c.failure.as_ref()) {
        Some(msg) => Err(RunError::Contact {
            time,
            what: msg.clone(),
        }),
        None => Ok(()),
    }
}

/// Refuses a contact penalty that makes the mechanical step tiny, or a dynamic run that
/// would take an unreasonable number of steps, with the numbers and what to change.
pub(crate) fn check_step_cost(
    comm: &Comm,
    scene: &Scene,
    mech: &MechanicalProblem,
    limit: f64,
    dt: f64,
) -> Result<(), RunError> {
    let pc = mech.contact_penalty();
    if pc > 0.0 {
        let without = mech.stable_time_step_for(comm, 0.0);
        let ratio = without / limit;
        if ratio > 10.0 {
            let e = mech.mats.iter().map(|m| m.young).fold(0.0, f64::max);
            return Err(format!(
                "{}: the contact penalty {pc:.3e} Pa ({:.0} x the largest Young modulus) makes \
                 the stable mechanical step {limit:.3e} s, {ratio:.0} times below the \
                 {without:.3e} s the elements and joints need: lower contact.penalty (10-100 E \
                 is the usual range; penetration scales as stress x element size / penalty)",
                scene.file.display(),
                pc / e
            )
            .into());
        }
    }
    let me = scene.mechanics.as_ref().expect("mechanics");
    if me.coupling == Coupling::Dynamic {
        let steps = scene.end_time / dt;
        if steps > 2e9 {
            return Err(format!(
                "{}: a dynamic run to {:e} s with a mechanical step of {dt:.3e} s would take \
                 {steps:.2e} steps: shorten time.end, coarsen the mesh, or use the \
                 quasi_static coupling",
                scene.file.display(),
                scene.end_time
            )
            .into());
        }
    }
    Ok(())
}

/// Damped explicit steps a crack cascade's relaxation takes, at least, before it hands the
/// equilibrium back to Newton, and the steps over which no joint's damage may have grown.
const HANDBACK_STEPS: u64 = 2000;

/// Damped explicit steps until the global relative residual is below the tolerance, at most
/// `max_steps`. Returns the steps taken and whether it converged; counts the joints that
/// broke into `broke`.
/// With `handback`, it stops (not converged) as soon as no joint's damage grew by more than
/// `damage_tolerance` (nor broke) over the last `HANDBACK_STEPS` steps: the cascade it was
/// called for has arrested, and Newton finishes the equilibrium. `each` sees the state after
/// every force evaluation (diagnostics).
#[allow(clippy::too_many_arguments)]
fn relax(
    comm: &Comm,
    mech: &mut MechanicalProblem,
    me: &MechanicsSetup,
    time: f64,
    dt: &mut f64,
    guard: &mut EnergyGuard,
    limit: &mut f64,
    broke: &mut usize,
    (handback, max_steps): (bool, usize),
    each: &mut dyn FnMut(&MechanicalProblem, u64),
) -> Result<(u64, bool), RunError> {
    let mut k = 0u64;
    // the damage at the start of the quiet window, and the step it started
    let mut damage = mech.state.damage.clone();
    let mut quiet_since = 0u64;
    loop {
        if handback && k > 0 && k.is_multiple_of(100) {
            let tol = me.damage_tolerance;
            let grew = mech
                .state
                .damage
                .iter()
                .zip(&damage)
                .any(|(a, b)| a - b > tol);
            if k.is_multiple_of(2000) && std::env::var_os("FDEMTM_NEWTON_DEBUG").is_some() {
                let r = mech.relative_residual(comm);
                if comm.is_root() {
                    eprintln!(
                        "relax t = {time:.4e}: step {k}, residual {r:.3e}, quiet since step \
                         {quiet_since}"
                    );
                }
            }
            if comm.any(grew) {
                damage.copy_from_slice(&mech.state.damage);
                quiet_since = k;
            } else if k - quiet_since >= HANDBACK_STEPS {
                *broke += mech.compute_forces(comm, time);
                return Ok((k, false));
            }
        }
        *broke += mech.compute_forces(comm, time);
        each(mech, k);
        contact_check(mech, time)?;
        if mech.take_step_change() {
            // adaptive joints: the first activated joint's penalty shortens the stable step
            *limit = mech.stable_time_step(comm);
            *dt = dt.min(me.safety / 0.85 * *limit);
        }
        if k.is_multiple_of(10) && mech.relative_residual(comm) <= me.residual_tolerance {
            return Ok((k, true));
        }
        if k as usize >= max_steps {
            return Ok((k, false));
        }
        mech.advance(comm, *dt);
        k += 1;
        if k.is_multiple_of(1000) {
            guard.check(comm, mech, time, *dt, *limit)?;
        }
    }
}

/// The damped relaxation alone from the current state, with the step `dt`, to the relative
/// residual `me.residual_tolerance` or `max_steps` steps (diagnostics of the verification
/// cases); `each` sees the state after every force evaluation. Returns the steps taken.
#[cfg(test)]
pub(crate) fn relax_alone(
    comm: &Comm,
    mech: &mut MechanicalProblem,
    me: &MechanicsSetup,
    (time, mut dt): (f64, f64),
    max_steps: usize,
    each: &mut dyn FnMut(&MechanicalProblem, u64),
) -> Result<u64, RunError> {
    let mut guard = EnergyGuard {
        initial: None,
        floor: 0.0,
    };
    let mut limit = mech.stable_time_step(comm);
    let b = &mut 0;
    let (k, _) = relax(
        comm,
        mech,
        me,
        time,
        &mut dt,
        &mut guard,
        &mut limit,
        b,
        (false, max_steps),
        each,
    )?;
    Ok(k)
}

/// The quasi-static equilibrium of a run: Newton when it has a solver, falling back to the
/// damped relaxation where Newton fails; the relaxation alone otherwise.
pub(crate) struct EquilibriumSolver<'a> {
    pub(crate) me: &'a MechanicsSetup,
    pub(crate) newton: Option<NewtonSolver>,
    /// Step and stable limit of the relaxation.
    pub(crate) dt_m: f64,
    pub(crate) limit: f64,
}

impl EquilibriumSolver<'_> {
    /// Brings the mechanics to equilibrium after the loads changed (prescribed components
    /// move by their velocity times `dt_load`); counts everything into the summary.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn solve(
        &mut self,
        comm: &Comm,
        mech: &mut MechanicalProblem,
        time: f64,
        dt_load: f64,
        guard: &mut EnergyGuard,
        broke: &mut usize,
        summary: &mut CoupledSummary,
    ) -> Result<(), RunError> {
        let start = Instant::now();
        summary.equilibria += 1;
        let mut relax_now = self.newton.is_none();
        if let Some(ns) = self.newton.as_mut() {
            let (st, b) = newton_equilibrium(comm, mech, ns, time, dt_load)?;
            *broke += b;
            summary.add_newton(&st);
            contact_check(mech, time)?;
            if !st.converged {
                summary.fallbacks += 1;
                summary.fallback_times.push(time);
                relax_now = true;
            }
        }
        // the relaxation: after a Newton fallback first until the crack cascade arrests, then
        // Newton again at the same load; to its tolerance where Newton fails from there too,
        // or without Newton. Its step limit holds for the whole equilibrium.
        let mut relaxed = 0usize;
        let mut handback = self.newton.is_some();
        while relax_now {
            let budget = self.me.max_relaxation_steps.saturating_sub(relaxed);
            let (k, ok) = relax(
                comm,
                mech,
                self.me,
                time,
                &mut self.dt_m,
                guard,
                &mut self.limit,
                broke,
                (handback, budget),
                &mut |_, _| {},
            )?;
            summary.mechanical_steps += k;
            relaxed += k as usize;
            relax_now = false;
            match (ok, handback, self.newton.as_mut()) {
                (true, ..) => {}
                (false, true, Some(ns)) => {
                    handback = false;
                    let (st, b) = newton_equilibrium(comm, mech, ns, time, 0.0)?;
                    *broke += b;
                    summary.add_newton(&st);
                    contact_check(mech, time)?;
                    relax_now = !st.converged;
                    if st.converged {
                        summary.handbacks += 1;
                    }
                }
                _ => {
                    summary.unconverged_relaxations += 1;
                    summary.unconverged_times.push(time);
                }
            }
        }
        summary.equilibrium_s += start.elapsed().as_secs_f64();
        Ok(())
    }
}

/// The adaptive joints' activation counts into the summary (collective).
pub(crate) fn count_activations(
    comm: &Comm,
    mech: &MechanicalProblem,
    summary: &mut CoupledSummary,
) {
    summary.joint_mode = match mech.ties {
        Some(_) => "adaptive".into(),
        None => "penalty".into(),
    };
    if let Some(t) = &mech.ties {
        summary.activated_joints = comm.sum_u64(t.activated);
        summary.activated_over_strength = comm.sum_u64(t.over_strength);
    }
}

/// Whether Newton solves every linear step directly: `auto` up to `DIRECT_LIMIT` unknowns
/// (six per triangle).
/// With adaptive joints (`tied`) `auto` takes GMRES + GAMG at any size: on the CST
/// continuum of the tie nodes the multigrid needs 10-12 iterations per Newton step and beats
/// MUMPS from 14k triangles on (thermoelastic cylinder: 0.18 s against 0.19 s at 14k, 3.0 s
/// against 5.2 s at 218k; BENCHMARKS.md).
pub(crate) fn direct_linear_solves(choice: LinearSolver, triangles: u64, tied: bool) -> bool {
    match choice {
        LinearSolver::Direct => true,
        LinearSolver::Krylov => false,
        LinearSolver::Auto if tied => false,
        LinearSolver::Auto => 6 * triangles <= crate::mechanics::newton::DIRECT_LIMIT as u64,
    }
}

/// Runs a scene with mechanics on this rank's subdomain (collective): the time loop of
/// `crate::step` with the scene's heat and mechanics. When joints break, the thermal nodes
/// across them are split on the ranks that hold them (`crate::bookkeeping`).
pub fn run_coupled(
    comm: &Comm,
    scene: &Scene,
    sub: &Subdomain,
    overrides: &Overrides,
    progress: bool,
    observer: &mut CoupledObserver,
    run_control: &mut RunControl,
) -> Result<CoupledSummary, RunError> {
    scene
        .mechanics
        .as_ref()
        .ok_or("the case has no mechanics")?;
    let observer = &mut |t: f64, th: Option<&ThermalProblem>, m: Option<&mut MechanicalProblem>| {
        observer(t, th, m.expect("mechanics runs"))
    };
    let options = RunOptions {
        overrides,
        extra_times: &[],
        progress,
        mechanics: true,
    };
    let mut run = Run::start(comm, scene, sub, options, run_control, observer)?;
    while !run.done() {
        run.step(observer)?;
    }
    Ok(run.finish().summary)
}

/// When the heat advances in dynamic coupling: at every `every`-th shared step (and on
/// reaching an output time), from `from`, the time the temperatures are at.
#[derive(Clone, Copy, Debug)]
pub(crate) struct HeatClock {
    pub(crate) every: u64,
    pub(crate) from: f64,
}

impl HeatClock {
    pub(crate) fn every_step() -> Self {
        HeatClock {
            every: 1,
            from: 0.0,
        }
    }
}

/// Mechanical steps per heat step in dynamic coupling: the most that fit the heat step
/// `dt_heat`, taken from the divisors of 100 (so that the heat is current at every 100th step,
/// where the fracture bookkeeping and the checkpoints run).
pub fn heat_interval(dt_heat: f64, dt_mech: f64) -> u64 {
    let fit = (dt_heat / dt_mech * (1.0 + 1e-12)).floor();
    [100, 50, 25, 20, 10, 5, 4, 2]
        .into_iter()
        .find(|&k| k as f64 <= fit)
        .unwrap_or(1)
}

/// A thermal problem on `sub` whose temperatures are `corners` (3 per owned triangle, of the
/// state before: a rebuild after breakage, a restart), fixed nodes at their value at `time`.
pub(crate) fn thermal_from_corners(
    comm: &Comm,
    scene: &Scene,
    sub: &Subdomain,
    corners: &[f64],
    time: f64,
) -> Result<ThermalProblem, String> {
    let mut p = assemble(comm, scene, sub)?;
    let mut t = std::mem::take(&mut p.temperature);
    p.owned_from_corners(corners, &mut t);
    p.temperature = t;
    for &(i, f) in &p.fixed {
        p.temperature[i as usize] = f.at(time);
    }
    p.halo.forward(comm, &mut p.temperature, 1);
    Ok(p)
}

/// The loop variables a checkpoint stores beside the fields.
pub(crate) struct LoopState<'a> {
    pub(crate) time: f64,
    pub(crate) dt: f64,
    pub(crate) ledger: &'a HeatLedger,
    pub(crate) guard_initial: Option<f64>,
    pub(crate) summary: &'a CoupledSummary,
    pub(crate) control: Option<&'a StepController>,
}

/// Collective: the state of the run into a checkpoint of `plan`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn write_checkpoint(
    comm: &Comm,
    plan: &CheckpointPlan,
    sub: &Subdomain,
    case_text: &str,
    mech: &mut MechanicalProblem,
    thermal: Option<&ThermalProblem>,
    newton: Option<&NewtonSolver>,
    l: LoopState,
) -> Result<std::path::PathBuf, RunError> {
    let n = mech.n_tri;
    let mut joint_damage = vec![0.0; 3 * n];
    let mut joint_broken = vec![0.0; 3 * n];
    let mut joint_offset = mech
        .ties
        .as_ref()
        .map(|_| [vec![f64::NAN; 3 * n], vec![f64::NAN; 3 * n]]);
    for (t, edges) in mech.tri_edge_joint.iter().enumerate() {
        for (e, &j) in edges.iter().enumerate() {
            if j != u32::MAX {
                joint_damage[3 * t + e] = mech.state.damage[j as usize];
                joint_broken[3 * t + e] = f64::from(u8::from(mech.state.broken[j as usize]));
                if let (Some([on, os]), Some(ties)) = (joint_offset.as_mut(), &mech.ties) {
                    if !ties.tied[j as usize] {
                        [on[3 * t + e], os[3 * t + e]] = ties.offset[j as usize];
                    }
                }
            }
        }
    }
    let events: Vec<f64> = gather_events(comm, mech)
        .iter()
        .flat_map(event_row)
        .collect();
    let contact_history = comm.all_gather(
        &mech
            .contact
            .as_ref()
            .map(|c| c.history_rows())
            .unwrap_or_default(),
    );
    let e = mech.energies(comm);
    let newton_load = newton.and_then(|n| n.load_path()).map(<[f64]>::to_vec);
    let (history_times, heat_history, heat_blind) = match (l.control, thermal) {
        (Some(c), Some(th)) => {
            let (t, states) = c.history();
            (
                t.to_vec(),
                states.iter().map(|v| th.corners_of(v)).collect(),
                Some(th.corners_of(&c.blind_values(th.temperature.len()))),
            )
        }
        _ => (Vec::new(), Vec::new(), None),
    };
    let state = CheckpointState {
        scalars: Scalars {
            format: crate::checkpoint::FORMAT,
            n_triangles: sub.n_triangles_global,
            ranks: comm.size(),
            time: l.time,
            dt: l.dt,
            mechanical_steps: mech.steps,
            work: [e.external_work, e.damping, e.contact_work],
            ledger: [
                l.ledger.stored_start,
                l.ledger.boundary_in,
                l.ledger.fixed_in,
            ],
            guard_initial: l.guard_initial,
            wall_s: l.summary.wall_s,
            has_temperature: thermal.is_some(),
            has_newton_load: newton_load.is_some(),
            has_ties: joint_offset.is_some(),
            heat_history_times: history_times,
            summary: CoupledSummary {
                event_columns: EVENT_COLUMNS as u64,
                ..l.summary.clone()
            },
        },
        x: mech.x[..3 * n].to_vec(),
        y: mech.y[..3 * n].to_vec(),
        vx: mech.vx[..3 * n].to_vec(),
        vy: mech.vy[..3 * n].to_vec(),
        temperature: thermal.map(|th| th.corner_temperatures()),
        joint_damage,
        joint_broken,
        joint_offset,
        newton_load,
        heat_history,
        heat_blind,
        events,
        contact_history,
    };
    crate::checkpoint::write(comm, plan, sub, case_text, &state).map_err(RunError::from)
}

/// Collective: puts a checkpoint's state into the freshly assembled problems of a restart and
/// returns its scalars. The thermal nodes of `topo` (the set-up's) are split across the
/// checkpoint's broken joints, the ghost
/// positions forwarded, and (dynamic) the forces of the state evaluated, which changes
/// nothing else: no step is taken and no friction increment is added.
#[allow(clippy::too_many_arguments)]
pub(crate) fn restore(
    comm: &Comm,
    scene: &Scene,
    topo: Option<&mut Subdomain>,
    ck: CheckpointState,
    mech: &mut MechanicalProblem,
    thermal: &mut Option<ThermalProblem>,
    newton: Option<&mut NewtonSolver>,
) -> Result<Scalars, RunError> {
    let s = ck.scalars;
    let me = scene
        .mechanics
        .as_ref()
        .ok_or("the case has no mechanics")?;
    if s.has_temperature != thermal.is_some() {
        return Err("the checkpoint and the case disagree on whether heat runs".into());
    }
    if s.has_ties != mech.ties.is_some() {
        return Err("the checkpoint and the case disagree on whether joints are adaptive".into());
    }
    let n = mech.n_tri;
    mech.x[..3 * n].copy_from_slice(&ck.x);
    mech.y[..3 * n].copy_from_slice(&ck.y);
    mech.vx[..3 * n].copy_from_slice(&ck.vx);
    mech.vy[..3 * n].copy_from_slice(&ck.vy);
    for t in 0..n {
        for e in 0..3 {
            let j = mech.tri_edge_joint[t][e];
            if j != u32::MAX {
                mech.state.damage[j as usize] = ck.joint_damage[3 * t + e];
                mech.state.broken[j as usize] = ck.joint_broken[3 * t + e] != 0.0;
            }
        }
    }
    if let Some([on, os]) = &ck.joint_offset {
        // the activated joints untied again, with their offsets (a tied joint: NaN)
        let nj = mech.joints.len();
        let (mut tied, mut offset) = (vec![true; nj], vec![[0.0; 2]; nj]);
        for t in 0..n {
            for e in 0..3 {
                let j = mech.tri_edge_joint[t][e] as usize;
                if j == u32::MAX as usize {
                    continue;
                }
                if mech.state.broken[j] || !on[3 * t + e].is_nan() {
                    tied[j] = false;
                }
                if !on[3 * t + e].is_nan() {
                    offset[j] = [on[3 * t + e], os[3 * t + e]];
                }
            }
        }
        mech.set_tie_state(comm, &tied, &offset, s.summary.activated_over_strength);
    }
    // the events of owned joints (rows of 8 from earlier checkpoints: the joint's ends from
    // the mesh, the rest unknown)
    let width = match s.summary.event_columns {
        0 => 8,
        c => c as usize,
    };
    if width != 8 && width != EVENT_COLUMNS {
        return Err(format!(
            "checkpoint: crack events of {width} columns (this build reads 8 or {EVENT_COLUMNS})"
        )
        .into());
    }
    mech.events = ck
        .events
        .chunks_exact(width)
        .filter_map(|c| {
            let mut row = [f64::NAN; EVENT_COLUMNS];
            row[..width].copy_from_slice(c);
            let mut e = event_from_row(&row);
            let j = mech.joint_gid.binary_search(&(e.joint as u64)).ok()?;
            if (mech.joint_tri[j][0] as usize) >= n {
                return None;
            }
            e.at.grain_boundary = mech.joint_on_grain_boundary(j);
            if width == 8 {
                let nd = mech.joints.nodes[j].map(|i| i as usize);
                e.at.end0 = [mech.x0[nd[0]], mech.y0[nd[0]]];
                e.at.end1 = [mech.x0[nd[1]], mech.y0[nd[1]]];
            }
            Some(e)
        })
        .collect();
    mech.steps = s.mechanical_steps;
    mech.heat_step = s.summary.steps;
    mech.heat_step_time = s.time;
    if comm.is_root() {
        [
            mech.energy.external_work,
            mech.energy.damping,
            mech.energy.contact_work,
        ] = s.work;
    }
    let owned = |g: f64| mech.tri_gid[..n].binary_search(&(g as u64)).is_ok();
    let rows: Vec<f64> = ck
        .contact_history
        .chunks_exact(4)
        .filter(|r| owned(r[0]))
        .flatten()
        .copied()
        .collect();
    if let Some(cs) = mech.contact.as_mut() {
        cs.restore_history(&rows);
    }
    if let Some(nw) = newton {
        nw.set_load_path(ck.newton_load);
    }
    mech.forward_positions(comm);
    if let (Some(th), Some(corners), Some(topo)) = (thermal.as_mut(), ck.temperature.as_ref(), topo)
    {
        if comm.any(mech.state.broken.iter().any(|&b| b)) {
            split_thermal_nodes(comm, topo, &mech.broken_owned());
        }
        *th = thermal_from_corners(comm, scene, topo, corners, s.time)?;
        thermal_load(mech, th, me.reference_temperature);
    }
    if me.coupling == Coupling::Dynamic {
        mech.compute_forces(comm, s.time);
    }
    if let Some(th) = thermal.as_mut() {
        update_crack_closure(comm, th, mech);
    }
    Ok(s)
}

/// Values in a crack event row of a checkpoint ([`event_row`]).
pub const EVENT_COLUMNS: usize = 16;

/// A crack event as a checkpoint row (the order [`event_from_row`] reads): joint, time, x, y,
/// mode, d1, d2, mechanical step (the rows of format-1 checkpoints end here), heat step (-1:
/// unknown), the joint's initial ends x0, y0, x1, y1, temperature, sigma_n, tau.
fn event_row(e: &BreakEvent) -> [f64; EVENT_COLUMNS] {
    let a = &e.at;
    let heat_step = match a.heat_step {
        BreakContext::UNKNOWN_STEP => -1.0,
        k => k as f64,
    };
    [
        e.joint as f64,
        e.time,
        e.x,
        e.y,
        mode_code(e.mode),
        e.d_mode1,
        e.d_mode2,
        e.step as f64,
        heat_step,
        a.end0[0],
        a.end0[1],
        a.end1[0],
        a.end1[1],
        a.temperature,
        a.sigma_n,
        a.tau,
    ]
}

fn event_from_row(c: &[f64]) -> BreakEvent {
    BreakEvent {
        at: BreakContext {
            heat_step: match c[8] {
                k if k >= 0.0 => k as u64,
                _ => BreakContext::UNKNOWN_STEP,
            },
            end0: [c[9], c[10]],
            end1: [c[11], c[12]],
            temperature: c[13],
            sigma_n: c[14],
            tau: c[15],
            // not stored: a restart takes it from the joint's material
            grain_boundary: false,
        },
        joint: c[0] as usize,
        time: c[1],
        step: c[7] as u64,
        x: c[2],
        y: c[3],
        mode: mode_of_code(c[4] as u8),
        d_mode1: c[5],
        d_mode2: c[6],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weibull_factors_have_mean_one_and_are_deterministic() {
        let n = 20000;
        let mean: f64 = (0..n).map(|g| weibull_factor(7, g, 6.0)).sum::<f64>() / n as f64;
        assert!((mean - 1.0).abs() < 0.01, "{mean}");
        assert_eq!(weibull_factor(7, 3, 6.0), weibull_factor(7, 3, 6.0));
        assert_ne!(weibull_factor(7, 3, 6.0), weibull_factor(8, 3, 6.0));
        assert!((gamma(5.0) - 24.0).abs() < 1e-10);
    }

    /// A stopped run says why by its kind; the message names the time and the figures, and
    /// only the guard's and contact's stops keep the output.
    #[test]
    fn run_errors_by_kind() {
        let energy = |non_finite| RunError::Energy {
            time: 1.5,
            non_finite,
            kinetic: 2.0,
            elastic: 3.0,
            joints: 4.0,
            supplied: 0.5,
            dt: 1e-7,
            limit: 2e-7,
        };
        let grows = energy(false).to_string();
        assert!(
            grows.starts_with(
                "stopped at t = 1.500000e0 s: the mechanical energy grows without cause"
            ) && grows.contains(
                "kinetic 2.000e0 J/m, elastic 3.000e0, joints 4.000e0; supplied at most 5.000e-1"
            ) && grows.contains("time step 1.000e-7 s, stable limit 2.000e-7 s"),
            "{grows}"
        );
        assert!(energy(true).to_string().contains("became NaN or infinite"));
        let contact = RunError::Contact {
            time: 2.0,
            what: "triangle 7 left the region".into(),
        };
        assert_eq!(
            contact.to_string(),
            "stopped at t = 2.000000e0 s: triangle 7 left the region. The output up to the last \
             output time is kept."
        );
        let step = RunError::StepAboveLimit {
            file: "case.toml".into(),
            dt: 1e-6,
            limit: 2.5e-7,
        };
        assert!(step.to_string().starts_with(
            "case.toml: mechanics.time_step = 1e-6 s is above the stable limit 2.500000e-7 s"
        ));
        assert!(energy(false).keep_output() && contact.keep_output());
        assert!(!step.keep_output() && !RunError::from("bad key").keep_output());
        assert_eq!(
            String::from(RunError::from("bad key".to_string())),
            "bad key"
        );
    }
}
