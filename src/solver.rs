//! The heat side of a run: the heat problem of a subdomain, the heat step's choice, one
//! controlled implicit heat step, the output times; and `run_thermal`, a heat-only run (the
//! time loop of `crate::step` without mechanics) with its summary.

use crate::case::{Scene, Scheme, ThermalSetup};
use crate::comm::Comm;
use crate::coupled::RunControl;
use crate::mechanics::problem::MechanicalProblem;
use crate::step::{Run, RunOptions};
use crate::subdomain::Subdomain;
use crate::thermal::problem::ThermalProblem;
use crate::thermal::solve::{CgResult, HeatLedger, SolverSettings, ThetaWork};
use crate::thermal::{StepController, StepLog, Verdict};
use std::time::Instant;

/// What a run reports at its end.
#[derive(Clone, Debug, Default)]
pub struct RunSummary {
    pub scheme: String,
    pub steps: u64,
    pub end_time: f64,
    /// Step used (s); 0 for a steady solve.
    pub time_step: f64,
    /// Explicit stable limit (s), when computed.
    pub stable_limit: Option<f64>,
    pub cg_iterations: u64,
    pub wall_s: f64,
    pub outputs: usize,
    pub stored_heat_change: f64,
    pub heat_in: f64,
    /// Relative heat imbalance (transient: stored vs in; steady: net flow vs total flow).
    pub heat_imbalance: f64,
    pub halo_bytes: u64,
    pub halo_seconds: f64,
    /// Error-controlled steps (None: fixed steps).
    pub adaptive: Option<StepLog>,
}

impl RunSummary {
    pub fn time_per_step(&self) -> f64 {
        if self.steps > 0 {
            self.wall_s / self.steps as f64
        } else {
            self.wall_s
        }
    }
}

/// Overrides of a scene's thermal settings (verification studies).
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    pub scheme: Option<Scheme>,
    pub time_step: Option<f64>,
    /// Ignore the case's `time_step` (explicit: use the automatic stable step).
    pub automatic_step: bool,
    /// Fixed steps even where the case has `[thermal.adaptive]`.
    pub fixed_step: bool,
}

/// Called at every output time with the current state.
pub type Observer<'a> = dyn FnMut(f64, &ThermalProblem) -> Result<(), String> + 'a;

/// Builds the thermal problem of a subdomain from a scene (collective).
pub fn assemble(comm: &Comm, scene: &Scene, sub: &Subdomain) -> Result<ThermalProblem, String> {
    let bound = scene
        .bind(&sub.region_names, &sub.boundary_names)
        .map_err(|e| e.to_string())?;
    let gap = scene.thermal.as_ref().map_or(0.0, |t| t.gap_conductance);
    let mut p = ThermalProblem::new(
        sub,
        &bound.materials,
        &bound.conditions,
        &bound.initial,
        gap,
    );
    if let Some(h) = scene.contact.as_ref().and_then(|c| c.conductance) {
        p.contact_conductance = h;
    }
    p.finish_setup(comm, 0.0);
    Ok(p)
}

/// Output times of a run: start, every interval, the requested times, extra (verification)
/// times and the end, sorted and de-duplicated.
pub fn output_times(scene: &Scene, extra: &[f64]) -> Vec<f64> {
    let end = scene.end_time;
    let mut t = vec![0.0, end];
    if let Some(dt) = scene.output.interval {
        let n = (end / dt).floor() as usize;
        t.extend((1..=n).map(|k| k as f64 * dt));
    }
    t.extend_from_slice(&scene.output.times);
    t.extend(extra.iter().copied().filter(|&x| x <= end));
    t.sort_by(|a, b| a.partial_cmp(b).unwrap());
    t.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * end.max(1e-300));
    t
}

/// The theta of a scheme: 1 backward Euler, 1/2 Crank-Nicolson, 0 explicit (and steady).
pub fn theta_of(s: Scheme) -> f64 {
    match s {
        Scheme::BackwardEuler => 1.0,
        Scheme::CrankNicolson => 0.5,
        _ => 0.0,
    }
}

/// The heat step of a transient scheme and, for the explicit one, its stable limit: the
/// requested step (overrides, then the case) refused above the limit, or `safety` times the
/// limit; implicit schemes need a requested step. Collective.
pub fn thermal_time_step(
    comm: &Comm,
    scene: &Scene,
    th: &ThermalSetup,
    scheme: Scheme,
    overrides: &Overrides,
    p: &mut ThermalProblem,
) -> Result<(f64, Option<f64>), String> {
    match scheme {
        Scheme::Explicit => {
            let limit = p.stable_time_step(comm);
            let case_step = if overrides.automatic_step {
                None
            } else {
                th.time_step
            };
            let dt = overrides
                .time_step
                .or(case_step)
                .unwrap_or(th.safety * limit);
            if dt > limit && th.check_time_step {
                return Err(format!(
                    "{}: thermal.time_step = {dt:e} s is above the explicit stable limit \
                     {limit:.6e} s of this mesh: use at most that, a smaller step, or an \
                     implicit scheme",
                    scene.file.display()
                ));
            }
            if dt > limit && comm.is_root() {
                eprintln!(
                    "warning: {}: the explicit heat step {dt:e} s is {:.3} times the stable \
                     limit {limit:.6e} s (thermal.check_time_step = false): the scheme may \
                     diverge",
                    scene.file.display(),
                    dt / limit
                );
            }
            Ok((dt, Some(limit)))
        }
        _ => overrides
            .time_step
            .or(th.time_step)
            .or_else(|| {
                // adaptive steps start from their initial step
                let a = th.adaptive.filter(|_| !overrides.fixed_step)?;
                Some(a.initial_step.unwrap_or(scene.end_time / 1000.0))
            })
            .map(|dt| (dt, None))
            .ok_or_else(|| {
                format!(
                    "{}: thermal.time_step (or [thermal.adaptive]) is required for the {} \
                     scheme",
                    scene.file.display(),
                    scheme.name()
                )
            }),
    }
}

/// The next step from `time` towards the output time `target` with the step `dt`: the last
/// step before an output is shortened to land on it exactly (no step shorter than `1e-9 dt`
/// is left over). Returns the step and whether it reaches the target.
pub fn step_towards(time: f64, target: f64, dt: f64) -> (f64, bool) {
    if target - time < dt * (1.0 + 1e-9) {
        (target - time, true)
    } else {
        (dt, false)
    }
}

/// One implicit heat step from `time` towards `target` (the step: `dt`, or the controller's,
/// shortened to meet `target`). With a controller, a step whose error estimate exceeds the
/// tolerance is taken again shorter until one is accepted. Returns the step taken, whether it
/// reached `target`, and the last solve (CG iterations of all tries added; matrix assembly and
/// preconditioner set-up seconds of the first try). Collective.
#[allow(clippy::too_many_arguments)]
pub fn controlled_theta_step(
    comm: &Comm,
    p: &mut ThermalProblem,
    mut control: Option<&mut StepController>,
    time: f64,
    target: f64,
    dt: f64,
    theta: f64,
    settings: SolverSettings,
    ledger: &mut HeatLedger,
    work: &mut ThetaWork,
) -> Result<(f64, bool, CgResult), String> {
    let mut iterations = 0;
    let mut first_matrix_s = None;
    loop {
        let want = control.as_ref().map_or(dt, |c| c.dt);
        let (step, reaches) = step_towards(time, target, want);
        let before = *ledger;
        let mut r = p.theta_step(comm, time, step, theta, settings, ledger, work)?;
        iterations += r.iterations;
        r.iterations = iterations;
        // the matrix figures of the first try (a retry assembles again for its own step)
        let (a, s) = *first_matrix_s.get_or_insert((r.assembly_s, r.setup_s));
        (r.assembly_s, r.setup_s) = (a, s);
        let Some(ctl) = control.as_mut() else {
            return Ok((step, reaches, r));
        };
        if !r.converged {
            return Ok((step, reaches, r));
        }
        let t_new = if reaches { target } else { time + step };
        ctl.note_changes(&p.take_changed_nodes());
        let n = p.n_owned;
        let local = ctl.local_estimate(t_new, &p.temperature[..n], &p.is_fixed);
        let error = local.map(|e| comm.max(e));
        let cut = reaches && step < want * (1.0 - 1e-9);
        match ctl.judge(error, step, cut) {
            Verdict::Accept => {
                ctl.accept(t_new, step, p.temperature.clone());
                return Ok((step, reaches, r));
            }
            Verdict::Retry => {
                p.temperature.copy_from_slice(ctl.last_state());
                *ledger = before;
            }
        }
    }
}

/// The step controller of an implicit scheme run with `[thermal.adaptive]` (None: fixed
/// steps), starting from `p`'s state at `time`.
pub fn step_controller(
    scene: &Scene,
    th: &ThermalSetup,
    scheme: Scheme,
    overrides: &Overrides,
    p: &ThermalProblem,
    time: f64,
) -> Option<StepController> {
    let a = th.adaptive.filter(|_| !overrides.fixed_step)?;
    (scheme != Scheme::Explicit && scheme != Scheme::Steady).then(|| {
        StepController::new(
            a,
            theta_of(scheme),
            scene.end_time,
            time,
            p.temperature.clone(),
        )
    })
}

/// Runs the thermal part of a scene on this rank's subdomain (collective): the time loop of
/// `crate::step` without mechanics.
pub fn run_thermal(
    comm: &Comm,
    scene: &Scene,
    sub: &Subdomain,
    overrides: &Overrides,
    extra_times: &[f64],
    progress: bool,
    observer: &mut Observer,
) -> Result<(RunSummary, ThermalProblem), String> {
    let th: &ThermalSetup = scene
        .thermal
        .as_ref()
        .ok_or("the case has no thermal set-up")?;
    let scheme = overrides.scheme.unwrap_or(th.scheme);
    let start = Instant::now();
    let observer = &mut |t: f64, p: Option<&ThermalProblem>, _: Option<&mut MechanicalProblem>| {
        observer(t, p.expect("heat runs"))
    };
    let options = RunOptions {
        overrides,
        extra_times,
        progress,
        mechanics: false,
    };
    let mut control = RunControl::default();
    let mut run =
        Run::start(comm, scene, sub, options, &mut control, observer).map_err(String::from)?;
    while !run.done() {
        run.step(observer).map_err(String::from)?;
    }
    let done = run.finish();
    let (s, ledger, heat) = (done.summary, done.ledger, done.heat);
    let mut p = done.thermal.expect("heat runs");
    let mut summary = RunSummary {
        scheme: scheme.name().into(),
        steps: s.steps,
        end_time: s.end_time,
        time_step: heat.time_step,
        stable_limit: heat.stable_limit,
        cg_iterations: heat.cg_iterations,
        outputs: s.outputs,
        adaptive: s.adaptive,
        ..Default::default()
    };
    match heat.steady {
        Some(res) => {
            summary.cg_iterations = res.iterations as u64;
            let (net, total) = p.steady_balance(comm);
            summary.heat_in = total;
            summary.heat_imbalance = if total > 0.0 { net.abs() / total } else { 0.0 };
        }
        None => {
            let stored = p.stored_heat(comm);
            summary.stored_heat_change = stored - ledger.stored_start;
            summary.heat_in = ledger.boundary_in + ledger.fixed_in;
            summary.heat_imbalance = ledger.imbalance(stored);
        }
    }
    summary.wall_s = start.elapsed().as_secs_f64();
    finish_stats(&mut summary, &p, comm);
    Ok((summary, p))
}

fn finish_stats(summary: &mut RunSummary, p: &ThermalProblem, comm: &Comm) {
    summary.halo_bytes = comm.sum_u64(p.halo.stats.bytes_sent);
    summary.halo_seconds = comm.max(p.halo.stats.seconds);
}
